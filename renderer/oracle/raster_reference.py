"""An independent float64 rasterizer, the oracle of the tests and of ``shade stress``: which triangle
covers each pixel centre, with its screen-space and perspective-correct barycentrics, and how far the
centre is from the triangle's edges.

It follows the stated conventions only (pixel centres at +0.5, row 0 at the top, NDC y up, reversed Z:
the largest depth wins) and shares no code with the GPU path.
"""

from dataclasses import dataclass

import numpy as np


@dataclass
class Raster:
    tri: np.ndarray  # (H, W) int, −1 where nothing covers the centre
    bary_screen: np.ndarray  # (H, W, 3)
    bary_persp: np.ndarray  # (H, W, 3)
    margin: np.ndarray  # (H, W) distance in pixels from the centre to the nearest edge of its triangle


def rasterize(clip: np.ndarray, size: tuple[int, int]) -> Raster:
    """``clip``: (m, 3, 4) clip-space corners, all in front of the camera (w > 0)."""
    w_px, h_px = size
    w = clip[..., 3]
    ndc = clip[..., :3] / w[..., None]
    sx = (ndc[..., 0] * 0.5 + 0.5) * w_px
    sy = (0.5 - ndc[..., 1] * 0.5) * h_px
    depth_ndc = ndc[..., 2]
    tri = np.full((h_px, w_px), -1)
    depth = np.full((h_px, w_px), -np.inf)
    bs = np.zeros((h_px, w_px, 3))
    bp = np.zeros((h_px, w_px, 3))
    margin = np.zeros((h_px, w_px))
    for t in range(len(clip)):
        x, y = sx[t], sy[t]
        x0, x1 = max(int(np.floor(x.min())), 0), min(int(np.ceil(x.max())), w_px)
        y0, y1 = max(int(np.floor(y.min())), 0), min(int(np.ceil(y.max())), h_px)
        if x0 >= x1 or y0 >= y1:
            continue
        px, py = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
        area = (x[1] - x[0]) * (y[2] - y[0]) - (x[2] - x[0]) * (y[1] - y[0])
        if area == 0:
            continue
        e, dist = [], []
        for i in range(3):
            a, b = (i + 1) % 3, (i + 2) % 3  # edge opposite corner i
            ei = (x[b] - x[a]) * (py - y[a]) - (y[b] - y[a]) * (px - x[a])
            e.append(ei / area)  # cross(b − a, p_i − a) equals the signed area
            dist.append(np.abs(ei) / np.hypot(x[b] - x[a], y[b] - y[a]))
        b_screen = np.stack(e, axis=-1)
        inside = (b_screen >= 0).all(axis=-1)
        z = b_screen @ depth_ndc[t]
        win = inside & (z > depth[y0:y1, x0:x1])
        if not win.any():
            continue
        bpw = b_screen / w[t]
        b_persp = bpw / bpw.sum(axis=-1, keepdims=True)
        sl = (slice(y0, y1), slice(x0, x1))
        tri[sl][win] = t
        depth[sl][win] = z[win]
        bs[sl][win] = b_screen[win]
        bp[sl][win] = b_persp[win]
        margin[sl][win] = np.min(np.stack(dist, axis=-1), axis=-1)[win]
    return Raster(tri, bs, bp, margin)
