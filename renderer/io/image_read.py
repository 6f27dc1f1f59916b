"""Reading images to compare (``shade diff``, ``renderer.testing``): PNG (8 or 16 bits), the other formats
Pillow reads, OpenEXR and NumPy .npy, each first probed from its header (size, channels, encoding) so a
caller can refuse a pair before decoding it.

PNG and the Pillow formats are display images: sRGB-encoded values, scaled to [0, 1] by their type's
maximum (255 or 65535). EXR and .npy hold linear values as they are. Grey is repeated to RGB; alpha is
kept as a 4th channel for the caller to judge. 16-bit colour PNGs are decoded here (Pillow 10+ reads them
as 8 bits); everything else through Pillow or OpenEXR. Errors are one line naming the file.
"""

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import paths


@dataclass(frozen=True)
class ImageInfo:
    size: tuple[int, int]  # width, height
    channels: int  # 1 (grey), 2 (grey + alpha), 3 or 4
    bits: int  # 8, 16 or 32 (float)
    encoding: str  # "srgb" (display values) or "linear"
    format: str  # "png", "exr", "npy" or Pillow's format name

    @property
    def has_alpha(self) -> bool:
        return self.channels in (2, 4)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:160] if text else type(exc).__name__


def _check_file(path: Path) -> None:
    """Judged by ``stat`` before anything opens the file, with the words ``paths.read_input`` uses: a FIFO
    or a device would block a reader (or never end), so it is named and refused, not opened."""
    try:
        mode = path.stat()
    except FileNotFoundError:
        raise ShadeError(f"{path}: no such image file") from None
    except OSError as exc:
        raise ShadeError(f"{path}: cannot read image ({exc.strerror})") from None
    kind = paths.not_regular(mode.st_mode)
    if kind:
        raise ShadeError(f"{path}: is {kind}, not a regular file")
    if mode.st_size == 0:
        raise ShadeError(f"{path}: image file is empty")


def probe(path) -> ImageInfo:
    """The image's size, channels and encoding, read from its header (nothing decoded)."""
    path = Path(path)
    _check_file(path)
    suffix = path.suffix.lower()
    try:
        if suffix == ".npy":
            return _probe_npy(path)
        if suffix == ".exr":
            return _probe_exr(path)
        return _probe_pillow(path)
    except ShadeError:
        raise
    except Exception as exc:  # Pillow, OpenEXR and NumPy raise many types for damaged files
        raise ShadeError(f"{path}: cannot read image ({_first_line(exc)})") from None


def _probe_npy(path: Path) -> ImageInfo:
    a = np.load(path, mmap_mode="r", allow_pickle=False)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 2, 3, 4)) or 0 in a.shape:
        raise ShadeError(f"{path}: expected an (H, W) or (H, W, 1..4) array, got shape {a.shape}")
    if a.dtype.kind not in "fui":
        raise ShadeError(f"{path}: expected numbers, got dtype {a.dtype}")
    channels = 1 if a.ndim == 2 else a.shape[2]
    return ImageInfo((a.shape[1], a.shape[0]), channels, a.dtype.itemsize * 8, "linear", "npy")


def _probe_exr(path: Path) -> ImageInfo:
    try:
        import OpenEXR
    except ImportError:
        raise ShadeError(f"{path}: reading .exr needs the OpenEXR bindings: pip install openexr") from None
    with OpenEXR.File(str(path), header_only=True) as f:
        header = f.header()
        (x0, y0), (x1, y1) = (tuple(int(v) for v in corner) for corner in header["dataWindow"])
        names = {c.name for c in header["channels"]}
    channels = 1 if names <= {"Y", "A"} else 3
    channels += 1 if "A" in names else 0
    return ImageInfo((int(x1 - x0 + 1), int(y1 - y0 + 1)), channels, 32, "linear", "exr")


def _open_pillow(path: Path):
    """Pillow's image, its own decompression-bomb limit off: sizes are judged by the caller's memory check
    (renderer.scene.memory) from the header, before anything is decoded."""
    import warnings

    from PIL import Image

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None
        try:
            return Image.open(path)
        finally:
            Image.MAX_IMAGE_PIXELS = limit


def _probe_pillow(path: Path) -> ImageInfo:
    with _open_pillow(path) as im:
        mode, size, fmt = im.mode, im.size, im.format
    if fmt == "PNG":
        bits, color = _png_header(path)
        channels = {0: 1, 2: 3, 3: 3, 4: 2, 6: 4}[color]
        if (color == 3 and mode in ("RGBA", "PA")) or "transparency" in _png_info(path):
            channels = 4
        return ImageInfo(size, channels, 16 if bits == 16 else 8, "srgb", "png")
    channels = {"L": 1, "LA": 2, "RGBA": 4, "PA": 4, "I;16": 1, "I": 1, "F": 1}.get(mode, 3)
    return ImageInfo(size, channels, 16 if mode.startswith("I;16") else 8, "srgb", fmt.lower())


def _png_info(path: Path) -> dict:
    with _open_pillow(path) as im:
        return dict(im.info)


def _png_header(path: Path) -> tuple[int, int]:
    with open(path, "rb") as f:
        head = f.read(33)
    bits, color = head[24], head[25]
    return bits, color


def read(path) -> tuple[np.ndarray, ImageInfo]:
    """(H, W, C) float32 pixels (C: 1..4 as the file has them; display values scaled to [0, 1]) and the
    file's ImageInfo."""
    path = Path(path)
    info = probe(path)
    try:
        if info.format == "npy":
            pixels = np.load(path, allow_pickle=False)
            pixels = pixels[..., None] if pixels.ndim == 2 else pixels
            if pixels.dtype.kind in "ui":
                pixels = pixels.astype(np.float32) / np.float32(np.iinfo(pixels.dtype).max)
            return pixels.astype(np.float32, copy=False), info
        if info.format == "exr":
            return _read_exr(path), info
        if info.format == "png" and info.bits == 16:
            return _read_png16(path), info
        return _read_pillow(path, info), info
    except ShadeError:
        raise
    except Exception as exc:
        raise ShadeError(f"{path}: cannot read image ({_first_line(exc)})") from None


def _read_exr(path: Path) -> np.ndarray:
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        ch = {name: np.array(c.pixels, dtype=np.float32) for name, c in f.channels().items()}
    if {"R", "G", "B"} <= set(ch):
        names = ["R", "G", "B"] + (["A"] if "A" in ch else [])
    elif "Y" in ch:
        names = ["Y"] + (["A"] if "A" in ch else [])
    else:
        raise ShadeError(f"{path}: no R, G, B or Y channels (has {', '.join(sorted(ch))[:80]})")
    planes = [ch[n] for n in names]
    if names[0] == "Y":
        planes = planes[:1] * 3 + planes[1:]
    return np.stack(planes, axis=-1)


def _read_pillow(path: Path, info: ImageInfo) -> np.ndarray:
    with _open_pillow(path) as im:
        im.load()
        if im.mode.startswith("I;16") or im.mode in ("I", "F"):
            a = np.asarray(im, dtype=np.float32)[..., None]
            return a / np.float32(65535.0 if im.mode != "F" else 1.0)
        target = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[info.channels]
        a = np.asarray(im.convert(target), dtype=np.uint8)
    a = a[..., None] if a.ndim == 2 else a
    return a.astype(np.float32) / np.float32(255.0)


def png_chunks(data: bytes):
    """(type, data) of each chunk of a PNG's bytes, in order, past the 8-byte signature."""
    pos = 8
    while pos + 8 <= len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        yield kind, data[pos + 8 : pos + 8 + length]
        pos += 12 + length


def _read_png16(path: Path) -> np.ndarray:
    """A 16-bit grey, grey + alpha, RGB or RGBA PNG, not interlaced (PNG 1.2 §§ 6, 11.2)."""
    data = path.read_bytes()
    chunks = list(png_chunks(data))
    ihdr = next(body for kind, body in chunks if kind == b"IHDR")
    w, h, _bits, color, _, _, interlace = struct.unpack(">IIBBBBB", ihdr)
    if interlace:
        raise ShadeError(f"{path}: interlaced 16-bit PNGs are not read; save it without interlacing")
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[color]
    raw = zlib.decompress(b"".join(body for kind, body in chunks if kind == b"IDAT"))
    stride = w * channels * 2
    if len(raw) < h * (stride + 1):
        raise ShadeError(f"{path}: truncated image data")
    rows = np.frombuffer(raw, np.uint8)[: h * (stride + 1)].reshape(h, stride + 1)
    out = _unfilter(rows[:, 1:], rows[:, 0], bpp=channels * 2)
    samples = out.reshape(h, w * channels * 2).view(">u2").reshape(h, w, channels)
    return samples.astype(np.float32) / np.float32(65535.0)


def _unfilter(rows: np.ndarray, filters: np.ndarray, bpp: int) -> np.ndarray:
    """PNG's per-row filters undone (none, sub, up vectorised; average and Paeth a byte at a time)."""
    h, stride = rows.shape
    out = np.zeros((h, stride), np.uint8)
    prev = np.zeros(stride, np.int32)
    for y in range(h):
        line, kind = rows[y].astype(np.int32), filters[y]
        if kind == 1:
            line = np.cumsum(line.reshape(-1, bpp), axis=0).reshape(-1) & 0xFF
        elif kind == 2:
            line = (line + prev) & 0xFF
        elif kind in (3, 4):
            line = _unfilter_sequential(line, prev, bpp, kind)
        elif kind != 0:
            raise ShadeError(f"unknown PNG filter type {kind} in row {y}")
        out[y] = line
        prev = line.astype(np.int32)
    return out


def _unfilter_sequential(line, prev, bpp: int, kind: int) -> np.ndarray:
    out = line.copy()
    for i in range(len(out)):
        a = int(out[i - bpp]) if i >= bpp else 0
        b = int(prev[i])
        if kind == 3:
            pred = (a + b) // 2
        else:
            c = int(prev[i - bpp]) if i >= bpp else 0
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
        out[i] = (int(out[i]) + pred) & 0xFF
    return out
