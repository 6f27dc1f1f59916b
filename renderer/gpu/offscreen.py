"""Offscreen targets, one per use. *Float* (measuring: ``--float-out``, ``bench accuracy``, the exactness
tests): rgba32float without MSAA, rgba16float with 4× MSAA (WebGPU does not multisample rgba32float), read
back as linear float32. *Display* (the PNG of ``shade render``, the turntable): rgba8unorm-srgb, so the GPU
clamps and sRGB-encodes on write and the readback is 4 bytes a pixel instead of 16 — on lavapipe the float
target costs about twice the 8-bit one to draw into, and four times to copy and read back. Depth is
depth32float for reversed Z in both. With ``outputs=True`` a float target also holds the depth
(r32float), normal (rgba32float) and id (r32sint) targets of the same frame (no MSAA: they are values at
pixel centres, and integer ids cannot be resolved).
"""

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.gpu.frame import Target
from renderer.gpu.pipelines import DEPTH_FORMAT
from renderer.gpu.readback import Readback
from renderer.io import outputs as kinds
from renderer.io.request import check_msaa, check_pixel_centres

DISPLAY_FORMATS = {True: "rgba8unorm-srgb", False: "rgba8unorm"}  # sRGB-encoded, or clamped linear


class Offscreen:
    """``display``: an 8-bit target (``srgb``: sRGB-encoded, else clamped linear), read by ``read_display``;
    otherwise a float target read by ``read`` (and, with ``outputs``, ``read_outputs``)."""

    def __init__(
        self,
        device,
        size: tuple[int, int],
        msaa: int = 1,
        outputs: bool = False,
        display: bool = False,
        srgb: bool = True,
    ):
        _check(device, size, msaa, outputs, display)
        w, h = size
        self.device, self.size, self.msaa = device, size, msaa
        self._readback = None
        self.readbacks_created = 0  # readback buffers made: one per target, reused every frame
        self.display = display
        if display:
            self.format = DISPLAY_FORMATS[srgb]
        else:
            self.format = "rgba32float" if msaa == 1 else "rgba16float"
        usage = wgpu.TextureUsage.RENDER_ATTACHMENT
        extent = (w, h, 1)
        self.color = device.create_texture(
            label=f"offscreen colour {w}x{h}x{msaa}", size=extent, format=self.format,
            usage=usage | (wgpu.TextureUsage.COPY_SRC if msaa == 1 else 0), sample_count=msaa,
        )  # fmt: skip
        self.resolve = None
        if msaa > 1:
            self.resolve = device.create_texture(
                label=f"offscreen resolve {w}x{h}", size=extent, format=self.format,
                usage=usage | wgpu.TextureUsage.COPY_SRC,
            )  # fmt: skip
        self.depth = device.create_texture(
            label=f"offscreen depth {w}x{h}x{msaa}", size=extent, format=DEPTH_FORMAT, usage=usage,
            sample_count=msaa,
        )  # fmt: skip
        self.outputs, self._output_readbacks = [], []
        if outputs:
            self._make_outputs()
        self._copied = False  # the last frame's command buffer already copied the image to the readback
        self.target = Target(
            output_views=tuple(t.create_view() for t in self.outputs),
            color_view=self.color.create_view(),
            depth_view=self.depth.create_view(),
            color_format=self.format,
            size=size,
            sample_count=msaa,
            resolve_view=self.resolve.create_view() if self.resolve else None,
        )

    def _make_outputs(self) -> None:
        """The extra targets (the output table's, in @location order) and a readback for each."""
        w, h = self.size
        for kind in kinds.EXTRA:
            self.outputs.append(
                self.device.create_texture(
                    label=f"offscreen {kind.name} output {w}x{h}",
                    size=(w, h, 1),
                    format=kind.gpu_format,
                    usage=wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC,
                )
            )
            label = f"readback {kind.name} {w}x{h}"
            self._output_readbacks.append(Readback(self.device, self.size, kind.texel, label))

    def destroy(self) -> None:
        for texture in (self.color, self.resolve, self.depth, *self.outputs):
            if texture is not None:
                texture.destroy()
        for readback in self._output_readbacks:
            readback.destroy()
        if self._readback is not None:
            self._readback.destroy()

    def sync(self) -> None:
        """Wait for the GPU to finish the last frame by reading back one texel (wgpu-py 0.32's
        ``on_submitted_work_done_sync`` does not wait; a mapped readback does)."""
        self.device.queue.read_texture(
            {"texture": self.resolve or self.color, "mip_level": 0, "origin": (0, 0, 0)},
            {"offset": 0, "bytes_per_row": 256},
            (1, 1, 1),
        )

    def read(self) -> np.ndarray:
        """The last frame as float32 (H, W, 4), row 0 at the top; waits for the GPU to finish.

        One MAP_READ buffer is made per target and reused every frame (queue.read_texture would make
        a new staging buffer each call).
        """
        if self.display:
            raise ValueError("a display target is read with read_display()")
        texel = 16 if self.format == "rgba32float" else 8
        data = self._read(texel, np.float32 if texel == 16 else np.float16)
        return data.astype(np.float32, copy=False)

    def read_in_frame(self) -> "Offscreen":
        """Have every frame drawn into this target copy itself into the readback buffer inside the
        frame's own command buffer, so that ``read``/``read_display`` only map it: one submit a frame
        instead of two. For targets read after every frame (it costs the copy when they are not)."""
        self.target.after_pass = self._encode_copy
        return self

    def _readback_buffer(self, texel: int) -> Readback:
        if self._readback is None:
            w, h = self.size
            label = f"{'display ' if self.display else ''}readback {w}x{h}"
            self._readback = Readback(self.device, self.size, texel, label)
            self.readbacks_created += 1
        return self._readback

    def _encode_copy(self, encoder) -> None:
        texel = 4 if self.display else (16 if self.format == "rgba32float" else 8)
        self._readback_buffer(texel).encode(encoder, self.resolve or self.color)
        self._copied = True

    def _read(self, texel: int, dtype) -> np.ndarray:
        readback = self._readback_buffer(texel)
        if self._copied:
            self._copied = False
            return readback.read_copied(dtype)
        return readback.read(self.resolve or self.color, dtype)

    def read_outputs(self) -> dict[str, np.ndarray]:
        """The last frame's extra outputs: ``depth`` float32 (H, W), ``normal`` float32 (H, W, 3) and
        ``id`` int32 (H, W), row 0 at the top."""
        if not self.outputs:
            raise ShadeError("this target was made without outputs")
        out = {}
        for kind, readback, texture in zip(kinds.EXTRA, self._output_readbacks, self.outputs, strict=True):
            texels = readback.read(texture, np.dtype(kind.dtype), channels=kind.read_channels)
            # (H, W) from one channel, or the kind's channels of a wider texel (normal: xyz of rgba).
            out[kind.name] = texels[..., 0] if kind.channels is None else texels[..., : kind.channels].copy()
        return out

    def read_display(self) -> np.ndarray:
        """The last frame of a display target as uint8 (H, W, 4), row 0 at the top: RGB as the PNG stores
        it; alpha 255 where the colour was finite (see ``non_finite_pixels``). Waits for the GPU."""
        if not self.display:
            raise ValueError("a float target is read with read()")
        return self._read(4, np.uint8)


def _check(device, size: tuple[int, int], msaa: int, outputs: bool, display: bool) -> None:
    """What a target of these options needs, checked before anything is made (one line each)."""
    if outputs and display:
        raise ShadeError("the depth, normal and id outputs come with a float target, not a display one")
    check_msaa(msaa)
    if outputs:
        check_pixel_centres(kinds.EXTRA_NAMES, msaa)
    need = 16 + sum(k.texel for k in kinds.EXTRA)  # rgba32float colour and the extra targets
    if outputs and device.limits["max-color-attachment-bytes-per-sample"] < need:
        raise ShadeError(
            "this device allows only "
            f"{device.limits['max-color-attachment-bytes-per-sample']} colour bytes per sample; the "
            f"{', '.join(kinds.EXTRA_NAMES)} outputs need {need}"
        )
    limit = device.limits["max-texture-dimension-2d"]
    w, h = size
    if not (1 <= w <= limit and 1 <= h <= limit):
        raise ShadeError(f"size {w}x{h} is out of range: this device allows 1..{limit} per side")


def non_finite_pixels(display: np.ndarray) -> int:
    """How many pixels of a ``read_display`` image had a NaN or infinite colour: display pipelines write
    alpha 0 there (wgsl/lighting.wgsl, FINITE_ALPHA) over a background of alpha 1, so an 8-bit image says
    what the float check of a float image would."""
    if (
        display.dtype == np.uint8
        and display.ndim == 3
        and display.shape[2] == 4
        and display.flags.c_contiguous
    ):
        # Each pixel as one little-endian uint32, alpha its top byte: alpha < 255 is the word below
        # 0xFF000000. One contiguous pass (0.02 ms at 256²) instead of a strided one over every fourth
        # byte (0.08, and 0.3 on a frame just copied out of the readback buffer), the same count.
        words = display.view("<u4")
        return int(np.count_nonzero(words < np.uint32(0xFF000000)))
    return int((display[..., 3] != 255).sum())
