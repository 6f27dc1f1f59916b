"""Change counters for the scene's objects: what lets a renderer and ``Scene.validate`` do work only for
what changed since they last looked, instead of rebuilding a value key of every object every frame.

One process-wide clock. Every scene object (node, material, mesh, texture, camera, light, scene, and the
lists of roots, children and lights) carries ``_rev``: the clock's value when it was made or last changed,
so equal revs mean the same object in the same state (a ``copy.copy`` shares its original's rev and starts
with equal values). Each change *after* construction also goes into a short log, read by
``changes_since``: a consumer that remembers the clock's value learns what changed since then without
walking the scene (at most ``LOG_LIMIT`` entries are kept; an older reader is told to look at everything).

What counts as a change: an attribute set, and an edit of a tracked list (``scene.roots``,
``node.children``, ``scene.lights``: ``TrackedList``). In-place edits of arrays are refused instead:
mesh and texture arrays are read-only (meshes.py, textures.py), and an array given for a field goes
through ``read_only``: a small one (a translate, a matrix, a colour, a camera vector: at most ``SMALL``
values) is stored as a read-only copy, so the caller's own array is left as it was; a mesh-sized one is
made read-only itself when it owns its data (a copy would double it; a later edit of the caller's array
raises NumPy's read-only error instead of leaving a stale image), else copied (a view's base is someone
else's to write).
"""

import bisect
import weakref

import numpy as np

LOG_LIMIT = 4096
SMALL = 64  # values: an array this size or smaller given for a field is copied, never frozen in place


class _Clock:
    __slots__ = ("base", "log", "now")

    def __init__(self) -> None:
        self.now = 0  # the last value handed out
        self.base = 0  # the last value dropped from the log (a reader from before it must look at all)
        self.log: list = []  # (clock value, weak reference, kind) per change after construction


CLOCK = _Clock()


def now() -> int:
    """The clock's value: it moves whenever any scene object is made or changed."""
    return CLOCK.now


def born(obj) -> None:
    """Stamp a newly made object (not logged: nothing can have cached it yet)."""
    CLOCK.now += 1
    object.__setattr__(obj, "_rev", CLOCK.now)


def clone(obj):
    """A new object of ``obj``'s class holding the same field values (its ``__dict__``, shared, not copied),
    stamped as newly made: what ``dataclasses.replace(obj)`` gives for an object whose values are already
    frozen and checked (a copied node's material, an owned copy of a loaded scene's), without running
    ``__init__`` and a ``__setattr__`` per field (the cost of copying 100,000 of them)."""
    twin = object.__new__(type(obj))
    twin.__dict__.update(obj.__dict__)
    born(twin)
    return twin


def touch(obj, kind: str) -> None:
    """Record that ``obj`` changed (``kind``: "node", "material", "mesh", "texture", "frame" for what every
    node depends on: the scene, camera and lights, or "structure": which nodes there are, in what order)."""
    if getattr(obj, "_rev", None) is None:  # still being constructed
        return
    clock = CLOCK
    clock.now += 1
    object.__setattr__(obj, "_rev", clock.now)
    if len(clock.log) >= LOG_LIMIT:
        clock.base = clock.log[-1][0]
        clock.log.clear()
    clock.log.append((clock.now, weakref.ref(obj), kind))


def changes_since(value: int) -> list | None:
    """What changed after the clock read ``value``: (object or None if it is gone, kind) per change, in
    order; None when the log no longer reaches back that far (look at everything)."""
    clock = CLOCK
    if value < clock.base:
        return None
    start = bisect.bisect_right(clock.log, value, key=lambda entry: entry[0])
    return [(ref(), kind) for _, ref, kind in clock.log[start:]]


def read_only(array: np.ndarray) -> np.ndarray:
    """``array`` made read-only for good: a read-only copy when it is small (``SMALL`` values or fewer:
    copying costs nothing and the caller's array stays writable) or a view (its base, which someone else
    may hold and write to, is not ours to freeze); a larger array owning its data is frozen itself (nobody
    can write to it any more: an edit in place raises NumPy's read-only error). Already read-only arrays
    whose whole chain of bases is read-only are kept as they are (shared, not copied)."""
    base = array
    while isinstance(base, np.ndarray) and not base.flags.writeable:
        base = base.base
    if base is None:
        return array
    if not isinstance(base, np.ndarray) and not array.flags.writeable and _frozen_buffer(base):
        return array
    if array.base is None and array.size > SMALL:  # mesh-sized and its own data: freeze it in place
        array.flags.writeable = False
        return array
    array = np.array(array)
    array.flags.writeable = False
    return array


def _frozen_buffer(base) -> bool:
    """A non-array base nobody can write through (bytes, a read-only memoryview or mmap)."""
    if isinstance(base, bytes):
        return True
    try:
        return memoryview(base).readonly
    except TypeError:
        return False


def frozen(value):
    """An ndarray made read-only (``read_only``); anything else as it is (checks report bad values)."""
    return read_only(value) if isinstance(value, np.ndarray) else value


class TrackedList(list):
    """A list that reports its edits (``kind`` "structure") on the object owning it, so appending a node to
    ``scene.roots`` or a light to ``scene.lights`` is a change like any attribute set."""

    __slots__ = ("__weakref__", "_owner")

    def __init__(self, items=(), owner=None):
        super().__init__(items)
        self._owner = weakref.ref(owner) if owner is not None else None

    def _changed(self) -> None:
        owner = self._owner() if self._owner is not None else None
        if owner is not None:
            touch(owner, "structure")

    def __reduce_ex__(self, protocol):  # copies and pickles are plain lists (the owner wraps them again)
        return list, (list(self),)


def _edit(name: str):
    method = getattr(list, name)

    def edit(self, *args, **kwargs):
        result = method(self, *args, **kwargs)
        self._changed()
        return result if result is not self else self

    edit.__name__ = name
    return edit


for _name in (
    "append", "extend", "insert", "pop", "remove", "clear", "sort", "reverse",
    "__setitem__", "__delitem__", "__iadd__", "__imul__",
):  # fmt: skip
    setattr(TrackedList, _name, _edit(_name))


def tracked(value, owner):
    """A list field's value as a TrackedList owned by ``owner`` (the same one if it already is; a copy of
    any other list); anything else as it is (checks report it)."""
    if isinstance(value, TrackedList) and value._owner is not None and value._owner() is owner:
        return value
    if isinstance(value, list):
        return TrackedList(value, owner)
    return value


class Tracked:
    """A dataclass base whose every attribute set after construction is a change of ``KIND`` (and whose
    arrays are stored frozen): materials ("material"), the camera and lights ("frame"). The rev lives in
    a slot, not in ``vars()``: ``Camera(**vars(camera))`` still works."""

    __slots__ = ("__weakref__", "_rev")
    KIND = "frame"

    def __post_init__(self) -> None:
        born(self)

    def __setattr__(self, name, value):
        object.__setattr__(self, name, frozen(value))
        touch(self, self.KIND)
