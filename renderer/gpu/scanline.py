"""The scanline rasterizer: the course's edge walk and spans (wgsl/scanline.wgsl) run as compute passes,
then presented into the same ``Target`` the hardware path draws into, so every output (PNG, float,
depth, normal, id) and every caller (render, batch, the demo's window) works unchanged.

A frame: clear the depth-bits and owner buffers; per node a vertex pass (the model's vertex stage);
then over all nodes, in draw order, the depth pass, the owner pass and the colour pass (one shader, the
pass a uniform); then one render pass that copies the covered pixels into the target. Node culling,
uniform blocks and override constants are the hardware path's (``Renderer``'s own methods); the
triangle key is the triangle's place in the frame's draw order, which settles depth ties the way the
hardware's strict depth test does (the first drawn wins).

What it cannot do, each refused in one line: MSAA, textured or vertex-coloured meshes, the conventional
(non-reversed) depth mapping, pipeline statistics, the wireframe overlay, perspective-correct
interpolation (the slide interpolates in screen space).
"""

import weakref
from dataclasses import dataclass

import wgpu

from renderer.errors import ShadeError
from renderer.gpu.mesh_buffers import vertex_arrays
from renderer.gpu.pipelines import DEPTH_FORMAT, OUTPUT_FORMATS, is_display_format
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.rasterizer import ScanlineMode
from renderer.shading import uniforms
from renderer.shading.variants import MODELS, VertexLayout
from renderer.wgsl import load_wgsl

MODEL_CONSTANT = {ShadingModel.FLAT: 0, ShadingModel.GOURAUD: 1, ShadingModel.PHONG: 2}
SHADED_BYTES = 64  # struct Shaded: four vec4f per vertex
TRACE_HEADER = 16  # scanline.wgsl's TRACE_HEADER: vec4f slots of a trace before its rows
WORKGROUP = 64
MAX_GROUPS_X = 65535  # WebGPU's per-dimension dispatch limit; larger counts go 2-D
CULL_MODE = {("none", "ccw"): 0, ("none", "cw"): 0, ("back", "ccw"): 1, ("back", "cw"): 2}


@dataclass
class _Mesh:
    """A mesh's storage copies: its vertices in the model's layout (the same float32 values the hardware
    path uploads) and indices. The vertex pass's output is per node (nodes may share a mesh)."""

    vertices: object
    indices: object
    vertex_count: int
    triangle_count: int


@dataclass
class _Draw:
    raster: object  # the node's compute pipeline (its model, mode and constants)
    vertex: object  # the vertex pass of the same constants
    node_group: object  # group 1: u_model, u_material
    mesh_group: object  # group 2: u_raster and the mesh's buffers
    vertex_count: int
    triangle_count: int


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
        self.node_layout = layout("scanline node: model+material", [uniform, uniform])
        self.mesh_layout = layout(
            "scanline mesh: raster+vertices+indices+shaded", [uniform, read_only, read_only, storage]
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
        self.module = device.create_shader_module(label="scanline.wgsl", code=load_wgsl("scanline"))
        self._frame_groups: dict[int, object] = {}
        self._pipelines: dict = {}
        self._meshes: dict[tuple[int, VertexLayout], _Mesh] = {}
        self._node_groups: dict[tuple[int, int], object] = {}
        # (id(node), mesh key) → ((u_raster, shaded vertices), group 2, the u_raster bytes written)
        self._raster_blocks: dict[tuple, tuple[tuple, object, bytes]] = {}
        self._buffers: dict = {}  # (viewport size, outputs) → frame buffers and their groups
        self.created = 0  # compute and present pipelines built
        # The last frame's drawn nodes: (key of the first triangle, triangle count, node, model).
        self.drawn: list[tuple[int, int, object, ShadingModel]] = []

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

    def _mesh(self, node, layout: VertexLayout) -> _Mesh:
        key = (id(node.mesh), layout)
        if key not in self._meshes:
            vertices, indices = vertex_arrays(node.mesh, layout)
            usage = wgpu.BufferUsage.STORAGE
            label = f"{node.name} scanline"
            self._meshes[key] = _Mesh(
                self.device.create_buffer_with_data(label=f"{label} vertices", data=vertices, usage=usage),
                self.device.create_buffer_with_data(label=f"{label} indices", data=indices, usage=usage),
                len(vertices),
                len(indices),
            )
            weakref.finalize(node.mesh, self._release_mesh, key).atexit = False
        return self._meshes[key]

    def _release_mesh(self, key) -> None:
        gpu = self._meshes.pop(key, None)
        if gpu is not None:
            for buffer in (gpu.vertices, gpu.indices):
                buffer.destroy()
        for k in [k for k in self._raster_blocks if k[1] == key]:
            self._release_node(k)

    def _release_node(self, key) -> None:
        entry = self._raster_blocks.pop(key, None)
        if entry is not None:
            for buffer in entry[0]:
                buffer.destroy()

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

    def _node_group(self, node):
        model_buffer, material_buffer, _ = self.renderer._node_resources(node)
        key = (id(model_buffer), id(material_buffer))
        if key not in self._node_groups:
            self._node_groups[key] = self.device.create_bind_group(
                label=f"{node.name} scanline node group",
                layout=self.node_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": model_buffer}},
                    {"binding": 1, "resource": {"buffer": material_buffer}},
                ],
            )
        return self._node_groups[key]

    def _mesh_group(self, node, mesh_key, gpu: _Mesh, counts: tuple[int, int, int]):
        """Group 2 of a node: its u_raster block (first key, triangle count, cull mode), rewritten only
        when the values change, its mesh's buffers and its own vertex-pass output."""
        key = (id(node), mesh_key)
        block = uniforms.RASTER.zeros()
        block["counts"] = (*counts, 0)
        data = block.tobytes()
        if key not in self._raster_blocks:
            raster = self.device.create_buffer(
                label=f"{node.name} u_raster",
                size=uniforms.RASTER.size,
                usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST,
            )
            shaded = self.device.create_buffer(
                label=f"{node.name} scanline shaded vertices",
                size=SHADED_BYTES * gpu.vertex_count,
                usage=wgpu.BufferUsage.STORAGE,
            )
            group = self.device.create_bind_group(
                label=f"{node.name} scanline mesh group",
                layout=self.mesh_layout,
                entries=[
                    {"binding": b, "resource": {"buffer": buffer}}
                    for b, buffer in enumerate((raster, gpu.vertices, gpu.indices, shaded))
                ],
            )
            self._raster_blocks[key] = ((raster, shaded), group, b"")
            weakref.finalize(node, self._release_node, key).atexit = False
        buffers, group, written = self._raster_blocks[key]
        if written != data:
            self.device.queue.write_buffer(buffers[0], 0, data)
            self._raster_blocks[key] = (buffers, group, data)
        return group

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
        colour = make(label=f"scanline colour {w}x{h}", size=16 * pixels, usage=storage)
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
                        for b, buf in enumerate((view, depth, owner, colour, extra, trace))
                    ],
                )
            )
        return (depth, owner), groups, (depth, owner, colour, extra, trace, *views)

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
        for draw in draws:
            cp.set_pipeline(draw.vertex)
            cp.set_bind_group(1, draw.node_group)
            cp.set_bind_group(2, draw.mesh_group)
            _dispatch(cp, draw.vertex_count)
        for pass_group in groups:  # depth, owner, colour: every node's triangles in each
            cp.set_bind_group(3, pass_group)
            for draw in draws:
                cp.set_pipeline(draw.raster)
                cp.set_bind_group(1, draw.node_group)
                cp.set_bind_group(2, draw.mesh_group)
                _dispatch(cp, draw.triangle_count)
        cp.end()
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
        """What the hardware path's _collect decides (culled nodes, uniform blocks, constants), as
        compute dispatches."""
        r = self.renderer
        updates = scene.world_matrix_updates
        frame = r._frame_state(scene, size, stats, slot)
        mode = ScanlineMode(scene.scanline_mode)
        incremental = 1.0 if mode is ScanlineMode.INCREMENTAL else 0.0
        draws, key = [], 0
        self.drawn = []
        for index, (node, world) in enumerate(scene.drawables()):
            memo = r._node_memo_for(node, world, index)
            if r.cull and not r._visible(memo, frame.origin, frame.planes):
                stats.culled += 1
                continue
            if not memo.written:
                r._write_node(node, world, index, stats)
                memo.written = True
            node_model = ShadingModel(model or node.model or scene.model)
            layout = MODELS[node_model].attributes  # the untextured layout of the model's vertex stage
            gpu = self._mesh(node, layout)
            cull = CULL_MODE[memo.culling if r.cull and node.mesh.closed else ("none", "ccw")]
            constants = {**frame.constants, **memo.constants} if r.skip_terms else {}
            constants.update(MODELS[node_model].constants)
            constants.update(MODEL=MODEL_CONSTANT[node_model], STRIDE=9 if layout.flat else 6)
            label = f"{node_model.value}/{mode.value}"
            vertex = self._compute("cs_vertex", constants, label)
            raster_constants = {**constants, "INCREMENTAL": incremental, "OUTPUTS": float(outputs)}
            if trace:
                raster_constants["TRACE"] = 1.0
            raster = self._compute("cs_raster", raster_constants, label)
            group = self._mesh_group(node, (id(node.mesh), layout), gpu, (key, gpu.triangle_count, cull))
            node_group = self._node_group(node)
            draws.append(_Draw(raster, vertex, node_group, group, gpu.vertex_count, gpu.triangle_count))
            self.drawn.append((key, gpu.triangle_count, node, node_model))
            key += gpu.triangle_count
            stats.draws += 1
            stats.triangles += node.mesh.triangle_count
        stats.world_matrices = scene.world_matrix_updates - updates
        return draws
