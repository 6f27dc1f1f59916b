"""A ``shade web`` page checked in a real browser: headless Chromium (Dawn's WebGPU on SwiftShader) draws
each model, and the canvas is compared with ``shade render`` of the same scene and size (wgpu-native on
the machine's Vulkan): two independent WebGPU implementations running the same WGSL.

Two measures per model: the 8-bit canvas as a student sees it against the native PNG's pixels (share
within 1 and 2 levels, the worst pixel), and the linear colour before 8-bit encoding (the page draws the
view once more into an rgba32float texture) against ``render_array``, split into pixels both cover and
pixels only one covers (a pixel centre on a triangle edge is a tie the two rasterizers may break
differently).
"""

import base64
import io
import shutil
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io.request import MODELS
from renderer.scene.materials import ShadingModel
from renderer.scene.scene import Scene

CHROMIUM = "/usr/bin/chromium"
# Chromium's headless WebGPU on SwiftShader (the flags), with no network chatter. The last four
# give the canvas a compositor it can share images with: without them Chromium 156 cannot create the
# WebGPU canvas's swap-chain image ("Could not find SharedImageBackingFactory") and loses the device at
# the first present ("A valid external Instance reference no longer exists"); off-canvas work runs fine.
FLAGS = (
    "--headless=new", "--no-sandbox", "--enable-unsafe-webgpu", "--use-webgpu-adapter=swiftshader",
    "--enable-unsafe-swiftshader", "--disable-background-networking", "--disable-component-update",
    "--disable-sync", "--no-first-run", "--use-gl=angle", "--use-angle=swiftshader",
    "--enable-features=Vulkan", "--use-vulkan=swiftshader",
)  # fmt: skip


def missing() -> str | None:
    """Why the browser check cannot run here, or None when it can."""
    if shutil.which("chromium") is None and not Path(CHROMIUM).exists():
        return f"no Chromium at {CHROMIUM} (apt-get install chromium; ./bootstrap.sh test does it as root)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright for Python is not installed (pip install playwright; never playwright install)"
    return None


@contextmanager
def chromium():
    """A headless Chromium with WebGPU on SwiftShader and a fresh profile, closed afterwards."""
    reason = missing()
    if reason:
        raise ShadeError(f"cannot check in a browser: {reason}")
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="shade-chromium-") as profile, sync_playwright() as p:
        context = p.chromium.launch_persistent_context(
            profile,
            executable_path=CHROMIUM,
            args=list(FLAGS),
            headless=True,
            viewport={"width": 1024, "height": 768},
            device_scale_factor=1,
            offline=True,  # nothing may come from the network: the page must work alone
        )
        try:
            yield context
        finally:
            context.close()


def open_view(context, page_path: Path, query: str, timeout_s: float = 60.0, init_script: str | None = None):
    """The page opened with ``query`` and its first frame on screen (or a one-line error);
    ``init_script``: JavaScript run before the page's own (a test's stand-in for another browser)."""
    page = context.new_page()
    if init_script is not None:
        page.add_init_script(init_script)
    messages: list[str] = []
    page.on("console", lambda m: messages.append(m.text) if m.type == "error" else None)
    page.goto(f"{page_path.resolve().as_uri()}?{query}")
    page.wait_for_selector("body[data-ready], body[data-error]", timeout=timeout_s * 1e3)
    error = page.evaluate("document.body.dataset.error || null")
    if error:
        text = page.evaluate("document.getElementById('message').textContent")
        raise ShadeError(f"the page did not draw in Chromium ({error}): {text}")
    return page


def settled(page) -> None:
    """Returns once what the last input asked for is on screen: the page draws a changed view in its next
    animation frame, and two frames later that frame has been composited. A fixed wait assumed the page
    drew within it; a loaded machine can take longer, and this waits for the frames themselves."""
    page.evaluate(
        "() => new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(() => "
        "requestAnimationFrame(done))))"
    )


def canvas_pixels(page) -> np.ndarray:
    """The canvas as shown: (H, W, 3) uint8 from a screenshot of the element."""
    from PIL import Image

    png = page.locator("#canvas").screenshot()
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def float_pixels(page, size: tuple[int, int]) -> np.ndarray:
    """The current view in linear float32 (H, W, 4), read back by the page itself."""
    raw = base64.b64decode(page.evaluate("window.shade.readFloat()"))
    return np.frombuffer(raw, dtype="<f4").reshape(size[1], size[0], 4).copy()


@dataclass
class Agreement:
    model: str
    within_1: float  # share of pixels whose 8-bit RGB differ by at most 1 level in every channel
    within_2: float
    worst: int  # the largest 8-bit difference
    worst_at: tuple[int, int]  # (x, y)
    coverage_differs: int  # pixels one side covers and the other does not
    covered: int  # pixels both cover
    float_median: float  # linear RGB difference on pixels both cover
    float_p99: float
    float_max: float
    float_over_1e3: int  # pixels both cover, differing by more than 1e-3 (another triangle won the tie)

    def line(self) -> str:
        x, y = self.worst_at
        return (
            f"{self.model:8} {100 * self.within_1:7.3f}% {100 * self.within_2:7.3f}%  {self.worst:4d} at "
            f"({x}, {y})   {self.coverage_differs:4d}  {self.float_median:.1e}  {self.float_p99:.1e}  "
            f"{self.float_max:.1e}  {self.float_over_1e3:5d} of {self.covered}"
        )


HEADER = (
    "model     ≤1 level ≤2 levels  worst pixel     coverage  linear: median    p99     max  >1e-3 (pixels)"
)


def agreement(model: str, web8: np.ndarray, native8: np.ndarray, web: np.ndarray, native: np.ndarray):
    d = np.abs(web8.astype(int) - native8.astype(int)).max(axis=2)
    y, x = np.unravel_index(int(d.argmax()), d.shape)
    both = (web[..., 3] == 1) & (native[..., 3] == 1)
    f = np.abs(web[..., :3] - native[..., :3]).max(axis=2)[both]
    return Agreement(
        model, float((d <= 1).mean()), float((d <= 2).mean()), int(d.max()), (int(x), int(y)),
        int(((web[..., 3] > 0) != (native[..., 3] > 0)).sum()), int(both.sum()),
        float(np.median(f)), float(np.quantile(f, 0.99)), float(f.max()), int((f > 1e-3).sum()),
    )  # fmt: skip


def compare_models(
    page_path: Path, scene: Scene, size: tuple[int, int], models=None, keep=None, context=None
) -> list[Agreement]:
    """Per model: the page's canvas in Chromium against ``shade render`` (see the module docstring).

    ``keep``: a dict that receives each model's (web 8-bit, native 8-bit, web float, native float);
    ``context``: a browser context from ``chromium()`` to reuse (default: a new one)."""
    if context is None:
        with chromium() as context:
            return compare_models(page_path, scene, size, models, keep, context)
    from renderer.gpu.offscreen_render import render_array, render_display

    results = []
    for model in models or list(MODELS):
        page = open_view(context, page_path, f"model={model}&ui=0")
        web8, web = canvas_pixels(page), float_pixels(page, size)
        page.close()
        native = render_array(scene, size, ShadingModel(model))
        native8 = render_display(scene, size, ShadingModel(model))[..., :3]  # shade render's PNG
        if web8.shape != native8.shape:
            got = f"{web8.shape[1]}x{web8.shape[0]}"
            raise ShadeError(f"the canvas is {got}, expected {size[0]}x{size[1]}")
        results.append(agreement(model, web8, native8, web, native))
        if keep is not None:
            keep[model] = (web8, native8, web, native)
    return results


# The float64 oracle rasterizes triangle by triangle in Python: beyond this it would take minutes.
ORACLE_TRIANGLES = 20_000


def float64_images(scene: Scene, size: tuple[int, int]):
    """(each model's exact image (float64 rasterizer and lighting, ``renderer/oracle``), the oracle's
    Raster: covering triangle and distance to its edges per pixel centre); None where the oracle does
    not apply (a texture, a triangle behind the eye, or too many triangles)."""
    from renderer.gpu.frame import Renderer
    from renderer.oracle import reference
    from renderer.oracle.images import world_corners
    from renderer.oracle.raster_reference import rasterize
    from renderer.scene.lights import in_world

    if any(Renderer.texture_of(node) is not None for node, _ in scene.drawables()):
        return None  # the oracle's lighting has no texture lookups
    pos, nrm, materials = world_corners(scene)
    if len(pos) > ORACLE_TRIANGLES:
        return None
    clip = (
        np.concatenate([pos, np.ones((*pos.shape[:2], 1))], axis=-1)
        @ scene.camera.clip_from_world(size[0] / size[1]).T
    )
    if not (clip[..., 3] > 0).all():
        return None
    raster = rasterize(clip, size)
    tri = np.maximum(raster.tri, 0)
    eye = scene.camera.eye
    lights = in_world(scene.lights, scene.camera)
    exact = {m.value: np.zeros((size[1], size[0], 3)) for m in ShadingModel}
    face_n = np.cross(pos[:, 1] - pos[:, 0], pos[:, 2] - pos[:, 0])
    owner = np.array([id(m) for m in materials])
    for material in {id(m): m for m in materials}.values():
        here = (owner == id(material))[tri] & (raster.tri >= 0)

        def shade(p, n, material=material):
            with np.errstate(invalid="ignore", divide="ignore"):
                return reference.shade(p, n, eye, material, lights, scene.ambient)

        corners = shade(pos, nrm)
        exact["flat"][here] = shade(pos.mean(axis=1), face_n)[tri][here]
        exact["gouraud"][here] = np.einsum("hwk,hwkc->hwc", raster.bary_persp, corners[tri])[here]
        p = np.einsum("hwk,hwkc->hwc", raster.bary_persp, pos[tri])
        n = np.einsum(
            "hwk,hwkc->hwc", raster.bary_persp, nrm[tri] / np.linalg.norm(nrm[tri], axis=-1)[..., None]
        )
        exact["phong"][here] = shade(p, n)[here]
    return exact, raster


def oracle_lines(scene: Scene, size: tuple[int, int], kept: dict) -> list[str]:
    """Per model, how far each side is from the float64 image on interior pixels (lines to print)."""
    found = float64_images(scene, size)
    if found is None:
        return [
            f"(no float64 comparison: the oracle needs no textures, every triangle in front of the eye, "
            f"at most {ORACLE_TRIANGLES:,})"
        ]
    exact, raster = found
    interior = (raster.tri >= 0) & (raster.margin >= 1.0)
    lines = [f"against float64 on {int(interior.sum())} pixels ≥ 1 px inside their triangle (p99 / max):"]
    for model, (_, _, web, native) in kept.items():
        errs = [np.abs(img[..., :3] - exact[model]).max(axis=-1)[interior] for img in (web, native)]
        web_e, nat_e = (f"{np.quantile(e, 0.99):.1e} / {e.max():.1e}" for e in errs)
        lines.append(f"{model:8} Chromium {web_e}   shade render {nat_e}")
    return lines
