"""``shade diff REFERENCE TEST``: how different two images look (ꟻLIP), for any images; exit 1 above a
threshold, so a CI job can gate on it (docs/flip.md)."""

import argparse
import sys
from pathlib import Path

from renderer.app.cli import common


def add_parser(sub) -> None:
    c = sub.add_parser(
        "diff",
        help="perceptual difference of two images (FLIP): mean, max, RMSE, error maps; a CI gate",
        description="Compare TEST against REFERENCE as a viewer would see them: NVIDIA's FLIP at a viewing "
        "distance given in pixels per degree. Prints the mean and maximum FLIP (0: identical to the eye, 1: "
        "as different as black and white) and the RMSE in linear RGB. Display images (PNG, 8 or 16 bits, "
        "JPEG, ...) are compared by LDR-FLIP, linear ones (EXR, .npy) by HDR-FLIP. Exits 1 when the mean "
        "(or --fail-max, the maximum) is above the threshold.",
    )
    c.add_argument("reference", type=Path, metavar="REFERENCE", help="the image taken as right")
    c.add_argument("test", type=Path, metavar="TEST", help="the image to judge")
    c.add_argument(
        "-o", "--output", type=Path, help="write the FLIP map in magma (.png and other image types)"
    )
    c.add_argument(
        "--values-out", type=Path, metavar="FILE", help="write the per-pixel FLIP values (.npy or .exr)"
    )
    view = c.add_mutually_exclusive_group()
    view.add_argument(
        "--ppd",
        type=common.positive,
        help="pixels per degree of visual angle (default 67.0: a 0.7 m wide 4K screen seen from 0.7 m)",
    )
    view.add_argument(
        "--screen",
        type=common.numbers(3, "DISTANCE_M,WIDTH_PX,WIDTH_M"),
        metavar="DIST_M,WIDTH_PX,WIDTH_M",
        help="the viewing condition: distance to the screen and its width in pixels and in metres",
    )
    c.add_argument("--range", choices=("ldr", "hdr"), dest="dynamic_range", help="force LDR- or HDR-FLIP")
    c.add_argument(
        "--tonemapper", choices=("aces", "hable", "reinhard"), default="aces", help="HDR-FLIP only"
    )
    c.add_argument("--start-exposure", type=float, metavar="STOPS", help="HDR-FLIP's first exposure")
    c.add_argument("--stop-exposure", type=float, metavar="STOPS", help="HDR-FLIP's last exposure")
    c.add_argument("--exposures", type=common.count(2, 256), metavar="N", help="HDR-FLIP's exposure count")
    c.add_argument(
        "--fail-above", type=_threshold, metavar="FLIP", help="exit 1 when the mean FLIP is above this"
    )
    c.add_argument(
        "--fail-max", type=_threshold, metavar="FLIP", help="exit 1 when any pixel's FLIP is above this"
    )
    c.add_argument("--histogram", action="store_true", help="also print the 100-bin histogram over [0, 1]")


def _threshold(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a FLIP value in [0, 1], got {text!r}")
    return value


def run(args) -> int:
    from renderer.io.image_io import check_float_output, check_image_output
    from renderer.measure import diff, flip

    for path in (args.output,):
        if path is not None:
            check_image_output(path)
    if args.values_out is not None:
        check_float_output(args.values_out)
    ppd = args.ppd or (flip.pixels_per_degree(*args.screen) if args.screen else flip.DEFAULT_PPD)
    if not 0 < ppd < float("inf"):
        raise common.ShadeError(f"--screen gives {ppd:g} pixels per degree; give positive values")
    options = {
        "ppd": ppd,
        "tonemapper": args.tonemapper,
        "start_exposure": args.start_exposure,
        "stop_exposure": args.stop_exposure,
        "num_exposures": args.exposures,
    }
    d = diff.diff_files(args.reference, args.test, args.dynamic_range, **options)
    say = sys.stderr if _stdout_taken(args) else sys.stdout
    for note in d.notes:
        print(f"note: {note}", file=sys.stderr)
    print(d.summary(), file=say)
    if args.histogram:
        print("histogram " + " ".join(str(int(v)) for v in d.result.histogram), file=say)
    _write_maps(args, d, say)
    return _verdict(args, d)


def _stdout_taken(args) -> bool:
    from renderer.io.writer import writes_stdout

    return any(p is not None and writes_stdout(p) for p in (args.output, args.values_out))


def _write_maps(args, d, say) -> None:
    from renderer.io import image_io

    if args.output is not None:
        image_io.save_png_8bit(args.output, d.result.magma)
        print(f"wrote {args.output}", file=say)
    if args.values_out is not None:
        values = d.result.error
        if image_io.suffix_of(args.values_out) == ".exr":
            image_io.save_exr(args.values_out, {"Y": values})
        else:
            image_io.save_npy(args.values_out, values)
        print(f"wrote {args.values_out}", file=say)


def _verdict(args, d) -> int:
    failed = []
    if args.fail_above is not None and d.result.mean > args.fail_above:
        failed.append(f"mean FLIP {d.result.mean:.6f} > {args.fail_above:g}")
    if args.fail_max is not None and d.result.maximum > args.fail_max:
        failed.append(f"max FLIP {d.result.maximum:.6f} > {args.fail_max:g}")
    if failed:
        print(f"shade diff: FAIL: {'; '.join(failed)}", file=sys.stderr)
        return 1
    return 0
