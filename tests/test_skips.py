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
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.shading import uniforms
from renderer.shading.variants import VertexLayout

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
    special, full = Renderer(device), Renderer(device, skip_terms=False)
    for model in ShadingModel:
        stats, a = _frame(special, scene, target, model=model)
        assert stats.pipelines_created == 1
        (key,) = stats.pipeline_keys
        c = dict(key.constants)
        assert c["HAS_SPECULAR"] == 0 and c["HAS_EMISSIVE"] == 0
        assert c["HAS_POINT_LIGHTS"] == 0 and c["LIGHT_COUNT"] == 1
        unspecialised, b = _frame(full, scene, target, model=model)
        assert unspecialised.pipeline_keys[0].constants == ()  # the full equation
        assert np.abs(a - b).max() <= 1e-6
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
    scene.drawables()
    assert scene.world_matrix_updates == 4  # the first walk computes every node's
    scene.drawables()
    assert scene.world_matrix_updates == 4  # nothing changed
    child.rotate = (0.0, 30.0, 0.0)
    worlds = dict((n.name, w) for n, w in scene.drawables())
    assert scene.world_matrix_updates == 6  # child and grandchild, not root or other
    np.testing.assert_allclose(worlds["grandchild"], worlds["child"])


def test_frame_stats_count_world_matrices_uploads_and_bind_groups(device, target):
    scene = _matte_scene()
    scene.add(Node("second", build_shape("cube", {}), translate=(1.0, 0.0, 0.0)))
    r = Renderer(device)
    first = r.render(scene, target.target, model=ShadingModel.PHONG)
    assert (first.world_matrices, first.meshes_uploaded, first.nodes_created) == (2, 2, 2)
    again = r.render(scene, target.target, model=ShadingModel.GOURAUD)  # same smooth layout
    assert (again.world_matrices, again.meshes_uploaded, again.nodes_created) == (0, 0, 0)
    flat = r.render(scene, target.target, model=ShadingModel.FLAT)  # a second layout per mesh
    assert (flat.meshes_uploaded, flat.meshes_held, flat.nodes_held) == (2, 4, 2)
    scene.roots[1].translate = (1.5, 0.0, 0.0)
    assert r.render(scene, target.target).world_matrices == 1


def test_flat_uploads_about_one_vertex_per_triangle_not_three(device):
    mesh = build_shape("icosphere", {"subdivisions": 5})
    vertices, indices = flat_buffers(mesh)
    f, v = mesh.triangle_count, len(mesh.positions)
    assert len(np.unique(indices[:, 0])) == f  # every triangle has its own provoking vertex
    assert len(vertices) <= 1.01 * f < 3 * f
    assert v < len(vertices)
    r = get_renderer()
    smooth = r.gpu_mesh(Node("s", mesh), VertexLayout.SMOOTH)
    flat = r.gpu_mesh(Node("f", mesh), VertexLayout.FLAT)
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


def test_open_meshes_are_not_culled(device, target):
    scene = _matte_scene()
    scene.roots[0].rotate = (90.0, 0.0, 0.0)  # the plane faces the camera
    scene.roots[0].mesh = build_shape("plane", {"segments": 2})
    assert not scene.roots[0].mesh.closed and build_shape("cube", {}).closed
    (plane,) = Renderer(device).render(scene, target.target).pipeline_keys
    scene.roots[0].mesh = build_shape("cube", {})
    (cube,) = Renderer(device).render(scene, target.target).pipeline_keys
    assert (plane.cull_mode, cube.cull_mode) == ("none", "back")


def test_readback_buffer_and_bind_groups_are_reused(device, target):
    scene = load_default_scene()
    r = Renderer(device)
    first = r.render(scene, target.target)
    target.read()
    assert first.nodes_created == len(scene.drawables()) and target.readbacks_created == 1
    for _ in range(3):
        assert r.render(scene, target.target).nodes_created == 0
        target.read()
    assert target.readbacks_created == 1


def test_gpu_objects_are_released_with_their_nodes_and_meshes(device, target):
    import gc

    r = Renderer(device)
    scene = _matte_scene()
    held = r.render(scene, target.target)
    assert (held.nodes_held, held.meshes_held) == (1, 1)
    scene.roots.clear()
    del scene
    gc.collect()
    empty = r.render(Scene(), target.target)
    assert (empty.nodes_held, empty.meshes_held) == (0, 0)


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


def test_bench_skips_counts_are_the_frame_stats():
    """The counts `shade bench skips` prints (and the README quotes) are what the renderer reports."""
    from renderer.measure.bench import skip_counts

    rows = dict(skip_counts())
    assert rows["the same frame again: uniform bytes written"] == "0"
    assert rows["one node moved: uniform bytes, world matrices recomputed"] == f"{uniforms.MODEL.size}, 1"
    assert rows["camera moved: uniform bytes (per-frame blocks only)"] == (
        f"{uniforms.CAMERA.size + uniforms.LIGHTS.size:,}"
    )
    flat = rows["flat buffers of 81,920 triangles: vertices (mesh's, naive 3 per triangle)"]
    assert flat == "82,000 (40,962, 245,760)"


def test_white_lights_and_positive_shininess_skip_a_factor_of_one_and_a_test_changing_no_bit(
    device, target, monkeypatch
):
    from renderer.shading import specialize

    scene = Scene(camera=Camera(eye=(0.0, 0.0, 3.2)), lights=[PointLight((3.0, 3.0, 3.0))])
    scene.add(Node("ball", build_shape("icosphere", {"subdivisions": 3}), material=Material(shininess=32.0)))
    stats, special = _frame(Renderer(device), scene, target, model=ShadingModel.PHONG)
    c = dict(stats.pipeline_keys[0].constants)
    assert c["WHITE_LIGHTS"] == 1 and c["POSITIVE_SHININESS"] == 1
    frame, node = specialize.frame_constants, specialize.node_constants
    monkeypatch.setattr(specialize, "frame_constants", lambda s: {**frame(s), "WHITE_LIGHTS": 0.0})
    monkeypatch.setattr(specialize, "node_constants", lambda m: {**node(m), "POSITIVE_SHININESS": 0.0})
    stats, full = _frame(Renderer(device), scene, target, model=ShadingModel.PHONG)
    c = dict(stats.pipeline_keys[0].constants)
    assert c["WHITE_LIGHTS"] == 0 and c["POSITIVE_SHININESS"] == 0
    np.testing.assert_array_equal(special, full)
    # Where they do not hold, they stay off: a coloured or dimmed light, n = 0.
    monkeypatch.undo()
    scene.lights = [PointLight((3.0, 3.0, 3.0), intensity=0.5)]
    assert specialize.frame_constants(scene)["WHITE_LIGHTS"] == 0
    scene.lights = [PointLight((3.0, 3.0, 3.0), color=(1.0, 0.9, 1.0))]
    assert specialize.frame_constants(scene)["WHITE_LIGHTS"] == 0
    assert specialize.node_constants(Material(shininess=0.0))["POSITIVE_SHININESS"] == 0
