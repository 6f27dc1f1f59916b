"""The C heap shade keeps between frames (renderer/gpu/heap.py): the rules without a GPU, and in child
processes (mallopt is process-wide and cannot be undone) what the setting does to a frame's worth of
allocations freed and made again, that making the device applies it, and that a user's own choice wins."""

import subprocess
import sys
import textwrap

import pytest

from renderer.errors import ShadeError
from renderer.gpu.heap import left_alone_because

GLIBC = "glibc"


def test_the_rules():
    assert left_alone_because({}, GLIBC) is None
    assert left_alone_because({"SHADE_HEAP": "keep"}, GLIBC) is None
    assert left_alone_because({"SHADE_HEAP": " System "}, GLIBC) == "SHADE_HEAP=system"
    assert left_alone_because({}, "") == "not glibc: unknown C library"
    assert left_alone_because({}, "musl") == "not glibc: musl"
    assert "MALLOC_ARENA_MAX" in left_alone_because({"MALLOC_ARENA_MAX": "2"}, GLIBC)
    assert "MALLOC_TRIM_THRESHOLD_" in left_alone_because({"MALLOC_TRIM_THRESHOLD_": "0"}, GLIBC)
    tunables = {"GLIBC_TUNABLES": "glibc.malloc.trim_threshold=1"}
    assert "GLIBC_TUNABLES" in left_alone_because(tunables, GLIBC)
    assert left_alone_because({"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX"}, GLIBC) is None


def test_an_unknown_choice_is_refused_by_name():
    with pytest.raises(ShadeError, match=r"SHADE_HEAP='fast': expected 'keep' \(the default\) or 'system'"):
        left_alone_because({"SHADE_HEAP": "fast"}, GLIBC)


# A "frame": 400 blocks of 100 kB (below every mmap threshold) and 16 of 4 MiB made, written and freed;
# the minor page faults of five such frames after a first one, per frame.
FRAMES = """
import ctypes, resource
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
def frame():
    blocks = [(libc.malloc(s), s) for s in [100_000] * 400 + [4 << 20] * 16]
    for p, s in blocks:
        ctypes.memset(p, 1, s)
    for p, _ in blocks:
        libc.free(p)
frame()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(5):
    frame()
print((resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / 5)
"""
PAGES = (400 * 100_000 + 16 * (4 << 20)) // 4096  # a frame's pages: 26,149


def child(code: str, **env: str) -> list[str]:
    import os

    environ = {k: v for k, v in os.environ.items() if not k.startswith(("MALLOC_", "SHADE_HEAP"))}
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**environ, **env},
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.split("\n")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_a_kept_heap_faults_nothing_in_again_where_glibc_faults_every_page():
    apply = "from renderer.gpu.heap import keep_heap\nprint(keep_heap())\n"
    how, kept, _ = child(apply + FRAMES)
    assert how == "kept: trim threshold 256 MiB, mmap threshold 32 MiB"
    assert float(kept) < 0.01 * PAGES
    how, system, _ = child(apply + FRAMES, SHADE_HEAP="system")
    assert how == "glibc's defaults (SHADE_HEAP=system)"
    assert float(system) > 0.5 * PAGES  # the control: glibc's defaults give the pages back every frame


def test_making_the_device_keeps_the_heap_unless_the_user_chose():
    code = """
    from renderer.gpu import heap
    from renderer.gpu.device import get_device
    get_device()
    print(heap.describe())
    """
    assert child(code)[0] == "kept: trim threshold 256 MiB, mmap threshold 32 MiB"
    chosen = child(code, MALLOC_ARENA_MAX="2")[0]
    assert chosen == "glibc's defaults (set by the environment: MALLOC_ARENA_MAX)"


def test_an_unknown_choice_ends_a_render_with_one_line(tmp_path):
    import os

    out = tmp_path / "x.png"
    done = subprocess.run(
        [sys.executable, "-m", "renderer", "render", "--size", "8x8", "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "SHADE_HEAP": "fast"},
    )
    assert done.returncode == 1, done.stderr
    assert done.stderr.strip() == "shade: error: SHADE_HEAP='fast': expected 'keep' (the default) or 'system'"
    assert not out.exists()


@pytest.mark.parametrize(
    "argv",
    [["bench", "speed", "--quick"], ["batch", "MESH", "--size", "8x8", "--workers", "1", "-o", "OUT"]],
    ids=["bench-speed", "batch-workers"],
)
def test_an_unknown_choice_ends_a_command_that_starts_children_with_one_line(tmp_path, argv):
    """bench speed's cold starts and a local cluster's workers are shade processes started before this
    one makes its device: each ended on the bad value with a traceback (printed, or in Dask's log)."""
    import os

    from conftest import ROOT

    env = {**os.environ, "SHADE_HEAP": "fast", "PYTHONPATH": str(ROOT)}
    named = {"MESH": str(ROOT / "meshes" / "spot.obj"), "OUT": str(tmp_path / "out")}
    argv = [named.get(a, a) for a in argv]
    done = subprocess.run([sys.executable, "-m", "renderer", *argv], capture_output=True, text=True,
                          timeout=300, cwd=tmp_path, env=env)  # fmt: skip
    expected = "shade: error: SHADE_HEAP='fast': expected 'keep' (the default) or 'system'\n"
    assert (done.returncode, done.stderr) == (1, expected), done.stderr[-3000:]
    assert list(tmp_path.iterdir()) == []  # nothing started, nothing written


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_give_back_returns_what_one_off_work_freed():
    code = """
    import ctypes
    from renderer.gpu import heap
    heap.keep_heap()
    libc = ctypes.CDLL("libc.so.6")
    libc.malloc.restype, libc.malloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    def rss():
        return int(next(l for l in open("/proc/self/status") if l.startswith("VmRSS")).split()[1]) >> 10
    start = rss()
    blocks = [libc.malloc(2048) for _ in range(60_000)]  # 120 MiB of small blocks, written
    for p in blocks:
        ctypes.memset(p, 1, 2048)
    for p in blocks:
        libc.free(p)
    kept = rss()
    heap.give_back()
    print(kept - start, rss() - start)
    """
    kept, after = map(int, child(code)[0].split())
    assert kept > 100  # MiB: freed, but kept for reuse
    assert after < 20  # given back


def test_a_collection_of_many_nodes_gives_the_heap_back(monkeypatch):
    from renderer.gpu import frame, heap
    from renderer.measure.nodes_bench import _Case
    from renderer.scene.scene import Node

    calls = []
    monkeypatch.setattr(heap, "give_back", lambda: calls.append(1))
    monkeypatch.setattr(frame, "GIVE_BACK_AFTER", 9)
    small, large = _Case("8", 8, 0, (16, 16)), _Case("9", 9, 0, (16, 16))
    small.frame()
    assert calls == []
    large.frame()
    large.frame()  # static: nothing collected again
    assert calls == [1]
    first = large.scene.roots[0]
    # A new node: the scene is collected anew.
    large.scene.add(Node("s9", first.mesh, translate=(0.0, 0.0, 0.5), material=first.material))
    stats, _ = large.frame()
    assert stats.draws == 10 and calls == [1]  # but not given back again: only a scene's first collection


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's malloc_trim")
def test_give_back_looks_for_the_c_library_once(monkeypatch):
    """find_library runs ``ldconfig -p`` in a child process: not again at every collection of many nodes."""
    import ctypes.util

    from renderer.gpu import heap

    heap._libc()
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: pytest.fail("looked for libc again"))
    monkeypatch.setitem(heap._state, "how", "kept: as this test says")
    heap.give_back()
    heap.give_back()
