"""The display encoding (linear float → sRGB 8-bit) against the textbook formula, and the PNG settings."""

import io
import zlib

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


def reference_png(pixels: np.ndarray) -> bytes:
    """A PNG written out plainly from the specification (ISO/IEC 15948): each row a filter byte 0 and its
    samples, built in pure Python; one zlib stream at shade's level; chunks length, type, data, CRC."""
    h, w = pixels.shape[:2]
    c = 1 if pixels.ndim == 2 else pixels.shape[2]
    raw = b"".join(b"\0" + bytes(pixels[y].reshape(-1).tolist()) for y in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        return len(data).to_bytes(4, "big") + kind + data + zlib.crc32(kind + data).to_bytes(4, "big")

    ihdr = w.to_bytes(4, "big") + h.to_bytes(4, "big") + bytes([8, {1: 0, 3: 2, 4: 6}[c], 0, 0, 0])
    idat = zlib.compress(raw, image_io.PNG_COMPRESS_LEVEL)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


@pytest.mark.parametrize("channels", [None, 1, 3, 4, "rgb of rgba", "flipped"])
def test_encode_png_bytes_equal_the_specification_written_out(channels):
    """The rows built channel by channel give the bytes of the plain construction, for every layout a
    caller hands in: grey (2-D and one channel), RGB, RGBA, the RGB view of an RGBA frame (every PNG
    of turntable and render(views=, out=)), and a view with negative strides."""
    rng = np.random.default_rng(5)
    rgba = rng.integers(0, 256, (23, 37, 4), dtype=np.uint8)
    rgba[4:9] = rgba[4]  # repeated rows, so zlib finds matches as in a rendered frame
    pixels = {
        None: rgba[..., 0],
        1: rgba[..., :1],
        3: np.ascontiguousarray(rgba[..., :3]),
        4: rgba,
        "rgb of rgba": rgba[..., :3],
        "flipped": rgba[::-1, ::-1, :3],
    }[channels]
    want = reference_png(pixels[..., 0] if channels == 1 else pixels)
    assert image_io.encode_png(pixels) == want


def test_encode_png_refuses_what_it_cannot_write():
    with pytest.raises(ValueError, match="uint8"):
        image_io.encode_png(np.zeros((4, 4, 3), dtype=np.float32))
    with pytest.raises(ValueError, match=r"\(4, 4, 2\)"):
        image_io.encode_png(np.zeros((4, 4, 2), dtype=np.uint8))
