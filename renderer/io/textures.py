"""Reading texture images (PNG, JPEG, anything Pillow reads) into ``Texture``s, with one-line errors.

What can be wrong and what happens:
- a missing, empty, truncated or corrupt file, or one that is not an image: ``ShadeError`` naming it
  (a mesh file's own texture that cannot be read is a note and the mesh renders untextured instead:
  the loader decides, see mesh_files);
- more than ``MAX_TEXELS`` texels (a 16k×16k image is 1 GiB of RGBA8 before its mips): an error, read
  from the header before anything is decoded;
- a side longer than ``MAX_SIDE`` (WebGPU's guaranteed texture limit is 8192): halved in linear space
  until it fits, with a note; a 1×1 image is a constant colour, which is fine.
Palette, grey, 16-bit and alpha images are converted to RGBA8; colour is taken to be sRGB-encoded.
"""

import warnings
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.scene.textures import Texture

MAX_SIDE = 8192
MAX_TEXELS = 8192 * 8192


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0][:160] if text else type(exc).__name__


MAX_TEXTURE_BYTES = 512 * 2**20  # an uncompressed 8192² RGBA image of 16-bit channels is 512 MiB


def load_texture(path: Path, wrap: tuple[str, str] = ("repeat", "repeat")) -> Texture:
    """A texture file, read through ``paths.read_input`` (regular files only, bounded, confined when a
    ``--confine`` is active) and decoded from memory."""
    from renderer.io.paths import read_input

    data = read_input(path, what="texture file", limit=MAX_TEXTURE_BYTES)
    return texture_from_bytes(data, str(path), wrap)


def texture_from_bytes(data: bytes, source: str, wrap: tuple[str, str] = ("repeat", "repeat")) -> Texture:
    import io

    from PIL import Image

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # Pillow's decompression-bomb warning: sizes are checked here
            limit, Image.MAX_IMAGE_PIXELS = Image.MAX_IMAGE_PIXELS, None  # its own check raises at open
            try:
                image = Image.open(io.BytesIO(data))
            finally:
                Image.MAX_IMAGE_PIXELS = limit
            w, h = image.size
            if w * h > MAX_TEXELS:
                raise ShadeError(
                    f"{source}: texture is {w}x{h} ({w * h:,} texels); at most {MAX_TEXELS:,} are "
                    "supported: downscale it"
                )
            image.load()
    except ShadeError:
        raise
    except Exception as exc:  # Pillow raises many types for truncated or corrupt images
        raise ShadeError(f"{source}: cannot read texture ({_first_line(exc)})") from None
    return texture_from_image(image, source, wrap)


def texture_from_image(image, source: str, wrap: tuple[str, str] = ("repeat", "repeat")) -> Texture:
    """A Pillow image (any mode) as a Texture, reduced to at most MAX_SIDE per side."""
    try:
        if image.mode in ("I;16", "I;16B", "I", "F"):
            # 16-bit or float grey: scale to 8 bits rather than let Pillow clip at 255.
            a = np.asarray(image, dtype=np.float64)
            top = 65535.0 if image.mode.startswith("I;16") or a.max() > 255 else 255.0
            a = np.clip(np.round(a / top * 255.0), 0, 255).astype(np.uint8)
            texels = np.stack([a, a, a, np.full_like(a, 255)], axis=-1)
        else:
            texels = np.asarray(image.convert("RGBA"), dtype=np.uint8)
    except Exception as exc:
        raise ShadeError(f"{source}: cannot read texture ({_first_line(exc)})") from None
    texels = np.ascontiguousarray(texels)
    texture = Texture(texels, source, wrap)
    w, h = texture.size
    if max(w, h) > MAX_SIDE:
        level = next(i for i, m in enumerate(texture.mips) if max(m.shape[:2]) <= MAX_SIDE)
        reduced = texture.mips[level]
        texture = Texture(np.ascontiguousarray(reduced), source, wrap)
        texture.notes.append(
            f"{source}: texture is {w}x{h}, more than {MAX_SIDE} per side; using its mip level {level} "
            f"({reduced.shape[1]}x{reduced.shape[0]})"
        )
    return texture
