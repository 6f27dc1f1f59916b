"""Every camera against an independent reference: the OpenCV projection formula (matrices on the CPU and,
sub-pixel, the coverage centroid of a tiny sphere on the GPU), the pose mapping, the orthographic
silhouette radius H/ortho_height, --view's direction; and the one-line errors for bad cameras."""

import math

import numpy as np
import pytest

import renderer as shade
from renderer.errors import ShadeError
from renderer.io.scene_file import scene_from_dict
from renderer.oracle.analytic import Surface, camera_rays, intersect
from renderer.scene import transforms
from renderer.scene.camera import view_direction
from renderer.scene.framing import frame
from renderer.scene.meshes import build_shape

W, H = 160, 120
FX, FY, CX, CY = 150.0, 140.0, 70.3, 55.8


def _pose() -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = transforms.rotate_xyz((10.0, -25.0, 5.0))[:3, :3]
    m[:3, 3] = (0.3, -0.2, 4.0)
    return m


def _opencv(points, pose, fx=FX, fy=FY, cx=CX, cy=CY):
    """The formula from the OpenCV documentation, written out: camera = pose · world, u = fx·X/Z + cx."""
    pc = np.asarray(points, float) @ pose[:3, :3].T + pose[:3, 3]
    return np.stack([fx * pc[:, 0] / pc[:, 2] + cx, fy * pc[:, 1] / pc[:, 2] + cy], axis=1)


def _intrinsics_camera(**kw):
    return shade.Camera.from_pose(
        _pose(), fx=FX, fy=FY, cx=CX, cy=CY, intrinsics_size=(W, H), near=0.5, far=20, **kw
    )


def test_pose_maps_onto_the_look_along_minus_z_view():
    pose = _pose()
    cam = _intrinsics_camera()
    # view = diag(1, −1, −1) · camera: OpenCV's y down and z forward are shade's −y and −z.
    np.testing.assert_allclose(cam.view_from_world(), np.diag([1.0, -1.0, -1.0, 1.0]) @ pose, atol=1e-14)
    np.testing.assert_allclose(cam.eye, -pose[:3, :3].T @ pose[:3, 3], atol=1e-14)
    np.testing.assert_allclose(cam.forward(), pose[2, :3], atol=1e-14)  # OpenCV +z is the view direction


def test_intrinsics_project_points_by_the_opencv_formula():
    rng = np.random.default_rng(3)
    points = rng.uniform(-1.0, 1.0, (50, 3))
    cam = _intrinsics_camera()
    np.testing.assert_allclose(cam.project(points, (W, H)), _opencv(points, _pose()), atol=1e-9)
    # Rendered at twice the size, the same point lands on the same spot of the picture: (u + 0.5)·2 − 0.5.
    np.testing.assert_allclose(
        cam.project(points, (2 * W, 2 * H)), (_opencv(points, _pose()) + 0.5) * 2 - 0.5, atol=1e-9
    )
    # The analytic oracle's rays (built from fx, fy, cx, cy, not from the matrices) pass through them.
    dirs, eye = camera_rays(cam, (W, H))
    u, v = 37, 81
    d = dirs[v, u]
    p = eye + 3.0 * d
    np.testing.assert_allclose(_opencv(p[None], _pose())[0], (u, v), atol=1e-9)


def _tiny_sphere_scene(camera, centre, radius):
    scene = shade.Scene(camera=camera, lights=[], ambient=(1.0, 1.0, 1.0))
    mesh = build_shape("icosphere", {"subdivisions": 3})
    scene.add(shade.Node("dot", mesh, translate=tuple(centre), scale=(radius,) * 3,
                         material=shade.Material(emissive=(1.0, 1.0, 1.0))))  # fmt: skip
    return scene


@pytest.mark.parametrize("centre", [(0.0, 0.0, 0.0), (0.8, 0.5, 0.3), (-0.9, -0.4, -0.5)])
def test_a_tiny_sphere_lands_where_the_formula_says(centre):
    """Sub-pixel: the coverage centroid (4× MSAA) of a sphere ~2 px across is within 0.1 px of
    u = fx·X/Z + cx, v = fy·Y/Z + cy (measured: ≤ 0.05 px)."""
    scene = _tiny_sphere_scene(_intrinsics_camera(), centre, 0.06)
    alpha = shade.render(scene, (W, H), msaa=4)[..., 3]
    yy, xx = np.mgrid[0:H, 0:W]
    centroid = np.array([(alpha * xx).sum(), (alpha * yy).sum()]) / alpha.sum()
    expected = _opencv([centre], _pose())[0]
    assert np.abs(centroid - expected).max() < 0.1, (centroid, expected)


def test_orthographic_silhouette_radius_is_h_over_ortho_height():
    cam = shade.Camera(eye=(0.3, 0.5, 5.0), projection="orthographic", ortho_height=4.0, near=1.0, far=10.0)
    scene = _tiny_sphere_scene(cam, (0.0, 0.0, 0.0), 1.0)
    scene.roots[0].mesh = build_shape("icosphere", {"subdivisions": 5})
    size = (240, 200)
    alpha = shade.render(scene, size, msaa=4)[..., 3]
    radius = math.sqrt(alpha.sum() / math.pi)
    assert radius == pytest.approx(200 / 4.0, abs=0.1)  # measured 49.99 against 50
    # Centred on the image centre, whatever the eye's distance: a parallel projection.
    yy, xx = np.mgrid[0 : size[1], 0 : size[0]]
    centroid = np.array([(alpha * xx).sum(), (alpha * yy).sum()]) / alpha.sum()
    np.testing.assert_allclose(centroid, (119.5, 99.5), atol=0.05)
    # The oracle's parallel rays see the same disc.
    dirs, origins = camera_rays(cam, size)
    _, _, hit = intersect(Surface("s", np.eye(4), "sphere"), origins, dirs)
    assert math.sqrt(hit.sum() / math.pi) == pytest.approx(50.0, abs=0.5)


def test_orthographic_matrix_and_depth_mapping():
    m = transforms.orthographic_reversed_z(4.0, 2.0, 1.0, 11.0)
    assert (m @ [0, 0, -1.0, 1])[2] == pytest.approx(1.0)  # near → 1 (reversed Z, as perspective)
    assert (m @ [0, 0, -11.0, 1])[2] == pytest.approx(0.0, abs=1e-15)
    assert (m @ [4.0, 2.0, -5.0, 1])[:2] == pytest.approx([1.0, 1.0])  # half height 2, half width 4


def test_view_direction_azimuth_and_elevation():
    d, up = view_direction(0.0, 0.0)
    np.testing.assert_allclose(d, [0, 0, 1], atol=1e-15)  # from +Z
    d, _ = view_direction(90.0, 0.0)
    np.testing.assert_allclose(d, [1, 0, 0], atol=1e-15)  # toward +X
    d, up = view_direction(30.0, 90.0)
    np.testing.assert_allclose(d, [0, 1, 0], atol=1e-15)  # straight down from above: still defined
    assert abs(np.dot(d, up)) < 1e-15 and np.linalg.norm(up) == pytest.approx(1.0)
    for az, el in [(19.0, 15.0), (200.0, -40.0), (-75.0, 89.0)]:
        d, up = view_direction(az, el)
        assert abs(np.dot(d, up)) < 1e-12 and up[1] >= 0


def test_view_frames_the_bounds_from_that_direction():
    scene = shade.load(None)
    frame(scene, (90.0, 30.0))
    cam = scene.camera
    lo, hi = scene.bounds()
    offset = np.asarray(cam.eye) - (lo + hi) / 2
    np.testing.assert_allclose(offset / np.linalg.norm(offset), view_direction(90.0, 30.0)[0], atol=1e-12)
    # Every vertex projects inside the image.
    for node, world in scene.drawables():
        px = cam.project(transforms.transform_points(world, node.mesh.positions), (64, 64))
        assert (px > -0.5).all() and (px < 63.5).all()


def _scene(camera_toml: str, size="size = [64, 48]\n"):
    import tomllib

    return scene_from_dict(tomllib.loads(size + "[camera]\n" + camera_toml), "t.toml", base=None)


def test_scene_file_camera_keys():
    pose = _pose()
    rows = ", ".join("[" + ", ".join(repr(float(x)) for x in row) + "]" for row in pose)
    s = _scene(f"camera_from_world = [{rows}]\nfx = 150.0\nfy = 140.0\ncx = 70.3\ncy = 55.8\n")
    np.testing.assert_allclose(s.camera.view_from_world(), np.diag([1.0, -1, -1, 1]) @ pose, atol=1e-14)
    assert (s.camera.fx, s.camera.intrinsics_size) == (150.0, (64, 48))
    s = _scene('projection = "orthographic"\northo_height = 3.5\n')
    assert (s.camera.projection, s.camera.ortho_height) == ("orthographic", 3.5)


@pytest.mark.parametrize(
    ("camera", "message"),
    [
        ("camera_from_world = [[1,0,0,0],[0,1,0,0],[0,0,0,0],[0,0,0,1]]\n", "singular"),
        ("camera_from_world = [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n", "must be rigid"),
        ("camera_from_world = [[1,0,0],[0,1,0],[0,0,1]]\n", "must be 4×4"),
        ("fx = 0\nfy = 100\ncx = 32\ncy = 24\n", "camera.fx: must be positive"),
        ("fx = -5\nfy = 100\ncx = 32\ncy = 24\n", "camera.fx: must be positive"),
        ("fx = 100\nfy = 100\ncx = 32\n", "camera.cy: missing"),
        ('projection = "fisheye"\n', "camera.projection: must be one of perspective, orthographic"),
        ("ortho_height = 2\n", 'only with projection = "orthographic"'),
        ('projection = "orthographic"\northo_height = 0\n', "must be positive"),
        ('projection = "orthographic"\nfx = 1\nfy = 1\ncx = 1\ncy = 1\n', "not projection"),
        ("eye = [0, 0, 3]\ncamera_from_world = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n", "not both"),
    ],
)
def test_bad_cameras_are_one_line_errors(camera, message):
    with pytest.raises(ShadeError, match=message) as info:
        _scene(camera)
    assert "\n" not in str(info.value) and str(info.value).startswith("t.toml")


def test_intrinsics_need_the_scene_size():
    with pytest.raises(ShadeError, match="needs size"):
        _scene("fx = 100\nfy = 100\ncx = 32\ncy = 24\n", size="")


def test_api_camera_errors():
    with pytest.raises(ShadeError, match="singular"):
        shade.Camera.from_pose(np.diag([1.0, 1.0, 0.0, 1.0]))
    with pytest.raises(ShadeError, match="unknown projection 'fisheye'"):
        shade.Camera(projection="fisheye").validate()
    with pytest.raises(ShadeError, match="fx and fy must be positive"):
        shade.Camera(fx=-1.0, fy=1.0, cx=0.0, cy=0.0).validate()
