"""A SIGINT or SIGTERM from outside, midway through ``shade turntable`` and ``shade batch`` (PNG threads
writing beside the rendering, wgpu-py's callbacks and finalizers running in the main thread): the command
ends 130 / 143 with one line, leaves no temporary and only whole files, and the last file is the same
bytes as rendering that frame or job alone. (CI once saw exit 1, "cannot write", from the API's twin of
this: tests/test_view_files.py.)"""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import CHILD_TIMEOUT, MESHES, ROOT
from PIL import Image

from renderer.app.cli import main
from renderer.gpu.offscreen_render import render_display
from renderer.io.image_io import encode_png
from renderer.io.scene_file import load_default_scene
from renderer.scene.orbit import orbit

SIGNALS = [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")]
IDS = ["INT", "TERM"]
# SIGHUP (the terminal or ssh session closed) ended shade at once, its temporaries left behind.
HUP = (signal.SIGHUP, 129, "hung up")


def interrupt_after(argv: list, folder: Path, files: int, signum: int) -> subprocess.CompletedProcess:
    """``shade ARGV`` in a child, sent ``signum`` once ``files`` PNGs are in ``folder`` (however long a
    loaded machine takes to get there: the deadline only stops a hang)."""
    p = subprocess.Popen(
        [sys.executable, "-m", "renderer", *map(str, argv)],
        cwd=folder.parent,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + CHILD_TIMEOUT
    while len(list(folder.glob("*.png"))) < files and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    try:
        assert p.poll() is None, f"ended before the signal: nothing was tested\n{p.communicate()[1]}"
        p.send_signal(signum)
        out, err = p.communicate(timeout=CHILD_TIMEOUT)
    finally:
        p.kill()
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


# `shade ARGV` as a script's `shade ARGV &` starts it: with SIGINT ignored (the shell ignores it for a
# background job, so that a Ctrl-C meant for the foreground leaves the job running), kept through exec.
STARTED_IGNORING_SIGINT = """
import os, signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
os.execv(sys.executable, [sys.executable, "-m", "renderer", *sys.argv[1:]])
"""


def wait_for_files(p: subprocess.Popen, folder: Path, files: int) -> int:
    """How many PNGs are in ``folder`` once there are ``files`` of them or ``p`` has ended (the deadline
    only stops a hang)."""
    deadline = time.monotonic() + CHILD_TIMEOUT
    while len(list(folder.glob("*.png"))) < files and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.05)
    return len(list(folder.glob("*.png")))


def test_a_command_started_with_sigint_ignored_keeps_it_ignored_and_ends_on_sigterm(tmp_path):
    """shade put its own SIGINT handler over the inherited ignore, so the terminal's Ctrl-C for the
    foreground ended a background job (130). Now the SIGINT changes nothing: the turntable goes on
    writing frames; a SIGTERM still ends it, 143, one line, no temporary, whole frames."""
    out = tmp_path / "tt"
    argv = ["turntable", "--frames", 100_000, "--size", "16x16", "-o", out]
    p = subprocess.Popen(
        [sys.executable, "-c", STARTED_IGNORING_SIGINT, *map(str, argv)],
        cwd=tmp_path,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_files(p, out, 5)
        assert p.poll() is None, f"ended before the signal: nothing was tested\n{p.communicate()[1]}"
        p.send_signal(signal.SIGINT)
        after = wait_for_files(p, out, len(list(out.glob("*.png"))) + 20)
        assert p.poll() is None, f"the ignored SIGINT ended it ({p.wait()})\n{p.communicate()[1][-2000:]}"
        p.send_signal(signal.SIGTERM)
        stdout, stderr = p.communicate(timeout=CHILD_TIMEOUT)
    finally:
        p.kill()
    frames = assert_ended_by(subprocess.CompletedProcess(argv, p.returncode, stdout, stderr), 143,
                             "terminated", out)  # fmt: skip
    assert len(frames) >= after, (len(frames), after)


def assert_ended_by(r: subprocess.CompletedProcess, status: int, word: str, folder: Path) -> list[str]:
    """The exit status and one line of the signal, no traceback, no temporary; the PNGs' names, sorted,
    each of them whole."""
    assert r.returncode == status, r.stderr[-3000:]
    assert "Traceback" not in r.stderr and "Exception ignored" not in r.stderr, r.stderr[-3000:]
    assert r.stderr.strip().splitlines()[-1] == f"shade: {word}; nothing half-written", r.stderr[-3000:]
    names = sorted(p.name for p in folder.iterdir())
    assert not [n for n in names if n.startswith(".")], names  # no temporary left
    pngs = [n for n in names if n.endswith(".png")]
    for name in pngs:
        with Image.open(folder / name) as image:
            image.load()  # whole: a frame being written when the signal came is there whole or not at all
    return pngs


@pytest.mark.parametrize("signum, status, word", [*SIGNALS, HUP], ids=[*IDS, "HUP"])
def test_a_signal_midway_through_a_turntable_leaves_whole_frames(tmp_path, signum, status, word):
    out = tmp_path / "tt"
    r = interrupt_after(["turntable", "--frames", 100_000, "--size", "64x64", "-o", out], out, 10, signum)
    frames = assert_ended_by(r, status, word, out)
    assert len(frames) >= 10 and all(n.startswith("frame_") for n in frames), frames
    last = int(frames[-1].removeprefix("frame_").removesuffix(".png"))
    scene = load_default_scene()
    camera = orbit(scene.camera, 360.0 * last / 100_000, 0.0)
    reference = encode_png(render_display(dataclasses.replace(scene, camera=camera), (64, 64))[..., :3])
    assert (out / frames[-1]).read_bytes() == reference


@pytest.mark.parametrize("signum, status, word", SIGNALS, ids=IDS)
def test_a_signal_midway_through_a_batch_leaves_whole_outputs_and_manifest_lines(
    tmp_path, signum, status, word
):
    from renderer.app.cli import batch, build_parser

    out = tmp_path / "out"
    argv = ["batch", MESHES / "spot.obj", "--views", 3600, "--size", "16x16", "-o", out]
    # 40 PNGs: at least two groups of 16 jobs (one multi-view submit each) done and in the manifest.
    r = interrupt_after(argv, out, 40, signum)
    pngs = assert_ended_by(r, status, word, out)
    assert len(pngs) >= 40, pngs
    lines = (out / "shade-batch.jsonl").read_text().splitlines()
    records = [json.loads(line) for line in lines]  # every line whole: one write each
    done = {Path(p).name for rec in records if rec["status"] == "done" for p in rec["outputs"]}
    assert done == set(pngs), (sorted(done - set(pngs)), sorted(set(pngs) - done))  # exactly what is there
    # The last output is the same bytes as `shade render` of its job alone.
    jobs = batch.build_jobs(build_parser().parse_args([str(a) for a in argv]))[0]
    job = next(j for j in jobs if Path(j.outputs["color"]).name == pngs[-1])
    ref = tmp_path / "ref.png"
    view = f"{job.view[0]!r},{job.view[1]!r}"
    assert (
        main(["render", str(MESHES / "spot.obj"), "-o", str(ref), "-q", "--size", "16x16", "--view", view])
        == 0
    )
    assert (out / pngs[-1]).read_bytes() == ref.read_bytes()


SIGNAL_MIDWAY_THROUGH_A_GROUP = """
import itertools, os, signal, sys
from renderer.io import image_io

signum, after, save = getattr(signal, sys.argv[1]), int(sys.argv[2]), image_io.save_png_8bit
# One count for the four PNG threads: next() on it is one step under the GIL. An append then len() was
# two: a thread could append the 20th, another the 21st, both then see 21 and no signal ever came.
saved = itertools.count(1)

def save_then_signal(*args, **kwargs):  # in a PNG thread of a group: the signal once `after` are in place
    save(*args, **kwargs)
    if next(saved) == after:
        os.kill(os.getpid(), signum)

image_io.save_png_8bit = save_then_signal
sys.argv = ["shade", *sys.argv[3:]]
from renderer.app.start import main
main()
"""


@pytest.mark.parametrize("signum, status, word", SIGNALS, ids=IDS)
def test_a_batch_interrupted_midway_through_a_group_records_every_job_it_wrote(
    tmp_path, capsys, signum, status, word
):
    """Jobs of one scene and size run as one task of 16 (one multi-view submit); a signal while its PNGs
    were being written left those files in place but recorded none of them (the task never returned), so
    the manifest said less than was done and a resumed batch redid them. Now the manifest names exactly
    the PNGs there, and the resumed batch does only the rest, ending with the files of an uninterrupted
    batch, byte for byte."""
    out, argv = tmp_path / "out", ["batch", MESHES / "spot.obj", "--views", 40, "--size", "16x16"]
    child = [sys.executable, "-c", SIGNAL_MIDWAY_THROUGH_A_GROUP, signum.name, 20, *argv, "-o", out]
    r = subprocess.run(list(map(str, child)), capture_output=True, text=True, timeout=CHILD_TIMEOUT,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)))  # fmt: skip
    pngs = assert_ended_by(r, status, word, out)
    assert len(pngs) >= 20, pngs  # 16 of the first group, at least 4 of the second
    records = [json.loads(line) for line in (out / "shade-batch.jsonl").read_text().splitlines()]
    done = {Path(p).name for rec in records if rec["status"] == "done" for p in rec["outputs"]}
    assert done == set(pngs), (sorted(set(pngs) - done), sorted(done - set(pngs)))
    assert main([*map(str, argv), "-o", str(out)]) == 0  # resumed
    assert f"40 jobs: {40 - len(pngs)} done, {len(pngs)} skipped" in capsys.readouterr().out
    assert main([*map(str, argv), "-o", str(tmp_path / "whole")]) == 0  # uninterrupted
    names = sorted(p.name for p in (tmp_path / "whole").glob("*.png"))
    assert len(names) == 40 and sorted(p.name for p in out.glob("*.png")) == names
    assert [(out / n).read_bytes() for n in names] == [(tmp_path / "whole" / n).read_bytes() for n in names]


CTRL_C_AT = """
import atexit, os, signal, sys
when = sys.argv[2]
# As a terminal starts shade. A suite run as a background job (`cmd &` in a script) hands its children
# SIGINT ignored, and Python then installs no KeyboardInterrupt handler of its own.
signal.signal(signal.SIGINT, signal.default_int_handler)

class SignalOnImport:  # a Ctrl-C while the command line's modules (NumPy among them) are imported
    def find_spec(self, name, path=None, target=None):
        if name == "renderer.app.cli" and when == "import":
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, SignalOnImport())
if when == "teardown":  # a Ctrl-C once the command has finished, in an atexit handler
    atexit.register(lambda: print("atexit ran:", os.kill(os.getpid(), signal.SIGINT)))
sys.argv = ["shade", "render", "--size", "16x16", "-q", "-o", sys.argv[1]]
from renderer.app.start import main
main()
"""


def test_a_ctrl_c_before_the_command_or_after_it_is_one_line_not_a_traceback(tmp_path):
    """Before the command's handlers are set (Python's own KeyboardInterrupt, during the imports) it
    printed a 20-line traceback; now it is the command's line and 130, with nothing written. After the
    command has finished (the teardown's atexit handlers) it changes nothing: status 0, the image whole."""
    out = tmp_path / "a.png"
    r = subprocess.run([sys.executable, "-c", CTRL_C_AT, out, "import"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=CHILD_TIMEOUT)  # fmt: skip
    assert (r.returncode, r.stderr) == (130, "shade: interrupted; nothing half-written\n"), r.stderr[-2000:]
    assert not out.exists()
    r = subprocess.run([sys.executable, "-c", CTRL_C_AT, out, "teardown"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(ROOT)), timeout=CHILD_TIMEOUT)  # fmt: skip
    assert (r.returncode, r.stderr, r.stdout) == (0, "", "atexit ran: None\n"), r.stderr[-2000:]
    with Image.open(out) as image:
        assert image.size == (16, 16)


SIGNAL_AS_A_GPU_OBJECT_IS_MADE = """
import os, signal, sys
from wgpu import _classes

signum, make = getattr(signal, sys.argv[2]), _classes.GPUObjectBase.__init__

def cut_short(self, *args, **kwargs):  # the signal arrives as wgpu-py begins to make a render pass encoder
    if type(self).__name__ == "GPURenderPassEncoder":
        os.kill(os.getpid(), signum)
    make(self, *args, **kwargs)

_classes.GPUObjectBase.__init__ = cut_short
sys.argv = ["shade", "render", "--size", "16x16", "-o", sys.argv[1]]
from renderer.app.start import main
main()
"""


@pytest.mark.parametrize("signum, status, word", SIGNALS, ids=IDS)
def test_a_signal_that_cuts_a_gpu_objects_making_short_is_still_one_line(tmp_path, signum, status, word):
    """The half-made object (no ``_internal``) fails in wgpu-py's ``__del__`` when the exception is freed;
    Python printed that with a traceback after the command's line (seen once in 16 hammered runs of the
    batch test above, SIGTERM)."""
    out = tmp_path / "a.png"
    r = subprocess.run([sys.executable, "-c", SIGNAL_AS_A_GPU_OBJECT_IS_MADE, out, signum.name],
                       capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                       timeout=CHILD_TIMEOUT)  # fmt: skip
    assert (r.returncode, r.stderr) == (status, f"shade: {word}; nothing half-written\n"), r.stderr[-2000:]
    assert not out.exists()


def test_a_hangup_that_was_ignored_stays_ignored():
    """``nohup shade …`` ignores SIGHUP: shade's handlers go over SIGINT and SIGTERM only then."""
    from renderer.io.writer import signal_cleanup

    before = signal.signal(signal.SIGHUP, signal.SIG_IGN)
    try:
        with signal_cleanup():
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
            assert signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        signal.signal(signal.SIGHUP, signal.SIG_DFL)
        with signal_cleanup():
            assert callable(signal.getsignal(signal.SIGHUP))
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_DFL
    finally:
        signal.signal(signal.SIGHUP, before)
