"""``shade bench frame|speed|skips|textures|scanline|nodes|highlights|accuracy|outputs|flip``: benchmarks that
print figures."""

import os
from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError
from renderer.io import request
from renderer.measure.variants import VARIANTS
from renderer.scene.materials import ShadingModel

STUDY_NAMES = ["sphere", "torus", "ellipsoid"]
VARIANT_NAMES = list(VARIANTS)


def add_parser(sub) -> None:
    b = sub.add_parser("bench", help="benchmarks that print figures")
    bsub = b.add_subparsers(dest="bench", metavar="BENCH", parser_class=common.Parser, required=True)
    f = bsub.add_parser(
        "frame",
        help="warm frame time (render + float readback) of an icosphere",
        description="Median, min and max wall time of warm frames of one icosphere under one point light, "
        "including the rgba32float readback (which also waits for the GPU), after one untimed first frame.",
    )
    f.add_argument(
        "--subdivisions",
        type=common.count(0, 9),
        default=6,
        help="icosphere subdivisions (6: 81,920 triangles)",
    )
    f.add_argument(
        "--size", type=common.size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    f.add_argument("--model", choices=request.MODELS, default="phong")
    f.add_argument("--repeats", type=common.count(1), default=30, help="timed frames (default 30)")
    f.add_argument(
        "--profile",
        action="store_true",
        help="then run the frames again under cProfile and print the 30 costliest functions (cumulative)",
    )

    sp = bsub.add_parser(
        "speed",
        help="warm frame times per model, size and readback; with --peers beside moderngl, wgpu-py, pygfx",
        description="Warm frames (render + readback to NumPy) of an icosphere with smooth normals under one "
        "point "
        "light — 1,280, 20,480 and 327,680 triangles at 512x512 and 1920x1080, and one triangle at 64x64 "
        "(the fixed cost of a frame) — for each model, read back as 8-bit sRGB (display: what a PNG "
        "needs) and as linear float32 (float: what measuring needs); the cold start of shade render "
        "(process start to PNG at 512x512: the default scene and a 20,480-triangle icosphere, beside a "
        "lean moderngl script rendering the same icosphere and shade with wgpu-py's in-line FFI, "
        "alternating runs, with the stages of shade's start) and peak memory. --peers runs the same "
        "workloads (same mesh, culling, light, readback format) through moderngl, a raw wgpu-py loop (the"
        " floor of this stack) and pygfx, each in its own process, interleaved with shade round by round "
        "in shuffled order, and prints shade's ratio to each (the median of the round-by-round ratios, in "
        "wall time and in process CPU time), "
        "the ratios of every round, and the turntable against moderngl's loop writing the same PNGs.",
    )
    sp.add_argument("--peers", action="store_true", help="also measure the peers (pip install -e '.[peers]')")
    sp.add_argument(
        "--rounds", type=common.count(1), default=11, help="interleaved rounds per workload (default 11)"
    )
    sp.add_argument(
        "--frames", type=common.count(1), default=3, help="timed frames per side per round (default 3)"
    )
    sp.add_argument(
        "--quick", action="store_true", help="512x512 only, up to 20,480 triangles, 3 rounds, no turntable"
    )
    sp.add_argument(
        "--cold-only",
        action="store_true",
        help="only the cold-start comparison (about a minute; no warm frames, no peers' warm sweeps)",
    )
    sp.add_argument(
        "--cold-runs", type=common.count(1), default=7, help="timed cold starts per configuration (default 7)"
    )
    sp.add_argument(
        "--models",
        type=common.choices(request.MODELS),
        default=list(request.MODELS),
        metavar="LIST",
        help=f"comma-separated, of {','.join(request.MODELS)}",
    )
    sp.add_argument(
        "--readback",
        type=common.choices(["display", "float"]),
        default=["display", "float"],
        metavar="LIST",
        help="comma-separated, of display (8-bit sRGB) and float (rgba32float)",
    )
    sp.add_argument("--seed", type=int, default=0, help="seed of the shuffled order (default 0)")
    sp.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    t = bsub.add_parser(
        "textures",
        help="what texturing costs per frame, beside the same scene untextured",
        description="Median frame time (render only, GPU synchronised by a one-texel read) of each model on "
        "spot.obj (textured by its MTL) and on a plane filling the view under spot's 1024x1024 texture, "
        "textured and with the textures removed (same meshes, lights, material constants, culling), the two "
        "alternated frame by frame.",
    )
    t.add_argument("--size", type=common.size, default=(1024, 768), help="image WxH (default 1024x768)")
    t.add_argument(
        "--repeats", type=common.count(1), default=20, help="timed frames of each kind (default 20)"
    )
    sc = bsub.add_parser(
        "scanline",
        help="the scanline rasterizer beside the hardware one: coverage agreement, values, frame times",
        description="Coverage agreement and value differences of --rasterizer scanline (both modes) with the "
        "hardware rasterizer on the built-in scenes and the meshes in meshes/ (textures and vertex colours "
        "set aside), the farthest differing pixel centre from a projected edge (float64); then warm frame "
        "times with triangles/s and megapixels/s, the rasterizers alternated frame by frame.",
    )
    sc.add_argument(
        "--size", type=common.size, default=(256, 192), help="coverage image WxH (default 256x192)"
    )
    sc.add_argument(
        "--speed-size", type=common.size, default=(512, 512), help="timed image WxH (default 512x512)"
    )
    sc.add_argument(
        "--repeats", type=common.count(1), default=9, help="timed frames of each kind (default 9)"
    )
    sc.add_argument("--no-coverage", action="store_true", help="only the frame times")
    nd = bsub.add_parser(
        "nodes",
        help="frame time of many small nodes (80-triangle icospheres on a grid), a static frame's profile",
        description="Warm frames of N icospheres of 80 triangles (one shared mesh) on a grid, all in view, "
        "Phong, 8-bit display readback, each scene with its own renderer, the scenes alternated round by "
        "round; medians. --offscreen adds 1,000 visible + 9,000 off-screen nodes under the 1,000-node "
        "camera. Beside each case moderngl's per-object loop and instanced draw (the same grid, light, "
        "Phong, culling and readback) in its own process. Then cProfile of static frames: Python time per "
        "node.",
    )
    nd.add_argument(
        "--counts",
        type=_counts,
        default=[10, 100, 1000],
        metavar="LIST",
        help="comma-separated node counts (default 10,100,1000; each 1..100000)",
    )
    nd.add_argument(
        "--offscreen", action="store_true", help="also 10,000 nodes of which 9,000 are off-screen"
    )
    nd.add_argument("--size", type=common.size, default=(512, 512), metavar="WxH", help="default 512x512")
    nd.add_argument("--rounds", type=common.count(1, 100), default=5, help="alternated rounds (default 5)")
    nd.add_argument(
        "--frames", type=common.count(1, 100), default=3, help="timed frames per case per round (default 3)"
    )
    nd.add_argument("--no-peers", action="store_true", help="without the moderngl and pygfx columns")
    nd.add_argument(
        "--peers",
        type=_peer_list,
        default=["moderngl", "pygfx"],
        metavar="LIST",
        help="which peers beside shade (default moderngl,pygfx; pygfx's 10,000 meshes take minutes)",
    )
    nd.add_argument(
        "--load",
        type=_counts,
        metavar="LIST",
        help="instead of the frame table: load time, first frame, warm frame and memory (RSS beside the "
        "scene file's estimate) of each count from a copies scene file and from the Python API, each in a "
        "fresh process (e.g. 10000,100000)",
    )
    nd.add_argument(
        "--profile-nodes",
        type=common.count(0, 100000),
        default=300,
        help="nodes in the profiled static frame (default 300; 0: no profile)",
    )
    bsub.add_parser(
        "claims",
        help="the course's seven claims about flat, Gouraud and Phong, measured",
        description="The figures the README quotes for the course's claims (tests/test_course_claims.py "
        "bounds them): flat's facet edges, Gouraud's continuity and gradient jumps (perspective and linear), "
        "highlight capture in a large triangle, the Mach-band ratio, Lambert on a cube, and the two Lambert "
        "implementations under a near light. 256x256 on linear float output.",
    )
    fl = bsub.add_parser(
        "flip",
        help="FLIP on the GPU beside flip-evaluator (the reference, C++ on the CPU), paired in one run",
        description="Warm LDR-FLIP of a 1920x1080 and a 512x512 pair by shade's compute passes and by "
        "flip-evaluator, alternated round by round in one process: median wall and CPU time, their "
        "ratio, the two means, and the stages of one GPU run (each submitted alone and waited for).",
    )
    fl.add_argument("--rounds", type=common.count(1), default=5, help="alternated rounds (default 5)")
    bsub.add_parser(
        "skips",
        help="what pipeline specialisation and culling save, side by side",
        description="Median frame time (GPU synchronised) of a 20,480-triangle Phong sphere at 1920x1080 "
        "with each skip on and off in the same run: override-constant specialisation (with and without "
        "specular) and frustum + back-face culling.",
    )
    bsub.add_parser(
        "highlights",
        help="highlight capture per model against the exact sphere, by shininess and tessellation",
        description="Peak rendered highlight over the exact peak (1 = fully captured) for flat, Gouraud and "
        "Phong, for shininess 8…512 and icosphere subdivisions 1…4, with the highlight centred between "
        "the vertices of the coarsest sphere.",
    )

    o = bsub.add_parser(
        "outputs",
        help="accuracy of the depth, normal and id outputs and of each camera against analytic references",
        description="Depth and normal errors of a unit sphere per camera (perspective, orthographic, OpenCV "
        "intrinsics + pose), tessellation and model against a float64 ray cast; depth of an exact plane "
        "near and far (float32 level); the OpenCV formula against a tiny sphere's coverage centroid; "
        "the orthographic silhouette radius against H/ortho_height.",
    )
    o.add_argument("--size", type=common.size, default=(256, 256), metavar="WxH", help="default 256x256")

    bb = bsub.add_parser(
        "batch",
        help="shade batch (1 process, 1 and 2 Dask workers) against N separate shade render processes",
        description="The same N small jobs (the default scene, models cycling flat/gouraud/phong, a "
        "different camera azimuth each, one PNG) through N separate `shade render` processes and through "
        "`shade batch` in one process and on local Dask clusters of 1 and 2 workers, each side a process "
        "timed from start to exit, rounds alternating; then where a job's time goes, from a cProfile of "
        "the in-process batch.",
    )
    bb.add_argument("--jobs", type=common.count(1, 100_000), default=200, help="jobs per side (default 200)")
    bb.add_argument(
        "--size", type=common.size, default=(128, 128), metavar="WxH", help="image size (default 128x128)"
    )
    bb.add_argument(
        "--rounds", type=common.count(1, 100), default=1, help="rounds, alternating the sides (default 1)"
    )
    bb.add_argument("--no-render", action="store_true", help="skip the N shade render processes (slow)")
    bb.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    v = bsub.add_parser(
        "views",
        help="many views per second: shade's multi-view path against a lean moderngl loop, with a timeline",
        description="N views of the 20,480-triangle Phong sphere, orbiting: written as PNGs (shade "
        "turntable against moderngl rendering, reading back 8-bit and encoding each PNG in a worker "
        "thread), rendered alone with 8-bit readback, and as arrays through shade.render(views=...) "
        "against one render() per view; rounds alternated in random order, medians of per-round ratios; "
        "then the timeline of one multi-view run (encode / submit / map per batch). See docs/views.md.",
    )
    v.add_argument("--views", type=common.count(1, 100_000), default=64, help="views per round (default 64)")
    v.add_argument("--size", type=common.size, default=(256, 256), metavar="WxH", help="default 256x256")
    v.add_argument("--rounds", type=common.count(1, 100), default=5, help="rounds (default 5)")
    v.add_argument("--subdivisions", type=common.count(0, 7), default=5, help="icosphere level (default 5)")
    v.add_argument("--seed", type=int, default=0, help="seed of the round order")
    v.add_argument("--batch", type=common.count(1, 256), help="views per submit in the timeline run")
    v.add_argument("--ring", type=common.count(1, 8), help="readback buffers in the timeline run")
    v.add_argument("--layouts", action="store_true", help="also compare layers, separate targets, an atlas")
    v.add_argument(
        "--memory-frames", type=common.count(0, 1_000_000), default=0, metavar="N",
        help="also run an N-frame turntable and print its peak memory after frame 1,000 and N",
    )  # fmt: skip
    v.add_argument(
        "--png-threads", action="store_true",
        help="also write the views' PNGs through the writer alone on 1, 2, 4 and 8 threads (files/s), "
        "and split one PNG's CPU: encode_png (zlib, the rest), the writer",
    )  # fmt: skip
    v.add_argument("--no-peers", action="store_true", help="skip the side by side rounds")
    v.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    a = bsub.add_parser(
        "accuracy",
        help="error against exact images versus run time, per model and tessellation",
        description="Sweep model × interpolation (flat, gouraud, gouraud-linear, phong) × surface (sphere, "
        "torus, ellipsoid) × tessellation × vertex normals (analytic, averaged). Errors are linear RGB on "
        "rgba32float readback against float64 ray-cast exact images, over the pixels both cover (eroded by "
        "one pixel); times are medians of warm frames, render-only (GPU synchronised by a one-texel read) "
        "and with the full float readback. Writes accuracy.csv, accuracy.json and accuracy.png (error vs "
        "time, log axes, Pareto front) to the output folder.",
    )
    a.add_argument("-o", "--output", type=common.folder, default=Path("bench-accuracy"), help="output folder")
    a.add_argument(
        "--ppd",
        type=common.positive,
        default=67.02064514160156,
        help="viewing distance of the FLIP column, pixels per degree (default 67.0: a 0.7 m wide 4K screen "
        "at 0.7 m); --error-budget flip:E chooses from a table measured at the --ppd it is given",
    )
    a.add_argument(
        "--size", type=common.size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    a.add_argument(
        "--surfaces",
        type=common.choices(list(STUDY_NAMES)),
        default=list(STUDY_NAMES),
        metavar="LIST",
        help=f"comma-separated, of {','.join(STUDY_NAMES)}",
    )
    a.add_argument(
        "--models",
        type=common.choices(VARIANT_NAMES),
        default=VARIANT_NAMES,
        metavar="LIST",
        help=f"comma-separated, of {','.join(VARIANT_NAMES)}",
    )
    a.add_argument(
        "--normals",
        type=common.choices(["analytic", "averaged", "area", "angle"]),
        default=["analytic", "averaged"],
        metavar="LIST",
        help="comma-separated, of analytic,averaged,area,angle (default analytic,averaged)",
    )
    a.add_argument("--max-triangles", type=common.count(1), default=200_000, help="skip finer tessellations")
    a.add_argument(
        "--repeats", type=common.count(1), default=7, help="timed frames per configuration (default 7)"
    )
    a.add_argument(
        "--quick", action="store_true", help="256x256, up to 20,480 triangles, 3 repeats: under a minute"
    )
    where = a.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=common.count(1, common.MAX_WORKERS),
        metavar="N",
        help="spread the sweep over a local Dask cluster of N worker processes (errors identical to a local "
        "run; times are measured on workers sharing the machine)",
    )
    where.add_argument("--scheduler", metavar="ADDRESS", help="spread the sweep over a running Dask cluster")
    a.add_argument(
        "--save-table",
        type=Path,
        metavar="FILE",
        help="also copy the results to FILE, a table for shade render --error-budget E --accuracy-table "
        "FILE (the packaged table is never written)",
    )


def _peer_list(text: str) -> list[str]:
    """'moderngl,pygfx' → the peers of ``bench nodes``."""
    import argparse

    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in ("moderngl", "pygfx")]
    if not names or unknown:
        raise argparse.ArgumentTypeError(f"expected moderngl and/or pygfx, comma-separated, got {text!r}")
    return names


def _counts(text: str) -> list[int]:
    """'10,100,1000' → [10, 100, 1000], each 1..100,000."""
    import argparse

    try:
        values = [int(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated integers, got {text[:40]!r}") from None
    if not all(1 <= v <= 100_000 for v in values):
        raise argparse.ArgumentTypeError(f"each count must be 1..100000, got {text[:40]!r}")
    return values


def run(args) -> int:
    return _RUNS.get(args.bench, _run_frame)(args)


def _run_outputs(args) -> int:
    from renderer.measure.outputs_accuracy import report

    for line in report(args.size):
        print(line)
    return 0


def _run_flip(args) -> int:
    from renderer.measure.flip_bench import report as flip_report

    print("\n".join(flip_report(args.rounds)))
    return 0


def _run_skips(args) -> int:
    from renderer.measure.bench import bench_skips, format_skip_counts, format_skips, skip_counts

    print("\n".join(format_skip_counts(skip_counts())))
    rows = bench_skips(progress=common.progress)
    common.progress("")
    print("\n".join(format_skips(rows)))
    return 0


def _run_textures(args) -> int:
    from renderer.measure.bench import bench_textures, format_textures

    rows = bench_textures(args.size, args.repeats, progress=common.progress)
    common.progress("")
    print("\n".join(format_textures(rows, args.size, args.repeats)))
    return 0


def _run_scanline(args) -> int:
    from renderer.measure import scanline_bench as sb

    if not args.no_coverage:
        rows = sb.coverage(args.size, common.progress)
        common.progress("")
        print("\n".join(sb.format_coverage(rows, args.size)))
    rows = sb.speed(args.speed_size, args.repeats, common.progress)
    common.progress("")
    print("\n".join(sb.format_speed(rows, args.speed_size, args.repeats)))
    return 0


def _run_nodes(args) -> int:
    from renderer.measure import nodes_bench as nb

    if args.load:
        from renderer.measure import load_bench

        rows = load_bench.run(args.load, args.size, common.progress)
        common.progress("")
        print("\n".join(load_bench.format_rows(rows, args.size)))
        return 0

    peers = [] if args.no_peers else args.peers
    before = os.getloadavg()
    rows, peers = nb.run(
        args.counts, args.offscreen, args.size, args.rounds, args.frames, common.progress, peers
    )
    common.progress("")
    print("\n".join(nb.format_rows(rows, args.size, args.rounds, args.frames)))
    print("\n".join(peers))
    # The machine may be shared: the load beside the figures says how far to trust them.
    print(
        f"load average (1, 5, 15 min) before: {before[0]:.2f} {before[1]:.2f} {before[2]:.2f}; after: "
        + " ".join(f"{x:.2f}" for x in os.getloadavg())
    )
    if args.profile_nodes:
        print("\n".join(nb.format_profile(nb.profile_static(args.profile_nodes, args.size, 10))))
    return 0


def _run_highlights(args) -> int:
    from renderer.measure.seeing import format_highlight_sweep, highlight_sweep

    print("\n".join(format_highlight_sweep(highlight_sweep())))
    return 0


def _run_claims(args) -> int:
    from renderer.measure import claims

    print("\n".join(claims.format_figures(claims.figures())))
    return 0


def _run_frame(args) -> int:
    from renderer.measure.bench import bench_frame, format_frame

    r = bench_frame(
        args.subdivisions, args.size, ShadingModel(args.model), args.repeats, common.progress, args.profile
    )
    print(format_frame(r))
    if r["profile"]:
        print(r["profile"])
    return 0


def run_views_bench(args) -> int:
    import renderer as shade
    from renderer.app.turntable import turntable
    from renderer.measure import bench_views as bv

    figures, lines = {}, []
    if not args.no_peers:
        options = (args.size, args.views, args.rounds, args.subdivisions, args.seed)
        figures["rounds"] = bv.run(*options, turntable, shade.render, common.progress)
        lines += [*bv.format_views(figures["rounds"]), ""]
    # Both schedules: where each waits, and whether the next batch was encoded meanwhile (docs/views.md).
    for key, ahead in (("timeline", True), ("timeline_map_first", False)):
        common.progress(key)
        figures[key] = bv.timeline(args.size, args.views, args.subdivisions, args.batch, args.ring, ahead)
        lines += [*bv.format_timeline(figures[key]), ""]
    if args.png_threads:
        common.progress("PNG threads")
        figures["png_threads"] = bv.png_threads(args.size, args.views, args.subdivisions, args.rounds)
        lines += [*bv.format_png_threads(figures["png_threads"]), ""]
    if args.layouts:
        common.progress("layouts")
        figures["layouts"] = bv.layouts(args.size, args.views, args.subdivisions)
        lines += bv.format_layouts(figures["layouts"])
    if args.memory_frames:
        common.progress(f"a {args.memory_frames:,}-frame turntable")
        at = min(1000, args.memory_frames)
        figures["memory"] = bv.turntable_memory(
            turntable, args.memory_frames, args.size, args.subdivisions, at
        )
        lines += bv.format_memory(figures["memory"])
    common.progress("")
    print("\n".join(lines))
    if args.json:
        import json

        from renderer.io.writer import write_file

        write_file(args.json, json.dumps(figures, indent=1).encode(), "--json")
    return 0


def run_batch_bench(args) -> int:
    import json
    import os

    from renderer.app.batch_bench import bench

    if not 1 <= args.jobs <= 100_000 or not 1 <= args.rounds <= 100:
        raise ShadeError("--jobs must be 1..100000 and --rounds 1..100")
    if args.json:
        from renderer.io.image_io import check_writable

        check_writable(args.json)
    r = bench(args.jobs, args.size, args.rounds, not args.no_render, common.progress)
    common.progress("")
    n, w = r["jobs"], r["wall"]
    print(
        f"{n} jobs (default scene, {args.size[0]}x{args.size[1]}, flat/gouraud/phong, one PNG each), "
        f"{os.cpu_count()} CPUs, median of {args.rounds} round(s), wall time of each command start to exit"
    )
    print(f"{'side':<42} {'wall s':>8} {'jobs/s':>8} {'start s':>8} {'jobs s':>8} {'vs render':>9}")
    base = w.get("render")
    for side, wall in w.items():
        label = f"{n} × shade render" if side == "render" else f"shade {side}"
        start = f"{r['start'][side]:>8.2f}" if side in r["start"] else f"{'':>8}"
        jobs_s = f"{r['jobs_phase'][side]:>8.2f}" if side in r["jobs_phase"] else f"{'':>8}"
        ratio = f"{base / wall:>8.1f}×" if base else ""
        print(f"{label:<42} {wall:>8.2f} {n / wall:>8.1f} {start} {jobs_s} {ratio}")
    one, two = r["jobs_phase"]["batch --workers 1"], r["jobs_phase"]["batch --workers 2"]
    print(
        f"1 → 2 workers: jobs phase {one / two:.2f}× faster, wall "
        f"{w['batch --workers 1'] / w['batch --workers 2']:.2f}× (start-up included)"
    )
    for side in ("batch", "batch --workers 1"):
        per_job = r["jobs_phase"][side] / n
        print(
            f"shade {side}: {1e3 * per_job:.2f} ms per job in the jobs phase, of which "
            f"{1e3 * r['busy_per_job'][side]:.2f} ms inside the job; the rest "
            f"({1e3 * (per_job - r['busy_per_job'][side]):.2f} ms) is dispatch, results and the manifest"
        )
    for side, stages in r["stages_per_job"].items():
        split = ", ".join(f"{k} {1e3 * v:.2f}" for k, v in stages.items())
        print(f"shade {side}: a job's own clocks (no profiler), ms per job: {split}")
    p = r["profile"]
    print(f"where a job's time goes (cProfile of shade batch in one process, {p['jobs']} jobs, warm):")
    for stage, seconds in p["stages"].items():
        print(f"  {stage:<46} {1e3 * seconds / p['jobs']:>7.2f} ms  {100 * seconds / p['total']:>5.1f} %")
    print(f"  {'total per job':<46} {1e3 * p['total'] / p['jobs']:>7.2f} ms")
    print(
        f"  (of encode + write, the filesystem calls — temporary file, open, close, rename: "
        f"{1e3 * p['filesystem'] / p['jobs']:.2f} ms)"
    )
    if args.json:
        from renderer.io.writer import write_file

        write_file(args.json, json.dumps(r, indent=1).encode("utf-8"), "--json")
    return 0


def run_speed(args) -> int:
    import json

    from renderer.app.turntable import turntable
    from renderer.measure import bench_speed

    if args.json:
        from renderer.io.writer import check_output

        check_output(args.json)  # before the benchmark, not after it
    if args.cold_only:
        from renderer.measure import bench_cold

        cold = bench_cold.run(args.cold_runs, common.progress)
        common.progress("")
        for line in bench_cold.report(cold):
            print(line)
        if args.json:
            from renderer.io.writer import write_file

            write_file(args.json, json.dumps({"cold": cold}, indent=1).encode("utf-8"), "--json")
        return 0
    configs = [(s, size) for size in bench_speed.SIZES for s in bench_speed.SUBDIVISIONS]
    if args.quick:
        configs, args.rounds, args.cold_runs = [(s, (512, 512)) for s in (3, 5)], 3, 1
    models = [ShadingModel(m) for m in args.models]
    result = bench_speed.run(
        models, configs, args.readback, args.rounds, args.frames, args.peers, common.progress,
        shade_turntable=None if args.quick else turntable,
        seed=args.seed, cold_runs=args.cold_runs, inline=not args.quick,
    )  # fmt: skip
    common.progress("")
    _print_speed(args, result)
    if args.json:
        from renderer.io.writer import write_file

        write_file(args.json, json.dumps(result, indent=1).encode("utf-8"), "--json")
    return 0


def _print_speed(args, result: dict) -> None:
    """The speed bench's report: the machine, the sides, the table, the rounds, the turntable race, the
    cold starts, peak memory, the peers missing."""
    from renderer.measure import bench_speed

    m = result["machine"]
    print(
        f"{m['adapter']}, wgpu {m['wgpu']}, Python {m['python']}, {m['cpu_count']} CPUs; {args.rounds} "
        f"rounds x {args.frames} frames per side, interleaved in shuffled order (seed {args.seed}); medians; "
        "render + readback (display: 8-bit sRGB; float: rgba32float); ratio = shade / peer, median of the "
        "rounds' ratios in wall time; cpu = the same in process CPU time (each side's own process, its "
        "driver threads included: steadier than wall time on a loaded machine)"
    )
    for name, info in result["sides"].items():
        print(f"  {name}: {info}")
    for line in bench_speed.table(result):
        print(line)
    if args.peers:
        print(
            "ratios round by round (shade / peer), wall and cpu; the share of pixels equal within 2 levels:"
        )
        for line in bench_speed.round_lines(result):
            print("  " + line)
    race = result["turntable"]
    if race:
        fps = {k: float(sum(v) / len(v)) for k, v in race["fps"].items()}
        print(
            f"turntable {race['frames']} frames 512x512 phong 20,480 tris, PNGs written: shade "
            f"{fps['shade']:.1f} frames/s, moderngl {fps['moderngl']:.1f} (shade/moderngl frames/s per round "
            f"{' '.join(f'{x:.2f}' for x in race['round_ratios'])}; median {race['ratio']:.2f}); "
            f"same picture {100 * race['same_picture']:.1f} %"
        )
    from renderer.measure import bench_cold

    for line in bench_cold.report(result["cold"]):
        print(line)
    print("peak RSS: " + ", ".join(f"{k} {v:.0f} MiB" for k, v in result["peak_rss_mib"].items()))
    for name in result["missing"]:
        print(f"{name} is not installed (pip install -e '.[peers]'): no {name} figures")


def _distributed(workers: int | None, scheduler: str | None, sweep):
    """A ``run_all`` for ``accuracy.run_sweep``: each configuration a task on a Dask cluster."""
    import functools
    import sys
    import uuid

    from renderer.app import cluster
    from renderer.measure import accuracy

    run = uuid.uuid4().hex[:8]

    def run_all(configurations, done) -> None:
        with cluster.connect(workers, scheduler) as where:
            print(f"on {where.description}", file=sys.stderr)
            if where.dashboard:
                print(f"Dask dashboard: {where.dashboard}", file=sys.stderr)
            failed = []
            cluster.run_tasks(
                where,
                functools.partial(accuracy.run_configuration, sweep),
                configurations,
                on_result=done,
                on_error=lambda i, exc: failed.append((i, exc)),
                keys=lambda i: f"shade-accuracy-{i}-{run}",
            )
        if failed:
            i, exc = failed[0]
            c = configurations[i]
            raise ShadeError(f"configuration {c[0]} {c[1]} level {c[2]} {c[4]}: {type(exc).__name__}: {exc}")

    return run_all


def run_accuracy(args) -> int:

    from renderer.io import image_io
    from renderer.io.writer import write_file
    from renderer.measure import accuracy, report

    if args.quick:
        args.size, args.max_triangles, args.repeats = (256, 256), min(args.max_triangles, 20_480), 3
    common.make_folder(args.output, "accuracy.json")  # before the sweep: fail now, not after minutes
    if args.save_table is not None:
        image_io.check_writable(args.save_table)
    sweep = accuracy.Sweep(
        size=args.size,
        surfaces=args.surfaces,
        variants=args.models,
        normals=args.normals,
        max_triangles=args.max_triangles,
        repeats=args.repeats,
        ppd=args.ppd,
    )
    total = sweep.count()
    if total == 0:
        raise ShadeError("the sweep is empty: nothing is at or below --max-triangles")
    print(f"{total} configurations at {args.size[0]}x{args.size[1]}, {args.repeats} timed frames each")
    print(report.HEADER)

    def on_result(r, i, n):
        common.progress("")
        print(report.table_row(r), flush=True)
        common.progress(f"[{'#' * (30 * i // n):<30}] {i}/{n}")

    run_all = None
    if args.workers is not None or args.scheduler is not None:
        run_all = _distributed(args.workers, args.scheduler, sweep)
    results = accuracy.run_sweep(sweep, on_result, run_all)
    common.progress("")
    for line in report.summary_lines(results):
        print(line)
    paths = report.write_outputs(results, args.output, report.metadata(args.size, args.repeats, args.ppd))
    print("(* = on the Pareto front by RMSE, + by FLIP)  wrote " + ", ".join(str(p) for p in paths.values()))
    if args.save_table is not None:
        write_file(args.save_table, paths["json"].read_bytes(), "--save-table")
        print(f"saved the table for --error-budget: use --accuracy-table {args.save_table}")
    return 0


# Each bench's runner (the frame bench when none is named), defined above.
_RUNS = {
    "accuracy": run_accuracy,
    "speed": run_speed,
    "outputs": _run_outputs,
    "batch": run_batch_bench,
    "flip": _run_flip,
    "views": run_views_bench,
    "skips": _run_skips,
    "textures": _run_textures,
    "scanline": _run_scanline,
    "nodes": _run_nodes,
    "highlights": _run_highlights,
    "claims": _run_claims,
}
