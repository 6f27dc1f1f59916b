"""gpu/watched.py, without a GPU: a cache keyed by id() loses an object's entries when that object dies."""

import gc

from renderer.gpu.watched import Watched


class _Owner:  # a node or mesh stands in: any object that takes a weak reference
    pass


def test_an_entry_is_dropped_when_its_object_dies_and_only_then():
    cache: dict[int, str] = {}
    released: list[int] = []

    def release(oid: int) -> None:
        released.append(oid)
        cache.pop(oid, None)

    watched = Watched(release)
    a, b = _Owner(), _Owner()
    for owner in (a, b, a):  # watched twice: still released once
        cache[id(owner)] = "buffers"
        watched.add(owner)
    ida, idb = id(a), id(b)
    del owner  # the loop's name held the last one
    assert ida in watched and set(cache) == {ida, idb}
    del a
    gc.collect()
    assert released == [ida] and set(cache) == {idb} and ida not in watched and idb in watched


def test_release_now_lets_the_object_be_watched_again():
    released: list[int] = []
    watched = Watched(released.append)
    owner = _Owner()
    watched.add(owner)
    watched.release(id(owner))  # Renderer.forget: its buffers go before the node does
    assert released == [id(owner)] and id(owner) not in watched
    watched.add(owner)
    assert id(owner) in watched
    oid = id(owner)
    del owner
    gc.collect()
    assert released == [oid, oid] and oid not in watched  # the early release cancelled the first finalizer
