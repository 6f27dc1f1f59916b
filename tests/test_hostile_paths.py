"""Every path a file names, through the one open function (renderer/io/paths.read_input): the hostile
corpus in tests/hostile/corpus.py through ``shade render`` (issue #23). Each case runs in its own
process with a timeout, so a hang fails the test instead of blocking the suite."""

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, python, shade
from hostile.corpus import CASES, obj_with_mtl

TIMEOUT = 60  # seconds; every case ends in about one


def _build(case, tmp_path: Path) -> tuple[Path, Path]:
    d = tmp_path / "in"
    d.mkdir()
    return d, case.build(d)


@pytest.mark.parametrize("case", CASES, ids=[f"{c.klass}-{c.id}" for c in CASES])
def test_render_refuses_or_notes_each_hostile_path(case, tmp_path):
    d, input_path = _build(case, tmp_path)
    out = tmp_path / "out.png"
    options = ["--confine", d] if case.confine else []
    r = shade("render", input_path, "-o", out, "--size", "16x16", *options, *case.options, cwd=d)
    assert "Traceback" not in r.stderr, r.stderr
    if case.expect == "error":
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 1 and len(lines) == 1 and lines[0].startswith("shade: error: "), r.stderr
        assert re.search(case.pattern, lines[0]), lines[0]
        assert not out.exists()
    else:
        assert r.returncode == 0, r.stderr
        notes = [line for line in r.stderr.splitlines() if line.startswith("shade: note: ")]
        assert any(re.search(case.pattern, n) for n in notes), r.stderr
        assert out.exists()


def test_a_signal_that_trimesh_swallows_still_ends_the_render(tmp_path):
    """trimesh catches BaseException around the reads it makes (an MTL, an image): a SIGTERM delivered
    inside them must still end shade render with 143 and no image (the guard re-raises it; without the
    guard this render exits 0 and writes the image)."""
    obj_with_mtl(tmp_path)
    script = (
        "import os, signal, sys\n"
        "from renderer.io import paths\n"
        "real, sent = paths.read_input, []\n"
        "def hooked(value, *a, **k):\n"
        "    if str(value).endswith('.mtl') and not sent:  # once: trimesh's read, inside its except\n"
        "        sent.append(1)\n"
        "        os.kill(os.getpid(), signal.SIG%s)\n"
        "    return real(value, *a, **k)\n"
        "paths.read_input = hooked\n"
        "from renderer.app.cli import main\n"
        "sys.exit(main(['render', 'quad.obj', '-o', 'out.png', '--size', '16x16']))\n"
    )
    for name, status in (("TERM", 143), ("INT", 130)):
        r = python("-c", script % name, cwd=tmp_path, timeout=TIMEOUT)
        assert r.returncode == status, (name, r.returncode, r.stderr)
        assert not (tmp_path / "out.png").exists()
        assert "Traceback" not in r.stderr


def test_a_fifo_texture_cannot_stall_a_render_that_is_then_signalled(tmp_path):
    """The old hang: a FIFO as an MTL texture blocked inside trimesh and SIGTERM was swallowed. Now the
    render ends on its own; a SIGTERM sent to a render still gives 143."""
    os.mkfifo(tmp_path / "p.png")
    obj_with_mtl(tmp_path, map_kd="p.png")
    r = shade("render", "quad.obj", "-o", "out.png", "--size", "16x16", cwd=tmp_path)
    assert r.returncode == 0 and "p.png: is a FIFO" in r.stderr, r.stderr
    p = subprocess.Popen(
        # Big enough to still be running when the signal comes (a 16x16 render could end within 0.3 s).
        [sys.executable, "-m", "renderer", "render", "quad.obj", "-o", "b.png", "--size", "2048x2048"],
        cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        import time

        time.sleep(0.3)  # somewhere in start-up, imports or the load: wherever, it must end with 143
        assert p.poll() is None, "the render ended before the signal: nothing was tested"
        p.send_signal(signal.SIGTERM)
        _, err = p.communicate(timeout=TIMEOUT)
    finally:
        p.kill()
    assert p.returncode in (143, -signal.SIGTERM), (p.returncode, err)
    assert "Traceback" not in err


SIGNAL_IN_NATIVE_CALLBACKS = """
import os, signal
from renderer.gpu import device, offscreen_render
from renderer.io.writer import Terminated, signal_cleanup

def signalled(real):
    def call(*args):
        os.kill(os.getpid(), signal.SIGTERM)  # arrives while wgpu-native is about to call back into Python
        result = real(*args)
        print("returned", real.__name__)
        return result
    return call

real_adapter = device._vulkan_adapter
device._vulkan_adapter = signalled(real_adapter)
with signal_cleanup():
    try:
        device.get_device()
    except Terminated:
        print("terminated after the device request")
    device._vulkan_adapter = real_adapter
    from wgpu.backends.wgpu_native import GPUBuffer
    from renderer.io.scene_file import load_default_scene

    scene = load_default_scene()
    GPUBuffer.map_async = signalled(GPUBuffer.map_async)  # readback.map_for_read maps with it, then waits
    try:
        offscreen_render.render_array(scene, (8, 8))
    except Terminated:
        print("terminated after the readback")
"""


def test_a_signal_during_the_device_request_or_a_readback_waits_for_it_then_ends_the_command(tmp_path):
    """wgpu-py resolves the device request and a buffer mapping in Python callbacks that wgpu-native calls;
    an exception raised there is "ignored" by cffi (a SIGTERM then ended `shade render` with exit 1 and an
    AssertionError from wgpu-py instead of 143). The signal is held until the call is done, then raised."""
    r = python("-c", SIGNAL_IN_NATIVE_CALLBACKS, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert "Exception ignored" not in r.stderr, r.stderr
    lines = r.stdout.splitlines()
    assert lines == [
        "returned _vulkan_adapter",
        "terminated after the device request",
        "returned map_async",
        "terminated after the readback",
    ], r.stdout


SIGNAL_DURING_TRIMESH_IMPORT = """
import os, signal, sys
from renderer.io import mesh_files
from renderer.io.writer import Terminated, signal_cleanup

class SignalOnImport:  # a SIGTERM arrives while trimesh imports its own modules
    def find_spec(self, name, path=None, target=None):
        if name == "trimesh.base":
            os.kill(os.getpid(), signal.SIGTERM)
        return None

sys.meta_path.insert(0, SignalOnImport())
with signal_cleanup():
    try:
        mesh_files._import_trimesh()
    except Terminated:
        print("terminated after the import")
import trimesh
print("trimesh usable:", trimesh.creation.box().faces.shape)
"""


def test_a_signal_during_trimeshs_import_waits_for_it_then_ends_the_command(tmp_path):
    """trimesh's import catches BaseException around optional imports: a SIGTERM arriving during it was lost
    or broke the import (a TypeError traceback, exit 1). Held, it is raised once the import is done."""
    r = python("-c", SIGNAL_DURING_TRIMESH_IMPORT, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["terminated after the import", "trimesh usable: (12, 3)"], r.stdout


def test_an_accuracy_table_that_is_a_fifo_is_refused(tmp_path):
    os.mkfifo(tmp_path / "t.json")
    r = shade("render", "-o", "out.png", "--size", "16x16", "--error-budget", "0.01", "--accuracy-table",
              "t.json", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.strip().splitlines() == [r.stderr.strip()] and "t.json: is a FIFO" in r.stderr, r.stderr
    assert not (tmp_path / "out.png").exists()


SIGNAL_WHILE_A_WORKER_HOLDS = """
import os, signal, sys, threading, time
from renderer.io import writer

signum = getattr(signal, sys.argv[1])
entered, release, outcome = threading.Event(), threading.Event(), {}

def worker():  # as a PNG pool thread renaming its frame's file
    try:
        with writer.holding_signals():
            entered.set()
            release.wait()
        outcome["worker"] = "returned"
    except BaseException as exc:
        outcome["worker"] = type(exc).__name__

with writer.signal_cleanup():
    t = threading.Thread(target=worker)
    t.start()
    entered.wait()
    try:
        os.kill(os.getpid(), signum)  # arrives in the main thread while the worker holds
        time.sleep(0.3)
        print("main went on while the worker held")
        release.set()
        t.join()
        time.sleep(10)
        print("main was never interrupted")
    except (KeyboardInterrupt, writer.Terminated) as exc:
        print("main:", type(exc).__name__)
    t.join()
print("worker:", outcome["worker"])
"""


@pytest.mark.parametrize("name, raised", [("SIGINT", "KeyboardInterrupt"), ("SIGTERM", "Terminated")])
def test_a_signal_held_by_a_worker_thread_ends_the_main_thread_not_the_worker(tmp_path, name, raised):
    """A PNG pool thread renaming a file holds signals; one that arrives meanwhile is raised when the
    hold ends — in the main thread, which ends the command (130/143). Raised in the worker instead, it
    failed that one frame, main never saw it, and the other workers' removed temporaries made the command
    exit 1 with "cannot write" (seen once in test_view_files under load)."""
    r = python("-c", SIGNAL_WHILE_A_WORKER_HOLDS, name, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        "main went on while the worker held",
        f"main: {raised}",
        "worker: returned",
    ]


FAKE_NATIVE = """
import os

outcome = []


def _signalled(signum, tmp):  # Python whose exceptions are lost: whatever it raises is printed, not raised
    try:
        os.kill(os.getpid(), signum)
        for _ in range(200_000):  # the handler runs between these bytecodes, inside the call
            pass
        outcome.append(f"returned, temporary kept: {os.path.exists(tmp)}")
    except BaseException as exc:
        outcome.append(f"swallowed {type(exc).__name__}")


def buffer_map_callback(signum, tmp):  # as wgpu-native calls wgpu-py's (cffi drops what it raises)
    _signalled(signum, tmp)


class Released:  # as wgpu-py releases an object the main thread drops (Python drops what it raises)
    def __init__(self, signum, tmp):
        self.args = signum, tmp

    def __del__(self):
        _signalled(*self.args)


class Key:  # hashed inside the standard library's weak containers' own code
    def __init__(self, signum, tmp):
        self.args = signum, tmp

    def __hash__(self):
        _signalled(*self.args)
        return 0


def in_a_weak_container(signum, tmp):  # where their removal callbacks run: Python drops what they raise
    import weakref

    weakref.WeakKeyDictionary().setdefault(Key(signum, tmp))
"""

SIGNAL_INSIDE_A_CALLBACK = """
import os, signal, sys, tempfile, time
from renderer.io import writer
import fakenative

writer.NATIVE_CALLBACK_MODULES.append("fakenative")
signum, where = getattr(signal, sys.argv[1]), sys.argv[2]
fd, tmp = tempfile.mkstemp(dir=".")
writer._live.add(tmp)  # a PNG worker's temporary, not yet renamed
with writer.signal_cleanup():
    try:
        if where == "callback":
            fakenative.buffer_map_callback(signum, tmp)
        elif where == "weak container":
            fakenative.in_a_weak_container(signum, tmp)
        else:
            fakenative.Released(signum, tmp)  # dropped at once: __del__ runs here
        # Nothing between the call and the wait: the signal, sent again, may come at any point once the
        # call has returned (a print here, writing and so letting the resending thread run, was one).
        time.sleep(10)
        print(where + ":", *fakenative.outcome)
        print("main was never interrupted")
    except (KeyboardInterrupt, writer.Terminated) as exc:
        print(where + ":", *fakenative.outcome)
        print("main:", type(exc).__name__, "| temporary removed:", not os.path.exists(tmp))
"""


@pytest.mark.parametrize("where", ["callback", "__del__", "weak container"])
@pytest.mark.parametrize("name, raised", [("SIGINT", "KeyboardInterrupt"), ("SIGTERM", "Terminated")])
def test_a_signal_inside_a_callback_or_finalizer_waits_until_it_returns(tmp_path, name, raised, where):
    """wgpu-native runs wgpu-py's callbacks inside calls of the main thread, and wgpu-py releases each
    object in a ``__del__`` wherever the main thread drops it: a signal's exception raised in either was
    dropped after the handler had removed the temporaries, so the command went on and a PNG worker failed
    "cannot write" (exit 1, not 130; CI, test_view_files). The handler now sees the callback or finalizer
    on the stack, defers, and sends the signal again once it has returned. The same inside the standard
    library's weak containers (seen: a SIGTERM in ``WeakKeyDictionary``'s removal callback, dropped, the
    command ran on to exit 0)."""
    (tmp_path / "fakenative.py").write_text(FAKE_NATIVE)
    r = python("-c", SIGNAL_INSIDE_A_CALLBACK, name, where, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert "Exception ignored" not in r.stderr, r.stderr
    assert r.stdout.splitlines() == [
        f"{where}: returned, temporary kept: True",
        f"main: {raised} | temporary removed: True",
    ], r.stdout


SIGNAL_DROPPED_BY_PYTHON = """
import os, signal, sys, tempfile, time, weakref
from renderer.io import writer

signum = getattr(signal, sys.argv[1])
fd, tmp = tempfile.mkstemp(dir=".")
writer._live.add(tmp)


def callback(_):  # a weakref callback the stack does not show as one: Python drops what it raises
    os.kill(os.getpid(), signum)
    for _ in range(200_000):  # the handler runs between these bytecodes, inside the callback
        pass


class Dying:
    pass


with writer.signal_cleanup():
    try:
        thing = Dying()
        ref = weakref.ref(thing, callback)
        del thing  # the callback runs here
        deadline = time.monotonic() + 120  # the signal, sent again, ends this wait (the guard: a hang)
        while time.monotonic() < deadline:
            time.sleep(0.05)
        print("main was never interrupted")
    except (KeyboardInterrupt, writer.Terminated) as exc:
        print("main:", type(exc).__name__, "| temporary removed:", not os.path.exists(tmp))
"""


@pytest.mark.parametrize("name, raised", [("SIGINT", "KeyboardInterrupt"), ("SIGTERM", "Terminated")])
def test_a_signal_whose_exception_python_dropped_is_sent_again(tmp_path, name, raised):
    """The net under the stack's rules: where Python drops the signal's own exception anyway (here a
    weakref callback of the program's own), its unraisable hook sends the signal again, and it ends the
    block — with old code the SIGTERM was printed as "Exception ignored" and the command went on."""
    r = python("-c", SIGNAL_DROPPED_BY_PYTHON, name, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert "Exception ignored" not in r.stderr, r.stderr
    assert r.stdout.splitlines() == [f"main: {raised} | temporary removed: True"], r.stdout


SIGNAL_SWALLOWED_THEN_ANOTHER_ERROR = """
import os, signal, sys, time
from renderer.errors import ShadeError
from renderer.io import writer

signum = getattr(signal, sys.argv[1])
try:
    with writer.signal_cleanup():
        try:  # a library that catches BaseException around its work
            os.kill(os.getpid(), signum)
            time.sleep(10)
        except BaseException:
            pass
        raise ShadeError("x.png: cannot write (No such file or directory)")  # what a removed temporary causes
except (KeyboardInterrupt, writer.Terminated) as exc:
    print("ended by", type(exc).__name__, "| after:", exc.__context__)
except ShadeError as exc:
    print("ended by ShadeError:", exc)
"""


@pytest.mark.parametrize("name, raised", [("SIGINT", "KeyboardInterrupt"), ("SIGTERM", "Terminated")])
def test_a_swallowed_signal_still_ends_the_block_with_its_own_exception(tmp_path, name, raised):
    """Whatever a signal's swallowed exception leads to next (a frame whose temporary the handler removed),
    the outermost block ends with the signal's exception, so the command exits 130/143, not 1."""
    r = python("-c", SIGNAL_SWALLOWED_THEN_ANOTHER_ERROR, name, cwd=tmp_path, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [
        f"ended by {raised} | after: x.png: cannot write (No such file or directory)"
    ], r.stdout
