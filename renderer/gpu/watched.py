"""Caches keyed by ``id()`` of a node, mesh or texel content, emptied when that object is garbage-collected.

The GPU side keeps its buffers, batches and textures by the id of the Python object they were made for.
An id is reused once its object is gone, so an entry must go with its object: ``Watched`` registers one
``weakref.finalize`` per object and calls the cache's release with the object's id when it dies (or when
the cache lets it go early). Long runs (the demo, the test suite, compare's refined copies) then hold
only what is still alive.
"""

import weakref
from collections.abc import Callable


class Watched:
    """The ids a cache holds entries for; ``release(id)`` drops that id's entries (it may find none)."""

    def __init__(self, release: Callable[[int], None]):
        self._release = release
        self._finalizers: dict[int, weakref.finalize] = {}

    def __contains__(self, oid: int) -> bool:
        return oid in self._finalizers

    def add(self, obj) -> None:
        """Release ``id(obj)``'s entries when ``obj`` is garbage-collected (once, however often added)."""
        oid = id(obj)
        if oid not in self._finalizers:
            finalizer = weakref.finalize(obj, self.release, oid)
            finalizer.atexit = False  # the device may be gone by then, and the process frees everything
            self._finalizers[oid] = finalizer

    def release(self, oid: int) -> None:
        """Drop ``oid``'s entries now (what the finalizer calls; called early, the finalizer is cancelled
        and a later ``add`` watches the object again)."""
        finalizer = self._finalizers.pop(oid, None)
        if finalizer is not None:
            finalizer.detach()
        self._release(oid)
