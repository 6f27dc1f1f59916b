"""``shade batch``: many renders with one warm renderer per process, here or on a Dask cluster."""

import argparse
import glob
import sys
from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError
from renderer.io import outputs, request

BATCH_HELP = """\
Render many jobs with one warm renderer per process: in this process (default), on a local Dask
cluster of N worker processes (--workers N), or on an existing Dask cluster (--scheduler ADDRESS).

Jobs come from INPUT files (scene .toml or mesh files) × --models × --views, or from a job file
(--jobs FILE: TOML with [defaults] and [[jobs]] tables, or JSON Lines, one job object per line; see the
README). Each output is written by the worker that rendered it, through a temporary name in the
destination folder and a rename: an interrupted or killed run leaves whole files only. The output
folder must be visible to every worker (a shared filesystem), or use --gather to write from here.

Resumable: OUTDIR/shade-batch.jsonl records each finished job with a digest of the job and the bytes of
its input files; a rerun skips what is done and unchanged, and redoes what changed or failed. A failing
job (a corrupt mesh) is recorded with its one-line error and the others go on; the end prints a summary
and the exit status is 1 if any job failed.

  shade batch meshes/*.obj --models flat,gouraud,phong --views 8 -o out/
  shade batch --jobs jobs.toml --workers 2
  shade batch --jobs jobs.jsonl --scheduler tcp://head-node:8786
"""


def add_parser(sub) -> None:
    b = sub.add_parser(
        "batch",
        help="render many jobs with warm renderers, here or on a Dask cluster, resumably",
        description=BATCH_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    b.add_argument("inputs", nargs="*", type=str, metavar="INPUT", help="scene .toml or mesh files (globs)")
    b.add_argument("--jobs", type=Path, metavar="FILE", help="job file: .toml or .jsonl")
    b.add_argument(
        "-o",
        "--output",
        type=Path,
        metavar="OUTDIR",
        help="output folder (default: the job file's output_dir, else batch-out)",
    )
    b.add_argument(
        "--models",
        type=common.choices(request.MODELS),
        metavar="LIST",
        help=f"comma-separated, of {','.join(request.MODELS)}: one job per model (default: the scene's "
        "models)",
    )
    b.add_argument(
        "--views",
        type=common.count(*request.VIEWS),
        metavar="N",
        help="N views per input from azimuths 360°/N apart at elevation 0, each framed to fit, as "
        "shade render --view AZ,0 (default: the input's own camera)",
    )
    b.add_argument("--size", type=common.size, metavar="WxH", help="image size (default: each scene's)")
    b.add_argument("--msaa", type=common.msaa, metavar="{1,4}", help="samples per pixel (default 1)")
    b.add_argument("--interpolation", choices=request.INTERPOLATIONS, help="Gouraud colour interpolation")
    common.add_rasterizer_options(b)
    b.add_argument(
        "--normals",
        choices=request.NORMALS,
        help="vertex normals of mesh-file inputs (as for render)",
    )
    b.add_argument("--crease", type=common.crease, metavar="DEG", help="crease angle of mesh-file inputs")
    b.add_argument("--background", type=common.rgb, metavar="R,G,B", help="linear background colour")
    b.add_argument("--linear-png", action="store_true", help="write clamped linear values, not sRGB")
    b.add_argument(
        "--outputs",
        type=common.choices(["color", "float", *(k.name for k in outputs.EXTRA)]),
        metavar="LIST",
        help="comma-separated, of color (PNG), float (linear float32 .npy), depth, normal, id (.npy; see "
        "shade render --depth-out …) (default: color)",
    )
    b.add_argument("--transparent", action="store_true", help="RGBA PNG, alpha = coverage")
    b.add_argument("--png-bits", type=int, choices=request.PNG_BITS, help="bits per PNG channel (default 8)")
    b.add_argument("--depth-scale", type=common.positive, metavar="S", help="depth PNG scale (default 1000)")
    b.add_argument(
        "--name",
        metavar="PATTERN",
        help="output name without suffix, with {stem} {model} {view} {az} {el} {w} {h} {index} "
        "(default: {stem}-{model}[-v{view:02d}])",
    )
    where = b.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=common.count(1, common.MAX_WORKERS),
        metavar="N",
        help="a local Dask cluster of N worker processes",
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler (tcp://host:8786)")
    b.add_argument(
        "--gather",
        action="store_true",
        help="workers send the files' bytes back and this process writes them (no shared filesystem)",
    )
    b.add_argument("--force", action="store_true", help="redo every job, whatever the manifest says")
    b.add_argument("--manifest", type=Path, metavar="FILE", help="default: OUTDIR/shade-batch.jsonl")
    b.add_argument(
        "--summary",
        type=Path,
        metavar="FILE.json",
        help="also write the summary as JSON (counts, seconds, where, summed stage times, failures)",
    )
    b.add_argument(
        "--confine",
        metavar="DIR",
        help="every file an input names (meshes, textures, MTLs, glTF buffers) must resolve inside DIR, "
        "as shade render --confine",
    )
    b.add_argument("--no-dashboard", action="store_true", help="do not start Dask's dashboard")
    b.add_argument("-q", "--quiet", action="store_true", help="print only failures")


def _defaults(args) -> dict:
    """The command line's job options, as job-file keys (only those given)."""
    d = {}
    if args.models:
        d["model"] = list(args.models)
    if args.views is not None:
        d["views"] = args.views
    if args.size:
        d["size"] = list(args.size)
    keys = ("msaa", "interpolation", "rasterizer", "scanline_mode", "normals", "crease", "name", "png_bits")
    for key in (*keys, "depth_scale"):
        if getattr(args, key) is not None:
            d[key] = getattr(args, key)
    if args.background is not None:
        d["background"] = list(args.background)
    if args.linear_png:
        d["linear_png"] = True
    if args.transparent:
        d["transparent"] = True
    if args.outputs:
        d["outputs"] = list(args.outputs)
    return d


def _expand_inputs(patterns: list[str]) -> list[str]:
    out = []
    for p in patterns:
        if glob.has_magic(p) and not Path(p).exists():
            matches = sorted(glob.glob(p))
            if not matches:
                raise ShadeError(f"{p}: no files match")
            out += matches
        else:
            out.append(p)
    return out


def build_jobs(args):
    """(jobs, output folder) from the command line: INPUTs × options, or the job file."""
    from renderer.app import jobs

    defaults = _defaults(args)
    if args.jobs is not None:
        if args.inputs:
            raise ShadeError("give INPUT files or --jobs FILE, not both")
        expanded, output_dir = jobs.read_job_file(args.jobs, defaults)
    elif args.inputs:
        raw = jobs.layered(defaults, {"input": _expand_inputs(args.inputs)})
        expanded = [(d, "command line") for d in jobs.expand(raw, "command line", Path.cwd())]
        output_dir = None
    else:
        raise ShadeError("nothing to render: give INPUT files (scene .toml or meshes) or --jobs FILE")
    out_dir = Path(args.output or output_dir or "batch-out")
    if "\0" in str(out_dir):
        raise ShadeError("-o: a folder name cannot contain a NUL byte")
    try:
        out_dir = out_dir.resolve()
    except (OSError, RuntimeError):
        raise ShadeError(f"{out_dir}: symbolic link loop") from None
    if out_dir.exists() and not out_dir.is_dir():
        raise ShadeError(f"{out_dir}: exists and is not a folder")
    confine = None
    if args.confine is not None:
        from renderer.io.paths import confined_root

        confine = str(confined_root(Path(args.confine)))
    return jobs.finish(expanded, out_dir, confine), out_dir


def check_own_files(job_list, manifest: Path, summary: Path | None) -> None:
    """The manifest and the summary are files of their own: neither may name a job's output or INPUT,
    nor each other; an existing summary is replaced only if it is one (never a mesh, an image)."""
    from renderer.app.batch import _identity
    from renderer.io.image_io import check_writable

    named = {}
    for job in job_list:
        for kind, path in job.outputs.items():
            named.setdefault(_identity(path), f"job {job.index}'s {kind} output")
        if job.input is not None:
            named.setdefault(_identity(job.input), f"the input of job {job.index}")
    for option, path in (("--manifest", manifest), ("--summary", summary)):
        if path is None:
            continue
        if "\0" in str(path):
            raise ShadeError(f"{option}: a file name cannot contain a NUL byte")
        what = named.get(_identity(str(path)))
        if what is not None:
            raise ShadeError(f"{option} {path}: is {what}; give the {option[2:]} a file of its own")
        named[_identity(str(path))] = f"the {option[2:]}"
    if summary is not None:
        check_writable(summary)
        _check_is_summary(summary)


def _check_is_summary(path: Path) -> None:
    import json
    import stat

    try:
        st = path.stat()
    except OSError:
        return
    if not stat.S_ISREG(st.st_mode) or not st.st_size:
        return  # new, empty, or a device/FIFO the writer writes to in place (as for -o)
    from renderer.io.paths import read_input

    try:
        doc = json.loads(read_input(path, what="summary", confined=False, limit=64 * 2**20).decode("utf-8"))
    except (ValueError, RecursionError, ShadeError):
        doc = None
    if not (isinstance(doc, dict) and "jobs" in doc and "done" in doc):
        raise ShadeError(f"--summary {path}: exists and is not a shade batch summary; not replaced")


def describe(job) -> str:
    parts = [Path(job.input).name if job.input else "default scene"]
    if job.model:
        parts.append(job.model)
    if job.view is not None:
        parts.append(f"view {job.view[0]:g},{job.view[1]:g}")
    return ", ".join(parts)


def run(args) -> int:
    from renderer.app.batch import run_batch
    from renderer.app.manifest import NAME

    if args.workers is not None:
        from renderer.app.cluster import check_workers

        check_workers(args.workers)
    job_list, out_dir = build_jobs(args)
    manifest = args.manifest or out_dir / NAME
    check_own_files(job_list, manifest, args.summary)
    out_dir.mkdir(parents=True, exist_ok=True)

    def on_start(where, todo):
        if args.quiet:
            return
        skipped = len(job_list) - len(todo)
        print(
            f"{len(job_list)} jobs ({skipped} already done) → {out_dir}, on {where.description}",
            file=sys.stderr,
        )
        if where.dashboard:
            print(f"Dask dashboard: {where.dashboard}", file=sys.stderr)

    def on_result(job, result):
        if not result.ok:
            common.progress("")
            print(f"shade: failed: {describe(job)}: {result.error}", file=sys.stderr)

    s = run_batch(
        job_list,
        manifest,
        workers=args.workers,
        scheduler=args.scheduler,
        force=args.force,
        gather=args.gather,
        progress=not args.quiet,
        on_start=on_start,
        on_result=on_result,
        dashboard=not args.no_dashboard,
    )
    _report(args, s, out_dir, manifest)
    return 1 if s.failed else 0


def _report(args, s, out_dir: Path, manifest: Path) -> None:
    """The end of a batch: a note on torn manifest lines, the summary line, the --summary JSON."""
    if s.ignored_lines:
        print(
            f"shade: note: {manifest}: {s.ignored_lines} torn or unreadable line(s) ignored (what they "
            "recorded is run again)",
            file=sys.stderr,
        )
    if not args.quiet or s.failed:
        rate = f" ({s.rate:.1f} jobs/s)" if s.done else ""
        print(
            f"{out_dir}: {s.total} jobs: {s.done} done, {s.skipped} skipped (already done), "
            f"{s.failed} failed; "
            f"{s.seconds:.1f} s{rate} on {s.where}; manifest {manifest}"
        )
    if args.summary is not None:
        import json

        from renderer.io.image_io import write_bytes

        record = {
            "jobs": s.total,
            "done": s.done,
            "skipped": s.skipped,
            "failed": s.failed,
            "seconds": s.seconds,
            "start_seconds": s.start_seconds,
            "jobs_per_second": s.rate,
            "where": s.where,
            "dashboard": s.dashboard,
            "stage_seconds": s.stages,
            "failures": [{"job": j.key, "error": e} for j, e in s.failures],
        }
        write_bytes(args.summary, json.dumps(record, indent=1).encode())
