"""Vertex normals from face normals, in float64: weighting, welding of seams, and crease splitting.

Methods (the per-node ``normals`` key):
- ``averaged``: the mean of the unit normals of the faces around a vertex — the course's definition;
- ``area``: each face weighted by its area (the sum of cross products): zero-area faces add exactly
  nothing and 1e-6 slivers almost nothing, so it is the robust default for mesh files;
- ``angle``: each face weighted by its corner angle at the vertex (Thürmer & Wüthrich 1998), which does
  not depend on how a surface patch is split into triangles;
- ``flat``: every corner gets its own face's normal (the vertices are split per face).

Vertices are welded by exact position first, so seams (UV splits, STL's unshared corners) are smoothed
over. With a crease angle, a corner only averages the faces around its vertex whose normals are within
that angle of its own face's: edges sharper than the crease stay sharp (the vertex is split), the way
Blender's "smooth by angle" and three.js's toCreasedNormals work. Vectorised with ``np.bincount``; the
crease pass works in chunks of vertices so its memory stays bounded on million-triangle meshes.
"""

import numpy as np

from renderer.errors import ShadeError
from renderer.scene.checks import Interval

METHODS = ("averaged", "area", "angle", "flat")
# Vertices split where faces meet at more than this many degrees (a scene file's crease, --crease, the API).
CREASE = Interval(0.0, 180.0, low_open=True, unit="degrees")
_FALLBACK = np.array([0.0, 0.0, 1.0])


def face_normals(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit geometric normals (CCW front) and twice the areas; zero-area faces get a zero normal."""
    p0, p1, p2 = (positions[faces[:, i]] for i in range(3))
    cross = np.cross(p1 - p0, p2 - p0)
    length = np.linalg.norm(cross, axis=1)
    unit = np.zeros_like(cross)
    ok = length > 0.0
    unit[ok] = cross[ok] / length[ok, None]
    return unit, length


def corner_angles(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """(m, 3) interior angle of each triangle at each of its corners (0 for degenerate corners)."""
    out = np.zeros(faces.shape)
    for k in range(3):
        a = positions[faces[:, (k + 1) % 3]] - positions[faces[:, k]]
        b = positions[faces[:, (k + 2) % 3]] - positions[faces[:, k]]
        out[:, k] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))
    return out


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(index of the first row of each distinct row, row → distinct id); 3× faster than
    ``np.unique(axis=0)``, which sorts rows as opaque bytes."""
    order = np.lexsort(a.T[::-1])
    s = a[order]
    new = np.r_[True, np.any(s[1:] != s[:-1], axis=1)]
    inverse = np.empty(len(a), dtype=np.int64)
    inverse[order] = np.cumsum(new) - 1
    return order[new], inverse


def weld(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge vertices at exactly the same position: (unique positions, remapped faces, old → new)."""
    first, inverse = unique_rows(positions)
    return positions[first], inverse[faces], inverse


def _normalize_or(v: np.ndarray, fallback: np.ndarray = _FALLBACK) -> np.ndarray:
    length = np.linalg.norm(v, axis=1)
    out = np.tile(fallback, (len(v), 1)).astype(np.float64)
    ok = length > 1e-300
    out[ok] = v[ok] / length[ok, None]
    return out


def _face_weights(positions, faces, method):
    """(per-face unit normals, per-corner weights (m, 3))."""
    unit, twice_area = face_normals(positions, faces)
    if method == "averaged":
        w = np.where(twice_area > 0, 1.0, 0.0)[:, None].repeat(3, axis=1)
    elif method == "area":
        w = twice_area[:, None].repeat(3, axis=1)
    elif method == "angle":
        w = corner_angles(positions, faces) * (twice_area > 0)[:, None]
    else:
        raise ShadeError(f"unknown normals method {method!r}; one of {', '.join(METHODS)}")
    return unit, w


def smooth_normals(positions: np.ndarray, faces: np.ndarray, method: str = "averaged") -> np.ndarray:
    """Per-vertex normals (same vertices as given), seams welded, no crease."""
    welded, wfaces, old_to_new = weld(positions, faces)
    unit, w = _face_weights(welded, wfaces, method)
    ids = wfaces.reshape(-1)
    contrib = (unit[:, None, :] * w[:, :, None]).reshape(-1, 3)
    summed = np.stack([np.bincount(ids, weights=contrib[:, k], minlength=len(welded)) for k in range(3)], 1)
    return _normalize_or(summed)[old_to_new]


def averaged_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return smooth_normals(positions, faces, "averaged")


def area_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    return smooth_normals(positions, faces, "area")


def creased_normals(
    positions: np.ndarray, faces: np.ndarray, method: str, crease_degrees: float, chunk: int = 4_000_000
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, faces and normals with vertices split along edges sharper than the crease angle."""
    welded, wfaces, _ = weld(positions, faces)
    unit, w = _face_weights(welded, wfaces, method)
    m = len(wfaces)
    cos_crease = np.cos(np.radians(crease_degrees))
    corner_vertex = wfaces.reshape(-1)
    corner_face = np.repeat(np.arange(m), 3)
    corner_weight = w.reshape(-1)
    order = np.argsort(corner_vertex, kind="stable")
    sorted_vertex = corner_vertex[order]
    starts = np.flatnonzero(np.r_[True, sorted_vertex[1:] != sorted_vertex[:-1]])
    sizes = np.diff(np.r_[starts, len(order)])
    corner_normal = np.zeros((3 * m, 3))
    # Chunks of whole vertex fans, each contributing sum(size²) corner pairs.
    pair_counts = sizes**2
    bounds = np.searchsorted(np.cumsum(pair_counts), np.arange(chunk, pair_counts.sum() + chunk, chunk))
    lo = 0
    for hi in np.unique(np.r_[bounds + 1, len(starts)]):
        hi = min(int(hi), len(starts))
        if hi <= lo:
            continue
        g_start, g_size = starts[lo:hi], sizes[lo:hi]
        # Every (corner a, corner b) pair within one vertex fan.
        reps = np.repeat(g_size, g_size)  # for each corner of the chunk: its fan's size
        first = np.repeat(g_start, g_size)  # its fan's first sorted position
        pos_a = np.arange(g_start[0], g_start[-1] + g_size[-1])  # the fans of a chunk are contiguous
        a = np.repeat(pos_a, reps)
        offsets = np.arange(len(a)) - np.repeat(np.cumsum(reps) - reps, reps)
        b = np.repeat(first, reps) + offsets
        ca, cb = order[a], order[b]
        keep = np.sum(unit[corner_face[ca]] * unit[corner_face[cb]], axis=1) >= cos_crease
        contrib = unit[corner_face[cb[keep]]] * corner_weight[cb[keep], None]
        for k in range(3):
            corner_normal[:, k] += np.bincount(ca[keep], weights=contrib[:, k], minlength=3 * m)
        lo = hi
    normals = _normalize_or(corner_normal)
    # One output vertex per distinct (position, normal): corners of one smooth fan share it.
    key = np.concatenate([corner_vertex[:, None].astype(np.float64), normals], axis=1)
    first_corner, new_index = unique_rows(key)
    return welded[corner_vertex[first_corner]], new_index.reshape(m, 3), normals[first_corner]


def flat_split(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every corner its own vertex carrying its face's normal."""
    unit, _ = face_normals(positions, faces)
    m = len(faces)
    return positions[faces].reshape(-1, 3), np.arange(3 * m).reshape(m, 3), np.repeat(unit, 3, axis=0)


def compute(
    positions: np.ndarray, faces: np.ndarray, method: str, crease_degrees: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions, faces, normals) for ``method``, split along creases sharper than ``crease_degrees``."""
    if crease_degrees is not None and crease_degrees not in CREASE:
        raise ShadeError(f"crease must be in {CREASE}, got {crease_degrees:g}")
    if method == "flat":
        return flat_split(positions, faces)
    if crease_degrees is None or crease_degrees >= CREASE.high:  # no two faces meet at more
        welded, wfaces, _ = weld(positions, faces)
        return welded, wfaces, smooth_normals(welded, wfaces, method)
    return creased_normals(positions, faces, method, crease_degrees)


def carry_attributes(
    original_faces: np.ndarray,
    attributes: np.ndarray,
    positions: np.ndarray,
    faces: np.ndarray,
    normals: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Put per-vertex attributes (texture coordinates, colours) of the original vertices back onto the
    vertices ``compute`` made: welding merged vertices at one position, which smooths normals across a
    UV seam but would also merge the seam's two texture coordinates. Each corner keeps its original
    vertex's attributes; an output vertex is split wherever its corners disagree, so the normals stay
    welded and the seam stays a seam. ``faces`` must list the same faces, corner for corner, as
    ``original_faces`` (every method of ``compute`` does). Returns positions, faces, normals, attributes.
    """
    corner_out = faces.reshape(-1)
    corner_attr = attributes[original_faces.reshape(-1)]
    key = np.concatenate([corner_out[:, None].astype(np.float64), corner_attr], axis=1)
    first, new_index = unique_rows(key)
    vertex = corner_out[first]
    return positions[vertex], new_index.reshape(faces.shape), normals[vertex], corner_attr[first]
