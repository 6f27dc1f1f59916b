"""Depth, normals and ids of one frame against independent references: the analytic depth and normal of
a sphere (float64 ray casting: error at the tessellation's level), a plane the mesh represents exactly
(float32 level, far from the camera too), ids per node; and colour unchanged by asking for them."""

import numpy as np
import pytest
from conftest import ROOT

import renderer as shade
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen import Offscreen
from renderer.gpu.offscreen_render import get_renderer, render_array, render_outputs
from renderer.io.scene_file import load_default_scene
from renderer.oracle.analytic import Surface, camera_rays, intersect
from renderer.scene import transforms
from renderer.scene.meshes import build_shape

SIZE = (128, 128)
CAMERAS = {
    "perspective": shade.Camera(eye=(0.6, 0.8, 3.0), near=0.5, far=10.0),
    "orthographic": shade.Camera(
        eye=(0.6, 0.8, 3.0), projection="orthographic", ortho_height=2.6, near=0.5, far=10.0
    ),
    "intrinsics": shade.Camera.from_pose(
        np.array([[1.0, 0, 0, 0.1], [0, -1, 0, 0.05], [0, 0, -1, 3.2], [0, 0, 0, 1]]),
        fx=110.0, fy=115.0, cx=60.0, cy=66.5, intrinsics_size=SIZE, near=0.5, far=10.0,
    ),
}  # fmt: skip


def _sphere_scene(camera, subdivisions=4, world_from_model=None):
    scene = shade.Scene(camera=camera, lights=[shade.DirectionalLight((0.3, -1.0, -0.5))])
    node = scene.add(shade.Node("sphere", build_shape("icosphere", {"subdivisions": subdivisions})))
    if world_from_model is not None:
        node.matrix = world_from_model
    return scene


def _sagitta(mesh) -> float:
    """How far the flat triangles sink below the unit sphere: 1 − the nearest face plane's distance."""
    tri = mesh.positions[mesh.faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return 1.0 - float(np.abs(np.sum(n * tri[:, 0], axis=1)).min())


def _analytic(camera, surface=None):
    surface = surface or Surface("sphere", np.eye(4), "sphere")
    dirs, origins = camera_rays(camera, SIZE)
    p, n, hit = intersect(surface, origins, dirs)
    depth = np.where(hit, np.sum((p - origins) * camera.forward(), axis=-1), 0.0)
    facing = -np.sum(np.nan_to_num(n) * dirs, axis=-1)  # cos of the angle between ray and normal
    return depth, n, hit, facing


@pytest.mark.parametrize("camera", list(CAMERAS))
def test_sphere_depth_is_the_analytic_depth_at_the_tessellations_error(camera):
    cam = CAMERAS[camera]
    scene = _sphere_scene(cam)
    depth, _n, hit, facing = _analytic(cam)
    got, alpha = shade.render(scene, SIZE, outputs=("depth", "color"))
    got_alpha = alpha[..., 3]
    assert got.dtype == np.float32 and got.shape == (SIZE[1], SIZE[0])
    assert (got[got_alpha == 0] == 0).all() and (got[got_alpha > 0] > 0).all()  # 0 exactly where uncovered
    both = hit & (got > 0) & (facing > 0.3)  # away from the silhouette, where the sagitta tilts into depth
    err = np.abs(got - depth)[both]
    sag = _sagitta(scene.roots[0].mesh)  # 1.1e-3 at 4 subdivisions
    # The polyhedron lies within the sagitta of the sphere along the normal: along the ray at most
    # sagitta / cos(incidence) ≤ sagitta / 0.3. Measured: max 3.0·sagitta, rms 1.05·sagitta.
    assert err.max() < sag / 0.3
    assert np.sqrt(np.mean(err**2)) < 1.5 * sag
    # and at the tessellation's rate: four times the triangles, a quarter of the error.
    finer = shade.render(_sphere_scene(cam, 5), SIZE, outputs="depth")
    both5 = hit & (finer > 0) & (facing > 0.3)
    assert np.abs(finer - depth)[both5].max() < err.max() / 3.0


def test_depth_of_an_exact_plane_is_float32_exact_far_away():
    """A plane is what its two triangles are: depth equals the float64 ray-plane distance to float32
    rounding, 1000 units away as at 3 (no 0..1 depth-buffer reconstruction losing digits)."""
    for distance in (3.0, 1000.0):
        cam = shade.Camera(eye=(0.2, 0.3, distance), target=(0.0, 0.0, 0.0), near=0.1, far=1e4, fov_y=30.0)
        scene = shade.Scene(camera=cam, lights=[])
        tilt = transforms.rotate_xyz((60.0, 20.0, 0.0)) @ transforms.scale(distance * 2)
        scene.add(shade.Node("plane", build_shape("plane", {}), matrix=tilt))
        got = shade.render(scene, SIZE, outputs="depth")
        # The plane through the origin with normal n: t = (n·(0 − o)) / (n·d).
        n = transforms.normal_from_model(tilt)[:3, :3] @ [0.0, 1.0, 0.0]
        dirs, eye = camera_rays(cam, SIZE)
        t = -np.dot(n, eye) / (dirs @ n)
        expected = t * (dirs @ cam.forward())
        covered = got > 0
        assert covered.mean() > 0.3
        rel = np.abs(got - expected)[covered] / expected[covered]
        assert rel.max() < 2e-6, (distance, rel.max())  # measured 3.7e-7 (float32: 6e-8 per rounding)


@pytest.mark.parametrize("camera", list(CAMERAS))
def test_sphere_normals_are_the_shading_normals(camera):
    cam = CAMERAS[camera]
    scene = _sphere_scene(cam)
    _depth, exact, hit, facing = _analytic(cam)
    normals = {m: shade.render(scene, SIZE, model=m, outputs="normal") for m in ("flat", "gouraud", "phong")}
    covered = np.any(normals["phong"] != 0, axis=-1)
    both = hit & covered & (facing > 0.3)
    for n in normals.values():
        assert n.dtype == np.float32 and n.shape == (SIZE[1], SIZE[0], 3)
        assert (n[~covered] == 0).all()
        np.testing.assert_allclose(np.linalg.norm(n[covered], axis=-1), 1.0, atol=1e-6)
    # Gouraud and Phong shade with the same interpolated, renormalised vertex normal.
    np.testing.assert_allclose(normals["gouraud"], normals["phong"], atol=1e-6)
    angle = np.degrees(np.arccos(np.clip(np.sum(normals["phong"] * exact, axis=-1), -1, 1)))[both]
    assert angle.max() < 0.3  # measured 0.20° max, 0.06° rms at 4 subdivisions (5120 triangles)
    # Flat: the face normal, constant per triangle: within a face's angular radius of the true normal.
    mesh = scene.roots[0].mesh
    tri = mesh.positions[mesh.faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    face_radius = np.degrees(np.arccos(np.min(np.sum(fn[:, None] * tri, axis=-1))))  # ≈ 2.7°
    flat = normals["flat"][both]
    flat_angle = np.degrees(np.arccos(np.clip(np.sum(flat * exact[both], axis=-1), -1, 1)))
    assert flat_angle.max() < face_radius * 1.05
    nearest = np.abs(flat @ fn.T).max(axis=1)  # each flat normal is one of the face normals
    assert (nearest > 1 - 1e-6).all()


def test_normals_are_world_space_under_non_uniform_scale():
    """An ellipsoid (the unit sphere scaled 1.6, 0.7, 1): the normal matrix, checked against the
    analytic ellipsoid normal (the oracle takes it through the inverse transpose in float64)."""
    m = transforms.rotate_xyz((0.0, 30.0, 10.0)) @ transforms.scale((1.6, 0.7, 1.0))
    cam = CAMERAS["perspective"]
    scene = _sphere_scene(cam, 4, m)
    _d, exact, hit, facing = _analytic(cam, Surface("ellipsoid", m, "sphere"))
    n = shade.render(scene, SIZE, outputs="normal")
    both = hit & np.any(n != 0, axis=-1) & (facing > 0.3)
    angle = np.degrees(np.arccos(np.clip(np.sum(n * exact, axis=-1), -1, 1)))[both]
    assert angle.max() < 0.6  # measured 0.4°: the stretched triangles' interpolation error


def test_ids_name_the_node_in_drawable_order():
    scene = shade.Scene(camera=shade.Camera(eye=(0.0, 0.0, 8.0), near=1.0, far=20.0), lights=[])
    group = scene.add(shade.Node("group", translate=(-1.5, 0.0, 0.0)))  # no mesh: not drawable
    mesh = build_shape("icosphere", {"subdivisions": 2})
    a = group.add(shade.Node("a", mesh, scale=(0.5,) * 3))
    b = a.add(shade.Node("b", mesh, translate=(2.0, 1.0, 0.0)))  # child of a: after a
    c = scene.add(shade.Node("c", mesh, translate=(1.5, -1.2, 0.0), scale=(0.5,) * 3))
    order = [node for node, _ in scene.drawables()]
    assert order == [a, b, c]
    for model in ("flat", "gouraud", "phong"):
        ids, color = shade.render(scene, SIZE, model=model, outputs=("id", "color"))
        assert ids.dtype == np.int32
        assert ((ids == -1) == (color[..., 3] == 0)).all()  # −1 exactly where nothing is covered
        assert set(np.unique(ids)) == {-1, 0, 1, 2}
        for index, (node, world) in enumerate(scene.drawables()):
            u, v = np.round(scene.camera.project(world[:3, 3][None], SIZE)[0]).astype(int)
            assert ids[v, u] == index, (model, node.name)
    # A culled node keeps its index: the others' ids do not depend on what is in view.
    scene.camera = shade.Camera(eye=(1.5, -1.2, 3.0), target=(1.5, -1.2, 0.0), near=0.5, far=20.0, fov_y=20)
    ids = shade.render(scene, SIZE, outputs="id")
    assert set(np.unique(ids)) == {-1, 2}


@pytest.mark.parametrize("source", [None, "meshes/spot.obj"])  # spot is textured: those variants too
def test_colour_is_unchanged_by_asking_for_the_outputs(source):
    scene = shade.load(source if source is None else ROOT / source)
    for model, interpolation in ((None, None), ("flat", None), ("gouraud", None), ("gouraud", "linear")):
        plain = render_array(scene, (96, 64), model, interpolation)
        with_outputs = render_outputs(scene, (96, 64), model, interpolation)
        assert np.array_equal(plain, with_outputs["color"])
        assert ((with_outputs["depth"] > 0) == (plain[..., 3] > 0)).all()
    if source is not None:
        return
    scene = load_default_scene()
    # A plain frame uses no pipeline with extra targets (the variants are separate) and its pass has
    # one colour attachment; a frame with outputs uses only the variants.
    device = get_renderer().device
    plain_target, outputs_target = Offscreen(device, (32, 32)), Offscreen(device, (32, 32), outputs=True)
    assert plain_target.target.output_views == () and len(outputs_target.target.output_views) == 3
    stats = Renderer(device).render(scene, plain_target.target)
    assert stats.pipeline_keys and not any(k.variant.outputs for k in stats.pipeline_keys)
    stats = Renderer(device).render(scene, outputs_target.target)
    assert all(k.variant.outputs for k in stats.pipeline_keys)
    plain_target.destroy()
    outputs_target.destroy()


def test_outputs_refuse_msaa():
    with pytest.raises(shade.ShadeError, match="msaa=1 only"):
        shade.render(load_default_scene(), (16, 16), outputs=("color", "depth"), msaa=4)
