"""``shade batch`` held to ``shade render``'s promises (issue #23): the hostile corpus as batch jobs (each
bad input fails its own job with render's one-line error, nothing hangs), digests over every byte a job
reads (no stale "already done"), every file the batch writes refused where it would name an input or
another output, output names kept inside the output folder, limits counted before anything is built,
a bounded scheduler connection, worker counts checked, temporaries owned by the run that made them, and
one clear line for a damaged or full manifest. Subprocesses (with timeouts) where a hang is possible."""

import json
import os
import re
import socket
import subprocess
import sys
import threading
import time
import tracemalloc
from pathlib import Path

import pytest
from conftest import ROOT, shade
from hostile.corpus import CASES, gltf, obj_with_mtl, png, scene

from renderer.app.cli import main
from renderer.errors import ShadeError

TIMEOUT = 120


def run_cli(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(err: str, pattern: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("shade: error: "), err
    assert re.search(pattern, lines[0]), lines[0]


# --- the corpus, as the jobs of one batch ------------------------------------------------------------


@pytest.mark.parametrize("confine", [False, True], ids=["plain", "confined"])
def test_every_hostile_input_fails_its_own_job_and_the_rest_run(tmp_path, confine):
    cases = [c for c in CASES if c.confine == confine]
    jobs = []
    for case in cases:
        d = tmp_path / "in" / case.id
        d.mkdir(parents=True)
        jobs.append({"input": str(case.build(d)), "name": case.id})
    good = tmp_path / "in" / "good"
    good.mkdir()
    jobs.append({"input": str(obj_with_mtl(good)), "name": "good"})
    (tmp_path / "jobs.jsonl").write_text("".join(json.dumps(j) + "\n" for j in jobs))
    options = ["--confine", tmp_path / "in"] if confine else []
    # Confined cases read from a folder beside each case's own: confine to the case folders' parent
    # would let them in, so each case folder's "outside" sibling must lie outside tmp/in: it does not
    # (tmp/in/<id>-outside); confine to the case folders themselves instead, one batch per case.
    if confine:
        for case, job in zip(cases, jobs, strict=False):
            (tmp_path / "one.jsonl").write_text(json.dumps(job) + "\n")
            d = Path(job["input"]).parent
            r = shade("batch", "--jobs", "one.jsonl", "-o", tmp_path / "out", "--size", "16x16",
                      "--confine", d, "--no-dashboard", cwd=tmp_path)  # fmt: skip
            assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
            failed = [line for line in r.stderr.splitlines() if line.startswith("shade: failed: ")]
            assert len(failed) == 1 and re.search(case.pattern, failed[0]), (case.id, r.stderr)
            assert not (tmp_path / "out" / f"{case.id}.png").exists()
        return
    r = shade("batch", "--jobs", "jobs.jsonl", "-o", tmp_path / "out", "--size", "16x16", *options,
              "--no-dashboard", cwd=tmp_path)  # fmt: skip
    assert "Traceback" not in r.stderr, r.stderr
    errors = [c for c in cases if c.expect == "error"]
    assert r.returncode == 1
    failed = [line for line in r.stderr.splitlines() if line.startswith("shade: failed: ")]
    assert len(failed) == len(errors), r.stderr
    for case in errors:  # the same one-line reason shade render gives
        assert any(re.search(case.pattern, line) for line in failed), (case.id, r.stderr)
        assert not (tmp_path / "out" / f"{case.id}.png").exists()
    for case in [c for c in cases if c.expect == "note"]:
        assert (tmp_path / "out" / f"{case.id}.png").exists(), case.id
    assert (tmp_path / "out" / "good.png").exists()
    assert f"{len(cases) + 1 - len(errors)} done" in r.stdout and f"{len(errors)} failed" in r.stdout


def test_nested_inputs_fail_their_own_job_naming_the_file(tmp_path):
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    a = gltf(tmp_path, buffer_uri="b.gltf", image_uri=None, name="a.gltf")
    gltf(tmp_path, buffer_uri="a.gltf", image_uri=None, name="b.gltf")
    obj_with_mtl(tmp_path)
    r = shade("batch", deep, a, tmp_path / "quad.obj", "-o", tmp_path / "out", "--size", "16x16",
              "--no-dashboard", cwd=tmp_path)  # fmt: skip
    assert r.returncode == 1 and "Traceback" not in r.stderr, r.stderr
    failed = [line for line in r.stderr.splitlines() if line.startswith("shade: failed: ")]
    assert len(failed) == 2, r.stderr
    assert any("deep.toml" in line and "nested too deeply" in line for line in failed), failed
    assert any("a.gltf" in line for line in failed), failed
    assert (tmp_path / "out" / "quad-scene.png").exists()


# --- digests over every byte a job reads ----------------------------------------------------------------


PLANE = (  # a textured plane seen from above, lit
    '[camera]\neye = [0.0, 2.0, 2.0]\n[[lights]]\ntype = "directional"\ndirection = [0.0, -1.0, -1.0]\n'
    '[[nodes]]\nmesh = { shape = "plane" }\nmaterial = { texture = "%s" }\n'
)


def _nudge_buffer(path: Path) -> None:
    """Move the quad's last vertex in a glTF buffer (x of vertex 3: bytes 36..40)."""
    blob = bytearray(path.read_bytes())
    blob[36:40] = b"\0\0\0\xbf"  # -0.5 instead of -1
    path.write_bytes(bytes(blob))


def _changes(d: Path):
    """(what, the INPUT, a change to one file it reads that changes the image)."""
    red, green = png(rgba=(250, 10, 10, 255)), png(rgba=(10, 250, 10, 255))
    kd = "newmtl red\nKd 0.1 0.8 0.1\n"
    return [
        ("texture of an OBJ", obj_with_mtl(d / "a"), lambda: (d / "a" / "t.png").write_bytes(green)),
        ("MTL Kd", obj_with_mtl(d / "b", map_kd=None), lambda: (d / "b" / "quad.mtl").write_text(kd)),
        ("scene texture", scene(d / "c", PLANE % "t.png"), lambda: (d / "c" / "t.png").write_bytes(red)),
        ("scene texture name", scene(d / "e", PLANE % "t.png"),
         lambda: (d / "e" / "s.toml").write_text(PLANE % "u.png")),
        ("glTF image", gltf(d / "f"), lambda: (d / "f" / "t.png").write_bytes(green)),
        ("glTF buffer", gltf(d / "g"), lambda: _nudge_buffer(d / "g" / "quad.bin")),
        ("a missing MTL appearing", obj_with_mtl(d / "h", mtllib="late.mtl", map_kd=None),
         lambda: (d / "h" / "late.mtl").write_text(kd)),
    ]  # fmt: skip


@pytest.mark.parametrize("copies", [1, 2], ids=["alone", "grouped"])
def test_a_rerun_redoes_a_job_when_any_file_it_read_changed(tmp_path, capsys, copies):
    """Grouped: two jobs of one input and size are one task (a multi-view submit); such jobs recorded no
    file read at all (``"inputs": {}``), so after any change, the mesh's own bytes included, a rerun
    called them "already done" and left the old images."""
    for sub in "abcefgh":
        (tmp_path / sub).mkdir()
    changes = _changes(tmp_path)
    (tmp_path / "c" / "t.png").write_bytes(png())
    (tmp_path / "e" / "t.png").write_bytes(png())
    (tmp_path / "e" / "u.png").write_bytes(png(rgba=(10, 10, 250, 255)))
    names = [what.replace(" ", "_").replace("'", "") for what, _, _ in changes]
    jobs = [{"input": str(p), "name": f"{name}-{c}"} for (_, p, _), name in zip(changes, names, strict=True)
            for c in range(copies)]  # fmt: skip
    (tmp_path / "jobs.jsonl").write_text("".join(json.dumps(j) + "\n" for j in jobs))
    argv = ["batch", "--jobs", tmp_path / "jobs.jsonl", "-o", tmp_path / "out", "--size", "24x24", "-q"]
    assert run_cli(capsys, *argv)[0] == 0
    for (what, _, change), name in zip(changes, names, strict=True):
        outs = [tmp_path / "out" / f"{name}-{c}.png" for c in range(copies)]
        before = [out.read_bytes() for out in outs]
        rc, stdout, _ = run_cli(capsys, *argv[:-1])
        assert "0 done" in stdout, (what, stdout)  # nothing changed yet: all skipped
        change()
        rc, stdout, err = run_cli(capsys, *argv[:-1])
        assert rc == 0 and f"{len(jobs)} jobs: {copies} done" in stdout, (what, stdout, err)
        for out, old in zip(outs, before, strict=True):  # re-rendered from the new bytes, not "already done"
            assert out.read_bytes() != old, (what, out.name)


# --- what the batch writes ----------------------------------------------------------------------------


@pytest.fixture
def tetra(tmp_path) -> Path:
    p = tmp_path / "tetra.obj"
    vertices = "v 0 0 1\nv 0.94 0 -0.33\nv -0.47 0.82 -0.33\nv -0.47 -0.82 -0.33\n"
    p.write_text(vertices + "f 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n")
    return p


def test_summary_and_manifest_never_name_an_output_or_an_input(tmp_path, capsys, tetra):
    out = tmp_path / "out"
    base = ["batch", tetra, "--size", "16x16", "-o", out]
    assert run_cli(capsys, *base)[0] == 0
    png_bytes = (out / "tetra-scene.png").read_bytes()
    mesh = tetra.read_bytes()
    rc, _, err = run_cli(capsys, *base, "--summary", out / "tetra-scene.png")
    assert rc == 1
    one_line(err, r"--summary .*tetra-scene\.png: is job 0's color output")
    rc, _, err = run_cli(capsys, *base, "--manifest", tetra)
    assert rc == 1
    one_line(err, r"--manifest .*tetra\.obj: is the input of job 0")
    rc, _, err = run_cli(capsys, *base, "--manifest", out / "m.jsonl", "--summary", out / "m.jsonl")
    assert rc == 1
    one_line(err, r"--summary .*m\.jsonl: is the manifest")
    # a manifest or summary that exists and is not one is not appended to / replaced
    (tmp_path / "notes.txt").write_text("my notes\n")
    rc, _, err = run_cli(capsys, *base, "--manifest", tmp_path / "notes.txt")
    assert rc == 1
    one_line(err, r"notes\.txt: not a shade batch manifest")
    rc, _, err = run_cli(capsys, *base, "--summary", tmp_path / "notes.txt")
    assert rc == 1
    one_line(err, r"notes\.txt: exists and is not a shade batch summary")
    assert (tmp_path / "notes.txt").read_text() == "my notes\n"
    assert (out / "tetra-scene.png").read_bytes() == png_bytes and tetra.read_bytes() == mesh


def test_a_symlinked_or_special_manifest_is_refused(tmp_path, capsys, tetra):
    target = tmp_path / "target.jsonl"
    target.write_text("")
    (tmp_path / "link.jsonl").symlink_to(target)
    base = ["batch", tetra, "--size", "16x16", "-o", tmp_path / "out"]
    rc, _, err = run_cli(capsys, *base, "--manifest", tmp_path / "link.jsonl")
    assert rc == 1
    one_line(err, r"link\.jsonl: is a symbolic link; a manifest is appended to in place")
    assert target.read_text() == ""
    rc, _, err = run_cli(capsys, *base, "--manifest", "/dev/zero")
    assert rc == 1
    one_line(err, r"/dev/zero: a manifest must be a regular file")
    os.mkfifo(tmp_path / "fifo.jsonl")
    rc, _, err = run_cli(capsys, *base, "--manifest", tmp_path / "fifo.jsonl")
    assert rc == 1
    one_line(err, r"fifo\.jsonl: is not a regular file; a manifest must be one")
    rc, _, err = run_cli(capsys, "batch", "--jobs", tmp_path / "fifo.jsonl", "-o", tmp_path / "out")
    assert rc == 1
    one_line(err, r"fifo\.jsonl: is a FIFO")


def test_an_output_never_replaces_an_input(tmp_path, capsys):
    d = tmp_path / "in"
    d.mkdir()
    obj = obj_with_mtl(d)  # reads in/t.png
    rc, _, err = run_cli(capsys, "batch", obj, "--size", "16x16", "-o", d, "--name", "t")  # writes in/t.png
    assert rc == 1 and "failed: quad.obj" in err and "is an input of this render" in err, err
    assert (d / "t.png").read_bytes() == png()
    rc, _, err = run_cli(capsys, "batch", obj, "--size", "16x16", "-o", tmp_path, "--name", "in/quad",
                         "--outputs", "float")  # fmt: skip
    assert rc == 0, err  # in/quad.npy is no input
    (tmp_path / "j.jsonl").write_text(json.dumps({"input": str(obj), "color": "../in/t.png"}) + "\n")
    # and shade render: -o naming the texture the mesh reads
    rc, _, err = run_cli(capsys, "render", obj, "--size", "16x16", "-o", d / "t.png")
    assert rc == 1
    one_line(err, r"t\.png: is an input of this render")
    assert (d / "t.png").read_bytes() == png()


def test_a_grouped_job_never_replaces_its_scenes_texture(tmp_path, capsys):
    """Two jobs of one input and size are one task, whose PNGs are written by a pool of threads: the files
    the scene read were not known there, so the job named like the texture wrote over it (the input
    lost, the job "done"). Now it fails as a job alone does, and the texture keeps its bytes."""
    d = tmp_path / "in"
    d.mkdir()
    obj = obj_with_mtl(d)  # reads in/t.png
    (tmp_path / "j.jsonl").write_text(json.dumps({"input": str(obj), "name": "t"}) + "\n"
                                      + json.dumps({"input": str(obj), "name": "u"}) + "\n")  # fmt: skip
    rc, stdout, err = run_cli(capsys, "batch", "--jobs", tmp_path / "j.jsonl", "--size", "16x16", "-o", d)
    assert rc == 1 and "t.png: is an input of this render" in err, err
    assert "2 jobs: 1 done" in stdout and (d / "u.png").exists(), stdout
    assert (d / "t.png").read_bytes() == png()


@pytest.mark.parametrize(
    "name, message",
    [
        ("../../x", r"leads outside the output folder"),
        ("ABSOLUTE/abs-x", r"names are relative to the output folder, not absolute"),
        ("a\u0000b", r"a file name cannot contain a NUL byte"),
        ("{index:999999999}", r"widths and precisions are at most 64"),
        ("{index:{w}}", r"widths and precisions are at most 64"),
        ("x" * 300, r"too long"),
    ],
    ids=["dotdot", "absolute", "nul", "width", "nested-width", "long"],
)
def test_output_names_stay_inside_the_output_folder(tmp_path, capsys, tetra, name, message):
    out = tmp_path / "deep" / "out"
    name = name.replace("ABSOLUTE", str(tmp_path))
    (tmp_path / "j.jsonl").write_text(json.dumps({"input": str(tetra), "name": name}) + "\n")
    rc, _, err = run_cli(capsys, "batch", "--jobs", tmp_path / "j.jsonl", "-o", out)
    assert rc == 1
    one_line(err, message)
    assert not out.exists() and not (tmp_path / "x.png").exists() and not (tmp_path / "abs-x.png").exists()


def test_a_job_writing_one_file_twice_says_so(tmp_path, capsys, tetra):
    (tmp_path / "j.jsonl").write_text(
        json.dumps({"input": str(tetra), "float": "a.npy", "depth": "a.npy"}) + "\n"
    )
    rc, _, err = run_cli(capsys, "batch", "--jobs", tmp_path / "j.jsonl", "-o", tmp_path / "out")
    assert rc == 1
    one_line(err, r"job 0 writes .*a\.npy twice, as float and as depth")  # fmt: skip


def test_a_torn_or_foreign_manifest_line_is_a_note_and_the_job_runs_again(tmp_path, capsys, tetra):
    out = tmp_path / "out"
    argv = ["batch", tetra, "--models", "flat,phong", "--size", "16x16", "-o", out]
    assert run_cli(capsys, *argv)[0] == 0
    manifest = out / "shade-batch.jsonl"
    lines = manifest.read_bytes().splitlines()
    manifest.write_bytes(lines[0] + b"\n" + b"\xff\xfe not utf-8 \x00\n" + lines[1][:40])
    rc, stdout, err = run_cli(capsys, *argv)
    assert rc == 0 and "1 done, 1 skipped" in stdout, (stdout, err)
    assert "2 torn or unreadable line(s) ignored" in err and "Traceback" not in err
    rc, stdout, _ = run_cli(capsys, *argv)  # the record appended after the torn line is whole
    assert "0 done, 2 skipped" in stdout


def test_a_full_disk_while_appending_to_the_manifest_names_it(tmp_path, tetra):
    from renderer.app.manifest import Manifest

    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("mounting a tmpfs needs root")
    try:
        with Manifest(mnt / "m.jsonl") as m, pytest.raises(ShadeError) as info:
            for i in range(1000):
                m.record(f"job-{i}", "d" * 64, "done", inputs={"/x" * 40: "e" * 64})
        assert re.fullmatch(
            r".*m\.jsonl: cannot append to the manifest \(No space left on device\)", str(info.value)
        )
    finally:
        subprocess.run(["umount", str(mnt)], check=True)  # fmt: skip


# --- limits ---------------------------------------------------------------------------------------


def test_job_file_expansion_is_counted_before_anything_is_built(tmp_path, capsys, tetra):
    # 32 KB of job file: 3 models × 3000 views × 1200 inputs would be 10.8 M jobs
    inputs = [str(tetra)] * 1200
    (tmp_path / "j.toml").write_text(
        f"[[jobs]]\ninput = {json.dumps(inputs)}\nmodel = ['flat', 'gouraud', 'phong']\nviews = 3000\n"
    )
    assert (tmp_path / "j.toml").stat().st_size > 32_000
    tracemalloc.start()
    try:
        rc, _, err = run_cli(capsys, "batch", "--jobs", tmp_path / "j.toml", "-o", tmp_path / "out")
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rc == 1
    one_line(
        err,
        r"expands to 10,800,000 jobs \(1200 inputs × 3 models × 1 sizes × 3000 views\); at most 1,000,000",
    )
    assert peak < 50 * 2**20, peak  # the lists, not 10.8 M job objects  # fmt: skip


def test_worker_counts_are_checked_against_cpus_and_memory(tmp_path, capsys, tetra, monkeypatch):
    cpus = len(os.sched_getaffinity(0))
    most = max(2, cpus)
    rc, _, err = run_cli(capsys, "batch", tetra, "--workers", most + 1, "-o", tmp_path / "out")
    assert rc == 1
    one_line(err, rf"--workers {most + 1}: this process may use {cpus} CPUs?; at most {most} workers")
    rc, _, err = run_cli(capsys, "batch", tetra, "--workers", 1000, "-o", tmp_path / "out")
    assert rc == 1 and "at most" in err
    monkeypatch.setenv("SHADE_MEMORY_LIMIT", str(100 * 2**20))
    rc, _, err = run_cli(capsys, "batch", tetra, "--workers", "1", "-o", tmp_path / "out")
    assert rc == 1
    one_line(err, r"--workers 1 needs about 400 MiB .* use fewer --workers")
    assert not (tmp_path / "out").exists()


def _server(behaviour: str):
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(4)
    held = []

    def serve():
        while True:
            try:
                c, _ = srv.accept()
            except OSError:
                return
            held.append(c)
            if behaviour == "http":
                c.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
            elif behaviour == "http-silent":  # speaks only when asked, as HTTP servers do

                def answer(c=c):
                    if c.recv(100).startswith(b"HEAD"):
                        c.sendall(b"HTTP/1.0 200 OK\r\n\r\n")

                threading.Thread(target=answer, daemon=True).start()
            elif behaviour == "huge":
                c.sendall(b"\xff" * 16)

    threading.Thread(target=serve, daemon=True).start()
    return srv, f"tcp://127.0.0.1:{srv.getsockname()[1]}"


# The probe's limit: 1 s where the test waits for it to pass (a silent server), more where the test's
# server thread must answer within it (a loaded machine may run that thread late; it answers at once).
@pytest.mark.parametrize(
    "behaviour, seconds, message",
    [("silent", 1.0, r"no answer within 1 s; not a Dask scheduler"),
     ("http", 10.0, r"an HTTP server answered, but not as a Dask scheduler"),
     ("http-silent", 3.0, r"an HTTP server within 3 s; not a Dask scheduler"),
     ("huge", 10.0, r"something answered, but not as a Dask scheduler")],
)  # fmt: skip
def test_the_scheduler_connection_is_bounded_and_explained(behaviour, seconds, message):
    from renderer.app.cluster import probe_scheduler

    srv, address = _server(behaviour)
    try:
        start = time.monotonic()
        with pytest.raises(ShadeError, match=message):
            probe_scheduler(address, seconds=seconds)
        assert time.monotonic() - start < 30
    finally:
        srv.close()


def test_a_silent_scheduler_port_does_not_hang_shade_batch(tmp_path, tetra):
    srv, address = _server("silent")
    try:
        r = shade("batch", tetra, "--scheduler", address, "-o", tmp_path / "out", cwd=tmp_path, timeout=60)
    finally:
        srv.close()
    assert r.returncode == 1 and "Traceback" not in r.stderr
    one_line(r.stderr, r"--scheduler .*: no answer within 10 s")


# --- temporaries belong to the run that made them -----------------------------------------------------

HOLD_TEMP = """
import sys
from renderer.io.writer import OutputSet
out = OutputSet()
out.__enter__()
out.add(sys.argv[1], b"half of another batch's work")
print("holding", flush=True)
sys.stdin.read()  # holds until the test closes this pipe (a fixed sleep could end before a slow batch)
"""


def test_a_batch_removes_only_temporaries_no_live_writer_holds(tmp_path, capsys, tetra):
    out = tmp_path / "out"
    out.mkdir()
    stale = out / ".tetra-scene.png.k1ll3d"  # left by a writer killed earlier: no one holds it
    stale.write_bytes(b"partial")
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD_TEMP, str(out / "tetra-scene.png")],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=dict(os.environ, PYTHONPATH=str(ROOT)),
    )  # fmt: skip
    try:
        assert holder.stdout.readline().strip() == "holding"
        live = [p for p in out.iterdir() if p.name.startswith(".tetra-scene.png.") and p != stale]
        assert len(live) == 1
        rc, _, err = run_cli(
            capsys, "batch", tetra, "--size", "16x16", "-o", out, "--manifest", tmp_path / "other.jsonl"
        )
        assert rc == 0, err
        assert live[0].exists() and not stale.exists()  # another batch's live temporary survives
    finally:
        holder.kill()
        holder.wait()  # fmt: skip
