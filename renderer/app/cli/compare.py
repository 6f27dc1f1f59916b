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
    c.add_argument(
        "--profile",
        type=_line,
        metavar="X0,Y0,X1,Y1",
        help="the Mach-band figure: the linear luminance of each model along this line (panel pixels, x "
        "right, y down) plotted under the sheet, the mesh edges it crosses marked, and the intensity and "
        "gradient jump at each edge printed (the same measurement as edge visibility)",
    )
    common.add_camera_options(c)


def _line(text: str) -> tuple[float, float, float, float]:
    import argparse

    from renderer.measure.profile import parse_line

    try:
        return parse_line(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args) -> int:
    from renderer.io.image_io import check_image_output, pil_writer
    from renderer.io.writer import write_file, writes_stdout
    from renderer.measure.compare import contact_sheet_image, format_panels

    check_image_output(args.output)
    scene = common.load_input(args.input, size=args.size)
    common.apply_camera_options(scene, args)
    # Panels keep the scene's aspect ratio, 320 pixels wide unless --size says otherwise.
    size = args.size or (320, max(1, round(320 * scene.size[1] / scene.size[0])))
    if args.zoom and (args.zoom[0] + args.zoom[2] > size[0] or args.zoom[1] + args.zoom[3] > size[1]):
        raise ShadeError(f"--zoom {','.join(map(str, args.zoom))} lies outside the {size[0]}x{size[1]} panel")
    if args.profile and not all(0 <= v <= lim for v, lim in zip(args.profile, size * 2, strict=True)):
        line = ",".join(f"{v:g}" for v in args.profile)
        raise ShadeError(f"--profile {line} lies outside the {size[0]}x{size[1]} panel")
    sheet, data = contact_sheet_image(scene, size, args.zoom, args.profile)
    write_file(args.output, pil_writer(sheet, args.output), "-o")
    say = sys.stderr if writes_stdout(args.output) else sys.stdout  # the sheet itself may be stdout
    print("\n".join(format_panels(data)), file=say)
    if args.profile:
        from renderer.measure.profile import summary_lines

        for model, d in data.items():
            print("\n".join(summary_lines(model.value, d["profile"])), file=say)
    print(f"wrote {args.output}", file=say)
    return 0
