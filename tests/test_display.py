"""The 8-bit display path (rgba8unorm-srgb target, what the PNGs of ``shade render`` and the turntable are
drawn into) against the float path it replaced there: the same picture to within one 8-bit level, nothing
non-finite handed out quietly, and each readback returning its own frame.
"""

import os
import sys
import threading

import numpy as np
import pytest
from PIL import Image

from renderer.errors import ShadeError
from renderer.gpu.offscreen import non_finite_pixels
from renderer.gpu.offscreen_render import render_array, render_display
from renderer.io import image_io
from renderer.io.scene_file import load_default_scene
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

SIZE = (192, 128)


def _bright_scene() -> Scene:
    """Colours far above 1 (clamped), a coloured background, both light kinds, a plane seen edge-on:
    every part of the conversion (clamp, the sRGB curve's linear toe and its power segment) is hit."""
    scene = Scene(
        camera=Camera(eye=(0.5, 1.0, 3.0)),
        lights=[PointLight((1.5, 2.0, 2.0), color=(3.0, 2.0, 1.0)), DirectionalLight((0.2, -1.0, -0.3))],
        ambient=(0.002, 0.003, 0.001),
        background=(0.001, 0.2, 0.9),
    )
    scene.add(Node("ball", build_shape("icosphere", {"subdivisions": 2}), material=Material(shininess=8.0)))
    scene.add(Node("floor", build_shape("plane", {"segments": 3}), translate=(0, -1, 0), scale=(3, 1, 3),
                   material=Material(emissive=(0.0, 0.0, 0.001), diffuse=(0.05, 0.04, 0.03))))  # fmt: skip
    return scene


SCENES = {"default": load_default_scene, "bright": _bright_scene}


@pytest.mark.parametrize("srgb", [True, False], ids=["srgb", "linear"])
@pytest.mark.parametrize("model", list(ShadingModel))
@pytest.mark.parametrize("name", list(SCENES))
def test_display_image_is_the_float_image_converted_within_one_level(name, model, srgb):
    scene = SCENES[name]()
    expected = image_io.to_8bit(render_array(scene, SIZE, model=model), encode_srgb=srgb)
    display = render_display(scene, SIZE, model=model, srgb=srgb)
    assert display.shape == (SIZE[1], SIZE[0], 4) and display.dtype == np.uint8
    diff = np.abs(display[..., :3].astype(int) - expected.astype(int))
    assert diff.max() <= 1
    # Off by one only where the exact value sits near a rounding boundary, not as a systematic shift.
    assert (diff > 0).mean() < 0.15
    assert (display[..., 3] == 255).all()  # finite everywhere, background included


def test_gouraud_linear_interpolation_on_the_display_path():
    scene = _bright_scene()
    kw = {"model": ShadingModel.GOURAUD, "interpolation": Interpolation.LINEAR}
    expected = image_io.to_8bit(render_array(scene, SIZE, **kw))
    assert np.abs(render_display(scene, SIZE, **kw)[..., :3].astype(int) - expected).max() <= 1


def test_msaa_display_is_the_float_resolve_converted():
    scene = _bright_scene()
    expected = image_io.to_8bit(render_array(scene, SIZE, model=ShadingModel.FLAT, msaa=4))
    np.testing.assert_array_equal(
        render_display(scene, SIZE, model=ShadingModel.FLAT, msaa=4)[..., :3], expected
    )


def _nan_scene() -> Scene:
    # A NaN colour cannot come from a scene file (load rejects it); built directly it reaches the GPU.
    scene = _bright_scene()
    scene.roots[0].material = Material(diffuse=(float("nan"), 0.3, 0.2))
    return scene


@pytest.mark.parametrize("model", list(ShadingModel))
def test_non_finite_pixels_are_flagged_not_quietly_written(model):
    scene = _nan_scene()
    linear = render_array(scene, SIZE, model=model)
    nan = ~np.isfinite(linear[..., :3]).all(axis=2)
    assert nan.sum() > 100  # the ball's pixels
    display = render_display(scene, SIZE, model=model, check=False)
    np.testing.assert_array_equal(display[..., 3] == 0, nan)
    with pytest.raises(ShadeError, match=r"\d+ non-finite pixels"):
        render_display(scene, SIZE, model=model)


def test_non_finite_pixels_counts_every_alpha_below_255():
    """The count against the plain comparison, for alphas 0, 1, 127, 254 (one step off) among 255s, and
    for layouts that take the fallback (a strided view, a flipped one)."""
    rng = np.random.default_rng(2)
    display = rng.integers(0, 256, (17, 19, 4), dtype=np.uint8)
    display[..., 3] = 255
    for k, (y, x) in enumerate([(0, 0), (3, 5), (16, 18), (8, 2)]):
        display[y, x, 3] = (0, 1, 127, 254)[k]
    display[2, 2, :3] = 255  # a white pixel with alpha 255 is not counted
    assert non_finite_pixels(display) == 4
    assert non_finite_pixels(display[::2]) == int((display[::2, :, 3] != 255).sum())
    assert non_finite_pixels(display[::-1]) == 4
    display[..., 3] = 255
    assert non_finite_pixels(display) == 0


def test_each_readback_is_its_own_frame():
    """The readback maps without wgpu-py's extra empty submit: alternate two different frames and check
    every read returns the frame just drawn, never the one before."""
    scene = _bright_scene()
    first = {m: render_array(scene, SIZE, model=m) for m in (ShadingModel.FLAT, ShadingModel.PHONG)}
    first_display = {m: render_display(scene, SIZE, model=m) for m in first}
    assert not np.array_equal(first[ShadingModel.FLAT], first[ShadingModel.PHONG])
    for _ in range(3):
        for m in first:
            np.testing.assert_array_equal(render_array(scene, SIZE, model=m), first[m])
            np.testing.assert_array_equal(render_display(scene, SIZE, model=m), first_display[m])


def test_png_writer_drops_alpha_and_keeps_every_frame(tmp_path):
    rng = np.random.default_rng(1)
    frames = [rng.integers(0, 256, (5, 7, 4), dtype=np.uint8) for _ in range(5)]
    with image_io.PngWriter() as writer:
        for i, f in enumerate(frames):
            writer.write(tmp_path / f"{i}.png", f)
    image_io.save_png_8bit(tmp_path / "rgb.png", frames[0][..., :3])  # a non-contiguous RGB view
    for i, f in enumerate(frames):
        np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / f"{i}.png")), f[..., :3])
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "rgb.png")), frames[0][..., :3])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="per-thread nice values are Linux's")
def test_png_writer_nice_lowers_its_threads_alone_and_keeps_the_bytes(tmp_path):
    """``PngWriter(nice=N)``: every worker thread runs N nice levels below the caller, the caller's own
    priority is left as it was, and the files are those of the default pool byte for byte."""
    me = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
    frames = [np.random.default_rng(i).integers(0, 256, (6, 9, 4), dtype=np.uint8) for i in range(6)]
    seen = []

    def priority(_):
        seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))

    for nice, folder in ((0, tmp_path / "plain"), (7, tmp_path / "niced")):
        folder.mkdir()
        seen.clear()
        with image_io.PngWriter(workers=3, nice=nice) as pool:
            for i, f in enumerate(frames):
                pool.write(folder / f"{i}.png", f)
                pool.submit(priority, i)
        assert seen and set(seen) == {min(19, me + nice)}
    assert os.getpriority(os.PRIO_PROCESS, threading.get_native_id()) == me
    for i in range(len(frames)):
        assert (tmp_path / "niced" / f"{i}.png").read_bytes() == (
            tmp_path / "plain" / f"{i}.png"
        ).read_bytes()
