"""Instanced draws: the nodes of a frame that share a mesh, a pipeline key and a texture drawn with ONE
draw call. Each group has a storage buffer of Instance blocks (a node's Model and Material, packed by the
same ``uniforms.pack_model`` / ``pack_material`` as the per-node uniform blocks, so the shader reads the
same bytes) and a list of the members the draw covers (``instance_nodes``, indexed by
``instance_index``): wgsl/instance_bindings.wgsl. A member's block is written only when its node's memo
(world matrix, material, index) changed; the whole buffer only when the group's membership did.

Where the cull pass runs (renderer/gpu/cull.py) a group holds every node of its batch, in view or not,
and the GPU writes the member list and the instance count of the draw's indirect arguments; otherwise
(``Renderer(gpu_cull=False)``, or culling off) the CPU writes the list of the members it drew.

Natively the draw reads its members' blocks as per-instance vertex attributes (the variants'
``attributes`` axis; renderer/shading/instance_attributes.py): a third buffer holds the drawn members'
packed attributes in draw order, written by the cull pass's gather, or where the CPU culls, by the CPU
from its copy of every member's (kept beside the blocks it writes). ``InstanceGroups(attributes=False)``
draws with the storage loads instead (as the web page does).

Groups are kept per frame slot (one per view of a multi-view submit): queue writes land before the
submit, so two views sharing one group's buffers would both draw the last view's members.
"""

from collections.abc import Callable, Hashable, Iterable
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
import wgpu

from renderer.shading import instance_attributes, uniforms

INSTANCE_BYTES = uniforms.INSTANCE.size
MATERIAL_BYTES = uniforms.MATERIAL.size
ATTRIBUTE_BYTES = instance_attributes.STRUCT.size
# Groups smaller than this are drawn node by node: one node gains nothing from an instance buffer.
MIN_INSTANCES = 2


T = TypeVar("T")


def batched(items: Iterable[T], key: Callable[[T], Hashable]) -> dict[Hashable, list[T]]:
    """The items grouped by ``key``, in the order of each batch's first item, each batch in item order:
    the frame's draw order (frame.py's ``_batches``, keyed by the identities of interned keys) and the
    web page's (renderer/app/web_instances.py, keyed by the page's values)."""
    batches: dict[Hashable, list[T]] = {}
    for item in items:
        batches.setdefault(key(item), []).append(item)
    return batches


@dataclass
class Pending:
    """A visible node as ``Renderer._collect`` decided to draw it, before it is batched."""

    node: object
    world: np.ndarray
    index: int  # its id output
    memo: object  # the renderer's _NodeMemo: replaced whenever its world, material or index changes
    key: object  # its per-node PipelineKey
    texture: object | None
    visible: bool = True  # the CPU's frustum test (a culled node is kept only for a GPU-culled group)

    def batch_key(self) -> tuple:
        """What the nodes of one instanced draw share (the key's variant fixes the vertex layout)."""
        return (self.key, id(self.node.mesh.content), id(self.texture))


@dataclass
class Group:
    """One instanced draw's buffers: Instance blocks in member order, and the members drawn."""

    nodes: tuple[int, ...]  # id() of each member, in slot order
    blocks: object  # storage buffer, one Instance per member
    members: object  # storage buffer of u32 slots, in draw order
    bind_group: object
    memos: list = field(default_factory=list)  # the memo each slot's block was written from
    drawn: bytes = b""  # what ``members`` holds (written by the CPU)
    args: object | None = None  # the indirect draw's arguments, where the GPU culls this group
    cull_group: object | None = None  # the cull dispatch's bind group
    # The draw's vertex buffer 1 (drawing with instance attributes): the drawn members' in draw order.
    attributes: object | None = None
    packed: np.ndarray | None = None  # every member's attributes, in slot order (where the CPU culls)
    visible: np.ndarray | None = None  # the slots the CPU drew, in order (what ``attributes`` holds)
    # Every member's Material block as written (bytes, slot order), and whether they are all the same:
    # then the draw reads ``material`` (member 0's, a uniform: binding 2) instead of per-instance copies.
    materials: np.ndarray | None = None
    material: object | None = None
    shared: bool = False
    shared_bytes: bytes = b""


class InstanceGroups:
    """The groups of every slot, made on first use, rebuilt when their membership changes."""

    def __init__(self, device, layout, culling=None, attributes: bool = True):
        self.device, self.layout, self.culling, self.with_attributes = device, layout, culling, attributes
        self._groups: dict[tuple, Group] = {}
        self._unused = None  # the cull bind group's binding 3 where draws read no attributes
        limit = device.limits.get("max-storage-buffer-binding-size", 128 << 20)
        # The most members one group's storage buffers can bind; a larger group is drawn node by node.
        self.max_instances = limit // INSTANCE_BYTES

    def fits(self, count: int) -> bool:
        return MIN_INSTANCES <= count <= self.max_instances

    def group(
        self, slot: int, key: tuple, pending: list[Pending], camera_relative: bool, stats, index_count: int
    ) -> Group:
        """The group of ``pending`` (one batch) in frame slot ``slot``, its changed blocks written; culled
        by the GPU where this has a ``culling`` (then ``pending`` holds the nodes out of view too)."""
        nodes = tuple(id(p.node) for p in pending)
        group = self._groups.get((slot, key))
        if group is None or group.nodes != nodes or (group.args is None) != (self.culling is None):
            if group is not None:
                self._destroy(group)
            group = self._make(nodes, pending[0].node.name, index_count)
            self._groups[(slot, key)] = group
        written = self._write_blocks(group, pending, camera_relative, stats)
        if group.args is not None:
            return group
        visible = np.flatnonzero([p.visible for p in pending]).astype(np.uint32)
        drawn = visible.tobytes()
        if group.drawn != drawn:
            self.device.queue.write_buffer(group.members, 0, drawn)
            group.drawn = drawn
            stats.uniform_bytes += len(drawn)
            stats.uniform_writes += 1
            written = True
        if written and group.packed is not None:
            group.visible = visible
            self._write(group.attributes, 0, group.packed[visible], stats)
        return group

    def _write(self, buffer, offset: int, data: np.ndarray, stats) -> None:
        """A queue write of ``data`` (none where it is empty), counted in the frame's stats."""
        if len(data):
            self.device.queue.write_buffer(buffer, offset, data.tobytes())
            stats.uniform_bytes += data.nbytes
            stats.uniform_writes += 1

    def _make(self, nodes: tuple[int, ...], name: str, index_count: int) -> Group:
        n = len(nodes)
        label = f"{name} ×{n}"
        usage = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_DST
        # COPY_SRC: tests read back the blocks written (the web page's must be the same bytes) and what
        # the cull pass compacted.
        readable = usage | wgpu.BufferUsage.COPY_SRC
        blocks = self.device.create_buffer(
            label=f"{label} instances", size=n * INSTANCE_BYTES, usage=readable
        )
        members = self.device.create_buffer(label=f"{label} members", size=n * 4, usage=readable)
        material = self.device.create_buffer(
            label=f"{label} shared material",
            size=MATERIAL_BYTES,
            usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST,
        )
        bind_group = self.device.create_bind_group(
            label=f"{label} instance bind group",
            layout=self.layout,
            entries=[
                {"binding": 0, "resource": {"buffer": blocks}},
                {"binding": 1, "resource": {"buffer": members}},
                {"binding": 2, "resource": {"buffer": material}},
            ],
        )
        group = Group(nodes, blocks, members, bind_group, [None] * n, material=material)
        group.materials = np.zeros((n, MATERIAL_BYTES), dtype=np.uint8)
        if self.with_attributes:
            # STORAGE: the gather writes it; COPY_DST: the CPU does where it culls; COPY_SRC: tests.
            group.attributes = self.device.create_buffer(
                label=f"{label} instance attributes",
                size=n * ATTRIBUTE_BYTES,
                usage=readable | wgpu.BufferUsage.VERTEX,
            )
            if self.culling is None:
                group.packed = np.zeros(n, dtype=instance_attributes.STRUCT.dtype)
        if self.culling is not None:
            args = uniforms.DRAW_ARGS.zeros()
            args["index_count"], args["instance_count"] = index_count, n
            group.args = self.device.create_buffer_with_data(
                label=f"{label} draw arguments",
                data=args.tobytes(),
                usage=usage | wgpu.BufferUsage.INDIRECT | wgpu.BufferUsage.COPY_SRC,
            )
            drawn = group.attributes if group.attributes is not None else self._unused_buffer()
            group.cull_group = self.culling.group(label, blocks, members, group.args, drawn)
        return group

    def _unused_buffer(self):
        if self._unused is None:
            self._unused = self.device.create_buffer(
                label="no instance attributes", size=ATTRIBUTE_BYTES, usage=wgpu.BufferUsage.STORAGE
            )
        return self._unused

    @staticmethod
    def _destroy(group: Group) -> None:
        for buffer in (group.blocks, group.members, group.args, group.attributes, group.material):
            if buffer is not None:
                buffer.destroy()

    def _write_blocks(self, group: Group, pending: list[Pending], camera_relative: bool, stats) -> bool:
        """Write the blocks of the members whose memo changed, in runs of neighbouring slots (and keep
        their attributes where the CPU writes the drawn ones); whether any was."""
        stale = [i for i, p in enumerate(pending) if group.memos[i] is not p.memo]
        if not stale:
            return False
        runs = np.split(np.asarray(stale), np.flatnonzero(np.diff(stale) > 1) + 1)
        for run in runs:
            first, last = int(run[0]), int(run[-1])
            run_of = pending[first : last + 1]
            data = uniforms.pack_instances(
                [p.world for p in run_of],
                [p.node.material for p in run_of],
                [p.index for p in run_of],
                [p.memo.centre for p in run_of],
                [p.memo.radius for p in run_of],
                camera_relative,
            )
            group.memos[first : last + 1] = [p.memo for p in run_of]
            self._write(group.blocks, first * INSTANCE_BYTES, data, stats)
            if group.packed is not None:
                group.packed[first : last + 1] = instance_attributes.pack(data)
            group.materials[first : last + 1] = _material_bytes(data)
        self._share(group, stats)
        return True

    def _share(self, group: Group, stats) -> bool:
        """Whether every member's Material block is the same, the shared block written where it is (and
        was not already); True where that changed (the draw's variant changes with it)."""
        rows = group.materials
        shared = bool((rows == rows[0]).all())
        if shared and rows[0].tobytes() != group.shared_bytes:
            group.shared_bytes = rows[0].tobytes()
            self._write(group.material, 0, rows[0], stats)
        changed, group.shared = shared != group.shared, shared
        return changed

    def rewrite(self, slot: int, key: tuple, position: int, p: Pending, camera_relative: bool, stats) -> bool:
        """Write one member's block again where its memo changed (a frame where only some nodes changed:
        frame.py's ``_patch``, which keeps the draws); False when the group is not the one that member
        was drawn in (collect the frame whole)."""
        group = self._groups.get((slot, key))
        if group is None or position >= len(group.nodes) or group.nodes[position] != id(p.node):
            return False
        if group.memos[position] is not p.memo:
            data = np.empty(1, dtype=uniforms.INSTANCE.dtype)
            sphere = (p.memo.centre, p.memo.radius)
            data[0] = uniforms.pack_instance(p.world, p.node.material, p.index, sphere, camera_relative)
            self._write(group.blocks, position * INSTANCE_BYTES, data, stats)
            group.memos[position] = p.memo
            if group.packed is not None:  # culled on the CPU: its attributes where it is drawn too
                group.packed[position] = instance_attributes.pack(data)[0]
                k = int(np.searchsorted(group.visible, position))
                if k < len(group.visible) and group.visible[k] == position:
                    self._write(
                        group.attributes, k * ATTRIBUTE_BYTES, group.packed[position : position + 1], stats
                    )
            row = _material_bytes(data)[0]
            if not np.array_equal(row, group.materials[position]):
                group.materials[position] = row
                if self._share(group, stats):  # now shared, or no longer: the draw's variant changes
                    return False
        return True

    def visible(self, groups: list[Group]) -> int:
        """How many members of these GPU-culled groups their last cull pass kept: read back now, so
        it waits for the frame that wrote them (call it when the count is wanted, not every frame)."""
        offset = uniforms.DRAW_ARGS.offsets["instance_count"]
        return sum(
            int(np.frombuffer(self.device.queue.read_buffer(g.args, offset, 4), dtype=np.uint32)[0])
            for g in groups
        )

    @property
    def held(self) -> int:
        return len(self._groups)


def _material_bytes(blocks: np.ndarray) -> np.ndarray:
    """The Material blocks of these Instance blocks, as rows of bytes."""
    return np.ascontiguousarray(blocks["material"]).view(np.uint8).reshape(len(blocks), MATERIAL_BYTES)
