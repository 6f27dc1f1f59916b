"""The web page's instanced draws (renderer/app/web_instances.py, page/instancing.js): its groups and
Instance blocks are the native renderer's, and in headless Chromium (Dawn on SwiftShader) it culls them
with wgsl/cull.wgsl each frame and draws one drawIndexedIndirect per group. References: the same page
with ``?instancing=0`` (every node drawn alone: the canvas and the float readback byte for byte), the
native renderer (``shade render``: within the tolerances tests/test_web.py holds the built-in scene to;
the same visible count as ``Renderer.gpu_visible``), and the float64 oracle."""

import base64
import dataclasses

import numpy as np
import pytest
from conftest import MESHES

from renderer.app import browser
from renderer.app.cli.common import load_input
from renderer.app.web import build_page, page_data
from renderer.app.web_instances import CHOICES
from renderer.gpu.frame import Renderer, frustum_planes
from renderer.gpu.offscreen_render import get_renderer, render_array, render_display
from renderer.io.scene_file import load_default_scene, load_scene_file
from renderer.scene import orbit as orbit_math
from renderer.scene.materials import ShadingModel
from renderer.shading import uniforms
from renderer.shading.variants import all_variants

SIZE = (192, 96)

# The built-in scene's camera, light and floor, its three spheres as 7 copies in a row (2 out of view)
# and 5 boxes above them (3 out of view: left, above, below): two instanced groups and a node alone.
COPIES = """size = [192, 96]
background = [0.02, 0.02, 0.03]
[camera]
eye = [0.0, 1.2, 6.2]
target = [0.0, 0.0, 0.0]
fov_y = 36.0
[ambient]
color = [0.08, 0.08, 0.1]
[[lights]]
position = [2.5, 4.0, 4.0]
[[nodes]]
name = "ball"
mesh = { shape = "icosphere", subdivisions = 2, normals = "analytic" }
translate = [-6.9, 0.0, 0.0]
copies = { grid = [7, 1, 1], spacing = [2.3, 1.0, 1.0] }
[nodes.material]
diffuse = [0.6, 0.42, 0.3]
specular = [0.6, 0.6, 0.6]
shininess = 40.0
[[nodes]]
name = "box"
mesh = { shape = "cube" }
scale = [0.4, 0.4, 0.4]
rotate = [30.0, 40.0, 0.0]
translate = [-2.3, 1.6, -1.5]
copies = { translations = [[0, 0, 0], [4.6, 0, 0], [-30.0, 0, 0], [0, 30.0, 0], [0, -12.0, 3.0]] }
[nodes.material]
diffuse = [0.2, 0.5, 0.8]
[[nodes]]
name = "floor"
mesh = { shape = "plane" }
translate = [0.0, -1.0, 0.0]
scale = [4.5, 1.0, 2.5]
[nodes.material]
ambient = [0.6, 0.6, 0.6]
diffuse = [0.5, 0.5, 0.5]
specular = [0.0, 0.0, 0.0]
shininess = 1.0
"""


@pytest.fixture(scope="module")
def copies(tmp_path_factory):
    """(the copies scene, its page)."""
    folder = tmp_path_factory.mktemp("web-instancing")
    (folder / "copies.toml").write_text(COPIES)
    scene = load_scene_file(folder / "copies.toml")
    (folder / "copies.html").write_text(build_page(scene, SIZE, "copies"))
    return scene, folder / "copies.html"


def _truck():
    return load_input(MESHES / "CesiumMilkTruck.glb")


def _native_groups(scene, model) -> tuple[list[tuple[int, ...]], dict]:
    """The instanced groups a fresh native renderer draws this scene's frame with (members as drawable
    indices, in draw order), and each group's Instance blocks as it wrote them."""
    renderer = Renderer(get_renderer().device)
    render_array(scene, SIZE, model, renderer=renderer)
    index = {id(node): i for i, (node, _) in enumerate(scene.drawables())}
    groups, blocks = [], {}
    for group in renderer.instances._groups.values():  # one frame slot: this frame's groups
        members = tuple(index[n] for n in group.nodes)
        groups.append(members)
        blocks[members] = bytes(renderer.device.queue.read_buffer(group.blocks))
    return sorted(groups), blocks


@pytest.mark.parametrize("which", ["copies", "truck"])
def test_the_pages_groups_and_blocks_are_the_native_renderers(which, copies):
    scene = copies[0] if which == "copies" else _truck()
    data = page_data(scene, SIZE, which)
    instancing = data["instancing"]
    groups = instancing["groups"]
    zero = data["steps"].index(0)
    for choice in CHOICES:
        model = None if choice == "scene" else ShadingModel(choice)
        native, native_blocks = _native_groups(scene, model)
        drawn = [groups[item["group"]] for item in instancing["draws"][choice] if "group" in item]
        assert sorted(tuple(g["members"]) for g in drawn) == native, choice
        for group in drawn:
            block = base64.b64decode(group["blocks"][group["block_of_step"][zero]])
            assert block == native_blocks[tuple(group["members"])], choice
        # Every node once, each batch at its first node (the native draw order).
        batches = [
            groups[it["group"]]["members"] if "group" in it else [it["node"]]
            for it in instancing["draws"][choice]
        ]
        assert sorted(i for batch in batches for i in batch) == list(range(len(data["nodes"])))
        assert [batch[0] for batch in batches] == sorted(batch[0] for batch in batches)
    drawn_variants = [
        v for v in all_variants() if v.instanced and not v.outputs and v.loads_storage and v.emissive
    ]
    assert sorted(instancing["variants"]) == sorted(v.name for v in drawn_variants)
    for v in drawn_variants:
        assert instancing["variants"][v.name]["wgsl"] == v.source()
        assert instancing["instanced_of"][dataclasses.replace(v, instanced=False).name] == v.name
    # At every tessellation step each member's sphere bounds the mesh that step draws: the centre of
    # its box and its farthest vertex, through the node's world matrix (float64 here, from the page's
    # own vertex buffers), as the float32 high + low parts the cull pass reads.
    drawables = scene.drawables()
    for group in groups:
        for step, which_block in enumerate(group["block_of_step"]):
            block = np.frombuffer(base64.b64decode(group["blocks"][which_block]), uniforms.INSTANCE.dtype)
            for member, packed in zip(group["members"], block, strict=True):
                mesh = data["meshes"][data["nodes"][member]["meshes"][step]]
                positions = np.frombuffer(base64.b64decode(mesh["smooth"]["vertices"]), "<f4").reshape(-1, 6)
                p = positions[:, :3].astype(np.float64)
                centre = (p.min(axis=0) + p.max(axis=0)) / 2
                world = drawables[member][1]
                stretch = np.linalg.svd(world[:3, :3], compute_uv=False).max()
                radius = np.linalg.norm(p - centre, axis=1).max() * stretch
                got = packed["sphere_high"][:3].astype(np.float64) + packed["sphere_low"][:3]
                np.testing.assert_allclose(got, world[:3, :3] @ centre + world[:3, 3], rtol=1e-6, atol=1e-6)
                assert packed["sphere_high"][3] == pytest.approx(radius, rel=1e-6)


def test_a_page_with_nothing_to_group_carries_no_instancing():
    # The built-in scene's spheres are three meshes (and three models): nothing is drawn instanced
    # natively either, and the page's data is what it was before instancing.
    assert "instancing" not in page_data(load_default_scene(), SIZE, "default")


# --- in Chromium ---------------------------------------------------------------------------------------

needs_browser = pytest.mark.skipif(browser.missing() is not None, reason=f"browser: {browser.missing()}")


@pytest.fixture(scope="module")
def context():
    with browser.chromium() as context:
        yield context


def _views(context, path, query, init_script=None):
    """(canvas, float readback, the cull passes' counts, status line) of the page, and the same page
    drawn node by node."""
    out = []
    for extra in ("", "&instancing=0"):
        page = browser.open_view(context, path, f"ui=0&{query}{extra}", init_script=init_script)
        kept = page.evaluate("window.shade.instancing && window.shade.instancing.visible()")
        status = page.evaluate("document.getElementById('status').textContent")
        out.append((browser.canvas_pixels(page), browser.float_pixels(page, SIZE), kept, status))
        page.close()
    return out


def _native_visible(scene, model) -> int:
    renderer = Renderer(get_renderer().device)
    render_array(scene, SIZE, model, renderer=renderer)
    return renderer.gpu_visible()


@needs_browser
def test_instanced_copies_in_chromium_match_shade_render_per_model(copies, context):
    scene, path = copies
    exact, raster = browser.float64_images(scene, SIZE)
    print(browser.HEADER)
    for model in ShadingModel:
        (web8, web, kept, status), (off8, off, none, _) = _views(context, path, f"model={model.value}")
        # Really instanced, and the same bytes as drawing node by node in the same browser.
        assert "2 instanced draws of 12 nodes, culled on the GPU" in status and none is None
        assert web8.tobytes() == off8.tobytes() and web.tobytes() == off.tobytes()
        assert (kept["tested"], kept["kept"]) == (12, _native_visible(scene, model)) and kept["kept"] == 7
        native = render_array(scene, SIZE, model)
        native8 = render_display(scene, SIZE, model)[..., :3]
        r = browser.agreement(model.value, web8, native8, web, native)
        print(r.line())
        # tests/test_web.py's bounds for the built-in scene (measured: 99.8-99.9 % within 2 levels,
        # 8 pixels of coverage, median 0-5e-5, 0.3-3 % of pixels over 1e-3).
        assert r.within_2 > 0.995 and r.within_1 > 0.99, r.line()
        assert r.coverage_differs < 0.002 * SIZE[0] * SIZE[1]
        assert r.float_over_1e3 < 0.05 * r.covered and r.float_median < 2e-4
        far = np.abs(web8.astype(int) - native8.astype(int)).max(axis=2) > 2
        off_edge = far & (raster.tri >= 0) & (raster.margin > 0.05)
        assert off_edge.sum() <= 3, f"{model}: {np.argwhere(off_edge)[:5]}"
        interior = (raster.tri >= 0) & (raster.margin >= 1.0) & ~off_edge
        assert np.quantile(np.abs(web[..., :3] - exact[model.value]).max(axis=2)[interior], 0.99) < 5e-3


@needs_browser
def test_the_milk_trucks_shared_wheels_are_one_instanced_draw_in_chromium(context, tmp_path):
    scene = _truck()
    path = tmp_path / "truck.html"
    path.write_text(build_page(scene, SIZE, "truck"))
    for model in ShadingModel:
        (web8, web, kept, status), (off8, off, _, _) = _views(context, path, f"model={model.value}")
        assert "1 instanced draw of 2 nodes" in status
        assert web8.tobytes() == off8.tobytes() and web.tobytes() == off.tobytes()
        assert (kept["tested"], kept["kept"]) == (2, _native_visible(scene, model))
        native = render_array(scene, SIZE, model)
        native8 = render_display(scene, SIZE, model)[..., :3]
        r = browser.agreement(model.value, web8, native8, web, native)
        # tests/test_web.py's bounds for a textured mesh (the two samplers' filtering differs).
        assert r.within_2 > 0.99 and r.float_median < 5e-3, r.line()


@needs_browser
def test_a_gltf_file_with_ext_mesh_gpu_instancing_is_drawn_instanced_in_chromium(context, tmp_path):
    """The extension's instances are nodes sharing a mesh (renderer/io/gltf_instancing.py): the page
    groups the four that share a winding (the mirrored one is drawn alone, as natively). Natively an
    instance that neither turns nor scales also has a pipeline of its own (IDENTITY_LINEAR, a constant
    the page does not set), so there the group is three: the same nodes are drawn either way."""
    from test_gltf_instancing import glb, instanced

    scene = load_input(glb(tmp_path / "instanced.glb", *instanced()))
    data = page_data(scene, SIZE, "instanced")
    (group,) = data["instancing"]["groups"]
    assert group["members"] == [0, 1, 2, 4] and {"node": 3} in data["instancing"]["draws"]["phong"]
    path = tmp_path / "instanced.html"
    path.write_text(build_page(scene, SIZE, "instanced"))
    (web8, web, kept, status), (off8, off, _, _) = _views(context, path, "model=phong")
    assert "1 instanced draw of 4 nodes" in status and (kept["tested"], kept["kept"]) == (4, 4)
    assert web8.tobytes() == off8.tobytes() and web.tobytes() == off.tobytes()
    native = render_array(scene, SIZE, ShadingModel.PHONG)
    native8 = render_display(scene, SIZE, ShadingModel.PHONG)[..., :3]
    r = browser.agreement("phong", web8, native8, web, native)
    assert r.within_2 > 0.995 and r.float_median < 2e-4, r.line()


@needs_browser
def test_the_cull_pass_runs_each_frame_as_the_camera_orbits(copies, context):
    """Orbiting and zooming the page's camera changes which copies are in view: after each move the cull
    passes keep as many as the native renderer's under the same camera, with the page's frustum block
    that of frame.py's frustum_planes, and the canvas is the node-by-node page's."""
    scene, path = copies
    step = (
        "async ([yaw, pitch, k]) => { const s = window.shade;"
        " s.state.camera = s.zoom(s.orbit(s.data.camera, yaw, pitch), k);"
        " s.redraw(); await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));"
        " return s.instancing && [await s.instancing.visible(),"
        " Array.from(s.instancing.frustumBlock(s.clipFromRel(s.state.camera, s.data.size)))]; }"
    )
    orbits = ((0, 0, 1.0), (90, 0, 1.0), (40, 15, 0.6), (-75, -10, 2.0), (0, 0, 0.5))
    shots = {}
    for extra in ("", "&instancing=0"):  # one page at a time: a tab in the background draws no frames
        page = browser.open_view(context, path, f"ui=0&model=phong{extra}")
        for orbit in orbits:
            shots[extra, orbit] = (page.evaluate(step, list(orbit)), browser.canvas_pixels(page))
        page.close()
    counts = []
    for orbit in orbits:
        (kept, block), web8 = shots["", orbit]
        yaw, pitch, k = orbit
        camera = orbit_math.zoom(orbit_math.orbit(scene.camera, yaw, pitch), k)
        clip = camera.clip_from_rel(SIZE[0] / SIZE[1], size=SIZE)
        planes = frustum_planes(clip).astype(np.float32).ravel()
        np.testing.assert_allclose(block, planes, rtol=1e-6, atol=1e-6)
        orbited = dataclasses.replace(scene, camera=camera)
        assert kept["kept"] == _native_visible(orbited, ShadingModel.PHONG), orbit
        counts.append(kept["kept"])
        assert web8.tobytes() == shots["&instancing=0", orbit][1].tobytes(), orbit
    assert counts == [7, 9, 5, 9, 5]  # the camera really changed what is in view (native's counts)


@needs_browser
def test_sliders_and_side_by_side_draw_instanced_as_node_by_node(copies, context):
    """The shininess and tessellation sliders reach the instance blocks (each member's n, the finer
    mesh's spheres), and side by side each panel culls with its own fitted camera."""
    path = copies[1]
    shots = []
    for extra in ("", "&instancing=0"):
        page = browser.open_view(context, path, f"ui=0&model=phong{extra}")
        before = browser.canvas_pixels(page).astype(int)
        page.evaluate("document.getElementById('shininess').value = '1';"
                      "document.getElementById('shininess').dispatchEvent(new Event('input'))")  # fmt: skip
        page.keyboard.press("+")
        browser.settled(page)
        after = browser.canvas_pixels(page)
        assert np.abs(after.astype(int) - before).max() > 20  # a broader highlight, a finer sphere
        floats = browser.float_pixels(page, SIZE)
        page.keyboard.press("c")
        browser.settled(page)
        shots.append((after, floats, browser.canvas_pixels(page)))
        page.close()
    (web8, web, compare), (off8, off, off_compare) = shots
    assert web8.tobytes() == off8.tobytes() and web.tobytes() == off.tobytes()
    assert compare.tobytes() == off_compare.tobytes() and np.abs(compare.astype(int) - web8).max() > 20


# A browser whose largest storage binding holds 6 Instance blocks: the 7 spheres cannot be one draw.
SMALL_BINDING = """(() => {
  const limits = Object.getOwnPropertyDescriptor(GPUDevice.prototype, "limits").get;
  Object.defineProperty(GPUDevice.prototype, "limits", { get() {
    const real = limits.call(this), out = {};
    for (const k in real) out[k] = real[k];
    out.maxStorageBufferBindingSize = 6 * 256;
    return out;
  } });
})();"""


@needs_browser
def test_a_group_past_the_browsers_limits_is_drawn_node_by_node_and_says_why(copies, context):
    path = copies[1]
    (web8, web, kept, status), (off8, off, _, _) = _views(context, path, "model=phong", SMALL_BINDING)
    assert "1 instanced draw of 5 nodes" in status
    assert "7 nodes drawn one by one: its 7 Instance blocks are 1,792 bytes, over the browser's" in status
    assert kept["tested"] == 5 and len(kept["groups"]) == 1
    assert web8.tobytes() == off8.tobytes() and web.tobytes() == off.tobytes()
    page = browser.open_view(context, path, "ui=0")
    reason = "([n, limits]) => window.shade.instancing.reason(n, limits)"
    ok = {
        "maxStorageBuffersPerShaderStage": 8, "maxStorageBufferBindingSize": 1 << 27,
        "maxBufferSize": 1 << 28, "maxComputeWorkgroupSizeX": 256, "maxComputeInvocationsPerWorkgroup": 256,
    }  # fmt: skip
    assert page.evaluate(reason, [7, ok]) is None
    few = page.evaluate(reason, [7, {**ok, "maxStorageBuffersPerShaderStage": 2}])
    assert "2 storage buffers per shader stage (the cull pass binds 3)" in few
    vertex = page.evaluate(reason, [7, {**ok, "maxStorageBuffersInVertexStage": 0}])
    assert "0 storage buffers in the vertex stage" in vertex
    big = page.evaluate(reason, [600_000, ok])
    assert "153,600,000 bytes, over the browser's largest storage binding (134,217,728 bytes)" in big
    page.close()
