"""Camera framing: point a scene's camera at its bounding sphere from a view direction (the default, a
mesh's front, or ``--view``), frame it again for another image size, and widen near/far for a moved eye.
Scene-side maths only (no files, no GPU): the loaders, the command line, batch jobs and the API all frame
through here."""

import math
from dataclasses import replace

import numpy as np

from renderer.errors import ShadeError
from renderer.scene.camera import view_direction
from renderer.scene.checks import not_one_of
from renderer.scene.scene import Scene

# The default view from the front of a model facing +Z: azimuth ≈ 19.3°, elevation ≈ 15.9° (the
# long-standing default), turned about +Y for a model facing elsewhere (Scene.front).
DEFAULT_DIRECTION = (0.35, 0.3, 1.0)
_TURNS = {  # (x, y, z) of the +Z default → the same view of a model facing that way
    "+z": lambda x, y, z: (x, y, z),
    "-z": lambda x, y, z: (-x, y, -z),
    "+x": lambda x, y, z: (z, y, -x),
    "-x": lambda x, y, z: (-z, y, x),
}


def default_view_direction(front: str) -> np.ndarray:
    """The unit direction from the target to the eye of the default view of a model facing ``front``."""
    if front not in _TURNS:
        raise ShadeError(f"front: {not_one_of(front, _TURNS)}")
    d = np.array(_TURNS[front](*DEFAULT_DIRECTION), dtype=np.float64)
    return d / np.linalg.norm(d)


def frame(scene: Scene, view: tuple[float, float] | None = None) -> None:
    """Point the camera at the scene's bounding sphere so it fills most of the view, at any scale.

    ``view``: (azimuth, elevation) in degrees of the eye seen from the centre (``--view``); None looks
    at the model's front (``scene.front``; for +Z the long-standing direction (0.35, 0.3, 1.0), azimuth
    ≈ 19.3°, elevation ≈ 15.9°; the same view turned about +Y for a model facing elsewhere). The camera's
    projection is kept: a perspective one is moved back until the sphere fits its field of view, an
    orthographic one gets an ``ortho_height`` that holds the sphere, intrinsics keep their pixels.
    """
    centre, radius = scene.bounding_sphere()
    # Too small to frame: float64 camera maths resolves about 1e-12 of the distance from the origin,
    # and float32 positions in the shader stop being normal numbers near 1e-38 (so keep far above it).
    distance = float(np.abs(centre).max())
    smallest = max(1e-30, 1e-12 * distance)
    if not radius >= smallest:
        raise ShadeError(
            f"the scene is too small to frame: {2 * radius:.3g} across at {distance:.3g} from the origin "
            f"(at least {2 * smallest:.3g} there); scale it up"
        )
    cam = scene.camera
    # The narrower of the vertical and horizontal fields of view: a portrait image must not crop the sides.
    w, h = scene.size
    fov = math.degrees(2.0 * math.atan(math.tan(math.radians(cam.fov_y) / 2.0) * min(1.0, w / h)))
    if cam.has_intrinsics:  # the narrower of the two fields of view the intrinsics give
        w, h = cam.intrinsics_size or scene.size
        fov = math.degrees(2.0 * math.atan(min(w / (2.0 * cam.fx), h / (2.0 * cam.fy))))
    dist = radius / math.sin(math.radians(fov) / 2.0) * 1.05
    if view is None:
        direction, up = default_view_direction(scene.front), np.array([0, 1.0, 0])
    else:
        direction, up = view_direction(*view)
    scene.camera = replace(
        cam,
        eye=tuple(centre + direction * dist),
        target=tuple(centre),
        up=tuple(up),
        near=max(dist - radius, dist * 1e-3) * 0.5,
        far=(dist + radius) * 2.0,
        ortho_height=2.1 * radius * max(1.0, scene.size[1] / scene.size[0]),
    )
    scene.framing = (view, scene.camera)


def frame_for_size(scene: Scene, size: tuple[int, int]) -> None:
    """Render ``scene`` at ``size``: a scene framed to fit its bounds is framed again for that aspect
    (same view direction), so a portrait or panoramic image holds the whole mesh; others keep their camera."""
    # Only while the camera is still the one framing made: a camera set since is the caller's.
    if scene.framing is not None and scene.framing[1] == scene.camera and tuple(size) != tuple(scene.size):
        scene.size = (int(size[0]), int(size[1]))
        frame(scene, scene.framing[0])


def fit_depth_range(scene: Scene) -> None:
    """Widen the camera's near and far planes (never narrow them) until the scene's bounding sphere lies
    between them, seen from the camera's eye: after ``--eye``/``--target`` moved it, the planes the framing
    chose may cut the mesh away (a silently empty image)."""
    if not scene.drawables():
        return
    centre, radius = scene.bounding_sphere()
    cam = scene.camera
    dist = float(np.linalg.norm(np.asarray(cam.eye, dtype=np.float64) - centre))
    far = max(cam.far, (dist + radius) * 1.05)
    # Inside the sphere the nearest surface can be arbitrarily close: reversed Z keeps a tiny near precise.
    nearest = dist - radius if dist > radius else 1e-4 * max(radius, 1e-12)
    near = min(cam.near, max(nearest * 0.5, far * 1e-7))
    if (near, far) != (cam.near, cam.far):
        scene.camera = replace(cam, near=near, far=far)
