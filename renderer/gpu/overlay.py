"""A 2-D overlay over any target: named RGBA images (labels, help, the profile line and plot) drawn at
pixel positions, alpha-blended over what the frame drew, in one render pass of its own.

It knows nothing about text or plots: callers hand it uint8 RGBA arrays (sRGB, straight alpha), made once
and kept; a texture is uploaded only when its image changes. Nothing here depends on how the window was
made: it draws into a ``Target`` like the renderer does.
"""

import numpy as np
import wgpu

from renderer.gpu.frame import Target
from renderer.wgsl import load_wgsl

# Per vertex: clip-space position (x, y) and the image's top-left corner in target pixels.
_VERTEX_LAYOUT = {
    "array_stride": 16,
    "step_mode": wgpu.VertexStepMode.vertex,
    "attributes": [
        {"format": wgpu.VertexFormat.float32x2, "offset": 0, "shader_location": 0},
        {"format": wgpu.VertexFormat.float32x2, "offset": 8, "shader_location": 1},
    ],
}
_MAX_IMAGES = 16


class Overlay:
    """Images by name, each at (x, y) in target pixels; ``draw`` blends them in insertion order."""

    def __init__(self, device, color_format: str):
        self.device, self.color_format = device, color_format
        self._images: dict[str, tuple[np.ndarray, tuple[int, int]]] = {}
        self._gpu: dict[str, tuple[object, object, bytes]] = {}  # name → (texture, bind group, its bytes)
        module = device.create_shader_module(label="overlay.wgsl", code=load_wgsl("overlay"))
        self.layout = device.create_bind_group_layout(
            label="overlay bind group layout",
            entries=[
                {
                    "binding": 0,
                    "visibility": wgpu.ShaderStage.FRAGMENT,
                    "texture": {"sample_type": wgpu.TextureSampleType.float},
                }
            ],
        )
        blend = {"src_factor": "src-alpha", "dst_factor": "one-minus-src-alpha", "operation": "add"}
        self.pipeline = device.create_render_pipeline(
            label=f"overlay/{color_format}",
            layout=device.create_pipeline_layout(
                label="overlay pipeline layout", bind_group_layouts=[self.layout]
            ),
            vertex={"module": module, "entry_point": "vs_main", "buffers": [_VERTEX_LAYOUT]},
            primitive={"topology": wgpu.PrimitiveTopology.triangle_list},
            fragment={
                "module": module,
                "entry_point": "fs_main",
                "targets": [{"format": color_format, "blend": {"color": blend, "alpha": blend}}],
            },
        )
        self.vertices = device.create_buffer(
            label="overlay vertices",
            size=_MAX_IMAGES * 6 * 16,
            usage=wgpu.BufferUsage.VERTEX | wgpu.BufferUsage.COPY_DST,
        )

    # --- what to draw ---------------------------------------------------------------------------------

    def set(self, name: str, rgba: np.ndarray, position: tuple[int, int]) -> None:
        """Show ``rgba`` (H, W, 4 uint8, sRGB, straight alpha) with its top-left corner at ``position``."""
        rgba = np.ascontiguousarray(rgba, dtype=np.uint8)
        if rgba.ndim != 3 or rgba.shape[2] != 4 or 0 in rgba.shape:
            raise ValueError(f"overlay {name}: expected a non-empty (H, W, 4) image, got {rgba.shape}")
        if name not in self._images and len(self._images) >= _MAX_IMAGES:
            raise ValueError(f"overlay: at most {_MAX_IMAGES} images")
        self._images[name] = (rgba, (int(position[0]), int(position[1])))

    def remove(self, name: str) -> None:
        self._images.pop(name, None)
        entry = self._gpu.pop(name, None)
        if entry is not None:
            entry[0].destroy()

    def names(self) -> list[str]:
        return list(self._images)

    def _bind_group(self, name: str, rgba: np.ndarray):
        data = rgba.tobytes()
        entry = self._gpu.get(name)
        if entry is not None and entry[2] == data:
            return entry[1]
        h, w = rgba.shape[:2]
        if entry is not None:
            entry[0].destroy()
        texture = self.device.create_texture(
            label=f"overlay {name} {w}x{h}",
            size=(w, h, 1),
            format=wgpu.TextureFormat.rgba8unorm_srgb,
            usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
        )
        self.device.queue.write_texture(
            {"texture": texture, "mip_level": 0, "origin": (0, 0, 0)},
            rgba,
            {"offset": 0, "bytes_per_row": w * 4, "rows_per_image": h},
            (w, h, 1),
        )
        group = self.device.create_bind_group(
            label=f"overlay {name} bind group",
            layout=self.layout,
            entries=[{"binding": 0, "resource": texture.create_view()}],
        )
        self._gpu[name] = (texture, group, data)
        return group

    # --- the pass -------------------------------------------------------------------------------------

    def draw(self, target: Target) -> None:
        """Blend every image over ``target`` (its colour is loaded, not cleared)."""
        if not self._images:
            return
        tw, th = target.size
        quads, groups = [], []
        for name, (rgba, (x, y)) in self._images.items():
            h, w = rgba.shape[:2]
            x0, x1 = 2.0 * x / tw - 1.0, 2.0 * (x + w) / tw - 1.0
            y0, y1 = 1.0 - 2.0 * y / th, 1.0 - 2.0 * (y + h) / th
            corners = [(x0, y0), (x1, y0), (x0, y1), (x1, y0), (x1, y1), (x0, y1)]
            quads.append([(cx, cy, x, y) for cx, cy in corners])
            groups.append(self._bind_group(name, rgba))
        self.device.queue.write_buffer(self.vertices, 0, np.asarray(quads, dtype=np.float32).tobytes())
        encoder = self.device.create_command_encoder(label="overlay encoder")
        rp = encoder.begin_render_pass(
            label="overlay pass",
            color_attachments=[
                {
                    "view": target.color_view,
                    "resolve_target": target.resolve_view,
                    "load_op": wgpu.LoadOp.load,
                    "store_op": wgpu.StoreOp.store,
                }
            ],
        )
        rp.set_pipeline(self.pipeline)
        rp.set_vertex_buffer(0, self.vertices)
        for i, group in enumerate(groups):
            rp.set_bind_group(0, group)
            rp.draw(6, 1, 6 * i, 0)
        rp.end()
        self.device.queue.submit([encoder.finish()])

    def destroy(self) -> None:
        for name in list(self._gpu):
            self.remove(name)
        self.vertices.destroy()
