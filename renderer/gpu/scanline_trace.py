"""One triangle's walk as the scanline rasterizer did it: the colour pass of ``wgsl/scanline.wgsl`` with
``TRACE`` records the traced triangle's setup (sorted vertices, C₁₂, C₁₃, C₂₃), each scanline's P, Q and
C_PQ and each pixel's I_M and the colour it wrote; this module runs that frame and reads the record back
as a ``Walk``. The demo's stepping view draws and prints these values: they are the shader's own float32
numbers, not a second implementation of the algorithm.

The traced lane is what the model interpolates: Gouraud's colour (flat: its one colour), Phong's normal
(before it is renormalised per pixel).
"""

from dataclasses import dataclass, field, replace

import numpy as np

from renderer.gpu.scanline import TRACE_HEADER
from renderer.scene.scene import Scene

NO_TRIANGLE = 0xFFFFFFFE  # a key no frame reaches: the frame's owners without a traced walk


@dataclass
class Pixel:
    x: int  # column; its centre is x + 0.5
    value: np.ndarray  # I_M (3,) float32, the value the walk reached at this centre
    color: np.ndarray | None  # the colour this triangle wrote (float32 linear RGB); None: hidden


@dataclass
class Row:
    y: int  # row; the scanline y_r = y + 0.5
    x_p: float
    x_q: float
    i_p: np.ndarray  # (3,) float32
    i_q: np.ndarray
    c_pq: np.ndarray
    first: int  # the span's pixels first .. last - 1 (first >= last: no pixel centre on this scanline)
    last: int
    upper: bool  # P on edge 1–2 (else 2–3)
    pixels: list[Pixel] = field(default_factory=list)


@dataclass
class Walk:
    key: int  # the triangle's place in the frame's draw order
    size: tuple[int, int]
    xy: np.ndarray  # (3, 2) vertices 1, 2, 3 (sorted by y) in pixels, where the values are
    grid: np.ndarray  # (3, 2) the same snapped to 1/256 px: what decides coverage
    values: np.ndarray  # (3, 3) I₁, I₂, I₃
    c12: np.ndarray  # (3,) the edge constants dI/dy
    c13: np.ndarray
    c23: np.ndarray
    slopes: np.ndarray  # (3,) dx/dy of edges 1–2, 1–3, 2–3
    rows: list[Row]
    p_left: bool
    corners: int  # after clipping against the near plane: 3, or 4 (only the first part is traced)
    owner: np.ndarray  # (H, W) int64 key of the triangle each pixel shows, -1 none
    image: np.ndarray  # (H, W, 4) float32 the frame's colour, as shade render --float-out
    model: str = ""  # the traced node's shading model
    mode: str = ""  # incremental or direct
    node: str = ""
    triangle: int = 0  # its index in the node's mesh


def _vec(words: np.ndarray, slot: int) -> np.ndarray:
    return words[4 * slot : 4 * slot + 4].view(np.float32)


def parse(words: np.ndarray, owners: np.ndarray, size: tuple[int, int], image: np.ndarray) -> Walk | None:
    """The trace buffer (uint32 words) as a ``Walk``; None when the triangle was not walked (culled,
    off-screen or not in the frame)."""
    w, h = size
    head = _vec(words, 1)
    if head[2] != 1.0:
        return None
    rows_f = _vec(words, 0)
    key = int(words[4 * 1 + 3])
    v = np.array([_vec(words, 2 + k) for k in range(3)])
    values = np.array([_vec(words, 5 + k)[:3] for k in range(3)])
    edges = np.array([_vec(words, 8 + k) for k in range(3)])
    top, middle, bottom = (int(rows_f[k]) for k in range(3))
    pixel_base = TRACE_HEADER + 4 * h
    rows = []
    for y in range(top, bottom):
        slot = TRACE_HEADER + 4 * y
        xs, ip, iq, cpq = (_vec(words, slot + k) for k in range(4))
        row = Row(y, float(xs[0]), float(xs[1]), ip[:3].copy(), iq[:3].copy(), cpq[:3].copy(),
                  int(ip[3]), int(iq[3]), y < middle)  # fmt: skip
        for x in range(row.first, row.last):
            rec = _vec(words, pixel_base + 2 * (y * w + x))
            shown = _vec(words, pixel_base + 2 * (y * w + x) + 1)
            color = shown[:3].copy() if shown[3] == 1.0 else None
            row.pixels.append(Pixel(x, rec[:3].copy(), color))
        rows.append(row)
    owner = np.where(owners == 0, -1, (~owners).astype(np.int64)).reshape(h, w)
    return Walk(key, size, v[:, :2].copy(), v[:, 2:].copy(), values, edges[0, :3].copy(),
                edges[1, :3].copy(), edges[2, :3].copy(), edges[:, 3].copy(), rows, bool(rows_f[3] == 1.0),
                int(_vec(words, 12)[0]), owner, image)  # fmt: skip


def _frame(scene: Scene, size: tuple[int, int], key: int, model) -> tuple:
    """(trace words, owners, the float image, the frame's drawn nodes) of one traced frame."""
    from renderer.gpu.frame import FrameStats
    from renderer.gpu.offscreen_render import DEVICE_LOCK, _target, get_renderer

    with DEVICE_LOCK:
        renderer = get_renderer()
        target = _target(renderer, size, 1, display=False, srgb=True, outputs=False)
        words, owners = renderer.scanline.trace(scene, target.target, model, key, FrameStats())
        return words, owners, target.read(), list(renderer.scanline.drawn)


def trace(scene: Scene, size: tuple[int, int], key: int | None = None, model=None) -> Walk | None:
    """Draw ``scene`` with the scanline rasterizer at ``size`` and trace triangle ``key`` (None: the
    first of ``ranked``). None when nothing is visible or the triangle is not walked. Raises ShadeError
    where the scanline path refuses the scene (textures, MSAA…)."""
    from renderer.scene.materials import ShadingModel

    scene = replace(scene, rasterizer="scanline")
    model = ShadingModel(model) if model is not None else None
    if key is None:
        keys = ranked(visible(scene, size, model))
        if not keys:
            return None
        key = keys[0]
    words, owners, image, drawn = _frame(scene, size, key, model)
    walk = parse(words, owners, size, image)
    if walk is not None:
        for first, count, node, node_model in drawn:
            if first <= key < first + count:
                walk.node, walk.triangle, walk.model = node.name, key - first, node_model.value
        walk.mode = str(scene.scanline_mode)
    return walk


def visible(scene: Scene, size: tuple[int, int], model=None) -> np.ndarray:
    """The scanline frame's owner map: (H, W) the key of the triangle each pixel shows, -1 none."""
    from renderer.scene.materials import ShadingModel

    model = ShadingModel(model) if model is not None else None
    _, owners, _, _ = _frame(replace(scene, rasterizer="scanline"), size, NO_TRIANGLE, model)
    return np.where(owners == 0, -1, (~owners).astype(np.int64)).reshape(size[1], size[0])


def ranked(owner: np.ndarray) -> list[int]:
    """The visible triangles' keys, those wholly inside the frame first (a cut one makes a poor
    figure), each group by the pixels it shows, most first."""
    keys, counts = np.unique(owner[owner >= 0], return_counts=True)
    border = set(np.concatenate([owner[0], owner[-1], owner[:, 0], owner[:, -1]]).tolist())
    order = sorted(
        zip(keys.tolist(), counts.tolist(), strict=True), key=lambda kc: (kc[0] in border, -kc[1], kc[0])
    )
    return [k for k, _ in order]
