"""Scene files (TOML) and mesh files turned into a ``Scene``; every key is checked, unknown keys named.

The key names are documented in the README ("Scene file"). Errors name the key path, for example
``scene.toml: nodes[1].material.shinyness: unknown key``.
"""

import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import request
from renderer.io.mesh_files import FILE_NORMALS, SUFFIXES, MeshFile, load_mesh_file
from renderer.io.paths import confined_root, confinement, read_text_input, resolve_input, show
from renderer.io.textures import load_texture
from renderer.scene import bulk, checks, memory, versions
from renderer.scene.camera import PROJECTIONS, Camera
from renderer.scene.framing import frame
from renderer.scene.lights import SPACES, DirectionalLight, PointLight, camera_rig
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import SHAPE_NORMALS, SHAPES, Mesh, build_shape
from renderer.scene.normals import CREASE
from renderer.scene.rasterizer import Rasterizer, ScanlineMode
from renderer.scene.scene import Node, Scene, check_copies
from renderer.scene.textures import WRAP_MODES

# The bounds of renderer.scene.checks, the one place they are written: coordinates within ±1e30,
# colours, intensities and shininess in [0, 1e6], sides up to 16384.
COORD_MAX, COLOR_MAX, MAX_SIZE = checks.COORD_MAX, checks.COLOR_MAX, checks.MAX_SIZE
MAX_SCENE_BYTES = 256 * 2**20  # a scene file of a million nodes is about 100 MiB
# ``copies`` places a node many times without a table each: at most as many nodes as the largest scene
# file could write out (a million), and what they take is estimated before any is made.
MAX_COPIES = 1_000_000
NODE_BYTES = memory.NODE_BYTES  # what one copied node takes (renderer/scene/memory.py)


class _Table:
    """A TOML table read key by key; ``done()`` fails on whatever key was not read."""

    def __init__(self, data, where: str, origin: str):
        if not isinstance(data, dict):
            raise ShadeError(f"{origin}: {where or 'scene'}: expected a table, got {type(data).__name__}")
        self.data, self.where, self.origin, self.seen = data, where, origin, set()

    def _path(self, key: str) -> str:
        key = key if len(key) <= 60 else f"{key[:40]}…({len(key):,} chars)"  # a key is echoed, cut it
        return f"{self.where}.{key}" if self.where else key

    def error(self, key: str, message: str) -> ShadeError:
        return ShadeError(f"{self.origin}: {self._path(key)}: {message}")

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=None):
        self.seen.add(key)
        return self.data.get(key, default)

    def number(
        self, key: str, default: float, positive: bool = False, min_value=None, max_value: float = COORD_MAX
    ) -> float:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise self.error(key, f"expected a finite number, got {show(value)}")
        if abs(value) > max_value:
            raise self.error(key, f"must be at most {max_value:g} in magnitude, got {show(value)}")
        if positive and not value > 0:
            raise self.error(key, f"must be positive, got {show(value)}")
        if min_value is not None and value < min_value:
            raise self.error(key, f"must be at least {min_value}, got {show(value)}")
        return float(value)

    def integer(self, key: str, default: int) -> int:
        value = self.raw(key, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {show(value)}")
        return value

    def vector(self, key: str, default, length: int = 3, color: bool = False) -> tuple[float, ...]:
        """``length`` finite numbers; coordinates within ±1e30, colours within [0, 1e6] (so products
        in the float32 shader cannot overflow to Inf, nor Inf·0 make a NaN)."""
        value = self.raw(key, default)
        ok = isinstance(value, list | tuple) and len(value) == length
        if ok:
            ok = all(
                not isinstance(x, bool) and isinstance(x, int | float) and math.isfinite(x) for x in value
            )
        if not ok:
            raise self.error(key, f"expected {length} finite numbers, got {show(value)}")
        lo, hi = (0.0, COLOR_MAX) if color else (-COORD_MAX, COORD_MAX)
        if not all(lo <= x <= hi for x in value):
            raise self.error(key, f"each value must be in [{lo:g}, {hi:g}], got {show(list(value))}")
        return tuple(float(x) for x in value)

    def string(self, key: str, default: str | None, choices=None) -> str | None:
        value = self.raw(key, default)
        if value is None and default is None:
            return None
        if not isinstance(value, str):
            raise self.error(key, f"expected a string, got {show(value)}")
        if choices is not None and value not in choices:
            raise self.error(key, checks.not_one_of(value, choices, show))
        return value

    def table(self, key: str) -> "_Table":
        return _Table(self.raw(key, {}), self._path(key), self.origin)

    def array_of_tables(self, key: str) -> list["_Table"]:
        value = self.raw(key, [])
        if not isinstance(value, list):
            raise self.error(key, "expected an array of tables ([[...]])")
        return [_Table(item, f"{self._path(key)}[{i}]", self.origin) for i, item in enumerate(value)]

    def done(self) -> None:
        unknown = [k for k in self.data if k not in self.seen]
        if unknown:
            raise self.error(unknown[0], "unknown key")


MODELS = list(request.MODELS)


def _default(cls, name: str):
    """The default a dataclass field declares (the one place each default is written)."""
    f = {f.name: f for f in dataclasses.fields(cls)}[name]
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def parse_size(text: str) -> tuple[int, int]:
    """'WxH' → (W, H), each 1..MAX_SIZE."""
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ShadeError(f"size must look like 512x512, got {show(text)}")
    w, h = (int(p) for p in parts)
    check_size(w, h)
    return w, h


def check_size(w: int, h: int, maximum: int = MAX_SIZE) -> None:
    if not (1 <= w <= maximum and 1 <= h <= maximum):
        raise ShadeError(f"size {w}x{h} is out of range: each side must be 1..{maximum}")


def load_scene_file(path: Path, confine: Path | None = None) -> Scene:
    """A scene file; ``confine``: the folder every mesh it names must resolve inside (--confine)."""
    path = Path(path)
    text = read_text_input(path, what="file", confined=False, limit=MAX_SCENE_BYTES)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ShadeError(f"{path}: TOML syntax error: {str(exc)[:200]}") from None
    except RecursionError:  # tomllib recurses once per nesting level
        raise ShadeError(f"{path}: TOML nested too deeply (hundreds of levels of arrays or tables)") from None
    with bulk.paused_collector():  # its copies may be 100,000 nodes (renderer/scene/bulk.py)
        if confine is None:
            return scene_from_dict(data, origin=str(path), base=path.parent)
        with confinement(confined_root(confine)):  # checked on each open file too, not only on its name
            return scene_from_dict(data, origin=str(path), base=path.parent, confine=confine)


def load_default_scene() -> Scene:
    return load_packaged_scene("default")


def packaged_scenes() -> list[str]:
    """The names of the scenes shipped in renderer/io/scenes (``default``, ``three_colours``, …)."""
    files = resources.files("renderer.io.scenes").iterdir()
    return sorted(f.name[: -len(".toml")] for f in files if f.name.endswith(".toml"))


def load_packaged_scene(name: str) -> Scene:
    """A shipped scene by name (what an INPUT without suffix that is not a file names)."""
    if name not in packaged_scenes():
        raise ShadeError(f"{name}: no such file, nor a built-in scene ({', '.join(packaged_scenes())})")
    text = resources.files("renderer.io.scenes").joinpath(f"{name}.toml").read_text(encoding="utf-8")
    origin = "default scene" if name == "default" else f"built-in scene {name}"
    return scene_from_dict(tomllib.loads(text), origin=origin, base=Path.cwd())


def scene_from_dict(data: dict, origin: str, base: Path, confine: Path | None = None) -> Scene:
    top = _Table(data, "", origin)
    scene = Scene()
    if top.has("size"):
        size = top.raw("size")
        if not (isinstance(size, list) and len(size) == 2 and all(type(v) is int for v in size)):
            raise top.error("size", f"expected [width, height] integers, got {show(size)}")
        try:
            check_size(*size)
        except ShadeError as exc:
            raise top.error("size", str(exc)) from None
        scene.size = (size[0], size[1])
    scene.model = ShadingModel(top.string("model", scene.model.value, MODELS))
    scene.background = top.vector("background", scene.background, color=True)
    rasterizers, modes = list(request.RASTERIZERS), list(request.SCANLINE_MODES)
    scene.rasterizer = Rasterizer(top.string("rasterizer", scene.rasterizer.value, rasterizers))
    scene.scanline_mode = ScanlineMode(top.string("scanline_mode", scene.scanline_mode.value, modes))
    scene.camera = _camera(top.table("camera"), scene.size if top.has("size") else None)
    ambient = top.table("ambient")
    scene.ambient = ambient.vector("color", scene.ambient, color=True)
    ambient.done()
    scene.lights = [_light(t) for t in top.array_of_tables("lights")]
    _nodes(top.array_of_tables("nodes"), scene, base, confine)
    top.done()
    _texture_notes(scene)
    scene.validate()
    return scene


def _texture_notes(scene: Scene) -> None:
    """What loading a ``texture =`` image changed (a side over 8192 reduced to a mip level) joins the
    scene's notes, once per note, as a mesh file's own textures' notes do."""
    for node in scene.walk():
        texture = node.material.texture
        for note in texture.notes if texture is not None else ():
            if note not in scene.notes:
                scene.notes.append(note)


def _camera(t: _Table, size: tuple[int, int] | None) -> Camera:
    """``[camera]``: eye/target/up or a ``camera_from_world`` pose; fov_y, OpenCV intrinsics or an
    orthographic height; near and far. ``size``: the scene's ``size`` key, which intrinsics refer to."""
    d = Camera()  # every default is the dataclass's
    common = {
        "near": t.number("near", d.near, positive=True),
        "far": t.number("far", d.far, positive=True),
        "projection": t.string("projection", d.projection, list(PROJECTIONS)),
        "fov_y": t.number("fov_y", d.fov_y, positive=True),
    }
    if t.has("ortho_height"):
        if common["projection"] != "orthographic":
            raise t.error("ortho_height", 'only with projection = "orthographic"')
        common["ortho_height"] = t.number("ortho_height", d.ortho_height, positive=True)
    intrinsics = [k for k in ("fx", "fy", "cx", "cy") if t.has(k)]
    if intrinsics:
        missing = [k for k in ("fx", "fy", "cx", "cy") if not t.has(k)]
        if missing:
            raise t.error(missing[0], "missing: intrinsics need all four of fx, fy, cx, cy (pixels)")
        if common["projection"] == "orthographic":
            raise t.error("fx", 'intrinsics describe a perspective camera, not projection = "orthographic"')
        if t.has("fov_y"):
            raise t.error("fov_y", "give either fov_y or the intrinsics fx, fy, cx, cy, not both")
        if size is None:
            raise t.error("fx", "intrinsics are in pixels: the scene needs size = [width, height] at the top")
        for k in ("fx", "fy"):
            common[k] = t.number(k, 1.0, positive=True)
        for k in ("cx", "cy"):
            common[k] = t.number(k, 0.0)
        common["intrinsics_size"] = size
    try:  # fail at load, naming the camera, rather than at the first frame
        if t.has("camera_from_world"):
            for key in ("eye", "target", "up"):
                if t.has(key):
                    raise t.error(key, "give either eye/target/up or camera_from_world, not both")
            cam = Camera.from_pose(t.raw("camera_from_world"), **common)
        else:
            cam = Camera(
                eye=t.vector("eye", d.eye),
                target=t.vector("target", d.target),
                up=t.vector("up", d.up),
                **common,
            )
        t.done()
        cam.validate()
    except ShadeError as exc:
        message = str(exc)
        raise ShadeError(message if message.startswith(t.origin) else f"{t.origin}: {message}") from None
    return cam


def _light(t: _Table):
    kind = t.string("type", "point", ["point", "directional"])
    cls = PointLight if kind == "point" else DirectionalLight
    color = t.vector("color", _default(cls, "color"), color=True)
    # "world" by default, so a scene file written before camera-space lights renders as it did.
    extra = {"space": t.string("space", "world", list(SPACES))}
    if t.has("intensity"):
        extra["intensity"] = t.number("intensity", 1.0, min_value=0.0, max_value=COLOR_MAX)
        if max(color) * extra["intensity"] > COLOR_MAX:
            raise t.error("intensity", f"color × intensity must stay within {COLOR_MAX:g}")
    if kind == "point":
        attenuation = t.vector("attenuation", _default(PointLight, "attenuation"))
        if min(attenuation) < 0 or sum(attenuation) <= 0:
            raise t.error(
                "attenuation", f"c0, c1, c2 must be ≥ 0 and not all 0, got {show(list(attenuation))}"
            )
        light = PointLight(t.vector("position", None), color, attenuation, **extra)
    else:
        direction = t.vector("direction", None)
        if not np.linalg.norm(direction) > 0:
            raise t.error("direction", "must not be the zero vector")
        light = DirectionalLight(direction, color, **extra)
    t.done()
    return light


_MATERIAL_KEYS = {"emissive": "emissive", "ambient": "ambient", "diffuse": "diffuse", "specular": "specular"}


def _material(t: _Table, base: Path) -> tuple[Material, dict]:
    """The node's material and the fields set explicitly (which override what a mesh file says)."""
    explicit = {key for key in (*_MATERIAL_KEYS, "shininess", "texture", "texture_wrap") if t.has(key)}
    d = Material()
    m = Material(
        emissive=t.vector("emissive", d.emissive, color=True),
        ambient=t.vector("ambient", d.ambient, color=True),
        diffuse=t.vector("diffuse", d.diffuse, color=True),
        specular=t.vector("specular", d.specular, color=True),
        shininess=t.number("shininess", d.shininess, min_value=0.0, max_value=COLOR_MAX),
    )
    wrap = t.string("texture_wrap", "repeat", list(WRAP_MODES))
    texture = t.string("texture", None)
    if texture is None and t.has("texture_wrap"):
        raise t.error("texture_wrap", "only with texture = 'image.png'")
    if texture is not None:
        try:
            m.texture = load_texture(Path(base) / texture, (wrap, wrap))  # read_input resolves it
        except ShadeError as exc:
            raise t.error("texture", str(exc)) from None
    t.done()
    overrides = {key: getattr(m, key) for key in explicit if key != "texture_wrap"}
    return m, overrides


def _mesh(t: _Table, base: Path, confine: Path | None = None):
    """A built-in shape's Mesh, a file's MeshFile, or None; file options are node keys."""
    value = t.raw("mesh")
    if isinstance(value, str):
        normals = t.string("normals", "auto", list(FILE_NORMALS))
        crease = t.number("crease", CREASE.high, positive=True) if t.has("crease") else None
        if crease is not None and crease not in CREASE:
            raise t.error("crease", f"must be in {CREASE}, got {crease:g}")
        try:
            return load_mesh_file(resolve_input(value, base, confine), normals, crease)
        except ShadeError as exc:
            raise t.error("mesh", str(exc)) from None
    for key in ("normals", "crease"):
        if t.has(key):
            raise t.error(key, "only for mesh files; for a built-in shape set it inside mesh = { ... }")
    if value is None:
        return None
    m = _Table(value, t._path("mesh"), t.origin)
    shape = m.string("shape", None, list(SHAPES))
    if shape is None:
        raise m.error(
            "shape", f"missing; one of {', '.join(SHAPES)} (or mesh = 'file' with {sorted(SUFFIXES)})"
        )
    normals = m.string("normals", "analytic", list(SHAPE_NORMALS))
    crease = m.number("crease", CREASE.high, positive=True) if m.has("crease") else None
    params = {}
    for key, kind in SHAPES[shape][1].items():
        if m.has(key):
            params[key] = m.integer(key, 0) if kind is int else m.number(key, 1.0, positive=True)
    m.done()
    try:
        return build_shape(shape, params, normals, crease)
    except ShadeError as exc:
        raise t.error("mesh", str(exc)) from None


def _copies(t: _Table, translate: tuple[float, ...], placed: int) -> list[tuple[float, ...]] | None:
    """``copies = { grid = [nx, ny, nz], spacing = [dx, dy, dz] }`` or ``copies = { translations =
    [[x, y, z], ...] }``: each copy's translate (the node's own plus the offset; a grid runs x fastest),
    or None without the key. ``placed``: copies already made in this scene. Counts and memory are
    checked before any copy is made."""
    if not t.has("copies"):
        return None
    c = t.table("copies")
    if c.has("grid") == c.has("translations"):
        raise c.error(
            "grid", "give either grid = [nx, ny, nz] with spacing, or translations = [[x, y, z], ...]"
        )
    if c.has("grid"):
        grid = c.raw("grid")
        if not (isinstance(grid, list) and len(grid) == 3 and all(type(n) is int for n in grid)):
            raise c.error("grid", f"expected [nx, ny, nz] integers, got {show(grid)}")
        if min(grid) < 1:
            raise c.error("grid", f"each count must be at least 1, got {show(grid)}")
        if not c.has("spacing"):
            raise c.error("spacing", "missing: a grid needs spacing = [dx, dy, dz]")
        spacing = c.vector("spacing", None)
        count = grid[0] * grid[1] * grid[2]
    else:
        offsets = c.raw("translations")
        if not isinstance(offsets, list) or not offsets:
            raise c.error("translations", f"expected a non-empty list of [x, y, z], got {show(offsets)}")
        count = len(offsets)
    c.done()
    _check_copy_count(c, "grid" if c.has("grid") else "translations", count, placed)
    if c.has("grid"):
        nx, ny, nz = grid
        offsets = [
            [ix * spacing[0], iy * spacing[1], iz * spacing[2]]
            for iz in range(nz)
            for iy in range(ny)
            for ix in range(nx)
        ]
    return [_copy_translate(c, translate, offset, i) for i, offset in enumerate(offsets)]


def _check_copy_count(c: _Table, key: str, count: int, placed: int) -> None:
    if placed + count > MAX_COPIES:
        raise c.error(key, f"{count:,} copies: a scene holds at most {MAX_COPIES:,} copied nodes")
    memory.check_fits(f"{c.origin}: {c.where}: {count:,} copies", {"nodes": count * NODE_BYTES}, "use fewer")


def _copy_translate(c: _Table, translate, offset, i: int) -> tuple[float, ...]:
    key = f"translations[{i}]"
    offset = _Table({key: offset}, c.where, c.origin).vector(key, None) if c.has("translations") else offset
    moved = tuple(a + b for a, b in zip(translate, offset, strict=True))
    if not all(abs(x) <= COORD_MAX for x in moved):
        raise c.error(
            "translations" if c.has("translations") else "grid", f"copy {i} lies beyond ±{COORD_MAX:g}"
        )
    return moved


def _copy_nodes(node: Node, placements: list | None) -> list[Node]:
    """``node`` itself, or its copies ``name[i]`` at ``placements``: ordinary nodes sharing the mesh,
    each with a material of its own (so changing one copy's colour changes only that copy)."""
    if placements is None:
        return [node]
    made = [
        node.duplicate(f"{node.name}[{i}]", moved, versions.clone(node.material))
        for i, moved in enumerate(placements)
    ]
    if node.mesh is not None:  # a mesh file's copies are changed by attaching it: checked by validate
        check_copies(made)
    return made


def _attach(scene: Scene, node: Node, mesh, overrides: dict, t: _Table, notes: bool) -> None:
    """A mesh file hung under ``node``; its notes joined once, not once per copy."""
    before = len(scene.notes)
    try:
        scene.attach_file(node, mesh, overrides)
    except ShadeError as exc:
        raise t.error("material.texture", str(exc)) from None
    if not notes:
        del scene.notes[before:]


def _nodes(tables: list[_Table], scene: Scene, base: Path, confine: Path | None = None) -> None:
    nodes, parents, copied, placed = {}, {}, set(), 0
    for t in tables:
        name = t.string("name", f"node{len(nodes)}")
        if name in nodes or name in copied:
            raise t.error("name", f"duplicate node name {show(name)}")
        translate = t.vector("translate", _default(Node, "translate"))
        placements = _copies(t, translate, placed)
        model = t.string("model", None, MODELS)
        interpolation = t.string("interpolation", None, list(request.INTERPOLATIONS))
        mesh = _mesh(t, base, confine)
        material, overrides = _material(t.table("material"), base)
        if material.texture is not None and isinstance(mesh, Mesh) and mesh.uvs is None:
            raise t.error(
                "material.texture",
                f"shape {mesh.shape[0] if mesh.shape else 'mesh'} has no texture coordinates "
                "(the plane and mesh files with UVs have)",
            )
        node = Node(
            name=name,
            mesh=mesh if not isinstance(mesh, MeshFile) else None,
            translate=translate,
            rotate=t.vector("rotate", _default(Node, "rotate")),
            scale=t.vector("scale", _default(Node, "scale")),
            material=material,
            model=ShadingModel(model) if model else None,
            interpolation=Interpolation(interpolation) if interpolation else None,
        )
        parent = t.string("parent", None)
        t.done()
        made = _copy_nodes(node, placements)
        for i, one in enumerate(made):
            if isinstance(mesh, MeshFile):
                _attach(scene, one, mesh, overrides, t, notes=i == 0)
            if one.name != name and one.name in nodes:
                raise t.error("name", f"duplicate node name {show(one.name)} (a copy of {show(name)})")
            nodes[one.name], parents[one.name] = one, (parent, t)
        if placements is not None:
            copied.add(name)
            placed += len(made)
    roots = []
    for name, (parent, t) in parents.items():
        if parent is None:
            roots.append(nodes[name])
        elif parent in copied and parent not in nodes:
            raise t.error("parent", f"node {show(parent)} has copies; a copied node cannot be a parent")
        elif parent not in nodes:
            raise t.error("parent", f"no node named {show(parent)}")
        else:
            nodes[parent].add(nodes[name])
    scene.roots.extend(roots)  # one change of the scene's structure, not one per node
    if parents:
        _check_no_cycle(parents, tables[0].origin)


def _check_no_cycle(parents: dict, origin: str) -> None:
    """Refuse a parent cycle. A cycle has no root, so walking up from one of its nodes never ends. Each
    node is walked at most once (the walk stops at a node already known to reach a root): linear in the
    number of nodes. ``parents``: node name → (its parent's name or None, its table)."""
    reaches_root: set[str] = set()
    for name, (parent, _) in parents.items():
        if parent is None:  # a root (every copy of a node without a parent): nothing to walk
            reaches_root.add(name)
            continue
        path, on_path, cur = [], set(), name
        while cur is not None and cur not in reaches_root:
            if cur in on_path:
                raise ShadeError(f"{origin}: nodes: parent cycle through {show(cur)}")
            path.append(cur)
            on_path.add(cur)
            cur = parents[cur][0]
        reaches_root.update(path)


def scene_for_mesh(
    path: Path, normals: str = "auto", crease: float | None = None, confined: bool = False
) -> Scene:
    """A mesh file (with its node hierarchy) framed by a default camera, a key light and an ambient term.
    ``confined``: the file itself obeys an active ``--confine`` (not for the user's own INPUT; the files
    it names always do)."""
    return scene_for_mesh_file(load_mesh_file(Path(path), normals, crease, confined=confined))


def scene_for_mesh_file(mesh_file: MeshFile, front: str | None = None) -> Scene:
    """A loaded mesh file (or trimesh object) in a scene: grey material, framed from its front (the
    file's, or ``front``), lit by the camera rig (a key and a fill light that move with the camera)."""
    scene = Scene(front=front or mesh_file.front)
    root = scene.add(
        Node(name=mesh_file.path.stem, material=Material(diffuse=(0.6, 0.6, 0.6), specular=(0.3,) * 3))
    )
    scene.attach_file(root, mesh_file)
    frame(scene)
    scene.lights = camera_rig()
    scene.validate()
    return scene
