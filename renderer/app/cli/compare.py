"""``shade compare``: the contact sheet of the three models."""

import sys
from pathlib import Path

from renderer.app.cli import common
from renderer.errors import ShadeError


def add_parser(sub) -> None:
    c = sub.add_parser(
        "compare",
        help="a contact sheet: flat | Gouraud | Phong, their error maps, RMSE, edge visibility",
        description="Render INPUT (as for render) with each model and write a sheet: the three images in a "
        "row titled with RMSE against a reference (Phong on 16x finer built-in shapes; file meshes as they "
        "are), edge visibility (mean intensity jump and gradient jump across visible mesh edges: the Mach-"
        "band trigger) and frame time; under them the error maps on one shared scale.",
    )
    c.add_argument("input", nargs="?", type=Path, metavar="INPUT", help="scene .toml or mesh file")
    c.add_argument(
        "-o",
        "--output",
        type=Path,
        default=Path("compare.png"),
        help="the sheet (default compare.png); format from the extension (.png, .jpg, .webp, .tif, .bmp)",
    )
    c.add_argument("--size", type=common.size, metavar="WxH", help="size of each panel (default 320 wide)")
    c.add_argument(
        "--zoom", type=common.rect, metavar="X,Y,W,H", help="also show this region of each panel magnified"
    )
    common.add_camera_options(c)


def run(args) -> int:
    from renderer.io.image_io import check_image_output, pil_writer
    from renderer.io.writer import write_file, writes_stdout
    from renderer.measure.compare import contact_sheet_image, format_panels

    check_image_output(args.output)
    scene = common.load_input(args.input)
    common.apply_camera_options(scene, args)
    # Panels keep the scene's aspect ratio, 320 pixels wide unless --size says otherwise.
    size = args.size or (320, max(1, round(320 * scene.size[1] / scene.size[0])))
    if args.zoom and (args.zoom[0] + args.zoom[2] > size[0] or args.zoom[1] + args.zoom[3] > size[1]):
        raise ShadeError(f"--zoom {','.join(map(str, args.zoom))} lies outside the {size[0]}x{size[1]} panel")
    sheet, data = contact_sheet_image(scene, size, args.zoom)
    write_file(args.output, pil_writer(sheet, args.output), "-o")
    say = sys.stderr if writes_stdout(args.output) else sys.stdout  # the sheet itself may be stdout
    print("\n".join(format_panels(data)), file=say)
    print(f"wrote {args.output}", file=say)
    return 0
