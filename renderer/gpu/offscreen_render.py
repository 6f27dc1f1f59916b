"""Render a scene offscreen to a float32 array: the function behind ``shade render`` and the tests."""

import numpy as np

from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.scene import Scene

_cache: dict = {}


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
    from renderer.gpu.offscreen import Offscreen

    renderer = renderer or get_renderer()
    size = size or scene.size
    key = ("offscreen", size, msaa)
    if key not in _cache:
        # Keep the three most recent targets only: a 1080p float target with its readback is ~75 MiB.
        old = [k for k in _cache if k[0] == "offscreen"]
        for k in old[: max(0, len(old) - 2)]:
            _cache.pop(k).destroy()
        _cache[key] = Offscreen(renderer.device, size, msaa)
    target = _cache.pop(key)
    _cache[key] = target  # most recently used last
    renderer.render(scene, target.target, model=model, interpolation=interpolation)
    return target.read()
