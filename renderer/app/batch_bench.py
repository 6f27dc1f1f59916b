"""``shade bench batch``: batch throughput side by side — N separate ``shade render`` processes against
``shade batch`` in one process and on local Dask clusters of 1 and 2 workers, the same N jobs each — and
where a job's time goes, from a cProfile of the in-process batch.

Every side renders the same jobs (the built-in default scene, models cycling flat/gouraud/phong, the
camera turned to a different azimuth each, one sRGB PNG per job) into a fresh folder, as a separate
process timed from start to exit, so start-up is counted on every side. Rounds alternate the sides.
"""

import cProfile
import json
import math
import pstats
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from renderer.io import request as rules

MODELS = rules.MODELS  # one job per model and view


def job_lines(n: int, size: tuple[int, int]) -> list[dict]:
    views = math.ceil(n / len(MODELS))
    jobs = [
        {"model": m, "view": [360.0 * k / views, 0.0], "size": list(size), "name": f"{m}-{k:04d}"}
        for k in range(views)
        for m in MODELS
    ]
    return jobs[:n]


def _shade(*args) -> list[str]:
    return [sys.executable, "-m", "renderer", *map(str, args)]


def _timed(cmd: list[str]) -> float:
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        from renderer.errors import ShadeError

        raise ShadeError(f"{' '.join(cmd[2:6])} …: exit {r.returncode}: {r.stderr.strip()[-300:]}")
    return time.perf_counter() - t


def render_processes(jobs: list[dict], folder: Path) -> float:
    """One ``shade render`` process per job, one after the other: today's loop."""
    t = time.perf_counter()
    for j in jobs:
        az, el = j["view"]
        size = f"{j['size'][0]}x{j['size'][1]}"
        _timed(
            _shade(
                "render",
                "--model",
                j["model"],
                "--view",
                f"{az!r},{el!r}",
                "--size",
                size,
                "-o",
                folder / f"{j['name']}.png",
                "-q",
            )
        )
    return time.perf_counter() - t


def batch_process(job_file: Path, folder: Path, workers: int | None) -> dict:
    summary = folder / "summary.json"
    extra = [] if workers is None else ["--workers", workers, "--no-dashboard"]
    wall = _timed(_shade("batch", "--jobs", job_file, "-o", folder, "-q", "--summary", summary, *extra))
    out = json.loads(summary.read_text())
    out["wall"] = wall
    return out


STAGE_FUNCTIONS = {
    # stage -> (file suffix, function) whose cumulative time in the profile is that stage; disjoint calls.
    "load (scene, options)": [("app/inputs.py", "load_input"), ("scene/orbit.py", "orbit")],
    "render (uniforms, pipelines, draw, submit)": [("gpu/frame.py", "render")],
    "readback (GPU wait + copy to NumPy)": [("gpu/offscreen.py", f) for f in ("read", "read_display")],
    "encode + write (PNG deflate, file)": [
        ("io/image_io.py", f) for f in ("save_color", "save_png_8bit", "save_output")
    ],
}
# Inside encode + write, the filesystem's part: creating the temporary file, opening, closing, renaming.
FILESYSTEM = {
    ("tempfile.py", "mkstemp"),
    ("~", "<built-in method posix.replace>"),
    ("~", "<built-in method io.open>"),
    ("~", "<built-in method posix.close>"),
    ("~", "<built-in method posix.fsync>"),
    ("~", "<method 'close' of '_io.BufferedWriter' objects>"),
}


def profile_in_process(job_file: Path, folder: Path) -> dict:
    """cProfile of ``run_batch`` in this process (warm renderer made first, as a worker's set-up does):
    cumulative seconds per stage, per job, and the rest (hashing, manifest, progress, Python glue)."""
    from renderer.app import jobs as jobs_module
    from renderer.app.batch import run_batch
    from renderer.app.render_job import warm_up

    expanded, _ = jobs_module.read_job_file(job_file, {})
    job_list = jobs_module.finish(expanded, folder)
    warm_up()
    profiler = cProfile.Profile()
    t = time.perf_counter()
    profiler.enable()
    summary = run_batch(job_list, folder / "shade-batch.jsonl", progress=False)
    profiler.disable()
    total = time.perf_counter() - t
    stats = pstats.Stats(profiler).stats
    stages = {}
    for stage, functions in STAGE_FUNCTIONS.items():
        stages[stage] = sum(
            ct
            for (file, _, name), (_, _, _, ct, _) in stats.items()
            if any(file.endswith(suffix) and name == fn for suffix, fn in functions)
        )
    stages["other (hashing, manifest, dispatch)"] = total - sum(stages.values())
    # The filesystem calls made on behalf of the writer (callers in image_io or Pillow's save).
    filesystem = 0.0
    for (file, _, name), (_, _, _, _, callers) in stats.items():
        if any(file.endswith(f) and name == n for f, n in FILESYSTEM):
            filesystem += sum(
                c[3] for (cf, _, _), c in callers.items() if cf.endswith(("io/image_io.py", "PIL/Image.py"))
            )
    return {"total": total, "jobs": summary.done, "stages": stages, "filesystem": filesystem}


def bench(n: int, size: tuple[int, int], rounds: int, render_procs: bool, progress=lambda m: None) -> dict:
    jobs = job_lines(n, size)
    sides = ["batch", "batch --workers 1", "batch --workers 2"] + (["render"] if render_procs else [])
    walls: dict[str, list[float]] = {s: [] for s in sides}
    phases: dict[str, list[dict]] = {s: [] for s in sides if s != "render"}
    with tempfile.TemporaryDirectory(prefix="shade-bench-batch-") as tmp:
        tmp = Path(tmp)
        job_file = tmp / "jobs.jsonl"
        job_file.write_text("".join(json.dumps(j) + "\n" for j in jobs))
        for r in range(rounds):
            order = sides if r % 2 == 0 else sides[::-1]
            for side in order:
                progress(f"round {r + 1}/{rounds}: {side} ({n} jobs)")
                folder = tmp / f"{side.replace(' ', '_')}-{r}"
                folder.mkdir()
                if side == "render":
                    walls[side].append(render_processes(jobs, folder))
                else:
                    workers = None if side == "batch" else int(side.rsplit(" ", 1)[1])
                    s = batch_process(job_file, folder, workers)
                    if s["done"] != n:
                        from renderer.errors import ShadeError

                        raise ShadeError(f"shade {side}: {s['done']} of {n} jobs done: {s['failures'][:1]}")
                    walls[side].append(s["wall"])
                    phases[side].append(s)
        progress("profile of shade batch in this process")
        prof_dir = tmp / "profile"
        prof_dir.mkdir()
        profile = profile_in_process(job_file, prof_dir)
    med = {s: statistics.median(v) for s, v in walls.items()}
    jobs_phase = {s: statistics.median(p["seconds"] for p in v) for s, v in phases.items()}
    start = {s: statistics.median(p["start_seconds"] for p in v) for s, v in phases.items()}
    # The time each side's renderers spent inside jobs (load, render + readback, encode, write), per job.
    busy = {s: statistics.median(sum(p["stage_seconds"].values()) / n for p in v) for s, v in phases.items()}
    return {
        "jobs": n,
        "size": size,
        "rounds": rounds,
        "wall": med,
        "walls": walls,
        "jobs_phase": jobs_phase,
        "start": start,
        "busy_per_job": busy,
        # The job's own stage clocks (no profiler), per job, median over rounds: load, render (with the
        # readback), write (encoding included).
        "stages_per_job": {
            s: {
                k: statistics.median(p["stage_seconds"].get(k, 0.0) / n for p in v)
                for k in v[0]["stage_seconds"]
            }
            for s, v in phases.items()
        },
        "profile": profile,
    }
