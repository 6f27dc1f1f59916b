"""Image regression for anyone's tests: does an image still look like its golden, to a viewer?

``assert_image_matches(image, golden)`` compares an image with a lossless PNG golden by ꟻLIP (the perceptual
difference at a viewing distance, renderer.measure.flip) and, if asked, by the largest 8-bit level
difference. On failure it writes the actual image, an amplified difference image and the FLIP map in magma
beside each other in ``output_dir`` and fails with one line naming them. ``regenerate=True`` (or the
environment variable SHADE_REGENERATE_GOLDENS=1) writes the golden from the image instead. docs/flip.md
has the five-line example.
"""

import os
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError

DEFAULT_MAX_MEAN_FLIP = 0.01  # docs/flip.md: what a mean of 0.01 looks like
REGENERATE_ENV = "SHADE_REGENERATE_GOLDENS"


class ImageMismatch(AssertionError):
    """The image no longer matches its golden (an AssertionError, so pytest reports it as a failure)."""


def to_display_8bit(image, linear: bool = False) -> np.ndarray:
    """(H, W[, 1|3|4]) → (H, W, 3) uint8 display pixels: uint8 as is, floats as display values in [0, 1]
    (``linear=True``: linear values, sRGB-encoded first); alpha is dropped, grey repeated."""
    from renderer.io.image_io import to_8bit

    a = np.asarray(image)
    a = a[..., None] if a.ndim == 2 else a
    if a.ndim != 3 or a.shape[2] not in (1, 3, 4):
        raise ShadeError(f"expected an (H, W), (H, W, 1), (H, W, 3) or (H, W, 4) image, got {a.shape}")
    a = np.repeat(a, 3, axis=2) if a.shape[2] == 1 else a[..., :3]
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    return to_8bit(a.astype(np.float32), encode_srgb=linear)


def assert_image_matches(
    image,
    golden,
    *,
    max_mean_flip: float = DEFAULT_MAX_MEAN_FLIP,
    max_pixel_flip: float | None = None,
    max_level_diff: int | None = None,
    ppd: float | None = None,
    linear: bool = False,
    regenerate: bool | None = None,
    output_dir=None,
) -> float:
    """Fail (ImageMismatch) unless ``image`` matches the PNG ``golden``: mean ꟻLIP at most ``max_mean_flip``,
    every pixel's at most ``max_pixel_flip`` and every channel within ``max_level_diff`` 8-bit levels
    (each when given). Returns the mean ꟻLIP. ``image``: uint8, or float display values in [0, 1]
    (``linear=True``: linear values). Failure artefacts go to ``output_dir`` (default: an ``output``
    folder beside the golden's folder)."""
    from renderer.io.image_io import save_png_8bit

    golden = Path(golden)
    actual = to_display_8bit(image, linear)
    if regenerate is None:
        regenerate = os.environ.get(REGENERATE_ENV, "") not in ("", "0")
    if regenerate:
        golden.parent.mkdir(parents=True, exist_ok=True)
        save_png_8bit(golden, actual)
        return 0.0
    if not golden.is_file():
        raise ImageMismatch(f"missing golden {golden}; regenerate it with {REGENERATE_ENV}=1")
    expected = _expected(golden)
    problems, result = _compare(actual, expected, max_mean_flip, max_pixel_flip, max_level_diff, ppd)
    if problems:
        out = Path(output_dir) if output_dir is not None else golden.parent.parent / "output"
        written = _write_artefacts(out, golden.stem, actual, expected, result)
        raise ImageMismatch(f"{golden.name}: {'; '.join(problems)}; see {', '.join(written)}")
    return result.mean


def _expected(golden: Path) -> np.ndarray:
    from renderer.io import image_read

    pixels, _ = image_read.read(golden)  # 8-bit values / 255 (16-bit goldens are rounded to 8 bits)
    rgb = np.repeat(pixels[..., :1], 3, axis=2) if pixels.shape[2] < 3 else pixels[..., :3]
    return np.round(rgb * 255.0).astype(np.uint8)


def _compare(actual, expected, max_mean, max_pixel, max_levels, ppd):
    from renderer.measure.flip import DEFAULT_PPD, flip

    if expected.shape != actual.shape:
        h, w = expected.shape[:2]
        return [f"image is {actual.shape[1]}x{actual.shape[0]}, golden {w}x{h}"], None
    result = flip(expected, actual, ppd=ppd or DEFAULT_PPD)
    problems = []
    if result.mean > max_mean:
        problems.append(f"mean FLIP {result.mean:.5f} > {max_mean:g}")
    if max_pixel is not None and result.maximum > max_pixel:
        problems.append(f"max FLIP {result.maximum:.5f} > {max_pixel:g}")
    if max_levels is not None:
        levels = np.abs(actual.astype(int) - expected.astype(int)).max(axis=2)
        bad = int((levels > max_levels).sum())
        if bad:
            problems.append(f"{bad} pixels differ by more than {max_levels} levels (max {levels.max()})")
    return problems, result


def _write_artefacts(out: Path, stem: str, actual, expected, result) -> list[str]:
    from renderer.io.image_io import save_png_8bit

    out.mkdir(parents=True, exist_ok=True)
    files = {f"{stem}_actual.png": actual}
    if result is not None:
        diff = np.abs(actual.astype(int) - expected.astype(int))
        files[f"{stem}_diff.png"] = np.clip(diff * 16, 0, 255).astype(np.uint8)  # 1 level shows as 16
        files[f"{stem}_flip.png"] = result.magma
    for name, pixels in files.items():
        save_png_8bit(out / name, pixels)
    return [str(out / name) for name in files]
