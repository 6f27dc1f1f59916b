"""shade in Jupyter: the course notebook executed headless by a real kernel (nbclient + ipykernel, no
browser), its pictures equal to ``shade render``'s; and the interactive view driven by the events a
frontend would send, drawn through the rendercanvas Jupyter canvas and matching the offscreen render."""

import base64
import io

import nbformat
import numpy as np
import pytest
from conftest import ROOT
from nbclient import NotebookClient
from PIL import Image

from renderer.app import notebook as nb
from renderer.gpu.offscreen_render import render_array, render_display
from renderer.io.image_io import to_8bit
from renderer.io.scene_file import load_default_scene
from renderer.scene.camera import fitted
from renderer.scene.materials import ShadingModel

NOTEBOOK = ROOT / "notebooks" / "shading-models.ipynb"


def _png(data: bytes | str) -> np.ndarray:
    raw = base64.b64decode(data) if isinstance(data, str) else data
    return np.asarray(Image.open(io.BytesIO(raw)).convert("RGB")).astype(int)


@pytest.fixture(scope="module")
def executed(tmp_path_factory):
    book = nbformat.read(NOTEBOOK, as_version=4)
    cwd = tmp_path_factory.mktemp("notebook")
    NotebookClient(
        book, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(cwd)}}
    ).execute()
    return [c for c in book.cells if c.cell_type == "code"]


def _outputs(cell, mime):
    return [o["data"][mime] for o in cell.outputs if "data" in o and mime in o["data"]]


def test_the_notebook_runs_and_shows_scenes_and_frames_as_shade_render_does(executed):
    scene_cell, frame_cell, view_cell, snapshot_cell = executed
    for cell in executed:
        assert not [o for o in cell.outputs if o["output_type"] == "error"], cell.source
    # The scene cell shows the scene rendered at its size, pixel for pixel what shade render writes.
    shown = _png(_outputs(scene_cell, "image/png")[0])
    np.testing.assert_array_equal(shown, render_display(load_default_scene())[..., :3])
    # The frame: three models side by side, each the offscreen render of that model with the panel's
    # camera (camera.fitted, as the demo's side by side).
    shown = _png(_outputs(frame_cell, "image/png")[0])
    assert shown.shape == (128, 3 * 256, 3)
    panel = load_default_scene()
    w, h = panel.size
    panel.camera = fitted(panel.camera, panel.bounding_volumes(), w / h, 256 / 128)
    for i, model in enumerate(ShadingModel):
        expected = to_8bit(render_array(panel, (256, 128), model))
        np.testing.assert_array_equal(shown[:, 256 * i : 256 * (i + 1)], expected)
    # The view is a widget (a frontend would show it live); its snapshot after C is side by side.
    assert _outputs(view_cell, "application/vnd.jupyter.widget-view+json")
    shot = _png(_outputs(snapshot_cell, "image/png")[0])
    assert shot.shape == (240, 480, 3)
    third = 480 // 3
    panels = [shot[:, i * third : (i + 1) * third] for i in range(3)]
    assert all(np.abs(panels[i] - panels[j]).max() > 20 for i, j in ((0, 1), (0, 2), (1, 2)))


@pytest.fixture(scope="module")
def view():
    return nb.View(load_default_scene(), (240, 120))


def _event(kind, **fields):
    return {"event_type": kind, "modifiers": (), "time_stamp": 0.0, **fields}


def test_the_view_draws_what_shade_render_draws(view):
    for key in "1", "2", "3":
        view.canvas.handle_event(_event("key_down", key=key))  # as jupyter_rfb delivers a key press
        view.canvas._process_events()  # what rendercanvas's scheduler does before each frame
        model = {"1": ShadingModel.FLAT, "2": ShadingModel.GOURAUD, "3": ShadingModel.PHONG}[key]
        expected = to_8bit(render_array(view.demo.scene, (240, 120), model))
        diff = np.abs(view.snapshot().pixels.astype(int) - expected).max(axis=2)
        # The canvas's sRGB texture encodes in hardware, the PNG in NumPy: at most a level apart.
        assert diff.max() <= 1 and (diff == 0).mean() > 0.5, f"{model}: max {diff.max()}"


def test_the_views_events_orbit_zoom_and_switch_like_the_demo(view):
    eye0 = np.array(view.demo.scene.camera.eye)
    r0 = np.linalg.norm(eye0 - np.array(view.demo.scene.camera.target))
    for event in (
        _event("pointer_down", x=100.0, y=60.0, button=1, buttons=(1,)),
        _event("pointer_move", x=150.0, y=60.0, button=0, buttons=(1,)),
        _event("pointer_up", x=150.0, y=60.0, button=1, buttons=()),
    ):
        view.canvas.handle_event(event)
    view.canvas._process_events()  # what rendercanvas's scheduler does before each frame
    eye1 = np.array(view.demo.scene.camera.eye)
    assert np.linalg.norm(eye1 - np.array(view.demo.scene.camera.target)) == pytest.approx(r0)
    assert np.degrees(np.arccos(np.dot(eye0[[0, 2]], eye1[[0, 2]]) / np.linalg.norm(eye0[[0, 2]]) ** 2)) == (
        pytest.approx(20.0, abs=1e-6)  # 50 px at the demo's 0.4° per pixel, about the up axis
    )
    view.canvas.handle_event(_event("wheel", dx=0.0, dy=-100.0, x=10.0, y=10.0, buttons=()))
    view.canvas._process_events()
    r1 = np.linalg.norm(np.array(view.demo.scene.camera.eye) - np.array(view.demo.scene.camera.target))
    assert r1 == pytest.approx(0.9 * r0)  # one notch closer, as the demo's scroll


def test_the_views_sliders_change_shininess_and_tessellation(view):
    before = sum(n.mesh.triangle_count for n, _ in view.demo.scene.drawables())
    view.press("3")
    sharp = view.snapshot().pixels.astype(int)
    view._shininess.value = 4.0  # the slider itself, as a user drags it
    broad = view.snapshot().pixels.astype(int)
    assert all(n.material.shininess == 4.0 for n, _ in view.demo.scene.drawables())
    assert np.abs(broad - sharp).mean() > 2
    view._tessellation.value = 1
    after = sum(n.mesh.triangle_count for n, _ in view.demo.scene.drawables())
    assert view.step == 1 and after > 3 * before
    view.press("-")
    assert view.step == 0 and view._tessellation.value == 0
    assert sum(n.mesh.triangle_count for n, _ in view.demo.scene.drawables()) == before


def test_frame_and_scene_show_themselves_without_a_notebook():
    scene = load_default_scene()
    scene.size = (96, 48)
    assert _png(scene._repr_png_()).shape == (48, 96, 3)
    f = nb.frame(scene, (64, 32), model="gouraud")
    assert f.size == (64, 32) and f.model == "gouraud"
    np.testing.assert_array_equal(_png(f._repr_png_()), to_8bit(np.asarray(f)))


def test_the_views_stepping_buttons_walk_the_traced_triangle(view):
    """The notebook view's stepping view is the demo's: its canvas shows the figure of the traced walk
    and its buttons step it as the keys do."""
    from renderer.app.stepper import StepView

    view.press("2")
    view._stepping.value = True  # the toggle, as a user clicks it
    first = view.snapshot().pixels.astype(int)
    assert view.demo.stepping and view.walk is not None  # traced when drawn
    buttons = view._step_controls_box.children[0].children
    next_pixel = next(b for b in buttons if b.description == "next pixel")
    next_pixel.click()
    stepped = view.snapshot().pixels.astype(int)
    reference = StepView(lambda line: None)
    reference.refresh(view.demo.scene, ShadingModel.GOURAUD, (240, 120))
    reference.press("m")
    assert np.abs(stepped - reference.image((240, 120))[..., :3]).max() <= 1
    assert np.abs(stepped - first).max() > 20  # M moved: the figure changed
    assert "C_PQ = (" in view._step_text.value
    view._stepping.value = False
    assert not view.demo.stepping
