"""One batch job rendered in this process: load, render on the process's warm renderer, encode, write.

The same steps and options as ``shade render`` (so the files are bit-identical to it), usable without
Dask: ``shade batch`` runs it in-process or on each Dask worker. ``run_job`` never raises for a bad job:
it returns the failure's one-line message, so one corrupt mesh does not stop a batch.
"""

import contextvars
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from renderer.app.jobs import Job
from renderer.errors import ShadeError
from renderer.scene.rasterizer import Rasterizer

STAGES = ("load", "render", "write")  # render includes the readback; write includes encoding


@dataclass
class JobResult:
    index: int
    ok: bool
    error: str | None = None
    seconds: float = 0.0
    stages: dict[str, float] = field(default_factory=dict)  # stage -> seconds
    notes: list[str] = field(default_factory=list)
    worker: str = ""
    data: dict[str, bytes] | None = None  # kind -> file bytes, when the client writes (gather)
    # Every file the job read (or looked for), as paths.recording saw it: path -> SHA-256 (None: missing)
    inputs: dict[str, str | None] = field(default_factory=dict)


# Set by a batch running its jobs in this process: called with each JobResult whose outputs are in place,
# in the thread that put them there, before a signal can come between (so an interrupted batch records
# every job it finished, and only those).
_written: contextvars.ContextVar[Callable[[JobResult], None] | None] = contextvars.ContextVar(
    "shade_written", default=None
)


@contextmanager
def noting_written(note: Callable[[JobResult], None]) -> Iterator[None]:
    """While active, ``note(result)`` for every job whose outputs this process has just put in place."""
    token = _written.set(note)
    try:
        yield
    finally:
        _written.reset(token)


def _note_written(result: "JobResult") -> None:
    note = _written.get()
    if note is not None:
        note(result)


def warm_up() -> None:
    """Create this process's device and renderer now, not in the first job (a worker's set-up)."""
    from renderer.gpu.offscreen_render import get_renderer

    get_renderer()


def _write(job: Job, paths: dict[str, str], frame: dict, scene, then: Callable[[], None] = lambda: None):
    """Each output through the same writers as ``shade render`` (a temporary name beside it, renamed),
    all of a job's outputs or none (renderer/io/writer.py); ``then()`` right after the renames, before a
    signal that came meanwhile is raised."""
    from renderer.io.writer import OutputSet, holding_signals

    with OutputSet() as outputs:
        with outputs.collect():
            _stage(job, paths, frame, scene)
        with holding_signals():
            outputs.commit()
            then()


def _stage(job: Job, paths: dict[str, str], frame: dict, scene) -> None:
    """Each of the job's outputs, written to its temporary (the set being collected)."""
    from renderer.io import image_io

    for kind, path in paths.items():
        if kind == "color" and "display" in frame:
            image_io.save_png_8bit(path, frame["display"])
        elif kind == "color":
            image_io.save_color(
                path,
                frame["color"],
                bits=job.png_bits,
                transparent=job.transparent,
                linear=job.linear_png,
                background=scene.background,
            )
        elif kind == "float":
            image_io.save_color(path, frame["color"])
        else:
            image_io.save_output(path, kind, frame[kind], depth_scale=job.depth_scale)


def display_png(color_path, png_bits: int, transparent: bool) -> bool:
    """Whether the colour output is an opaque 8-bit PNG, which comes from the 8-bit display target."""
    return (
        color_path is not None
        and Path(color_path).suffix.lower() == ".png"
        and png_bits == 8
        and not transparent
    )


def draw_frames(
    scene,
    request,
    *,
    color_path: str | Path | None,
    png_bits: int,
    transparent: bool,
    linear: bool,
    measured: bool,
) -> tuple[dict, int]:
    """The frames one render (``shade render`` of one INPUT, or one batch job) needs, each drawn once, and
    the number of non-finite pixels. An opaque 8-bit PNG at ``color_path`` always comes from the 8-bit sRGB
    target (clamped and encoded on the GPU, a quarter of the readback): the same scene gives the same PNG
    whatever else is asked for. Anything ``measured`` (float, error map), the request's extra outputs
    (depth, normals, ids: drawn in the same frame) and wider or other colour formats come from a float
    frame drawn beside it. Keys: ``display`` (uint8 RGBA), ``color`` (float32 RGBA) and the extras' names.
    ``request``: a ``renderer.io.request.Request`` (size None: the scene's)."""
    from renderer.gpu.offscreen import non_finite_pixels
    from renderer.gpu.offscreen_render import render_array, render_display, render_outputs
    from renderer.measure import metrics

    size, msaa, extras = request.size or scene.size, request.msaa, request.extras
    model, interpolation = request.model, request.interpolation
    display = display_png(color_path, png_bits, transparent)
    frame, bad = {}, 0
    if display:
        frame["display"] = render_display(scene, size, model, interpolation, msaa, not linear, False)
        bad = non_finite_pixels(frame["display"])
    if not display or measured or extras:
        if extras:
            frame.update(render_outputs(scene, size, model, interpolation))
        else:
            frame["color"] = render_array(scene, size, model, interpolation, msaa)
        bad = max(bad, metrics.nonfinite_pixels(frame["color"]))
    return frame, bad


def render_job(job: Job, write: bool = True) -> JobResult:
    """Render ``job`` with the steps of ``shade render`` and write its outputs, or, with ``write=False``,
    return their bytes (written to a private temporary folder here). Every file it reads is recorded
    (``result.inputs``) and none of them can be replaced by an output. Raises ShadeError / OSError."""
    from renderer.io import paths

    with paths.recording() as reads:
        result = _render_job(job, write, reads)
    result.inputs = dict(reads.files)
    return result


def _render_job(job: Job, write: bool, reads) -> JobResult:
    from renderer.app.inputs import load_input

    clock = [time.perf_counter()]
    stages: dict[str, float] = {}

    def stage(name: str) -> None:
        now = time.perf_counter()
        stages[name] = stages.get(name, 0.0) + now - clock[0]
        clock[0] = now

    start = clock[0]
    source = None if job.input is None else Path(job.input)
    request = job.request()
    scene = request.prepare(load_input(source, job.normals, job.crease, confine=job.confine, size=job.size))
    stage("load")
    frame, bad = draw_frames(
        scene,
        request,
        color_path=job.outputs.get("color"),
        png_bits=job.png_bits,
        transparent=job.transparent,
        linear=job.linear_png,
        measured=set(job.outputs) != {"color"},
    )
    stage("render")
    if bad:
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    data = None
    if write:  # every file the job reads is read by now: what it is done with is known
        written = JobResult(job.index, True, seconds=time.perf_counter() - start, stages=dict(stages))
        written.inputs = dict(reads.files)
        _write(job, job.outputs, frame, scene, then=lambda: _note_written(written))
    else:
        import tempfile

        with tempfile.TemporaryDirectory(prefix="shade-job-") as tmp:
            paths = {k: str(Path(tmp) / f"{k}{Path(p).suffix}") for k, p in job.outputs.items()}
            _write(job, paths, frame, scene)
            data = {k: Path(p).read_bytes() for k, p in paths.items()}
    stage("write")
    return JobResult(
        job.index,
        True,
        seconds=time.perf_counter() - start,
        stages=stages,
        notes=list(scene.notes),
        data=data,
    )


def run_job(job: Job, write: bool = True) -> JobResult:
    """``render_job`` with any failure turned into a recorded one-line error."""
    start = time.perf_counter()
    try:
        result = render_job(job, write)
    except Exception as exc:  # bad input, or a bug: still one line, and the batch goes on
        result = _failure(job, exc)
    result.seconds = time.perf_counter() - start
    return result


# --- jobs of one scene and size, many views per submit ------------------------------------------------

GROUP = 16  # jobs per task: one multi-view submit, and tasks still small enough to spread over workers


def group_key(job: Job) -> tuple | None:
    """Jobs with equal keys load the same scene and draw it the same way (one opaque 8-bit PNG each, no
    MSAA: the display path, many views per submit); None for a job drawn on its own."""
    if set(job.outputs) != {"color"} or job.msaa != 1 or job.rasterizer == "scanline":
        return None
    if not display_png(job.outputs["color"], job.png_bits, job.transparent):
        return None
    return (job.input, job.normals, job.crease, job.size, job.model, job.interpolation, job.linear_png,
            job.background, job.rasterizer, job.scanline_mode)  # fmt: skip


def group_jobs(jobs: list[Job], limit: int = GROUP) -> list[list[Job]]:
    """The jobs as tasks: runs of up to ``limit`` jobs with one group key, in first-seen order; the other
    jobs one a task."""
    open_groups: dict = {}
    tasks: list[list[Job]] = []
    for job in jobs:
        key = group_key(job)
        if key is None:
            tasks.append([job])
            continue
        group = open_groups.get(key)
        if group is None or len(group) == limit:
            group = open_groups[key] = []
            tasks.append(group)
        group.append(job)
    return tasks


def run_group(jobs: list[Job], write: bool = True) -> list[JobResult]:
    """``run_job`` of every job, a group (``group_jobs``) at a time: the scene loaded once, each job's
    camera on its own shallow copy, every frame in one multi-view submit, each job's PNG its own output
    set written by a small pool. The same files and failures as ``run_job`` job by job, and each job
    records the files the group read (its scene's: every job of a group reads the same ones)."""
    if len(jobs) == 1 or group_key(jobs[0]) is None:
        return [run_job(job, write) for job in jobs]
    from renderer.io import paths

    with paths.recording() as reads:
        return _run_group(jobs, write, reads)


def _run_group(jobs: list[Job], write: bool, reads) -> list[JobResult]:
    from renderer.io.image_io import PNG_WORKERS, PngWriter

    t0 = time.perf_counter()
    try:
        scenes, results = _group_scenes(jobs)
        if any(s.rasterizer is not Rasterizer.HARDWARE for s in scenes.values()):
            # A scene file's own `rasterizer = "scanline"`: one view per submit, so job by job.
            return [run_job(job, write) for job in jobs]
        t1 = time.perf_counter()
        drawn = _draw_group(jobs, scenes)
    except Exception as exc:  # the group's load or its one submit: every job fails with it, one line
        return [_failure(job, exc) for job in jobs]
    t2 = time.perf_counter()
    inputs = dict(reads.files)  # the scene is loaded: every file the group reads is read
    with PngWriter(workers=PNG_WORKERS) as pool:
        # Each PNG thread in a copy of this context: the recording (no output replaces a file read) and
        # the batch's note of what is written reach it.
        futures = {
            i: pool.submit(contextvars.copy_context().run, _finish_job, job, frame, write, inputs)
            for i, (job, frame) in drawn.items()
        }
    shares = {"load": (t1 - t0) / len(jobs), "render": (t2 - t1) / max(1, len(drawn))}
    for i, future in futures.items():
        result = results[i] = future.result()
        result.stages.update(shares)  # the group's shared work, an equal share each
        result.seconds += sum(shares.values())
        result.notes = list(scenes[i].notes)
    return [results[job.index] for job in jobs]


def _group_scenes(jobs: list[Job]) -> tuple[dict, dict]:
    """(job index → its scene, job index → the JobResult of a job whose camera options failed)."""
    from dataclasses import replace

    from renderer.app.inputs import load_input

    first = jobs[0]
    base = load_input(None if first.input is None else Path(first.input), first.normals, first.crease,
                      size=first.size)  # fmt: skip
    scenes, failed = {}, {}
    for job in jobs:
        try:  # each job's own scene (a shallow copy), even when its request changes nothing
            scenes[job.index] = job.request().prepare(replace(base, notes=list(base.notes)))
        except ShadeError as exc:
            failed[job.index] = _failure(job, exc)
    return scenes, failed


def _draw_group(jobs: list[Job], scenes: dict) -> dict:
    """job index → (job, its 8-bit frame), every frame of the group in one multi-view submit."""
    from renderer.gpu.views import MAX_BATCH, render_views

    todo = [job for job in jobs if job.index in scenes]
    if not todo:
        return {}
    first = todo[0]
    request = first.request()
    size = request.size or scenes[first.index].size
    frames = render_views(
        [scenes[job.index] for job in todo], size, request.model, request.interpolation, display=True,
        srgb=not first.linear_png, batch=min(len(todo), MAX_BATCH),
    )  # fmt: skip
    return {job.index: (job, frame) for job, frame in zip(todo, frames, strict=True)}


def _finish_job(job: Job, frame, write: bool, inputs: dict) -> JobResult:
    """Check and write one job's frame (its own output set), as ``render_job`` does; never raises."""
    from renderer.gpu.offscreen import non_finite_pixels
    from renderer.io import image_io

    t = time.perf_counter()
    try:
        if bad := non_finite_pixels(frame):
            raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
        data = None
        if write:
            image_io.save_png_8bit(job.outputs["color"], frame)
        else:
            data = {"color": image_io.encode_png(frame[..., :3])}
    except Exception as exc:  # as run_job: a failed job is recorded, the batch goes on
        return _failure(job, exc)
    seconds = time.perf_counter() - t
    result = JobResult(job.index, True, seconds=seconds, stages={"write": seconds}, data=data, inputs=inputs)
    if write:  # in this (PNG) thread, which no signal's exception interrupts: noted the moment it is in place
        _note_written(replace(result, data=None, stages=dict(result.stages)))
    return result


def _failure(job: Job, exc: BaseException) -> JobResult:
    """A failed job's one-line record: its message, an OSError's file and reason, or an internal error."""
    if isinstance(exc, OSError):
        where = f"{exc.filename}: " if exc.filename else ""
        return JobResult(job.index, False, f"{where}{exc.strerror or exc}")
    if isinstance(exc, MemoryError):
        return JobResult(job.index, False, "out of memory")
    if isinstance(exc, ShadeError):
        return JobResult(job.index, False, str(exc))
    return JobResult(job.index, False, f"internal error: {type(exc).__name__}: {exc}")
