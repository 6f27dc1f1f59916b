"""Render a scene offscreen: to a linear float32 array (``render_array``: measuring, ``--float-out``, the
tests) or to the 8-bit sRGB display image (``render_display``: the PNG of ``shade render``, the turntable).
"""

import io

import numpy as np

from renderer.errors import ShadeError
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


def _target(renderer, size, msaa: int, display: bool, srgb: bool, outputs: bool):
    from renderer.gpu.offscreen import Offscreen

    key = ("offscreen", size, msaa, display, srgb, outputs)
    if key not in _cache:
        # Keep the three most recent targets only: a 1080p float target with its readback is ~75 MiB.
        old = [k for k in _cache if k[0] == "offscreen"]
        for k in old[: max(0, len(old) - 2)]:
            _cache.pop(k).destroy()
        # Read after every frame: the copy goes into the frame's own command buffer (one submit).
        target = Offscreen(renderer.device, size, msaa, outputs=outputs, display=display, srgb=srgb)
        _cache[key] = target.read_in_frame()
    target = _cache.pop(key)
    _cache[key] = target  # most recently used last
    return target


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
    target = _target(renderer, size or scene.size, msaa, display=False, srgb=True, outputs=False)
    renderer.render(scene, target.target, model=model, interpolation=interpolation)
    return target.read()


def render_display(
    scene: Scene,
    size: tuple[int, int] | None = None,
    model: ShadingModel | None = None,
    interpolation: Interpolation | None = None,
    msaa: int = 1,
    srgb: bool = True,
    check: bool = True,
) -> np.ndarray:
    """The display image, uint8 (H, W, 4), row 0 at the top: RGB clamped to [0, 1] and sRGB-encoded by
    the GPU (``srgb=False``: clamped linear), as ``image_io.to_8bit`` makes it from the float image (to
    within one level: the GPU rounds its own way; with MSAA it is that conversion). Alpha 255 means
    finite. ``check``: raise ShadeError when any pixel was NaN or infinite rather than hand out a quietly
    wrong image."""
    from renderer.gpu.offscreen import non_finite_pixels

    if msaa > 1:
        # An 8-bit multisampled target would clamp each sample before the resolve averages them, so an edge
        # between an over-bright and a dark surface would come out darker than the float resolve's (up to
        # 20 levels, measured): with MSAA the float path stays, converted here.
        from renderer.io.image_io import to_8bit

        linear = render_array(scene, size, model, interpolation, msaa)
        finite = np.isfinite(linear[..., :3]).all(axis=2)
        image = np.dstack([to_8bit(linear, srgb), np.where(finite, 255, 0).astype(np.uint8)])
    else:
        renderer = get_renderer()
        target = _target(renderer, size or scene.size, msaa, display=True, srgb=srgb, outputs=False)
        renderer.render(scene, target.target, model=model, interpolation=interpolation)
        image = target.read_display()
    if check and (bad := non_finite_pixels(image)):
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    return image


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
    target = _target(renderer, size or scene.size, 1, display=False, srgb=True, outputs=True)
    renderer.render(scene, target.target, model=model, interpolation=interpolation)
    return {"color": target.read(), **target.read_outputs()}


def preview_png(scene: Scene) -> bytes:
    """The scene as a notebook shows it: each node's model, the scene's camera and size (at most
    PREVIEW_WIDTH wide), the sRGB PNG ``shade render`` writes (its display path)."""
    from PIL import Image

    w, h = scene.size
    if w > PREVIEW_WIDTH:
        w, h = PREVIEW_WIDTH, max(1, round(h * PREVIEW_WIDTH / w))
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(render_display(scene, (w, h))[..., :3]), "RGB").save(
        buffer, format="PNG"
    )
    return buffer.getvalue()
