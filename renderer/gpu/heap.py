"""Keep the C heap between frames: glibc's malloc is told not to hand freed memory back to the kernel
after every frame, so a frame's large driver buffers are reused instead of faulted in again.

Why: lavapipe's queue thread (the vertex stage and binning) mallocs and frees tens of MiB a frame in a
scene of many nodes. With glibc's defaults the freed top of the heap is trimmed (returned to the
kernel) and the next frame touches it again page by page: 2,000 minor page faults a frame at 1,000
80-triangle nodes, 15,000 at 10,000 — a quarter to a third of the frame in the kernel (``getrusage``
minflt and system time; docs/many-nodes.md, "The C heap"). glibc raises its thresholds by itself only after
freeing a large mmapped block, so the same renderer ran fast or slow depending on what the process had
allocated before. Two settings fix that for the whole process:

- ``M_TRIM_THRESHOLD`` 256 MiB: free memory at the top of a heap is kept up to that much;
- ``M_MMAP_THRESHOLD`` 32 MiB (the ceiling glibc's own dynamic threshold reaches): blocks below it come
  from the heap, so they are reused, not mapped and unmapped each frame (setting either option switches
  glibc's dynamic adjustment off, so both are set).

The cost is memory kept for reuse: the resident size stays at its peak instead of falling back between
frames (+1 MiB at 1,000 nodes, +31 MiB at 10,000, measured). Left alone: anything but glibc; a process
whose environment already sets a glibc malloc option (``MALLOC_*_`` or ``GLIBC_TUNABLES``: the user chose);
``SHADE_HEAP=system`` (glibc's defaults kept). Applied once, when shade makes its device, and by each
side of a benchmark in its own process alike (renderer/measure/serve.py), so peers run on the same heap.
"""

import ctypes
import ctypes.util
import functools
import os
import platform
from collections.abc import Mapping

from renderer.errors import ShadeError

# glibc's mallopt() parameter numbers (malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
SETTINGS = ((M_TRIM_THRESHOLD, 256 << 20), (M_MMAP_THRESHOLD, 32 << 20))
# Environment variables by which a user sets glibc's malloc options themselves.
USER_SETTINGS = (
    "MALLOC_TRIM_THRESHOLD_",
    "MALLOC_MMAP_THRESHOLD_",
    "MALLOC_TOP_PAD_",
    "MALLOC_MMAP_MAX_",
    "MALLOC_ARENA_MAX",
)
OPT_OUT = "SHADE_HEAP"

# What keep_heap did (None until it ran), and whether the settings are in force (give_back then trims).
_state: dict = {"how": None, "kept": False}


def keep_heap(environ: Mapping[str, str] | None = None) -> str:
    """Apply the settings once per process (later calls return the first answer): a line saying what
    was done — "kept (…)", or why it was left alone."""
    if _state["how"] is None:
        _state["how"], _state["kept"] = _apply(os.environ if environ is None else environ)
    return _state["how"]


def give_back() -> None:
    """Return the heap's free memory to the kernel now (``malloc_trim``), where shade keeps the heap:
    after one-off work of many small blocks (a first frame of 100,000 nodes frees ~160 MiB of them),
    which the frames that follow would otherwise keep resident. Frames then grow back their own
    working set once."""
    if _state["kept"]:
        _libc().malloc_trim(0)


def describe() -> str:
    """What this process's heap does, for a benchmark's header."""
    return _state["how"] or "not applied yet"


def _apply(environ: Mapping[str, str]) -> tuple[str, bool]:
    """(the line saying what was done, whether the settings are in force)."""
    reason = left_alone_because(environ, platform.libc_ver()[0])
    if reason:
        return f"glibc's defaults ({reason})", False
    try:
        mallopt = _libc().mallopt
    except (OSError, AttributeError):
        return "glibc's defaults (no mallopt in this C library)", False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    refused = [str(param) for param, value in SETTINGS if mallopt(param, value) != 1]
    if refused:
        return f"partly kept (mallopt refused parameter {', '.join(refused)})", False
    return "kept: trim threshold 256 MiB, mmap threshold 32 MiB", True


@functools.cache
def _libc():
    # Found once: find_library runs ``ldconfig -p`` (2-4 ms, a child process) each time, and give_back
    # calls this after every collection of many nodes.
    return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")


def choice(environ: Mapping[str, str]) -> str:
    """``SHADE_HEAP``'s value, "keep" (the default) or "system"; a ShadeError names any other."""
    chosen = environ.get(OPT_OUT, "keep").strip().lower()
    if chosen not in ("keep", "system"):
        raise ShadeError(f"{OPT_OUT}={environ[OPT_OUT]!r}: expected 'keep' (the default) or 'system'")
    return chosen


def left_alone_because(environ: Mapping[str, str], libc_name: str) -> str | None:
    """Why the heap is left as glibc sets it, or None where shade sets it."""
    if choice(environ) == "system":
        return f"{OPT_OUT}=system"
    if libc_name != "glibc":
        return f"not glibc: {libc_name or 'unknown C library'}"
    chosen = [name for name in USER_SETTINGS if name in environ]
    if "glibc.malloc." in environ.get("GLIBC_TUNABLES", ""):
        chosen.append("GLIBC_TUNABLES")
    if chosen:
        return f"set by the environment: {', '.join(chosen)}"
    return None
