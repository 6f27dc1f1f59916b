"""Render bundles: a frame's draw calls recorded once into a GPURenderBundle and replayed with one
``execute_bundles`` while the draw list is the same, so a static frame costs the render pass a single
call instead of five wgpu-py calls per draw. The list is "the same" when every draw binds the same
pipeline, bind groups and buffers with the same counts — a signature of object identities, O(draw
calls): with instanced draws, a few per frame whatever the number of nodes. A draw whose instance count
the cull pass writes is replayed as it is: the count lives in its indirect arguments, not in the bundle.
The last few bundles are kept (a window drawing three panels through one slot replays three), keyed
by the frame slot, the target kind (formats, samples) and the signature.
"""

from collections import OrderedDict

import wgpu

from renderer.gpu.pipelines import DEPTH_FORMAT, OUTPUT_FORMATS


def signature(frame_group, draws) -> tuple:
    """What a recorded bundle depends on: the objects each draw binds, and its counts."""
    return id(frame_group), tuple(_draw_signature(d) for d in draws)


def _draw_signature(d) -> tuple:
    objects = (d.pipeline, d.group, d.vertex_buffer, d.index_buffer, d.texture_group, d.indirect)
    objects += (d.instance_buffer,)
    return (*map(id, objects), d.count, d.instances)


def record_draws(encoder, draws) -> None:
    """The draw calls on a render pass or a render bundle encoder (both take the same calls)."""
    for draw in draws:
        encoder.set_pipeline(draw.pipeline)
        encoder.set_bind_group(1, draw.group)
        if draw.texture_group is not None:
            encoder.set_bind_group(2, draw.texture_group)
        encoder.set_vertex_buffer(0, draw.vertex_buffer)
        if draw.instance_buffer is not None:
            encoder.set_vertex_buffer(1, draw.instance_buffer)
        encoder.set_index_buffer(draw.index_buffer, wgpu.IndexFormat.uint32)
        if draw.indirect is not None:
            encoder.draw_indexed_indirect(draw.indirect, 0)
        else:
            encoder.draw_indexed(draw.count, draw.instances)


KEPT = 8  # bundles kept beyond one per frame slot (``keep_for``), most recently used last


class Bundles:
    """The recently replayed bundles, by (slot, target kind, signature)."""

    def __init__(self, device):
        self.device = device
        # key → (bundle, draws): the draws are held so the objects their ids name stay alive, and a new
        # object cannot take an id a kept signature holds.
        self._held: OrderedDict[tuple, tuple[object, list]] = OrderedDict()
        self.recorded = 0  # bundles recorded so far (tests count re-recordings)
        self.kept = KEPT

    def keep_for(self, slots: int) -> None:
        """Keep a bundle per frame slot and KEPT more: a multi-view batch draws 16 slots in turn
        (gpu/views.py), and with 8 kept each view's bundle was evicted before its slot came round again, so
        every view recorded its draws anew."""
        self.kept = max(self.kept, slots + KEPT)

    def bundle(self, slot_key, target, frame_group, draws):
        """The bundle of ``draws`` for this slot and target, recorded now only if they changed."""
        formats = [target.color_format, *OUTPUT_FORMATS[: len(target.output_views)]]
        key = (slot_key, tuple(formats), target.sample_count, signature(frame_group, draws))
        if key in self._held:
            self._held.move_to_end(key)
            return self._held[key][0]
        encoder = self.device.create_render_bundle_encoder(
            label=f"frame bundle {len(draws)} draws",
            color_formats=formats,
            depth_stencil_format=DEPTH_FORMAT,
            sample_count=target.sample_count,
        )
        encoder.set_bind_group(0, frame_group)
        record_draws(encoder, draws)
        bundle = encoder.finish(label=f"frame bundle {len(draws)} draws")
        self._held[key] = (bundle, list(draws))
        while len(self._held) > self.kept:
            self._held.popitem(last=False)
        self.recorded += 1
        return bundle
