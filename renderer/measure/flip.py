"""ꟻLIP, the perceptual difference of two images at a viewing distance (Andersson et al., HPG 2020; HDR-FLIP,
EG 2021), computed by the compute passes of wgsl/flip.wgsl.

This module holds the metric's numbers and the public call: ``flip(reference, test)``. The parameters are
computed as the reference implementation (flip-evaluator 1.7, its FLIP.h) computes them, in float32 and in
its order of operations — filter radii and weights for the pixels per degree, the colour-difference scale,
and for HDR the exposure range from the tone curve and the reference's luminance — so that the GPU passes
agree with it to float32 rounding (tests/test_flip.py compares them on a set of pairs). docs/flip.md says
what the numbers mean to a user.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from renderer.errors import ShadeError
from renderer.measure.magma import MAGMA

F = np.float32
PI = F(3.14159265358979)
PI_SQ = PI * PI


def pixels_per_degree(distance_m: float, width_px: float, width_m: float) -> float:
    """Pixels per degree of visual angle for a screen ``width_m`` wide with ``width_px`` pixels, seen from
    ``distance_m`` (the reference's calculatePPD, in float32)."""
    return float(F(distance_m) * (F(width_px) / F(width_m)) * (PI / F(180.0)))


# The reference's default: 0.7 m from a 0.7 m wide 3840-pixel screen, 67.02 pixels per degree.
DEFAULT_PPD = pixels_per_degree(0.7, 3840.0, 0.7)

# Contrast sensitivity as sums of Gaussians (paper, eq. 2): a1, b1 per channel Y, Cx, Cz; Cz has a second.
A1, B1 = (F(1.0), F(1.0), F(34.1)), (F(0.0047), F(0.0053), F(0.04))
A2, B2 = (F(0.0), F(0.0), F(13.5)), (F(1.0e-5), F(1.0e-5), F(0.025))
GW = F(0.082)  # the feature detectors' width in degrees
GQC, GPC = F(0.7), F(0.4)

# The tone curves of HDR-FLIP: (c²·a + c·b + c0) / (c²·d + c·e + f0) per channel (Reinhard: luminance).
TONE_MAPPERS = {
    "reinhard": (F(0.0), F(1.0), F(0.0), F(0.0), F(1.0), F(1.0)),
    "aces": (
        F(0.6) * F(0.6) * F(2.51),
        F(0.6) * F(0.03),
        F(0.0),
        F(0.6) * F(0.6) * F(2.43),
        F(0.6) * F(0.59),
        F(0.14),
    ),
    "hable": (F(0.231683), F(0.013791), F(0.0), F(0.18), F(0.3), F(0.018)),
}
# flip-evaluator 1.7 takes the median luminance as at least this (an image mostly black: median 0).
MEDIAN_FLOOR = F(np.finfo(np.float32).eps)

_RGB_TO_XYZ = np.array(
    [
        [F(10135552.0) / F(24577794.0), F(8788810.0) / F(24577794.0), F(4435075.0) / F(24577794.0)],
        [F(2613072.0) / F(12288897.0), F(8788810.0) / F(12288897.0), F(887015.0) / F(12288897.0)],
        [F(1425312.0) / F(73733382.0), F(8788810.0) / F(73733382.0), F(70074185.0) / F(73733382.0)],
    ],
    dtype=np.float32,
)
_INV_ILLUMINANT = (F(1.052156925), F(1.0), F(0.918357670))


def spatial_radius(ppd: float) -> int:
    b_max = max(*B1, *B2)
    return math.ceil(F(3.0) * np.sqrt(b_max / (F(2.0) * PI_SQ)) * F(ppd))


def _gaussian(x2, a, b):
    return a * np.sqrt(PI / b) * np.exp(-PI_SQ * x2 / b)


def _gaussian_sqrt(x2, a, b):  # the square root of a Gaussian's scale: separates the sum of two for Cz
    return np.sqrt(a * np.sqrt(PI / b)) * np.exp(-PI_SQ * x2 / b)


def spatial_filters(ppd: float) -> np.ndarray:
    """(2r + 1, 4) float32: the 1-D contrast-sensitivity weights of Y, Cx and the two of Cz (FLIP.h,
    setSpatialFilters; misc/separatedConvolutions.pdf of the reference)."""
    r = spatial_radius(ppd)
    dx = F(1.0) / F(ppd)
    rows, sums = [], [F(0.0)] * 4
    for i in range(2 * r + 1):
        x2 = F(i - r) * dx
        x2 = x2 * x2
        row = (
            _gaussian(x2, A1[0], B1[0]),
            _gaussian(x2, A1[1], B1[1]),
            _gaussian_sqrt(x2, A1[2], B1[2]),
            _gaussian_sqrt(x2, A2[2], B2[2]),
        )
        rows.append(row)
        sums = [s + v for s, v in zip(sums, row, strict=True)]
    norm_cz = F(1.0) / np.sqrt(sums[2] * sums[2] + sums[3] * sums[3])
    norms = (F(1.0) / sums[0], F(1.0) / sums[1], norm_cz, norm_cz)
    return np.array([[v * n for v, n in zip(row, norms, strict=True)] for row in rows], np.float32)


def feature_radius(ppd: float) -> int:
    return math.ceil(F(3.0) * (F(0.5) * GW * F(ppd)))


def feature_filter(ppd: float) -> np.ndarray:
    """(2r + 1, 4) float32: a Gaussian, its 1st and 2nd derivative (FLIP.h, setFeatureFilter); the
    Gaussian sums to 1, each derivative's positive and negative weights to +1 and −1."""
    sd = F(0.5) * GW * F(ppd)
    r = feature_radius(ppd)
    rows = []
    for i in range(2 * r + 1):
        x = F(i - r)
        g = np.exp(-(x * x) / (F(2.0) * sd * sd))
        rows.append((g, -x * g, (x * x / (sd * sd) - F(1.0)) * g))
    g_sum, pos, neg = F(0.0), [F(0.0), F(0.0)], [F(0.0), F(0.0)]
    for g, dg, ddg in rows:  # in order, in float32, as the reference accumulates
        g_sum += g
        for k, v in enumerate((dg, ddg)):
            if v > 0:
                pos[k] += v
            else:
                neg[k] -= v
    out = np.zeros((len(rows), 4), np.float32)
    for i, (g, dg, ddg) in enumerate(rows):
        out[i, :3] = (g / g_sum, dg / (pos[0] if dg > 0 else neg[0]), ddg / (pos[1] if ddg > 0 else neg[1]))
    return out


def _lab_hunt(rgb) -> tuple:
    xyz = [sum((_RGB_TO_XYZ[r, c] * F(rgb[c]) for c in range(3)), F(0.0)) for r in range(3)]
    t = [v * s for v, s in zip(xyz, _INV_ILLUMINANT, strict=True)]
    delta = F(6.0) / F(29.0)
    factor, term = F(1.0) / (F(3.0) * (delta * delta)), F(4.0) / F(29.0)
    f = [np.power(v, F(1.0) / F(3.0)) if v > delta * (delta * delta) else factor * v + term for v in t]
    lab = (F(116.0) * f[1] - F(16.0), F(500.0) * (f[0] - f[1]), F(200.0) * (f[1] - f[2]))
    return lab[0], F(0.01) * lab[0] * lab[1], F(0.01) * lab[0] * lab[2]


def color_scale() -> tuple[float, float]:
    """cmax, the HyAB^0.7 distance of green and blue (the largest in sRGB), and pccmax = 0.4·cmax."""
    g, b = _lab_hunt((0.0, 1.0, 0.0)), _lab_hunt((0.0, 0.0, 1.0))
    hyab = abs(g[0] - b[0]) + np.sqrt((g[1] - b[1]) * (g[1] - b[1]) + (g[2] - b[2]) * (g[2] - b[2]))
    cmax = np.power(F(hyab), GQC)
    return float(cmax), float(GPC * cmax)


def luminance(rgb: np.ndarray) -> np.ndarray:
    """Linear RGB → luminance, float32, as the reference (0.2126 R + 0.7152 G + 0.0722 B, in that order)."""
    rgb = rgb.astype(np.float32, copy=False)
    return F(0.2126) * rgb[..., 0] + F(0.7152) * rgb[..., 1] + F(0.0722) * rgb[..., 2]


def exposure_range(
    reference: np.ndarray, tonemapper: str = "aces", y_max_median: tuple[float, float] | None = None
) -> tuple[float, float]:
    """HDR-FLIP's start and stop exposure for a linear reference image: from the exposure at which the
    brightest pixel, and the one at which the median luminance, reaches 0.85 after the tone curve (FLIP.h
    computeExposures). The median is taken as at least MEDIAN_FLOOR, as flip-evaluator 1.7 does; so is the
    maximum (an all-black reference, where flip-evaluator stops the process). ``y_max_median``: the two
    luminances when known (flip() selects them on the GPU); else NumPy computes them here."""
    a0, b0, c0, d0, e0, f0 = TONE_MAPPERS[tonemapper]
    t = F(0.85)
    a, b, c = a0 - t * d0, b0 - t * e0, c0 - t * f0
    if a == 0:
        x_max = -c / b
    else:
        d1 = F(-0.5) * (b / a)
        x_max = d1 + np.sqrt(d1 * d1 - c / a)
    if y_max_median is None:
        lum = luminance(reference).ravel()
        y_max_median = (lum.max(), np.partition(lum, lum.size // 2)[lum.size // 2])
    y_max = max(F(y_max_median[0]), MEDIAN_FLOOR)
    y_median = max(F(y_max_median[1]), MEDIAN_FLOOR)
    return float(np.log2(x_max / y_max)), float(np.log2(x_max / y_median))


def exposures(start: float, stop: float, count: int | None = None) -> list[float]:
    """The exposures HDR-FLIP evaluates: ``count`` (default max(2, ⌈stop − start⌉)) steps, ends included."""
    if not start <= stop:
        raise ShadeError(f"the start exposure ({start:g}) must not be above the stop exposure ({stop:g})")
    n = count if count is not None else int(max(F(2.0), np.ceil(F(stop) - F(start))))
    if n < 2:
        raise ShadeError(f"HDR-FLIP needs at least 2 exposures, got {n}")
    step = (F(stop) - F(start)) / F(n - 1)
    return [float(F(start) + F(i) * step) for i in range(n)]


@dataclass
class FlipResult:
    """The ꟻLIP evaluation of one pair: ``error`` per pixel in [0, 1] (H, W float32), its mean, maximum and
    100-bin histogram over [0, 1], the magma map (H, W, 3 uint8, as the reference draws it) and what
    was evaluated (``settings``: ppd, dynamic range, and for HDR the tone mapper and exposures)."""

    error: np.ndarray
    mean: float
    maximum: float
    histogram: np.ndarray
    magma: np.ndarray | None
    settings: dict
    exposure_map: np.ndarray | None = None
    stages: dict = field(default_factory=dict)


def _as_rgb(image, name: str) -> np.ndarray:
    """(H, W), (H, W, 1|3|4) numbers → (H, W, 3) float32 (integers scaled by their type's maximum; alpha
    dropped, as the reference compares colour alone; grey repeated)."""
    a = np.asarray(image)
    if a.dtype.kind not in "fui":
        raise ShadeError(f"{name}: expected an array of numbers, got {a.dtype}")
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4) or 0 in a.shape:
        raise ShadeError(
            f"{name}: expected an (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) image, got {a.shape}"
        )
    if a.dtype.kind in "ui":
        top = np.iinfo(a.dtype).max
        a = a.astype(np.float32) / F(top)
    rgb = a[..., :3] if a.shape[2] >= 3 else np.repeat(a, 3, axis=2)
    rgb = rgb.astype(np.float32, copy=False)
    bad = ~np.isfinite(rgb)
    if bad.any():
        y, x = np.argwhere(bad.any(axis=2))[0]
        raise ShadeError(
            f"{name}: {int(bad.any(axis=2).sum())} pixel(s) hold NaN or Inf (the first at x={x}, y={y})"
        )
    return rgb


def plan(size, ppd: float, hdr: bool, srgb: bool, tonemapper: str, scales, want_magma: bool):
    """The GPU passes' parameters (renderer.gpu.flip.FlipPlan) for one evaluation."""
    from renderer.gpu.flip import FlipPlan

    cmax, pccmax = color_scale()
    coeffs = TONE_MAPPERS[tonemapper]
    return FlipPlan(
        size=size,
        spatial_weights=spatial_filters(ppd),
        feature_weights=feature_filter(ppd),
        cmax=cmax,
        pccmax=pccmax,
        srgb_input=srgb,
        tone_mapper=0 if not hdr else 1 if tonemapper == "reinhard" else 2,
        tone_num=tuple(float(v) for v in coeffs[:3]),
        tone_den=tuple(float(v) for v in coeffs[3:]),
        exposure_scales=tuple(scales),
        magma=MAGMA,
        want_magma=want_magma,
    )


def check_settings(ppd: float, tonemapper: str) -> None:
    if not (isinstance(ppd, (int, float)) and 0 < ppd < math.inf):
        raise ShadeError(f"pixels per degree must be a finite number > 0, got {ppd!r}")
    from renderer.gpu.flip import MAX_FILTER_RADIUS  # what the passes' uniform array of weights holds

    radius = max(spatial_radius(ppd), feature_radius(ppd))
    if radius > MAX_FILTER_RADIUS:
        raise ShadeError(
            f"{ppd:g} pixels per degree needs filters over {radius} pixels: at most {MAX_FILTER_RADIUS}"
        )
    if tonemapper not in TONE_MAPPERS:
        raise ShadeError(f"unknown tone mapper {tonemapper!r}; use one of {', '.join(TONE_MAPPERS)}")


def flip(
    reference,
    test,
    *,
    hdr: bool = False,
    srgb: bool | None = None,
    ppd: float = DEFAULT_PPD,
    tonemapper: str = "aces",
    start_exposure: float | None = None,
    stop_exposure: float | None = None,
    num_exposures: int | None = None,
    magma: bool = True,
    timed: bool = False,
) -> FlipResult:
    """ꟻLIP of ``test`` against ``reference`` ((H, W[, 1|3|4]) arrays, the same size) at ``ppd`` pixels per
    degree. LDR-FLIP (default) takes display values in [0, 1], sRGB-encoded unless ``srgb=False`` (linear;
    values outside [0, 1] are clamped, as the reference does). ``hdr=True``: HDR-FLIP on linear values ≥ 0,
    the largest LDR-FLIP over exposures from ``start_exposure`` to ``stop_exposure`` (default: from the
    reference's luminance, as flip-evaluator does) after ``tonemapper`` (aces, hable, reinhard). Raises
    ShadeError for mismatched sizes, NaN/Inf, or an image too large for this machine."""
    from renderer.gpu.device import get_device
    from renderer.gpu.flip import check_size, luminance_max_median, run_flip

    check_settings(ppd, tonemapper)
    ref_shape, test_shape = np.shape(reference), np.shape(test)
    if ref_shape[:2] != test_shape[:2]:
        raise ShadeError(f"the images differ in size: reference {_size(ref_shape)}, test {_size(test_shape)}")
    device = get_device()
    size = (int(ref_shape[1]), int(ref_shape[0])) if len(ref_shape) >= 2 else (0, 0)
    if min(size) >= 1:
        check_size(device, size)  # before any copy of the pixels is made
    ref, tst = _as_rgb(reference, "reference"), _as_rgb(test, "test")
    settings = {"ppd": float(ppd), "range": "hdr" if hdr else "ldr"}
    scales = [1.0]
    if hdr:
        start, stop = None, None
        if start_exposure is None or stop_exposure is None:
            start, stop = exposure_range(ref, tonemapper, luminance_max_median(device, ref))
        start = start if start_exposure is None else float(start_exposure)
        stop = stop if stop_exposure is None else float(stop_exposure)
        levels = exposures(start, stop, num_exposures)
        scales = [float(np.power(F(2.0), F(e))) for e in levels]
        settings.update(
            tonemapper=tonemapper, start_exposure=start, stop_exposure=stop, exposures=len(levels)
        )
    srgb = (not hdr) if srgb is None else srgb
    settings["srgb"] = srgb
    maps = run_flip(device, plan(size, ppd, hdr, srgb, tonemapper, scales, magma), ref, tst, timed=timed)
    return FlipResult(
        error=maps.error,
        mean=maps.total / (size[0] * size[1]),
        maximum=maps.maximum,
        histogram=maps.histogram,
        magma=None if maps.magma is None else maps.magma[..., :3],
        settings=settings,
        exposure_map=maps.exposure,
        stages=maps.stages,
    )


def _size(shape) -> str:
    return f"{shape[1]}x{shape[0]}" if len(shape) >= 2 else f"shape {shape}"
