"""Frustum culling of instanced draws in a compute pass (wgsl/cull.wgsl): before the frame's render pass,
one workgroup per instanced draw tests each member's bounding sphere against the frustum, compacts the
visible members in order into the draw's member list and writes their count into its indirect
arguments; where the draw reads instance attributes, a second dispatch (wgsl/gather.wgsl) writes the kept
members' packed attributes in that order into the draw's vertex buffer 1. The draw is then
``draw_indexed_indirect``, so the CPU neither tests nor lists the members.

The test is frame.py's ``_visible`` (the planes of ``frustum_planes``, the sphere of the node's memo), in
float32 on the eye-relative centre instead of float64: a sphere within float32 rounding of touching a
plane may be kept by one and dropped by the other; its mesh lies inside the sphere, so it covers no
pixel either way.

Multi-draw: consecutive instanced draws differ in pipeline, mesh or texture (that is what makes them
separate batches), so there is never a run of indirect draws one ``multi_draw_indexed_indirect`` could
issue; each batch is one ``draw_indexed_indirect`` (the browser's WebGPU has no multi-draw either).
"""

import numpy as np
import wgpu

from renderer.shading import uniforms
from renderer.wgsl import load_wgsl

WORKGROUP = 64  # wgsl/gather.wgsl's @workgroup_size (cull.wgsl's too: one workgroup a draw there)


class Culling:
    """The cull pipeline, its layouts, and one frustum block + bind group per frame slot."""

    def __init__(self, device):
        self.device = device
        compute = wgpu.ShaderStage.COMPUTE
        uniform = {"type": wgpu.BufferBindingType.uniform}
        self.frame_layout = device.create_bind_group_layout(
            label="cull: camera+frustum",
            entries=[{"binding": b, "visibility": compute, "buffer": uniform} for b in (0, 1)],
        )
        # Binding 3: the drawn members' instance attributes, written by the gather (where a draw has them).
        kinds = ("read_only_storage", "storage", "storage", "storage")
        self.group_layout = device.create_bind_group_layout(
            label="cull: instances+members+args+drawn",
            entries=[
                {"binding": b, "visibility": compute, "buffer": {"type": getattr(wgpu.BufferBindingType, k)}}
                for b, k in enumerate(kinds)
            ],
        )
        layout = device.create_pipeline_layout(
            label="cull pipeline layout", bind_group_layouts=[self.frame_layout, self.group_layout]
        )
        self.pipeline, self.gather = (
            device.create_compute_pipeline(
                label=name,
                layout=layout,
                compute={
                    "module": device.create_shader_module(label=f"{name}.wgsl", code=load_wgsl(name)),
                    "entry_point": name,
                },
            )
            for name in ("cull", "gather")
        )
        self._frames: dict[int, tuple[object, object]] = {}  # id(slot) → (u_frustum, bind group)

    def frame_group(self, slot, planes: np.ndarray, write) -> object:
        """The slot's cull bind group, its frustum block written (through ``write``, which skips bytes
        the buffer already holds) from this frame's planes."""
        if id(slot) not in self._frames:
            usage = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST
            frustum = self.device.create_buffer(label="u_frustum", size=uniforms.FRUSTUM.size, usage=usage)
            group = self.device.create_bind_group(
                label="cull frame bind group",
                layout=self.frame_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": slot.camera_buffer}},
                    {"binding": 1, "resource": {"buffer": frustum}},
                ],
            )
            self._frames[id(slot)] = (frustum, group)
        frustum, group = self._frames[id(slot)]
        block = uniforms.FRUSTUM.zeros()
        block["planes"] = planes
        write(frustum, block)
        return group

    def group(self, label: str, blocks, members, args, drawn) -> object:
        """The bind group one instanced draw's cull and gather dispatches read and write (``drawn``: the
        draw's instance attributes; a buffer of one attribute block where it reads none: bound, unused)."""
        return self.device.create_bind_group(
            label=f"{label} cull bind group",
            layout=self.group_layout,
            entries=[
                {"binding": 0, "resource": {"buffer": blocks}},
                {"binding": 1, "resource": {"buffer": members}},
                {"binding": 2, "resource": {"buffer": args}},
                {"binding": 3, "resource": {"buffer": drawn}},
            ],
        )

    def encode(self, encoder, frame_group, groups: list) -> None:
        """One compute pass: per instanced draw (``groups``: gpu/instances.Group) a workgroup of the cull
        (wgsl/cull.wgsl's WORKGROUP invocations), then, where the draw reads instance attributes, the
        gather (an invocation per member; a dispatch sees the writes of the ones before it)."""
        cp = encoder.begin_compute_pass(label="cull pass")
        cp.set_bind_group(0, frame_group)
        for group in groups:
            cp.set_bind_group(1, group.cull_group)
            cp.set_pipeline(self.pipeline)
            cp.dispatch_workgroups(1)
            if group.attributes is not None:
                cp.set_pipeline(self.gather)
                cp.dispatch_workgroups((len(group.nodes) + WORKGROUP - 1) // WORKGROUP)
        cp.end()
