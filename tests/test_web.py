"""``shade web``: the page carries the same WGSL, buffers and uniform layout as the native renderer and
nothing from the network; in headless Chromium (Dawn's WebGPU on SwiftShader) it draws each model as
``shade render`` does (wgpu-native), its controls work, and without WebGPU it says so.

The browser tests are skipped, with the reason, where Chromium or Playwright is missing
(``./bootstrap.sh test`` installs both as root)."""

import base64
import dataclasses
import itertools
import json
import re

import numpy as np
import pytest
from conftest import MESHES, ROOT, shade
from PIL import Image

from renderer.app import browser
from renderer.app.cli.common import load_input
from renderer.app.web import build_page, page_data
from renderer.errors import ShadeError
from renderer.gpu.mesh_buffers import vertex_arrays
from renderer.io.scene_file import load_default_scene, load_scene_file
from renderer.scene import orbit as orbit_math
from renderer.scene.materials import ShadingModel
from renderer.shading import specialize, uniforms
from renderer.shading.variants import VertexLayout, all_variants, variant

SIZE = (192, 96)


def _data_of(page: str) -> dict:
    block = re.search(r'<script type="application/json" id="shade-data">(.*?)</script>', page, re.S)
    return json.loads(block.group(1))


def _decode(b64: str, dtype) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype=dtype)


# --- the page itself, no browser ---------------------------------------------------------------------


def test_the_page_holds_the_same_wgsl_buffers_and_blocks_as_the_native_renderer():
    scene = load_default_scene()
    page = build_page(scene, SIZE, "default")
    data = _data_of(page)
    # Every variant without outputs, each the text the native pipeline compiles, not a rewrite.
    drawn = [v for v in all_variants() if not (v.outputs or v.instanced)]
    assert sorted(data["variants"]) == sorted(v.name for v in drawn)
    for v in drawn:
        entry = data["variants"][v.name]
        assert entry["wgsl"] == v.source() and "#include" not in entry["wgsl"]
        assert entry["entry_points"] == list(v.entry_points)
        assert data["vertex_layouts"][entry["layout"]] == v.vertex_layout.buffer_layout
        assert entry["constants"] == {"display": v.constants(True), "float": v.constants(False)}
    # The models' rules as a table: flat and Phong draw their one interpolation whatever a node asks.
    assert data["variant_of"]["flat"]["linear"]["plain"] == variant("flat").name == "flat/perspective"
    assert data["variant_of"]["gouraud"]["linear"]["textured"] == "gouraud/linear/textured"
    assert data["variant_of"]["phong"]["linear"]["textured"] == "phong/perspective/textured"
    # Uniform layout from the Python declarations, and right by the WGSL rules (counted by hand:
    # a mat4x4f and four vec4f; a vec4f ambient then 8 lights of three vec4f).
    assert data["layouts"]["Camera"]["size"] == 64 + 4 * 16
    assert data["layouts"]["Camera"]["fields"]["eye_low"]["offset"] == 96
    lights = data["layouts"]["Lights"]["fields"]["lights"]
    assert (lights["offset"], lights["stride"], lights["count"]) == (16, 48, 8)
    assert lights["struct"]["fields"]["attenuation"]["offset"] == 32
    assert data["layouts"]["Material"]["fields"]["specular"]["offset"] == 48
    assert data["frame_constants"] == specialize.frame_constants(scene)
    zero = data["steps"].index(0)
    for index, ((node, world), entry) in enumerate(zip(scene.drawables(), data["nodes"], strict=True)):
        model_block = uniforms.pack_model(world, index).tobytes()
        assert _decode(entry["model_block"], np.uint8).tobytes() == model_block
        material = uniforms.pack_material(node.material).tobytes()
        assert _decode(entry["material_block"], np.uint8).tobytes() == material
        assert entry["constants"] == specialize.node_constants(node.material)
        mesh = data["meshes"][entry["meshes"][zero]]
        smooth = _decode(mesh["smooth"]["vertices"], "<f4").reshape(-1, 6)
        np.testing.assert_array_equal(smooth[:, :3], node.mesh.positions.astype(np.float32))
        np.testing.assert_array_equal(smooth[:, 3:], node.mesh.normals.astype(np.float32))
        np.testing.assert_array_equal(_decode(mesh["smooth"]["indices"], "<u4"), node.mesh.faces.ravel())
        flat_v, flat_i = vertex_arrays(node.mesh, VertexLayout.FLAT)
        np.testing.assert_array_equal(_decode(mesh["flat"]["vertices"], "<f4").reshape(-1, 9), flat_v)
        np.testing.assert_array_equal(_decode(mesh["flat"]["indices"], "<u4"), flat_i.ravel())
        assert entry["texture"] is None  # no material texture, no vertex colours: the plain pipelines
        if node.mesh.uvs is not None:  # ready for a texture all the same, in the textured layout
            textured, _ = vertex_arrays(node.mesh, VertexLayout.SMOOTH_TEXTURED)
            np.testing.assert_array_equal(
                _decode(mesh["smooth_textured"]["vertices"], "<f4"), textured.ravel()
            )
    # Built-in spheres come in several tessellations, each 4× the triangles of the one before.
    sphere = data["nodes"][0]["meshes"]
    counts = [data["meshes"][i]["triangles"] for i in sphere]
    assert len(counts) >= 4 and all(b == 4 * a for a, b in itertools.pairwise(counts))


def test_the_page_fetches_nothing():
    page = build_page(load_default_scene(), SIZE, "default")
    assert not re.search(r"https?://|//cdn|\bsrc\s*=|<link\b|@import|fetch\(|XMLHttpRequest|import\(", page)
    assert page.count("<script") == 2 and page.count("</script>") == 2


def test_names_cannot_break_out_of_the_script_block(tmp_path):
    toml = tmp_path / "evil.toml"
    toml.write_text(
        '[[nodes]]\nname = "</script><script>alert(1)</script>{{SCRIPT}}"\nmesh = { shape = "cube" }\n'
    )
    page = build_page(load_scene_file(toml), SIZE, "<b>evil</b>")
    assert page.count("</script>") == 2 and "<b>evil" not in page
    assert _data_of(page)["nodes"][0]["name"].startswith("</script>")  # kept, escaped as \u003c


def test_the_command_writes_a_page_and_bad_input_is_one_line(tmp_path):
    r = shade("web", "-o", tmp_path / "p.html", "--size", "64x32", "--model", "compare")
    assert r.returncode == 0, r.stderr
    assert "p.html: 64x32, 4 nodes" in r.stdout
    data = _data_of((tmp_path / "p.html").read_text())
    assert data["size"] == [64, 32] and data["model"] == "compare"
    for args, message in (
        (["missing.toml"], "no such file"),
        (["-o", tmp_path / "nowhere" / "p.html"], "does not exist"),
        (["--model", "toon"], "must be one of flat, gouraud, phong, compare; got 'toon'"),
    ):
        r = shade("web", *args, cwd=tmp_path)
        assert r.returncode != 0 and message in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1


def test_a_scene_without_a_point_light_has_nothing_to_animate(tmp_path):
    toml = tmp_path / "sun.toml"
    toml.write_text(
        '[[lights]]\ntype = "directional"\ndirection = [0, -1, 0]\n[[nodes]]\nmesh = { shape = "cube" }\n'
    )
    data = page_data(load_scene_file(toml), SIZE, "sun")
    assert data["light_orbit"] is None and data["steps"] == [0]  # a cube has no tessellation


# --- in Chromium ---------------------------------------------------------------------------------------

needs_browser = pytest.mark.skipif(browser.missing() is not None, reason=f"browser: {browser.missing()}")


@pytest.fixture(scope="module")
def default_page(tmp_path_factory):
    path = tmp_path_factory.mktemp("web") / "page.html"
    path.write_text(build_page(load_default_scene(), SIZE, "default"))
    return path


@pytest.fixture(scope="module")
def context():
    """One headless Chromium for this module's browser tests (starting one takes seconds)."""
    with browser.chromium() as context:
        yield context


@needs_browser
def test_each_model_in_chromium_matches_shade_render(default_page, context, output_dir):
    scene = load_default_scene()
    keep = {}
    results = browser.compare_models(default_page, scene, SIZE, keep=keep, context=context)
    print(browser.HEADER)
    for r in results:
        print(r.line())
        # Figures measured at this size: 99.8-99.9% within 1 level; the rest are pixel centres on a
        # triangle edge (or the spheres' touching point on the floor) that the two rasterizers assign
        # to different triangles.
        assert r.within_2 > 0.995 and r.within_1 > 0.99, r.line()
        assert r.coverage_differs < 0.002 * SIZE[0] * SIZE[1]
        assert r.float_over_1e3 < 0.05 * r.covered
        assert r.float_median < 2e-4
    flat = results[0]
    # Flat interpolates nothing: the equation, per vertex in float32, agrees to rounding.
    assert flat.float_p99 < 1e-5, flat.line()
    # Every pixel more than 2 levels apart is a tie: its centre within 0.05 px of a triangle edge (by
    # the float64 rasterizer), or where a sphere touches the floor (a depth tie; one pixel per sphere).
    exact, raster = browser.float64_images(scene, SIZE)
    for model, (web8, native8, web, native) in keep.items():
        far = np.abs(web8.astype(int) - native8.astype(int)).max(axis=2) > 2
        off_edge = far & (raster.tri >= 0) & (raster.margin > 0.05)
        assert off_edge.sum() <= 3, f"{model}: {np.argwhere(off_edge)[:5]}"
        # Inside triangles wgpu-native/lavapipe is the exact one; SwiftShader's interpolation is coarser.
        interior = (raster.tri >= 0) & (raster.margin >= 1.0) & ~off_edge
        assert np.abs(native[..., :3] - exact[model]).max(axis=2)[interior].max() < 1e-5
        assert np.quantile(np.abs(web[..., :3] - exact[model]).max(axis=2)[interior], 0.99) < 5e-3
    for model, (web8, native8, _, _) in keep.items():
        both = np.concatenate([web8, native8], axis=0)  # kept for a look when a figure changes
        Image.fromarray(both).save(output_dir / f"web-vs-native-{model}.png")


@needs_browser
def test_the_pages_camera_block_is_the_python_one_after_orbit_and_zoom(default_page, context):
    scene = load_default_scene()
    cameras = {
        "perspective": scene.camera,
        "orthographic": dataclasses.replace(scene.camera, projection="orthographic", ortho_height=3.0),
        "intrinsics": dataclasses.replace(
            scene.camera, fx=300.0, fy=310.0, cx=150.0, cy=70.0, intrinsics_size=(320, 160)
        ),
    }
    page = browser.open_view(context, default_page, "ui=0")
    for name, camera in cameras.items():
        js = page.evaluate(
            "([cam]) => { const s = window.shade; const c = s.zoom(s.orbit(cam, 35, -20), 0.7); return"
            " [Array.from(s.cameraBlock(c, [200, 100])), Array.from(s.lightsBlock(s.data.lights, c))]; }",
            [dataclasses.asdict(camera)],
        )
        cam = orbit_math.zoom(orbit_math.orbit(camera, 35, -20), 0.7)
        clip = cam.clip_from_rel(2.0, size=(200, 100))
        expected_cam = uniforms.pack_camera(clip, (0.0, 0.0, 0.0), np.asarray(cam.eye), cam.forward())
        expected_lights = uniforms.pack_lights(scene.lights, scene.ambient, np.asarray(cam.eye))
        got_cam = np.asarray(js[0], dtype=np.float32)
        want_cam = np.frombuffer(expected_cam.tobytes(), dtype=np.float32)
        np.testing.assert_allclose(
            got_cam, want_cam, rtol=2e-7, atol=1e-7, err_msg=name
        )  # float64 both sides
        np.testing.assert_array_equal(
            np.asarray(js[1], dtype=np.float32), np.frombuffer(expected_lights.tobytes(), dtype=np.float32)
        )
    page.close()


@needs_browser
def test_controls_change_the_picture_and_ui0_is_the_bare_canvas(default_page, context):
    page = browser.open_view(context, default_page, "ui=0")
    box = page.locator("#canvas").bounding_box()
    assert (box["x"], box["y"], box["width"], box["height"]) == (0, 0, *SIZE)
    assert not page.locator("header").is_visible() and not page.locator("#controls").is_visible()
    page.close()

    page = browser.open_view(context, default_page, "model=phong")
    assert page.locator("#controls").is_visible()
    assert "Phong" in page.locator("#captions").inner_text()
    shots = {"phong": browser.canvas_pixels(page).astype(int)}
    page.keyboard.press("1")
    browser.settled(page)
    shots["flat"] = browser.canvas_pixels(page).astype(int)
    assert page.evaluate("window.shade.state.model") == "flat"
    assert "Flat" in page.locator("#captions").inner_text()
    page.keyboard.press("c")
    browser.settled(page)
    compare = browser.canvas_pixels(page).astype(int)
    third = SIZE[0] // 3
    panels = [compare[:, i * third : (i + 1) * third] for i in range(3)]
    assert all(np.abs(panels[i] - panels[j]).max() > 20 for i, j in ((0, 1), (0, 2), (1, 2)))
    assert len(page.locator("#captions p").all()) == 3
    page.keyboard.press("3")
    page.locator("#shininess").fill("1")  # n = 2: a broad highlight
    browser.settled(page)
    shots["broad"] = browser.canvas_pixels(page).astype(int)
    triangles_before = page.locator("#tessellation-value").inner_text()
    page.keyboard.press("+")
    browser.settled(page)
    assert page.locator("#tessellation-value").inner_text() != triangles_before
    canvas = page.locator("#canvas").bounding_box()
    page.mouse.move(canvas["x"] + 90, canvas["y"] + 40)
    page.mouse.down()
    page.mouse.move(canvas["x"] + 140, canvas["y"] + 40, steps=4)
    page.mouse.up()
    eye = page.evaluate("window.shade.state.camera.eye")
    page.close()
    assert np.abs(shots["flat"] - shots["phong"]).max() > 30
    assert np.abs(shots["broad"] - shots["phong"]).mean() > 2
    assert abs(np.linalg.norm(eye) - np.linalg.norm([0.0, 1.2, 6.2])) < 1e-9 and eye[0] != 0.0  # orbit


@needs_browser
def test_without_webgpu_the_page_says_so(default_page, context):
    page = context.new_page()
    page.add_init_script("Object.defineProperty(Navigator.prototype, 'gpu', {get: () => undefined});")
    page.goto(default_page.as_uri())
    page.wait_for_selector("body[data-error]", timeout=30_000)
    assert page.evaluate("document.body.dataset.error") == "no-webgpu"
    text = page.locator("#message").inner_text()
    assert "WebGPU" in text and "shade render" in text and text.count(".") <= 1
    assert not page.locator("#canvas").is_visible() and not page.locator("#controls").is_visible()
    page.close()


# A machine so loaded that every animation frame comes 1.5 s late: a fixed 0.3 s wait after a key would
# read the old picture; browser.settled waits for the frames themselves.
LATE_FRAMES = (
    "const raf = window.requestAnimationFrame.bind(window);"
    "window.requestAnimationFrame = (cb) => raf((t) => setTimeout(() => cb(t), 1500));"
)


@needs_browser
def test_a_key_is_on_screen_after_settled_however_late_the_frames_come(default_page, context):
    flat = browser.open_view(context, default_page, "ui=0&model=flat")
    want = browser.canvas_pixels(flat)
    flat.close()
    page = browser.open_view(context, default_page, "ui=0&model=phong", init_script=LATE_FRAMES)
    phong = browser.canvas_pixels(page)
    assert np.abs(phong.astype(int) - want).max() > 20  # the key has something to change
    page.keyboard.press("1")
    browser.settled(page)
    assert browser.canvas_pixels(page).tobytes() == want.tobytes()
    page.close()


@needs_browser
def test_a_textured_mesh_in_chromium_matches_shade_render(context, tmp_path):
    scene = load_input(ROOT / "meshes" / "spot.obj")
    page = tmp_path / "spot.html"
    page.write_text(build_page(scene, (128, 128), "spot"))
    data = _data_of(page.read_text())
    assert len(data["textures"]) == 1 and data["nodes"][0]["texture"] == 0
    assert len(data["textures"][0]["mips"]) == len(scene.drawables()[0][0].material.texture.mips)
    (result,) = browser.compare_models(page, scene, (128, 128), models=["phong"], context=context)
    # Measured 99.1 % within 1 level, 99.7 % within 2: the two samplers' filtering arithmetic differs.
    assert result.within_2 > 0.99 and result.float_median < 5e-3, result.line()


@needs_browser
@pytest.mark.parametrize("which", ["default", "spot"])
def test_side_by_side_panels_are_fitted_labelled_and_divided(which, default_page, context, tmp_path):
    """As the demo's C mode: each panel's camera is camera.fitted's (the page computes the nodes'
    bounding volumes and the fit itself), each panel has its model's label, a divider between panels,
    and no sliver of a neighbouring sphere at a panel's edge."""
    from renderer.io.scene_file import scene_for_mesh
    from renderer.scene.camera import fitted
    from renderer.scene.framing import frame_for_size

    if which == "default":
        scene, path = load_default_scene(), default_page
    else:
        scene = scene_for_mesh(MESHES / "spot.obj")
        frame_for_size(scene, SIZE)
        path = tmp_path / "spot.html"
        path.write_text(build_page(scene, SIZE, "spot"))
    page = browser.open_view(context, path, "model=compare")
    third = SIZE[0] // 3
    offsets = page.evaluate("() => window.shade.MODEL_OFFSETS")
    model_fields = uniforms.layout(uniforms.MODEL)["fields"]
    assert offsets == {name: model_fields[name]["offset"] for name in offsets}
    volumes = page.evaluate("() => window.shade.boundingVolumes()")
    for (c_js, r_js, box_js), (c, r, box) in zip(volumes, scene.bounding_volumes(), strict=True):
        np.testing.assert_allclose(c_js, c, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(box_js, box, rtol=1e-6, atol=1e-6)
        assert r_js == pytest.approx(r, rel=1e-5)
    js = page.evaluate(
        "([w, h, t]) => { const s = window.shade;"
        " return s.fitted(s.state.camera, s.boundingVolumes(), w / h, t / h); }",
        [*SIZE, third],
    )
    want = fitted(scene.camera, scene.bounding_volumes(), SIZE[0] / SIZE[1], third / SIZE[1])
    for key in ("eye", "target", "up", "near", "far", "ortho_height"):
        np.testing.assert_allclose(js[key], getattr(want, key), rtol=1e-6, err_msg=key)
    labels = page.locator("#panels .panel")
    assert labels.count() == 3 and page.locator("#panels").is_visible()
    canvas = page.locator("#canvas").bounding_box()
    for i, model in enumerate(ShadingModel):
        assert labels.nth(i).inner_text().split("\n") == [model.title, model.caption]
        assert labels.nth(i).bounding_box()["x"] == pytest.approx(canvas["x"] + i * third, abs=1)
    style = "() => getComputedStyle(document.querySelectorAll('#panels .panel')[1]).borderLeftStyle"
    assert page.evaluate(style) == "solid"  # a divider between panels
    pixels = browser.canvas_pixels(page).astype(int)
    warm = pixels[..., 0] - pixels[..., 2] > 15  # the spheres' and spot's colours; floor and sky are grey
    for x in (0, third, 2 * third, SIZE[0]):
        edge = warm[:, max(0, x - 2) : x + 2]
        assert not edge.any(), f"a sliver of a mesh at x = {x}"
    page.keyboard.press("c")
    browser.settled(page)
    assert not page.locator("#panels").is_visible()  # only side by side
    page.close()


@needs_browser
@pytest.mark.parametrize("mode", ["incremental", "direct"])
def test_the_scanline_rasterizer_in_chromium_is_the_native_one(mode, default_page, context):
    """?rasterizer=scanline: the page runs wgsl/scanline.wgsl in WebGPU compute (page/scanline.js), and
    SwiftShader's walk is lavapipe's: the same covered pixels (coverage is decided in the shader, on the
    same 1/256-px grid), values within float32 rounding, the canvas within a level of the native PNG."""
    from renderer.gpu.offscreen_render import render_array, render_display

    scene = dataclasses.replace(load_default_scene(), rasterizer="scanline", scanline_mode=mode)
    for model in ShadingModel:
        page = browser.open_view(
            context, default_page, f"ui=0&model={model.value}&rasterizer=scanline&scanline_mode={mode}"
        )
        assert f"scanline rasterizer (compute, {mode})" in page.evaluate(
            "document.getElementById('status').textContent"
        )
        web, native = browser.float_pixels(page, SIZE), render_array(scene, SIZE, model)
        covered = native[..., 3] > 0
        # Measured: 0 differing pixels, values at most 4.5e-6 apart (p99 8e-7) for every model and mode.
        assert ((web[..., 3] > 0) != covered).sum() == 0
        assert np.abs(web[..., :3] - native[..., :3]).max(axis=2)[covered].max() < 2e-5
        shown = browser.canvas_pixels(page).astype(int)
        assert np.abs(shown - render_display(scene, SIZE, model)[..., :3].astype(int)).max() <= 1
        page.close()


@needs_browser
def test_the_pages_scanline_rasterizer_refuses_textures_in_one_line(context, tmp_path):
    page = tmp_path / "spot.html"
    page.write_text(build_page(load_input(ROOT / "meshes" / "spot.obj"), (64, 64), "spot"))
    with pytest.raises(
        ShadeError, match=r"the page did not draw in Chromium \(scanline\).*untextured meshes only"
    ):
        browser.open_view(context, page, "ui=0&rasterizer=scanline")
