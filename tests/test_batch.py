"""``shade batch`` on a real Dask LocalCluster of 2 worker processes (and in-process): outputs
bit-identical to ``shade render`` of the same job, a worker killed mid-batch, a corrupt input, resuming,
and ``shade bench accuracy --workers`` against a local sweep; plus the job-file parser (no GPU)."""

import csv
import json
import logging
import os
import re
import signal
import socket
import time
import warnings
from pathlib import Path

import numpy as np
import psutil
import pytest
from conftest import MESHES, shade

from renderer.app.cli import main
from renderer.errors import ShadeError

TETRA_OBJ = (
    "v 0 0 1\nv 0.94 0 -0.33\nv -0.47 0.82 -0.33\nv -0.47 -0.82 -0.33\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n"
)
CUBE_OBJ = (
    "v -1 -1 -1\nv 1 -1 -1\nv 1 1 -1\nv -1 1 -1\nv -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n"
    "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 3 4 8 7\nf 2 3 7 6\nf 1 5 8 4\n"
)
SCENE = """\
size = [40, 40]
[camera]
eye = [0.0, 1.0, 5.0]
[[lights]]
type = "point"
position = [2.0, 3.0, 4.0]
[[nodes]]
name = "ball"
mesh = { shape = "icosphere", subdivisions = 2 }
translate = [-0.9, 0.0, 0.0]
[[nodes]]
name = "box"
mesh = "cube.obj"
scale = [0.5, 0.5, 0.5]
translate = [1.0, 0.0, 0.0]
rotate = [20.0, 30.0, 0.0]
"""


def write_inputs(folder: Path) -> dict[str, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cube.obj").write_text(CUBE_OBJ)
    (folder / "tetra.obj").write_text(TETRA_OBJ)
    (folder / "scene.toml").write_text(SCENE)
    (folder / "corrupt.obj").write_bytes(b"v 0 0 0\nv 1 nan 0\nf 1 2 3 9\n\x00\xff garbage")
    return {p.stem: p for p in folder.iterdir()}


def dask_children() -> list[psutil.Process]:
    """This test process's descendants that are still running (Dask's workers and nannies). The stdlib's
    multiprocessing resource tracker is not one: it lives as long as this process, by design."""
    out = []
    for p in psutil.Process().children(recursive=True):
        try:
            if p.status() != psutil.STATUS_ZOMBIE and "resource_tracker" not in " ".join(p.cmdline()):
                out.append(p)
        except psutil.NoSuchProcess:
            pass
    return out


def assert_no_leaked_processes(before: frozenset = frozenset()) -> None:
    """No descendant left but those in ``before`` (pids), allowing a moment for exits to finish."""
    deadline = time.monotonic() + 20

    def left():
        return [p for p in dask_children() if p.pid not in before]

    while left() and time.monotonic() < deadline:
        time.sleep(0.2)
    left = left()
    assert not left, f"processes left behind: {[p.cmdline()[:3] for p in left]}"


@pytest.fixture(scope="module")
def cluster():
    """A real LocalCluster: 2 worker processes (nannies), one thread each, as --workers 2 starts."""
    from distributed import Client, LocalCluster

    from renderer.app.cluster import WarmRenderer

    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as c,
        Client(c) as client,
    ):
        client.register_plugin(WarmRenderer(), name=WarmRenderer.name)
        yield client
    assert_no_leaked_processes()


def run_cli(capsys, *args) -> tuple[int, str, str]:
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def load_jobs(argv: list[str]):
    from renderer.app.cli import batch, build_parser

    return batch.build_jobs(build_parser().parse_args(["batch", *argv]))[0]


def render_reference(job, folder: Path) -> dict[str, Path]:
    """The same job through ``shade render``'s own code path (its options, not the batch engine's):
    exactly the outputs the job asks for (render picks its 8-bit display path for a PNG alone), by kind."""
    paths = {"color": folder / f"ref-{job.index}.png"}
    paths.update({k: folder / f"ref-{job.index}.{k}.npy" for k in ("float", "depth", "normal", "id")})
    paths = {k: p for k, p in paths.items() if k in job.outputs}
    argv = ["render", *([job.input] if job.input else []), "-o", paths["color"], "-q"]
    argv += [x for k in ("float", "depth", "normal", "id") if k in paths for x in (f"--{k}-out", paths[k])]
    argv += ["--size", f"{job.size[0]}x{job.size[1]}"] if job.size else []
    argv += ["--model", job.model] if job.model else []
    argv += ["--view", f"{job.view[0]!r},{job.view[1]!r}"] if job.view else []
    assert main([str(a) for a in argv]) == 0
    return paths


# --- job files (no GPU) --------------------------------------------------------------------------------


def test_toml_and_jsonl_job_files_give_the_same_jobs(tmp_path):
    write_inputs(tmp_path)
    (tmp_path / "jobs.toml").write_text(
        'output_dir = "out"\n[defaults]\nsize = [32, 24]\noutputs = ["color", "float"]\n'
        '[[jobs]]\ninput = ["tetra.obj", "scene.toml"]\nmodel = ["flat", "phong"]\nviews = 4\n'
        '[[jobs]]\nmodel = "gouraud"\nview = [10.0, 20.0]\nname = "default-{az:g}-{el:g}"\n'
    )
    lines = [
        {
            "input": i,
            "model": m,
            "view": [360.0 * k / 4, 0.0],
            "size": [32, 24],
            "outputs": ["color", "float"],
        }
        for i in ("tetra.obj", "scene.toml")
        for m in ("flat", "phong")
        for k in range(4)
    ]
    for d in lines:
        d["name"] = f"{Path(d['input']).stem}-{d['model']}-v{int(d['view'][0] / 90):02d}"
    lines.append({"model": "gouraud", "view": [10, 20], "size": "32x24", "outputs": ["color", "float"]})
    lines[-1]["name"] = "default-{az:g}-{el:g}"
    (tmp_path / "jobs.jsonl").write_text("\n".join(json.dumps(d) for d in lines) + "\n\n")
    from_toml = load_jobs(["--jobs", str(tmp_path / "jobs.toml")])
    from_jsonl = load_jobs(["--jobs", str(tmp_path / "jobs.jsonl"), "-o", str(tmp_path / "out")])
    assert len(from_toml) == 17
    assert [j.spec() for j in from_toml] == [j.spec() for j in from_jsonl]
    assert from_toml[1].view == (90.0, 0.0) and from_toml[1].input == str((tmp_path / "tetra.obj").resolve())
    assert from_toml[1].outputs == {
        "color": str(tmp_path / "out" / "tetra-flat-v01.png"),
        "float": str(tmp_path / "out" / "tetra-flat-v01.npy"),
    }
    assert from_toml[-1].input is None and from_toml[-1].outputs["color"].endswith("/default-10-20.png")


def test_shorthand_expands_inputs_models_views(tmp_path):
    p = write_inputs(tmp_path)
    jobs = load_jobs([str(tmp_path / "*.obj"), "--models", "flat,gouraud,phong", "--views", "8", "-o", "o"])
    assert len(jobs) == 3 * 3 * 8  # corrupt.obj, cube.obj, tetra.obj
    assert {j.input for j in jobs} == {str(p[s].resolve()) for s in ("corrupt", "cube", "tetra")}
    assert sorted({j.view for j in jobs}) == [(45.0 * k, 0.0) for k in range(8)]
    assert len({j.key for j in jobs}) == len(jobs)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[jobs]]\ninput = "a.obj"\nmodle = "flat"\n', "jobs[0]: modle: unknown key"),
        ('[[jobs]]\nmodel = "flat"\n[[jobs]]\nmodel = "flat"\n', "both write"),
        ('[[jobs]]\nname = "x-{colour}"\n', "unknown field {colour}"),
        ("[[jobs]]\nsize = [0, 10]\n", "jobs[0]: size"),
        ("[[jobs]]\nview = [0, 95]\n", "jobs[0]: view"),
        (
            '[[jobs]]\noutputs = ["colour"]\n',
            "outputs: must be one of color, float, depth, normal, id; got 'colour'",
        ),
        ("[[jobs]\n", "TOML syntax error"),
        ("", "no jobs"),
    ],
)
def test_bad_job_files_are_one_line_errors(tmp_path, capsys, text, message):
    (tmp_path / "jobs.toml").write_text(text)
    rc, _, err = run_cli(capsys, "batch", "--jobs", tmp_path / "jobs.toml", "-o", tmp_path / "out")
    assert rc == 1 and message in err and err.count("\n") == 1 and "Traceback" not in err, err
    assert not (tmp_path / "out" / "shade-batch.jsonl").exists()


# --- in this process -----------------------------------------------------------------------------------


def test_rerun_skips_done_and_redoes_what_changed(tmp_path, capsys):
    p = write_inputs(tmp_path)
    out = tmp_path / "out"
    argv = ["batch", p["scene"], p["tetra"], "--models", "flat,phong", "--size", "32x32", "-o", out]
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "4 done, 0 skipped (already done), 0 failed" in stdout
    before = {f.name: f.stat().st_mtime_ns for f in out.glob("*.png")}
    assert sorted(before) == ["scene-flat.png", "scene-phong.png", "tetra-flat.png", "tetra-phong.png"]
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "0 done, 4 skipped" in stdout
    assert {f.name: f.stat().st_mtime_ns for f in out.glob("*.png")} == before
    # A mesh the scene file refers to changed: only the scene's jobs run again, and their image changes.
    old = (out / "scene-phong.png").read_bytes()
    (tmp_path / "cube.obj").write_text(CUBE_OBJ.replace("v 1 1 1", "v 1.6 1.6 1.6"))
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "2 done, 2 skipped" in stdout
    assert (out / "scene-phong.png").read_bytes() != old
    assert (out / "tetra-flat.png").stat().st_mtime_ns == before["tetra-flat.png"]
    # A deleted output, and a changed option, are redone; --force redoes all.
    (out / "tetra-flat.png").unlink()
    rc, stdout, _ = run_cli(capsys, *argv)
    assert "1 done, 3 skipped" in stdout and (out / "tetra-flat.png").is_file()
    rc, stdout, _ = run_cli(capsys, *argv[:-4], "--size", "32x16", "-o", out)
    assert "4 done, 0 skipped" in stdout
    rc, stdout, _ = run_cli(capsys, *argv[:-4], "--size", "32x16", "-o", out, "--force")
    assert "4 done, 0 skipped" in stdout


def test_a_second_batch_on_the_same_manifest_is_refused(tmp_path):
    from renderer.app.manifest import Manifest

    with Manifest(tmp_path / "m.jsonl"), pytest.raises(ShadeError, match="another shade batch"):
        Manifest(tmp_path / "m.jsonl").__enter__()


def test_torn_manifest_line_runs_that_job_again(tmp_path, capsys):
    p = write_inputs(tmp_path)
    out = tmp_path / "out"
    argv = ["batch", p["tetra"], "--models", "flat,gouraud", "--size", "24x24", "-o", out]
    assert run_cli(capsys, *argv)[0] == 0
    manifest = out / "shade-batch.jsonl"
    lines = manifest.read_text().splitlines()
    manifest.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # a client killed mid-line
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "1 done, 1 skipped" in stdout


# --- on a LocalCluster of 2 worker processes --------------------------------------------------------------


def test_cluster_outputs_are_bit_identical_to_shade_render(cluster, tmp_path, capsys):
    write_inputs(tmp_path)
    (tmp_path / "jobs.toml").write_text(
        '[defaults]\nsize = [48, 40]\noutputs = ["color", "float", "depth", "normal", "id"]\n'
        '[[jobs]]\ninput = ["scene.toml", "tetra.obj"]\nmodel = ["flat", "gouraud", "phong"]\n'
        "view = [[0.0, 0.0], [137.5, 25.0]]\n"
        # A PNG alone: shade render draws it through its 8-bit display target, and so must the batch.
        '[[jobs]]\ninput = "tetra.obj"\nmodel = ["flat", "phong"]\noutputs = ["color"]\nview = [30.0, 10.0]\n'
        'name = "png-only-{model}"\n'
    )
    address = cluster.scheduler.address
    rc, stdout, err = run_cli(
        capsys, "batch", "--jobs", tmp_path / "jobs.toml", "-o", tmp_path / "out", "--scheduler", address
    )
    assert rc == 0, err
    assert "14 done, 0 skipped (already done), 0 failed" in stdout and f"Dask cluster at {address}" in stdout
    jobs = load_jobs(["--jobs", str(tmp_path / "jobs.toml"), "-o", str(tmp_path / "out")])
    records = [json.loads(line) for line in (tmp_path / "out" / "shade-batch.jsonl").read_text().splitlines()]
    assert {r["status"] for r in records} == {"done"} and len(records) == 14
    assert len({r["worker"] for r in records}) == 2  # both worker processes rendered, not this one
    ref = tmp_path / "ref"
    ref.mkdir()
    for job in jobs:
        reference = render_reference(job, ref)
        assert Path(job.outputs["color"]).read_bytes() == reference["color"].read_bytes(), job
        if set(job.outputs) == {"color"}:
            continue
        a = np.load(job.outputs["float"])
        assert a.dtype == np.float32 and a.shape == (40, 48, 4)
        assert np.array_equal(a, np.load(reference["float"])), job
        for kind in ("depth", "normal", "id"):
            assert np.array_equal(np.load(job.outputs[kind]), np.load(reference[kind])), (job, kind)
            assert Path(job.outputs[kind]).read_bytes() == reference[kind].read_bytes()
        assert (np.load(job.outputs["id"]) >= 0).any() and (np.load(job.outputs["depth"]) > 0).any()
    # And through separate `shade render` processes, cold, as a user would run them: a PNG alone (render's
    # 8-bit display target, and the batch's) and a PNG with its float image (both drawn in float).
    png_only, with_float = jobs[-1], jobs[11]
    assert set(png_only.outputs) == {"color"} and png_only.view == (30.0, 10.0)
    assert "float" in with_float.outputs and with_float.view == (137.5, 25.0)
    for job, extra in ((png_only, []), (with_float, ["--float-out", tmp_path / "cold.npy"])):
        cold = tmp_path / f"cold-{job.index}.png"
        view = f"{job.view[0]:g},{job.view[1]:g}"
        r = shade("render", job.input, "--model", job.model, "--size", "48x40", "--view", view, "-o", cold,
                  *extra, "-q")  # fmt: skip
        assert r.returncode == 0, r.stderr
        assert cold.read_bytes() == Path(job.outputs["color"]).read_bytes(), job


def test_corrupt_input_is_a_recorded_failure_and_the_rest_complete(cluster, tmp_path, capsys):
    p = write_inputs(tmp_path)
    out = tmp_path / "out"
    argv = ["batch", p["tetra"], p["corrupt"], "--models", "flat,phong", "--size", "32x32", "-o", out]
    argv += ["--scheduler", cluster.scheduler.address]
    rc, stdout, err = run_cli(capsys, *argv)
    assert rc == 1 and "2 done, 0 skipped (already done), 2 failed" in stdout
    assert "Traceback" not in err
    failed = [line for line in err.splitlines() if line.startswith("shade: failed: corrupt.obj")]
    assert len(failed) == 2 and all(str(p["corrupt"]) in line for line in failed), err
    records = [json.loads(line) for line in (out / "shade-batch.jsonl").read_text().splitlines()]
    errors = [r["error"] for r in records if r["status"] == "failed"]
    assert len(errors) == 2 and all("corrupt.obj" in e and "\n" not in e for e in errors)
    assert sorted(f.name for f in out.iterdir()) == ["shade-batch.jsonl", "tetra-flat.png", "tetra-phong.png"]
    # The rerun skips what is done, tries the failures again; once the file is fixed, they are done.
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 1 and "0 done, 2 skipped (already done), 2 failed" in stdout
    p["corrupt"].write_text(TETRA_OBJ)
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "2 done, 2 skipped (already done), 0 failed" in stdout
    rc, stdout, _ = run_cli(capsys, *argv)
    assert rc == 0 and "0 done, 4 skipped (already done), 0 failed" in stdout
    assert (out / "corrupt-flat.png").read_bytes() == (out / "tetra-flat.png").read_bytes()


def test_gather_writes_the_workers_bytes_here(cluster, tmp_path):
    from renderer.app.batch import run_batch

    write_inputs(tmp_path)
    jobs = load_jobs(
        [
            str(tmp_path / "tetra.obj"),
            "--models",
            "gouraud,phong",
            "--size",
            "32x32",
            "--outputs",
            "color,float",
            "-o",
            str(tmp_path / "out"),
        ]
    )
    s = run_batch(
        jobs, tmp_path / "m.jsonl", scheduler=cluster.scheduler.address, gather=True, progress=False
    )
    assert (s.done, s.failed) == (2, 0)
    for job in jobs:
        reference = render_reference(job, tmp_path)
        assert Path(job.outputs["color"]).read_bytes() == reference["color"].read_bytes()
        assert Path(job.outputs["float"]).read_bytes() == reference["float"].read_bytes()


def test_a_worker_killed_mid_batch_still_ends_with_every_output_whole(cluster, tmp_path):
    from renderer.app.batch import run_batch

    write_inputs(tmp_path)
    out = tmp_path / "out"
    argv = [str(tmp_path / "scene.toml"), "--models", "flat,phong", "--views", "10", "--size", "64x64"]
    argv += ["--outputs", "color,float", "-o"]
    jobs = load_jobs([*argv, str(out)])
    out.mkdir()
    stale = out / ".scene-flat-v03.png.k1ll3d"  # what a writer killed earlier left
    stale.write_bytes(b"\x89PNG partial")
    pids = cluster.run(os.getpid)
    killed = []

    def kill_one(job, result):
        if killed:
            return
        busy = {w: keys for w, keys in cluster.processing().items() if keys and w in pids}
        if busy:
            worker, keys = next(iter(busy.items()))
            os.kill(pids[worker], signal.SIGKILL)
            killed.append((worker, list(keys)))

    s = run_batch(
        jobs,
        out / "shade-batch.jsonl",
        scheduler=cluster.scheduler.address,
        progress=False,
        on_result=kill_one,
    )
    assert killed and killed[0][1], "no worker was killed while holding jobs"
    assert (
        not psutil.pid_exists(pids[killed[0][0]]) or psutil.Process(pids[killed[0][0]]).status() == "zombie"
    )
    assert (s.done, s.failed, s.skipped) == (20, 0, 0), s.failures
    expected = {Path(p).name for j in jobs for p in j.outputs.values()} | {"shade-batch.jsonl"}
    assert {f.name for f in out.iterdir()} == expected  # no temporary or partial file left
    # Every output whole and the same as rendering the job in this process.
    ref = run_batch(load_jobs([*argv, str(tmp_path / "ref")]), tmp_path / "ref.jsonl", progress=False)
    assert ref.done == 20
    for job in jobs:
        for path in job.outputs.values():
            assert Path(path).read_bytes() == (tmp_path / "ref" / Path(path).name).read_bytes(), path


def test_a_taken_dashboard_port_moves_the_dashboard_without_a_warning(tmp_path, capsys):
    """Dask's :8787 taken on an address other than the loopback one (or by a second batch starting its
    cluster at the same moment): shade looked whether 127.0.0.1:8787 was free, passed :8787, and Dask,
    which listens on every address, printed a three-line warning ("Port 8787 is already in use. Perhaps
    you already have a cluster running?") before moving the dashboard. Now it moves without a word, and
    the link printed says where it is."""
    with socket.socket() as blocker, warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            blocker.bind(("127.0.0.2", 8787))  # 127/8 is the loopback: no other interface needed
            blocker.listen()
        except OSError:  # taken already (another cluster's dashboard): the same case
            pass
        before = frozenset(p.pid for p in dask_children())
        argv = ["batch", MESHES / "spot.obj", "--views", 2, "--size", "16x16", "-o", tmp_path, "--workers", 1]
        assert main([str(a) for a in argv]) == 0
    assert_no_leaked_processes(before)
    err = capsys.readouterr().err
    assert not [str(w.message) for w in caught if "already in use" in str(w.message)]
    assert "already in use" not in err, err
    link = re.search(r"^Dask dashboard: http://[^:/]+:(\d+)/status$", err, re.M)
    assert link and link[1] != "8787", err


# --- bench accuracy --workers ------------------------------------------------------------------------


def test_bench_accuracy_on_workers_matches_a_local_run(tmp_path, capsys):
    argv = [
        "bench",
        "accuracy",
        "--surfaces",
        "sphere,torus",
        "--models",
        "flat,gouraud,phong",
        "--size",
        "40x40",
    ]
    argv += ["--max-triangles", "1300", "--repeats", "1", "--normals", "analytic,averaged"]
    assert main([*argv, "-o", str(tmp_path / "local")]) == 0
    before = frozenset(p.pid for p in dask_children())  # the module's cluster, when it is up
    assert main([*argv, "-o", str(tmp_path / "dask"), "--workers", "2"]) == 0
    assert "on a local Dask cluster of 2 worker processes" in capsys.readouterr().err
    assert_no_leaked_processes(before)
    timing = {"render_ms", "render_iqr_ms", "readback_ms", "readback_iqr_ms", "pareto", "pareto_flip"}

    def rows(name):
        with open(tmp_path / name / "accuracy.csv") as f:
            return [{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(f)]

    local, dask = rows("local"), rows("dask")
    assert len(local) > 10 and local == dask


def test_the_documented_job_files_parse(tmp_path):
    section = (Path(__file__).resolve().parent.parent / "docs" / "batch.md").read_text()
    toml = section.split("```toml\n", 1)[1].split("```", 1)[0]
    jsonl = section.split("```\n{", 1)[1].split("```", 1)[0]
    (tmp_path / "jobs.toml").write_text(toml)
    (tmp_path / "jobs.jsonl").write_text("{" + jsonl)
    jobs = load_jobs(["--jobs", str(tmp_path / "jobs.toml")])
    assert len(jobs) == 2 * 2 * 8 + 2
    assert jobs[0].outputs["float"] == str(tmp_path / "out" / "spot" / "gouraud-00.npy")
    assert len(load_jobs(["--jobs", str(tmp_path / "jobs.jsonl")])) == 2


def test_a_portrait_job_is_framed_as_shade_render_frames_it(tmp_path):
    # shade render frames a mesh for the size it renders at (a portrait image must not crop the sides);
    # a batch job of the same size must be framed the same way, or its PNG is not shade render's.
    from conftest import MESHES

    spot = str(MESHES / "spot.obj")
    assert main(["batch", spot, "--size", "40x100", "-o", str(tmp_path / "out"), "-q"]) == 0
    assert main(["render", spot, "--size", "40x100", "-o", str(tmp_path / "r.png"), "-q"]) == 0
    (batch_png,) = (tmp_path / "out").glob("*.png")
    assert batch_png.read_bytes() == (tmp_path / "r.png").read_bytes()


@pytest.mark.parametrize("argv", [["batch", "x.obj"], ["bench", "accuracy", "--quick"]])
def test_a_worker_count_out_of_range_is_refused_before_any_work(tmp_path, capsys, argv):
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main([*argv, "-o", str(out), "--workers", "0"])
    assert exc.value.code == 2
    assert "argument --workers: must be 1..1024, got 0" in capsys.readouterr().err
    assert not out.exists()  # nothing made, nothing printed of a sweep


def test_a_sample_or_built_in_scene_name_is_an_input_as_for_shade_render(tmp_path, monkeypatch):
    # `shade render spot` and `shade render three_colours` name a sample mesh and a built-in scene; a batch
    # INPUT of the same name gives the same PNG, and a rerun skips it (its digest covers the sample's files).
    monkeypatch.chdir(tmp_path)  # no file called spot here
    argv = ["batch", "spot", "three_colours", "--size", "48x32", "-o", "out", "-q"]
    assert main(argv) == 0
    for name in ("spot", "three_colours"):
        assert main(["render", name, "--size", "48x32", "-o", f"{name}.png", "-q"]) == 0
        (png,) = (tmp_path / "out").glob(f"{name}-*.png")
        assert png.read_bytes() == (tmp_path / f"{name}.png").read_bytes()
    done = {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.png")}
    assert main(argv) == 0
    assert {p.name: p.stat().st_mtime_ns for p in (tmp_path / "out").glob("*.png")} == done
    # A name that is neither stays render's one-line error, recorded as that job's failure.
    assert main(["batch", "nosuchsample", "-o", "out2", "-q"]) == 1
