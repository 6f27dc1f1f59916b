"""The window as a render target: a GLFW window's wgpu surface (sRGB), its depth texture, present, and a
screenshot of the surface itself. The demo keeps state and input; everything wgpu about the window is here.
"""

import numpy as np
import wgpu
from wgpu.utils.glfw_present_info import get_glfw_present_info

from renderer.gpu.frame import Target
from renderer.gpu.pipelines import DEPTH_FORMAT
from renderer.gpu.readback import Readback

SURFACE_FORMAT = "bgra8unorm-srgb"  # the window shows sRGB, like the PNGs


class WindowTarget:
    def __init__(self, device, window):
        self.device = device
        self.context = wgpu.gpu.get_canvas_context(get_glfw_present_info(window))
        self.size = (0, 0)
        self.depth = None
        self.texture = None

    def configure(self, size: tuple[int, int]) -> None:
        """(Re)configure for a framebuffer size; (0, 0) is a minimised window with nothing to draw into."""
        self.size = size
        if 0 in size:
            return
        self.context.set_physical_size(*size)
        usage = wgpu.TextureUsage.RENDER_ATTACHMENT | wgpu.TextureUsage.COPY_SRC
        self.context.configure(device=self.device, format=SURFACE_FORMAT, usage=usage)
        if self.depth is not None:
            self.depth.destroy()
        self.depth = self.device.create_texture(
            label=f"window depth {size[0]}x{size[1]}",
            size=(*size, 1),
            format=DEPTH_FORMAT,
            usage=wgpu.TextureUsage.RENDER_ATTACHMENT,
        )

    def begin(self) -> Target:
        """The surface's next texture as a render target (call ``present`` after drawing)."""
        self.texture = self.context.get_current_texture()
        return Target(self.texture.create_view(), self.depth.create_view(), SURFACE_FORMAT, self.size)

    def screenshot(self) -> np.ndarray:
        """The current surface texture (before present) as 8-bit sRGB RGB, (H, W, 3)."""
        readback = Readback(self.device, self.size, 4, "screenshot")
        try:
            bgra = readback.read(self.texture, np.uint8)
        finally:
            readback.destroy()
        return np.ascontiguousarray(bgra[..., [2, 1, 0]])

    def present(self) -> None:
        self.context.present()
