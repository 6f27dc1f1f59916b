"""``shade bench frame|speed|skips|textures|highlights|accuracy|outputs``: benchmarks that print figures."""

from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError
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
    f.add_argument("--subdivisions", type=int, default=6, help="icosphere subdivisions (6: 81,920 triangles)")
    f.add_argument(
        "--size", type=common.size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    f.add_argument("--model", choices=[m.value for m in ShadingModel], default="phong")
    f.add_argument("--repeats", type=common.count(1), default=30, help="timed frames (default 30)")

    sp = bsub.add_parser(
        "speed",
        help="warm frame times per model and size, cold start, peak memory (and peers)",
        description="Median and IQR of warm frames (render + rgba32float readback to NumPy) of an icosphere "
        "with smooth normals under one point light — 1,280, 20,480 and 327,680 triangles at 512x512 and "
        "1920x1080 — for each model; the cold start of shade render (process start to PNG at 512x512: the "
        "default scene and a 20,480-triangle icosphere, beside a lean moderngl script rendering the same "
        "icosphere and shade with wgpu-py's in-line FFI, alternating runs, with the stages of shade's start) "
        "and its peak RSS. --peers runs the same scenes through moderngl and pygfx (pip install '.[peers]') "
        "in separate processes and prints the ratios.",
    )
    sp.add_argument(
        "--cold-only",
        action="store_true",
        help="only the cold-start comparison (about a minute; no warm frames, no peers' warm sweeps)",
    )
    sp.add_argument(
        "--cold-runs", type=common.count(1), default=7, help="timed cold starts per configuration (default 7)"
    )
    sp.add_argument("--peers", action="store_true", help="also measure moderngl and pygfx, when installed")
    sp.add_argument(
        "--repeats", type=common.count(1), default=20, help="timed frames per configuration (default 20)"
    )
    sp.add_argument("--quick", action="store_true", help="512x512 only, up to 20,480 triangles, 5 repeats")
    sp.add_argument(
        "--models",
        type=common.choices(["flat", "gouraud", "phong"]),
        default=["flat", "gouraud", "phong"],
        metavar="LIST",
        help="comma-separated, of flat,gouraud,phong",
    )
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
    bsub.add_parser(
        "claims",
        help="the course's seven claims about flat, Gouraud and Phong, measured",
        description="The figures the README quotes for the course's claims (tests/test_course_claims.py "
        "bounds them): flat's facet edges, Gouraud's continuity and gradient jumps (perspective and linear), "
        "highlight capture in a large triangle, the Mach-band ratio, Lambert on a cube, and the two Lambert "
        "implementations under a near light. 256x256 on linear float output.",
    )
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
    a.add_argument(
        "--save-table",
        type=Path,
        metavar="FILE",
        help="also copy the results to FILE, a table for shade render --error-budget E --accuracy-table "
        "FILE (the packaged table is never written)",
    )


def run(args) -> int:
    if args.bench == "accuracy":
        return run_accuracy(args)
    if args.bench == "speed":
        return run_speed(args)
    if args.bench == "outputs":
        from renderer.measure.outputs_accuracy import report

        for line in report(args.size):
            print(line)
        return 0
    if args.bench == "skips":
        from renderer.measure.bench import bench_skips, format_skips

        rows = bench_skips(progress=common.progress)
        common.progress("")
        print("\n".join(format_skips(rows)))
        return 0
    if args.bench == "textures":
        from renderer.measure.bench import bench_textures, format_textures

        rows = bench_textures(args.size, args.repeats, progress=common.progress)
        common.progress("")
        print("\n".join(format_textures(rows, args.size, args.repeats)))
        return 0
    if args.bench == "highlights":
        from renderer.measure.seeing import format_highlight_sweep, highlight_sweep

        print("\n".join(format_highlight_sweep(highlight_sweep())))
        return 0
    if args.bench == "claims":
        from renderer.measure import claims

        print("\n".join(claims.format_figures(claims.figures())))
        return 0
    from renderer.measure.bench import bench_frame, format_frame

    r = bench_frame(args.subdivisions, args.size, ShadingModel(args.model), args.repeats, common.progress)
    print(format_frame(r))
    return 0


def run_speed(args) -> int:
    import json

    from renderer.measure import bench_speed

    if args.json:
        from renderer.io.image_io import check_writable

        check_writable(args.json)  # before the benchmark, not after it
    if args.cold_only:
        from renderer.measure import bench_cold

        cold = bench_cold.run(args.cold_runs, common.progress)
        common.progress("")
        for line in bench_cold.report(cold):
            print(line)
        if args.json:
            args.json.write_text(json.dumps({"cold": cold}, indent=1))
        return 0
    configs = [(s, size) for size in bench_speed.SIZES for s in bench_speed.SUBDIVISIONS]
    if args.quick:
        configs, args.repeats, args.cold_runs = [(s, (512, 512)) for s in (3, 5)], 5, 1
    models = [ShadingModel(m) for m in args.models]
    result = bench_speed.run(
        models, configs, args.repeats, args.peers, common.progress, args.cold_runs, inline=not args.quick
    )
    common.progress("")
    m = result["machine"]
    print(
        f"{m['adapter']}, wgpu {m['wgpu']}, Python {m['python']}, {m['cpu_count']} CPUs; "
        f"median of {args.repeats} warm frames, render + float readback"
    )
    for line in bench_speed.table(result["warm"], result["peers"]):
        print(line)
    from renderer.measure import bench_cold

    for line in bench_cold.report(result["cold"]):
        print(line)
    print(f"peak RSS of this process after the warm sweep: {result['warm_peak_rss_mib']:.0f} MiB")
    for name, peer in result["peers"].items():
        if peer is None:
            print(f"{name} is not installed (pip install -e '.[peers]'): no {name} figures")
        else:
            print(
                f"{name} ({peer['renderer']}): cold start {peer['cold_median_s']:.2f} s, peak RSS "
                f"{peer['cold_peak_rss_mib']:.0f} MiB cold, {peer['warm_peak_rss_mib']:.0f} MiB warm sweep"
            )
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


def run_accuracy(args) -> int:
    import shutil

    from renderer.io import image_io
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

    results = accuracy.run_sweep(sweep, on_result)
    common.progress("")
    for line in report.summary_lines(results):
        print(line)
    paths = report.write_outputs(results, args.output, report.metadata(args.size, args.repeats))
    print("(* = on the Pareto front)  wrote " + ", ".join(str(p) for p in paths.values()))
    if args.save_table is not None:
        shutil.copyfile(paths["json"], args.save_table)
        print(f"saved the table for --error-budget: use --accuracy-table {args.save_table}")
    return 0
