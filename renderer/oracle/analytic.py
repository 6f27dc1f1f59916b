"""Exact images of analytic surfaces: float64 ray casting per pixel centre, the same lighting equation
evaluated with the exact point and normal. The ground truth the accuracy benchmark measures against;
it shares no code with the GPU path (camera rays come straight from the camera's parameters).

Surfaces: the unit sphere, a torus (major radius 1, minor 0.35, around Y: the default ``torus`` shape)
and an ellipsoid (the unit sphere under a non-uniform scale: curvature varies over the surface). Each is
placed by a ``world_from_model`` matrix; the ray is taken into model space, intersected there, and the
hit point and normal are taken back (normals by the inverse transpose).
"""

from dataclasses import dataclass

import numpy as np

from renderer.oracle import reference
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.materials import Material


@dataclass
class Surface:
    name: str
    world_from_model: np.ndarray
    kind: str  # "sphere" (unit sphere in model space) or "torus"
    major_radius: float = 1.0
    minor_radius: float = 0.35


def camera_rays(camera: Camera, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Unit world-space directions (H, W, 3) through every pixel centre, and the ray origins: the eye (3,)
    for a perspective camera, one point per pixel (H, W, 3) on the eye's plane for an orthographic one.

    Built from the camera's own parameters (fov_y, the OpenCV intrinsics, ortho_height), not from the
    projection matrices the GPU is given, so it checks them independently."""
    w, h = size
    x_ndc = (np.arange(w) + 0.5) / w * 2.0 - 1.0
    y_ndc = 1.0 - (np.arange(h) + 0.5) / h * 2.0  # row 0 at the top
    world_from_view = np.linalg.inv(camera.view_from_world())
    eye = np.asarray(camera.eye, dtype=np.float64)
    if camera.projection == "orthographic":
        xx, yy = np.meshgrid(x_ndc * camera.ortho_height / 2.0 * (w / h), y_ndc * camera.ortho_height / 2.0)
        offsets = np.stack([xx, yy, np.zeros_like(xx)], axis=-1) @ world_from_view[:3, :3].T
        d = np.broadcast_to(-world_from_view[:3, 2], offsets.shape).copy()
        return d, eye + offsets
    if camera.has_intrinsics:
        # OpenCV: pixel (u, v) sees the camera-space direction ((u − cx)/fx, (v − cy)/fy, 1); shade's view
        # axes are (x, −y, −z) of it. Intrinsics given for another image size scale with the image.
        w0, h0 = camera.intrinsics_size or size
        fx, fy = camera.fx * w / w0, camera.fy * h / h0
        cx, cy = (camera.cx + 0.5) * w / w0 - 0.5, (camera.cy + 0.5) * h / h0 - 0.5
        uu, vv = np.meshgrid((np.arange(w) - cx) / fx, (np.arange(h) - cy) / fy)
        d_view = np.stack([uu, -vv, -np.ones_like(uu)], axis=-1)
    else:
        tan_half = np.tan(np.radians(camera.fov_y) / 2.0)
        xx, yy = np.meshgrid(x_ndc * tan_half * (w / h), y_ndc * tan_half)
        d_view = np.stack([xx, yy, -np.ones_like(xx)], axis=-1)
    d = d_view @ world_from_view[:3, :3].T
    return d / np.linalg.norm(d, axis=-1, keepdims=True), eye


def _intersect_unit_sphere(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Nearest t > 0 with |o + t·d| = 1 (d need not be unit), NaN on a miss. Stable quadratic roots."""
    a = np.sum(d * d, axis=-1)
    b = np.sum(o * d, axis=-1)
    c = np.sum(o * o, axis=-1) - 1.0
    disc = b * b - a * c
    hit = disc >= 0
    sq = np.sqrt(np.where(hit, disc, 0.0))
    q = -(b + np.copysign(sq, b))  # avoids cancellation (Numerical Recipes §5.6)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = q / a, c / q
    t_near = np.minimum(t1, t2)
    t_far = np.maximum(t1, t2)
    t = np.where(t_near > 0, t_near, t_far)
    return np.where(hit & (t > 0), t, np.nan)


def _torus_sdf(p: np.ndarray, big_r: float, small_r: float) -> np.ndarray:
    q = np.hypot(np.hypot(p[..., 0], p[..., 2]) - big_r, p[..., 1])
    return q - small_r


def _torus_normal(p: np.ndarray, big_r: float) -> np.ndarray:
    ring = np.hypot(p[..., 0], p[..., 2])
    centre = np.stack([p[..., 0] / ring * big_r, np.zeros_like(ring), p[..., 2] / ring * big_r], axis=-1)
    n = p - centre
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _intersect_torus(o: np.ndarray, d: np.ndarray, big_r: float, small_r: float) -> np.ndarray:
    """Sphere tracing on the exact distance function, then Newton steps on it; unit d; NaN on a miss."""
    bound = big_r + small_r
    t_enter = _intersect_unit_sphere(o / bound, d / bound)  # the bounding sphere
    t = np.where(np.isfinite(t_enter), t_enter, np.inf)
    # Start where the ray enters the bounding sphere (or at the origin if inside it).
    t = np.where(np.sum(o * o, axis=-1) < bound * bound, 0.0, t)
    t_max = np.linalg.norm(o, axis=-1) + bound
    entered = np.isfinite(t)
    shape = t.shape
    t, o, d, t_max = t.reshape(-1), o.reshape(-1, 3), d.reshape(-1, 3), t_max.reshape(-1)
    live = np.flatnonzero(np.isfinite(t))  # march only the rays still travelling: most finish early
    t = np.where(np.isfinite(t), t, 0.0)
    for _ in range(400):
        dist = _torus_sdf(o[live] + t[live, None] * d[live], big_r, small_r)
        t[live] += dist
        live = live[(dist > 1e-13) & (t[live] < t_max[live])]
        if not len(live):
            break
    t, o, d, t_max = t.reshape(shape), o.reshape(*shape, 3), d.reshape(*shape, 3), t_max.reshape(shape)
    p = o + t[..., None] * d
    dist = _torus_sdf(p, big_r, small_r)
    for _ in range(3):  # Newton on f(t) = sdf(o + t d): f' = ∇sdf · d
        grad = _torus_normal(p, big_r)
        slope = np.sum(grad * d, axis=-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(np.abs(slope) > 1e-3, t - dist / slope, t)
        p = o + t[..., None] * d
        dist = _torus_sdf(p, big_r, small_r)
    return np.where(entered & (np.abs(dist) < 1e-9) & (t > 0) & (t < t_max), t, np.nan)


def intersect(surface: Surface, origin: np.ndarray, dirs: np.ndarray):
    """World hit points, world unit normals and a hit mask for rays from ``origin`` (one point, or one
    per ray) along ``dirs``."""
    model_from_world = np.linalg.inv(surface.world_from_model)
    o = np.asarray(origin, dtype=np.float64) @ model_from_world[:3, :3].T + model_from_world[:3, 3]
    d = dirs @ model_from_world[:3, :3].T  # not unit under a non-uniform scale
    o = np.broadcast_to(o, d.shape)
    if surface.kind == "sphere":
        t = _intersect_unit_sphere(o, d)
        p_model = o + np.nan_to_num(t)[..., None] * d
        n_model = p_model
    else:
        scale = np.linalg.norm(d, axis=-1, keepdims=True)  # rigid placements only: distances preserved
        t = _intersect_torus(o, d / scale, surface.major_radius, surface.minor_radius) / scale[..., 0]
        p_model = o + np.nan_to_num(t)[..., None] * d
        n_model = _torus_normal(p_model, surface.major_radius)
    hit = np.isfinite(t)
    p_world = transforms.transform_points(surface.world_from_model, p_model.reshape(-1, 3)).reshape(d.shape)
    n_world = n_model @ transforms.normal_from_model(surface.world_from_model)[:3, :3].T
    with np.errstate(invalid="ignore"):
        n_world = n_world / np.linalg.norm(n_world, axis=-1, keepdims=True)
    return p_world, n_world, hit


def exact_image(
    surface: Surface, camera: Camera, size: tuple[int, int], material: Material, lights, ambient, background
) -> np.ndarray:
    """(H, W, 4) float64: exact colour where the ray hits the surface (alpha 1), background elsewhere."""
    dirs, origin = camera_rays(camera, size)
    p, n, hit = intersect(surface, origin, dirs)
    out = np.zeros((size[1], size[0], 4))
    out[..., :3] = background
    out[hit, :3] = reference.shade(p[hit], n[hit], camera.eye, material, lights, ambient)
    out[hit, 3] = 1.0
    return out
