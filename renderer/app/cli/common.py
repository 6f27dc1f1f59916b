"""What every command shares: the one-line-error parser, argument validators, input loading, progress."""

import argparse
import math
import sys
from pathlib import Path

# Re-exported (the commands use them as common.<name>); they live in the application layer, which
# batch jobs share without importing the command line.
from renderer.app.inputs import apply_camera_options as apply_camera_options
from renderer.app.inputs import camera_options as camera_options
from renderer.app.inputs import load_input as load_input
from renderer.app.limits import MAX_WORKERS as MAX_WORKERS
from renderer.errors import ShadeError
from renderer.scene.checks import not_one_of


class Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage block
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")

    def _check_value(self, action, value):
        # argparse's own check of ``choices=`` (options and command names), in the wording every other
        # door uses for a value outside a set (renderer.scene.checks.not_one_of)
        if action.choices is not None and value not in action.choices:
            raise argparse.ArgumentError(action, not_one_of(value, action.choices))


def size(text: str) -> tuple[int, int]:
    from renderer.io.scene_file import parse_size

    try:
        return parse_size(text)
    except ShadeError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def rgb(text: str) -> tuple[float, float, float]:
    """A linear colour: three finite numbers in [0, 1e6], the one rule of scene files and the API
    (renderer.scene.checks), whatever else is asked for (--float-out or not)."""
    from renderer.scene.checks import COLOR_MAX

    values = _floats(text)
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected R,G,B (three finite numbers), got {text!r}")
    if not all(0.0 <= v <= COLOR_MAX for v in values):
        raise argparse.ArgumentTypeError(f"each channel must be in [0, {COLOR_MAX:g}], got {text!r}")
    return values


def _floats(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        return ()


def within(interval):
    """A number in ``interval`` (a ``renderer.scene.checks.Interval``, where the rule is stated): every
    numeric option is checked by the parser, so a bad value exits 2 with one line, like any other."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if value not in interval:
            raise argparse.ArgumentTypeError(f"expected a number in {interval}, got {text!r}")
        return value

    return parse


def rect(text: str) -> tuple[int, int, int, int]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or min(values) < 0 or values[2] == 0 or values[3] == 0:
        raise argparse.ArgumentTypeError(
            f"expected X,Y,W,H (non-negative integers, W and H > 0), got {text!r}"
        )
    return values


def msaa(text: str) -> int:
    from renderer.io.request import MSAA, one_of

    if text not in [str(m) for m in MSAA]:
        raise argparse.ArgumentTypeError(f"must be {one_of(MSAA)}, got {text!r}")
    return int(text)


def count(low: int = 1, high: int | None = None):
    """An integer option in low..high (``high`` None: no upper bound)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if value < low or (high is not None and value > high):
            bound = f"at least {low}" if high is None else f"{low}..{high}"
            raise argparse.ArgumentTypeError(f"must be {bound}, got {value}")
        return value

    return parse


def crease(text: str) -> float:
    """A crease angle (--crease of render, batch and web): renderer.io.request.CREASE_DEGREES."""
    from renderer.io.request import CREASE_DEGREES

    return within(CREASE_DEGREES)(text)


def positive(text: str) -> float:
    """A finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0 < value < float("inf"):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def folder(text: str) -> Path:
    """An output folder: may not exist yet (``make_folder`` creates it), but must not be a file."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{path}: exists and is not a folder")
    return path


def make_folder(path: Path, probe: str = "frame_0000.png") -> None:
    """Create an output folder and check a file can be written in it, before any long work."""
    from renderer.io.image_io import check_writable

    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ShadeError(f"{path}: cannot create the folder ({exc.strerror})") from None
    check_writable(path / probe)


def choices(allowed: list[str]):
    def parse(text: str) -> list[str]:
        items = [t.strip() for t in text.split(",") if t.strip()]
        bad = [t for t in items if t not in allowed]
        if bad or not items:
            raise argparse.ArgumentTypeError(not_one_of(bad[0] if bad else text, allowed))
        return items

    return parse


def progress(message: str) -> None:
    """A status line on a terminal's stderr, rewritten in place; nothing when stderr is a file or pipe."""
    if sys.stderr.isatty():
        print(f"\r{message}\033[K", end="", file=sys.stderr, flush=True)


def numbers(count: int, what: str):
    """``count`` finite comma-separated numbers within ±1e30 (coordinates, as scene files have them)."""
    from renderer.scene.checks import COORD_MAX

    def parse(text: str) -> tuple[float, ...]:
        values = _floats(text)
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"expected {what} ({count} finite numbers), got {text!r}")
        if not all(abs(v) <= COORD_MAX for v in values):
            raise argparse.ArgumentTypeError(f"each value must be within ±{COORD_MAX:g}, got {text!r}")
        return values

    return parse


def view(text: str) -> tuple[float, float]:
    """--view AZ,EL: two finite numbers of degrees, the elevation in [-90, 90]."""
    from renderer.io.request import ELEVATION

    azimuth, elevation = numbers(2, "AZIMUTH,ELEVATION")(text)
    if elevation not in ELEVATION:
        raise argparse.ArgumentTypeError(f"the elevation must be in {ELEVATION}, got {text!r}")
    return azimuth, elevation


def add_camera_options(p) -> None:
    """--view, --eye, --target, --up, --fov: the same camera options for render, compare and turntable."""
    from renderer.io.request import FOV

    g = p.add_argument_group("camera (override the scene's)")
    g.add_argument(
        "--view",
        type=view,
        metavar="AZ,EL",
        help="look from this direction, degrees: azimuth about +Y from +Z toward +X, elevation up from the "
        "XZ plane; the camera is placed to fit the scene's bounds (default for a mesh file: its front, "
        "19.3,15.9 for one facing +Z as glTF does, 199.3,15.9 for spot.obj, whose '# front -z' says so)",
    )
    g.add_argument(
        "--eye",
        type=numbers(3, "X,Y,Z"),
        metavar="X,Y,Z",
        help="camera position (world); near and far are widened as needed to hold the scene's bounds",
    )
    g.add_argument("--target", type=numbers(3, "X,Y,Z"), metavar="X,Y,Z", help="point looked at (world)")
    g.add_argument("--up", type=numbers(3, "X,Y,Z"), metavar="X,Y,Z", help="up direction (world)")
    g.add_argument(
        "--fov",
        type=within(FOV),
        metavar="DEG",
        help="vertical field of view in degrees (a perspective camera; replaces intrinsics or orthographic)",
    )


def add_rasterizer_options(p) -> None:
    """--rasterizer and --scanline-mode (render and batch): which rasterizer draws, docs/scanline.md."""
    from renderer.io.request import RASTERIZERS, SCANLINE_MODES

    g = p.add_argument_group("rasterizer (docs/scanline.md)")
    g.add_argument(
        "--rasterizer",
        choices=RASTERIZERS,
        help="hardware: the GPU's (the default, or the scene file's `rasterizer`); scanline: the course's "
        "edge walk and spans in a WGSL compute shader, values interpolated in screen space",
    )
    g.add_argument(
        "--scanline-mode",
        choices=SCANLINE_MODES,
        help="how the scanline rasterizer steps its values: incremental, the slide's I += C (default), or "
        "direct, each row and pixel from the edge constants",
    )
