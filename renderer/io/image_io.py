"""Writing results: the display PNG (clamped, sRGB-encoded), a raw linear PNG, and float32 .npy.

Files are written to a temporary name beside the target and renamed, so a failure leaves no partial file.
"""

import os
import tempfile
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 transfer function on [0, 1]-clamped linear values."""
    c = np.clip(linear, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def to_8bit(image: np.ndarray, encode_srgb: bool = True) -> np.ndarray:
    """(H, W, 4) linear float → (H, W, 3) uint8; NaN becomes 0 rather than wrapping."""
    rgb = np.nan_to_num(image[..., :3], nan=0.0, posinf=1.0, neginf=0.0)
    rgb = srgb_encode(rgb) if encode_srgb else np.clip(rgb, 0.0, 1.0)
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
    _atomic_write(path, lambda tmp: Image.fromarray(pixels, "RGB").save(tmp, format="PNG"))


def save_npy(path: Path, image: np.ndarray) -> None:
    def write(tmp):
        with open(tmp, "wb") as f:
            np.save(f, image.astype(np.float32))

    _atomic_write(path, write)
