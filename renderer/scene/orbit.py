"""Orbit-camera arithmetic for the demo (no GPU, no window): orbit about the target, zoom, pan."""

import math
from dataclasses import replace

import numpy as np

from renderer.scene.camera import Camera
from renderer.scene.transforms import cross3


def _rotate(v: np.ndarray, axis: np.ndarray, degrees: float) -> np.ndarray:
    """Rodrigues' rotation of v about the unit axis (``cross3``: np.cross's float64 operations without its
    axis handling; a turntable orbits once a frame)."""
    a = math.radians(degrees)
    return v * math.cos(a) + cross3(axis, v) * math.sin(a) + axis * np.dot(axis, v) * (1 - math.cos(a))


def orbit(camera: Camera, yaw_degrees: float, pitch_degrees: float) -> Camera:
    """Turn the eye about the target: yaw about the camera's ``up``, pitch about its right axis, the
    pitch kept at least 1° from ``up`` and from its opposite so the view never becomes degenerate."""
    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    up = np.asarray(camera.up, float) / np.linalg.norm(camera.up)
    d = _rotate(eye - target, up, yaw_degrees)
    r = float(np.linalg.norm(d))
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, float(np.dot(d, up)) / r))))
    pitch = max(-89.0 - elevation, min(89.0 - elevation, pitch_degrees))
    right = cross3(d, up)
    if np.linalg.norm(right) > 1e-12:
        d = _rotate(d, right / np.linalg.norm(right), pitch)
    return replace(camera, eye=tuple(target + d))  # projection and intrinsics kept


def zoom(camera: Camera, factor: float) -> Camera:
    """Move the eye towards (factor < 1) or away from the target; near and far scale along."""
    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    factor = max(1e-3, factor)
    # An orthographic view zooms by its height (moving a parallel camera changes nothing on screen).
    return replace(
        camera,
        eye=tuple(target + (eye - target) * factor),
        near=camera.near * factor,
        far=camera.far * factor,
        ortho_height=camera.ortho_height * factor,
    )


def pan(camera: Camera, dx: float, dy: float) -> Camera:
    """Shift eye and target together along the camera's right and up, in units of the view height."""
    view = camera.view_from_world()
    right, up = view[0, :3], view[1, :3]
    dist = float(np.linalg.norm(np.asarray(camera.eye, float) - np.asarray(camera.target, float)))
    height = 2.0 * dist * math.tan(math.radians(camera.fov_y) / 2.0)
    if camera.projection == "orthographic":
        height = camera.ortho_height
    shift = (-dx * right + dy * up) * height
    eye, target = np.asarray(camera.eye) + shift, np.asarray(camera.target) + shift
    return replace(camera, eye=tuple(eye), target=tuple(target))
