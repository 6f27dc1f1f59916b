"""The one place where values entering a scene are checked: numbers, vectors, colours, choices, and the
scene classes themselves (``check_scene``, which ``Scene.validate`` runs and ``shade.render`` calls before
any GPU work). Everything wrong is a one-line ShadeError naming the parameter or field; nothing is
passed on for the GPU to turn into NaN, Inf, a vanished node or a Python exception.

The bounds are those of the scene file (renderer/io/scene_file.py reads its keys with them):
coordinates, directions and scales within ±1e30 (far inside float32 once made camera-relative); colours,
intensities and shininess in [0, 1e6], so products in the float32 shader cannot overflow to Inf, nor
Inf·0 make a NaN.
"""

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from renderer.errors import ShadeError

COORD_MAX = 1e30
COLOR_MAX = 1e6
MAX_SIZE = 16384  # the WebGPU default for max-texture-dimension-2d; the device's own limit is checked too

_NUMBER_TYPES = (int, float, np.integer, np.floating)


@dataclass(frozen=True)
class Interval:
    """A range a number option obeys, stated once and printed the same by every message: ``[0.01, 179]
    degrees``; ``low_open``: (low, high]. NaN is inside none."""

    low: float
    high: float
    low_open: bool = False
    unit: str = ""

    def __contains__(self, value: float) -> bool:
        return (self.low < value if self.low_open else self.low <= value) and value <= self.high

    def __str__(self) -> str:
        unit = f" {self.unit}" if self.unit else ""
        return f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]{unit}"


def short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters: what a message echoes of a bad value."""
    try:
        text = repr(value)
    except Exception:  # a hostile __repr__ must not replace the message
        text = f"<{type(value).__name__}>"
    text = " ".join(text.split())  # an array's repr spans lines; a message is one
    return text if len(text) <= limit else text[: limit - 1] + "…"


def number(
    value, what: str, lo: float | None = None, hi: float | None = None, positive: bool = False
) -> float:
    """A finite real number (not a bool, not a string) within [lo, hi] (> 0 when ``positive``)."""
    if (
        type(value) is float
        and (lo is None or lo <= value)
        and (hi is None or value <= hi)
        and math.isfinite(value)
        and (not positive or value > 0)
    ):
        return value
    if isinstance(value, bool | np.bool_) or not isinstance(value, _NUMBER_TYPES):
        raise ShadeError(f"{what}: expected a finite number, got {short(value)}")
    try:
        x = float(value)
    except OverflowError:  # an int beyond float range
        x = math.inf
    if not math.isfinite(x):
        raise ShadeError(f"{what}: expected a finite number, got {short(value)}")
    if positive and not x > 0:
        raise ShadeError(f"{what}: must be positive, got {short(value)}")
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise ShadeError(f"{what}: must be in [{lo:g}, {hi:g}], got {short(value)}")
    return x


def integer(value, what: str, lo: int | None = None, hi: int | None = None) -> int:
    """An integer (Python or NumPy; not a bool, not a float such as 4.0) within [lo, hi]."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ShadeError(f"{what}: expected an integer, got {short(value)}")
    n = int(value)
    if (lo is not None and n < lo) or (hi is not None and n > hi):
        raise ShadeError(f"{what}: must be in {lo}..{hi}, got {n}")
    return n


def vector(
    value, what: str, n: int = 3, lo: float = -COORD_MAX, hi: float = COORD_MAX, item: str = "value"
) -> tuple[float, ...]:
    """``n`` finite numbers (a tuple, list or 1-D array; not a string) each within [lo, hi]."""
    # The common case (every field the loaders set), checked without a conversion: a render of a
    # many-node scene checks a few of these per node (three floats unrolled: generators cost more than
    # the test at 100,000 nodes). A NaN fails the comparison.
    if type(value) is tuple and len(value) == n:
        if n == 3:
            a, b, c = value
            if (
                type(a) is float and type(b) is float and type(c) is float
                and lo <= a <= hi and lo <= b <= hi and lo <= c <= hi
            ):  # fmt: skip
                return value
        elif all(type(x) is float for x in value) and all(lo <= x <= hi for x in value):
            return value
    if isinstance(value, np.ndarray):
        items = list(value) if value.ndim == 1 and value.dtype.kind in "iuf" else None
    elif isinstance(value, list | tuple):
        items = list(value)
    else:
        items = None
    if items is None or len(items) != n:
        raise ShadeError(f"{what}: expected {n} finite numbers, got {short(value)}")
    out = []
    for x in items:
        if isinstance(x, bool | np.bool_) or not isinstance(x, _NUMBER_TYPES):
            raise ShadeError(f"{what}: expected {n} finite numbers, got {short(value)}")
        try:
            f = float(x)
        except OverflowError:
            f = math.inf
        if not math.isfinite(f):
            raise ShadeError(f"{what}: expected {n} finite numbers, got {short(value)}")
        out.append(f)
    if not all(lo <= f <= hi for f in out):
        raise ShadeError(f"{what}: each {item} must be in [{lo:g}, {hi:g}], got {short(value)}")
    return tuple(out)


def color(value, what: str) -> tuple[float, float, float]:
    """Three finite numbers in [0, 1e6] (linear RGB; above 1 is an intensity)."""
    return vector(value, what, 3, 0.0, COLOR_MAX, item="channel")


def not_one_of(value, choices: Iterable, show=short) -> str:
    """The one wording of a value outside a fixed set, whichever door it came in by (an option, a job
    or scene file's key, a parameter; the caller, or argparse, puts ``what: `` before it):
    ``must be one of flat, gouraud, phong; got 'toon'``."""
    return f"must be one of {', '.join(str(c) for c in choices)}; got {show(value)}"


def choice(value, what: str, choices: Iterable[str]) -> str:
    """``value`` if it is one of ``choices`` (strings), else a one-line ShadeError naming ``what``."""
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ShadeError(f"{what}: {not_one_of(value, choices)}")
    return value


def size(value, what: str = "size", maximum: int = MAX_SIZE) -> tuple[int, int]:
    """(width, height), two integers each 1..``maximum``."""
    if not isinstance(value, tuple | list) or len(value) != 2:
        raise ShadeError(f"{what}: must be (width, height) integers, got {short(value)}")
    w = integer(value[0], f"{what}[0] (width)", 1, maximum)
    h = integer(value[1], f"{what}[1] (height)", 1, maximum)
    return w, h


def instance(value, what: str, cls, name: str):
    if not isinstance(value, cls):
        raise ShadeError(f"{what}: expected {name}, got {type(value).__name__}")
    return value
