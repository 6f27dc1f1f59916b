"""Reading mesh files (OBJ, PLY, STL, OFF, GLB, glTF: what trimesh reads) into validated meshes, keeping
a glTF's (or a multi-object OBJ's) node hierarchy, with one-line errors for everything that can be wrong.

Vertex normals (``normals``): ``auto`` (the default) uses the normals stored in the file when every one
is finite and non-zero, else computes area-weighted normals with a 60° crease, so a CAD part keeps its
sharp edges and a smooth scan stays smooth; ``file`` insists on stored normals; ``averaged``, ``area``,
``angle`` and ``flat`` compute them (renderer/scene/normals.py), with an optional crease angle.

Faces with a repeated vertex or exactly zero area are dropped (and counted in the notes): they cover no
pixel and have no normal. Loaded files are cached per process by path, size, mtime and normal options
(the 8 most recently used, at most 512 MiB of arrays). Vertices far from their own origin are moved to
their box centre in float64 and the offset goes into the node's transform (see ``_recentre``). The node
hierarchy must be a tree: a cycle or a node with two parents is an error naming the node.

Texture coordinates (OBJ ``vt``, glTF ``TEXCOORD_0``, PLY ``s,t`` / ``u,v``) and vertex colours (glTF
``COLOR_0``, PLY/OBJ colours) are kept per vertex and converted to WebGPU's convention (t = 1 − v: OBJ
and PLY have v up; trimesh already flips glTF's to match). Welding for normals does not merge them:
a UV seam stays split (normals.carry_attributes). Materials: renderer/io/file_materials.py.
"""

import os
import stat
import threading
from collections import OrderedDict, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import file_materials, paths
from renderer.io.gltf_instancing import EXTENSION, instance_matrices
from renderer.io.gltf_instancing import check_file as check_instancing
from renderer.io.paths import resolve_input, short, show
from renderer.io.request import NORMALS
from renderer.scene import checks
from renderer.scene import normals as normals_module
from renderer.scene.meshes import AUTO_CREASE, Mesh, validate
from renderer.scene.textures import srgb_to_linear

SUFFIXES = {".obj", ".ply", ".stl", ".off", ".glb", ".gltf"}
FRONTS = ("+z", "-z", "+x", "-x")
# Where the default view of a mesh file looks from. glTF says it: "the front of a glTF asset faces +Z".
# OBJ, PLY, STL and OFF have no convention, so +Z as well, unless the file names its front in a comment
# near its top — an OBJ line ``# front -z``, a PLY header line ``comment front -z`` (one of FRONTS;
# other readers skip comments). meshes/spot.obj faces −Z (its face is at its −Z end) and says so.
FRONT_RULE = "glTF faces +Z; OBJ/PLY/STL/OFF +Z unless a comment '# front -z' (PLY: 'comment front -z') says"
FRONT_SCAN_BYTES = 4096  # the hint is looked for in the file's first 4 KiB
_FRONT_PREFIX = {".obj": b"#", ".ply": b"comment"}

FILE_NORMALS = NORMALS  # renderer/io/request.py states the choices
DEFAULT_CREASE = AUTO_CREASE  # degrees, for normals computed in "auto" mode (as Mesh.from_arrays)


@dataclass
class FileNode:
    name: str
    parent: int | None  # index into MeshFile.nodes
    matrix: np.ndarray  # parent_from_node, float64 4×4
    mesh: Mesh | None
    # The Material fields the file sets for this node's mesh (None: the file says nothing).
    material: dict | None = None


@dataclass
class MeshFile:
    path: Path
    nodes: list[FileNode]
    notes: list[str] = field(default_factory=list)
    # Every file it was read from (itself, MTL libraries, textures, buffers) with the SHA-256 of the bytes
    # used, and their stat signature: the cache reloads when one changes, appears or goes.
    reads: paths.Reads = field(default_factory=paths.Reads)
    dependencies: tuple = ()
    # Which way the model faces, so the default view shows its front (see FRONT_RULE).
    front: str = "+z"

    def meshes(self) -> list[Mesh]:
        return list({id(n.mesh): n.mesh for n in self.nodes if n.mesh is not None}.values())

    @property
    def triangle_count(self) -> int:
        return sum(n.mesh.triangle_count for n in self.nodes if n.mesh is not None)


# Loaded files, most recently used last: at most CACHE_FILES entries and CACHE_BYTES of arrays, so a long
# process re-reading files that change (a watch loop, a service) does not grow without bound.
_cache: "OrderedDict[tuple, MeshFile]" = OrderedDict()
CACHE_FILES = 8
CACHE_BYTES = 512 * 2**20
MAX_FILE_NODES = 1_000_000  # glTF nodes per file: beyond that, refuse rather than walk for minutes
_cache_lock = threading.Lock()  # the cache is shared by every thread of the process (shade.load)


def _nbytes(mesh_file: "MeshFile") -> int:
    return sum(m.positions.nbytes + m.normals.nbytes + m.faces.nbytes for m in mesh_file.meshes())


def _remember(key: tuple, mesh_file: "MeshFile") -> None:
    with _cache_lock:
        _remember_locked(key, mesh_file)


def _remember_locked(key: tuple, mesh_file: "MeshFile") -> None:
    _cache[key] = mesh_file
    _cache.move_to_end(key)
    while len(_cache) > CACHE_FILES or (len(_cache) > 1 and sum(map(_nbytes, _cache.values())) > CACHE_BYTES):
        _cache.popitem(last=False)


def load_mesh_file(
    path: Path, normals: str = "auto", crease: float | None = None, confined: bool = True
) -> MeshFile:
    """A mesh file, read (with every file it names) through ``paths.read_input``: regular files only,
    bounded, confined when a ``--confine`` is active (the file itself only when ``confined``: a mesh a
    scene file names, not the user's INPUT); trimesh gets the bytes, never a path to open."""
    path = Path(path)
    if normals not in FILE_NORMALS:
        raise ShadeError(f"normals: {checks.not_one_of(normals, FILE_NORMALS)}")
    resolve_input(path, Path.cwd(), check=False)  # a NUL byte or a link loop: say so, not "no such file"
    if path.suffix.lower() not in SUFFIXES:
        if not os.path.lexists(path):
            raise ShadeError(f"{short(path)}: no such file")
        raise ShadeError(f"{path}: unsupported mesh format; supported: {', '.join(sorted(SUFFIXES))}")
    try:
        st = path.stat()
    except OSError:
        st = None
    if st is not None and stat.S_ISREG(st.st_mode):
        key = (str(path.resolve()), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)
        key += (normals, crease, paths.confinement_root(), confined)
        with _cache_lock:
            cached = _cache.get(key)
            if cached is not None and _signature(cached.reads.files) == cached.dependencies:
                _cache.move_to_end(key)
            else:
                cached = None
        if cached is not None:
            paths.replay(cached.reads)  # what it was made from, for a batch job's digest
            return cached
    with paths.recording() as reads:
        data = paths.read_input(path, what="file", confined=confined)
        mesh_file = _load(path, data, normals, crease)
    mesh_file.reads = reads
    mesh_file.dependencies = _signature(reads.files)
    paths.replay(reads)
    if st is not None and stat.S_ISREG(st.st_mode):
        _remember(key, mesh_file)
    return mesh_file


def _check_stl(path: Path, data: bytes) -> None:
    """A binary STL's header states its triangle count, so its size is known: say when it lies (trimesh
    would fall back to parsing it as text and fail on an optional module it lacks)."""
    head, size = data[:1024], len(data)
    if b"\0" not in head:
        try:
            head.decode("ascii")
            return  # text (an ASCII STL, or not an STL): trimesh's text parser reports its own errors
        except UnicodeDecodeError:
            pass
    if size < 84:
        raise ShadeError(f"{short(path)}: not an STL file ({size} bytes; a binary STL header alone is 84)")
    count = int.from_bytes(head[80:84], "little")
    expected = 84 + 50 * count
    if size != expected:
        raise ShadeError(
            f"{short(path)}: binary STL header says {count:,} triangles ({expected:,} bytes) but the file "
            f"has {size:,} bytes (truncated or not an STL)"
        )


def _signature(files) -> tuple:
    """(path, device, inode, size, mtime, ctime) of each file a load looked at: a cached load is used
    only while every one of them is unchanged (ctime cannot be set back by a user)."""
    out = []
    for name in files:
        try:
            st = os.stat(name)
            out.append((name, st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns))
        except OSError:
            out.append((name, None))
    return tuple(out)


def _resolver(folder: Path, file_name: str, notes: list[ShadeError], inside: bool = False):
    """A trimesh resolver that reads what a mesh file names (an OBJ's MTL and images, a glTF's buffers
    and images) through ``paths.read_input``: trimesh never opens a file itself. A name is looked for
    beside the file, then by its last component there (exporters write absolute paths); ``inside``: a
    glTF's URIs must stay inside its folder (``paths.named_file``)."""
    from trimesh.resolvers import Resolver

    class ReadInput(Resolver):
        def __init__(self):
            self.file_name = file_name

        def get(self, name: str) -> bytes:
            try:
                # named_file has joined ``folder`` already: read it as it stands (relative to the working
                # directory when ``folder`` is), not joined to ``folder`` a second time.
                return paths.read_input(paths.named_file(folder, name, inside), what="file")
            except ShadeError as exc:  # trimesh may swallow it: kept, and raised or noted after the load
                notes.append(exc)
                raise OSError(str(exc)) from None

        def write(self, name, data):
            raise OSError("shade never writes beside an input")

        def namespaced(self, namespace: str):
            return _resolver(folder / namespace, file_name, notes, inside)

        def keys(self):
            return iter(())

    return ReadInput()


def _refuse_outside(path: Path, unread: list[ShadeError]) -> None:
    """A file named outside ``--confine`` is an error, even where trimesh would go on without it."""
    for exc in unread:
        if isinstance(exc, paths.OutsideConfinement):
            raise ShadeError(f"{short(path)}: {exc}") from None


def _import_trimesh():
    """trimesh, imported on first use (it costs start-up time a built-in scene does not need) with SIGINT
    and SIGTERM held: its import wraps failed optional imports in an ExceptionWrapper (it catches
    BaseException), so a signal arriving during it was lost, or broke the import and ended the command
    with a TypeError traceback. Held, the signal is raised once the import is done."""
    from renderer.io.writer import holding_signals

    with holding_signals():
        import trimesh
    return trimesh


def _load(path: Path, data: bytes, normals: str, crease: float | None) -> MeshFile:
    import io

    from renderer.io.writer import guarded

    trimesh = _import_trimesh()

    suffix = path.suffix.lower()
    if suffix == ".stl":
        _check_stl(path, data)
    out = MeshFile(path, [])
    unread: list[ShadeError] = []
    ctx = {
        "kind": "gltf" if suffix in (".glb", ".gltf") else suffix[1:],
        "used": [],
        "doc": file_materials.gltf_json(data) if suffix in (".glb", ".gltf") else {},
        "textures": {},
        "data": data,  # a GLB's binary chunk holds what EXT_mesh_gpu_instancing reads
    }
    check_instancing(ctx, path)
    try:
        with guarded():  # trimesh catches BaseException: a signal inside it still ends the command
            loaded = trimesh.load(
                io.BytesIO(data),
                file_type=suffix[1:],
                resolver=_resolver(
                    path.parent.absolute(), path.name, unread, inside=suffix in (".gltf", ".glb")
                ),
                process=False,
            )
    except Exception as exc:  # trimesh raises many types for corrupt files; all mean "can't read"
        _refuse_outside(path, unread)
        ours = [str(e) for e in unread if str(e) == str(exc)]  # a file it names, as read_input said
        raise ShadeError(f"{short(path)}: cannot read mesh ({ours[0] if ours else _cause(exc)})") from None
    _refuse_outside(path, unread)
    ctx["mtl"] = file_materials.parse_mtl_files(path, data, out.notes) if suffix == ".obj" else {}
    _from_loaded(loaded, path, normals, crease, out, ctx)
    if ctx["kind"] == "gltf":  # an OBJ's MTL and textures are read (and noted) by file_materials too
        out.notes += [f"{short(path)}: {line}" for line in dict.fromkeys(map(str, unread))]
    out.front = front_of(path, data)
    return out


def front_of(path: Path, data: bytes | None = None) -> str:
    """The way the model in ``path`` (whose bytes ``data`` are, when already read) faces (FRONT_RULE): a
    ``front`` comment near the top of an OBJ or PLY, else +Z (glTF's rule, and the default otherwise)."""
    prefix = _FRONT_PREFIX.get(Path(path).suffix.lower())
    if prefix is None:
        return "+z"
    if data is None:
        try:
            with open(path, "rb") as f:
                data = f.read(FRONT_SCAN_BYTES)
        except OSError:
            return "+z"
    head = data[:FRONT_SCAN_BYTES]
    for line in head.splitlines():
        words = line[len(prefix) :].split() if line.startswith(prefix) else []
        if len(words) == 2 and words[0].lower() in (b"front", b"front:"):
            value = words[1].decode("ascii", "replace").lower()
            if value in FRONTS or value in ("z", "x"):
                return value if value[0] in "+-" else "+" + value
    return "+z"


def from_trimesh(loaded, path: Path, normals: str = "auto", crease: float | None = None) -> MeshFile:
    """A ``trimesh.Trimesh`` or ``trimesh.Scene`` made in memory as a MeshFile, checked and with normals
    chosen as for a file (``path`` only names it in messages). Its geometry, texture coordinates, vertex
    colours, and its materials and textures as trimesh holds them (``file_materials.trimesh_material``)."""
    if normals not in FILE_NORMALS:
        raise ShadeError(f"normals: {checks.not_one_of(normals, FILE_NORMALS)}")
    path = Path(path)
    out = MeshFile(path, [])
    return _from_loaded(
        loaded, path, normals, crease, out, {"kind": "memory", "mtl": {}, "doc": {}, "textures": {}}
    )


def _from_loaded(
    loaded, path: Path, normals: str, crease: float | None, out: MeshFile, ctx: dict
) -> MeshFile:
    import trimesh

    if isinstance(loaded, trimesh.Scene):
        _from_scene(loaded, path, normals, crease, out, ctx)
    else:
        mesh, offset = _convert(loaded, short(path), normals, crease, out, ctx["kind"])
        material = _material(loaded, short(path), out, ctx) if mesh is not None else None
        matrix = np.eye(4) if offset is None else _translation(offset)
        out.nodes.append(FileNode(path.stem, None, matrix, mesh, material))
    if not any(n.mesh is not None for n in out.nodes):
        raise ShadeError(f"{path}: no triangles found (not a mesh file, a point cloud, or an empty mesh?)")
    return out


def _material(geom, source: str, out: MeshFile, ctx: dict) -> dict | None:
    """The partial material the file gives ``geom``, and whether its texture can be used."""
    if ctx["kind"] == "gltf":
        material = file_materials.gltf_material(ctx["doc"], geom, source, ctx["textures"], out.notes)
    elif ctx["kind"] == "obj":
        name = getattr(getattr(geom.visual, "material", None), "name", None)
        statements = ctx["mtl"].get(name)
        material = (
            file_materials.obj_material(statements, source, ctx["textures"], out.notes) if statements else {}
        )
    elif ctx["kind"] == "memory":
        material = file_materials.trimesh_material(geom, source, ctx["textures"], out.notes)
    else:
        material = {}
    return material or None


def _cause(exc: BaseException) -> str:
    """The first line of the real error: a missing optional module of trimesh's (charset_normalizer, say)
    is only what its fallback tripped on, so the error it was handling is reported instead."""
    while isinstance(exc, ImportError) and exc.__context__ is not None:
        exc = exc.__context__
    if isinstance(exc, UnicodeDecodeError):
        return "not a valid binary file, and not text either"
    text = str(exc).strip()
    return text.splitlines()[0][:160] if text else type(exc).__name__


def _from_scene(scene, path: Path, normals: str, crease, out: MeshFile, ctx: dict | None = None) -> None:
    """glTF nodes (or OBJ objects) become FileNodes; each geometry is converted once and shared."""
    ctx = ctx or {
        "kind": "memory",
        "mtl": {},
        "doc": {},
        "textures": {},
    }  # a graph without a file's materials
    converted: dict[str, Mesh | None] = {}
    materials: dict[str, dict | None] = {}
    index: dict[str, int] = {}
    children: dict = {}
    for parent, child, data in scene.graph.to_edgelist():
        if parent == child == scene.graph.base_frame:
            continue  # trimesh < 4.5 lists the base frame as its own child: its artefact, not a cycle
        children.setdefault(parent, []).append((child, data))
    base = scene.graph.base_frame
    parent_of = {base: None}
    queue = deque((base, child, data) for child, data in children.get(base, []))
    while queue:  # breadth first, so a parent's index is known before its children's
        parent, child, data = queue.popleft()
        if child in parent_of:  # a node reached twice: the hierarchy is not a tree
            ancestor, cycle = parent, False
            while ancestor is not None:
                cycle = cycle or ancestor == child
                ancestor = parent_of.get(ancestor)
            what = "is its own ancestor (a cycle in the node hierarchy)" if cycle else "has two parents"
            raise ShadeError(f"{short(path)}: node {show(str(child))} {what}")
        parent_of[child] = parent
        if len(parent_of) > MAX_FILE_NODES:
            raise ShadeError(f"{short(path)}: more than {MAX_FILE_NODES:,} nodes (shade's limit per file)")
        queue.extend((child, c, d) for c, d in children.get(child, []))
        geometry_name = data.get("geometry")
        mesh, offset = None, None
        if geometry_name is not None:
            if geometry_name not in converted:
                geom = scene.geometry[geometry_name]
                source = f"{short(path)}: mesh {show(geometry_name)}"
                converted[geometry_name] = (
                    _convert(geom, source, normals, crease, out, ctx["kind"])
                    if hasattr(geom, "faces")
                    else (None, None)
                )
                if converted[geometry_name][0] is None:
                    out.notes.append(f"{short(path)}: skipped {show(geometry_name)}, which has no triangles")
                    materials[geometry_name] = None
                else:
                    materials[geometry_name] = _material(geom, source, out, ctx)
            mesh, offset = converted[geometry_name]
        matrix = np.asarray(data.get("matrix", np.eye(4)), dtype=np.float64)
        if matrix.shape != (4, 4) or not np.isfinite(matrix).all():
            raise ShadeError(
                f"{short(path)}: node {show(str(child))}: transform matrix is not finite: "
                f"{show(matrix.tolist())}"
            )
        index[child] = len(out.nodes)
        material = materials.get(geometry_name) if geometry_name is not None else None
        node = FileNode(str(child), index.get(parent), matrix, mesh, material)
        _add_node(out, node, offset, _instancing(data, mesh, ctx, path, str(child), out.notes), ctx, path)


def _add_node(out: MeshFile, node: FileNode, offset, instancing: dict | None, ctx: dict, path: Path) -> None:
    """``node`` with its mesh's recentring ``offset`` in its transform; or, where it has instances
    (EXT_mesh_gpu_instancing), drawing nothing itself, with each instance a child sharing its mesh."""
    if instancing is None:
        if offset is not None:
            node.matrix = node.matrix @ _translation(offset)
        out.nodes.append(node)
        return
    mesh, material = node.mesh, node.material
    node.mesh, node.material = None, None
    out.nodes.append(node)
    where, room = len(out.nodes) - 1, MAX_FILE_NODES - len(out.nodes)
    for i, m in enumerate(instance_matrices(instancing, ctx, path, node.name, room)):
        m = m if offset is None else m @ _translation(offset)
        out.nodes.append(FileNode(f"{node.name}[{i}]", where, m, mesh, material))


def _instancing(data: dict, mesh, ctx: dict, path: Path, node: str, notes: list[str]) -> dict | None:
    """The node's EXT_mesh_gpu_instancing (renderer/io/gltf_instancing.py) when it has one and a mesh to
    instance; a trimesh object in memory carries the extension but not the file's buffers: noted."""
    extensions = (data.get("metadata") or {}).get("gltf_extensions") if isinstance(data, dict) else None
    ext = extensions.get(EXTENSION) if isinstance(extensions, dict) else None
    if ext is None or mesh is None:
        return None
    if ctx["kind"] != "gltf":
        notes.append(f"{short(path)}: node {show(node)}: {EXTENSION} ignored (load the glTF file itself)")
        return None
    return ext


def _translation(offset: np.ndarray) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = offset
    return m


def _recentre(positions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Vertices far from their own origin (further than the mesh is large) lose their shape as float32
    (at 1e7 the spacing is 1): move them to the box centre in float64 and return that offset, which the
    node's transform carries (its translation travels to the GPU as a high + low float32 pair)."""
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    centre = (lo + hi) / 2.0
    if not np.abs(centre).max() > max(float((hi - lo).max()), 0.0):
        return positions, None
    return positions - centre, centre


def _vertex_attributes(geom, source: str, kind: str, out: MeshFile) -> tuple[np.ndarray | None, ...]:
    """(texture coordinates (n, 2) in WebGPU's convention, linear vertex colours (n, 3)), each or None."""
    visual = getattr(geom, "visual", None)
    n = len(geom.vertices)
    uvs = getattr(visual, "uv", None)
    if uvs is not None:
        uvs = np.asarray(uvs, dtype=np.float64)
        if uvs.shape != (n, 2):
            out.notes.append(f"{source}: texture coordinates do not match the vertices; ignored")
            uvs = None
        else:
            bad = np.flatnonzero(~np.isfinite(uvs).all(axis=1))
            if len(bad):
                out.notes.append(
                    f"{source}: texture coordinate {bad[0]} is not finite ({len(bad)} such vertices); "
                    "rendering it untextured"
                )
                uvs = None
            else:
                uvs = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], axis=1)  # v up → t down
    colors = None
    rgba = None
    if getattr(visual, "kind", None) == "vertex":
        rgba = np.asarray(visual.vertex_colors)
    elif "color" in getattr(geom, "vertex_attributes", {}):  # a PLY with colours and texture coordinates
        rgba = np.asarray(geom.vertex_attributes["color"])
    if rgba is not None and rgba.ndim == 2 and rgba.shape[0] == n and rgba.shape[1] >= 3:
        c = rgba[:, :3].astype(np.float64) / 255.0
        # glTF's COLOR_0 is linear; PLY and OBJ colours are display (sRGB) values.
        colors = c if kind == "gltf" else srgb_to_linear(c)
    return uvs, colors


def _convert(geom, source: str, normals: str, crease: float | None, out: MeshFile, kind: str = ""):
    """(Mesh, offset its vertices were moved by, or None), or (None, None) without triangles."""
    vertices, faces = getattr(geom, "vertices", None), getattr(geom, "faces", None)
    if vertices is None or faces is None or len(faces) == 0:
        return None, None
    positions = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    validate(positions, faces, source)
    positions, offset = _recentre(positions)
    return _with_normals(geom, positions, faces, source, normals, crease, out, kind), offset


def _with_normals(
    geom, positions, faces, source: str, normals: str, crease, out: MeshFile, kind: str
) -> Mesh:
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
    uvs, colors = _vertex_attributes(geom, source, kind, out)
    stored = _stored_normals(geom)
    if normals in ("auto", "file") and stored is not None:
        length = np.linalg.norm(stored, axis=1)
        bad = np.flatnonzero(~(np.isfinite(length) & (length > 1e-12)))
        if not len(bad):
            if crease is not None:
                out.notes.append(
                    f"{source}: uses the normals stored in the file, so the crease is not applied "
                    "(normals = 'area' recomputes them with it)"
                )
            return Mesh(positions, stored / length[:, None], faces, uvs=uvs, colors=colors)
        if normals == "file":
            raise ShadeError(f"{source}: stored vertex normal {bad[0]} is zero or not finite")
        out.notes.append(f"{source}: stored vertex normal {bad[0]} is zero or not finite; computed normals")
    elif normals == "file":
        raise ShadeError(f"{source}: the file stores no vertex normals (use normals = 'area', say)")
    method = "area" if normals in ("auto", "file") else normals
    if normals == "auto" and crease is None:
        crease = DEFAULT_CREASE
    p, f, n = normals_module.compute(positions, faces, method, crease)
    if uvs is None and colors is None:
        return Mesh(p, n, f)
    columns = [a for a in (uvs, colors) if a is not None]
    p, f, n, carried = normals_module.carry_attributes(faces, np.concatenate(columns, axis=1), p, f, n)
    split = 2 if uvs is not None else 0
    return Mesh(
        p,
        n,
        f,
        uvs=carried[:, :2] if uvs is not None else None,
        colors=carried[:, split:] if colors is not None else None,
    )


def _stored_normals(geom) -> np.ndarray | None:
    """The vertex normals the file itself stored, or None.

    trimesh has no public "did the file have normals" query: it keeps normals read from a file in its
    private ``_cache`` (trimesh 4 and 5; pyproject pins trimesh below 6), and reading ``.vertex_normals``
    otherwise computes them. Guarded: a trimesh without that cache reports "no stored normals" (normals
    are computed, ``normals = "file"`` says so in one line) instead of failing, and
    ``tests/test_mesh_files.py`` checks that a file's stored normals are still found.
    """
    cache = getattr(geom, "_cache", None)
    try:
        present = cache is not None and "vertex_normals" in cache
    except TypeError:  # a cache that cannot answer membership
        present = False
    return np.asarray(geom.vertex_normals, dtype=np.float64) if present else None


def clear_cache() -> None:
    with _cache_lock:
        _cache.clear()


def describe(mesh_file: MeshFile) -> str:
    nodes = len(mesh_file.nodes)
    return (
        f"{os.path.basename(mesh_file.path)}: {nodes} node{'s' * (nodes != 1)}, "
        f"{len(mesh_file.meshes())} meshes, {mesh_file.triangle_count:,} triangles drawn"
    )
