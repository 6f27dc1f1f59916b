"""Matrix conventions: look_at, reversed-Z perspective, Euler order, normal matrix (no GPU)."""

import itertools

import numpy as np
import pytest

from renderer.errors import ShadeError
from renderer.scene import transforms
from renderer.scene.camera import Camera


def _apply(m, p):
    h = m @ np.append(p, 1.0)
    return h[:3] / h[3]


def test_look_at_puts_eye_at_origin_and_target_on_minus_z():
    eye, target = np.array([3.0, 2.0, 5.0]), np.array([-1.0, 0.5, 0.0])
    m = transforms.look_at(eye, target, (0, 1, 0))
    np.testing.assert_allclose(_apply(m, eye), 0.0, atol=1e-12)
    t = _apply(m, target)
    np.testing.assert_allclose(t[:2], 0.0, atol=1e-12)
    assert t[2] == pytest.approx(-np.linalg.norm(target - eye))
    np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3), atol=1e-12)
    assert np.linalg.det(m[:3, :3]) == pytest.approx(1.0)  # right-handed, no mirror
    assert (m[:3, :3] @ [0, 1, 0])[1] > 0  # up stays up


def test_reversed_z_maps_near_to_one_and_far_to_zero():
    m = transforms.perspective_reversed_z(60.0, 2.0, 0.5, 50.0)
    assert _apply(m, [0, 0, -0.5])[2] == pytest.approx(1.0)
    assert _apply(m, [0, 0, -50.0])[2] == pytest.approx(0.0, abs=1e-15)
    zs = [_apply(m, [0, 0, -z])[2] for z in (0.6, 1, 5, 20, 49)]
    assert all(a > b for a, b in itertools.pairwise(zs))  # nearer is larger
    # The top of the vertical field of view lands on NDC y = 1; aspect scales x.
    top = np.tan(np.radians(30.0)) * 10.0
    assert _apply(m, [0, top, -10.0])[1] == pytest.approx(1.0)
    assert _apply(m, [2 * top, 0, -10.0])[0] == pytest.approx(1.0)


def test_euler_order_is_x_then_y_then_z():
    r = transforms.rotate_xyz((90, 90, 0))
    # X by 90 takes +Y to +Z; then Y by 90 takes +Z to +X.
    np.testing.assert_allclose(r[:3, :3] @ [0, 1, 0], [1, 0, 0], atol=1e-12)


def test_trs_scales_then_rotates_then_translates():
    m = transforms.trs((1, 2, 3), (0, 0, 90), (2, 1, 1))
    np.testing.assert_allclose(_apply(m, [1, 0, 0]), [1, 4, 3], atol=1e-12)


def test_normal_matrix_keeps_normals_perpendicular_under_nonuniform_scale():
    m = transforms.trs((0, 0, 0), (20, 30, 40), (1.0, 1.8, 0.6))
    rng = np.random.default_rng(1)
    for _ in range(20):
        tangent, normal = rng.normal(size=3), None
        normal = np.cross(tangent, rng.normal(size=3))
        t_world = m[:3, :3] @ tangent
        n_world = transforms.normal_from_model(m)[:3, :3] @ normal
        assert abs(np.dot(t_world, n_world)) < 1e-12 * np.linalg.norm(t_world) * np.linalg.norm(n_world) * 10


def test_singular_transform_is_a_clear_error():
    with pytest.raises(ShadeError, match="singular"):
        transforms.normal_from_model(transforms.scale((1, 0, 1)))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"eye": (0, 0, 0), "target": (0, 0, 0)}, "same point"), ({"up": (0, 0, -1)}, "parallel"),
     ({"near": 0.0}, "near"), ({"near": 5.0, "far": 1.0}, "near"), ({"fov_y": 180.0}, "fov_y")],
)  # fmt: skip
def test_bad_cameras_are_rejected(kwargs, message):
    cam = Camera(**kwargs)
    with pytest.raises(ShadeError, match=message):
        cam.clip_from_world(1.0)


def test_camera_relative_projection_equals_absolute():
    cam = Camera(eye=(1e6 + 0.3, -2e5, 4e5), target=(1e6, -2e5 + 1, 4e5 - 3), fov_y=45, near=0.1, far=100)
    p = np.array([1e6 + 0.5, -2e5 + 0.5, 4e5 - 2.0])
    a = _apply(cam.clip_from_world(1.5), p)
    b = _apply(cam.clip_from_rel(1.5), p - np.asarray(cam.eye))
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)


def test_cross3_is_np_cross_bit_for_bit():
    # look_at's cross products: the same float64 operations as np.cross, so every matrix (and image) stays.
    rng = np.random.default_rng(3)
    for scale in (1e-300, 1e-8, 1.0, 1e8, 1e300):
        a, b = rng.standard_normal((500, 3)) * scale, rng.standard_normal((500, 3))
        for x, y in zip(a, b, strict=True):
            assert transforms.cross3(x, y).tobytes() == np.cross(x, y).tobytes()
    z = np.array([0.0, -0.0, 1.0])
    assert transforms.cross3(z, -z).tobytes() == np.cross(z, -z).tobytes()  # signs of zeros too


def test_a_cameras_view_is_worked_out_again_after_any_change():
    camera = Camera(eye=(1.0, 2.0, 5.0))
    first = camera.view_from_world()
    assert first.tobytes() == transforms.look_at(camera.eye, camera.target, camera.up).tobytes()
    first[0, 0] = 99.0  # the caller's own copy: the kept one is untouched
    assert camera.view_from_world()[0, 0] != 99.0
    for name, value in (("eye", (-3.0, 1.0, 2.0)), ("target", (0.5, 0.0, 0.0)), ("up", (1.0, 1.0, 0.0))):
        setattr(camera, name, value)
        expected = transforms.look_at(camera.eye, camera.target, camera.up)
        assert camera.view_from_world().tobytes() == expected.tobytes()
        assert -camera.forward() @ (np.asarray(camera.target) - camera.eye) < 0  # looks at the target
    camera.eye = camera.target  # the check works it out anew, never from what was kept
    with pytest.raises(ShadeError, match="same point"):
        camera.validate()


def _orbit_with_np_cross(camera: Camera, yaw: float, pitch: float) -> tuple:
    """orbit as it was written with np.cross: the reference its cross3 must equal bit for bit."""
    import math

    def rotate(v, axis, degrees):
        a = math.radians(degrees)
        return v * math.cos(a) + np.cross(axis, v) * math.sin(a) + axis * np.dot(axis, v) * (1 - math.cos(a))

    eye, target = np.asarray(camera.eye, float), np.asarray(camera.target, float)
    up = np.asarray(camera.up, float) / np.linalg.norm(camera.up)
    d = rotate(eye - target, up, yaw)
    r = float(np.linalg.norm(d))
    elevation = math.degrees(math.asin(max(-1.0, min(1.0, float(np.dot(d, up)) / r))))
    p = max(-89.0 - elevation, min(89.0 - elevation, pitch))
    right = np.cross(d, up)
    if np.linalg.norm(right) > 1e-12:
        d = rotate(d, right / np.linalg.norm(right), p)
    return tuple(target + d)


def test_orbit_turns_the_eye_as_with_np_cross_bit_for_bit():
    # A turntable's frames are its orbit's eyes: the same bits, so every frame's PNG stays.
    from renderer.scene.orbit import orbit

    rng = np.random.default_rng(11)
    cameras = [
        Camera(eye=(0.3, 0.4, 3.0)),
        Camera(eye=(1e5, -2.0, 7.0), target=(1e5, 0.5, 0.0), up=(0.1, 1.0, -0.2)),
    ]
    for camera in cameras:
        for yaw, pitch in [(0.0, 0.0), (360.0 * 17 / 64, 0.0), (-90.0, 30.0), (45.0, 95.0)] + [
            tuple(x) for x in rng.uniform(-400, 400, (40, 2))
        ]:
            got = np.asarray(orbit(camera, yaw, pitch).eye)
            assert got.tobytes() == np.asarray(_orbit_with_np_cross(camera, yaw, pitch)).tobytes()
