"""shade in Jupyter: scenes and rendered frames that show themselves as images, and an interactive view.

``Frame`` (from ``frame(scene, ...)``) and ``Scene`` display as PNGs (``_repr_png_``): no browser or
widget is needed, so a notebook executed headless (nbclient) keeps the pictures in its outputs. ``View``
is the demo in a notebook cell: the same state and input handlers (``renderer/app/demo.py``: orbit,
zoom, pan, the model keys, side by side, tessellation) drawn by the same ``Renderer`` into a
rendercanvas Jupyter canvas (jupyter_rfb) through ``renderer/gpu/surface.CanvasTarget``, with buttons
and sliders for the model, shininess and tessellation, and the demo's scanline stepping view (one
triangle walked by the scanline rasterizer, ``renderer/app/stepper.py``) with buttons to step it.
"""

import copy
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import renderer.api  # noqa: F401  (registers Scene._repr_png_)
from renderer.app.demo import MODELS, Demo
from renderer.errors import ShadeError
from renderer.scene.camera import fitted
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.scene import Scene


def _png(rgb8: np.ndarray) -> bytes:
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(rgb8, "RGB").save(buffer, format="PNG")
    return buffer.getvalue()


@dataclass
class Frame:
    """One rendered frame: ``color`` is linear float32 (H, W, 4), alpha = coverage, as ``shade render
    --float-out``; it shows itself in Jupyter as the sRGB image ``shade render`` writes."""

    color: np.ndarray
    model: str | None = None

    @property
    def size(self) -> tuple[int, int]:
        return self.color.shape[1], self.color.shape[0]

    def rgb8(self) -> np.ndarray:
        """The display image: clamped, sRGB-encoded, 8 bits (H, W, 3)."""
        from renderer.io.image_io import to_8bit

        return to_8bit(self.color)

    def _repr_png_(self) -> bytes:
        return _png(self.rgb8())

    def __array__(self, dtype=None, copy=None):
        return self.color if dtype is None else self.color.astype(dtype)

    def save(self, path) -> None:
        """The PNG, as ``shade render`` writes it (sRGB, written all or nothing)."""
        from renderer.io.image_io import check_writable, save_png

        check_writable(Path(path))
        save_png(Path(path), self.color)


def frame(
    scene: Scene,
    size: tuple[int, int] | None = None,
    model: ShadingModel | str | None = None,
    interpolation: Interpolation | str | None = None,
    msaa: int = 1,
) -> Frame:
    """Render ``scene`` offscreen (as ``shade render``) and return a ``Frame`` that displays itself.
    ``model="compare"`` puts flat | Gouraud | Phong side by side, each at ``size`` with the camera fitted
    to the panel as the demo's side by side (``camera.fitted``)."""
    from renderer.gpu.offscreen_render import render_array

    if model == "compare":
        # Each panel fitted as the demo's side by side: what is whole in the view fills the panel.
        panel = copy.copy(scene)
        w, h = size or scene.size
        panel.camera = fitted(scene.camera, scene.bounding_volumes(), scene.size[0] / scene.size[1], w / h)
        parts = [render_array(panel, size, m, interpolation, msaa) for m in ShadingModel]
        return Frame(np.concatenate(parts, axis=1), "compare")
    model = ShadingModel(model) if model is not None else None
    interpolation = Interpolation(interpolation) if interpolation is not None else None
    return Frame(render_array(scene, size, model, interpolation, msaa), model.value if model else None)


class View:
    """The demo in a notebook cell (needs jupyter_rfb: ``pip install shade-wgpu[notebook]``).

    Drag to orbit, wheel to zoom, right- or shift-drag to pan; keys 1 2 3 C + - I W as in ``shade demo``
    (click the canvas first); the buttons and sliders under it set the model, shininess and tessellation.
    ``snapshot()`` returns the current view as a ``Frame``.
    """

    STEPS = (-2, 3)  # tessellation steps offered, relative to the scene as loaded

    def __init__(self, scene: Scene, size: tuple[int, int] = (720, 360)):
        try:
            import ipywidgets as widgets
            from rendercanvas.jupyter import RenderCanvas
        except ImportError as exc:
            raise ShadeError(
                f"the notebook view needs {exc.name}: pip install 'shade-wgpu[notebook]'"
            ) from None
        from renderer.gpu.offscreen_render import get_renderer
        from renderer.gpu.surface import CanvasTarget

        self.messages: list[str] = []
        self.demo = Demo(scene, size, out=self.messages.append)
        # The widgets under the canvas name the model; the window's overlay (labels, help, profile) is
        # not drawn here, so the canvas stays the frame that tests compare with shade render.
        self.demo.overlays = False
        self.demo.renderer = get_renderer()
        self.canvas = RenderCanvas(size=size, title="", update_mode="ondemand")
        # The frontend reports the widget's real size when it shows it; until then (or without one, as in
        # a notebook run headless) the canvas is the size asked for.
        self.canvas.handle_event(
            {"event_type": "resize", "width": size[0], "height": size[1], "pixel_ratio": 1}
        )
        self.target = CanvasTarget(self.demo.renderer.device, self.canvas)
        self.demo.surface = self.target
        self.step = 0
        self.demo.fb_size = size
        self._shot = None
        self._want_shot = False
        self.canvas.add_event_handler(
            self._on_event, "pointer_down", "pointer_move", "pointer_up", "wheel", "key_down"
        )
        self.canvas.request_draw(self._draw)

        labels = {"scene": None, "flat": "1", "Gouraud": "2", "Phong": "3", "side by side": "c"}
        self._model = widgets.ToggleButtons(options=list(labels), value="scene", description="model")
        self._model.observe(lambda change: self._set_model(labels[change["new"]]), names="value")
        shininess = [n.material.shininess for n in scene.walk() if n.mesh is not None] or [32.0]
        self._shininess = widgets.FloatLogSlider(
            value=max(1.0, shininess[0]), base=2, min=0, max=10, step=0.1, description="shininess"
        )
        self._shininess.observe(lambda change: self.set_shininess(change["new"]), names="value")
        self._tessellation = widgets.IntSlider(
            value=0, min=self.STEPS[0], max=self.STEPS[1], description="tessellation"
        )
        self._tessellation.observe(lambda change: self.set_step(change["new"]), names="value")
        self._status = widgets.Label(self.demo.title())
        controls = [self._model, widgets.HBox([self._shininess, self._tessellation]), self._step_controls()]
        controls.append(self._status)
        self.widget = widgets.VBox([self.canvas, *controls])

    def _step_controls(self):
        """The stepping view's toggle, its step buttons (the demo's keys T, B, N, M, ]) and its values."""
        import ipywidgets as widgets

        self._stepping = widgets.ToggleButton(value=False, description="scanline steps")
        self._stepping.observe(lambda change: self.set_stepping(change["new"]), names="value")
        buttons = []
        for label, key in (("previous scanline", "b"), ("next scanline", "n"), ("next pixel", "m"),
                           ("next triangle", "]")):  # fmt: skip
            button = widgets.Button(description=label)
            button.on_click(lambda _, key=key: self.press(key))
            buttons.append(button)
        self._step_text = widgets.HTML("")
        self._step_controls_box = widgets.VBox([widgets.HBox([self._stepping, *buttons]), self._step_text])
        return self._step_controls_box

    def set_stepping(self, on: bool) -> None:
        """The stepping view on or off (the demo's T)."""
        if self.demo.stepping != bool(on):
            self.press("t")

    @property
    def walk(self):
        """The traced triangle's walk (``renderer.gpu.scanline_trace.Walk``) the stepping view shows."""
        stepper = self.demo.steps.stepper
        return stepper.walk if stepper is not None else None

    def _ipython_display_(self) -> None:
        from IPython.display import display

        display(self.widget)

    # --- what the controls do (the demo's own handlers) ----------------------------------------------

    def press(self, key: str) -> None:
        """A key of ``shade demo`` (1 2 3 C + - I W)."""
        if key in ("+", "=", "-", "_"):
            self.set_step(self.step + (1 if key in "+=" else -1))
            return
        self.demo.press(key)
        self._changed()

    def _set_model(self, key: str | None) -> None:
        if key is None:
            self.demo.model, self.demo.compare = None, False
        elif key == "c":
            self.demo.compare = True
        else:
            self.demo.model, self.demo.compare = MODELS[key], False
        self.demo.dirty = True
        self._changed()

    def set_shininess(self, n: float) -> None:
        """Every node's shininess (the sliders' value)."""
        for node in self.demo.scene.walk():
            if node.mesh is not None:
                node.material.shininess = float(n)
        self.demo.dirty = True
        self._changed()

    def set_step(self, step: int) -> None:
        """Tessellation of built-in shapes, ``step`` from the scene as loaded (each step 4× the triangles)."""
        step = max(self.STEPS[0], min(self.STEPS[1], int(step)))
        if step != self.step:
            self.demo.tessellate(step - self.step)
            self.step = step
            self.demo.dirty = True
        if self._tessellation.value != step:
            self._tessellation.value = step
        self._changed()

    def _changed(self) -> None:
        self._status.value = self.demo.title()
        if self._stepping.value != self.demo.stepping:
            self._stepping.value = self.demo.stepping
        if self.demo.dirty:
            self.canvas.request_draw()

    def _on_event(self, event: dict) -> None:
        # Jupyter sends key_down only (no typed-text events): its single characters are the demo's keys.
        if event["event_type"] == "key_down" and len(event.get("key", "")) == 1:
            self.press(event["key"])
            return
        self.demo.on_event(event)  # the window's handler: drag, wheel, Escape
        self._changed()

    # --- drawing ----------------------------------------------------------------------------------

    def _draw(self) -> None:
        target = self.target.begin()
        if 0 in target.size:
            return
        self.demo.render_into(target)
        self.demo.dirty = False
        stepper = self.demo.steps.stepper if self.demo.stepping else None
        if stepper is not None:  # the values beside the canvas too, as text a notebook keeps
            from html import escape

            self._step_text.value = "<pre>" + escape("\n".join(stepper.lines())) + "</pre>"
        if self._want_shot:
            self._shot, self._want_shot = self.target.screenshot(), False

    def snapshot(self) -> "Snapshot":
        """The view as it is now, drawn into the canvas and read back (8-bit sRGB, as shown)."""
        self._want_shot = True
        self.canvas.force_draw()
        shot, self._shot = self._shot, None
        if shot is None:
            raise ShadeError("the canvas did not draw (is its size zero?)")
        return Snapshot(shot)


@dataclass
class Snapshot:
    """What the notebook view's canvas showed: ``pixels`` 8-bit sRGB (H, W, 3)."""

    pixels: np.ndarray

    def _repr_png_(self) -> bytes:
        return _png(self.pixels)
