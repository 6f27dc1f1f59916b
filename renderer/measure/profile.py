"""The Mach-band figure as numbers: the linear luminance of a float image along a line, the mesh edges the
line crosses, and the intensity and gradient jump at each (the same measurement as ``edge_visibility``).

Pure NumPy. Coordinates are image pixels, x right, y down, pixel (i, j) covering [i, i+1) × [j, j+1): a
mouse position in a window of the image's size is one. The line is sampled once per pixel of its length;
each sample is the pixel under it (no interpolation), so the values are the image's own.
"""

from dataclasses import dataclass, field

import numpy as np

from renderer.measure.seeing import ScreenEdges, luminance, measure_edge, screen_edges
from renderer.scene.scene import Scene

# How far either side of a crossing (pixels, across the edge) the owners are looked up: the edge is
# visible there if one side is face 1 and the other face 2. Several, for crossings near a vertex.
_SIDE_OFFSETS = (0.75, 0.4, 1.5)


@dataclass
class Crossing:
    """A mesh edge the line crosses, where it is visible."""

    distance: float  # pixels along the line from its start
    point: tuple[float, float]  # where, image pixels
    edge: int  # index into the ScreenEdges it came from
    intensity_jump: float  # |I₂(0) − I₁(0)|, NaN where edge_visibility could not measure it
    gradient_jump: float  # |slope₂ − slope₁| per pixel, NaN likewise


@dataclass
class Profile:
    start: tuple[float, float]
    end: tuple[float, float]
    distance: np.ndarray  # (n,) pixels along the line
    pixels: np.ndarray  # (n, 2) int: the (x, y) of the pixel each sample reads
    luminance: np.ndarray  # (n,) Rec. 709 luminance of linear RGB; NaN where the line leaves the image
    crossings: list[Crossing] = field(default_factory=list)


def parse_line(text: str) -> tuple[float, float, float, float]:
    """'x0,y0,x1,y1' → four floats (ValueError naming the problem)."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(np.isfinite(values)):
        raise ValueError(f"expected X0,Y0,X1,Y1 (four finite numbers), got {text!r}")
    if values[:2] == values[2:]:
        raise ValueError(f"the line {text!r} has no length (both ends are the same point)")
    return values


def sample_line(values: np.ndarray, p0, p1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(distance, pixels, samples) of the 2-D array ``values`` along p0 → p1: one sample per pixel of
    length (both ends included), each the pixel containing the point; NaN outside the image."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    length = float(np.hypot(*(p1 - p0)))
    n = max(2, int(np.ceil(length)) + 1)
    t = np.linspace(0.0, 1.0, n)
    points = p0 + t[:, None] * (p1 - p0)
    # The end on a pixel boundary (x = w) belongs to the last pixel, not outside the image.
    pixels = np.floor(points).astype(np.int64)
    h, w = values.shape[:2]
    pixels = np.where(points == (w, h), pixels - 1, pixels)
    inside = (pixels[:, 0] >= 0) & (pixels[:, 0] < w) & (pixels[:, 1] >= 0) & (pixels[:, 1] < h)
    out = np.full(n, np.nan)
    out[inside] = values[pixels[inside, 1], pixels[inside, 0]]
    return t * length, pixels, out


def segment_crossings(p0, p1, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which segments a[i]–b[i] (k, 2) the segment p0–p1 crosses: (indices, s), s in [0, 1] the fraction
    of the way from p0 to p1, sorted by s. Parallel segments never cross."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    a, b = np.asarray(a, dtype=np.float64).reshape(-1, 2), np.asarray(b, dtype=np.float64).reshape(-1, 2)
    r, e = p1 - p0, b - a
    denom = r[0] * e[:, 1] - r[1] * e[:, 0]
    q = a - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (q[:, 0] * e[:, 1] - q[:, 1] * e[:, 0]) / denom
        u = (q[:, 0] * r[1] - q[:, 1] * r[0]) / denom
    hit = (np.abs(denom) > 1e-12) & (s >= 0) & (s <= 1) & (u >= 0) & (u <= 1)
    idx = np.flatnonzero(hit)
    order = np.argsort(s[idx], kind="stable")
    return idx[order], s[idx][order]


def _visible_at(edges: ScreenEdges, i: int, q: np.ndarray) -> bool:
    """Face 1 on one side of edge i at q and face 2 on the other: the edge is what one sees there."""
    tri = edges.raster.tri
    h, w = tri.shape
    d = edges.b[i] - edges.a[i]
    n = np.array([-d[1], d[0]]) / np.hypot(*d)
    if np.dot(edges.third[i] - edges.a[i], n) > 0:
        n = -n  # from face 1 into face 2
    for off in _SIDE_OFFSETS:
        owners = []
        for p in (q - off * n, q + off * n):
            x, y = int(np.floor(p[0])), int(np.floor(p[1]))
            owners.append(tri[y, x] if 0 <= x < w and 0 <= y < h else -1)
        if owners[0] == edges.face1[i] and owners[1] == edges.face2[i]:
            return True
    return False


def crossed_edges(edges: ScreenEdges, p0, p1) -> list[tuple[int, float]]:
    """(edge index, s) of the visible edges the line crosses, in order along it."""
    p0, p1 = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    idx, s = segment_crossings(p0, p1, edges.a, edges.b)
    hits = zip(idx, s, strict=True)
    return [(int(i), float(t)) for i, t in hits if _visible_at(edges, i, p0 + t * (p1 - p0))]


def luminance_profile(
    scene: Scene, image: np.ndarray, p0, p1, edges: ScreenEdges | None = None, min_length_px: float = 6.0
) -> Profile:
    """The profile of ``image`` (H, W, ≥3 linear float, rendered from ``scene.camera``) along p0 → p1,
    with the crossed edges and their jumps measured as ``edge_visibility`` measures them (edges shorter
    than ``min_length_px`` on screen, or not measurable there, get NaN). ``edges``: ``screen_edges`` of
    the scene at the image's size, when several images of one view are profiled."""
    h, w = image.shape[:2]
    edges = edges if edges is not None else screen_edges(scene, (w, h))
    lum = luminance(image)
    distance, pixels, values = sample_line(lum, p0, p1)
    p0a, p1a = np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)
    length = float(np.hypot(*(p1a - p0a)))
    crossings = []
    for i, s in crossed_edges(edges, p0a, p1a):
        pa, pb = edges.a[i], edges.b[i]
        jump = grad = float("nan")
        if np.hypot(*(pb - pa)) >= min_length_px:
            m = measure_edge(edges.raster.tri, lum, pa, pb, edges.third[i], edges.face1[i], edges.face2[i])
            if m is not None:
                jump, grad = float(m[0]), float(m[1])
        q = p0a + s * (p1a - p0a)
        crossings.append(Crossing(s * length, (float(q[0]), float(q[1])), i, jump, grad))
    return Profile(tuple(map(float, p0)), tuple(map(float, p1)), distance, pixels, values, crossings)


def summary_lines(label: str, profile: Profile) -> list[str]:
    """The profile's numbers as text: the luminance range, then one line per crossed edge."""
    lum = profile.luminance[np.isfinite(profile.luminance)]
    lo, hi = (float(lum.min()), float(lum.max())) if lum.size else (float("nan"),) * 2
    x0, y0 = profile.start
    x1, y1 = profile.end
    lines = [
        f"profile {label}: {x0:g},{y0:g} -> {x1:g},{y1:g}, {len(profile.distance)} samples, luminance "
        f"{lo:.4f}..{hi:.4f}, {len(profile.crossings)} edges crossed"
    ]
    for c in profile.crossings:
        lines.append(
            f"  edge at {c.distance:6.1f} px ({c.point[0]:.1f},{c.point[1]:.1f}): intensity jump "
            f"{c.intensity_jump:.2e}, gradient jump {c.gradient_jump:.2e}"
        )
    return lines
