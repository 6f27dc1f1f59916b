"""The ``shade`` command line: argument parsing and one-line errors; the work happens elsewhere."""

import argparse
import sys
import time
from pathlib import Path

from renderer.errors import ShadeError
from renderer.materials import Interpolation, ShadingModel

RENDER_HELP = """\
Render a scene offscreen to a PNG.

INPUT is a scene file (.toml), a mesh file (obj, ply, stl, off, glb, gltf: framed by a default camera
and light), or nothing for the built-in default scene (one sphere under each model: flat | Gouraud |
Phong).

The PNG is the display image: the linear result clamped to [0, 1] and sRGB-encoded (--linear-png
writes the clamped linear values instead). For measuring, --float-out writes the unclamped linear
float32 array (H×W×4: RGB, alpha = coverage: 1 where geometry covers the pixel centre, 0 elsewhere; with
--msaa 4 it is the fraction of samples covered, and the colour has half-float precision).
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage block
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _size(text: str) -> tuple[int, int]:
    from renderer.scene_file import parse_size

    try:
        return parse_size(text)
    except ShadeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _rgb(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(v == v and abs(v) != float("inf") for v in values):
        raise argparse.ArgumentTypeError(f"expected R,G,B (three finite numbers), got {text!r}")
    return values


def _rect(text: str) -> tuple[int, int, int, int]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or min(values) < 0 or values[2] == 0 or values[3] == 0:
        raise argparse.ArgumentTypeError(
            f"expected X,Y,W,H (non-negative integers, W and H > 0), got {text!r}"
        )
    return values


def _msaa(text: str) -> int:
    if text not in ("1", "4"):
        raise argparse.ArgumentTypeError(f"must be 1 or 4, got {text!r}")
    return int(text)


DEMO_KEYS = """keys: 1 2 3 flat / Gouraud / Phong · C side by side · L animate the light · + - tessellation
      I Gouraud perspective/linear · W wireframe · S screenshot · H key help · Esc quit
mouse: drag to orbit · scroll to zoom · right-drag or shift-drag to pan"""
STUDY_NAMES = ["sphere", "torus", "ellipsoid"]
VARIANT_NAMES = ["flat", "gouraud", "gouraud-linear", "phong"]


def _choices(allowed: list[str]):
    def parse(text: str) -> list[str]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(f"{bad[0] if bad else text!r}: choose from {','.join(allowed)}")
        return items

    return parse


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="shade", description="Flat, Gouraud and Phong shading on wgpu.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    r = sub.add_parser(
        "render",
        help="render a scene or mesh to a PNG",
        description=RENDER_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    r.add_argument("-o", "--output", type=Path, default=Path("render.png"), help="PNG (default: render.png)")
    r.add_argument(
        "--model",
        choices=[m.value for m in ShadingModel],
        help="shading model for every node, overriding the scene's (default: the scene's)",
    )
    r.add_argument(
        "--interpolation",
        choices=[i.value for i in Interpolation],
        help="Gouraud colour interpolation for every node: perspective-correct or screen-space linear "
        "(default: each node's `interpolation`, else perspective)",
    )
    r.add_argument("--size", type=_size, metavar="WxH", help="image size (default: the scene's, or 512x512)")
    r.add_argument("--msaa", type=_msaa, default=1, metavar="{1,4}", help="samples per pixel (default 1)")
    r.add_argument("--float-out", type=Path, metavar="FILE.npy", help="also write the linear float32 image")
    r.add_argument("--background", type=_rgb, metavar="R,G,B", help="linear background colour")
    r.add_argument("--linear-png", action="store_true", help="write clamped linear values, not sRGB")
    r.add_argument(
        "--normals",
        choices=["auto", "file", "averaged", "area", "angle", "flat"],
        default="auto",
        help="vertex normals of a mesh-file INPUT: auto (default) uses the file's own if valid, else area-"
        "weighted with a 60° crease; file insists on them; the others compute them",
    )
    r.add_argument(
        "--crease",
        type=float,
        metavar="DEG",
        help="split vertices where faces meet at more than DEG degrees (mesh-file INPUT)",
    )
    r.add_argument(
        "--error-budget",
        type=float,
        metavar="E",
        help="for built-in spheres and tori, pick the cheapest model and tessellation whose RMSE measured by "
        "shade bench accuracy (on its reference view) is at most E, and say what was picked",
    )
    r.add_argument("--timings", action="store_true", help="print where the time went, stage by stage")
    r.add_argument(
        "--error-map",
        type=Path,
        metavar="FILE.png",
        help="also write |image − reference| (Phong on 16× finer built-in shapes), colour-mapped",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")

    t = sub.add_parser(
        "turntable",
        help="render frames orbiting the camera around its target, as numbered PNGs",
        description="Render --frames images of INPUT (as for render) with the camera turned about the "
        "target's vertical axis by 360°/frames each, written as OUTDIR/frame_0000.png …; PNG encoding "
        "overlaps the next frame's rendering.",
    )
    t.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    t.add_argument("-o", "--output", type=Path, default=Path("turntable"), help="output folder")
    t.add_argument("--frames", type=int, default=120, help="number of frames (default 120)")
    t.add_argument("--size", type=_size, metavar="WxH", help="image size (default: the scene's)")
    t.add_argument("--model", choices=[m.value for m in ShadingModel], help="one model for every node")
    t.add_argument("--no-overlap", action="store_true", help="encode each PNG before rendering the next")

    c = sub.add_parser(
        "compare",
        help="a contact sheet: flat | Gouraud | Phong, their error maps, RMSE, edge visibility",
        description="Render INPUT (as for render) with each model and write a sheet: the three images in a "
        "row titled with RMSE against a reference (Phong on 16x finer built-in shapes; file meshes as they "
        "are), edge visibility (mean intensity jump and gradient jump across visible mesh edges: the Mach-"
        "band trigger) and frame time; under them the error maps on one shared scale.",
    )
    c.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    c.add_argument("-o", "--output", type=Path, default=Path("compare.png"), help="PNG (default compare.png)")
    c.add_argument("--size", type=_size, metavar="WxH", help="size of each panel (default 320 wide)")
    c.add_argument(
        "--zoom", type=_rect, metavar="X,Y,W,H", help="also show this region of each panel magnified"
    )

    d = sub.add_parser(
        "demo",
        help="a window showing the three models live (GLFW)",
        description="Open a window on INPUT (as for render; default: the built-in scene) drawn live by "
        "the same renderer as shade render.\n\n" + DEMO_KEYS,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    d.add_argument(
        "--size", type=_size, default=(960, 540), metavar="WxH", help="window size (default 960x540)"
    )
    d.add_argument(
        "--script",
        metavar="ACTIONS",
        help="scripted input, e.g. 'key:2, orbit:30,0, zoom:0.8, resize:640x360, screenshot:a.png, quit'",
    )

    b = sub.add_parser("bench", help="benchmarks that print figures")
    bsub = b.add_subparsers(dest="bench", metavar="BENCH", parser_class=_Parser, required=True)
    f = bsub.add_parser(
        "frame",
        help="warm frame time (render + float readback) of an icosphere",
        description="Median, min and max wall time of warm frames of one icosphere under one point light, "
        "including the rgba32float readback (which also waits for the GPU), after one untimed first frame.",
    )
    f.add_argument("--subdivisions", type=int, default=6, help="icosphere subdivisions (6: 81,920 triangles)")
    f.add_argument(
        "--size", type=_size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    f.add_argument("--model", choices=[m.value for m in ShadingModel], default="phong")
    f.add_argument("--repeats", type=int, default=30, help="timed frames (default 30)")

    sp = bsub.add_parser(
        "speed",
        help="warm frame times per model and size, cold start, peak memory (and peers)",
        description="Median and IQR of warm frames (render + rgba32float readback to NumPy) of an icosphere "
        "with smooth normals under one point light — 1,280, 20,480 and 327,680 triangles at 512x512 and "
        "1920x1080 — for each model; the cold start of shade render (process start to PNG, default scene, "
        "512x512) and its peak RSS. --peers runs the same scenes through moderngl and pygfx (pip install "
        "'.[peers]') in separate processes and prints the ratios.",
    )
    sp.add_argument("--peers", action="store_true", help="also measure moderngl and pygfx, when installed")
    sp.add_argument("--repeats", type=int, default=20, help="timed frames per configuration (default 20)")
    sp.add_argument("--quick", action="store_true", help="512x512 only, up to 20,480 triangles, 5 repeats")
    sp.add_argument(
        "--models",
        type=_choices(["flat", "gouraud", "phong"]),
        default=["flat", "gouraud", "phong"],
        metavar="LIST",
        help="comma-separated, of flat,gouraud,phong",
    )
    sp.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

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
    a.add_argument("-o", "--output", type=Path, default=Path("bench-accuracy"), help="output folder")
    a.add_argument(
        "--size", type=_size, default=(512, 512), metavar="WxH", help="image size (default 512x512)"
    )
    a.add_argument(
        "--surfaces",
        type=_choices(list(STUDY_NAMES)),
        default=list(STUDY_NAMES),
        metavar="LIST",
        help=f"comma-separated, of {','.join(STUDY_NAMES)}",
    )
    a.add_argument(
        "--models",
        type=_choices(VARIANT_NAMES),
        default=VARIANT_NAMES,
        metavar="LIST",
        help=f"comma-separated, of {','.join(VARIANT_NAMES)}",
    )
    a.add_argument(
        "--normals",
        type=_choices(["analytic", "averaged", "area", "angle"]),
        default=["analytic", "averaged"],
        metavar="LIST",
        help="comma-separated, of analytic,averaged,area,angle (default analytic,averaged)",
    )
    a.add_argument("--max-triangles", type=int, default=200_000, help="skip finer tessellations")
    a.add_argument("--repeats", type=int, default=7, help="timed frames per configuration (default 7)")
    a.add_argument(
        "--quick", action="store_true", help="256x256, up to 20,480 triangles, 3 repeats: under a minute"
    )
    a.add_argument(
        "--save-table",
        action="store_true",
        help="also store the results as the table --error-budget chooses from",
    )

    s = sub.add_parser(
        "stress",
        help="run the numerical-stability catalogue on this GPU",
        description="Render each hostile case (NaN normals, degenerate triangles, 1e7 coordinates, extreme "
        "near/far, ...) in rgba32float and print its worst error, NaN count and pass/fail. 'before' is the "
        "same measurement with the fix switched off (naive float32 world space, standard depth, uniform "
        "normal averaging, float32 incremental interpolation). Exit status 1 if any case fails.",
    )
    s.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeatable)")
    return parser


def load_input(path: Path | None, normals: str = "auto", crease: float | None = None):
    from renderer import scene_file
    from renderer.mesh_files import SUFFIXES

    if path is None or path.suffix.lower() == ".toml":
        scene = scene_file.load_default_scene() if path is None else scene_file.load_scene_file(path)
        if normals != "auto" or crease is not None:
            scene.notes.append(
                "--normals and --crease apply to a mesh-file INPUT; in a scene file set "
                "normals and crease per node"
            )
        return scene
    if path.suffix.lower() in SUFFIXES:
        if crease is not None and not 0 < crease <= 180:
            raise ShadeError(f"--crease must be in (0, 180] degrees, got {crease:g}")
        return scene_file.scene_for_mesh(path, normals, crease)
    if not path.exists():
        raise ShadeError(f"{path}: no such file")
    raise ShadeError(f"{path}: not a scene (.toml) or mesh file ({', '.join(sorted(SUFFIXES))})")


def cmd_render(args) -> int:
    start = time.perf_counter()
    stages = []

    def stage(name: str) -> None:
        stages.append((name, time.perf_counter()))

    from renderer import image_io
    from renderer.offscreen_render import get_renderer, render_array

    stage("imports")
    for out in (args.output, args.float_out, args.error_map):
        if out is not None:
            image_io.check_writable(out)
    scene = load_input(args.input, args.normals, args.crease)
    stage("scene")
    for note in scene.notes:
        print(f"shade: note: {note}", file=sys.stderr)
    if args.background is not None:
        scene.background = args.background
    size = args.size or scene.size
    model = ShadingModel(args.model) if args.model else None
    if args.error_budget is not None:
        from renderer.budget import apply_error_budget

        for line in apply_error_budget(scene, args.error_budget, forced_model=model):
            if not args.quiet:
                print(line)
    interpolation = Interpolation(args.interpolation) if args.interpolation else None
    get_renderer()
    stage("adapter + device")
    image = render_array(scene, size, model, interpolation, args.msaa)
    stage("first frame (pipelines, upload, draw, readback)")
    bad = int((~(image == image)).any(axis=2).sum() + (abs(image) == float("inf")).any(axis=2).sum())
    if bad:
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    image_io.save_png(args.output, image, encode_srgb=not args.linear_png)
    if args.float_out is not None:
        image_io.save_npy(args.float_out, image)
    if args.error_map is not None:
        from renderer.compare import single_error_map

        rmse = single_error_map(image, scene, size, args.error_map, args.msaa)
        if not args.quiet:
            print(f"{args.error_map}: error map, RMSE {rmse:.2e} against Phong on finer tessellations")
    stage("encode and write")
    if args.timings:
        previous = start
        for name, t in stages:
            print(f"  {name:<50} {1e3 * (t - previous):7.1f} ms", file=sys.stderr)
            previous = t
    if not args.quiet:
        nodes = [n for n, _ in scene.drawables()]
        tris = sum(n.mesh.triangle_count for n in nodes)
        models = sorted({(model or n.model or scene.model).value for n in nodes})
        print(
            f"{args.output}: {size[0]}x{size[1]}, {'/'.join(models)}, {len(nodes)} nodes, "
            f"{tris:,} triangles, {time.perf_counter() - start:.2f} s"
        )
    return 0


def progress(message: str) -> None:
    """A status line on a terminal's stderr, rewritten in place; nothing when stderr is a file or pipe."""
    if sys.stderr.isatty():
        print(f"\r{message}\033[K", end="", file=sys.stderr, flush=True)


def cmd_compare(args) -> int:
    from renderer.compare import contact_sheet
    from renderer.image_io import check_writable

    check_writable(args.output)
    scene = load_input(args.input)
    # Panels keep the scene's aspect ratio, 320 pixels wide unless --size says otherwise.
    size = args.size or (320, max(1, round(320 * scene.size[1] / scene.size[0])))
    if args.zoom and (args.zoom[0] + args.zoom[2] > size[0] or args.zoom[1] + args.zoom[3] > size[1]):
        raise ShadeError(f"--zoom {','.join(map(str, args.zoom))} lies outside the {size[0]}x{size[1]} panel")
    data = contact_sheet(scene, size, args.output, args.zoom)
    for model, d in data.items():
        e = d["edges"].summary()
        print(
            f"{model.value:<8} RMSE {d['rmse']:.2e}  edges {e['edges']:>4}: intensity jump mean "
            f"{e['intensity_jump']['mean']:.2e} p95 {e['intensity_jump']['p95']:.2e}, gradient jump mean "
            f"{e['gradient_jump']['mean']:.2e} p95 {e['gradient_jump']['p95']:.2e}  {d['ms']:.1f} ms"
        )
    print(f"wrote {args.output}")
    return 0


def cmd_demo(args) -> int:
    from renderer.demo import run_demo

    scene = load_input(args.input)
    return run_demo(scene, args.size, args.script)


def cmd_turntable(args) -> int:
    from renderer.turntable import turntable

    if not 1 <= args.frames <= 100_000:
        raise ShadeError(f"--frames must be 1..100000, got {args.frames}")
    if args.output.exists() and not args.output.is_dir():
        raise ShadeError(f"{args.output}: exists and is not a folder")
    args.output.mkdir(parents=True, exist_ok=True)
    scene = load_input(args.input)
    size = args.size or scene.size
    model = ShadingModel(args.model) if args.model else None
    fps = turntable(scene, args.output, args.frames, size, model, not args.no_overlap, progress)
    progress("")
    print(
        f"{args.output}/frame_0000.png … frame_{args.frames - 1:04d}.png: {size[0]}x{size[1]}, "
        f"{fps:.1f} frames/s"
    )
    return 0


def cmd_bench(args) -> int:
    if args.bench == "accuracy":
        return cmd_bench_accuracy(args)
    if args.bench == "speed":
        return cmd_bench_speed(args)
    if args.bench == "skips":
        from renderer.bench import bench_skips

        rows = bench_skips(progress=progress)
        progress("")
        print(f"{'skip':<34} {'on ms':>8} {'off ms':>8} {'on/off':>7}")
        for name, on, off in rows:
            print(f"{name:<34} {on:>8.2f} {off:>8.2f} {on / off:>7.2f}")
        return 0
    if args.bench == "highlights":
        from renderer.seeing import highlight_sweep

        print(
            f"{'shininess':>9} {'triangles':>9} {'flat':>7} {'gouraud':>8} {'phong':>7}   (peak / exact peak)"
        )
        for r in highlight_sweep():
            row = f"{r['shininess']:>9g} {r['triangles']:>9,} {r['flat']:>7.3f} {r['gouraud']:>8.3f}"
            print(f"{row} {r['phong']:>7.3f}")
        return 0
    from renderer.bench import bench_frame

    if args.repeats < 1:
        raise ShadeError("--repeats must be at least 1")
    r = bench_frame(args.subdivisions, args.size, ShadingModel(args.model), args.repeats, progress)
    print(
        f"{r['model']} {r['triangles']:,} triangles {r['size']}: median {r['median_ms']:.1f} ms "
        f"(min {r['min_ms']:.1f}, max {r['max_ms']:.1f}, n={r['repeats']}), "
        f"first frame {r['first_frame_s']:.2f} s"
    )
    return 0


def cmd_bench_speed(args) -> int:
    import json

    from renderer import bench_speed

    if args.repeats < 1:
        raise ShadeError("--repeats must be at least 1")
    if args.json:
        from renderer.image_io import check_writable

        check_writable(args.json)  # before the benchmark, not after it
    configs = [(s, size) for size in bench_speed.SIZES for s in bench_speed.SUBDIVISIONS]
    if args.quick:
        configs, args.repeats = [(s, (512, 512)) for s in (3, 5)], 5
    models = [ShadingModel(m) for m in args.models]
    result = bench_speed.run(models, configs, args.repeats, args.peers, progress)
    progress("")
    m = result["machine"]
    print(
        f"{m['adapter']}, wgpu {m['wgpu']}, Python {m['python']}, {m['cpu_count']} CPUs; "
        f"median of {args.repeats} warm frames, render + float readback"
    )
    for line in bench_speed.table(result["warm"], result["peers"]):
        print(line)
    cold = result["cold"]
    print(
        f"cold shade render (default scene, 512x512, process start to PNG): median {cold['median_s']:.2f} s "
        f"of {len(cold['runs'])}, peak RSS {cold['peak_rss_mib']:.0f} MiB"
    )
    print(f"peak RSS of this process after the warm sweep: {result['warm_peak_rss_mib']:.0f} MiB")
    for name, peer in result["peers"].items():
        if peer is None:
            print(f"{name} is not installed (pip install '.[peers]'): no {name} figures")
        else:
            print(
                f"{name} ({peer['renderer']}): cold start {peer['cold_median_s']:.2f} s, peak RSS "
                f"{peer['cold_peak_rss_mib']:.0f} MiB cold, {peer['warm_peak_rss_mib']:.0f} MiB warm sweep"
            )
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    return 0


def cmd_bench_accuracy(args) -> int:
    import shutil
    from importlib import resources

    from renderer import accuracy, accuracy_report, image_io

    if args.quick:
        args.size, args.max_triangles, args.repeats = (256, 256), min(args.max_triangles, 20_480), 3
    if args.repeats < 1:
        raise ShadeError("--repeats must be at least 1")
    if args.output.exists() and not args.output.is_dir():
        raise ShadeError(f"{args.output}: exists and is not a folder")
    args.output.mkdir(parents=True, exist_ok=True)  # before the sweep: fail now, not after minutes
    image_io.check_writable(args.output / "accuracy.json")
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
    print(accuracy_report.HEADER)

    def on_result(r, i, n):
        progress("")
        print(accuracy_report.table_row(r), flush=True)
        progress(f"[{'#' * (30 * i // n):<30}] {i}/{n}")

    results = accuracy.run_sweep(sweep, on_result)
    progress("")
    for line in accuracy_report.summary_lines(results):
        print(line)
    paths = accuracy_report.write_outputs(
        results, args.output, accuracy_report.metadata(args.size, args.repeats)
    )
    print("(* = on the Pareto front)  wrote " + ", ".join(str(p) for p in paths.values()))
    if args.save_table:
        target = Path(str(resources.files("renderer.data").joinpath(accuracy_report.TABLE)))
        shutil.copyfile(paths["json"], target)
        print(f"saved as the --error-budget table: {target}")
    return 0


def cmd_stress(args) -> int:
    from renderer import stress

    names = [name for name, _ in stress.CASES]
    for name in args.case or []:
        if name not in names:
            raise ShadeError(f"unknown stress case {name!r}; cases: {', '.join(names)}")
    chosen = [(n, fn) for n, fn in stress.CASES if not args.case or n in args.case]
    rows = []
    for i, (name, fn) in enumerate(chosen):
        progress(f"[{i + 1}/{len(chosen)}] {name}...")
        rows.append((name, fn()))
    progress("")
    print(f"{'case':<18} {'worst error':>11} {'tolerance':>9} {'before fix':>10} {'NaN':>4}  result  what")
    for name, r in rows:
        before = "—" if r.before is None else f"{r.before:.2e}"
        verdict = "pass" if r.passed else "FAIL"
        print(
            f"{name:<18} {r.worst_error:>11.2e} {r.tolerance:>9.0e} {before:>10} {r.nan_count:>4}  "
            f"{verdict:<6}  "
            f"{r.case}: {r.detail}"
        )
    failed = [name for name, r in rows if not r.passed]
    print(f"{len(rows) - len(failed)} passed, {len(failed)} failed")
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        commands = {
            "render": cmd_render,
            "bench": cmd_bench,
            "stress": cmd_stress,
            "turntable": cmd_turntable,
            "demo": cmd_demo,
            "compare": cmd_compare,
        }
        return commands[args.command](args)
    except ShadeError as exc:
        print(f"shade: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): stop quietly, as other command-line tools do
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file or folder the OS refused: one line, like every other error
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"shade: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("shade: interrupted", file=sys.stderr)
        return 130
