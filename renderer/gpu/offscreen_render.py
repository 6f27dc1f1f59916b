"""Render a scene offscreen to a float32 array: the function behind ``shade render`` and the tests."""

import io

import numpy as np

from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.scene import Scene

_cache: dict = {}
# A scene shown in Jupyter is rendered at its own size, scaled to at most this width.
PREVIEW_WIDTH = 768


def get_renderer():
    """The process's device and renderer, made on first use (pipelines and buffers are cached in it)."""
    if "renderer" not in _cache:
        from renderer.gpu.device import get_device
        from renderer.gpu.frame import Renderer

        _cache["renderer"] = Renderer(get_device())
    return _cache["renderer"]


def render_array(
    scene: Scene,
    size: tuple[int, int] | None = None,
    model: ShadingModel | None = None,
    interpolation: Interpolation | None = None,
    msaa: int = 1,
    renderer=None,
) -> np.ndarray:
    """Linear RGB + coverage alpha, float32 (H, W, 4), row 0 at the top, before any clamping.

    ``renderer``: another ``Renderer`` on the same device (the stress suite's naive variants).
    """
    renderer = renderer or get_renderer()
    target = _offscreen(renderer, size or scene.size, msaa, outputs=False)
    renderer.render(scene, target.target, model=model, interpolation=interpolation)
    return target.read()


def _offscreen(renderer, size: tuple[int, int], msaa: int, outputs: bool):
    from renderer.gpu.offscreen import Offscreen

    key = ("offscreen", size, msaa, outputs)
    if key not in _cache:
        # Keep the three most recent targets only: a 1080p float target with its readback is ~75 MiB.
        old = [k for k in _cache if k[0] == "offscreen"]
        for k in old[: max(0, len(old) - 2)]:
            _cache.pop(k).destroy()
        _cache[key] = Offscreen(renderer.device, size, msaa, outputs)
    target = _cache.pop(key)
    _cache[key] = target  # most recently used last
    return target


def render_outputs(
    scene: Scene,
    size: tuple[int, int] | None = None,
    model: ShadingModel | None = None,
    interpolation: Interpolation | None = None,
    renderer=None,
) -> dict[str, np.ndarray]:
    """One frame drawn once into colour and the extra targets: ``color`` (H, W, 4) as ``render_array``,
    ``depth`` (H, W) float32 view depth, ``normal`` (H, W, 3) float32, ``id`` (H, W) int32."""
    renderer = renderer or get_renderer()
    target = _offscreen(renderer, size or scene.size, 1, outputs=True)
    renderer.render(scene, target.target, model=model, interpolation=interpolation)
    return {"color": target.read(), **target.read_outputs()}


def preview_png(scene: Scene) -> bytes:
    """The scene as a notebook shows it: each node's model, the scene's camera and size (at most
    PREVIEW_WIDTH wide), sRGB PNG bytes as ``shade render`` writes."""
    from PIL import Image

    from renderer.io.image_io import to_8bit

    w, h = scene.size
    if w > PREVIEW_WIDTH:
        w, h = PREVIEW_WIDTH, max(1, round(h * PREVIEW_WIDTH / w))
    buffer = io.BytesIO()
    Image.fromarray(to_8bit(render_array(scene, (w, h))), "RGB").save(buffer, format="PNG")
    return buffer.getvalue()
