"""Two image files compared as a viewer would see them: ꟻLIP (renderer.measure.flip) with its mean, maximum
and maps, and the RMSE in linear RGB beside it — what ``shade diff`` prints and ``renderer.testing`` gates.

Files are probed first (sizes, memory) and decoded only when the pair can be compared. Display images
(PNG and the Pillow formats: sRGB values) are compared by LDR-FLIP; linear ones (EXR, .npy) by HDR-FLIP,
as the reference tool does; ``dynamic_range`` says otherwise. A display image compared with a linear one
is decoded to linear first. Alpha is not compared (ꟻLIP compares colour, as the reference, which reads
RGB only): a note says when it was not all opaque.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import image_read
from renderer.measure import flip as flip_metric


@dataclass
class Diff:
    result: flip_metric.FlipResult
    rmse: float  # linear RGB, all pixels, float64
    notes: list[str] = field(default_factory=list)

    def summary(self) -> str:
        s = self.result.settings
        where = f"{s['range'].upper()}, {s['ppd']:.1f} ppd"
        if s["range"] == "hdr":
            where += f", {s['tonemapper']} over {s['exposures']} exposures"
            where += f" {s['start_exposure']:.2f}..{s['stop_exposure']:.2f}"
        return (
            f"FLIP mean {self.result.mean:.6f}  max {self.result.maximum:.6f}  ({where})\n"
            f"RMSE {self.rmse:.6f} (linear RGB)"
        )


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """float32 sRGB decode, as the reference's (c ≤ 0.04045: c / 12.92; else ((c + 0.055) / 1.055)^2.4)."""
    v = values.astype(np.float32, copy=False)
    curve = np.power((v + np.float32(0.055)) / np.float32(1.055), np.float32(2.4))
    return np.where(v <= np.float32(0.04045), v / np.float32(12.92), curve).astype(np.float32)


def check_pair(reference: Path, test: Path) -> tuple[image_read.ImageInfo, image_read.ImageInfo]:
    """Both files' headers, refused when their sizes differ: before anything is decoded."""
    a, b = image_read.probe(reference), image_read.probe(test)
    if a.size != b.size:
        raise ShadeError(
            f"the images differ in size: {reference.name} is {a.size[0]}x{a.size[1]}, "
            f"{test.name} is {b.size[0]}x{b.size[1]}"
        )
    from renderer.gpu.device import get_device
    from renderer.gpu.flip import check_size

    check_size(get_device(), a.size)
    return a, b


def _alpha_note(name: str, pixels: np.ndarray, info: image_read.ImageInfo) -> list[str]:
    if info.has_alpha and (pixels[..., -1] < 1.0).any():
        return [f"{name}: alpha is not compared (not all opaque); FLIP compares colour only"]
    return []


def _rgb(pixels: np.ndarray) -> np.ndarray:
    if pixels.shape[2] in (1, 2):  # grey (and alpha): repeat the grey
        return np.repeat(pixels[..., :1], 3, axis=2)
    return pixels[..., :3]


def diff_files(reference: Path, test: Path, dynamic_range: str | None = None, **options) -> Diff:
    """ꟻLIP and RMSE of ``test`` against ``reference``; ``options`` as renderer.measure.flip.flip."""
    ref_info, test_info = check_pair(reference, test)
    ref_px, _ = image_read.read(reference)
    test_px, _ = image_read.read(test)
    notes = _alpha_note(reference.name, ref_px, ref_info) + _alpha_note(test.name, test_px, test_info)
    ref_rgb, test_rgb = _rgb(ref_px), _rgb(test_px)
    display = ref_info.encoding == test_info.encoding == "srgb"
    dynamic_range = dynamic_range or ("ldr" if display else "hdr")
    if not display:  # compare in linear values: decode whichever side is display-encoded
        ref_rgb = srgb_to_linear(ref_rgb) if ref_info.encoding == "srgb" else ref_rgb
        test_rgb = srgb_to_linear(test_rgb) if test_info.encoding == "srgb" else test_rgb
    for name, rgb in ((reference.name, ref_rgb), (test.name, test_rgb)):
        _check_finite(name, rgb)
    result = flip_metric.flip(ref_rgb, test_rgb, hdr=dynamic_range == "hdr", srgb=display, **options)
    lin_ref = srgb_to_linear(ref_rgb) if display else ref_rgb
    lin_test = srgb_to_linear(test_rgb) if display else test_rgb
    rmse = float(np.sqrt(np.mean((lin_test.astype(np.float64) - lin_ref) ** 2)))
    return Diff(result, rmse, notes)


def _check_finite(name: str, rgb: np.ndarray) -> None:
    bad = ~np.isfinite(rgb).all(axis=2)
    if bad.any():
        y, x = np.argwhere(bad)[0]
        raise ShadeError(f"{name}: {int(bad.sum())} pixel(s) hold NaN or Inf (the first at x={x}, y={y})")
