"""The GPU computes exactly the lighting equation where each model says it should (float32 tolerance).

Reference: float64 NumPy (renderer.oracle.reference) over an independent float64 rasterizer
(raster_reference), compared on the rgba32float output at every pixel centre at least one pixel
inside its triangle.
"""

import numpy as np
import pytest

from renderer.gpu.offscreen_render import render_array
from renderer.oracle import reference
from renderer.oracle.raster_reference import rasterize
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import build_shape, make_mesh
from renderer.scene.scene import Node, Scene

SIZE = (160, 120)
TOL = 1e-5  # float32 arithmetic on colours of order 1; measured max 1.9e-6 (Phong) on lavapipe


def _scene() -> Scene:
    scene = Scene(
        camera=Camera(eye=(0.4, 0.9, 3.2), target=(0.0, 0.0, 0.0), fov_y=50.0, near=0.5, far=20.0),
        lights=[
            PointLight(position=(1.2, 1.5, 1.6), color=(1.0, 0.9, 0.8), attenuation=(0.6, 0.25, 0.08)),
            DirectionalLight(direction=(-0.3, -1.0, -0.4), color=(0.2, 0.25, 0.3)),
        ],
        ambient=(0.05, 0.06, 0.07),
    )
    material = Material(
        emissive=(0.01, 0.0, 0.02), ambient=(1.0, 0.9, 0.8), diffuse=(0.6, 0.4, 0.3),
        specular=(0.5, 0.6, 0.7), shininess=24.0,
    )  # fmt: skip
    ball = build_shape("icosphere", {"subdivisions": 1}, "analytic")
    scene.add(Node("ball", ball, translate=(0.3, 0.1, -0.2), rotate=(10, 25, 0), scale=(0.9, 1.1, 0.8),
                   material=material))  # fmt: skip
    # A big tilted quad seen at a grazing angle: strong perspective, so perspective ≠ linear interpolation.
    quad_p = np.array([[-2.0, 0, -2.5], [2.0, 0, -2.5], [2.0, 0, 1.2], [-2.0, 0, 1.2]])
    quad_n = np.array([[0.3, 1, 0.2], [-0.2, 1, 0.1], [0.1, 1, -0.3], [-0.3, 1, -0.1]])
    quad_n /= np.linalg.norm(quad_n, axis=1, keepdims=True)
    quad = make_mesh(quad_p, np.array([[0, 2, 1], [0, 3, 2]]), quad_n, "quad")
    scene.add(Node("floor", quad, translate=(0, -1.0, 0), rotate=(8, 0, 0), material=material))
    return scene


def _world_triangles(scene: Scene):
    """World positions, world unit normals (per corner) and node of every triangle, in draw order."""
    pos, nrm, mats = [], [], []
    for node, world in scene.drawables():
        p = transforms.transform_points(world, node.mesh.positions)
        n = node.mesh.normals @ transforms.normal_from_model(world)[:3, :3].T
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        pos.append(p[node.mesh.faces])
        nrm.append(n[node.mesh.faces])
        mats += [node.material] * len(node.mesh.faces)
    return np.concatenate(pos), np.concatenate(nrm), mats


@pytest.fixture(scope="module")
def setup():
    scene = _scene()
    pos, nrm, mats = _world_triangles(scene)
    clip_from_world = scene.camera.clip_from_world(SIZE[0] / SIZE[1])
    clip = np.concatenate([pos, np.ones((*pos.shape[:2], 1))], axis=-1) @ clip_from_world.T
    raster = rasterize(clip, SIZE)
    assert len(set(map(id, mats))) == 1  # one material keeps the reference vectorised
    return scene, pos, nrm, mats[0], raster


def _shade(scene, material, p, n):
    return reference.shade(p, n, scene.camera.eye, material, scene.lights, scene.ambient)


def _interior(raster, margin=1.0):
    return (raster.tri >= 0) & (raster.margin >= margin)


def _compare(gpu: np.ndarray, expected: np.ndarray, mask: np.ndarray):
    assert mask.sum() > 3000, "the test scene should cover many interior pixels"
    err = np.abs(gpu[..., :3][mask] - expected[mask])
    print(f"max abs error {err.max():.2e} over {mask.sum()} pixels")
    assert np.isfinite(gpu).all()
    assert err.max() < TOL, f"max error {err.max():.3g} at {np.unravel_index(err.argmax(), err.shape)}"
    assert (gpu[..., 3][mask] == 1.0).all()


def test_reference_raster_is_consistent(setup):
    _, _pos, _, _, raster = setup
    mask = raster.tri >= 0
    np.testing.assert_allclose(raster.bary_screen[mask].sum(-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(raster.bary_persp[mask].sum(-1), 1.0, atol=1e-12)
    assert (raster.bary_screen[mask] >= 0).all()


def test_flat_equals_centroid_evaluation(setup):
    scene, pos, _, material, raster = setup
    centroid = pos.mean(axis=1)
    face_n = np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])
    per_tri = _shade(scene, material, centroid, face_n)
    gpu = render_array(scene, SIZE, model=ShadingModel.FLAT)
    mask = _interior(raster)
    _compare(gpu, per_tri[raster.tri], mask)


def test_flat_every_triangle_is_exactly_one_colour(setup):
    scene, _, _, _, raster = setup
    gpu = render_array(scene, SIZE, model=ShadingModel.FLAT)
    mask = _interior(raster, margin=0.75)
    seen = 0
    for t in np.unique(raster.tri[mask]):
        pixels = gpu[mask & (raster.tri == t)][:, :3]
        assert (pixels == pixels[0]).all(), f"triangle {t} has more than one colour"
        seen += len(pixels) > 1
    assert seen > 20
    # Adjacent faces of the sphere differ (the facets are visible): many distinct colours.
    assert len(np.unique(gpu[mask][:, :3], axis=0)) > 20


@pytest.mark.parametrize("interpolation", list(Interpolation))
def test_gouraud_equals_interpolated_vertex_colours(setup, interpolation):
    scene, pos, nrm, material, raster = setup
    vertex_colours = _shade(scene, material, pos, nrm)  # (m, 3, 3)
    bary = raster.bary_persp if interpolation is Interpolation.PERSPECTIVE else raster.bary_screen
    mask = _interior(raster)
    expected = np.einsum("hwk,hwkc->hwc", bary, vertex_colours[np.maximum(raster.tri, 0)])
    gpu = render_array(scene, SIZE, model=ShadingModel.GOURAUD, interpolation=interpolation)
    _compare(gpu, expected, mask)


def test_gouraud_perspective_and_linear_differ_under_perspective(setup):
    scene, _, _, _, raster = setup
    a = render_array(scene, SIZE, model=ShadingModel.GOURAUD, interpolation=Interpolation.PERSPECTIVE)
    b = render_array(scene, SIZE, model=ShadingModel.GOURAUD, interpolation=Interpolation.LINEAR)
    assert np.abs(a - b)[_interior(raster)].max() > 1e-3


def test_phong_equals_per_pixel_evaluation(setup):
    scene, pos, nrm, material, raster = setup
    idx = np.maximum(raster.tri, 0)
    p = np.einsum("hwk,hwkc->hwc", raster.bary_persp, pos[idx])
    n = np.einsum("hwk,hwkc->hwc", raster.bary_persp, nrm[idx])
    with np.errstate(invalid="ignore"):  # uncovered pixels have n = 0; they are masked out
        expected = _shade(scene, material, p, n)
    gpu = render_array(scene, SIZE, model=ShadingModel.PHONG)
    _compare(gpu, expected, _interior(raster))


def test_background_and_coverage(setup):
    scene, _, _, _, raster = setup
    scene.background = (0.25, 0.5, 0.75)
    gpu = render_array(scene, SIZE, model=ShadingModel.PHONG)
    empty = raster.tri < 0
    near_edge = np.zeros_like(empty)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            near_edge |= np.roll(np.roll(raster.tri >= 0, dy, 0), dx, 1)
    far = empty & ~near_edge
    np.testing.assert_array_equal(
        gpu[far][:, :3], np.tile([0.25, 0.5, 0.75], (far.sum(), 1)).astype(np.float32)
    )
    assert (gpu[far][:, 3] == 0).all()
