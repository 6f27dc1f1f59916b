"""4×4 affine and projective matrices in float64, named ``x_from_y`` so products read right to left.

Conventions (also in the README): right-handed world, column vectors (``p_world = world_from_model @ p``),
camera looking along −Z in view space, WebGPU clip depth 0..1 with *reversed* Z (near → 1, far → 0),
which spreads float32 depth precision evenly over distance.
"""

import numpy as np

from renderer.errors import ShadeError
from renderer.scene.checks import Interval

# The vertical field of view of a perspective camera (the scene file's fov_y, --fov, a job's fov).
FOV_Y = Interval(0.01, 179.0, unit="degrees")


def translate(t) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = np.asarray(t, dtype=np.float64)
    return m


def scale(s) -> np.ndarray:
    s = np.broadcast_to(np.asarray(s, dtype=np.float64), (3,))
    return np.diag([s[0], s[1], s[2], 1.0])


def rotate_xyz(degrees) -> np.ndarray:
    """Euler rotation in degrees applied about X first, then Y, then Z (``Rz @ Ry @ Rx``)."""
    ax, ay, az = np.radians(np.asarray(degrees, dtype=np.float64))
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    return m


def trs(t, r_degrees, s) -> np.ndarray:
    """Local transform: scale, then rotate, then translate."""
    if tuple(r_degrees) == (0.0, 0.0, 0.0) and tuple(s) == (1.0, 1.0, 1.0):
        return translate(t)  # the common case, without two matrix products (large hierarchies)
    return translate(t) @ rotate_xyz(r_degrees) @ scale(s)


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, the same float64 operations in the same order (a1·b2 − a2·b1, …, each
    product rounded, then the difference: bit for bit np.cross's), without its generic axis handling,
    which cost 20 µs a call here (a camera's ``look_at`` made two, every view)."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def look_at(eye, target, up) -> np.ndarray:
    """``view_from_world`` for a camera at ``eye`` looking at ``target``; view space looks along −Z."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (eye, target, up))
    forward = target - eye
    if not (np.isfinite(eye).all() and np.isfinite(target).all() and np.isfinite(up).all()):
        raise ShadeError("camera: eye, target and up must be finite")
    with np.errstate(over="ignore"):
        dist = np.linalg.norm(forward)
    if not np.isfinite(dist):
        raise ShadeError("camera: eye and target are too far apart for float64")
    if not dist > 0.0:
        raise ShadeError("camera: eye and target are the same point")
    forward /= dist
    right = cross3(forward, up)
    rn = np.linalg.norm(right)
    if not rn > 1e-12 * max(1.0, np.linalg.norm(up)):
        raise ShadeError("camera: up is parallel to the viewing direction (or zero)")
    right /= rn
    true_up = cross3(right, forward)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = right, true_up, -forward
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def perspective_reversed_z(fov_y_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """``clip_from_view``: view z = −near maps to depth 1, z = −far to depth 0 (depth test ``greater``)."""
    if fov_y_degrees not in FOV_Y:
        raise ShadeError(f"camera: fov_y must be in {FOV_Y}, got {fov_y_degrees}")
    if not (0.0 < near < far and np.isfinite(far) and far / near < 1e15):
        raise ShadeError(f"camera: need 0 < near < far, far/near < 1e15, got near={near}, far={far}")
    f = 1.0 / np.tan(np.radians(fov_y_degrees) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0] = f / aspect
    m[1, 1] = f
    # z_clip = a·z + b, w_clip = −z; depth = z_clip / w_clip is 1 at z = −near and 0 at z = −far.
    m[2, 2] = near / (far - near)
    m[2, 3] = near * far / (far - near)
    m[3, 2] = -1.0
    return m


def perspective_standard_z(fov_y_degrees: float, aspect: float, near: float, far: float) -> np.ndarray:
    """The conventional mapping (near → 0, far → 1, depth test ``less``), kept to measure reversed Z."""
    m = perspective_reversed_z(fov_y_degrees, aspect, near, far)
    m[2, 2] = -far / (far - near)
    m[2, 3] = -near * far / (far - near)
    return m


def normal_from_model(world_from_model: np.ndarray) -> np.ndarray:
    """Inverse-transpose of the upper 3×3, so normals stay perpendicular under non-uniform scale.

    Returned as a 4×4 (upper-left block) so the GPU struct needs no mat3x3 padding.
    """
    a = world_from_model[:3, :3]
    det = np.linalg.det(a)
    if not np.isfinite(det) or abs(det) < 1e-300:
        raise ShadeError("transform is singular (a scale of 0 on some axis?): normals are undefined")
    m = np.eye(4)
    m[:3, :3] = np.linalg.inv(a).T
    return m


def transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Apply an affine 4×4 to (n, 3) points."""
    return p @ m[:3, :3].T + m[:3, 3]


def place_sphere(world: np.ndarray, centre: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """A model-space bounding sphere placed by ``world``: the centre transformed, the radius times the
    largest stretch (the sphere the cull test uses, natively and on the web page)."""
    return transform_points(world, centre[None])[0], radius * float(np.linalg.norm(world[:3, :3], ord=2))


def place_spheres(worlds: np.ndarray, centres: np.ndarray, radii) -> tuple[np.ndarray, np.ndarray]:
    """``place_sphere`` for (n, 4, 4) stacked matrices and (n, 3) centres: NumPy works them out with the
    same BLAS and LAPACK call per matrix as one at a time, so the same bits (test_many_nodes_load)."""
    linear = worlds[:, :3, :3]
    where = np.matmul(np.asarray(centres)[:, None, :], linear.transpose(0, 2, 1))[:, 0] + worlds[:, :3, 3]
    return where, radii * np.linalg.norm(linear, ord=2, axis=(1, 2))


def orthographic_reversed_z(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """``clip_from_view`` of a parallel projection whose view is ``height`` world units tall: view z = −near
    maps to depth 1, z = −far to depth 0 (as the perspective one); w stays 1."""
    if not (np.isfinite(height) and height > 0.0):
        raise ShadeError(f"camera: ortho_height must be a positive number, got {height}")
    if not (0.0 < near < far and np.isfinite(far)):
        raise ShadeError(f"camera: need 0 < near < far, got near={near}, far={far}")
    m = np.eye(4)
    m[0, 0] = 2.0 / (height * aspect)
    m[1, 1] = 2.0 / height
    m[2, 2] = 1.0 / (far - near)
    m[2, 3] = far / (far - near)
    return m


def orthographic_standard_z(height: float, aspect: float, near: float, far: float) -> np.ndarray:
    """The conventional orthographic depth (near → 0, far → 1)."""
    m = orthographic_reversed_z(height, aspect, near, far)
    m[2, 2] = -1.0 / (far - near)
    m[2, 3] = -near / (far - near)
    return m


def intrinsics_reversed_z(
    fx: float, fy: float, cx: float, cy: float, size: tuple[int, int], near: float, far: float
) -> np.ndarray:
    """``clip_from_view`` of an OpenCV pinhole (pixels; u = fx·X/Z + cx with u = 0 at the centre of the
    leftmost pixel column, v = fy·Y/Z + cy with v = 0 at the centre of the top row) for an image of ``size``.

    OpenCV's camera axes are x right, y down, z forward; shade's view space is x right, y up, looking along
    −Z, so X = x, Y = −y, Z = −z. Pixel u spans NDC x from −1 (the left edge, u = −0.5) to +1 (the right
    edge, u = W − 0.5): x_ndc = 2(u + 0.5)/W − 1, and y_ndc = 1 − 2(v + 0.5)/H (row 0 at the top).
    """
    w, h = size
    if not (fx > 0 and fy > 0 and np.isfinite(fx) and np.isfinite(fy)):
        raise ShadeError(f"camera: fx and fy must be positive, got fx={fx}, fy={fy}")
    if not (np.isfinite(cx) and np.isfinite(cy)):
        raise ShadeError(f"camera: cx and cy must be finite, got cx={cx}, cy={cy}")
    m = perspective_reversed_z(40.0, 1.0, near, far)  # depth rows only; x and y are set below
    m[0, 0] = 2.0 * fx / w
    m[0, 2] = 1.0 - 2.0 * (cx + 0.5) / w  # times w_clip = −z = Z
    m[1, 1] = 2.0 * fy / h
    m[1, 2] = -(1.0 - 2.0 * (cy + 0.5) / h)
    return m


VIEW_FROM_OPENCV = np.diag([1.0, -1.0, -1.0, 1.0])  # OpenCV camera axes → shade view axes (its own inverse)


def check_pose(camera_from_world) -> np.ndarray:
    """A 4×4 rigid ``camera_from_world`` (rotation + translation, bottom row 0 0 0 1) as float64, or an
    error naming what is wrong with it."""
    try:
        m = np.array(camera_from_world, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShadeError("camera: camera_from_world must be a 4×4 matrix of numbers") from None
    if m.shape != (4, 4):
        raise ShadeError(f"camera: camera_from_world must be 4×4 (four rows of four), got shape {m.shape}")
    if not np.isfinite(m).all():
        raise ShadeError("camera: camera_from_world has non-finite entries")
    r = m[:3, :3]
    if abs(np.linalg.det(r)) < 1e-9:
        raise ShadeError("camera: camera_from_world is singular (its 3×3 rotation part has determinant 0)")
    if not np.allclose(m[3], [0.0, 0.0, 0.0, 1.0], atol=1e-12):
        raise ShadeError(f"camera: camera_from_world's last row must be 0 0 0 1, got {m[3].tolist()}")
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-6) or np.linalg.det(r) < 0:
        raise ShadeError(
            "camera: camera_from_world must be rigid (an orthonormal rotation with determinant +1 and a "
            "translation); it has scale, shear or a mirror"
        )
    return m
