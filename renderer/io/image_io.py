"""Writing results: the display PNG (clamped, sRGB-encoded), a raw linear PNG, and float32 .npy.

Files are written to a temporary name beside the target and renamed, so a failure leaves no partial file.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError

# zlib level of the PNGs. Measured on shade's 512² and 768×384 renders (docs/cffi-cold-start.md): level 1
# encodes about 3× faster than Pillow's default 6 for files about 1.5× larger (80 KiB instead of 55 KiB
# at 512²); the default level was the slowest step of a small render. Level 0 is barely faster and 10×
# larger. The pixels are the same at every level.
PNG_COMPRESS_LEVEL = 1


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 transfer function on [0, 1]-clamped linear values."""
    c = np.clip(linear, 0.0, 1.0)
    out = 12.92 * c
    curve = c > 0.0031308  # the power only where it applies (not on a dark background): 3× faster
    out[curve] = 1.055 * np.power(c[curve], 1.0 / 2.4) - 0.055
    return out


def to_8bit(image: np.ndarray, encode_srgb: bool = True) -> np.ndarray:
    """(H, W, 4) linear float → (H, W, 3) uint8; NaN becomes 0 rather than wrapping, ±inf 1 and 0."""
    # fmax then fmin: NaN → 0, +inf → 1, -inf → 0 and the clamp to [0, 1] in two passes (nan_to_num
    # and clip took five).
    rgb = np.fmin(np.fmax(image[..., :3], 0.0), 1.0)
    rgb = srgb_encode(rgb) if encode_srgb else rgb
    return np.round(rgb * 255.0).astype(np.uint8)


def check_writable(path: Path) -> None:
    """Fail before rendering if the output cannot be written."""
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise ShadeError(f"{path}: output folder {parent} does not exist")
    if not os.access(parent, os.W_OK):
        raise ShadeError(f"{path}: output folder {parent} is not writable")
    if Path(path).is_dir():
        raise ShadeError(f"{path}: is a folder, not a file name")


def _atomic_write(path: Path, write) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.resolve().parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        raise ShadeError(f"{path}: cannot write ({exc.strerror})") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_png(path: Path, image: np.ndarray, encode_srgb: bool = True) -> None:
    from PIL import Image  # deferred: only the PNG path needs Pillow

    pixels = to_8bit(image, encode_srgb)
    _atomic_write(
        path,
        lambda tmp: Image.fromarray(pixels, "RGB").save(tmp, format="PNG", compress_level=PNG_COMPRESS_LEVEL),
    )


def save_npy(path: Path, image: np.ndarray) -> None:
    def write(tmp):
        with open(tmp, "wb") as f:
            np.save(f, image.astype(np.float32))

    _atomic_write(path, write)
