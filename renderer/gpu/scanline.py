"""The scanline rasterizer: the course's edge walk and spans (wgsl/scanline.wgsl) run as compute passes,
then presented into the same ``Target`` the hardware path draws into, so every output (PNG, float,
depth, normal, id) and every caller (render, batch, the demo's window) works unchanged.

A frame: clear the depth-bits and owner buffers; the visible nodes grouped into batches by pipeline
(model and override constants: renderer/gpu/scanline_batches.py); per batch one vertex pass (the model's
vertex stage) over all its nodes' vertices; then the depth pass, the owner pass and the colour pass (one
shader, the pass a uniform), each one dispatch per batch; then one render pass that copies the covered
pixels into the target. A frame whose nodes share a pipeline is 4 dispatches, whatever its node count.
Node culling and override constants are the hardware path's (``Renderer``'s own methods); the triangle
key is the triangle's place in the frame's draw order, which settles depth ties the way the hardware's
strict depth test does (the first drawn wins), so batching changes no pixel.

What it cannot do, each refused in one line: MSAA, textured or vertex-coloured meshes, the conventional
(non-reversed) depth mapping, pipeline statistics, the wireframe overlay, perspective-correct
interpolation (the slide interpolates in screen space).
"""

from dataclasses import dataclass

import wgpu

from renderer.errors import ShadeError
from renderer.gpu.pipelines import DEPTH_FORMAT, OUTPUT_FORMATS, is_display_format
from renderer.gpu.scanline_batches import MAX_NODES, SHADED_BYTES, Batch, Batches, Member
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.rasterizer import ScanlineMode
from renderer.shading import uniforms
from renderer.shading.variants import MODELS
from renderer.wgsl import load_wgsl

MODEL_CONSTANT = {ShadingModel.FLAT: 0, ShadingModel.GOURAUD: 1, ShadingModel.PHONG: 2}
__all__ = ["MODEL_CONSTANT", "SHADED_BYTES", "TRACE_HEADER", "Scanline", "source"]
TRACE_HEADER = 16  # scanline.wgsl's TRACE_HEADER: vec4f slots of a trace before its rows
WORKGROUP = 64
MAX_GROUPS_X = 65535  # WebGPU's per-dimension dispatch limit; larger counts go 2-D
CULL_MODE = {("none", "ccw"): 0, ("none", "cw"): 0, ("back", "ccw"): 1, ("back", "cw"): 2}


@dataclass
class _Draw:
    raster: object  # the batch's compute pipeline (its model, mode and constants)
    vertex: object  # the vertex pass of the same constants
    batch: Batch  # its nodes' buffers and groups 1 and 2


def _dispatch(cp, count: int) -> None:
    groups = max(1, -(-count // WORKGROUP))
    cp.dispatch_workgroups(min(groups, MAX_GROUPS_X), -(-groups // MAX_GROUPS_X))


class Scanline:
    """The scanline rasterizer of one ``Renderer`` (its device, uniform buffers and node state)."""

    def __init__(self, renderer):
        self.renderer = renderer
        self.device = device = renderer.device
        compute = wgpu.ShaderStage.COMPUTE
        both = compute | wgpu.ShaderStage.FRAGMENT
        uniform = {"type": wgpu.BufferBindingType.uniform}
        storage = {"type": wgpu.BufferBindingType.storage}
        read_only = {"type": wgpu.BufferBindingType.read_only_storage}

        def layout(label, entries, visibility=compute):
            return device.create_bind_group_layout(
                label=label,
                entries=[
                    {"binding": b, "visibility": visibility, "buffer": t} for b, t in enumerate(entries)
                ],
            )

        self.frame_layout = layout("scanline frame: camera+lights", [uniform, uniform])
        self.node_layout = layout("scanline batch: instances+nodes", [read_only, uniform])
        self.mesh_layout = layout(
            "scanline mesh: raster+vertices&indices+shaded", [uniform, read_only, storage]
        )
        self.buffers_layout = layout(
            "scanline buffers: view+depth+owner+colour+extra+trace", [uniform] + [storage] * 5, both
        )
        empty = device.create_bind_group_layout(label="scanline empty group", entries=[])
        self.compute_layout = device.create_pipeline_layout(
            label="scanline compute layout",
            bind_group_layouts=[self.frame_layout, self.node_layout, self.mesh_layout, self.buffers_layout],
        )
        self.present_layout = device.create_pipeline_layout(
            label="scanline present layout", bind_group_layouts=[empty, empty, empty, self.buffers_layout]
        )
        self.module = device.create_shader_module(label="scanline.wgsl", code=source())
        self._frame_groups: dict[int, object] = {}
        self._pipelines: dict = {}
        self.batches = Batches(device, self.node_layout, self.mesh_layout)
        self._buffers: dict = {}  # (viewport size, outputs) → frame buffers and their groups
        self.created = 0  # compute and present pipelines built
        # The last frame's drawn nodes: (key of the first triangle, triangle count, node, model).
        self.drawn: list[tuple[int, int, object, ShadingModel]] = []
        self.dispatches = 0  # compute dispatches of the last frame

    # --- cached GPU objects ------------------------------------------------------------------------

    def _pipeline(self, key: tuple, make):
        if key not in self._pipelines:
            self._pipelines[key] = make()
            self.created += 1
        return self._pipelines[key]

    def _compute(self, entry: str, constants: dict, label: str):
        key = ("compute", entry, tuple(sorted(constants.items())))
        return self._pipeline(
            key,
            lambda: self.device.create_compute_pipeline(
                label=f"scanline {entry}/{label}",
                layout=self.compute_layout,
                compute={"module": self.module, "entry_point": entry, "constants": constants},
            ),
        )

    def _present(self, color_format: str, outputs: bool):
        def make():
            targets = [{"format": color_format}] + (
                [{"format": f} for f in OUTPUT_FORMATS] if outputs else []
            )
            constants = {"FINITE_ALPHA": 1.0} if is_display_format(color_format) else {}
            return self.device.create_render_pipeline(
                label=f"scanline present/{color_format}" + ("/outputs" if outputs else ""),
                layout=self.present_layout,
                vertex={"module": self.module, "entry_point": "vs_present", "buffers": []},
                primitive={"topology": wgpu.PrimitiveTopology.triangle_list},
                depth_stencil={
                    "format": DEPTH_FORMAT,
                    "depth_write_enabled": True,
                    # Against what the target holds, as a hardware draw is (clear=False keeps depth):
                    # reversed Z, strictly nearer wins.
                    "depth_compare": wgpu.CompareFunction.greater,
                },
                fragment={
                    "module": self.module,
                    "entry_point": "fs_present_outputs" if outputs else "fs_present",
                    "targets": targets,
                    "constants": constants,
                },
            )

        return self._pipeline(("present", color_format, outputs), make)

    def _frame_group(self, slot):
        """Group 0 over the slot's u_camera and u_lights (the hardware path's own buffers)."""
        if id(slot) not in self._frame_groups:
            self._frame_groups[id(slot)] = self.device.create_bind_group(
                label="scanline frame group",
                layout=self.frame_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": slot.camera_buffer}},
                    {"binding": 1, "resource": {"buffer": slot.lights_buffer}},
                ],
            )
        return self._frame_groups[id(slot)]

    def _frame_buffers(self, viewport: tuple[int, int, int, int], outputs: bool):
        """(the buffers to clear, the three passes' groups 3) for this viewport: depth bits, owner,
        colour and, with outputs, normal + view depth per pixel."""
        key = (viewport, outputs)
        if key not in self._buffers:
            for old in list(self._buffers)[: max(0, len(self._buffers) - 2)]:  # keep the last three
                for buffer in self._buffers.pop(old)[2]:
                    buffer.destroy()
            self._buffers[key] = self._make_frame_buffers(viewport, outputs)
        entry = self._buffers.pop(key)
        self._buffers[key] = entry  # most recently used last
        return entry[0], entry[1]

    def _make_frame_buffers(self, viewport, outputs: bool, trace_key: int | None = None):
        """((depth, owner), the three passes' groups 3, every buffer made). ``trace_key``: the colour
        pass records that triangle's walk into the trace buffer (the last one made; 16 bytes otherwise)."""
        x, y, w, h = viewport
        pixels = w * h
        storage = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_DST | wgpu.BufferUsage.COPY_SRC
        make = self.device.create_buffer
        depth = make(label=f"scanline depth bits {w}x{h}", size=4 * pixels, usage=storage)
        owner = make(label=f"scanline owner {w}x{h}", size=4 * pixels, usage=storage)
        color = make(label=f"scanline colour {w}x{h}", size=16 * pixels, usage=storage)
        extra = make(
            label=f"scanline normal+depth {w}x{h}", size=16 * (pixels if outputs else 1), usage=storage
        )
        trace_slots = TRACE_HEADER + 4 * h + 2 * pixels if trace_key is not None else 1
        trace = make(label=f"scanline trace {w}x{h}", size=16 * trace_slots, usage=storage)
        groups, views = [], []
        for index in range(3):
            block = uniforms.VIEW.zeros()
            traced = 0 if trace_key is None else trace_key + 1
            block["viewport"], block["pass_index"] = (x, y, w, h), (index, traced, 0, 0)
            view = self.device.create_buffer_with_data(
                label=f"scanline u_view pass {index}", data=block.tobytes(), usage=wgpu.BufferUsage.UNIFORM
            )
            views.append(view)
            groups.append(
                self.device.create_bind_group(
                    label=f"scanline buffers pass {index}",
                    layout=self.buffers_layout,
                    entries=[
                        {"binding": b, "resource": {"buffer": buf}}
                        for b, buf in enumerate((view, depth, owner, color, extra, trace))
                    ],
                )
            )
        return (depth, owner), groups, (depth, owner, color, extra, trace, *views)

    # --- the frame ------------------------------------------------------------------------------------

    def render(self, scene, target, model, interpolation, viewport, clear: bool, stats, slot, trace_key=None):
        """Draw ``scene`` into ``target`` (``viewport`` x, y, w, h) with the scanline walk; ``stats`` is
        the frame's FrameStats, filled as the hardware path fills it.

        ``trace_key``: also record that triangle's walk (its key: its place in the frame's draw order)
        and return (the trace, the owner of each pixel) as uint32 arrays: the stepping view's values."""
        self._refuse(scene, target, interpolation)
        outputs = bool(target.output_views)
        traced = trace_key is not None
        draws = self._collect(scene, model, (viewport[2], viewport[3]), outputs, stats, slot, traced)
        if traced:
            made = self._make_frame_buffers(tuple(viewport), outputs, trace_key)
            (depth, owner), groups = made[:2]
        else:
            (depth, owner), groups = self._frame_buffers(tuple(viewport), outputs)
        encoder = self.device.create_command_encoder(label="scanline frame encoder")
        encoder.clear_buffer(depth)
        encoder.clear_buffer(owner)
        cp = encoder.begin_compute_pass(label="scanline passes")
        cp.set_bind_group(0, self._frame_group(slot))
        cp.set_bind_group(3, groups[0])
        for draw in draws:  # one dispatch per batch: every node of the same pipeline
            cp.set_pipeline(draw.vertex)
            cp.set_bind_group(1, draw.batch.node_group)
            cp.set_bind_group(2, draw.batch.mesh_group)
            _dispatch(cp, draw.batch.vertex_count)
        for pass_group in groups:  # depth, owner, colour: every batch's triangles in each
            cp.set_bind_group(3, pass_group)
            for draw in draws:
                cp.set_pipeline(draw.raster)
                cp.set_bind_group(1, draw.batch.node_group)
                cp.set_bind_group(2, draw.batch.mesh_group)
                _dispatch(cp, draw.batch.triangle_count)
        cp.end()
        self.dispatches = len(draws) * (1 + len(groups))  # a vertex pass and three walks per batch
        from renderer.gpu.frame_pass import begin_frame_pass

        rp = begin_frame_pass(encoder, target, scene.background, clear, True, viewport)
        rp.set_pipeline(self._present(target.color_format, outputs))
        rp.set_bind_group(3, groups[2])
        rp.draw(3)
        rp.end()
        if target.after_pass is not None:
            target.after_pass(encoder)
        self.device.queue.submit([encoder.finish()])
        if traced:
            return self._read_trace(made[2])
        return None

    def trace(self, scene, target, model, key: int, stats) -> tuple:
        """One frame into ``target`` (all of it, cleared) recording triangle ``key``'s walk: (the trace,
        the owner of each pixel) as uint32 arrays (renderer/gpu/scanline_trace.py reads them)."""
        slot = self.renderer._frame_slot(0)
        return self.render(scene, target, model, None, (0, 0, *target.size), True, stats, slot, key)

    def _read_trace(self, buffers) -> tuple:
        """(the trace as uint32 words, the owner buffer as uint32) of a traced frame; its buffers go."""
        import numpy as np

        from renderer.io.writer import holding_signals

        owner, trace = buffers[1], buffers[4]
        with holding_signals():  # read_buffer maps in a callback wgpu-native calls (readback.py)
            words = np.frombuffer(self.device.queue.read_buffer(trace), np.uint32).copy()
            owners = np.frombuffer(self.device.queue.read_buffer(owner), np.uint32).copy()
        for buffer in buffers:
            buffer.destroy()
        return words, owners

    def _refuse(self, scene, target, interpolation) -> None:
        r = self.renderer
        if target.sample_count != 1:
            raise ShadeError("the scanline rasterizer samples pixel centres only: use --msaa 1")
        if not r.reversed_z:
            raise ShadeError("the scanline rasterizer keeps reversed Z only")
        if interpolation is not None and Interpolation(interpolation) is Interpolation.PERSPECTIVE:
            raise ShadeError(
                "the scanline rasterizer interpolates in screen space, as the course's slide: "
                "perspective-correct interpolation needs --rasterizer hardware"
            )
        for node, _ in scene.drawables():
            if r.texture_of(node) is not None:
                raise ShadeError(
                    f"node {node.name[:80]!r}: the scanline rasterizer draws untextured meshes only "
                    "(this one has a texture or vertex colours); use --rasterizer hardware"
                )

    def _collect(
        self, scene, model, size: tuple[int, int], outputs: bool, stats, slot, trace=False
    ) -> list[_Draw]:
        """What the hardware path's _collect decides (culled nodes, override constants), as batches: the
        visible nodes grouped by pipeline, each batch one dispatch per pass."""
        r = self.renderer
        updates = scene.world_matrix_updates
        frame = r._frame_state(scene, size, stats, slot)
        mode = ScanlineMode(scene.scanline_mode)
        incremental = 1.0 if mode is ScanlineMode.INCREMENTAL else 0.0
        groups: dict[tuple, tuple[object, object, list[Member]]] = {}
        key = 0
        self.drawn = []
        for index, (node, world) in enumerate(scene.drawables()):
            memo = r._node_memo_for(node, world, index)
            if r.cull and not r._visible(memo, frame.origin, frame.planes):
                stats.culled += 1
                continue
            node_model = ShadingModel(model or node.model or scene.model)
            layout = MODELS[node_model].attributes  # the untextured layout of the model's vertex stage
            cull = CULL_MODE[memo.culling if r.cull and node.mesh.closed else ("none", "ccw")]
            constants = {**frame.constants, **memo.constants} if r.skip_terms else {}
            constants.update(MODELS[node_model].constants)
            constants.update(MODEL=MODEL_CONSTANT[node_model], STRIDE=9 if layout.flat else 6)
            raster_constants = {**constants, "INCREMENTAL": incremental, "OUTPUTS": float(outputs)}
            if trace:
                raster_constants["TRACE"] = 1.0
            pipeline_key = tuple(sorted(raster_constants.items()))
            if pipeline_key not in groups:
                label = f"{node_model.value}/{mode.value}"
                vertex = self._compute("cs_vertex", constants, label)
                groups[pipeline_key] = (vertex, self._compute("cs_raster", raster_constants, label), [])
            triangles = node.mesh.triangle_count
            groups[pipeline_key][2].append(Member(node, world, index, layout, key, cull, triangles))
            self.drawn.append((key, triangles, node, node_model))
            key += triangles
            stats.draws += 1
            stats.triangles += triangles
        stats.world_matrices = scene.world_matrix_updates - updates
        return [
            _Draw(raster, vertex, self.batches.batch(members[i : i + MAX_NODES], r.camera_relative))
            for vertex, raster, members in groups.values()
            for i in range(0, len(members), MAX_NODES)
        ]


def source() -> str:
    """scanline.wgsl with every include resolved, group 1 its own (no per-node uniform blocks)."""
    return load_wgsl("scanline", skip=("node_bindings",))
