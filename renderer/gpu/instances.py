"""Instanced draws: the nodes of a frame that share a mesh, a pipeline key and a texture drawn with ONE
draw call. Each group has a storage buffer of Instance blocks (a node's Model and Material, packed by the
same ``uniforms.pack_model`` / ``pack_material`` as the per-node uniform blocks, so the shader reads the
same bytes) and a list of the members the draw covers (``instance_nodes``, indexed by
``instance_index``): wgsl/instance_bindings.wgsl. A member's block is written only when its node's memo
(world matrix, material, index) changed; the whole buffer only when the group's membership did.

Groups are kept per frame slot (one per view of a multi-view submit): queue writes land before the
submit, so two views sharing one group's buffers would both draw the last view's members.
"""

from dataclasses import dataclass, field

import numpy as np
import wgpu

from renderer.shading import uniforms

INSTANCE_BYTES = uniforms.INSTANCE.size
# Groups smaller than this are drawn node by node: one node gains nothing from an instance buffer.
MIN_INSTANCES = 2


@dataclass
class Pending:
    """A visible node as ``Renderer._collect`` decided to draw it, before it is batched."""

    node: object
    world: np.ndarray
    index: int  # its id output
    memo: object  # the renderer's _NodeMemo: replaced whenever its world, material or index changes
    key: object  # its per-node PipelineKey
    texture: object | None

    def batch_key(self, layout) -> tuple:
        return (self.key, id(self.node.mesh.content), layout, id(self.texture))


@dataclass
class Group:
    """One instanced draw's buffers: Instance blocks in member order, and the members drawn."""

    nodes: tuple[int, ...]  # id() of each member, in slot order
    blocks: object  # storage buffer, one Instance per member
    members: object  # storage buffer of u32 slots, in draw order
    bind_group: object
    memos: list = field(default_factory=list)  # the memo each slot's block was written from
    drawn: bytes = b""  # what ``members`` holds


class InstanceGroups:
    """The groups of every slot, made on first use, rebuilt when their membership changes."""

    def __init__(self, device, layout):
        self.device, self.layout = device, layout
        self._groups: dict[tuple, Group] = {}
        limit = device.limits.get("max-storage-buffer-binding-size", 128 << 20)
        # The most members one group's storage buffers can bind; a larger group is drawn node by node.
        self.max_instances = limit // INSTANCE_BYTES

    def fits(self, count: int) -> bool:
        return MIN_INSTANCES <= count <= self.max_instances

    def group(self, slot: int, key: tuple, pending: list[Pending], camera_relative: bool, stats) -> Group:
        """The group of ``pending`` (one batch) in frame slot ``slot``, its changed blocks written."""
        nodes = tuple(id(p.node) for p in pending)
        group = self._groups.get((slot, key))
        if group is None or group.nodes != nodes:
            if group is not None:
                group.blocks.destroy()
                group.members.destroy()
            group = self._make(nodes, pending[0].node.name)
            self._groups[(slot, key)] = group
        self._write_blocks(group, pending, camera_relative, stats)
        drawn = np.arange(len(pending), dtype=np.uint32).tobytes()
        if group.drawn != drawn:
            self.device.queue.write_buffer(group.members, 0, drawn)
            group.drawn = drawn
            stats.uniform_bytes += len(drawn)
            stats.uniform_writes += 1
        return group

    def _make(self, nodes: tuple[int, ...], name: str) -> Group:
        n = len(nodes)
        usage = wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_DST
        blocks = self.device.create_buffer(
            label=f"{name} ×{n} instances", size=n * INSTANCE_BYTES, usage=usage
        )
        members = self.device.create_buffer(label=f"{name} ×{n} members", size=n * 4, usage=usage)
        bind_group = self.device.create_bind_group(
            label=f"{name} ×{n} instance bind group",
            layout=self.layout,
            entries=[
                {"binding": 0, "resource": {"buffer": blocks}},
                {"binding": 1, "resource": {"buffer": members}},
            ],
        )
        return Group(nodes, blocks, members, bind_group, [None] * n)

    def _write_blocks(self, group: Group, pending: list[Pending], camera_relative: bool, stats) -> None:
        """Write the blocks of the members whose memo changed, in runs of neighbouring slots."""
        stale = [i for i, p in enumerate(pending) if group.memos[i] is not p.memo]
        if not stale:
            return
        runs = np.split(np.asarray(stale), np.flatnonzero(np.diff(stale) > 1) + 1)
        for run in runs:
            first, last = int(run[0]), int(run[-1])
            data = np.empty(last - first + 1, dtype=uniforms.INSTANCE.dtype)
            for j, p in enumerate(pending[first : last + 1]):
                data[j] = uniforms.pack_instance(p.world, p.node.material, p.index, camera_relative)
                group.memos[first + j] = p.memo
            self.device.queue.write_buffer(group.blocks, first * INSTANCE_BYTES, data.tobytes())
            stats.uniform_bytes += data.nbytes
            stats.uniform_writes += 1

    def forget(self, node_id: int) -> None:
        """Drop the groups a released node belonged to (their buffers with them)."""
        for key in [k for k, g in self._groups.items() if node_id in g.nodes]:
            group = self._groups.pop(key)
            group.blocks.destroy()
            group.members.destroy()

    @property
    def held(self) -> int:
        return len(self._groups)
