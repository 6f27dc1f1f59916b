"""Writing results: the display PNG (clamped, sRGB-encoded; 8 or 16 bits; RGB, or RGBA with coverage
alpha), a raw linear PNG, float32 .npy, OpenEXR (optional ``openexr`` package), and the depth, normal and
id outputs in the formats each allows (``save_output``).

Every file goes through the one writer (``renderer.io.writer``): a temporary name in the destination's
folder, fsync, rename; devices and FIFOs (/dev/null, /dev/stdout) written in place, never replaced; the
umask respected; several outputs of one command all or none (``OutputSet.collect``).

Colour images by extension: .png (8 or 16 bits, RGB or RGBA), .npy, .exr, and through Pillow 8-bit RGB
.jpg/.jpeg (quality 95), .webp (lossless), .tif/.tiff, .bmp. A device output without an extension
(``-o /dev/null``) gets PNG. Any other extension is refused before any work.
"""

import struct
import zlib
from collections import deque
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import outputs, request, writer

# How the PNGs are compressed, measured in CPU time on shade's 512² icosphere render (and its 768×384
# default scene; table in docs/cffi-cold-start.md): Pillow's default, level 6 with adaptive row filters,
# 29 ms (20) for 55 KiB (47); Pillow level 1, 14 ms (8) for 83 KiB (69); zlib level 6 on unfiltered rows,
# 7 ms (7) for 51 KiB (56); zlib level 1 unfiltered, 4 ms (4) for 79 KiB (78). Chosen: zlib level 6
# without filters — a quarter of Pillow's time for files as small, where level 1 would save 3 ms more for
# files 1.5× larger. Rendered images (flat background, smooth shading) gain little from row filters. The
# pixels are the same at every level, and writing PNGs here keeps Pillow's import out of a render.
PNG_COMPRESS_LEVEL = 6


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
    rgb = image[..., :3].copy()  # contiguous: the passes below run twice as fast as on the strided view
    np.fmin(np.fmax(rgb, 0.0, out=rgb), 1.0, out=rgb)
    rgb = srgb_encode(rgb) if encode_srgb else rgb
    return np.round(rgb * 255.0).astype(np.uint8)


# 8-bit formats Pillow writes, by extension (outputs.IMAGE_SUFFIXES, in that order): (Pillow format, save
# options).
PIL_FORMATS = {
    ".png": ("PNG", {"compress_level": PNG_COMPRESS_LEVEL}),
    ".jpg": ("JPEG", {"quality": 95}),
    ".jpeg": ("JPEG", {"quality": 95}),
    ".webp": ("WEBP", {"lossless": True}),
    ".tif": ("TIFF", {"compression": "tiff_deflate"}),
    ".tiff": ("TIFF", {"compression": "tiff_deflate"}),
    ".bmp": ("BMP", {}),
}


def check_writable(path: Path) -> None:
    """Fail before rendering if the output cannot be written (``renderer.io.writer.check_output``)."""
    writer.check_output(path)


def _atomic_write(path: Path, write) -> None:
    """``write(name)`` fills a temporary file, which the one writer puts in place."""
    writer.write_file(path, writer.ByName(write))


def suffix_of(path) -> str:
    """The extension, lower case; a device or FIFO named without one (/dev/null, /dev/stdout) is PNG."""
    suffix = Path(path).suffix.lower()
    if not suffix and writer.kind_of(path) == "direct":
        return ".png"
    return suffix


def pil_writer(img, path):
    """Content for the writer: a Pillow image in the format ``path``'s extension names (8-bit)."""
    suffix = suffix_of(path)
    if suffix not in PIL_FORMATS:
        raise ShadeError(f"{writer._short(path)}: an image is written as {', '.join(PIL_FORMATS)}")
    if suffix == ".png":  # every 8-bit PNG through encode_png: the same pixels give the same bytes
        return lambda f: f.write(encode_png(np.asarray(img.convert("RGB"))))
    fmt, options = PIL_FORMATS[suffix]
    return lambda f: img.save(f, format=fmt, **options)


def encode_png(pixels: np.ndarray, level: int = PNG_COMPRESS_LEVEL) -> bytes:
    """(H, W), (H, W, 3) or (H, W, 4) uint8 → a PNG file's bytes: grey, RGB or RGBA, 8 bits per channel,
    filter type 0 (none) on every row, one zlib stream (PNG specification, ISO/IEC 15948). Every 8-bit
    PNG shade writes goes through here, so the same pixels give the same bytes on every path."""
    if pixels.dtype == np.uint8 and pixels.ndim == 2:
        pixels = pixels[..., None]
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (1, 3, 4):
        raise ValueError(f"expected (H, W[, 3|4]) uint8 pixels, got {pixels.dtype} {pixels.shape}")
    h, w, c = pixels.shape
    rows = np.empty((h, 1 + w * c), dtype=np.uint8)  # each row: its filter byte (0), then the pixels
    rows[:, 0] = 0
    # One channel at a time: NumPy copies a (H, W, 3) view channel by channel in its innermost loop (3
    # elements a pixel), six times slower than three plain strided copies: 0.44 against 0.08 ms a 256²
    # RGB frame from an RGBA one, the same bytes.
    into = rows[:, 1:].reshape(h, w, c)
    for k in range(c):
        into[..., k] = pixels[..., k]

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    color_type = {1: 0, 3: 2, 4: 6}[c]  # greyscale, truecolour, truecolour with alpha
    header = struct.pack(">IIBBBBB", w, h, 8, color_type, 0, 0, 0)
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            chunk(b"IHDR", header),
            chunk(b"IDAT", zlib.compress(rows.data, level)),
            chunk(b"IEND", b""),
        ]
    )


def temp_pattern(path: Path) -> str:
    """The glob of the temporary names writing ``path`` uses (beside it): what a killed writer leaves."""
    return f".{Path(path).name}.*"


def save_png(path: Path, image: np.ndarray, encode_srgb: bool = True) -> None:
    """A linear float image (H, W, ≥3) as the display image (clamped, sRGB-encoded unless told not to), in
    the format the extension names (PNG, JPEG, WebP, TIFF, BMP)."""
    save_png_8bit(path, to_8bit(image, encode_srgb))


def save_png_8bit(path: Path, pixels: np.ndarray) -> None:
    """An 8-bit image already in display form as RGB, in the format the extension names: (H, W, 3), or
    (H, W, 4) whose 4th channel is dropped. PNG through encode_png (the same bytes on every path)."""
    if pixels.dtype != np.uint8 or pixels.ndim != 3 or pixels.shape[2] not in (3, 4):
        raise ValueError(f"expected (H, W, 3|4) uint8, got {pixels.shape} {pixels.dtype}")
    if suffix_of(path) == ".png":
        write_bytes(path, encode_png(pixels[..., :3]))
        return
    from PIL import Image  # deferred: only JPEG, WebP, TIFF and BMP need Pillow

    writer.write_file(path, pil_writer(Image.fromarray(np.ascontiguousarray(pixels[..., :3]), "RGB"), path))


# Threads writing a run of PNGs (turntable, ``render(views=, out=)``, grouped batch jobs). Each file waits
# for two fsyncs (its own, then its folder's: writer.py), which is I/O wait, not CPU, and overlaps across
# threads: 64 PNGs of 256² through the writer alone, 1 / 2 / 4 / 8 threads: 49 / 123 / 180 / 174 files
# a second (load 10, docs/views.md). Four, where two was the figure before that measurement.
PNG_WORKERS = 4
# At most this many bytes of frames wait for the pool (and at most two frames per thread): 8 frames of
# 256² are 2 MiB, while 4K frames (33 MiB each) wait two at a time.
PENDING_BYTES = 64 << 20


class PngWriter:
    """Writes 8-bit frames as PNGs on a small pool of worker threads (zlib releases the GIL, and the
    fsyncs wait on the disk, so both run beside the next frames' rendering), each frame its own
    all-or-nothing output set through the one writer (writer.py). At most two frames per worker, and
    about ``PENDING_BYTES``, wait, so memory stays flat however many frames go through; ``overlap=False``
    writes in the caller's thread. ``nice`` > 0 lowers the worker threads' scheduling priority by that
    much (Linux; an experiment of ``shade bench views``: the PNGs then take the cores mostly where the
    rasterizer leaves them idle). Use as a context manager: leaving it waits for every frame (and raises
    the first failure)."""

    def __init__(self, overlap: bool = True, workers: int = 1, nice: int = 0):
        from concurrent.futures import ThreadPoolExecutor

        self.pool = (
            ThreadPoolExecutor(
                max_workers=workers,
                thread_name_prefix="shade-png",
                initializer=_lower_priority if nice > 0 else None,
                initargs=(nice,) if nice > 0 else (),
            )
            if overlap
            else None
        )
        self.limit = 2 * workers
        self.pending: deque = deque()  # (future, bytes of the frame it holds)
        self.pending_bytes = 0

    def write(self, path: Path, pixels: np.ndarray) -> None:
        self.submit(save_png_8bit, path, pixels, held=pixels.nbytes)

    def submit(self, fn, *args, held: int = 0):
        """``fn(*args)`` on the pool (in this thread without overlap), after waiting for the oldest
        pending calls while more than the limit of frames or bytes (``held``: the bytes this call keeps
        alive until it runs) wait; returns its future (or, without overlap, its value)."""
        if self.pool is None:
            return fn(*args)
        future = self.pool.submit(fn, *args)
        self.pending.append((future, held))
        self.pending_bytes += held
        while len(self.pending) > self.limit or (len(self.pending) > 1 and self._over_bytes()):
            done, nbytes = self.pending.popleft()
            self.pending_bytes -= nbytes
            done.result()
        return future

    def _over_bytes(self) -> bool:
        return self.pending_bytes > PENDING_BYTES

    def __enter__(self) -> "PngWriter":
        return self

    def __exit__(self, *exc) -> None:
        if exc[0] is not None:
            # Leaving on an error or a signal: frames not started are dropped, those being written finish
            # (each whole), and their own failures (a temporary the signal handler removed) do not hide it.
            if self.pool is not None:
                self.pool.shutdown(cancel_futures=True)
            return
        try:
            for f, _ in self.pending:
                f.result()
        finally:
            if self.pool is not None:
                self.pool.shutdown()


def _lower_priority(nice: int) -> None:
    """This thread's nice value raised by ``nice`` (on Linux ``setpriority`` with a thread's id sets that
    thread's alone; elsewhere it would be the whole process's, so nothing is done there)."""
    import os
    import sys
    import threading
    from contextlib import suppress

    if sys.platform.startswith("linux"):
        tid = threading.get_native_id()
        with suppress(OSError):  # a sandbox that refuses it: the thread keeps its priority
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + nice)


save_image = save_png  # the name says what it does now: the format follows the extension


def check_image_output(path) -> Path:
    """The early check for an 8-bit image output (a sheet, an error map, a screenshot)."""
    suffix = suffix_of(path)
    if suffix not in PIL_FORMATS:
        raise ShadeError(
            f"{writer._short(path)}: unknown image format {suffix[:20]!r}; "
            f"use one of {', '.join(PIL_FORMATS)}"
        )
    return writer.check_output(path)


def check_float_output(path) -> Path:
    suffix = suffix_of(path)
    if suffix not in outputs.FLOAT_SUFFIXES:
        raise ShadeError(
            f"{writer._short(path)}: the float image is written as .npy or .exr, not {suffix[:20]!r}"
        )
    return writer.check_output(path)


def npy_writer(image: np.ndarray):
    return lambda f: np.save(f, image.astype(np.float32, copy=False))


def write_bytes(path: Path, data: bytes) -> None:
    """Any file, written the same all-or-nothing way (the web page)."""
    writer.write_file(path, data)


def save_npy(path: Path, image: np.ndarray) -> None:
    writer.write_file(path, npy_writer(image))


def unpremultiply(image: np.ndarray, background) -> np.ndarray:
    """(H, W, 4) → straight-alpha RGBA: the frame's colour is ``a·surface + (1 − a)·background`` (MSAA
    edges resolve to that), so the surface colour is recovered where a > 0; RGB is 0 where a = 0."""
    a = np.clip(np.nan_to_num(image[..., 3:4]), 0.0, 1.0)
    bg = np.asarray(background, dtype=np.float32)
    with np.errstate(divide="ignore", invalid="ignore"):
        rgb = np.where(a > 0, (image[..., :3] - (1.0 - a) * bg) / a, 0.0)
    return np.concatenate([rgb, a], axis=-1).astype(np.float32)


def quantize(image: np.ndarray, bits: int = 8, encode_srgb: bool = True, alpha: bool = False) -> np.ndarray:
    """(H, W, 4) linear float → (H, W, 3 or 4) uint8 or uint16: RGB clamped (and sRGB-encoded), alpha
    (coverage, never sRGB-encoded) kept when ``alpha``. NaN becomes 0."""
    top = (1 << bits) - 1
    rgb = np.fmin(np.fmax(image[..., :3], 0.0), 1.0)  # as to_8bit: NaN → 0, +inf → 1
    rgb = srgb_encode(rgb) if encode_srgb else rgb
    if alpha:
        rgb = np.concatenate([rgb, np.clip(np.nan_to_num(image[..., 3:4]), 0.0, 1.0)], axis=-1)
    return np.round(rgb * top).astype(np.uint8 if bits == 8 else np.uint16)


def _png16_bytes(pixels: np.ndarray) -> bytes:
    """A 16-bit greyscale, RGB or RGBA PNG (Pillow writes 16 bits for greyscale only): big-endian samples,
    filter 0 on every row, zlib at PNG_COMPRESS_LEVEL as Pillow's; PNG 1.2 §§ 11.2.2 (IHDR), 11.2.4 (IDAT),
    11.2.5 (IEND)."""
    h, w = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    color_type = {1: 0, 3: 2, 4: 6}[channels]
    rows = pixels.astype(">u2").reshape(h, w * channels)
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rows.view(np.uint8)], axis=1).tobytes()

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 16, color_type, 0, 0, 0)
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", ihdr)
        + chunk(b"IDAT", zlib.compress(raw, PNG_COMPRESS_LEVEL))
        + chunk(b"IEND", b"")
    )


def save_image_png(path: Path, pixels: np.ndarray) -> None:
    """Quantized pixels (uint8 or uint16; (H, W), (H, W, 3) or (H, W, 4)) as a PNG."""
    if pixels.dtype == np.uint16:
        writer.write_file(path, _png16_bytes(pixels))
        return
    write_bytes(path, encode_png(pixels))


def save_exr(path: Path, channels: dict[str, np.ndarray]) -> None:
    """float32 channels (``{"RGBA": (H, W, 4)}``, ``{"Z": (H, W)}``, …) as a ZIP-compressed scanline
    OpenEXR file, through the OpenEXR project's own Python bindings (``pip install openexr``)."""
    check_exr_available(path)
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    data = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in channels.items()}

    def write(tmp):
        with OpenEXR.File(header, data) as f:
            f.write(tmp)

    _atomic_write(path, write)


def check_exr_available(path: Path) -> None:
    """Fail before rendering when an .exr output is asked for and OpenEXR is not installed."""
    try:
        import OpenEXR  # noqa: F401
    except ImportError:
        raise ShadeError(
            f"{path}: writing .exr needs the optional OpenEXR bindings: pip install 'shade-wgpu[exr]' "
            "(or pip install openexr)"
        ) from None


# Which file types each output may be written as (by suffix), checked before any rendering: the output
# table's (renderer/io/outputs.py).
OUTPUT_SUFFIXES = {kind.name: kind.suffixes for kind in outputs.KINDS.values()}


def check_output(path: Path, kind: str) -> None:
    """The output folder is writable and the suffix suits the output; raises a one-line ShadeError."""
    suffix = suffix_of(path)
    if suffix not in OUTPUT_SUFFIXES[kind]:
        article = "an" if kind == "id" else "a"
        raise ShadeError(f"{path}: {article} {kind} output is written as {', '.join(OUTPUT_SUFFIXES[kind])}")
    check_writable(path)
    if suffix == ".exr":
        check_exr_available(path)


def save_output(path: Path, kind: str, array: np.ndarray, depth_scale: float = 1000.0) -> None:
    """Write one of the extra outputs by suffix:

    - depth (H, W) float32: ``.npy``; ``.exr`` channel Z; ``.png`` 16-bit greyscale of round(depth ·
      ``depth_scale``) (1000: millimetres for metres, the TUM / Open3D convention), 0 = uncovered;
    - normal (H, W, 3) float32: ``.npy``; ``.exr`` channels R, G, B = x, y, z; ``.png`` 16-bit RGB of
      (n + 1) / 2 (0 where uncovered);
    - id (H, W) int32: ``.npy``; ``.png`` 16-bit greyscale of id + 1 (0 = uncovered).
    """
    suffix = suffix_of(path)
    if suffix == ".npy":
        writer.write_file(path, lambda f: np.save(f, array))
    elif suffix == ".exr":
        save_exr(path, {"Z": array} if kind == "depth" else {"RGB": array})
    elif kind == "depth":
        scaled = np.round(np.asarray(array, np.float64) * depth_scale)
        if scaled.min(initial=0.0) < 0:  # astype(uint16) would wrap −1 to 65535
            raise ShadeError(
                f"{path}: depth {array.min():g} is negative; a 16-bit PNG holds 0..65535 (write .npy)"
            )
        if not scaled.max(initial=0.0) <= 65535:
            raise ShadeError(
                f"{path}: depth up to {array.max():g} times --depth-scale {depth_scale:g} exceeds 16 bits "
                "(65535); lower --depth-scale or write .npy/.exr"
            )
        save_image_png(path, scaled.astype(np.uint16))
    elif kind == "normal":
        if np.abs(array).max(initial=0.0) > 1.0 + 1e-5:  # unit normals, to float32 rounding
            raise ShadeError(f"{path}: normal components must be in [-1, 1] for a PNG; write .npy/.exr")
        covered = np.any(array != 0, axis=-1, keepdims=True)
        save_image_png(path, np.where(covered, np.round((array + 1.0) / 2.0 * 65535), 0).astype(np.uint16))
    else:
        ids = np.asarray(array).astype(np.int64)  # any integer type (uint16 + 1 would wrap at 65535)
        if ids.max(initial=-1) >= 65535 or ids.min(initial=-1) < -1:
            raise ShadeError(
                f"{path}: ids {ids.min()}..{ids.max()} do not fit a 16-bit PNG (-1..65534); write .npy"
            )
        save_image_png(path, (ids + 1).astype(np.uint16))


def save_color(
    path: Path,
    image: np.ndarray,
    bits: int = 8,
    transparent: bool = False,
    linear: bool = False,
    background=(0.0, 0.0, 0.0),
) -> None:
    """A colour frame (H, W, 4) by suffix: ``.png`` display image (sRGB unless ``linear``; 8 or 16
    ``bits``; RGBA with straight coverage alpha when ``transparent``, the colour recovered from a frame
    drawn over ``background``), ``.npy`` float32, ``.exr`` RGBA float32 (linear, unclamped)."""
    suffix = suffix_of(path)
    if bits not in request.PNG_BITS:
        raise ShadeError(f"{path}: PNG bits must be 8 or 16, got {bits!r}")
    if suffix == ".npy":
        save_npy(path, image)
    elif suffix == ".exr":
        save_exr(path, {"RGBA": image})
    elif suffix == ".png" and bits == 8 and not transparent:
        save_png(path, image, encode_srgb=not linear)  # the display PNG as it always was
    elif suffix == ".png":
        if transparent:
            image = unpremultiply(image, background)
        save_image_png(path, quantize(image, bits, encode_srgb=not linear, alpha=transparent))
    elif suffix in PIL_FORMATS and bits == 8 and not transparent:
        save_png(path, image, encode_srgb=not linear)
    elif suffix in PIL_FORMATS:
        raise ShadeError(f"{path}: --png-bits 16 and --transparent write .png (or .exr), not {suffix}")
    else:
        raise ShadeError(f"{path}: a colour image is written as {', '.join(OUTPUT_SUFFIXES['color'])}")
