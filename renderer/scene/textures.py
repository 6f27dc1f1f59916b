"""Colour textures on the scene side (NumPy only): sRGB texels, wrap modes, and the mip chain.

Texels are stored as sRGB-encoded 8-bit RGBA, as image files hold them; the GPU uploads them as
``rgba8unorm-srgb``, so sampling and filtering happen in linear space. WebGPU does not generate mipmaps:
the chain is built here, each level a box filter of the one above *in linear light* (averaging sRGB
values would darken every edge), in float32 through decode and encode tables (within one 8-bit code of
a float64 filter: tests/test_textures.py), and encoded back to sRGB 8-bit. Odd sizes use the three-tap
polyphase box of a non-power-of-two reduction, so every texel of a level contributes with its exact area.

Texture coordinates on a ``Mesh`` use WebGPU's convention: (0, 0) is the top-left corner of image row 0
and t grows downwards. Loaders convert to it (an OBJ's or a PLY's v grows upwards: t = 1 − v).
"""

import sys
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import versions
from renderer.scene.content import Content

WRAP_MODES = ("repeat", "clamp-to-edge", "mirror-repeat")


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding of values in [0, 1] (float64)."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def _halve(a: np.ndarray, axis: int) -> np.ndarray:
    """One axis of a linear image reduced to max(1, n // 2) by an exact-area box filter."""
    n = a.shape[axis]
    if n == 1:
        return a
    a = np.moveaxis(a, axis, 0)
    m = n // 2
    if n % 2 == 0:
        out = 0.5 * (a[0::2] + a[1::2])
    else:  # output i covers source [i·n/m, (i+1)·n/m): weights (m−i, m, i+1) / (2m+1) on 2i, 2i+1, 2i+2
        i = np.arange(m, dtype=np.float64).reshape((m,) + (1,) * (a.ndim - 1))
        out = ((m - i) * a[0 : 2 * m : 2] + m * a[1 : 2 * m + 1 : 2] + (i + 1) * a[2 : 2 * m + 1 : 2]) / (
            2 * m + 1
        )
    return np.moveaxis(out, 0, axis)


def encode_8bit(linear_rgba: np.ndarray) -> np.ndarray:
    """Linear RGB + linear alpha → sRGB-encoded RGB and plain alpha, uint8."""
    out = np.empty(linear_rgba.shape, dtype=np.uint8)
    out[..., :3] = np.round(linear_to_srgb(linear_rgba[..., :3]) * 255.0)
    out[..., 3] = np.round(np.clip(linear_rgba[..., 3], 0.0, 1.0) * 255.0)
    return out


def decode_8bit(texels: np.ndarray) -> np.ndarray:
    """sRGB 8-bit RGBA → linear float64 RGBA (what the GPU's sRGB format decodes to)."""
    out = texels.astype(np.float64) / 255.0
    out[..., :3] = srgb_to_linear(out[..., :3])
    return out


# sRGB code → linear float32, and the linear values where rounding in sRGB space moves to the next code.
_DECODE = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)
_THRESHOLDS = srgb_to_linear((np.arange(255) + 0.5) / 255.0).astype(np.float32)
# Thresholds below each of 4096 equal bins of [0, 1]: the thresholds lie at least 3e-4 apart (> 1/4096),
# so a bin holds at most one, and one comparison finishes the search.
_BINS = 4096
_BELOW = np.searchsorted(_THRESHOLDS, np.arange(_BINS + 1, dtype=np.float32) / _BINS, side="left")


# Two horizontally adjacent codes (a little-endian uint16: first texel in the low byte) → the sum of their
# linear values, for sRGB colour and for plain alpha: level 1 straight from the 8-bit texels.
_PAIR = np.add.outer(_DECODE, _DECODE).T.reshape(-1).astype(np.float32)
_PAIR_ALPHA = np.add.outer(np.arange(256.0), np.arange(256.0)).T.reshape(-1).astype(np.float32) / 255.0


def _level_one(texels: np.ndarray) -> np.ndarray | None:
    """Level 1 in linear float32 from level 0's 8-bit texels when both sides are even (else None): each
    channel as a plane, pairs of texels looked up at once, then rows pairwise: half the table lookups of
    decoding every texel first, and no full-size float copy of level 0."""
    h, w = texels.shape[:2]
    if h % 2 or w % 2 or sys.byteorder != "little":
        return None
    out = np.empty((h // 2, w // 2, 4), dtype=np.float32)
    for c in range(4):
        plane = np.ascontiguousarray(texels[..., c]).view(np.uint16)  # (h, w / 2)
        sums = (_PAIR if c < 3 else _PAIR_ALPHA)[plane]
        out[..., c] = (sums[0::2] + sums[1::2]) * np.float32(0.25)
    return out


def _encode_fast(linear_rgba: np.ndarray) -> np.ndarray:
    """``encode_8bit`` without a pow per texel: the sRGB code is the number of rounding thresholds at or
    below the value (a bin table and one comparison). The same codes but for exact ties."""
    out = np.empty(linear_rgba.shape, dtype=np.uint8)
    x = np.clip(linear_rgba[..., :3], 0.0, 1.0)
    code = _BELOW[(x * _BINS).astype(np.int32)]
    nxt = np.minimum(code, 254)
    code += (code < 255) & (x >= _THRESHOLDS[nxt])
    out[..., :3] = code
    out[..., 3] = np.round(np.clip(linear_rgba[..., 3], 0.0, 1.0) * 255.0)
    return out


def _frozen_texels(value) -> np.ndarray:
    try:
        array = np.asarray(value)
    except Exception:
        array = None
    if array is None or array.dtype != np.uint8 or array.ndim != 3 or array.shape[2] != 4:
        got = f"{array.dtype} array of shape {array.shape}" if array is not None else type(value).__name__
        raise ShadeError(f"texture.texels: expected an (h, w, 4) uint8 array, got {got}")
    if min(array.shape[:2]) < 1:
        raise ShadeError(
            f"texture.texels: an image of at least 1x1 texels, got {array.shape[1]}x{array.shape[0]}"
        )
    array = np.ascontiguousarray(array)
    return versions.read_only(array)


@dataclass(eq=False)
class Texture:
    """An sRGB-encoded RGBA8 image (row 0 at the top) with its wrap modes (u, then v). ``texels`` is
    read-only (a view of what is given): assign a new array to change it, which drops the mip chain made
    from the old one and has the renderer upload it again."""

    texels: np.ndarray  # (h, w, 4) uint8, sRGB-encoded colour, linear alpha
    source: str  # where it came from, for messages and labels
    wrap: tuple[str, str] = ("repeat", "repeat")
    notes: list[str] = field(default_factory=list)

    def __setattr__(self, name, value):
        if name == "texels":
            value = _frozen_texels(value)
            for derived in ("mips", "linear"):
                self.__dict__.pop(derived, None)
            object.__setattr__(self, "content", Content())
        object.__setattr__(self, name, value)
        versions.touch(self, "texture")

    def __post_init__(self) -> None:
        versions.born(self)

    @property
    def size(self) -> tuple[int, int]:
        return self.texels.shape[1], self.texels.shape[0]

    def __repr__(self) -> str:
        # Short: a Material's repr would otherwise print the texels (a megabyte of numbers for spot).
        w, h = self.size
        return f"Texture({self.source!r}, {w}x{h}, wrap={self.wrap!r})"

    @cached_property
    def mips(self) -> list[np.ndarray]:
        """Level 0 and every smaller level down to 1×1, each (h, w, 4) uint8 sRGB. Filtered in linear
        float32 (its rounding, ~1e-7, is far below the 8-bit step of the stored levels): decoding by table
        and encoding by a search of the 255 rounding thresholds keep a 2048² chain well under a second."""
        levels = [self.texels]
        linear = _level_one(self.texels)
        if linear is not None:
            levels.append(_encode_fast(linear))
        else:
            linear = _DECODE[self.texels]
            linear[..., 3] = self.texels[..., 3] * np.float32(1.0 / 255.0)
        while linear.shape[0] > 1 or linear.shape[1] > 1:
            linear = _halve(_halve(linear, 0), 1)
            levels.append(_encode_fast(linear))
        return levels

    @cached_property
    def linear(self) -> list[np.ndarray]:
        """The mip chain as the GPU sees it: each uploaded level decoded to linear float64."""
        return [decode_8bit(level) for level in self.mips]
