"""The windowed demo under Xvfb: the window shows what the offscreen renderer draws, the keys work,
resizing and minimising do not crash, and without a display it says so in one line."""

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from renderer.app.demo import Demo, parse_script
from renderer.errors import ShadeError
from renderer.io.scene_file import load_default_scene
from renderer.scene import orbit
from renderer.scene.camera import Camera
from renderer.scene.materials import ShadingModel

SIZE = "320x180"


@pytest.fixture(scope="module")
def display():
    """A private Xvfb server (installed by ./bootstrap.sh test), or the one in $SHADE_TEST_DISPLAY."""
    if os.environ.get("SHADE_TEST_DISPLAY"):
        yield os.environ["SHADE_TEST_DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.fail("Xvfb is not installed: apt-get install xvfb (./bootstrap.sh test does it as root)")
    for n in range(91, 120):
        if not os.path.exists(f"/tmp/.X11-unix/X{n}") and not os.path.exists(f"/tmp/.X{n}-lock"):
            break
    proc = subprocess.Popen(
        ["Xvfb", f":{n}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    for _ in range(100):
        if os.path.exists(f"/tmp/.X11-unix/X{n}"):
            break
        time.sleep(0.05)
    yield f":{n}"
    proc.terminate()
    proc.wait(timeout=10)


def demo(display, script, *args, env_extra=None):
    env = {**os.environ, "DISPLAY": display, **(env_extra or {})}
    return subprocess.run(
        [sys.executable, "-m", "renderer", "demo", "--size", SIZE, *args, "--script", script],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def _img(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def test_window_matches_the_offscreen_render(display, tmp_path):
    shot, ref = tmp_path / "window.png", tmp_path / "offscreen.png"
    r = demo(display, f"key:3, screenshot:{shot}, quit")
    assert r.returncode == 0, r.stderr
    r2 = subprocess.run(
        [sys.executable, "-m", "renderer", "render", "--model", "phong", "--size", SIZE, "-o", str(ref)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r2.returncode == 0, r2.stderr
    a, b = _img(shot), _img(ref)
    assert a.shape == b.shape == (180, 320, 3)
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
    r = subprocess.run(
        [sys.executable, "-m", "renderer", "demo", "--script", "quit"],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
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
    r = subprocess.run(
        [sys.executable, "-m", "renderer", "demo", "--size", "16384x16384", "--script", "quit"],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "DISPLAY": display},
    )
    assert r.returncode == 1 and r.stderr.strip().splitlines() == [
        "shade: error: window size 16384x16384: each side must be at most 8192"
    ], r.stderr


def test_tiny_panels_and_endless_tessellation_stay_quiet_and_bounded(display, tmp_path):
    shot = tmp_path / "tiny.png"
    plus = ", ".join(["key:+"] * 12)
    r = demo(display, f"resize:2x40, key:c, wait:1, resize:1x1, wait:1, resize:320x180, {plus}, "
                      f"screenshot:{shot}, quit")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "Warning" not in r.stderr, r.stderr  # no divide-by-zero for panels under 3 px
    assert "would exceed the demo's budget of 2,000,000" in r.stdout
    assert Image.open(shot).size == (320, 180)


def test_screenshots_in_one_second_get_their_own_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    d = Demo(load_default_scene())
    names = [d.screenshot_name() for _ in range(3)]
    assert len(set(names)) == 3
    (tmp_path / names[0]).write_bytes(b"taken")
    assert Demo(load_default_scene()).screenshot_name() not in names[:1]
