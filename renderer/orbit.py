"""Orbit-camera arithmetic for the demo (no GPU, no window): orbit about the target, zoom, pan."""

import math

import numpy as np

from renderer.camera import Camera


def orbit(camera: Camera, yaw_degrees: float, pitch_degrees: float) -> Camera:
    """Turn the eye about the target: yaw about world +Y, pitch about the camera's right axis, with the
    pitch kept short of the poles so ``up`` never becomes parallel to the view direction."""
    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    d = eye - target
    r = float(np.linalg.norm(d))
    yaw = math.atan2(d[0], d[2]) + math.radians(yaw_degrees)
    pitch = math.asin(max(-1.0, min(1.0, d[1] / r))) + math.radians(pitch_degrees)
    pitch = max(-math.radians(89.0), min(math.radians(89.0), pitch))
    d = r * np.array([math.cos(pitch) * math.sin(yaw), math.sin(pitch), math.cos(pitch) * math.cos(yaw)])
    return Camera(tuple(target + d), camera.target, (0.0, 1.0, 0.0), camera.fov_y, camera.near, camera.far)


def zoom(camera: Camera, factor: float) -> Camera:
    """Move the eye towards (factor < 1) or away from the target; near and far scale along."""
    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    factor = max(1e-3, factor)
    return Camera(
        tuple(target + (eye - target) * factor),
        camera.target,
        camera.up,
        camera.fov_y,
        camera.near * factor,
        camera.far * factor,
    )


def pan(camera: Camera, dx: float, dy: float) -> Camera:
    """Shift eye and target together along the camera's right and up, in units of the view height."""
    view = camera.view_from_world()
    right, up = view[0, :3], view[1, :3]
    dist = float(np.linalg.norm(np.asarray(camera.eye, float) - np.asarray(camera.target, float)))
    height = 2.0 * dist * math.tan(math.radians(camera.fov_y) / 2.0)
    shift = (-dx * right + dy * up) * height
    return Camera(
        tuple(np.asarray(camera.eye) + shift),
        tuple(np.asarray(camera.target) + shift),
        camera.up,
        camera.fov_y,
        camera.near,
        camera.far,
    )
