"""``shade demo``: a GLFW window showing the three models live, drawn by the same ``Renderer`` as the
offscreen command, redrawn only when something changed. The window is a rendercanvas GLFW canvas, the
canvas layer the notebook view (``renderer/app/notebook.py``) uses with its Jupyter backend: both draw
through ``renderer/gpu/surface.CanvasTarget`` and take input through ``Demo.on_event``.

Scripted input (``--script``) drives the same handlers as the keyboard and mouse, for tests under Xvfb
and for reproducible screenshots: ``key:2, orbit:30,0, zoom:0.8, pan:0.1,0, resize:640x360, wait:2,
key:p, profile:40,90,280,90, saveprofile:p.json, screenshot:out.png, quit``.

What is drawn over the frame (panel labels, the help, the profile line and plot) goes through the GPU
overlay (renderer/gpu/overlay.py) as RGBA images made here with Pillow, so screenshots show it too.
"""

import copy
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from renderer.app.demo_keys import DEMO_KEYS
from renderer.app.stepper import STEP_SECONDS, StepView
from renderer.errors import ShadeError
from renderer.measure.profile import summary_lines
from renderer.scene import orbit as orbit_math
from renderer.scene.camera import fitted
from renderer.scene.lights import MAX_LIGHTS, PointLight
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.meshes import retessellated, retessellated_count
from renderer.scene.scene import Scene

MODELS = {"1": ShadingModel.FLAT, "2": ShadingModel.GOURAUD, "3": ShadingModel.PHONG}
ACTIONS = ("key", "orbit", "zoom", "pan", "resize", "wait", "screenshot", "profile", "saveprofile", "quit")
NUMBERS = {"orbit": 2, "pan": 2, "profile": 4}  # actions whose argument is several comma-separated numbers
# The longest the window sleeps waiting for input before it looks at signals again (a Ctrl-C waits for it).
IDLE_WAIT_S = 0.1
# The rendercanvas events the demo handles (on_event).
EVENTS = ("char", "key_down", "pointer_down", "pointer_move", "pointer_up", "wheel", "resize")


def parse_script(text: str) -> list[tuple[str, str]]:
    """'key:2, orbit:30,0, quit' → [('key', '2'), ('orbit', '30,0'), ('quit', '')]."""
    actions, parts = [], [p.strip() for p in text.split(",")]
    i = 0
    while i < len(parts):
        if not parts[i]:
            i += 1
            continue
        name, _, arg = parts[i].partition(":")
        if name in NUMBERS:  # several numbers: the next parts are the others
            k = NUMBERS[name]
            if i + k > len(parts):
                example = "30,0" if k == 2 else "40,90,280,90"
                count = "two" if k == 2 else "four"
                raise ShadeError(f"--script: {name} needs {count} numbers, as {name}:{example}")
            arg = ",".join([arg, *parts[i + 1 : i + k]])
            i += k - 1
        if name not in ACTIONS:
            raise ShadeError(f"--script: unknown action {name[:40]!r}")
        if name == "resize":
            parse_window_size(arg.strip())  # refused now, before any window (GLFW asserts on negatives)
        actions.append((name, arg.strip()))
        i += 1
    return actions


# The largest window side the demo asks for: surfaces above the device's texture limit make wgpu-native
# panic, and a 16384² swap chain is 1 GiB per image; the surface limit of the device is checked too.
MAX_WINDOW_SIDE = 8192
# Tessellation keys stop here: beyond it a frame takes seconds on a CPU rasteriser and memory runs out.
TRIANGLE_BUDGET = 2_000_000


def parse_window_size(text: str, limit: int = MAX_WINDOW_SIDE) -> tuple[int, int]:
    """'WxH' for resize: each side 0 (minimised) .. limit."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ShadeError(f"--script: resize needs WxH with whole numbers 0..{limit}, got {text[:40]!r}")
    w, h = (int(p) for p in parts)
    if max(w, h) > limit:
        raise ShadeError(f"--script: resize {w}x{h} is larger than the window limit {limit}x{limit}")
    return w, h


class Demo:
    def __init__(self, scene: Scene, size=(960, 540), script: str | None = None, out=print):
        self.scene, self.out = scene, out
        self.script = parse_script(script) if script else []
        self.size = size
        self.fb_size = size  # the window's framebuffer once open (pan moves in units of its height)
        self.model: ShadingModel | None = None  # None: each node's own
        self.compare = self.animate = self.wireframe = False
        # A scene drawn by the scanline rasterizer (its file says so) interpolates in screen space only.
        self.scanline = scene.rasterizer == "scanline"
        self.interpolation = Interpolation.LINEAR if self.scanline else Interpolation.PERSPECTIVE
        self.dirty, self.running = True, True
        self.frame_ms = 0.0
        self.light_angle = 0.0
        self._drag = None
        self._pending_screenshot: Path | None = None
        self._shot_names: set[Path] = set()  # screenshot names handed out, so none is reused
        self._shot: Path | None = None
        self._draw_error: Exception | None = None
        self.help_visible = self.profile_mode = False
        # The profile line in the coordinates of a panel (the whole image, or each third side by side).
        self.profile_line: tuple[float, float, float, float] | None = None
        self.profiles: dict = {}  # model name → measure.profile.Profile of the current line and view
        self._profile_key = None  # what the profiles were computed for
        self._line_drag = False
        self.overlay = None  # made on the first frame, for the target's colour format
        self.overlays = True  # labels, help and profile over the frame (the notebook view turns them off)
        self.view_size = size  # the size of what is drawn into (the window's framebuffer)
        self.stepping = False  # T: the scanline stepping view (renderer/app/stepper.py) instead
        self.steps = StepView(out)

    # --- window ---------------------------------------------------------------------------------------

    def open(self) -> None:
        if sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
        ):
            raise ShadeError(
                "no display (DISPLAY is not set): use shade render, or run the demo under xvfb-run"
            )
        if max(self.size) > MAX_WINDOW_SIDE:  # before GLFW and the surface, which abort on it
            raise ShadeError(
                f"window size {self.size[0]}x{self.size[1]}: each side must be at most {MAX_WINDOW_SIDE}"
            )
        import glfw

        self.glfw = glfw
        if not glfw.init():
            raise ShadeError("cannot open a window (GLFW could not initialise the display); use shade render")
        from rendercanvas.glfw import RenderCanvas

        try:
            # "manual": this loop decides when to draw (force_draw); rendercanvas presents each frame.
            self.canvas = RenderCanvas(size=self.size, title="shade", update_mode="manual")
        except Exception as exc:  # GLFW's own errors: no window on this display
            raise ShadeError(f"cannot create a window on this display ({exc}); use shade render") from None
        self.window = self.canvas._window  # the GLFW window itself: --script's resize and minimise
        if not self.window:
            raise ShadeError("cannot create a window on this display; use shade render")
        from renderer.gpu.offscreen_render import get_renderer
        from renderer.gpu.surface import CanvasTarget

        self.renderer = get_renderer()
        self.surface = CanvasTarget(self.renderer.device, self.canvas)
        self.canvas.request_draw(self._draw_frame)
        self.canvas.add_event_handler(self.on_event, *EVENTS)
        self._configure()

    def max_side(self) -> int:
        """The largest window side: the demo's own cap and the device's texture (surface) limit."""
        renderer = getattr(self, "renderer", None)
        if renderer is None:
            return MAX_WINDOW_SIDE
        return min(MAX_WINDOW_SIDE, renderer.device.limits["max-texture-dimension-2d"])

    def _configure(self) -> None:
        w, h = (int(v) for v in self.canvas.get_physical_size())
        if max(w, h) > self.max_side():  # a window manager made it bigger: draw nothing until smaller
            self.out(f"window {w}x{h} is larger than the surface limit {self.max_side()}; not drawing")
            w, h = 0, 0
        self.fb_size = self.view_size = (w, h)
        self.dirty = True

    def _poll(self) -> None:
        """Window-system events into rendercanvas and on to ``on_event`` (what its scheduler does).

        GLFW hands the events to rendercanvas through ctypes callbacks, and ctypes prints and drops an
        exception raised in one: a Ctrl-C or SIGTERM whose handler ran there was lost (the demo went on).
        Held, it is raised when the events are handled, and ends the demo (130 / 143)."""
        from renderer.io.writer import holding_signals

        with holding_signals():
            self.canvas._process_events()

    def _wait(self, seconds: float) -> None:
        """Sleep until window-system input, at most ``seconds``. GLFW's wait goes on sleeping when a signal
        interrupts it: a Ctrl-C to a demo waiting without a timeout did nothing until the window got
        input. Held for the same reason as ``_poll``."""
        from renderer.io.writer import holding_signals

        with holding_signals():
            self.glfw.wait_events_timeout(seconds)

    # --- drawing --------------------------------------------------------------------------------------

    def draw(self, screenshot: Path | None = None) -> None:
        w, h = self.fb_size
        if w == 0 or h == 0:
            return
        t0 = time.perf_counter()
        self._shot, self._draw_error = screenshot, None
        self.canvas.force_draw()  # → _draw_frame, then rendercanvas presents
        if self._draw_error is not None:
            raise self._draw_error
        dt = 1e3 * (time.perf_counter() - t0)
        self.frame_ms = dt if self.frame_ms == 0 else 0.8 * self.frame_ms + 0.2 * dt
        self.dirty = False
        self._title()

    def _draw_frame(self) -> None:
        # rendercanvas logs and swallows errors raised in a draw function: keep one for draw() to raise.
        try:
            self.render_into(self.surface.begin())
            if self._shot is not None:
                self._save(self._shot)
        except Exception as exc:
            self._draw_error = exc

    def render_into(self, target) -> None:
        """The current view into ``target``: one model, or the three side by side, with the labels, help
        and profile over it (the window and the notebook view both draw through here)."""
        self.view_size = target.size
        if self.stepping:
            self._render_steps(target)
            return
        for i, (viewport, model, scene) in enumerate(self.panels()):
            self.renderer.render(
                scene,
                target,
                model=model,
                interpolation=self.interpolation,
                viewport=viewport,
                clear=i == 0,
                wireframe=self.wireframe,
            )
        if not self.overlays:
            return
        self._refresh_profiles()
        self._update_overlay(target.color_format)
        self.overlay.draw(target)

    def _render_steps(self, target) -> None:
        """The stepping view: one triangle's scanline walk, traced by the scanline rasterizer and drawn
        magnified, opaque over the whole target (so no frame is drawn under it)."""
        from renderer.gpu.overlay import Overlay

        self.steps.refresh(self.scene, self.model, target.size)
        if self.overlay is None or self.overlay.color_format != target.color_format:
            self.overlay = Overlay(self.renderer.device, target.color_format)
        for name in self.overlay.names():
            if name != "steps":
                self.overlay.remove(name)
        self.overlay.set("steps", self.steps.image(target.size), (0, 0))
        self.overlay.draw(target)

    # --- layout: panels, labels, help, profile ------------------------------------------------------

    def image_height(self) -> int:
        """Rows of the window the scene is drawn in: all of them, less the plot's in the profile view."""
        h = self.view_size[1]
        return h - self.plot_height() if self.profile_mode else h

    def plot_height(self) -> int:
        h = self.view_size[1]
        return max(1, min(h // 2, max(110, round(0.38 * h)), 260))

    def panels(self) -> list[tuple[tuple[int, int, int, int], ShadingModel | None, Scene]]:
        """(viewport, model, scene) per panel. Side by side each panel's camera is fitted to the panel
        (``camera.fitted``): moved along its view until what is whole in the view at the scene's own size
        (its file's ``size``: every sphere of the default scene, a mesh file's mesh) fills the panel, no
        farther back than ``widened``, which shows the whole width the author framed."""
        w, h = self.view_size[0], self.image_height()
        third = w // 3
        if not self.compare or third < 1:  # below 3 px there is no panel to draw (and no aspect ratio)
            return [((0, 0, w, h), self.model, self.scene)]
        framed = copy.copy(self.scene)
        sw, sh = self.scene.size
        framed.camera = fitted(self.scene.camera, self.scene.bounding_volumes(), sw / sh, third / h)
        return [((i * third, 0, third, h), model, framed) for i, model in enumerate(ShadingModel)]

    def labels(self) -> list[tuple[tuple[int, int], list[str]]]:
        """(top-left corner, lines) of each panel's label: the model and what it computes where."""
        out = []
        for (x, y, _, _), model, _ in self.panels():
            if model is None:
                out.append(((x, y), self._scene_label()))
            else:
                interp = " (linear)" if model is ShadingModel.GOURAUD and self.linear else ""
                out.append(((x, y), [model.title + interp, model.caption]))
        return out

    def _scene_label(self) -> list[str]:
        """The start view's label: what the scene itself uses. Several models: each node (or, the default
        scene, each sphere) its own; one model: its name and caption, as a chosen model's label."""
        nodes = [node for node, _ in self.scene.drawables()]
        models = {ShadingModel(node.model or self.scene.model) for node in nodes}
        hint = "1 2 3: one for all, C: side by side"
        if len(models) != 1:
            own = [node for node in nodes if node.model is not None]  # the default scene: its spheres
            spheres = bool(own) and all(node.mesh.shape and "sphere" in node.mesh.shape[0] for node in own)
            return [f"each {'sphere' if spheres else 'node'} its own model", hint]
        (model,) = models
        return [f"{model.title}: {model.caption}", "1 2 3: choose a model, C: side by side"]

    @property
    def linear(self) -> bool:
        return self.interpolation is Interpolation.LINEAR

    def _update_overlay(self, color_format: str) -> None:
        from renderer.gpu.overlay import Overlay
        from renderer.io.text import text_box

        if self.overlay is None or self.overlay.color_format != color_format:
            self.overlay = Overlay(self.renderer.device, color_format)

        w, h = self.view_size
        for name in self.overlay.names():  # the panels may have changed: labels and lines are re-set
            if name.startswith(("label", "line", "steps")):
                self.overlay.remove(name)
        for i, ((x, y), lines) in enumerate(self.labels()):
            panel_w = self.panels()[i][0][2]
            box = None
            for size in (14, 12, 10):  # the largest that fits the panel
                box = text_box(lines, size=size)
                if box.shape[1] <= panel_w - 8:
                    break
            self.overlay.set(f"label {i}", box[:, : max(1, panel_w - 8)], (x + 4, y + 4))
        for i, ((x, _, _, ph), _, _) in enumerate(self.panels()[1:], 1):  # a divider between panels
            divider = np.zeros((ph, 2, 4), np.uint8)
            divider[:, 0], divider[:, 1] = (0, 0, 0, 255), (235, 235, 235, 255)
            self.overlay.set(f"line divider {i}", divider, (x - 1, 0))
        if self.profile_mode:
            self._update_profile_overlay()
        else:
            self.overlay.remove("plot")
        if self.help_visible:
            lines = ["shade demo: keys and mouse (H hides this)", "", *DEMO_KEYS.splitlines()]
            box = text_box(lines, size=13, background=(0, 0, 0, 225), pad=10)
            box = box[: max(1, h - 8), : max(1, w - 8)]
            self.overlay.set("help", box, ((w - box.shape[1]) // 2, max(4, (h - box.shape[0]) // 2)))
        else:
            self.overlay.remove("help")

    def _update_profile_overlay(self) -> None:
        from PIL import Image, ImageDraw

        from renderer.measure.profile_plot import profile_plot

        w, h_img = self.view_size[0], self.image_height()
        if self.profile_line is not None:
            for i, ((x, y, pw, ph), _, _) in enumerate(self.panels()):
                line = Image.new("RGBA", (pw, ph), (0, 0, 0, 0))
                d = ImageDraw.Draw(line)
                x0, y0, x1, y1 = self.profile_line
                d.line([x0, y0, x1, y1], fill=(0, 0, 0, 200), width=4)
                d.line([x0, y0, x1, y1], fill=(255, 230, 40, 255), width=2)
                first = next(iter(self.profiles.values()), None)
                for c in first.crossings if first is not None and not self._line_drag else []:
                    cx, cy = c.point
                    d.ellipse([cx - 2.5, cy - 2.5, cx + 2.5, cy + 2.5], outline=(255, 255, 255, 255))
                self.overlay.set(f"line {i}", np.asarray(line), (x, y))
        if self.profiles and not self._line_drag:
            plot = profile_plot(self.profiles, (w, self.plot_height()))
        else:
            from renderer.io.text import text_box

            hint = "profile view: drag a line across the image (left button); P leaves"
            plot = np.full((self.plot_height(), w, 4), (250, 250, 250, 235), np.uint8)
            box = text_box([hint], size=13, color=(40, 40, 40), background=(0, 0, 0, 0))
            plot = _paste(plot, box, (8, 8))
        self.overlay.set("plot", plot, (0, h_img))

    def set_profile_line(self, line: tuple[float, float, float, float] | None) -> None:
        """The profile line in panel pixels (x right, y down), clamped into the panel."""
        if line is not None:
            (_, _, pw, ph), _, _ = self.panels()[0]
            x0, y0, x1, y1 = line
            clamp = lambda v, hi: min(max(float(v), 0.0), float(hi))  # noqa: E731
            line = (clamp(x0, pw), clamp(y0, ph), clamp(x1, pw), clamp(y1, ph))
        self.profile_line = line
        self.dirty = True

    def compute_profiles(self) -> dict:
        """The luminance profile of each panel along the line, measured on the offscreen float image of
        that panel's view (the window's own surface is 8-bit sRGB): what the plot and the numbers show."""
        from renderer.gpu.offscreen_render import render_array
        from renderer.measure.profile import luminance_profile
        from renderer.measure.seeing import screen_edges

        if self.profile_line is None or self.profile_line[:2] == self.profile_line[2:]:
            self.profiles = {}
            return self.profiles
        out = {}
        edges = None
        for (_, _, pw, ph), model, scene in self.panels():
            size = (max(1, pw), max(1, ph))
            image = render_array(scene, size, model=model, interpolation=self.interpolation)
            if edges is None:  # the panels share one view: one set of projected edges
                edges = screen_edges(scene, size)
            name = model.value if model is not None else "scene"
            line = self.profile_line
            out[name] = luminance_profile(scene, image, line[:2], line[2:], edges=edges)
        self.profiles = out
        return out

    def _refresh_profiles(self) -> None:
        """Recompute the profiles when what they show changed (view, models, line, light, size)."""
        if not self.profile_mode or self._line_drag:
            return
        cam = self.scene.camera
        lights = [(type(light).__name__, vars(light).copy()) for light in self.scene.lights]
        tris = sum(n.mesh.triangle_count for n, _ in self.scene.drawables())
        key = (repr(cam), repr(lights), tris, self.compare, self.model, self.interpolation, self.profile_line,
               self.view_size)  # fmt: skip
        if key != self._profile_key:
            self._profile_key = key
            for name, p in self.compute_profiles().items():
                for line in summary_lines(name, p):
                    self.out(line)

    def save_profile(self, path: Path) -> None:
        """The profiles as JSON (per model: the line, distance, pixels, luminance, crossed edges)."""
        self._refresh_profiles()
        data = {
            name: {
                "start": p.start,
                "end": p.end,
                "distance": p.distance.tolist(),
                "pixels": p.pixels.tolist(),
                "luminance": [None if not np.isfinite(v) else float(v) for v in p.luminance],
                "crossings": [
                    {
                        "distance": c.distance,
                        "point": c.point,
                        "intensity_jump": c.intensity_jump,
                        "gradient_jump": c.gradient_jump,
                    }
                    for c in p.crossings
                ],
            }
            for name, p in self.profiles.items()
        }
        from renderer.io.image_io import check_writable

        check_writable(Path(path))
        Path(path).write_text(json.dumps(data), encoding="utf-8")
        self.out(f"profile: {path}")

    def _save(self, path: Path) -> None:
        """The window's own surface texture (before present) to a PNG."""
        from renderer.io.image_io import check_image_output, save_png_8bit

        check_image_output(path)
        save_png_8bit(path, self.surface.screenshot())  # through the one writer, format from the name
        self.out(f"screenshot: {path}")

    def title(self) -> str:
        if self.stepping:
            walk = self.steps.stepper.walk if self.steps.stepper is not None else None
            what = f"triangle {walk.triangle} of {walk.node[:40]!r}" if walk else "no triangle"
            return f"shade — scanline steps — {what} — {self.frame_ms:.1f} ms"
        label = (
            "flat | Gouraud | Phong" if self.compare else (self.model.value if self.model else "scene models")
        )
        interp = " (linear)" if self.interpolation is Interpolation.LINEAR else ""
        tris = sum(n.mesh.triangle_count for n, _ in self.scene.drawables())
        return f"shade — {label}{interp} — {tris:,} triangles — {self.frame_ms:.1f} ms"

    def _title(self) -> None:
        self.canvas.set_title(self.title())

    # --- input ----------------------------------------------------------------------------------------

    def on_event(self, event: dict) -> None:
        """One rendercanvas event (the GLFW window's and the notebook's Jupyter canvas's alike): keys,
        drag to orbit (right or shift: pan), wheel to zoom, resize."""
        kind = event["event_type"]
        if kind == "char":  # typed text: the window's keys
            self.press(event.get("data", ""))
        elif kind == "key_down" and event.get("key") == "Escape":
            self.running = False
        elif kind == "pointer_down":
            pan = event.get("button") == 2 or "Shift" in event.get("modifiers", ())
            if self.profile_mode and not pan:  # the left button draws the profile line
                x, y = self._panel_point(event["x"], event["y"])
                self._line_drag = True
                self._drag = ("line", (x, y))
                self.set_profile_line((x, y, x, y))
                return
            self._drag = ("pan" if pan else "orbit", (event["x"], event["y"]))
        elif kind == "pointer_up":
            if self._drag is not None and self._drag[0] == "line":
                self._line_drag = False
                self.dirty = True
            self._drag = None
        elif kind == "pointer_move" and self._drag is not None and self._drag[0] == "line":
            x0, y0 = self._drag[1]
            self.set_profile_line((x0, y0, *self._panel_point(event["x"], event["y"])))
        elif kind == "pointer_move" and self._drag is not None:
            drag, (x0, y0) = self._drag
            dx, dy = event["x"] - x0, event["y"] - y0
            self._drag = (drag, (event["x"], event["y"]))
            h = max(1.0, float(self.fb_size[1]))
            if drag == "orbit":
                self.do_orbit(-dx * 0.4, dy * 0.4)
            else:
                self.do_pan(dx / h, dy / h)
        elif kind == "wheel":
            self.do_zoom(0.9 ** (-event.get("dy", 0.0) / 100.0))  # rendercanvas: 100 per wheel notch
        elif kind == "resize":
            self._configure()

    def press(self, key: str) -> None:
        """One key's action (the keyboard and --script both come here)."""
        k = key.lower()
        if self.stepping and self.steps.press(key):
            self.dirty = True
            return
        if key in MODELS:
            self.model, self.compare = MODELS[key], False
        elif k == "t":
            self.stepping = not self.stepping
        elif k == "c":
            self.compare = not self.compare
        elif k == "l":
            self.animate = not self.animate
        elif k in ("i", "w") and self.scanline:
            self.out("the scanline rasterizer interpolates in screen space and has no wireframe overlay")
        elif k == "i":
            linear = self.interpolation is Interpolation.LINEAR
            self.interpolation = Interpolation.PERSPECTIVE if linear else Interpolation.LINEAR
        elif k == "w":
            self.wireframe = not self.wireframe
        elif key in ("+", "=", "-", "_"):
            self.tessellate(+1 if key in "+=" else -1)
        elif k == "s":
            self._pending_screenshot = self.screenshot_name()
        elif k == "h":
            self.help_visible = not self.help_visible
            self.out(DEMO_KEYS)
        elif k == "p":
            self.profile_mode = not self.profile_mode
            self._profile_key = None
        elif key == "\x1b":
            self.running = False
        else:
            return
        self.dirty = True

    def screenshot_name(self) -> Path:
        """shade-YYYYmmdd-HHMMSS.png, with -2, -3 … when that name is taken (two presses in a second)."""
        stem = f"shade-{time.strftime('%Y%m%d-%H%M%S')}"
        path, n = Path(f"{stem}.png"), 1
        while path in self._shot_names or path.exists():
            n += 1
            path = Path(f"{stem}-{n}.png")
        self._shot_names.add(path)
        return path

    def tessellate(self, step: int) -> None:
        """Finer or coarser built-in shapes: icosphere subdivisions ±1, segment counts ×2 or ÷2; finer
        only while the whole scene stays within TRIANGLE_BUDGET (counted before anything is built)."""
        if step > 0:
            after = sum(
                retessellated_count(n.mesh, step) if n.mesh.shape is not None else n.mesh.triangle_count
                for n in self.scene.walk()
                if n.mesh is not None
            )
            if after > TRIANGLE_BUDGET:
                self.out(
                    f"tessellation: {after:,} triangles would exceed the demo's budget of "
                    f"{TRIANGLE_BUDGET:,}; press - for coarser"
                )
                return
        for node in self.scene.walk():
            if node.mesh is None or node.mesh.shape is None:
                continue
            try:
                mesh = retessellated(node.mesh, step)
            except ShadeError as exc:
                self.out(f"tessellation: {exc}")
                continue
            self.renderer.forget(node)
            node.mesh = mesh

    def _panel_point(self, x: float, y: float) -> tuple[float, float]:
        """A pointer position (logical pixels) in the framebuffer pixels of the panel under it."""
        scale = 1.0
        canvas = getattr(self, "canvas", None)
        if canvas is not None:  # HiDPI: physical pixels per logical one
            logical = canvas.get_logical_size()[0]
            scale = self.view_size[0] / logical if logical else 1.0
        x, y = x * scale, y * scale
        for (vx, _, vw, _), _, _ in self.panels():
            if vx <= x < vx + vw:
                return x - vx, y
        return x, y

    def do_orbit(self, yaw: float, pitch: float) -> None:
        self.scene.camera = orbit_math.orbit(self.scene.camera, yaw, pitch)
        self.dirty = True

    def do_zoom(self, factor: float) -> None:
        self.scene.camera = orbit_math.zoom(self.scene.camera, factor)
        self.dirty = True

    def do_pan(self, dx: float, dy: float) -> None:
        self.scene.camera = orbit_math.pan(self.scene.camera, dx, dy)
        self.dirty = True

    # --- the loop -------------------------------------------------------------------------------------

    def _animate_light(self, dt: float) -> None:
        self.light_angle += dt * 60.0  # degrees per second
        lo, hi = self.scene.bounds()
        centre, radius = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)), 1e-9)
        a = math.radians(self.light_angle)
        position = centre + radius * np.array([math.cos(a), 0.8, math.sin(a)])
        # A world-space point light: one in camera space already moves with the view.
        lights = [x for x in self.scene.lights if isinstance(x, PointLight) and x.space == "world"]
        if lights:
            lights[0].position = tuple(position)
        elif len(self.scene.lights) < MAX_LIGHTS:
            self.scene.lights.append(PointLight(tuple(position)))
        else:  # eight directional lights already: nothing to animate
            self.animate = False
        self.dirty = True

    def _run_script_step(self) -> None:
        name, arg = self.script.pop(0)
        try:
            if name == "key":
                self.press(arg)
            elif name == "orbit":
                self.do_orbit(*(float(v) for v in arg.split(",")))
            elif name == "pan":
                self.do_pan(*(float(v) for v in arg.split(",")))
            elif name == "zoom":
                self.do_zoom(float(arg))
            elif name == "resize":
                w, h = parse_window_size(arg, self.max_side())
                if w == 0 or h == 0:
                    self.glfw.iconify_window(self.window)
                else:
                    self.glfw.restore_window(self.window)
                    self.glfw.set_window_size(self.window, w, h)
                for _ in range(20):  # let the server deliver the new framebuffer size
                    self._wait(0.02)
                    self._poll()
                self._configure()
            elif name == "wait":
                for _ in range(int(arg or 1)):
                    self.draw()
            elif name == "screenshot":
                self.draw(screenshot=Path(arg))
            elif name == "profile":
                from renderer.measure.profile import parse_line

                self.profile_mode = True
                self.set_profile_line(parse_line(arg))
                self.draw()
            elif name == "saveprofile":
                self.save_profile(Path(arg))
            elif name == "quit":
                self.running = False
        except ValueError:
            raise ShadeError(f"--script: bad argument for {name}: {arg!r}") from None

    def run(self) -> None:
        self.open()
        glfw = self.glfw
        try:
            self._title()
            last = time.perf_counter()
            while self.running and not self.canvas.get_closed():
                if self.animate:
                    now = time.perf_counter()
                    self._animate_light(now - last)
                    last = now
                elif self.stepping and self.steps.animate:
                    self._wait(STEP_SECONDS)
                    self.steps.tick()
                    self.dirty = True
                elif not self.script:
                    self._wait(IDLE_WAIT_S)  # until input: no redraw of an unchanged scene
                    last = time.perf_counter()
                self._poll()
                if self.dirty or self._pending_screenshot:
                    shot, self._pending_screenshot = self._pending_screenshot, None
                    self.draw(screenshot=shot)
                if self.script:
                    self._run_script_step()
        finally:
            if getattr(self, "surface", None) is not None:
                self.surface.release()
            self.canvas.close()
            glfw.terminate()


def _paste(base: np.ndarray, image: np.ndarray, at: tuple[int, int]) -> np.ndarray:
    """``image`` (RGBA) alpha-composited onto ``base`` (RGBA) at (x, y), cropped to it."""
    x, y = at
    h, w = min(image.shape[0], base.shape[0] - y), min(image.shape[1], base.shape[1] - x)
    if h <= 0 or w <= 0:
        return base
    src, dst = image[:h, :w].astype(np.float64), base[y : y + h, x : x + w].astype(np.float64)
    a = src[..., 3:4] / 255.0
    dst[..., :3] = src[..., :3] * a + dst[..., :3] * (1 - a)
    dst[..., 3:4] = np.maximum(dst[..., 3:4], src[..., 3:4])
    base = base.copy()
    base[y : y + h, x : x + w] = dst.round().astype(np.uint8)
    return base


def run_demo(scene: Scene, size, script: str | None, out: Callable = print) -> int:
    Demo(scene, size, script, out).run()
    return 0
