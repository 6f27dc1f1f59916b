"""``shade web``: a scene as one self-contained HTML page drawn by the browser's WebGPU."""

import argparse
import sys
from pathlib import Path

from renderer.app.cli import common
from renderer.io import request

WEB_HELP = """\
Write INPUT (as for render: a scene .toml, a mesh file, or nothing for the built-in scene) as one HTML
file that draws it in a browser with WebGPU, offline: the page holds the mesh data, the same WGSL files
shade render compiles (wgsl/, includes resolved), the uniform blocks packed by the same Python code, and
a small script for WebGPU set-up and input. Nothing is fetched from the network.

In the page: the three models and side by side (keys 1 2 3 C), drag to orbit, wheel to zoom, L animates
the light, sliders for shininess and (built-in shapes) tessellation, a caption per model.
Query parameters: ?model=flat|gouraud|phong|compare, ?ui=0 (only the canvas, at the scene's size, at
the top-left), and <body data-ready> marks the first frame on screen. A browser without WebGPU shows a
sentence saying so.
"""


def add_parser(sub) -> None:
    w = sub.add_parser(
        "web",
        help="the scene as a self-contained WebGPU web page",
        description=WEB_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    w.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    w.add_argument("-o", "--output", type=Path, default=Path("page.html"), help="HTML (default: page.html)")
    w.add_argument(
        "--size", type=common.size, metavar="WxH", help="canvas size (default: the scene's, or 512x512)"
    )
    w.add_argument(
        "--model",
        choices=[*request.MODELS, "compare"],
        help="what the page shows first (default: each node's model; ?model= in the address overrides it)",
    )
    w.add_argument(
        "--normals",
        choices=request.NORMALS,
        default="auto",
        help="vertex normals of a mesh-file INPUT (as for render)",
    )
    w.add_argument("--crease", type=common.crease, metavar="DEG", help="crease angle of a mesh-file INPUT")
    w.add_argument(
        "--check",
        action="store_true",
        help="then open the page in headless Chromium (WebGPU on SwiftShader) and compare each model's "
        "canvas with shade render of the same scene and size; prints the agreement per model",
    )
    w.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")


def run(args) -> int:
    from renderer.app.web import build_page, write_page
    from renderer.io.image_io import check_writable

    check_writable(args.output)
    scene = common.load_input(args.input, args.normals, args.crease, size=args.size)
    size = args.size or scene.size
    title = args.input.name if args.input else "the built-in scene"
    page = build_page(scene, size, title, args.model)
    for note in scene.notes:
        print(f"shade: note: {note}", file=sys.stderr)
    write_page(args.output, page)
    if not args.quiet:
        nodes = scene.drawables()
        tris = sum(n.mesh.triangle_count for n, _ in nodes)
        print(
            f"{args.output}: {size[0]}x{size[1]}, {len(nodes)} node{'s' * (len(nodes) != 1)}, "
            f"{tris:,} triangles, "
            f"{len(page) / 2**20:.1f} MiB; open it in a browser with WebGPU"
        )
    if args.check:
        from renderer.app import browser

        print("Chromium (Dawn, SwiftShader) against shade render (wgpu-native), per model:")
        print(browser.HEADER)
        kept: dict = {}
        for result in browser.compare_models(args.output, scene, size, keep=kept):
            print(result.line())
        for line in browser.oracle_lines(scene, size, kept):
            print(line)
    return 0
