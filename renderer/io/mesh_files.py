"""Reading mesh files (OBJ, PLY, STL, OFF, GLB, glTF: what trimesh reads) into validated meshes, keeping
a glTF's (or a multi-object OBJ's) node hierarchy, with one-line errors for everything that can be wrong.

Vertex normals (``normals``): ``auto`` (the default) uses the normals stored in the file when every one
is finite and non-zero, else computes area-weighted normals with a 60° crease, so a CAD part keeps its
sharp edges and a smooth scan stays smooth; ``file`` insists on stored normals; ``averaged``, ``area``,
``angle`` and ``flat`` compute them (renderer/normals.py), with an optional crease angle.

Faces with a repeated vertex or exactly zero area are dropped (and counted in the notes): they cover no
pixel and have no normal. Loaded files are cached per process by path, size, mtime and normal options.
"""

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import normals as normals_module
from renderer.scene.meshes import Mesh, validate

SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}
FILE_NORMALS = ("auto", "file", *normals_module.METHODS)
DEFAULT_CREASE = 60.0  # degrees, for normals computed in "auto" mode


@dataclass
class FileNode:
    name: str
    parent: int | None  # index into MeshFile.nodes
    matrix: np.ndarray  # parent_from_node, float64 4×4
    mesh: Mesh | None


@dataclass
class MeshFile:
    path: Path
    nodes: list[FileNode]
    notes: list[str] = field(default_factory=list)

    def meshes(self) -> list[Mesh]:
        return list({id(n.mesh): n.mesh for n in self.nodes if n.mesh is not None}.values())

    @property
    def triangle_count(self) -> int:
        return sum(n.mesh.triangle_count for n in self.nodes if n.mesh is not None)


_cache: dict = {}


def load_mesh_file(path: Path, normals: str = "auto", crease: float | None = None) -> MeshFile:
    path = Path(path)
    if normals not in FILE_NORMALS:
        raise ShadeError(f"normals must be one of {', '.join(FILE_NORMALS)}, got {normals!r}")
    if not path.is_file():
        raise ShadeError(f"{path}: no such file")
    if path.suffix.lower() not in SUFFIXES:
        raise ShadeError(f"{path}: unsupported mesh format; supported: {', '.join(sorted(SUFFIXES))}")
    st = path.stat()
    if st.st_size == 0:
        raise ShadeError(f"{path}: file is empty")
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, normals, crease)
    if key not in _cache:
        _cache[key] = _load(path, normals, crease)
    return _cache[key]


def _load(path: Path, normals: str, crease: float | None) -> MeshFile:
    import trimesh  # deferred: it costs start-up time that a built-in scene does not need

    try:
        loaded = trimesh.load(str(path), process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files; all mean "can't read"
        text = str(exc).strip()
        first = text.splitlines()[0][:160] if text else type(exc).__name__
        raise ShadeError(f"{path}: cannot read mesh ({first})") from None
    out = MeshFile(path, [])
    if isinstance(loaded, trimesh.Scene):
        _from_scene(loaded, path, normals, crease, out)
    else:
        out.nodes.append(
            FileNode(path.stem, None, np.eye(4), _convert(loaded, str(path), normals, crease, out))
        )
    if not any(n.mesh is not None for n in out.nodes):
        raise ShadeError(f"{path}: no triangles found (not a mesh file, a point cloud, or an empty mesh?)")
    return out


def _from_scene(scene, path: Path, normals: str, crease, out: MeshFile) -> None:
    """glTF nodes (or OBJ objects) become FileNodes; each geometry is converted once and shared."""
    converted: dict[str, Mesh | None] = {}
    index: dict[str, int] = {}
    children: dict = {}
    for parent, child, data in scene.graph.to_edgelist():
        children.setdefault(parent, []).append((child, data))
    queue = [
        (scene.graph.base_frame, child, data) for child, data in children.get(scene.graph.base_frame, [])
    ]
    while queue:  # breadth first, so a parent's index is known before its children's
        parent, child, data = queue.pop(0)
        queue += [(child, c, d) for c, d in children.get(child, [])]
        geometry_name = data.get("geometry")
        mesh = None
        if geometry_name is not None:
            if geometry_name not in converted:
                geom = scene.geometry[geometry_name]
                converted[geometry_name] = (
                    _convert(geom, f"{path}: mesh {geometry_name!r}", normals, crease, out)
                    if hasattr(geom, "faces")
                    else None
                )
                if converted[geometry_name] is None:
                    out.notes.append(f"{path}: skipped {geometry_name!r}, which has no triangles")
            mesh = converted[geometry_name]
        matrix = np.asarray(data.get("matrix", np.eye(4)), dtype=np.float64)
        index[child] = len(out.nodes)
        out.nodes.append(FileNode(str(child), index.get(parent), matrix, mesh))


def _convert(geom, source: str, normals: str, crease: float | None, out: MeshFile) -> Mesh | None:
    vertices, faces = getattr(geom, "vertices", None), getattr(geom, "faces", None)
    if vertices is None or faces is None or len(faces) == 0:
        return None
    positions = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    validate(positions, faces, source)
    _, twice_area = normals_module.face_normals(positions, faces)
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    keep = (twice_area > 0) & ~repeated
    if not keep.all():
        dropped = int((~keep).sum())
        if not keep.any():
            raise ShadeError(
                f"{source}: no triangles left after dropping {dropped} degenerate (zero-area) faces"
            )
        out.notes.append(f"{source}: dropped {dropped} degenerate (zero-area) faces")
        faces = faces[keep]
    # trimesh keeps normals read from the file in its cache; reading .vertex_normals otherwise computes them.
    stored = np.asarray(geom.vertex_normals, dtype=np.float64) if "vertex_normals" in geom._cache else None
    if normals in ("auto", "file") and stored is not None:
        length = np.linalg.norm(stored, axis=1)
        bad = np.flatnonzero(~(np.isfinite(length) & (length > 1e-12)))
        if not len(bad):
            if crease is not None:
                out.notes.append(
                    f"{source}: uses the normals stored in the file, so the crease is not applied "
                    "(normals = 'area' recomputes them with it)"
                )
            return Mesh(positions, stored / length[:, None], faces)
        if normals == "file":
            raise ShadeError(f"{source}: stored vertex normal {bad[0]} is zero or not finite")
        out.notes.append(f"{source}: stored vertex normal {bad[0]} is zero or not finite; computed normals")
    elif normals == "file":
        raise ShadeError(f"{source}: the file stores no vertex normals (use normals = 'area', say)")
    method = "area" if normals in ("auto", "file") else normals
    if normals == "auto" and crease is None:
        crease = DEFAULT_CREASE
    p, f, n = normals_module.compute(positions, faces, method, crease)
    return Mesh(p, n, f)


def clear_cache() -> None:
    _cache.clear()


def describe(mesh_file: MeshFile) -> str:
    nodes = len(mesh_file.nodes)
    return (
        f"{os.path.basename(mesh_file.path)}: {nodes} node{'s' * (nodes != 1)}, "
        f"{len(mesh_file.meshes())} meshes, {mesh_file.triangle_count:,} triangles drawn"
    )
