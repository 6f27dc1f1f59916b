"""What a slot's last collected frame was made from, and which of its drawables a new frame must look at
again: read from the scene's change log (renderer/scene/versions.py), so a frame where k nodes changed
does work for those k, and a static frame none. Anything that may reorder or re-light every node (the
camera, a light, the scene's fields, which nodes there are) asks for the whole frame again."""

import weakref
from dataclasses import dataclass, field

from renderer.scene.scene import belongs


@dataclass
class Entry:
    """One drawable of a collected frame: its node (weakly: a frame kept for reuse keeps no node alive) and
    where it is drawn: its batch key (gpu/instances.py's Pending.batch_key; None: culled), its place in the
    batch, and whether the batch is one instanced draw (else the node has a draw of its own)."""

    node: weakref.ref
    batch: tuple | None
    position: int = 0
    grouped: bool = False
    gpu: bool = False  # its instanced draw is culled on the GPU: it stays a member in view or not


@dataclass
class Collected:
    """A slot's last collected frame and what it was made from: reused while the scene's clock has not
    moved, the arguments are the same and no block was written since (another scene or view sharing a
    node would rewrite its blocks); patched where the change log names only some drawables and none of
    them changes its batch or whether it is in view (then every draw stays as it is: only their blocks
    are written again)."""

    scene: weakref.ref
    clock: int
    key: tuple
    writes: int
    frame: object  # frame.Frame
    stats: object  # frame.FrameStats: the counts a reused frame reports
    entries: list[Entry]
    roots: frozenset[int]  # id() of the scene's roots when it was collected
    index: dict[int, int] = field(default_factory=dict)  # id(node) → its drawable index
    # id(material, mesh, texture) → the index of its one drawable, or a set of indices where it has more
    # (most materials have one user: 100,000 copies keep 100,000 ints, not 100,000 sets).
    users: dict[int, int | set[int]] = field(default_factory=dict)
    patchable: bool = True  # False: a node drawn twice (an unvalidated scene); collect it whole

    def register(self, index: int, node) -> None:
        """Note what the drawable ``index`` is made from, so a change of it finds the drawable."""
        if self.index.setdefault(id(node), index) != index:
            self.patchable = False
        material, users = node.material, self.users
        for part in (node.mesh, material, getattr(material, "texture", None)):
            if part is not None:
                known = users.setdefault(id(part), index)
                if type(known) is set:
                    known.add(index)
                elif known != index:
                    users[id(part)] = {known, index}

    def users_of(self, obj) -> set[int] | tuple:
        """The drawable indices using ``obj`` (a material, mesh or texture): () where none."""
        known = self.users.get(id(obj), ())
        return (known,) if type(known) is int else known


def affected(last: Collected, changes: list) -> set[int] | None:
    """The drawable indices the ``changes`` (versions.changes_since) may have changed, or None when the
    whole frame must be collected again."""
    if not last.patchable:
        return None
    out: set[int] = set()
    for obj, kind in changes:
        if obj is None:  # gone: if it was drawn here, removing it was a change of structure
            continue
        if kind in ("frame", "structure"):
            return None
        if kind == "material":  # its drawables' blocks (and maybe their pipelines: checked there)
            out.update(last.users_of(obj))
            continue
        if kind != "node":  # a mesh's arrays or a texture's texels: new buffers for what uses them
            if id(obj) in last.users:
                return None
            continue
        i = last.index.get(id(obj))
        if i is not None and last.entries[i].node() is obj:
            if obj.children or obj.mesh is None:  # a subtree moved, or it is no longer drawn
                return None
            out.add(i)
        elif belongs(obj, last.roots):  # in the scene, not drawn: it may be now, or its subtree moved
            return None
    return out
