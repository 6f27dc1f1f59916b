"""Render a scene offscreen: to a linear float32 array (``render_array``: measuring, ``--float-out``, the
tests) or to the 8-bit sRGB display image (``render_display``: the PNG of ``shade render``, the turntable).

One device per process, used by one thread at a time: every function here holds ``DEVICE_LOCK`` while it
touches the device, its cached targets or the renderer's per-frame state (wgpu-native aborts the process
when two threads record into shared objects at once). Serialising costs no parallelism worth having here:
lavapipe already rasterises one frame on every core, and a second device would double the memory.
"""

import io
import threading
from contextlib import contextmanager

import numpy as np

from renderer.errors import ShadeError
from renderer.gpu.device import gpu_reason
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.scene import Scene

_cache: dict = {}
# Held around every use of the device; re-entrant, so a caller may hold it across several renders (the
# Python API holds it from validation to readback, so a scene is not changed by another call meanwhile).
DEVICE_LOCK = threading.RLock()
# A scene shown in Jupyter is rendered at its own size, scaled to at most this width.
PREVIEW_WIDTH = 768


def get_renderer():
    """The process's device and renderer, made on first use (pipelines and buffers are cached in it)."""
    with DEVICE_LOCK:
        return _get_renderer()


def _get_renderer():
    if "renderer" not in _cache:
        from renderer.gpu.device import get_device
        from renderer.gpu.frame import Renderer

        _cache["renderer"] = Renderer(get_device())
    return _cache["renderer"]


# Host bytes per pixel besides the GPU target, measured with tracemalloc at 1024²: the float32 readback
# copy (16) and the PNG encoding's temporaries (to_8bit's float arrays, ~64).
HOST_BYTES_PER_PIXEL = 80
# depth r32float + normal rgba32float + id r32sint, each on the GPU, in a readback buffer and an array.
OUTPUT_BYTES_PER_PIXEL = 3 * (4 + 16 + 4)


def target_memory(device, size: tuple[int, int], msaa: int, display: bool = False) -> dict[str, int]:
    """What a render of ``size`` allocates, by part, in bytes (textures count only where they live in
    host memory: on a CPU adapter such as lavapipe)."""
    from renderer.gpu.readback import padded_row

    w, h = size
    texel = 4 if display else 16 if msaa == 1 else 8  # rgba8unorm(-srgb), rgba32float, rgba16float
    host = 8 if display else HOST_BYTES_PER_PIXEL  # the display path reads back bytes, no encoding floats
    parts = {"readback buffer": padded_row(w, texel) * h, "image arrays": host * w * h}
    if device.adapter.info.get("adapter_type") == "CPU":
        color = texel * msaa + (texel if msaa > 1 else 0)  # MSAA adds a resolve texture
        parts["render target"] = (color + 4 * msaa) * w * h  # + depth32float per sample
    return parts


def new_target(
    device, size: tuple[int, int], msaa: int, outputs: bool = False, display: bool = False, srgb: bool = True
):
    """An Offscreen target, refused with the numbers when it cannot fit, and any allocation failure that
    still happens turned into one line."""
    import wgpu

    from renderer.errors import ShadeError
    from renderer.gpu.offscreen import Offscreen
    from renderer.scene import memory

    w, h = size
    parts = target_memory(device, size, msaa, display)
    if outputs:  # depth, normal and id targets with their readbacks and arrays
        parts["depth, normal and id outputs"] = OUTPUT_BYTES_PER_PIXEL * w * h
    memory.check_fits(f"a {w}x{h} render", parts, "use a smaller --size")
    try:
        return Offscreen(device, size, msaa, outputs=outputs, display=display, srgb=srgb)
    except MemoryError:
        raise ShadeError(f"out of memory making a {w}x{h} render target; use a smaller --size") from None
    except wgpu.GPUError as exc:
        raise ShadeError(f"the GPU could not allocate a {w}x{h} render target ({gpu_reason(exc)})") from None


def _target(renderer, size, msaa: int, display: bool, srgb: bool, outputs: bool):
    key = ("offscreen", size, msaa, display, srgb, outputs)
    if key not in _cache:
        # Keep the three most recent targets only: a 1080p float target with its readback is ~75 MiB.
        old = [k for k in _cache if k[0] == "offscreen"]
        for k in old[: max(0, len(old) - 2)]:
            _cache.pop(k).destroy()
        # Read after every frame: the copy goes into the frame's own command buffer (one submit).
        target = new_target(renderer.device, size, msaa, outputs, display, srgb)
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
    with DEVICE_LOCK:
        renderer = renderer or get_renderer()
        size = size or scene.size
        target = _target(renderer, size, msaa, display=False, srgb=True, outputs=False)
        with _one_line_failures(size):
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
        with DEVICE_LOCK:
            renderer = get_renderer()
            size = size or scene.size
            target = _target(renderer, size, msaa, display=True, srgb=srgb, outputs=False)
            with _one_line_failures(size):
                renderer.render(scene, target.target, model=model, interpolation=interpolation)
                image = target.read_display()
    if check and (bad := non_finite_pixels(image)):
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    return image


@contextmanager
def _one_line_failures(size: tuple[int, int]):
    """An allocation the estimate did not foresee is still one line."""
    import wgpu

    from renderer.errors import ShadeError

    try:
        yield
    except MemoryError:
        raise ShadeError(f"out of memory rendering at {size[0]}x{size[1]}; use a smaller --size") from None
    except wgpu.GPUError as exc:
        raise ShadeError(f"the GPU failed rendering at {size[0]}x{size[1]} ({gpu_reason(exc)})") from None


def render_outputs(
    scene: Scene,
    size: tuple[int, int] | None = None,
    model: ShadingModel | None = None,
    interpolation: Interpolation | None = None,
    renderer=None,
) -> dict[str, np.ndarray]:
    """One frame drawn once into colour and the extra targets: ``color`` (H, W, 4) as ``render_array``,
    ``depth`` (H, W) float32 view depth, ``normal`` (H, W, 3) float32, ``id`` (H, W) int32."""
    with DEVICE_LOCK:
        renderer = renderer or get_renderer()
        size = size or scene.size
        target = _target(renderer, size, 1, display=False, srgb=True, outputs=True)
        with _one_line_failures(size):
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
