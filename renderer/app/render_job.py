"""One batch job rendered in this process: load, render on the process's warm renderer, encode, write.

The same steps and options as ``shade render`` (so the files are bit-identical to it), usable without
Dask: ``shade batch`` runs it in-process or on each Dask worker. ``run_job`` never raises for a bad job:
it returns the failure's one-line message, so one corrupt mesh does not stop a batch.
"""

import time
from dataclasses import dataclass, field
from pathlib import Path

from renderer.app.jobs import Job
from renderer.errors import ShadeError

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


def warm_up() -> None:
    """Create this process's device and renderer now, not in the first job (a worker's set-up)."""
    from renderer.gpu.offscreen_render import get_renderer

    get_renderer()


def _write(job: Job, paths: dict[str, str], frame: dict, scene) -> None:
    """Each output through the same writers as ``shade render`` (a temporary name beside it, renamed),
    all of a job's outputs or none (renderer/io/writer.py)."""
    from renderer.io import image_io
    from renderer.io.writer import OutputSet

    with OutputSet() as outputs, outputs.collect():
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


def draw_frames(
    scene,
    size: tuple[int, int],
    model,
    interpolation,
    msaa: int,
    *,
    color_path: str | Path | None,
    png_bits: int,
    transparent: bool,
    linear: bool,
    extras: bool,
    measured: bool,
) -> tuple[dict, int]:
    """The frames one render (``shade render`` of one INPUT, or one batch job) needs, each drawn once, and
    the number of non-finite pixels. An opaque 8-bit PNG at ``color_path`` always comes from the 8-bit sRGB
    target (clamped and encoded on the GPU, a quarter of the readback): the same scene gives the same PNG
    whatever else is asked for. Anything ``measured`` (float, error map), the ``extras`` (depth, normals,
    ids: drawn in the same frame) and wider or other colour formats come from a float frame drawn beside
    it. Keys: ``display`` (uint8 RGBA), ``color`` (float32 RGBA) and the extras' names."""
    from renderer.gpu.offscreen import non_finite_pixels
    from renderer.gpu.offscreen_render import render_array, render_display, render_outputs
    from renderer.measure import metrics

    display = (
        color_path is not None
        and Path(color_path).suffix.lower() == ".png"
        and png_bits == 8
        and not transparent
    )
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
        result = _render_job(job, write)
    result.inputs = dict(reads.files)
    return result


def _render_job(job: Job, write: bool) -> JobResult:
    from types import SimpleNamespace

    from renderer.app.cli.common import apply_camera_options, load_input
    from renderer.scene.materials import Interpolation, ShadingModel

    clock = [time.perf_counter()]
    stages: dict[str, float] = {}

    def stage(name: str) -> None:
        now = time.perf_counter()
        stages[name] = stages.get(name, 0.0) + now - clock[0]
        clock[0] = now

    start = clock[0]
    source = None if job.input is None else Path(job.input)
    scene = load_input(source, job.normals, job.crease, confine=job.confine, size=job.size)
    camera = SimpleNamespace(view=job.view, eye=job.eye, target=job.target, up=job.up, fov=job.fov)
    apply_camera_options(scene, camera)
    if job.background is not None:
        scene.background = job.background
    size = job.size or scene.size
    model = ShadingModel(job.model) if job.model else None
    interpolation = Interpolation(job.interpolation) if job.interpolation else None
    stage("load")
    frame, bad = draw_frames(
        scene,
        size,
        model,
        interpolation,
        job.msaa,
        color_path=job.outputs.get("color"),
        png_bits=job.png_bits,
        transparent=job.transparent,
        linear=job.linear_png,
        extras=any(k in job.outputs for k in ("depth", "normal", "id")),
        measured=set(job.outputs) != {"color"},
    )
    stage("render")
    if bad:
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    data = None
    if write:
        _write(job, job.outputs, frame, scene)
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
    except ShadeError as exc:
        result = JobResult(job.index, False, str(exc))
    except OSError as exc:
        where = f"{exc.filename}: " if exc.filename else ""
        result = JobResult(job.index, False, f"{where}{exc.strerror or exc}")
    except MemoryError:
        result = JobResult(job.index, False, "out of memory")
    except Exception as exc:  # a bug, not bad input: still one line, and the batch goes on
        result = JobResult(job.index, False, f"internal error: {type(exc).__name__}: {exc}")
    result.seconds = time.perf_counter() - start
    return result
