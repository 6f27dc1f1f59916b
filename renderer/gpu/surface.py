"""A canvas as a render target: any rendercanvas canvas (the demo's GLFW window, the notebook's Jupyter
widget), its depth texture and a screenshot of its own texture. The demo and the notebook view keep
state and input; everything wgpu about where their frames go is here.
"""

import numpy as np
import wgpu

from renderer.gpu.frame import Target
from renderer.gpu.pipelines import DEPTH_FORMAT
from renderer.gpu.readback import Readback


class CanvasTarget:
    """A rendercanvas canvas as a render target, whatever its backend: a GLFW window (the screen), a
    Jupyter widget (jupyter_rfb: a bitmap), or an offscreen canvas, all through the canvas's wgpu context.
    Draw inside the canvas's draw function (``canvas.request_draw(fn)``); the canvas presents the frame
    itself afterwards.
    """

    def __init__(self, device, canvas):
        self.device, self.canvas = device, canvas
        self.context = canvas.get_wgpu_context()
        preferred = self.context.get_preferred_format(device.adapter)
        # sRGB encoding in hardware, as the window and the PNGs (a bitmap canvas offers rgba8unorm-srgb).
        self.format = preferred if preferred.endswith("-srgb") else f"{preferred}-srgb"
        self.size = (0, 0)
        self.depth = None
        self.texture = None

    def begin(self) -> Target:
        """The canvas's texture for this frame as a render target (depth remade when the size changes)."""
        size = tuple(int(v) for v in self.canvas.get_physical_size())
        if size != self.size or self.depth is None:
            usage = wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
            self.context.configure(device=self.device, format=self.format, usage=usage)
            if self.depth is not None:
                self.depth.destroy()
            self.size = size
            self.depth = self.device.create_texture(
                label=f"canvas depth {size[0]}x{size[1]}",
                size=(max(size[0], 1), max(size[1], 1), 1),
                format=DEPTH_FORMAT,
                usage=wgpu.TextureUsage.RENDER_ATTACHMENT,
            )
        self.texture = self.context.get_current_texture()
        return Target(self.texture.create_view(), self.depth.create_view(), self.format, self.size)

    def screenshot(self) -> np.ndarray:
        """This frame's texture (call inside the draw function) as 8-bit sRGB RGB, (H, W, 3)."""
        readback = Readback(self.device, self.size, 4, "canvas screenshot")
        try:
            texels = readback.read(self.texture, np.uint8)
        finally:
            readback.destroy()
        order = [2, 1, 0] if self.format.startswith("bgra") else [0, 1, 2]
        return np.ascontiguousarray(texels[..., order])

    def release(self) -> None:
        """Before the window goes: unconfigure the surface, so no surface texture outlives the native
        window it draws into (the demo's process once crashed with SIGSEGV after its last frame, at
        exit, under heavy load; not reproduced in 36 runs since, so this is a precaution, not a proven
        fix). wgpu-py 0.32's queue.on_submitted_work_done_sync does not match wgpu-native's callback
        type, so no wait for the queue here."""
        self.context.unconfigure()
        if self.depth is not None:
            self.depth.destroy()
        self.texture = self.depth = None
        self.size = (0, 0)

    def present(self) -> None:
        """Nothing to do: rendercanvas presents when the draw function returns."""
