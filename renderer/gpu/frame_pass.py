"""The frame's render pass, shared by the hardware path (gpu/frame.py) and the scanline path's present pass
(gpu/scanline.py): one module below both, so neither imports the other for it."""

import wgpu

from renderer.gpu.pipelines import is_display_format
from renderer.io import outputs


def begin_frame_pass(encoder, target, background, clear: bool, reversed_z: bool, viewport):
    """The frame's render pass on ``target``: colour, depth and the extra outputs cleared to what an
    uncovered pixel holds (or loaded, ``clear=False``), drawing into ``viewport`` (x, y, w, h). The
    hardware path and the scanline path's present pass share it, so both leave the same clear values."""
    bg = background
    load = wgpu.LoadOp.clear if clear else wgpu.LoadOp.load
    color = {
        "view": target.color_view,
        "resolve_target": target.resolve_view,
        # Float: alpha 0, no coverage. 8-bit: alpha 1, finite (a non-finite fragment writes 0).
        "clear_value": (bg[0], bg[1], bg[2], 1.0 if is_display_format(target.color_format) else 0.0),
        "load_op": load,
        "store_op": wgpu.StoreOp.store,
    }
    depth = {
        "view": target.depth_view,
        "depth_clear_value": 0.0 if reversed_z else 1.0,  # the far plane
        "depth_load_op": load,
        "depth_store_op": wgpu.StoreOp.store,
    }
    attachments = [color]
    for view, kind in zip(target.output_views, outputs.EXTRA[: len(target.output_views)], strict=True):
        # Uncovered pixels keep the kind's clear value (an id −1, the others 0).
        attachments.append({"view": view, "clear_value": kind.clear, "load_op": load, "store_op": "store"})
    rp = encoder.begin_render_pass(
        label="frame pass", color_attachments=attachments, depth_stencil_attachment=depth
    )
    vx, vy, vw, vh = viewport
    if tuple(viewport) != (0, 0, *target.size):  # the whole target is a pass's default
        rp.set_viewport(vx, vy, vw, vh, 0.0, 1.0)
        rp.set_scissor_rect(vx, vy, vw, vh)
    return rp
