"""``shade render``: a scene or mesh to a PNG (and optional float, error-map outputs)."""

import argparse
import sys
import time
from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError
from renderer.scene.materials import Interpolation, ShadingModel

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


def add_parser(sub) -> None:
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
    r.add_argument(
        "--size", type=common.size, metavar="WxH", help="image size (default: the scene's, or 512x512)"
    )
    r.add_argument(
        "--msaa", type=common.msaa, default=1, metavar="{1,4}", help="samples per pixel (default 1)"
    )
    r.add_argument("--float-out", type=Path, metavar="FILE.npy", help="also write the linear float32 image")
    r.add_argument("--background", type=common.rgb, metavar="R,G,B", help="linear background colour")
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


def run(args) -> int:
    start = time.perf_counter()
    stages = []

    def stage(name: str) -> None:
        stages.append((name, time.perf_counter()))

    from renderer.gpu.offscreen_render import get_renderer, render_array
    from renderer.io import image_io
    from renderer.measure import metrics

    stage("imports")
    for out in (args.output, args.float_out, args.error_map):
        if out is not None:
            image_io.check_writable(out)
    scene = common.load_input(args.input, args.normals, args.crease)
    stage("scene")
    for note in scene.notes:
        print(f"shade: note: {note}", file=sys.stderr)
    if args.background is not None:
        scene.background = args.background
    size = args.size or scene.size
    model = ShadingModel(args.model) if args.model else None
    if args.error_budget is not None:
        from renderer.measure.budget import apply_error_budget

        for line in apply_error_budget(scene, args.error_budget, forced_model=model):
            if not args.quiet:
                print(line)
    interpolation = Interpolation(args.interpolation) if args.interpolation else None
    get_renderer()
    stage("adapter + device")
    image = render_array(scene, size, model, interpolation, args.msaa)
    stage("first frame (pipelines, upload, draw, readback)")
    bad = metrics.nonfinite_pixels(image)
    if bad:
        raise ShadeError(f"the rendered image has {bad} non-finite pixels; nothing written")
    image_io.save_png(args.output, image, encode_srgb=not args.linear_png)
    if args.float_out is not None:
        image_io.save_npy(args.float_out, image)
    if args.error_map is not None:
        from renderer.measure.compare import single_error_map

        rmse = single_error_map(image, scene, size, args.error_map, args.msaa)
        if not args.quiet:
            print(f"{args.error_map}: error map, RMSE {rmse:.2e} against Phong on finer tessellations")
    stage("encode and write")
    if args.timings:
        previous = start
        for name, t in stages:
            print(f"  {name:<50} {1e3 * (t - previous):7.1f} ms", file=sys.stderr)
            previous = t
        from renderer.gpu import ffi_cache

        print(f"  {ffi_cache.status()}", file=sys.stderr)
    if not args.quiet:
        nodes = [n for n, _ in scene.drawables()]
        tris = sum(n.mesh.triangle_count for n in nodes)
        models = sorted({(model or n.model or scene.model).value for n in nodes})
        print(
            f"{args.output}: {size[0]}x{size[1]}, {'/'.join(models)}, {len(nodes)} nodes, "
            f"{tris:,} triangles, {time.perf_counter() - start:.2f} s"
        )
    return 0
