"""The garbage collector paused while many objects are made at once (loading 100,000 nodes, their first
frame's memos): each full collection walks every object the process holds, and while a scene grows the
collector runs one again and again (whenever the objects made since the last one reach a quarter of
those it has seen), each a pause of up to a second at 100,000 nodes. Paused, the new objects are
walked once the collector runs again. Nothing is held back but cyclic garbage made meanwhile, which the
next collection frees; threads share one count, so the collector runs again only when the last leaves.
"""

import gc
import threading
from contextlib import contextmanager

_lock = threading.Lock()
_state = {"inside": 0, "paused": False}  # how many threads are inside; whether we disabled the collector


@contextmanager
def paused_collector():
    """Run the body with the cyclic garbage collector disabled (if it was enabled), then restore it."""
    with _lock:
        if _state["inside"] == 0 and gc.isenabled():
            gc.disable()
            _state["paused"] = True
        _state["inside"] += 1
    try:
        yield
    finally:
        with _lock:
            _state["inside"] -= 1
            if _state["inside"] == 0 and _state["paused"]:
                _state["paused"] = False
                gc.enable()
