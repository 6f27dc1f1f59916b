"""Triangle meshes as float64 NumPy arrays: validation, vertex normals, and the built-in shapes.

Built-in shapes get vertex normals two ways, as in the course: ``analytic`` from the surface equation,
or computed from the faces (``averaged`` and the other methods of ``renderer.scene.normals``).
Computing is done with NumPy scatter-adds (``np.bincount``); trimesh's fallback is a Python loop
without scipy (minutes at 300k triangles).
"""

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import checks, memory, versions
from renderer.scene import normals as normals_module
from renderer.scene.content import Content
from renderer.scene.normals import area_weighted_normals, averaged_normals, face_normals, unique_rows

__all__ = ["Mesh", "area_weighted_normals", "averaged_normals", "build_shape", "face_normals", "make_mesh"]


FLOAT32_MAX = float(np.finfo(np.float32).max)
AUTO_CREASE = 60.0  # degrees: "auto" normals computed for a mesh file or Mesh.from_arrays


# Each array field: (dtype, columns, what kinds of input are accepted). Positions must not be bool, faces
# must be integers (a float index would be truncated without a word).
_ARRAY_FIELDS = {
    "positions": (np.float64, 3, "fiu"),
    "normals": (np.float64, 3, "fiu"),
    "faces": (np.int64, 3, "iu"),
    "uvs": (np.float64, 2, "fiu"),
    "colors": (np.float64, 3, "fiu"),
}
_OPTIONAL = {"uvs", "colors"}


def frozen_array(value, what: str, dtype, columns: int, kinds: str) -> np.ndarray:
    """``value`` as a read-only C-contiguous (n, columns) array of ``dtype`` (the array itself when it
    already is one and owns its data, made read-only: the caller's later edits in place raise instead of
    leaving a stale upload; else a read-only copy), or a one-line ShadeError naming ``what``."""
    try:
        array = np.asarray(value)
    except Exception:  # ragged lists, objects NumPy cannot hold
        array = None
    if array is None or array.dtype.kind not in kinds or array.ndim != 2 or array.shape[1] != columns:
        got = f"{array.dtype} array of shape {array.shape}" if array is not None else type(value).__name__
        kind = "integers" if kinds == "iu" else "numbers"
        raise ShadeError(f"{what}: expected an (n, {columns}) array of {kind}, got {got}")
    array = np.ascontiguousarray(array, dtype=dtype)
    return versions.read_only(array)


def _array(value, name: str, field: str, rows: int | None = None) -> np.ndarray:
    """An argument of ``Mesh.from_arrays`` through the Mesh fields' own validator (``frozen_array``:
    shape and kind), then finite and, for a per-vertex array, one row per vertex; else one line."""
    what = f"Mesh.from_arrays: {name}"
    array = frozen_array(value, what, *_ARRAY_FIELDS[field])
    if rows is not None and len(array) != rows:
        raise ShadeError(f"{what}: expected {rows} rows (one per vertex), got {len(array)}")
    if array.dtype.kind == "f" and not np.isfinite(array).all():
        bad = int(np.flatnonzero(~np.isfinite(array).all(axis=1))[0])
        raise ShadeError(f"{what}: row {bad} is not finite")
    return array


@dataclass
class Mesh:
    """Vertex positions, unit normals and counter-clockwise faces, with optional texture coordinates and
    vertex colours. The arrays are read-only (what is given, converted to float64 / int64 and frozen, or a
    frozen copy where someone else may write to its data: versions.read_only): to
    change a mesh, assign a new array (``mesh.positions = mesh.positions * 2``), which drops what was
    derived from the old one and has the renderer upload it again. Contents are checked when a scene is
    validated (``shade.render`` does it): finite values, indices within range."""

    positions: np.ndarray  # (n, 3) float64
    normals: np.ndarray  # (n, 3) float64, unit length
    faces: np.ndarray  # (m, 3) int64, counter-clockwise front
    # How a built-in shape was made: (shape, parameters, normals, crease), so it can be re-tessellated.
    shape: tuple[str, dict, str, float | None] | None = None
    # Per-vertex texture coordinates (n, 2) float64, WebGPU convention (0, 0) = top-left of the image.
    uvs: np.ndarray | None = None
    # Per-vertex linear RGB (n, 3) float64 that multiplies ka and kd like a texture (a file's vertex colours).
    colors: np.ndarray | None = None

    def __setattr__(self, name, value):
        if name in _ARRAY_FIELDS:
            if not (value is None and name in _OPTIONAL):
                value = frozen_array(value, f"mesh.{name}", *_ARRAY_FIELDS[name])
            for derived in ("closed", "bounding_sphere", "float32_facts", "_checked"):
                self.__dict__.pop(derived, None)
            object.__setattr__(self, "content", Content())
        object.__setattr__(self, name, value)
        versions.touch(self, "mesh")

    def __post_init__(self) -> None:
        versions.born(self)

    @classmethod
    def from_arrays(
        cls,
        positions,
        faces,
        normals="auto",
        *,
        crease: float | None = None,
        uvs=None,
        colors=None,
    ) -> "Mesh":
        """A mesh from arrays: ``positions`` (n, 3), ``faces`` (m, 3) integer indices (counter-clockwise
        front), and vertex normals computed as a mesh file's are: ``"auto"`` (area-weighted, split at
        creases sharper than 60°), one of ``normals.METHODS`` (with an optional ``crease`` in degrees), or
        an (n, 3) array of your own. ``uvs`` (n, 2) texture coordinates with (0, 0) the top-left of the
        image; ``colors`` (n, 3) linear RGB in [0, 1]. Computing normals welds vertices at one position
        (a seam in ``uvs`` or ``colors`` stays split). Anything malformed is a one-line ShadeError."""
        p = _array(positions, "positions", "positions")
        f = _array(faces, "faces", "faces")
        validate(p, f, "Mesh.from_arrays")
        given = {"uvs": uvs, "colors": colors}
        extra = {name: _array(a, name, name, len(p)) for name, a in given.items() if a is not None}
        if "colors" in extra and not ((extra["colors"] >= 0) & (extra["colors"] <= 1)).all():
            raise ShadeError("Mesh.from_arrays: colors must be linear RGB in [0, 1]")
        if not isinstance(normals, str):
            n = _array(normals, "normals", "normals", len(p))
            length = np.linalg.norm(n, axis=1)
            bad = np.flatnonzero(~(length > 1e-12))
            if len(bad):
                raise ShadeError(f"Mesh.from_arrays: normal {bad[0]} is zero ({len(bad)} such vertices)")
            return cls(p, n / length[:, None], f, **extra)
        methods = ("auto", *normals_module.METHODS)
        if normals not in methods:
            raise ShadeError(
                f"Mesh.from_arrays: normals must be an (n, 3) array or one of {', '.join(methods)}"
            )
        if crease is not None and not (
            isinstance(crease, int | float | np.integer | np.floating)
            and not isinstance(crease, bool)
            and crease in normals_module.CREASE
        ):
            raise ShadeError(
                f"Mesh.from_arrays: crease must be in {normals_module.CREASE}, got {crease!r:.40}"
            )
        method = "area" if normals == "auto" else normals
        if normals == "auto" and crease is None:
            crease = AUTO_CREASE
        cp, cf, cn = normals_module.compute(p, f, method, crease)
        if not extra:
            return cls(cp, cn, cf)
        columns = np.concatenate(list(extra.values()), axis=1)
        cp, cf, cn, carried = normals_module.carry_attributes(f, columns, cp, cf, cn)
        split = {"uvs": carried[:, :2]} if "uvs" in extra else {}
        if "colors" in extra:
            split["colors"] = carried[:, -3:]
        return cls(cp, cn, cf, **split)

    @property
    def triangle_count(self) -> int:
        return len(self.faces)

    @cached_property
    def closed(self) -> bool:
        """Watertight and consistently oriented: every directed edge (welded by position) appears once and
        its reverse once. Only then is back-face culling invisible from outside."""
        _, inverse = unique_rows(self.positions)
        f = inverse[self.faces]
        directed = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        forward = directed[:, 0] * (len(self.positions) + 1) + directed[:, 1]
        backward = directed[:, 1] * (len(self.positions) + 1) + directed[:, 0]
        # Sorted instead of np.unique: the same answer, and np.unique imports numpy.ma (~15 ms per start).
        forward.sort()
        backward.sort()
        return bool((forward[1:] != forward[:-1]).all() and np.array_equal(forward, backward))

    @cached_property
    def float32_facts(self) -> "Float32Facts":
        """What the GPU's float32 copies of the positions and normals are like (the vertex stage's
        specialisations rest on it: renderer/shading/specialize.py, vertex_constants)."""
        p, n = self.positions.astype(np.float32), self.normals.astype(np.float32)
        plain = all(_zero_or_normal(a) for a in (p, n))
        largest = float(np.abs(n).max()) if np.isfinite(n).all() and n.size else math.inf
        return Float32Facts(plain, largest)

    @cached_property
    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """Model-space centre (of the box) and radius of a sphere holding every vertex."""
        centre = (self.positions.min(axis=0) + self.positions.max(axis=0)) / 2.0
        return centre, float(np.linalg.norm(self.positions - centre, axis=1).max())


@dataclass(frozen=True)
class Float32Facts:
    """``plain``: every float32 position and normal component is +0 or a normal number (none is −0 or
    subnormal); ``largest_normal``: the largest |component| of the float32 normals, inf where one is not
    finite."""

    plain: bool
    largest_normal: float


def _zero_or_normal(a: np.ndarray) -> bool:
    tiny = np.finfo(np.float32).tiny  # the smallest normal float32
    return not (((a == 0) & np.signbit(a)) | ((a != 0) & (np.abs(a) < tiny))).any()


def validate(positions: np.ndarray, faces: np.ndarray, source: str) -> None:
    """Reject what would otherwise be dropped silently by the GPU: NaN/Inf, bad indices, no triangles."""
    if positions.ndim != 2 or positions.shape[1] != 3 or len(positions) == 0:
        raise ShadeError(f"{source}: no vertex positions")
    if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
        raise ShadeError(f"{source}: no triangles (a point cloud or an empty mesh?)")
    bad = np.flatnonzero(~np.isfinite(positions).all(axis=1))
    if len(bad):
        raise ShadeError(f"{source}: vertex position {bad[0]} is not finite ({len(bad)} such vertices)")
    # The GPU gets float32: anything past its range would become ±Inf there.
    huge = np.flatnonzero((np.abs(positions) > FLOAT32_MAX).any(axis=1))
    if len(huge):
        raise ShadeError(f"{source}: vertex position {huge[0]} is beyond the float32 range (±3.4e38)")
    out = np.flatnonzero(((faces < 0) | (faces >= len(positions))).any(axis=1))
    if len(out):
        raise ShadeError(f"{source}: face {out[0]} has a vertex index out of range 0..{len(positions) - 1}")


def make_mesh(positions, faces, normals: np.ndarray | None, source: str) -> Mesh:
    positions = np.ascontiguousarray(positions, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    validate(positions, faces, source)
    if normals is None:
        normals = averaged_normals(positions, faces)
    return Mesh(positions, np.ascontiguousarray(normals, dtype=np.float64), faces)


# --- built-in shapes --------------------------------------------------------------------------------


def _subdivide(positions: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split each triangle into four at its edge midpoints (midpoints shared between neighbours)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges.sort(axis=1)
    # One int64 key per edge sorts in the same order as the rows (b < n) and 4× faster than
    # np.unique(axis=0), which compares rows as opaque bytes.
    n = len(positions)
    keys, inverse = np.unique(edges[:, 0] * n + edges[:, 1], return_inverse=True)
    unique = np.stack([keys // n, keys % n], axis=1)
    inverse = inverse.reshape(-1)
    mid = (positions[unique[:, 0]] + positions[unique[:, 1]]) / 2.0
    mid /= np.linalg.norm(mid, axis=1, keepdims=True)
    m = len(faces)
    a, b, c = faces[:, 0], faces[:, 1], faces[:, 2]
    ab, bc, ca = (inverse[k * m : (k + 1) * m] + len(positions) for k in range(3))
    new_faces = np.concatenate(
        [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
    )
    return np.concatenate([positions, mid]), new_faces


def icosphere(subdivisions: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit sphere from a subdivided icosahedron: 20·4^s triangles. Returns positions, faces, normals."""
    t = (1.0 + 5.0**0.5) / 2.0
    p = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
        dtype=np.float64,
    )  # fmt: skip
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )  # fmt: skip
    for _ in range(subdivisions):
        p, f = _subdivide(p, f)
    return p, f, p.copy()


def _grid_faces(rows: int, cols: int, wrap_cols: bool) -> np.ndarray:
    """Two CCW triangles per cell of a (rows+1) × cols(+1) vertex grid, u along columns."""
    stride = cols if wrap_cols else cols + 1
    i, j = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    j1 = (j + 1) % cols if wrap_cols else j + 1
    v00, v01 = i * stride + j, i * stride + j1
    v10, v11 = (i + 1) * stride + j, (i + 1) * stride + j1
    tri_a = np.stack([v00, v10, v11], axis=-1).reshape(-1, 3)
    tri_b = np.stack([v00, v11, v01], axis=-1).reshape(-1, 3)
    return np.concatenate([tri_a, tri_b]).astype(np.int64)


def uv_sphere(segments: int = 32, rings: int = 16) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit latitude/longitude sphere; the poles are single vertices with triangle fans."""
    theta = np.linspace(0.0, np.pi, rings + 1)[1:-1]  # polar angle, poles excluded
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    th, ph = np.meshgrid(theta, phi, indexing="ij")
    ring = np.stack([np.sin(th) * np.sin(ph), np.cos(th), np.sin(th) * np.cos(ph)], axis=-1).reshape(-1, 3)
    north, south = len(ring), len(ring) + 1
    p = np.concatenate([ring, [[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]]])
    body = _grid_faces(rings - 2, segments, wrap_cols=True)
    j = np.arange(segments)
    top = np.stack([np.full(segments, north), j, (j + 1) % segments], axis=1)
    last = (rings - 2) * segments
    bottom = np.stack([np.full(segments, south), last + (j + 1) % segments, last + j], axis=1)
    return p, np.concatenate([top, body, bottom]).astype(np.int64), p.copy()


def torus(
    major_segments: int = 48, minor_segments: int = 24, major_radius: float = 1.0, minor_radius: float = 0.35
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Torus around the Y axis; the analytic normal points away from the tube's centre circle."""
    u = np.linspace(0.0, 2.0 * np.pi, major_segments, endpoint=False)
    v = np.linspace(0.0, 2.0 * np.pi, minor_segments, endpoint=False)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    centre = np.stack([np.sin(uu), np.zeros_like(uu), np.cos(uu)], axis=-1) * major_radius
    n = np.stack([np.sin(uu) * np.cos(vv), np.sin(vv), np.cos(uu) * np.cos(vv)], axis=-1)
    p = (centre + minor_radius * n).reshape(-1, 3)
    # Rows run around the major circle and wrap; _grid_faces wraps columns only, so wrap rows by hand.
    i, j = np.meshgrid(np.arange(major_segments), np.arange(minor_segments), indexing="ij")
    i1, j1 = (i + 1) % major_segments, (j + 1) % minor_segments
    v00, v01 = i * minor_segments + j, i * minor_segments + j1
    v10, v11 = i1 * minor_segments + j, i1 * minor_segments + j1
    f = np.concatenate(
        [np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)]
    )
    return p, f.astype(np.int64), n.reshape(-1, 3)


def cube() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cube [-1, 1]³ with four vertices per face, so each face has its own (exact) normal."""
    ps, fs, ns = [], [], []
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            a, b = np.zeros(3), np.zeros(3)
            a[(axis + 1) % 3], b[(axis + 2) % 3] = 1.0, 1.0
            if sign < 0:
                a, b = b, a  # keep the corners counter-clockwise seen from outside
            corners = [n - a - b, n + a - b, n + a + b, n - a + b]
            base = len(ps)
            ps += corners
            ns += [n] * 4
            fs += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return np.array(ps), np.array(fs, dtype=np.int64), np.array(ns)


def plane(segments: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Square [-1, 1]² in the XZ plane, facing +Y."""
    t = np.linspace(-1.0, 1.0, segments + 1)
    zz, xx = np.meshgrid(t, t, indexing="ij")
    p = np.stack([xx, np.zeros_like(xx), zz], axis=-1).reshape(-1, 3)
    f = _grid_faces(segments, segments, wrap_cols=False)
    # With u = x along columns and v = z along rows, _grid_faces' winding is CCW seen from +Y.
    return p, f, np.tile([0.0, 1.0, 0.0], (len(p), 1))


SHAPES = {
    "icosphere": (icosphere, {"subdivisions": int}),
    "uv_sphere": (uv_sphere, {"segments": int, "rings": int}),
    "torus": (
        torus,
        {"major_segments": int, "minor_segments": int, "major_radius": float, "minor_radius": float},
    ),
    "cube": (cube, {}),
    "plane": (plane, {"segments": int}),
}

# The segment counts of each shape (with their defaults), which re-tessellation doubles or halves.
SEGMENT_PARAMS = {
    "uv_sphere": {"segments": 32, "rings": 16},
    "torus": {"major_segments": 48, "minor_segments": 24},
    "plane": {"segments": 1},
}


def retessellated(mesh: Mesh, step: int) -> Mesh | None:
    """The same built-in shape with 4^step times the triangles (icosphere subdivisions + step, segment
    counts × 2^step), within sane bounds; None for meshes that are not built-in shapes."""
    if mesh.shape is None:
        return None
    shape, params, normals, crease = mesh.shape
    return build_shape(shape, _retessellated_params(shape, params, step), normals, crease)


def retessellated_count(mesh: Mesh, step: int) -> int:
    """How many triangles ``retessellated(mesh, step)`` would make, without making them."""
    shape, params = mesh.shape[0], mesh.shape[1]
    return triangle_count(shape, _retessellated_params(shape, params, step))


def _retessellated_params(shape: str, params: dict, step: int) -> dict:
    params = dict(params)
    if shape == "icosphere":
        params["subdivisions"] = max(0, min(7, params.get("subdivisions", 3) + step))
    for key, default in SEGMENT_PARAMS.get(shape, {}).items():
        value = params.get(key, default) * 2.0**step
        params[key] = int(max(1 if shape == "plane" else 3, min(4096, round(value))))
    return params


# Guards against a typo making a shape of billions of triangles: past this the user must load a file.
MAX_SHAPE_TRIANGLES = 20_000_000


SHAPE_NORMALS = ("analytic", *normals_module.METHODS)


def build_shape(shape: str, params: dict, normals: str = "analytic", crease: float | None = None) -> Mesh:
    """A built-in shape with ``analytic`` (surface equation) or computed vertex normals (see normals.py)."""
    if shape not in SHAPES:
        raise ShadeError(f"unknown shape {shape!r}; built-in shapes: {', '.join(SHAPES)}")
    fn, _ = SHAPES[shape]
    _check_shape_size(shape, params, normals)
    p, f, n = fn(**params)
    if normals not in SHAPE_NORMALS:
        raise ShadeError(f"mesh normals: {checks.not_one_of(normals, SHAPE_NORMALS)}")
    # The plane has texture coordinates: u = (x + 1) / 2, t = (z + 1) / 2 (seen from +Y with −Z up, the
    # image is upright and unmirrored); the other shapes have none (their seams would need split vertices).
    uvs = np.stack([(p[:, 0] + 1.0) / 2.0, (p[:, 2] + 1.0) / 2.0], axis=1) if shape == "plane" else None
    if normals != "analytic":
        original = f
        p, f, n = normals_module.compute(p, f, normals, crease)
        if uvs is not None:
            p, f, n, uvs = normals_module.carry_attributes(original, uvs, p, f, n)
    mesh = make_mesh(p, f, n, source=f"shape {shape}")
    mesh.uvs = uvs
    mesh.shape = (shape, dict(params), normals, crease)
    return mesh


def _check_shape_size(shape: str, params: dict, normals: str = "analytic") -> None:
    for key, value in params.items():
        if (
            key.endswith(("segments", "rings", "subdivisions"))
            and value < (0 if key == "subdivisions" else 3)
            and not (shape == "plane" and value >= 1)
        ):
            raise ShadeError(f"shape {shape}: {key} = {value} is too small")
        if key.endswith("radius") and not (value > 0 and np.isfinite(value)):
            raise ShadeError(f"shape {shape}: {key} must be positive, got {value}")
    if params.get("subdivisions", 0) > 12:  # before 4^s: a huge exponent would hang the estimate itself
        raise ShadeError(f"shape {shape}: subdivisions = {params['subdivisions']} is more than 12")
    estimate = triangle_count(shape, params)
    if estimate > MAX_SHAPE_TRIANGLES:
        raise ShadeError(
            f"shape {shape}: {estimate:,} triangles is more than the {MAX_SHAPE_TRIANGLES:,} allowed"
        )
    per_triangle = BUILD_BYTES_PER_TRIANGLE["analytic" if normals == "analytic" else "computed"]
    memory.check_fits(
        f"shape {shape} ({estimate:,} triangles)",
        {"vertices, faces and normals": per_triangle * estimate},
        "use fewer segments or subdivisions",
    )


# Peak bytes per triangle while building a shape (tracemalloc, 200k triangles): computed normals weld,
# sort and scatter; analytic ones only evaluate the surface.
BUILD_BYTES_PER_TRIANGLE = {"analytic": 140, "computed": 340}


def triangle_count(shape: str, params: dict) -> int:
    """How many triangles ``build_shape(shape, params)`` makes, without making them."""
    return {
        "icosphere": lambda: 20 * 4 ** params.get("subdivisions", 3),
        "uv_sphere": lambda: 2 * params.get("segments", 32) * (params.get("rings", 16) - 1),
        "torus": lambda: 2 * params.get("major_segments", 48) * params.get("minor_segments", 24),
        "plane": lambda: 2 * params.get("segments", 1) ** 2,
        "cube": lambda: 12,
    }[shape]()
