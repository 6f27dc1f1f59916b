"""Light sources and the scene's ambient term, as plain data.

A light is given in world space (the default) or in *camera* space (``space="camera"``): the camera's
view space, x right, y up, +z back towards the viewer, the eye at the origin. A camera-space light moves
with the view, as a photographer's lights on the camera do; :func:`in_world` places it in the world for
the current camera before each frame is packed, so the shaders (and the one lighting equation) only
ever see world-space lights. ``intensity`` scales ``color``: Is = intensity · color.
"""

from dataclasses import dataclass, replace

import numpy as np

from renderer.scene.versions import Tracked

SPACES = ("world", "camera")


@dataclass
class PointLight(Tracked):
    position: tuple[float, float, float]
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)  # Is (times intensity)
    # fatt = min(1, 1 / (c0 + c1·d + c2·d²)), Foley's attenuation.
    attenuation: tuple[float, float, float] = (1.0, 0.0, 0.0)
    intensity: float = 1.0  # multiplies color
    space: str = "world"  # or "camera": position in the camera's view space, moving with it


@dataclass
class DirectionalLight(Tracked):
    direction: tuple[float, float, float]  # the direction light travels in; L = −normalize(direction)
    color: tuple[float, float, float] = (1.0, 1.0, 1.0)  # Is (times intensity)
    intensity: float = 1.0  # multiplies color
    space: str = "world"  # or "camera": direction in the camera's view space, turning with it


Light = PointLight | DirectionalLight

# The GPU uniform block holds this many lights; a scene with more is rejected at load.
MAX_LIGHTS = 8


def in_world(lights: list[Light], camera) -> list[Light]:
    """The lights as the lighting equation takes them: in world space, with ``intensity`` folded into
    ``color``. A world-space light of intensity 1 is returned as it is (the same object: what existing
    scenes upload does not change by a bit); a camera-space one is carried by the camera's pose
    (world = eye + Rᵀ·p for a position, Rᵀ·d for a direction, R the rotation of ``view_from_world``)."""
    out: list[Light] = []
    rotation = None
    for light in lights:
        if light.space == "world" and light.intensity == 1.0:
            out.append(light)
            continue
        changes: dict = {"intensity": 1.0, "space": "world"}
        if light.intensity != 1.0:
            changes["color"] = tuple(float(c) * float(light.intensity) for c in light.color)
        if light.space == "camera":
            if rotation is None:
                rotation = camera.view_from_world()[:3, :3]
            if isinstance(light, PointLight):
                eye = np.asarray(camera.eye, dtype=np.float64)
                where = eye + rotation.T @ np.asarray(light.position, dtype=np.float64)
                changes["position"] = tuple(float(x) for x in where)
            else:
                turned = rotation.T @ np.asarray(light.direction, dtype=np.float64)
                changes["direction"] = tuple(float(x) for x in turned)
        out.append(replace(light, **changes))
    return out


def camera_rig() -> list[Light]:
    """The lights a mesh file gets (it brings none): a key light from above the camera's left shoulder
    and a weaker fill from low on the right, both in camera space, so whatever side the camera shows is
    lit, from the first default view to every turntable frame (an orbit moves the lights along)."""
    return [
        DirectionalLight(direction=(0.5, -0.6, -1.0), color=(0.85, 0.85, 0.85), space="camera"),
        DirectionalLight(direction=(-0.7, 0.25, -1.0), color=(0.3, 0.3, 0.3), space="camera"),
    ]
