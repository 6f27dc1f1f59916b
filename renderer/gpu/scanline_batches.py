"""The scanline rasterizer's batches: the nodes of a frame drawn with the same pipeline, so that each pass
(the vertex pass and the three walks) is ONE dispatch for all of them (on lavapipe each dispatch ends
with a join of its thread pool: the number of dispatches bounded a frame).

A batch's buffers: its members' vertices end to end (the same float32 arrays the hardware path uploads)
and their indices rebased onto them, in one buffer (eight storage buffers per shader stage in all), one
vertex-pass output per member vertex, the members' Instance blocks (a node's Model and Material, packed
by ``uniforms.pack_instance`` as the instanced draws' are: the shader reads the same bytes as from the
per-node uniform blocks), a table of where each member's vertices and triangles start, its first
triangle's key and its cull mode (wgsl/scanline.wgsl: ``nodes``) and the u_raster totals. The mesh
buffer is made once per membership; the blocks and the table are rewritten when their bytes change.
"""

from dataclasses import dataclass

import numpy as np
import wgpu

from renderer.gpu.mesh_buffers import vertex_arrays
from renderer.gpu.watched import Watched
from renderer.shading import uniforms

SHADED_BYTES = 64  # struct Shaded: four vec4f per vertex
MAX_NODES = 4095  # scanline.wgsl's `nodes` block holds 4,096 entries: the members and the totals
TABLE_BYTES = 16 * (MAX_NODES + 1)
NO_SPHERE = ((0.0, 0.0, 0.0), 0.0)
KEEP = 8  # batches kept (a view and its stepping trace, side-by-side panels), least recently used dropped


@dataclass
class Member:
    """A visible node as this frame draws it."""

    node: object
    world: np.ndarray
    index: int  # its id output
    layout: object  # its model's untextured VertexLayout
    key: int  # its first triangle's place in the frame's draw order
    cull: int  # 0 none, 1 front faces counter-clockwise, 2 clockwise
    triangles: int


@dataclass
class Batch:
    ident: tuple
    buffers: tuple  # every buffer it made, destroyed with it
    instances: object
    table: object
    raster: object
    node_group: object  # group 1: instances + table
    mesh_group: object  # group 2: u_raster, vertices, indices, shaded
    vertex_count: int
    triangle_count: int
    index_word: int  # where the indices start in the mesh buffer
    written: bytes = b""


class Batches:
    """The batches of one Scanline: made on first use, kept while recently used."""

    def __init__(self, device, node_layout, mesh_layout):
        self.device, self.node_layout, self.mesh_layout = device, node_layout, mesh_layout
        self._batches: dict[tuple, Batch] = {}
        self._arrays: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._watched = Watched(self._forget)  # batches and arrays go with their node or mesh

    def batch(self, members: list[Member], camera_relative: bool) -> Batch:
        """The batch of ``members`` (in draw order), its blocks and table up to date."""
        ident = tuple((id(m.node), id(m.node.mesh), m.layout) for m in members)
        batch = self._batches.pop(ident, None) or self._make(ident, members)
        self._batches[ident] = batch  # most recently used last
        for old in list(self._batches)[: max(0, len(self._batches) - KEEP)]:
            self._drop(old)
        self._write(batch, members, camera_relative)
        return batch

    def _vertex_arrays(self, member: Member) -> tuple[np.ndarray, np.ndarray]:
        key = (id(member.node.mesh), member.layout)
        if key not in self._arrays:
            self._arrays[key] = vertex_arrays(member.node.mesh, member.layout)
            self._watched.add(member.node.mesh)
        return self._arrays[key]

    def _make(self, ident: tuple, members: list[Member]) -> Batch:
        """The mesh buffer (vertex floats' bits, then the rebased indices), the vertex-pass output and the
        blocks' buffers of ``members``, and its two bind groups."""
        arrays = [self._vertex_arrays(m) for m in members]
        firsts = np.cumsum([0] + [len(v) for v, _ in arrays])
        vertices = np.concatenate([v.reshape(-1) for v, _ in arrays]).astype(np.float32)
        indices = np.concatenate(
            [(i + np.uint32(f)).reshape(-1) for (_, i), f in zip(arrays, firsts[:-1], strict=True)]
        )
        words = np.concatenate([vertices.view(np.uint32), indices.astype(np.uint32)])
        vertex_count, n = int(firsts[-1]), len(members)
        name = members[0].node.name if n == 1 else f"{members[0].node.name} +{n - 1}"
        storage, copy, uniform = wgpu.BufferUsage.STORAGE, wgpu.BufferUsage.COPY_DST, wgpu.BufferUsage.UNIFORM
        make = self.device.create_buffer
        shaded_bytes = max(1, vertex_count) * SHADED_BYTES
        buffers = (
            self.device.create_buffer_with_data(label=f"{name} mesh", data=_padded(words), usage=storage),
            make(label=f"{name} scanline shaded vertices", size=shaded_bytes, usage=storage),
            make(label=f"{name} scanline instances", size=n * uniforms.INSTANCE.size, usage=storage | copy),
            make(label=f"{name} scanline nodes", size=TABLE_BYTES, usage=uniform | copy),
            make(label=f"{name} u_raster", size=uniforms.RASTER.size, usage=uniform | copy),
        )  # fmt: skip
        mesh, shaded, instances, table, raster = buffers
        node_group = self._group(f"{name} scanline node group", self.node_layout, (instances, table))
        mesh_group = self._group(f"{name} scanline mesh group", self.mesh_layout, (raster, mesh, shaded))
        for m in members:
            self._watched.add(m.node)
        return Batch(ident, buffers, instances, table, raster, node_group, mesh_group, vertex_count,
                     int(len(indices) // 3), int(vertices.size))  # fmt: skip

    def _group(self, label: str, layout, buffers) -> object:
        entries = [{"binding": b, "resource": {"buffer": buffer}} for b, buffer in enumerate(buffers)]
        return self.device.create_bind_group(label=label, layout=layout, entries=entries)

    def _write(self, batch: Batch, members: list[Member], camera_relative: bool) -> None:
        """The members' Instance blocks, the node table and the totals, written when they changed."""
        blocks = np.empty(len(members), dtype=uniforms.INSTANCE.dtype)
        table = np.zeros((len(members) + 1, 4), np.uint32)
        vertex = triangle = 0
        for i, m in enumerate(members):
            # The bounding sphere is for the instanced draws' GPU culling: the scanline path culls on the CPU.
            blocks[i] = uniforms.pack_instance(m.world, m.node.material, m.index, NO_SPHERE, camera_relative)
            table[i] = (vertex, triangle, m.key, m.cull)
            vertex += len(self._vertex_arrays(m)[0])
            triangle += m.triangles
        table[-1] = (vertex, triangle, 0, 0)
        raster = uniforms.RASTER.zeros()
        raster["counts"] = (len(members), triangle, vertex, batch.index_word)
        parts = (blocks.tobytes(), table.tobytes(), raster.tobytes())
        data = b"".join(parts)
        if data != batch.written:
            queue = self.device.queue
            for buffer, part in zip((batch.instances, batch.table, batch.raster), parts, strict=True):
                queue.write_buffer(buffer, 0, part)
            batch.written = data

    def _forget(self, owner_id: int) -> None:
        for key in [k for k in self._arrays if k[0] == owner_id]:
            del self._arrays[key]
        for ident in [i for i in self._batches if any(owner_id in member[:2] for member in i)]:
            self._drop(ident)

    def _drop(self, ident: tuple) -> None:
        batch = self._batches.pop(ident, None)
        if batch is not None:
            for buffer in batch.buffers:
                buffer.destroy()

    @property
    def held(self) -> int:
        return len(self._batches)


def _padded(array: np.ndarray) -> np.ndarray:
    """At least one element: a storage binding of zero bytes is not allowed."""
    return array if array.size else np.zeros(4, array.dtype)
