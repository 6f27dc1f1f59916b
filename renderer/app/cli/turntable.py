"""``shade turntable``: frames orbiting the camera, as numbered PNGs."""

from pathlib import Path

from renderer.app.cli import common
from renderer.io import request
from renderer.scene.materials import ShadingModel


def add_parser(sub) -> None:
    t = sub.add_parser(
        "turntable",
        help="render frames orbiting the camera around its target, as numbered PNGs",
        description="Render --frames images of INPUT (as for render) with the camera turned about the "
        "target's vertical axis by 360°/frames each, written as OUTDIR/frame_0000.png …; many views are "
        "drawn per submit and the PNGs encoded by a small pool of threads while the next ones render "
        "(docs/views.md). Each frame is the PNG `shade render` writes for its camera.",
    )
    t.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    t.add_argument("-o", "--output", type=common.folder, default=Path("turntable"), help="output folder")
    t.add_argument(
        "--frames", type=common.count(1, 100_000), default=120, help="number of frames (default 120)"
    )
    t.add_argument("--size", type=common.size, metavar="WxH", help="image size (default: the scene's)")
    t.add_argument("--model", choices=request.MODELS, help="one model for every node")
    t.add_argument("--no-overlap", action="store_true", help="encode and write each PNG in the main thread")
    common.add_camera_options(t)


def run(args) -> int:
    from renderer.app.turntable import turntable

    common.make_folder(args.output)
    scene = common.load_input(args.input, size=args.size)
    common.apply_camera_options(scene, args)
    size = args.size or scene.size
    model = ShadingModel(args.model) if args.model else None
    fps = turntable(scene, args.output, args.frames, size, model, not args.no_overlap, common.progress)
    common.progress("")
    print(
        f"{args.output}/frame_0000.png … frame_{args.frames - 1:04d}.png: {size[0]}x{size[1]}, "
        f"{fps:.1f} frames/s"
    )
    return 0
