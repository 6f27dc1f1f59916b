"""``shade render``: a scene or mesh to a PNG (and optional float, error-map outputs)."""

import argparse
import sys
import time
from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError
from renderer.io import outputs, request
from renderer.scene.materials import ShadingModel

RENDER_HELP = """\
Render scenes offscreen to PNGs (and, from the same frame, float, depth, normal and id images).

INPUT is a scene file (.toml), a mesh file (obj, ply, stl, off, glb, gltf: framed by a default camera
and light), the name of a built-in scene (three_colours: a colour per model) or of a sample mesh
(spot, ...: shade meshes lists them), or nothing for the built-in default scene (one sphere under
each model, one material: flat | Gouraud | Phong). Several INPUTs render one after the other on the
same device; then -o (and every other output) names a folder
(an existing one, or a path ending in /) or a pattern with {stem}, the INPUT's file name without its
suffix: -o out/{stem}.png --depth-out out/{stem}_depth.npy.

The PNG is the display image: the linear result clamped to [0, 1] and sRGB-encoded (--linear-png
writes the clamped linear values instead; --png-bits 16 writes 16 bits per channel; --transparent
writes RGBA whose alpha is the coverage). An 8-bit PNG alone is drawn into an 8-bit target (the GPU
clamps and encodes); with any other output the frame is drawn in float and the PNG made from it.
For measuring, --float-out writes the unclamped linear float32 array (H×W×4: RGB, alpha = coverage: 1
where geometry covers the pixel centre, 0 elsewhere; with --msaa 4 it is the fraction of samples
covered, and the colour has half-float precision); .exr writes the same as OpenEXR (pip install
'shade-wgpu[exr]').

--depth-out, --normal-out and --id-out come from the same draw as the colour (msaa 1):
  depth   float32 H×W, view-space distance along the viewing direction (world units), 0 uncovered;
          .npy, .exr (channel Z) or .png (16-bit, round(depth × --depth-scale), default 1000)
  normal  float32 H×W×3, the unit world-space normal each model shades with, 0 uncovered;
          .npy, .exr (R, G, B = x, y, z) or .png (16-bit RGB of (n + 1) / 2)
  id      int32 H×W, the node's index in the scene's drawable order (see README), -1 uncovered;
          .npy or .png (16-bit, id + 1)
"""

# The files one render writes, from the output table (renderer/io/outputs.py): (attribute, option, the
# kind of array it holds, the suffixes it may have, its file name inside a folder).
OUTPUTS = (
    ("output", "-o", "color", outputs.IMAGE_SUFFIXES, "{stem}.png"),
    ("float_out", "--float-out", "color", outputs.FLOAT_SUFFIXES, "{stem}.npy"),
    *(
        (f"{k.name}_out", k.cli_option, k.name, k.suffixes, f"{{stem}}_{k.name}{k.suffixes[0]}")
        for k in outputs.EXTRA
    ),
    ("error_map", "--error-map", "color", outputs.IMAGE_SUFFIXES, "{stem}_error.png"),
)
# Why each colour file may have only some of the colour's suffixes.
_ONLY = {"float_out": "{} (the PNG is -o)", "output": "an image: {}", "error_map": "an image: {}"}


def add_parser(sub) -> None:
    r = sub.add_parser(
        "render",
        help="render a scene or mesh to a PNG",
        description=RENDER_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument(
        "inputs",
        nargs="*",
        type=Path,
        metavar="INPUT",
        help="scene .toml or mesh files (none: the default scene)",
    )
    r.add_argument(
        "-o",
        "--output",
        default="render.png",
        metavar="PNG",
        help="the image (default: render.png); with several INPUTs a folder or a pattern with {stem}",
    )
    r.add_argument(
        "--model",
        choices=request.MODELS,
        help="shading model for every node, overriding the scene's (default: the scene's)",
    )
    r.add_argument(
        "--interpolation",
        choices=request.INTERPOLATIONS,
        help="Gouraud colour interpolation for every node: perspective-correct or screen-space linear "
        "(default: each node's `interpolation`, else perspective)",
    )
    r.add_argument(
        "--size", type=common.size, metavar="WxH", help="image size (default: the scene's, or 512x512)"
    )
    r.add_argument(
        "--msaa", type=common.msaa, default=1, metavar="{1,4}", help="samples per pixel (default 1)"
    )
    r.add_argument("--float-out", metavar="FILE.npy|.exr", help="also write the linear float32 image (H×W×4)")
    for k in outputs.EXTRA:
        suffixes = ", ".join(k.suffixes)
        r.add_argument(k.cli_option, metavar="FILE", help=f"also write the {k.label} ({suffixes})")
    r.add_argument(
        "--depth-scale",
        type=common.positive,
        default=1000.0,
        metavar="S",
        help="a depth PNG stores round(depth × S) in 16 bits (default 1000: millimetres for metres)",
    )
    r.add_argument("--transparent", action="store_true", help="RGBA PNG, alpha = coverage")
    r.add_argument(
        "--png-bits", type=int, choices=request.PNG_BITS, default=8, help="bits per PNG channel (default 8)"
    )
    r.add_argument("--background", type=common.rgb, metavar="R,G,B", help="linear background colour")
    r.add_argument("--linear-png", action="store_true", help="write clamped linear values, not sRGB")
    r.add_argument(
        "--normals",
        choices=request.NORMALS,
        default="auto",
        help="vertex normals of a mesh-file INPUT: auto (default) uses the file's own if valid, else area-"
        "weighted with a 60° crease; file insists on them; the others compute them",
    )
    r.add_argument(
        "--crease",
        type=common.crease,
        metavar="DEG",
        help="split vertices where faces meet at more than DEG degrees (mesh-file INPUT)",
    )
    r.add_argument(
        "--error-budget",
        type=_budget,
        metavar="E|flip:E",
        help="for built-in spheres and tori, pick the cheapest model and tessellation whose RMSE measured by "
        "shade bench accuracy (on its reference view) is at most E — or with flip:E whose mean FLIP (what "
        "a viewer sees at --ppd) is at most E — and say what was picked",
    )
    r.add_argument(
        "--ppd",
        type=common.positive,
        help="the viewing distance of --error-budget flip:E, pixels per degree (default: the table's, 67.0)",
    )
    r.add_argument(
        "--accuracy-table",
        type=Path,
        metavar="FILE",
        help="the table --error-budget chooses from: a shade bench accuracy accuracy.json (default: the "
        "packaged one, measured on lavapipe)",
    )
    r.add_argument("--timings", action="store_true", help="print where the time went, stage by stage")
    r.add_argument(
        "--error-map",
        metavar="FILE.png",
        help="also write |image − reference| (Phong on 16× finer built-in shapes), colour-mapped",
    )
    r.add_argument(
        "--confine",
        type=Path,
        metavar="DIR",
        help="every mesh and texture a scene file names must resolve inside DIR, links followed: for "
        "rendering scene files you did not write (a scene file is otherwise trusted like a script)",
    )
    r.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    common.add_camera_options(r)
    common.add_rasterizer_options(r)


def _budget(text: str) -> tuple[str, float]:
    """--error-budget: E (an RMSE), rmse:E or flip:E."""
    if ":" not in text:
        return "rmse", common.positive(text)
    from renderer.measure.budget import parse_budget

    try:
        return parse_budget(text)
    except ShadeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _count(n: int, noun: str) -> str:
    """ "1 node", "5 nodes"."""
    return f"{n:,} {noun}{'s' * (n != 1)}"


def _stem(path: Path | None) -> str:
    return "default" if path is None else path.stem


def output_paths(args) -> list[dict[str, Path]]:
    """Per INPUT, the file each requested output goes to: {stem} patterns and folders resolved, every
    path checked (writable folder, a suffix the output allows, no two the same) before any work."""
    from renderer.io import image_io

    inputs = args.inputs or [None]
    stems = [_stem(p) for p in inputs]
    if len(set(stems)) != len(stems):
        dup = next(s for s in stems if stems.count(s) > 1)
        raise ShadeError(f"two INPUTs have the file name {dup!r}: their outputs would overwrite each other")
    plans: list[dict[str, Path]] = [{} for _ in inputs]
    for attr, option, kind, allowed, in_folder in OUTPUTS:
        text = getattr(args, attr)
        if text is None:
            continue
        folder = text.endswith(("/", "\\")) or Path(text).is_dir()
        if folder:
            text = str(Path(text) / in_folder)
        elif "{stem}" not in text and len(inputs) > 1:
            raise ShadeError(
                f"{option} {text}: with several INPUTs, name a folder or a pattern with {{stem}}"
            )
        for plan, stem in zip(plans, stems, strict=True):
            path = Path(text.replace("{stem}", stem))
            if folder:
                path.parent.mkdir(parents=True, exist_ok=True)
            image_io.check_output(path, kind)
            if image_io.suffix_of(path) not in allowed:
                listed = " or ".join(allowed) if len(allowed) == 2 else ", ".join(allowed)
                raise ShadeError(f"{path}: {option} writes " + _ONLY[attr].format(listed))
            plan[attr] = path
    options = {attr: option for attr, option, *_ in OUTPUTS}
    seen: dict[Path, str] = {}
    for plan in plans:
        for attr, path in plan.items():
            key = path.resolve()
            option = options[attr]
            if key in seen:
                raise ShadeError(f"{path}: {seen[key]} and {option} would write this one file")
            seen[key] = option
    return plans


def request_of(args) -> request.Request:
    """The command line as a render request (every value already checked by the parser, but for the
    outputs' rule: depth, normals and ids are drawn without MSAA)."""
    asked = [k for k in outputs.EXTRA if getattr(args, f"{k.name}_out") is not None]
    request.check_pixel_centres([k.cli_option for k in asked], args.msaa, msaa_option="--msaa 1")
    return request.Request(
        size=args.size,
        model=args.model,
        interpolation=args.interpolation,
        msaa=args.msaa,
        camera=common.camera_options(args),
        rasterizer=args.rasterizer,
        scanline_mode=args.scanline_mode,
        background=args.background,
        outputs=("color", *(k.name for k in asked)),
    )


def run(args) -> int:
    from renderer.io.paths import recording

    with recording():  # every file read is noted, and no output may replace one of them
        return _run(args)


class _Stages:
    """Where the time of one ``shade render`` went (``--timings``): named moments since the start."""

    def __init__(self):
        self.start = time.perf_counter()
        self.marks: list[tuple[str, float]] = []

    def __call__(self, name: str) -> None:
        self.marks.append((name, time.perf_counter()))

    def print(self) -> None:
        previous = self.start
        for name, t in self.marks:
            print(f"  {name:<50} {1e3 * (t - previous):7.1f} ms", file=sys.stderr)
            previous = t
        from renderer.gpu import ffi_cache
        from renderer.gpu.device import adapter_summary
        from renderer.measure.bench_speed import peak_rss_mib

        print(f"  adapter {adapter_summary()}", file=sys.stderr)
        print(f"  {ffi_cache.status()}", file=sys.stderr)
        print(f"  peak RSS {peak_rss_mib():.0f} MiB", file=sys.stderr)


def _run(args) -> int:
    stage = _Stages()
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.io.writer import writes_stdout

    stage("imports")
    req = request_of(args)
    plans = output_paths(args)
    if writes_stdout(*(p for plan in plans for p in plan.values())):
        args.quiet = True  # the image is the output: no summary line mixed into it
    inputs = args.inputs or [None]
    scenes = []
    for path in inputs:  # every INPUT loaded and checked before the first frame
        scene = common.load_input(path, args.normals, args.crease, confine=args.confine, size=args.size)
        scenes.append(req.prepare(scene))
    stage("scenes")
    get_renderer()
    stage("adapter + device")
    since = stage.start
    for path, scene, plan in zip(inputs, scenes, plans, strict=True):
        first = len(scenes) == 1 or path is inputs[0]
        _render_one(args, req, path, scene, plan, first, stage)
        if not args.quiet:
            # Each INPUT's own time: the first's includes start-up and loading; later ones their frame.
            now = time.perf_counter()
            print(_summary(req, scene, plan, now - since))
            since = now
    if args.timings:
        stage.print()
    return 0


def _render_one(args, req: request.Request, path, scene, plan: dict, first: bool, stage: _Stages) -> None:
    """Draw one INPUT's frames and write every output of it, or none."""
    from renderer.app.render_job import draw_frames
    from renderer.io.writer import OutputSet

    for note in scene.notes:
        print(f"shade: note: {note}", file=sys.stderr)
    size = req.size or scene.size
    if args.error_budget is not None:
        from renderer.measure.budget import apply_error_budget

        budget, table = args.error_budget, args.accuracy_table
        for line in apply_error_budget(scene, budget, req.model, table, args.ppd):
            if not args.quiet:
                print(line)
    drawn = ("first frame" if first else f"frame {_stem(path)}") + " (pipelines, upload, draw, readback)"
    frame, bad = draw_frames(
        scene,
        req,
        color_path=plan["output"],
        png_bits=args.png_bits,
        transparent=args.transparent,
        linear=args.linear_png,
        measured=plan.keys() != {"output"},
    )
    stage(drawn)
    if bad:
        raise ShadeError(f"{_stem(path)}: the rendered image has {bad} non-finite pixels; nothing written")
    # Every output of this INPUT is written, or none (a failing --error-map leaves no PNG).
    with OutputSet() as files, files.collect():
        _write(args, req, scene, size, plan, frame)
    stage(f"encode and write {_stem(path)}")


def _write(args, req: request.Request, scene, size, plan: dict, frame: dict) -> None:
    from renderer.io import image_io

    image = frame.get("color")
    if "display" in frame:
        image_io.save_png_8bit(plan["output"], frame["display"])
    else:
        image_io.save_color(
            plan["output"],
            image,
            bits=args.png_bits,
            transparent=args.transparent,
            linear=args.linear_png,
            background=scene.background,
        )
    if "float_out" in plan:
        image_io.save_color(plan["float_out"], image)
    for k in outputs.EXTRA:
        if f"{k.name}_out" in plan:
            image_io.save_output(plan[f"{k.name}_out"], k.name, frame[k.name], depth_scale=args.depth_scale)
    if "error_map" in plan:
        from renderer.measure.compare import single_error_map

        rmse = single_error_map(image, scene, size, plan["error_map"], req.msaa)
        if not args.quiet:
            print(f"{plan['error_map']}: error map, RMSE {rmse:.2e} against Phong on finer tessellations")


def _summary(req: request.Request, scene, plan: dict, seconds: float) -> str:
    """The line ``shade render`` prints for one INPUT."""
    size = req.size or scene.size
    nodes = [n for n, _ in scene.drawables()]
    tris = sum(n.mesh.triangle_count for n in nodes)
    models = sorted({ShadingModel(req.model or n.model or scene.model).value for n in nodes})
    written = ", ".join(str(p) for a, p in plan.items() if a not in ("output", "error_map"))
    return (
        f"{plan['output']}: {size[0]}x{size[1]}, {'/'.join(models)}, {_count(len(nodes), 'node')}, "
        f"{tris:,} triangles, {seconds:.2f} s" + (f"; also {written}" if written else "")
    )
