"""The display encoding (linear float → sRGB 8-bit) against the textbook formula, and the PNG settings."""

import io

import numpy as np
import pytest
from PIL import Image

from renderer.io import image_io


def reference_8bit(image: np.ndarray, encode_srgb: bool) -> np.ndarray:
    """IEC 61966-2-1 written out plainly, in float64: NaN → 0, +inf → 1, -inf → 0, clamp, encode."""
    c = np.clip(np.nan_to_num(image[..., :3].astype(np.float64), nan=0.0, posinf=1.0, neginf=0.0), 0, 1)
    if encode_srgb:
        c = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.round(c * 255.0).astype(np.uint8)


def test_to_8bit_matches_the_formula_including_nan_and_infinities():
    rng = np.random.default_rng(7)
    image = rng.uniform(-0.2, 1.2, (64, 80, 4)).astype(np.float32)
    image[:4] = rng.uniform(0.0, 0.004, (4, 80, 4))  # around the linear/power threshold
    image[5, :4, 0] = [np.nan, np.inf, -np.inf, 0.0031308]
    for encode in (True, False):
        got, want = image_io.to_8bit(image, encode), reference_8bit(image, encode)
        # float32 evaluation may round a value lying within 1e-6 of a level boundary the other way
        assert np.abs(got.astype(int) - want).max() <= 1
        assert (got == want).mean() > 0.999
    assert list(image_io.to_8bit(image)[5, :3, 0]) == [0, 255, 0]


def test_save_png_is_lossless_and_compressed(tmp_path):
    rng = np.random.default_rng(3)
    noise = rng.uniform(0, 1, (33, 47, 4)).astype(np.float32)
    image_io.save_png(tmp_path / "noise.png", noise)
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "noise.png")), image_io.to_8bit(noise))
    # A rendered-looking image (dark background, smooth shading) must come out far below its raw size.
    y, x = np.mgrid[0:256, 0:256] / 256.0
    smooth = np.where(((x - 0.5) ** 2 + (y - 0.5) ** 2 < 0.1)[..., None], np.stack([x, y, x * y, x], -1), 0)
    image_io.save_png(tmp_path / "smooth.png", smooth.astype(np.float32))
    assert (tmp_path / "smooth.png").stat().st_size < 256 * 256 * 3 / 4


@pytest.mark.parametrize("shape", [(1, 1, 3), (7, 13, 3), (5, 9, 4), (64, 257, 3), (6, 11)])
def test_encode_png_is_read_back_exactly_by_pillow(shape):
    pixels = np.random.default_rng(sum(shape)).integers(0, 256, shape, dtype=np.uint8)
    data = image_io.encode_png(pixels)
    png = Image.open(io.BytesIO(data))
    png.verify()  # chunk CRCs and structure, by an independent reader
    png = Image.open(io.BytesIO(data))
    assert png.mode == {2: "L", 3: "RGB", 4: "RGBA"}[shape[2] if len(shape) == 3 else 2]
    assert png.size == (shape[1], shape[0])
    np.testing.assert_array_equal(np.asarray(png), pixels)


def test_encode_png_refuses_what_it_cannot_write():
    with pytest.raises(ValueError, match="uint8"):
        image_io.encode_png(np.zeros((4, 4, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"\(4, 4, 2\)"):
        image_io.encode_png(np.zeros((4, 4, 2), dtype=np.uint8))
