"""``shade demo``: a GLFW window showing the three models live, drawn by the same ``Renderer`` as the
offscreen command, redrawn only when something changed. The window is a rendercanvas GLFW canvas, the
canvas layer the notebook view (``renderer/app/notebook.py``) uses with its Jupyter backend: both draw
through ``renderer/gpu/surface.CanvasTarget`` and take input through ``Demo.on_event``.

Scripted input (``--script``) drives the same handlers as the keyboard and mouse, for tests under Xvfb
and for reproducible screenshots: ``key:2, orbit:30,0, zoom:0.8, pan:0.1,0, resize:640x360, wait:2,
screenshot:out.png, quit``.
"""

import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import orbit as orbit_math
from renderer.scene.lights import MAX_LIGHTS, PointLight
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.meshes import retessellated, retessellated_count
from renderer.scene.scene import Scene

MODELS = {"1": ShadingModel.FLAT, "2": ShadingModel.GOURAUD, "3": ShadingModel.PHONG}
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
        if name in ("orbit", "pan"):  # two numbers: the next part is the second
            if i + 1 >= len(parts):
                raise ShadeError(f"--script: {name} needs two numbers, as {name}:30,0")
            arg = f"{arg},{parts[i + 1]}"
            i += 1
        if name not in ("key", "orbit", "zoom", "pan", "resize", "wait", "screenshot", "quit"):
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
        self.interpolation = Interpolation.PERSPECTIVE
        self.dirty, self.running = True, True
        self.frame_ms = 0.0
        self.light_angle = 0.0
        self._drag = None
        self._pending_screenshot: Path | None = None
        self._shot_names: set[Path] = set()  # screenshot names handed out, so none is reused
        self._shot: Path | None = None
        self._draw_error: Exception | None = None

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
        self.fb_size = (w, h)
        self.dirty = True

    def _poll(self) -> None:
        """Window-system events into rendercanvas and on to ``on_event`` (what its scheduler does)."""
        self.canvas._process_events()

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
        """The current view into ``target``: one model, or the three side by side (the window and the
        notebook view both draw through here)."""
        w, h = target.size
        third = w // 3
        if self.compare and third >= 1:  # below 3 px there is no panel to draw (and no aspect ratio)
            for i, model in enumerate(ShadingModel):
                self.renderer.render(
                    self.scene,
                    target,
                    model=model,
                    interpolation=self.interpolation,
                    viewport=(i * third, 0, third, h),
                    clear=i == 0,
                    wireframe=self.wireframe,
                )
        else:
            self.renderer.render(
                self.scene,
                target,
                model=self.model,
                interpolation=self.interpolation,
                wireframe=self.wireframe,
            )

    def _save(self, path: Path) -> None:
        """The window's own surface texture (before present) to a PNG."""
        from renderer.io.image_io import check_image_output, save_png_8bit

        check_image_output(path)
        save_png_8bit(path, self.surface.screenshot())  # through the one writer, format from the name
        self.out(f"screenshot: {path}")

    def title(self) -> str:
        label = (
            "flat | Gouraud | Phong" if self.compare else (self.model.value if self.model else "scene models")
        )
        interp = " (linear)" if self.interpolation is Interpolation.LINEAR else ""
        tris = sum(n.mesh.triangle_count for n, _ in self.scene.drawables())
        return f"shade — {label}{interp} — {tris:,} triangles — {self.frame_ms:.1f} ms"

    def _title(self) -> None:
        self.canvas.set_title(self.title())

    def _mark(self) -> None:
        self.dirty = True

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
            self._drag = ("pan" if pan else "orbit", (event["x"], event["y"]))
        elif kind == "pointer_up":
            self._drag = None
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
        if key in MODELS:
            self.model, self.compare = MODELS[key], False
        elif k == "c":
            self.compare = not self.compare
        elif k == "l":
            self.animate = not self.animate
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
            from renderer.app.cli import DEMO_KEYS

            self.out(DEMO_KEYS)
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
        lights = [light for light in self.scene.lights if isinstance(light, PointLight)]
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
                    self.glfw.wait_events_timeout(0.02)
                    self._poll()
                self._configure()
            elif name == "wait":
                for _ in range(int(arg or 1)):
                    self.draw()
            elif name == "screenshot":
                self.draw(screenshot=Path(arg))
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
                elif not self.script:
                    glfw.wait_events()  # sleep until input: no redraw of an unchanged scene
                    last = time.perf_counter()
                self._poll()
                if self.dirty or self._pending_screenshot:
                    shot, self._pending_screenshot = self._pending_screenshot, None
                    self.draw(screenshot=shot)
                if self.script:
                    self._run_script_step()
        finally:
            self.canvas.close()
            glfw.terminate()


def run_demo(scene: Scene, size, script: str | None, out: Callable = print) -> int:
    Demo(scene, size, script, out).run()
    return 0
