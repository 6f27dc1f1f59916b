"""The windowed demo under Xvfb: the window shows what the offscreen renderer draws, the keys work,
resizing and minimising do not crash, and without a display it says so in one line."""

import ctypes
import os
import select
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import CHILD_TIMEOUT, ROOT, shade
from PIL import Image

from renderer.app.demo import Demo, parse_script
from renderer.errors import ShadeError
from renderer.io.scene_file import load_default_scene
from renderer.scene import orbit
from renderer.scene.camera import Camera
from renderer.scene.materials import ShadingModel

SIZE = "320x180"
LABEL_ROWS = 52  # a panel's label box: two lines of text from row 4


@pytest.fixture(scope="module")
def display():
    """A private Xvfb server (installed by ./bootstrap.sh test), or the one in $SHADE_TEST_DISPLAY."""
    if os.environ.get("SHADE_TEST_DISPLAY"):
        yield os.environ["SHADE_TEST_DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.fail("Xvfb is not installed: apt-get install xvfb (./bootstrap.sh test does it as root)")
    # Xvfb picks a free display itself and writes its number once it accepts connections: no race with
    # another suite's Xvfb for a number, and no guess at how long a loaded machine takes to start one.
    ready, write_end = os.pipe()
    proc = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write_end), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        pass_fds=(write_end,),
    )
    os.close(write_end)
    with os.fdopen(ready) as f:
        n = f.readline().strip() if select.select([f], [], [], 120)[0] else ""  # 120 s: only a hang
    if not n.isdigit():
        proc.kill()
        pytest.fail(f"Xvfb did not start (exit status {proc.wait()})")
    yield f":{n}"
    proc.terminate()
    proc.wait(timeout=10)


def demo(display, script, *args, env_extra=None, size=SIZE):
    # faulthandler: a demo process has (rarely, under heavy load) died of SIGSEGV; if it happens again the
    # failing test's stderr shows the Python stack it died in.
    env = {**os.environ, "DISPLAY": display, "PYTHONFAULTHANDLER": "1", **(env_extra or {})}
    return shade("demo", "--size", size, *args, "--script", script, env=env)


def _img(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def test_window_matches_the_offscreen_render(display, tmp_path):
    shot, ref = tmp_path / "window.png", tmp_path / "offscreen.png"
    r = demo(display, f"key:3, screenshot:{shot}, quit")
    assert r.returncode == 0, r.stderr
    r2 = shade("render", "--model", "phong", "--size", SIZE, "-o", ref)
    assert r2.returncode == 0, r2.stderr
    a, b = _img(shot), _img(ref)
    assert a.shape == b.shape == (180, 320, 3)
    # The label (model name and what it computes where) sits in the top-left corner; the rest is the frame.
    assert np.abs(a[4:44, 4:200] - b[4:44, 4:200]).max() > 100
    a, b = a[LABEL_ROWS:], b[LABEL_ROWS:]
    diff = np.abs(a - b).max(axis=2)
    # The window's sRGB surface encodes in hardware, the PNG in NumPy: at most a level of rounding.
    assert (diff <= 1).mean() > 0.999 and diff.max() <= 2, f"max {diff.max()}"


def test_keys_change_the_picture_and_side_by_side_shows_three_models(display, tmp_path):
    shots = {k: tmp_path / f"{k}.png" for k in ("flat", "phong", "compare", "orbit", "wire")}
    script = (
        f"key:1, screenshot:{shots['flat']}, key:3, screenshot:{shots['phong']}, key:c, "
        f"screenshot:{shots['compare']}, key:c, orbit:40,15, screenshot:{shots['orbit']}, key:w, "
        f"screenshot:{shots['wire']}, quit"
    )
    r = demo(display, script)
    assert r.returncode == 0, r.stderr
    img = {k: _img(p) for k, p in shots.items()}
    assert np.abs(img["flat"] - img["phong"]).max() > 30
    assert np.abs(img["phong"] - img["orbit"]).mean() > 3
    edges = np.abs(img["wire"] - img["orbit"]).max(axis=2) > 40  # the overlay's dark lines
    assert edges.sum() > 300 and (img["wire"][edges] <= img["orbit"][edges]).all()
    w = img["compare"].shape[1] // 3
    thirds = [img["compare"][:, i * w : (i + 1) * w] for i in range(3)]
    for i in range(3):
        for j in range(i + 1, 3):
            assert np.abs(thirds[i] - thirds[j]).max() > 20, f"panels {i} and {j} look the same"


def test_resize_and_minimise_do_not_crash(display, tmp_path):
    shot = tmp_path / "after.png"
    r = demo(display, f"resize:200x120, wait:2, resize:0x0, wait:2, resize:400x200, screenshot:{shot}, quit")
    assert r.returncode == 0, r.stderr
    assert Image.open(shot).size == (400, 200)


def test_tessellation_keys_rebuild_builtin_shapes(display, tmp_path):
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    r = demo(display, f"key:1, screenshot:{a}, key:+, key:+, screenshot:{b}, quit")
    assert r.returncode == 0, r.stderr
    # Finer spheres: the flat facets get smaller, so the image has many more distinct colours.
    assert len(np.unique(_img(b).reshape(-1, 3), axis=0)) > len(np.unique(_img(a).reshape(-1, 3), axis=0))


def test_without_a_display_it_says_so_in_one_line():
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = shade("demo", "--script", "quit", env=env)
    assert r.returncode == 1
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "no display" in r.stderr
    assert "shade render" in r.stderr


def test_bad_scripts_are_one_line_errors():
    with pytest.raises(ShadeError, match="unknown action 'jump'"):
        parse_script("key:1, jump:3")
    with pytest.raises(ShadeError, match="orbit needs two numbers"):
        parse_script("orbit:30")
    assert parse_script("orbit:30,0, quit") == [("orbit", "30,0"), ("quit", "")]


def test_keys_set_state_and_unknown_keys_do_nothing():
    d = Demo(load_default_scene())
    d.dirty = False
    d.press("2")
    assert d.model is ShadingModel.GOURAUD and d.dirty
    d.dirty = False
    d.press("x")
    assert not d.dirty  # nothing changed: nothing will be redrawn
    d.press("c")
    d.press("i")
    assert d.compare and d.interpolation.value == "linear"


def test_orbit_zoom_pan_keep_the_camera_sane():
    cam = Camera(eye=(0, 1, 5), target=(0, 0, 0))
    r0 = np.linalg.norm(np.subtract(cam.eye, cam.target))
    turned = orbit.orbit(cam, 90, 30)
    assert np.linalg.norm(np.subtract(turned.eye, turned.target)) == pytest.approx(r0)
    top = orbit.orbit(cam, 0, 500)  # clamped short of the pole: up never parallel to the view
    top.view_from_world()
    assert orbit.zoom(cam, 0.5).eye[2] == pytest.approx(2.5)
    moved = orbit.pan(cam, 0.1, 0)
    np.testing.assert_allclose(np.subtract(moved.eye, cam.eye), np.subtract(moved.target, cam.target))


def test_orbit_turns_about_the_cameras_own_up():
    cam = Camera(eye=(5.0, 0.0, 0.0), target=(0, 0, 0), up=(0.0, 0.0, 1.0))
    turned = orbit.orbit(cam, 90.0, 0.0)
    np.testing.assert_allclose(turned.eye, (0.0, 5.0, 0.0), atol=1e-12)  # about +Z, not +Y
    assert turned.up == cam.up
    np.testing.assert_allclose(orbit.orbit(cam, 0.0, 0.0).eye, cam.eye, atol=1e-12)


def test_window_and_notebook_events_reach_the_same_handlers():
    """rendercanvas's events (the GLFW window's typed keys, drags, wheel notches) drive the demo's state."""
    d = Demo(load_default_scene(), size=(320, 180))
    d.on_event({"event_type": "char", "data": "2"})
    assert d.model is ShadingModel.GOURAUD
    cam = d.scene.camera
    r0 = np.linalg.norm(np.subtract(cam.eye, cam.target))
    d.on_event({"event_type": "pointer_down", "x": 10.0, "y": 10.0, "button": 1, "modifiers": ()})
    d.on_event({"event_type": "pointer_move", "x": 35.0, "y": 10.0, "modifiers": ()})
    d.on_event({"event_type": "pointer_up", "x": 35.0, "y": 10.0, "button": 1, "modifiers": ()})
    np.testing.assert_allclose(d.scene.camera.eye, orbit.orbit(cam, -10.0, 0.0).eye)  # 0.4° per pixel
    d.on_event({"event_type": "wheel", "dx": 0.0, "dy": -200.0, "modifiers": ()})  # two notches closer
    r1 = np.linalg.norm(np.subtract(d.scene.camera.eye, d.scene.camera.target))
    assert r1 == pytest.approx(0.81 * r0)
    target = np.array(d.scene.camera.target)
    d.on_event({"event_type": "pointer_down", "x": 0.0, "y": 0.0, "button": 2, "modifiers": ()})
    d.on_event({"event_type": "pointer_move", "x": 18.0, "y": 0.0, "modifiers": ()})
    assert np.linalg.norm(np.array(d.scene.camera.target) - target) > 0  # right-drag pans
    d.on_event({"event_type": "key_down", "key": "Escape", "modifiers": ()})
    assert not d.running


# --- hostile input (issue #18): refused before GLFW or wgpu-native can abort the process -------------


def test_window_sizes_are_checked_before_the_native_layers(display):
    for script, message in [("resize:-1x-1", "resize needs WxH with whole numbers"),
                            ("resize:16384x16384", "larger than the window limit 8192x8192")]:  # fmt: skip
        with pytest.raises(ShadeError, match=message):
            parse_script(script)
    r = shade("demo", "--size", "16384x16384", "--script", "quit", env={**os.environ, "DISPLAY": display})
    assert r.returncode == 1 and r.stderr.strip().splitlines() == [
        "shade: error: window size 16384x16384: each side must be at most 8192"
    ], r.stderr


# A floor of 255x255 squares (130,050 triangles): one + makes 510x510 (520,200), the next would make
# 1020x1020 (2,080,800), over the demo's budget. Two steps reach the bound, which the default scene (three
# icospheres and a floor) reached only at its tenth, after building and drawing 1.5 million triangles.
FLOOR_NEAR_THE_BUDGET = """
[camera]
eye = [0.0, 3.0, 3.0]
[[lights]]
type = "point"
position = [0.0, 2.0, 1.0]
[[nodes]]
mesh = { shape = "plane", segments = 255 }
"""


def test_tiny_panels_and_endless_tessellation_stay_quiet_and_bounded(display, tmp_path):
    """Panels under 3 px draw without a warning; + pressed past the triangle budget is refused each time
    and the scene stays as it was (each refusal counts the same next step)."""
    scene, shot = tmp_path / "floor.toml", tmp_path / "tiny.png"
    scene.write_text(FLOOR_NEAR_THE_BUDGET)
    plus = ", ".join(["key:+"] * 4)
    r = demo(display, f"resize:2x40, key:c, wait:1, resize:1x1, wait:1, resize:320x180, {plus}, "
                      f"screenshot:{shot}, quit", str(scene))  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "Warning" not in r.stderr, r.stderr  # no divide-by-zero for panels under 3 px
    refusals = [line for line in r.stdout.splitlines() if "would exceed the demo's budget" in line]
    refused = (
        "tessellation: 2,080,800 triangles would exceed the demo's budget of 2,000,000; press - for coarser"
    )
    assert refusals == [refused] * 3, r.stdout
    assert Image.open(shot).size == (320, 180)


def test_screenshots_in_one_second_get_their_own_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = Demo(load_default_scene())
    names = [d.screenshot_name() for _ in range(3)]
    assert len(set(names)) == 3
    (tmp_path / names[0]).write_bytes(b"taken")
    assert Demo(load_default_scene()).screenshot_name() not in names[:1]


# --- what a student sees: labels, help, profile (issue #20) -------------------------------------------


def _label_box(lines, panel_w):
    """The label as the demo draws it: the largest of its font sizes that fits the panel."""
    from renderer.io.text import text_box

    for size in (14, 12, 10):
        box = text_box(lines, size=size)
        if box.shape[1] <= panel_w - 8:
            return box
    return box[:, : panel_w - 8]


def _glyphs_drawn(shot, box, at):
    """Fraction of the label's opaque white glyph pixels that are white in the screenshot at ``at``."""
    x, y = at
    glyph = (box[..., 3] == 255) & (box[..., :3].min(axis=2) == 255)
    region = shot[y : y + box.shape[0], x : x + box.shape[1]]
    return (region[glyph].min(axis=1) >= 250).mean(), int(glyph.sum())


def test_each_panel_is_labelled_and_framed_as_the_offscreen_render(display, tmp_path):
    from renderer.gpu.offscreen_render import render_array
    from renderer.io.image_io import to_8bit
    from renderer.scene.camera import fitted

    shot = tmp_path / "side.png"
    r = demo(display, f"key:c, screenshot:{shot}, quit", size="900x300")
    assert r.returncode == 0, r.stderr
    img = _img(shot)
    expected = {
        ShadingModel.FLAT: ["Flat", "per triangle, centroid"],
        ShadingModel.GOURAUD: ["Gouraud", "per vertex, colours interpolated"],
        ShadingModel.PHONG: ["Phong", "per fragment, normals interpolated"],
    }
    scene = load_default_scene()
    panel_cam = fitted(scene.camera, scene.bounding_volumes(), scene.size[0] / scene.size[1], 300 / 300)
    boxes = [_label_box(lines, 300) for lines in expected.values()]
    for i, model in enumerate(ShadingModel):
        drawn, count = _glyphs_drawn(img, boxes[i], (300 * i + 4, 4))
        assert count > 100 and drawn > 0.99, f"{model.value}: label glyphs {drawn:.2f} of {count}"
        for j in range(3):  # another panel's label is not what this one shows
            if j != i:
                assert _glyphs_drawn(img, boxes[j], (300 * i + 4, 4))[0] < 0.9
        # Below the label the panel is the offscreen render of the panel's own (fitted) camera.
        scene.camera = panel_cam
        ref = to_8bit(render_array(scene, (300, 300), model=model)).astype(int)
        panel = img[:, 300 * i : 300 * (i + 1)]
        # Without the label and the divider lines between panels (a column each side of a border).
        diff = np.abs(panel[LABEL_ROWS:, 1:-1] - ref[LABEL_ROWS:, 1:-1]).max(axis=2)
        assert (diff <= 1).mean() > 0.999 and diff.max() <= 2, f"{model.value}: max {diff.max()}"
    # Fitted: every sphere is whole in every panel (no sphere cut at a panel border).
    for node, world in scene.drawables():
        if node.mesh.shape is not None and node.mesh.shape[0] == "icosphere":
            right = np.cross(panel_cam.forward(), (0.0, 1.0, 0.0))
            sides = world[:3, 3] + np.outer((-1.0, 1.0), right / np.linalg.norm(right))
            assert (panel_cam.project(sides, (300, 300))[:, 0] > 2).all()
            assert (panel_cam.project(sides, (300, 300))[:, 0] < 297).all()
    # A divider between the panels: dark and light columns at each border.
    for x in (300, 600):
        assert img[:, x - 1].max() <= 1 and img[:, x].min() >= 230


def test_help_overlay_appears_and_disappears(display, tmp_path):
    from renderer.app.demo_keys import DEMO_KEYS
    from renderer.io.text import text_box

    a, b, c = (tmp_path / f"{k}.png" for k in "abc")
    r = demo(
        display, f"key:3, screenshot:{a}, key:h, screenshot:{b}, key:h, screenshot:{c}, quit", size="800x400"
    )
    assert r.returncode == 0, r.stderr
    assert DEMO_KEYS.splitlines()[0] in r.stdout  # printed too
    ia, ib, ic = _img(a), _img(b), _img(c)
    lines = ["shade demo: keys and mouse (H hides this)", "", *DEMO_KEYS.splitlines()]
    box = text_box(lines, size=13, background=(0, 0, 0, 225), pad=10)
    at = ((800 - box.shape[1]) // 2, max(4, (400 - box.shape[0]) // 2))
    drawn, count = _glyphs_drawn(ib, box, at)
    assert count > 1000 and drawn > 0.99
    assert _glyphs_drawn(ia, box, at)[0] < 0.5 and _glyphs_drawn(ic, box, at)[0] < 0.5
    assert np.abs(ia - ic).max() <= 1  # gone again: the frame as it was


def _edges_crossed(scene, node_name, size, p0, p1):
    """Independent reference: the node's mesh edges between two front-facing faces, projected with the
    camera (pixel centres at +0.5), where the segment p0-p1 crosses them: distances along it."""
    node, world = next((n, w) for n, w in scene.drawables() if n.name == node_name)
    pos = (np.c_[node.mesh.positions, np.ones(len(node.mesh.positions))] @ world.T)[:, :3]
    px = scene.camera.project(pos, size) + 0.5
    centre = pos.mean(axis=0)
    faces = node.mesh.faces
    normal = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    centroid = pos[faces].mean(axis=1)
    normal *= np.sign(np.einsum("ij,ij->i", normal, centroid - centre))[:, None]  # outward
    front = np.einsum("ij,ij->i", normal, centroid - np.asarray(scene.camera.eye)) < 0
    owners = {}
    for f, tri in enumerate(faces):
        for k in range(3):
            e = tuple(sorted((tri[k], tri[(k + 1) % 3])))
            owners.setdefault(e, []).append(f)
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    r = p1 - p0
    out = []
    for (va, vb), fs in owners.items():
        if len(fs) != 2 or not front[fs].all():
            continue
        a, e = px[va], px[vb] - px[va]
        den = r[0] * e[1] - r[1] * e[0]
        if abs(den) < 1e-12:
            continue
        q = a - p0
        s, u = (q[0] * e[1] - q[1] * e[0]) / den, (q[0] * r[1] - q[1] * r[0]) / den
        if 0 <= s <= 1 and 0 <= u <= 1:
            near_vertex = min(u, 1 - u) * np.hypot(*e) < 1.5
            out.append((s * np.hypot(*r), near_vertex))
    return sorted(out)


def test_profile_samples_the_float_image_and_marks_the_meshs_edges(display, tmp_path):
    import json

    from renderer.gpu.offscreen_render import render_array
    from renderer.measure.seeing import luminance
    from renderer.scene.camera import fitted

    side, single, shot = tmp_path / "side.json", tmp_path / "single.json", tmp_path / "profile.png"
    script = (
        "key:c, key:p, profile:30,200,180,110, "
        f"saveprofile:{side}, key:c, key:3, profile:250,118,350,130, saveprofile:{single}, "
        f"screenshot:{shot}, quit"
    )
    r = demo(display, script, size="600x400")
    assert r.returncode == 0, r.stderr
    assert "edges crossed" in r.stdout  # the numbers are printed
    plot_h = 152  # the plot under the image: 38 % of 400 rows
    scene = load_default_scene()
    camera = scene.camera
    # Side by side: each model's profile is its panel's float image (fitted camera) along the line.
    data = json.loads(side.read_text())
    assert set(data) == {"flat", "gouraud", "phong"}
    aspect = scene.size[0] / scene.size[1]
    scene.camera = fitted(camera, scene.bounding_volumes(), aspect, 200 / (400 - plot_h))
    for model in ShadingModel:
        lum = luminance(render_array(scene, (200, 400 - plot_h), model=model))
        p = data[model.value]
        px = np.array(p["pixels"])
        np.testing.assert_array_equal(np.array(p["luminance"], dtype=float), lum[px[:, 1], px[:, 0]])
        assert p["start"] == [30, 200] and p["end"] == [180, 110]
    assert len({len(p["crossings"]) for p in data.values()}) == 1  # the same edges for every model
    # One model: the crossed edges are the middle sphere's projected edges the line crosses.
    data = json.loads(single.read_text())["phong"]
    scene.camera = camera
    lum = luminance(render_array(scene, (600, 400 - plot_h), model=ShadingModel.PHONG))
    px = np.array(data["pixels"])
    np.testing.assert_array_equal(np.array(data["luminance"], dtype=float), lum[px[:, 1], px[:, 0]])
    found = sorted(c["distance"] for c in data["crossings"])
    reference = _edges_crossed(scene, "gouraud", (600, 400 - plot_h), (250, 118), (350, 130))
    assert len(reference) >= 8
    for d in found:
        assert min(abs(d - r) for r, _ in reference) < 1e-6, f"marked edge at {d} is not a mesh edge"
    for d, near_vertex in reference:
        if not near_vertex:
            assert min(abs(d - f) for f in found) < 1e-6, f"mesh edge crossed at {d} not marked"
    # Phong: the intensity jumps are small beside flat's (measured as edge_visibility measures them).
    jumps = [c["intensity_jump"] for c in data["crossings"] if c["intensity_jump"] is not None]
    assert jumps and max(jumps) < 0.02
    # The screenshot shows the plot under the image: a light panel in the bottom rows.
    assert _img(shot)[400 - plot_h + 5 :].mean() > 180


def test_a_scanline_scene_runs_in_the_demo_and_refuses_what_it_cannot_do(display, tmp_path):
    """A scene file with rasterizer = "scanline": the demo draws it (screen-space interpolation), and the
    wireframe and interpolation keys say in one line why they do nothing there."""
    scene = tmp_path / "scanline.toml"
    scene.write_text(
        'rasterizer = "scanline"\n' + (ROOT / "tests" / "scenes" / "torus_cube.toml").read_text()
    )
    shot = tmp_path / "scanline.png"
    r = demo(display, f"key:w, key:i, key:2, screenshot:{shot}, quit", str(scene))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("no wireframe overlay") == 2
    assert _img(shot).std() > 5  # something drawn


def test_the_stepping_view_shows_the_traced_walk_and_its_keys_step_it(display, tmp_path):
    """T opens the scanline stepping view; N, M step it; ] picks another triangle; T leaves. The window
    shows the figure the stepper draws from the scanline rasterizer's own trace (computed here again, in
    this process, on the same GPU), and prints the same values."""
    from renderer.app.stepper import SCANLINE, StepView

    shots = {k: tmp_path / f"{k}.png" for k in ("steps", "other", "left")}
    script = (
        f"key:2, key:t, key:n, key:n, key:m, screenshot:{shots['steps']}, key:], "
        f"screenshot:{shots['other']}, key:t, screenshot:{shots['left']}, quit"
    )
    r = demo(display, script, size="640x360")
    assert r.returncode == 0, r.stderr
    printed = []
    view = StepView(printed.append)
    view.refresh(load_default_scene(), ShadingModel.GOURAUD, (640, 360))
    for key in "nnm":
        view.press(key)
    expected = view.image((640, 360))[..., :3].astype(int)
    img = {k: _img(p) for k, p in shots.items()}
    # The window's sRGB surface re-encodes the overlay's sRGB texture: at most a level of rounding.
    diff = np.abs(img["steps"] - expected).max(axis=2)
    assert diff.max() <= 1, f"max {diff.max()}"
    assert "\n".join(printed) in r.stdout  # the same header and scanline values, printed as stepped
    # The current span is outlined in the scanline colour; the other triangle is another figure; T leaves.
    assert (np.abs(img["steps"] - SCANLINE).max(axis=2) == 0).sum() > 200
    assert np.abs(img["other"] - img["steps"]).max(axis=2).astype(bool).mean() > 0.05
    assert np.abs(img["left"] - img["steps"]).max(axis=2).astype(bool).mean() > 0.5


def move_pointer(display: str, moves: int = 20) -> None:
    """Window-system events for the demo (the pointer moved over its window, at the screen's corner),
    through Xlib itself (libX11 comes with Xvfb)."""
    x11 = ctypes.CDLL("libX11.so.6")
    x11.XOpenDisplay.restype, x11.XOpenDisplay.argtypes = ctypes.c_void_p, [ctypes.c_char_p]
    x11.XDefaultRootWindow.restype, x11.XDefaultRootWindow.argtypes = ctypes.c_ulong, [ctypes.c_void_p]
    x11.XWarpPointer.argtypes = [ctypes.c_void_p, ctypes.c_ulong, ctypes.c_ulong, *[ctypes.c_int] * 2,
                                 *[ctypes.c_uint] * 2, *[ctypes.c_int] * 2]  # fmt: skip
    x11.XFlush.argtypes = x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
    d = x11.XOpenDisplay(display.encode())
    assert d, f"cannot open display {display}"
    try:
        root = x11.XDefaultRootWindow(d)
        for i in range(moves):
            x11.XWarpPointer(d, 0, root, 0, 0, 0, 0, 20 + 7 * i % 100, 20 + 3 * i % 60)
            x11.XFlush(d)
    finally:
        x11.XCloseDisplay(d)


SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]


@pytest.mark.parametrize("signum, status, word", SIGNALS, ids=["INT", "TERM"])
def test_a_signal_ends_the_demo_waiting_for_input_in_one_line(display, tmp_path, signum, status, word):
    """The demo sleeps in GLFW until its window gets input. A Ctrl-C or SIGTERM then did nothing (GLFW
    goes on waiting when a signal interrupts it); once the pointer moved, the handler ran inside a GLFW
    callback (ctypes), which printed the KeyboardInterrupt and dropped it: the demo went on (pyGLFW
    passes other exceptions on, so a SIGTERM ended it then). Now it ends 130 / 143 with the command's
    one line, the pointer moving or not."""
    ready = tmp_path / "ready.png"
    p = subprocess.Popen(
        [sys.executable, "-m", "renderer", "demo", "--size", SIZE, "--script", f"screenshot:{ready}"],
        env={**os.environ, "DISPLAY": display, "PYTHONPATH": str(ROOT), "PYTHONFAULTHANDLER": "1"},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + CHILD_TIMEOUT  # only a hang reaches it
        while not ready.exists() and p.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert p.poll() is None, f"ended before the signal: nothing was tested\n{p.communicate()[1]}"
        p.send_signal(signum)  # the script has run to its end: the demo waits for input
        deadline = time.monotonic() + 60  # a guard: only a demo that goes on reaches it
        while p.poll() is None and time.monotonic() < deadline:
            move_pointer(display)
            time.sleep(0.1)
        assert p.poll() is not None, "the demo went on after the signal"
        stderr = p.communicate(timeout=CHILD_TIMEOUT)[1]
    finally:
        p.kill()
    assert p.returncode == status, stderr[-3000:]
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr[-3000:]
    assert stderr.strip().splitlines()[-1] == f"shade: {word}; nothing half-written", stderr[-3000:]
