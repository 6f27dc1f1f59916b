"""An offscreen target with float readback: rgba32float without MSAA, rgba16float with 4× MSAA
(WebGPU does not multisample rgba32float), and depth32float for reversed Z.
"""

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.gpu.frame import Target
from renderer.gpu.pipelines import DEPTH_FORMAT
from renderer.gpu.readback import Readback


class Offscreen:
    def __init__(self, device, size: tuple[int, int], msaa: int = 1):
        if msaa not in (1, 4):
            raise ShadeError(f"msaa must be 1 or 4, got {msaa}")
        limit = device.limits["max-texture-dimension-2d"]
        w, h = size
        if not (1 <= w <= limit and 1 <= h <= limit):
            raise ShadeError(f"size {w}x{h} is out of range: this device allows 1..{limit} per side")
        self.device, self.size, self.msaa = device, size, msaa
        self._readback = None
        self.readbacks_created = 0  # readback buffers made: one per target, reused every frame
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
        self.target = Target(
            color_view=self.color.create_view(),
            depth_view=self.depth.create_view(),
            color_format=self.format,
            size=size,
            sample_count=msaa,
            resolve_view=self.resolve.create_view() if self.resolve else None,
        )

    def destroy(self) -> None:
        for texture in (self.color, self.resolve, self.depth):
            if texture is not None:
                texture.destroy()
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
        texel = 16 if self.format == "rgba32float" else 8
        if self._readback is None:
            w, h = self.size
            self._readback = Readback(self.device, self.size, texel, f"readback {w}x{h}")
            self.readbacks_created += 1
        data = self._readback.read(self.resolve or self.color, np.float32 if texel == 16 else np.float16)
        return data.astype(np.float32, copy=False)
