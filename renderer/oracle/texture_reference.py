"""Texture lookups in float64 NumPy, as WebGPU defines them: the oracle for textured images.

A texel (i, j) of a w×h level is centred at ((i + 0.5) / w, (j + 0.5) / h) in texture coordinates, so a
bilinear lookup at (u, t) blends the four texels around (u·w − 0.5, t·h − 0.5); wrap modes map texel
indices outside the level back into it. Filtering happens on the linear (sRGB-decoded) values.
"""

import numpy as np


def _wrap(index: np.ndarray, n: int, mode: str) -> np.ndarray:
    if mode == "repeat":
        return np.mod(index, n)
    if mode == "clamp-to-edge":
        return np.clip(index, 0, n - 1)
    if mode == "mirror-repeat":
        period = np.mod(index, 2 * n)
        return np.where(period < n, period, 2 * n - 1 - period)
    raise ValueError(mode)


def bilinear(level: np.ndarray, uv: np.ndarray, wrap: tuple[str, str] = ("repeat", "repeat")) -> np.ndarray:
    """``level`` (h, w, c) linear float64, ``uv`` (..., 2) → (..., c)."""
    h, w = level.shape[:2]
    x = np.asarray(uv[..., 0], dtype=np.float64) * w - 0.5
    y = np.asarray(uv[..., 1], dtype=np.float64) * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    xs = [_wrap(x0, w, wrap[0]), _wrap(x0 + 1, w, wrap[0])]
    ys = [_wrap(y0, h, wrap[1]), _wrap(y0 + 1, h, wrap[1])]
    top = level[ys[0], xs[0]] * (1 - fx) + level[ys[0], xs[1]] * fx
    bottom = level[ys[1], xs[0]] * (1 - fx) + level[ys[1], xs[1]] * fx
    return top * (1 - fy) + bottom * fy
