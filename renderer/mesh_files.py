"""Reading mesh files (any format trimesh reads) into our validated ``Mesh``, with one-line errors."""

from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.meshes import Mesh, area_weighted_normals, make_mesh, validate

SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}


def load_mesh_file(path: Path) -> Mesh:
    """Load a mesh file as one triangle mesh (a glTF scene is flattened with its node transforms).

    Vertex normals are area-weighted face normals (robust to the slivers and zero-area faces real files
    contain); normals stored in the file are not used yet.
    """
    path = Path(path)
    if not path.is_file():
        raise ShadeError(f"{path}: no such file")
    if path.suffix.lower() not in SUFFIXES:
        raise ShadeError(f"{path}: unsupported mesh format; supported: {', '.join(sorted(SUFFIXES))}")
    if path.stat().st_size == 0:
        raise ShadeError(f"{path}: file is empty")
    import trimesh  # deferred: it costs start-up time that a built-in scene does not need

    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files; all mean "can't read"
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ShadeError(f"{path}: cannot read mesh ({first})") from None
    faces = getattr(loaded, "faces", None)
    vertices = getattr(loaded, "vertices", None)
    if vertices is None or faces is None or len(faces) == 0:
        raise ShadeError(f"{path}: no triangles found (not a mesh file, a point cloud, or an empty mesh?)")
    positions, faces = np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)
    validate(positions, faces, str(path))
    return make_mesh(positions, faces, area_weighted_normals(positions, faces), source=str(path))
