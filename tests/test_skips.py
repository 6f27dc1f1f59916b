"""Each skip proved by counting, not timing: pipeline variants, uniform bytes written, world matrices
recomputed, vertices uploaded and shaded, draws and invocations culled, buffers reused."""

import numpy as np
import pytest

from renderer.gpu.frame import Renderer
from renderer.gpu.mesh_buffers import flat_buffers
from renderer.gpu.offscreen import Offscreen
from renderer.gpu.offscreen_render import get_renderer
from renderer.gpu.statistics import PipelineStatistics
from renderer.io.scene_file import load_default_scene
from renderer.scene import scene as scene_module
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.shading import uniforms

SIZE = (128, 96)


@pytest.fixture(scope="module")
def device():
    return get_renderer().device


@pytest.fixture
def target(device):
    return Offscreen(device, SIZE)


def _frame(renderer, scene, target, **kw):
    stats = renderer.render(scene, target.target, **kw)
    return stats, target.read()


def _matte_scene():
    scene = Scene(
        camera=Camera(eye=(0, 0.5, 4)), lights=[DirectionalLight((0.3, -1, -0.5))], ambient=(0.1,) * 3
    )
    scene.add(
        Node(
            "matte",
            build_shape("icosphere", {"subdivisions": 3}),
            material=Material(specular=(0, 0, 0), emissive=(0, 0, 0)),
        )
    )
    return scene


def test_specialised_pipelines_drop_unused_terms_and_draw_the_same_image(device, target):
    scene = _matte_scene()
    special, full = Renderer(device), Renderer(device, specialize=False)
    for model in ShadingModel:
        stats, a = _frame(special, scene, target, model=model)
        assert stats.pipelines_created == 1
        _, b = _frame(full, scene, target, model=model)
        assert np.abs(a - b).max() <= 1e-6
    constants = {dict(k.constants)["HAS_SPECULAR"] for k in special.pipelines._pipelines}
    assert constants == {0.0}
    c = dict(next(iter(special.pipelines._pipelines)).constants)
    assert c["HAS_EMISSIVE"] == 0 and c["HAS_POINT_LIGHTS"] == 0 and c["LIGHT_COUNT"] == 1
    # Built lazily, once: a second frame creates nothing.
    assert special.render(scene, target.target).pipelines_created == 0


def test_only_changed_uniform_blocks_are_written(device, target):
    scene = load_default_scene()
    scene.lights.append(PointLight((0, 3, 3)))
    r = Renderer(device)
    first = r.render(scene, target.target)
    assert first.uniform_bytes > 0
    assert r.render(scene, target.target).uniform_bytes == 0  # a static scene writes nothing
    scene.roots[1].translate = (0.0, 0.2, 0.0)
    assert r.render(scene, target.target).uniform_bytes == uniforms.MODEL.size  # that node's block only
    scene.roots[2].material.diffuse = (0.9, 0.1, 0.1)
    assert r.render(scene, target.target).uniform_bytes == uniforms.MATERIAL.size
    scene.camera.eye = (0.3, 1.3, 6.0)
    moved = r.render(scene, target.target)
    # The camera moving rewrites the per-frame blocks only (eye-relative lights live there); node
    # blocks hold high/low translations that do not depend on the eye.
    assert moved.uniform_bytes == uniforms.CAMERA.size + uniforms.LIGHTS.size


def test_world_matrices_are_recomputed_only_for_changed_subtrees():
    scene = Scene()
    root = scene.add(Node("root"))
    child = root.add(Node("child", build_shape("cube", {})))
    child.add(Node("grandchild", build_shape("cube", {})))
    scene.add(Node("other", build_shape("cube", {})))
    counter = scene_module.WORLD_MATRIX_UPDATES
    scene.drawables()
    start = counter[0]
    scene.drawables()
    assert counter[0] == start  # nothing changed
    child.rotate = (0.0, 30.0, 0.0)
    worlds = dict((n.name, w) for n, w in scene.drawables())
    assert counter[0] == start + 2  # child and grandchild, not root or other
    np.testing.assert_allclose(worlds["grandchild"], worlds["child"])


def test_flat_uploads_about_one_vertex_per_triangle_not_three(device):
    mesh = build_shape("icosphere", {"subdivisions": 5})
    vertices, indices = flat_buffers(mesh)
    f, v = mesh.triangle_count, len(mesh.positions)
    assert len(np.unique(indices[:, 0])) == f  # every triangle has its own provoking vertex
    assert len(vertices) <= 1.01 * f < 3 * f
    assert v < len(vertices)
    r = get_renderer()
    smooth = r.gpu_mesh(Node("s", mesh), ShadingModel.PHONG)
    flat = r.gpu_mesh(Node("f", mesh), ShadingModel.FLAT)
    assert smooth.bytes_uploaded == v * 24 + f * 12  # position + normal, no face data
    assert flat.bytes_uploaded == len(vertices) * 36 + f * 12  # position + face data, no vertex normals


def test_flat_vertex_shader_runs_less_than_three_times_per_triangle(device, target):
    """Indexed flat vertices let the GPU reuse vertex outputs. lavapipe's post-transform reuse is small
    (measured: 3,328 invocations for 1,280 triangles, naive 3,840); a hardware vertex cache does more."""
    scene = _matte_scene()
    stats = PipelineStatistics(device)
    r = Renderer(device, cull=False)
    r.render(scene, target.target, model=ShadingModel.FLAT, statistics=stats)
    target.sync()
    counts = stats.read()
    f = scene.roots[0].mesh.triangle_count
    assert counts["vertex-shader-invocations"] <= 0.9 * 3 * f


def test_frustum_and_back_face_culling(device, target):
    scene = _matte_scene()
    scene.add(Node("behind", build_shape("icosphere", {"subdivisions": 3}), translate=(0, 0, 10)))
    scene.add(Node("aside", build_shape("icosphere", {"subdivisions": 3}), translate=(40, 0, 0)))
    stats = PipelineStatistics(device)
    culled, plain = Renderer(device), Renderer(device, cull=False)
    s1 = culled.render(scene, target.target, statistics=stats)
    a = target.read()
    with_cull = stats.read()
    s2 = plain.render(scene, target.target, statistics=stats)
    b = target.read()
    without = stats.read()
    assert (s1.draws, s1.culled, s2.draws, s2.culled) == (1, 2, 3, 0)
    # One of three spheres drawn, and only its front half survives to the clipper's output.
    assert with_cull["clipper-invocations"] < without["clipper-invocations"] / 2
    assert with_cull["fragment-shader-invocations"] < without["fragment-shader-invocations"]
    np.testing.assert_array_equal(a, b)  # same picture: only invisible work was skipped


def test_mirrored_closed_mesh_is_culled_with_the_winding_flipped(device, target):
    scene = _matte_scene()
    scene.roots[0].scale = (-1.0, 1.0, 1.0)
    a = _frame(Renderer(device), scene, target)[1]
    b = _frame(Renderer(device, cull=False), scene, target)[1]
    assert (a[..., 3] == 1).sum() > 1000
    np.testing.assert_array_equal(a, b)


def test_open_meshes_are_not_culled(device):
    r = Renderer(device)
    plane = Node("plane", build_shape("plane", {"segments": 2}))
    assert not plane.mesh.closed and build_shape("torus", {}).closed and build_shape("cube", {}).closed
    key = r._pipeline_key(plane, ShadingModel.PHONG, None, Offscreen(device, (8, 8)).target, np.eye(4), {})
    assert key.cull_mode == "none"


def test_readback_buffer_and_bind_groups_are_reused(device, target):
    scene = load_default_scene()
    r = Renderer(device)
    r.render(scene, target.target)
    target.read()
    buffer, groups = target._readback, dict(r._nodes)
    for _ in range(3):
        r.render(scene, target.target)
        target.read()
    assert target._readback is buffer and r._nodes == groups


def test_gpu_objects_are_released_with_their_nodes_and_meshes(device, target):
    import gc

    r = Renderer(device)
    scene = _matte_scene()
    r.render(scene, target.target)
    assert len(r._nodes) == 1 and len(r._meshes) == 1
    scene.roots.clear()
    del scene
    gc.collect()
    assert r._nodes == {} and r._meshes == {}


def test_linear_interpolation_adds_no_pipelines_for_flat_and_phong(device, target):
    scene = _matte_scene()
    r = Renderer(device)
    for model in (ShadingModel.FLAT, ShadingModel.PHONG):
        r.render(scene, target.target, model=model)
        assert (
            r.render(scene, target.target, model=model, interpolation=Interpolation.LINEAR).pipelines_created
            == 0
        )
    r.render(scene, target.target, model=ShadingModel.GOURAUD)
    assert (
        r.render(
            scene, target.target, model=ShadingModel.GOURAUD, interpolation=Interpolation.LINEAR
        ).pipelines_created
        == 1
    )
