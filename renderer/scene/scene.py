"""The scene graph: nodes with local transforms and children, plus camera, lights and ambient (no GPU)."""

import itertools
from dataclasses import dataclass, field, replace

import numpy as np

from renderer.errors import ShadeError
from renderer.scene import checks, transforms, validation, versions
from renderer.scene.camera import Camera
from renderer.scene.lights import MAX_LIGHTS, Light
from renderer.scene.materials import Interpolation, Material, ShadingModel, as_enum
from renderer.scene.meshes import Mesh
from renderer.scene.rasterizer import Rasterizer, ScanlineMode
from renderer.scene.textures import Texture

_TRANSFORM_FIELDS = frozenset({"translate", "rotate", "scale", "matrix", "parent"})

# Scene fields that are lists of scene objects (edits of them are changes: versions.TrackedList), and
# fields no frame or check depends on (a counter drawables() keeps, the notes shown to the user).
_LIST_FIELDS = frozenset({"roots", "lights"})
_UNTRACKED_FIELDS = frozenset({"world_matrix_updates", "notes"})

_TOKENS = itertools.count()
# What a node keeps about itself that a copy must not inherit: its world matrix (drawables) and the stamps
# of the checks it passed (validate).
_NODE_CACHES = ("_world", "_valid", "_world_valid")
_IDENTITY = np.eye(4)


@dataclass(eq=False)
class Node:
    name: str
    mesh: Mesh | None = None  # a node may only group children
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)  # XYZ Euler degrees
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    material: Material = field(default_factory=Material)
    model: ShadingModel | None = None  # None: the scene's default model
    interpolation: Interpolation | None = None  # Gouraud's; None: perspective-correct
    parent: "Node | None" = None
    children: list["Node"] = field(default_factory=list)
    # A local transform given as a matrix (a glTF node's); replaces translate/rotate/scale when set.
    matrix: np.ndarray | None = None

    def __post_init__(self) -> None:
        versions.born(self)

    def __setattr__(self, name, value):
        # A changed local transform (or parent) invalidates this node's cached world matrix and, through
        # the version chain, its subtree's; nothing else is recomputed (Scene.drawables). Any change is
        # also a tick of the scene's clock (renderer/scene/versions.py): what renderers and validation
        # look at to redo only what changed.
        d = self.__dict__  # a Node has no descriptors: its fields live in its __dict__
        if name in _TRANSFORM_FIELDS:
            d["_version"] = d.get("_version", 0) + 1
        if name == "children":
            value = versions.tracked(value, self)
        elif isinstance(value, np.ndarray):
            value = versions.read_only(value)
        d[name] = value
        if "_rev" in d:  # constructed: a change. A parent or children changing reorders what is drawn.
            versions.touch(self, "structure" if name in ("parent", "children") else "node")

    def add(self, child: "Node") -> "Node":
        child.parent = self
        self.children.append(child)
        return child

    def duplicate(self, name: str, translate: tuple[float, float, float], material: Material) -> "Node":
        """This node at ``translate`` as ``name``, with ``material`` and no children or parent: what
        ``dataclasses.replace`` gives, made without a ``__setattr__`` per field (the values are this node's,
        already frozen; ``translate`` a tuple of floats). A fresh rev; no cached world matrix or checks."""
        twin = object.__new__(Node)
        d = twin.__dict__
        d.update(self.__dict__)
        for cached in _NODE_CACHES:
            d.pop(cached, None)
        d["name"], d["translate"], d["material"], d["parent"] = name, translate, material, None
        d["children"] = versions.TrackedList((), twin)
        versions.born(twin)
        return twin

    def parent_from_model(self) -> np.ndarray:
        if self.matrix is not None:
            return self.matrix
        return transforms.trs(self.translate, self.rotate, self.scale)


def _normalise(obj, name: str, kind, what: str) -> None:
    """A field given as a string set to its enum member (only when it changes: setting it is a change)."""
    value = getattr(obj, name)
    member = as_enum(kind, value, what)
    if member is not value:
        setattr(obj, name, member)


def _node_stamp(node: Node) -> tuple | None:
    """What one node's checks depend on, as revs (versions.py): the node's, its material's and texture's
    and its mesh's; None (check it) when one of them is not a shade object, which the checks refuse."""
    mesh, material = node.mesh, node.material
    if not (isinstance(material, Material) and (mesh is None or isinstance(mesh, Mesh))):
        return None
    texture = material.texture
    if texture is not None and not isinstance(texture, Texture):
        return None
    rev = getattr  # the objects are shade's own: each carries _rev from its construction
    return (
        node._rev,
        rev(material, "_rev"),
        None if texture is None else rev(texture, "_rev"),
        None if mesh is None else (rev(mesh, "_rev"), mesh.content),
    )


def _check_node(node: Node) -> None:
    """One node's fields (its children are checked as nodes of their own)."""
    if not isinstance(node.name, str):
        raise ShadeError(f"node.name: expected a string, got {checks.short(node.name)}")
    what = f"node {node.name[:80]!r}"
    if node.mesh is not None:
        validation.check_mesh(node.mesh, f"{what}: mesh")
    checks.vector(node.translate, f"{what}: translate")
    checks.vector(node.rotate, f"{what}: rotate")
    checks.vector(node.scale, f"{what}: scale")
    if node.matrix is not None:
        m = np.asarray(node.matrix) if isinstance(node.matrix, np.ndarray | list | tuple) else None
        if m is None or m.shape != (4, 4) or m.dtype.kind not in "iuf" or not np.isfinite(m).all():
            raise ShadeError(f"{what}: matrix: expected a finite 4x4 array, got {checks.short(node.matrix)}")
        if np.abs(m).max() > checks.COORD_MAX:
            raise ShadeError(f"{what}: matrix: values must be within ±1e30")
    validation.check_material(node.material, f"{what}: material")
    _normalise(node, "model", ShadingModel, f"{what}: model")
    _normalise(node, "interpolation", Interpolation, f"{what}: interpolation")
    if node.parent is not None and not isinstance(node.parent, Node):
        raise ShadeError(f"{what}: parent: expected a shade.Node or None, got {type(node.parent).__name__}")


def check_copies(copies: list["Node"]) -> None:
    """``copies`` of one node made by ``Node.duplicate`` (differing only in name and translate, each a
    tuple of finite floats within ±1e30, as the caller made sure): the first checked as ``validate``
    checks a node, the rest recorded as passing the same checks (the stamp validate compares), so a
    scene of 100,000 copies is not checked field by field 100,000 times. Their world matrices are
    checked by ``validate`` as any node's."""
    if not copies:
        return
    _check_node(copies[0])
    for node in copies:
        node.__dict__["_valid"] = _node_stamp(node)


# How a Scene shows itself in Jupyter (``Scene._repr_png_``): the public API registers the function that
# renders it (renderer/api.py, loaded by every ``import renderer``); the scene layer never imports the GPU.
DISPLAY_PNG: list = []


def belongs(node, roots: frozenset[int], depth: int = 10_000) -> bool:
    """Whether ``node`` hangs under one of ``roots`` (their id()s), following its parents (a cycle or a
    deeper tree counts as belonging: the caller then does the work for the whole scene, never wrong)."""
    for _ in range(depth):
        parent = getattr(node, "parent", None)
        if parent is None:
            return id(node) in roots
        node = parent
    return True


# A world position travels to the GPU as a float32 high + low pair, good to about 2^-48 of its magnitude;
# a mesh must be at least 1e4 times that large (a tenth of a pixel at 16384 pixels across) to keep its
# shape. Beyond that an image would be silently wrong, so it is refused.
PAIR_RESOLUTION = 2.0**-48
PRECISION_MARGIN = 1e4


def check_precision(name: str, mesh: Mesh, world_from_model: np.ndarray) -> None:
    centre, radius = mesh.bounding_sphere
    where = transforms.transform_points(world_from_model, centre[None])[0]
    distance = float(np.abs(where).max())
    size = 2.0 * radius * float(np.linalg.norm(world_from_model[:3, :3], ord=2))
    if size < distance * PAIR_RESOLUTION * PRECISION_MARGIN:
        raise ShadeError(
            f"node {name[:80]!r}: {size:.3g} across at {distance:.3g} from the origin is beyond the GPU's "
            f"position precision (about {distance * PAIR_RESOLUTION:.2g} there); move it nearer the origin "
            "or scale it up"
        )


def _check_world(node: Node, world: np.ndarray) -> None:
    """One drawable's world matrix: invertible (its normals defined) and within the GPU's precision."""
    try:
        transforms.normal_from_model(world)
    except ShadeError as exc:
        raise ShadeError(f"node {node.name[:80]!r}: {exc}") from None
    check_precision(node.name, node.mesh, world)


def _check_worlds(due: list[tuple[Node, np.ndarray, object]]) -> None:
    """``_check_world`` for many drawables at once: the same tests on stacked matrices (LAPACK per
    matrix, as one at a time), and each drawable that fails or comes within a hair of a bound checked
    on its own, in order, so the error is the one a node-by-node check gives."""
    if len(due) < 8:
        for node, world, _ in due:
            _check_world(node, world)
        return
    worlds = np.stack([world for _, world, _ in due])
    linear = worlds[:, :3, :3]
    det = np.abs(np.linalg.det(linear))
    spheres = [node.mesh.bounding_sphere for node, _, _ in due]
    centres = np.stack([c for c, _ in spheres])
    radii = np.array([r for _, r in spheres])
    where = np.einsum("nij,nj->ni", linear, centres) + worlds[:, :3, 3]
    distance = np.abs(where).max(axis=1)
    size = 2.0 * radii * np.linalg.norm(linear, ord=2, axis=(1, 2))
    hair = 1.0 + 1e-6
    suspect = ~(np.isfinite(det) & (det >= 1e-300 * hair))
    suspect |= ~(size >= distance * PAIR_RESOLUTION * PRECISION_MARGIN * hair)
    for i in np.flatnonzero(suspect):
        node, world, _ = due[i]
        _check_world(node, world)


@dataclass(eq=False)
class Scene:
    camera: Camera = field(default_factory=Camera)
    lights: list[Light] = field(default_factory=list)
    ambient: tuple[float, float, float] = (0.1, 0.1, 0.1)  # Ia
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)
    model: ShadingModel = ShadingModel.PHONG
    size: tuple[int, int] = (512, 512)
    roots: list[Node] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # what loading changed or skipped, for the user
    # Set by scene.framing.frame: (the view it used, None for the default direction; the camera it made), so
    # a render at another aspect can frame it again, not crop it, while that camera is still the scene's.
    framing: tuple | None = None
    # Which way the model faces ("+z", "-z", "+x", "-x"): frame()'s default view looks at that side.
    front: str = "+z"
    # Which rasterizer draws it (renderer/scene/rasterizer.py): the GPU's, or the course's scanline walk.
    rasterizer: Rasterizer = Rasterizer.HARDWARE
    scanline_mode: ScanlineMode = ScanlineMode.INCREMENTAL
    # How many world matrices drawables() has (re)computed; each frame's FrameStats reports its share.
    world_matrix_updates: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        versions.born(self)

    def __setattr__(self, name, value):
        if name in _LIST_FIELDS:
            value = versions.tracked(value, self)
        object.__setattr__(self, name, versions.frozen(value))
        if name not in _UNTRACKED_FIELDS:  # what a frame depends on: a tick of the clock (versions.py)
            versions.touch(self, "structure" if name in _LIST_FIELDS else "frame")

    def add(self, node: Node) -> Node:
        self.roots.append(node)
        return node

    def _repr_png_(self) -> bytes | None:
        """The scene rendered, as a PNG, for Jupyter (None: no renderer registered, show the text)."""
        return DISPLAY_PNG[-1](self) if DISPLAY_PNG else None

    def walk(self):
        """All nodes, parents before children."""
        stack = list(reversed(self.roots))
        while stack:
            node = stack.pop()
            yield node
            stack.extend(reversed(node.children))

    def drawables(self) -> list[tuple[Node, np.ndarray]]:
        """(node, world_from_model) for every node with a mesh. World matrices are cached per node and
        recomputed only where the node or one of its ancestors changed: the cache key is the parent's
        token (a number that changes whenever the parent's world matrix is recomputed) and the node's
        own version, so the check is O(1) per node however deep the tree."""
        self._root_worlds()
        out, stack = [], [(root, _IDENTITY, -1) for root in reversed(self.roots)]
        while stack:
            node, world_from_parent, parent_token = stack.pop()
            key = (parent_token, node._version)
            cached = node.__dict__.get("_world")
            if cached is not None and cached[0] == key:
                world, token = cached[1], cached[2]
            else:
                world = world_from_parent @ node.parent_from_model()
                token = next(_TOKENS)
                object.__setattr__(node, "_world", (key, world, token))
                self.world_matrix_updates += 1
            if node.mesh is not None:
                out.append((node, world))
            stack.extend((child, world, token) for child in reversed(node.children))
        return out

    def _root_worlds(self) -> None:
        """The world matrices ``drawables`` would compute for roots whose cache is stale, made together
        where there are many (a first look at 100,000 copies): the local matrices of roots that only
        translate filled in at once, the others' from ``parent_from_model``, and every product with the
        identity in one stacked matmul (the same bits as one at a time: an exact product; tested)."""
        due = []
        for root in self.roots:
            if not isinstance(root, Node):  # validate refuses it; drawables meets it as before
                return
            cached = root.__dict__.get("_world")
            if cached is None or cached[0] != (-1, root._version):
                due.append(root)
        if len(due) < 64:
            return
        try:
            local = np.tile(_IDENTITY, (len(due), 1, 1))
            plain = [
                r.matrix is None and r.rotate == (0.0, 0.0, 0.0) and r.scale == (1.0, 1.0, 1.0) for r in due
            ]
            rows = [i for i, p in enumerate(plain) if p]
            local[rows, :3, 3] = np.array([due[i].translate for i in rows], dtype=np.float64).reshape(-1, 3)
            for i in (i for i, p in enumerate(plain) if not p):
                local[i] = due[i].parent_from_model()
            worlds = np.matmul(_IDENTITY, local)
        except (TypeError, ValueError):  # a malformed field (an unvalidated scene): drawables reports it
            return
        for root, world in zip(due, worlds, strict=True):
            object.__setattr__(root, "_world", ((-1, root._version), world, next(_TOKENS)))
        self.world_matrix_updates += len(due)

    def world_of(self, node: Node) -> np.ndarray | None:
        """``node``'s world matrix as ``drawables()`` gives it, recomputed only if the node changed, when
        its parent's is current (no ancestor changed since the last ``drawables()``); None when that is
        not known (the parent never walked, or the tree and the parent links disagree): walk it all."""
        parent = node.parent
        if parent is None:
            world_from_parent, token = _IDENTITY, -1
        else:
            cached = parent.__dict__.get("_world")
            if cached is None or not any(child is node for child in parent.children):
                return None
            world_from_parent, token = cached[1], cached[2]
        key = (token, node._version)
        cached = node.__dict__.get("_world")
        if cached is not None and cached[0] == key:
            return cached[1]
        world = world_from_parent @ node.parent_from_model()
        object.__setattr__(node, "_world", (key, world, next(_TOKENS)))
        self.world_matrix_updates += 1
        return world

    def copy(self) -> "Scene":
        """A copy with its own node tree (nodes copied, meshes and materials shared), made without
        recursion so any depth of hierarchy copies."""
        import copy

        twin = copy.copy(self)
        twin.camera = copy.deepcopy(self.camera)
        twin.lights = copy.deepcopy(self.lights)
        twin.notes = list(self.notes)
        roots: list[Node] = []
        stack = [(root, None) for root in reversed(self.roots)]
        while stack:
            node, parent = stack.pop()
            clone = node.duplicate(node.name, node.translate, node.material)
            if parent is None:
                roots.append(clone)
            else:  # new objects: linked directly (nothing can have seen them to be told of a change)
                clone.__dict__["parent"] = parent
                list.append(parent.children, clone)
            stack.extend((child, clone) for child in reversed(node.children))
        twin.roots = roots
        return twin

    def attach_file(self, node: Node, mesh_file, overrides: dict | None = None) -> None:
        """Hang a loaded file's node tree under ``node`` (a single untransformed mesh goes on it directly).

        Each mesh's material is ``node.material`` with what the file says on top (its MTL or glTF
        material), and ``overrides`` (the keys a scene file sets explicitly) on top of that."""
        self.notes += mesh_file.notes
        overrides = overrides or {}

        def material_for(fn) -> Material:
            if not fn.material and not overrides:
                return node.material
            material = replace(node.material, **{**(fn.material or {}), **overrides})
            if material.texture is not None and fn.mesh is not None and fn.mesh.uvs is None:
                if "texture" in overrides:
                    raise ShadeError(f"mesh {fn.name!r} has no texture coordinates to map the texture with")
                self.notes.append(
                    f"{mesh_file.path}: mesh {fn.name!r} has a texture but no texture coordinates"
                )
                material = replace(material, texture=None)
            return material

        file_nodes = mesh_file.nodes
        if len(file_nodes) == 1 and np.array_equal(file_nodes[0].matrix, np.eye(4)):
            node.mesh = file_nodes[0].mesh
            node.material = material_for(file_nodes[0])
            return
        made: list[Node] = []
        for fn in file_nodes:
            child = Node(f"{node.name}/{fn.name}", fn.mesh, material=material_for(fn), model=node.model,
                         interpolation=node.interpolation, matrix=fn.matrix)  # fmt: skip
            (node if fn.parent is None else made[fn.parent]).add(child)
            made.append(child)

    def validate(self) -> None:
        """Fail now, in one line naming the field, for anything the GPU would get wrong or a later step
        would trip over (every field of every part: renderer/scene/checks.py and validation.py); models
        given as strings are normalised ("FLAT" → flat). ``shade.render`` calls it before any GPU work.

        Checked once until changed: a scene validated when nothing has changed since (the clock of
        renderer/scene/versions.py has not moved) is not walked again, and each node, material and mesh
        is checked again only when it, or (for the world matrix) an ancestor, changed."""
        valid = self.__dict__.get("_valid")
        if valid == versions.now():
            return
        if valid is not None and self._validate_changes(valid):
            self.__dict__["_valid"] = versions.now()
            return
        self._check_fields()
        parts: dict[int, Node] = {}  # id(mesh, material, texture) → the first node using it
        for node in self._checked_nodes():
            stamp = _node_stamp(node)
            if stamp is None or node.__dict__.get("_valid") != stamp:
                _check_node(node)
                node.__dict__["_valid"] = _node_stamp(node)
            for part in (node.mesh, node.material, node.material.texture):
                if part is not None:
                    parts.setdefault(id(part), node)
        # The world matrix's token (drawables' cache) and the mesh's arrays: what the world checks read.
        due = []
        for node, world in self.drawables():
            stamp = (node.__dict__["_world"][2], node.mesh.content)
            if node.__dict__.get("_world_valid") != stamp:
                due.append((node, world, stamp))
        _check_worlds(due)
        for node, _, stamp in due:
            node.__dict__["_world_valid"] = stamp
        # Whose roots these are: a copy (copy.copy shares this dict's values) must not use them.
        self.__dict__["_parts"] = (id(self), frozenset(map(id, self.roots)), parts)
        self.__dict__["_valid"] = versions.now()

    def _validate_changes(self, since: int) -> bool:
        """``validate`` of only what changed since the clock read ``since``, when the change log names
        only some nodes, materials and textures of this scene (and fields of the scene, its camera or
        lights, which are few): True when they pass. False to walk everything: any other change, or a
        check failing (the walk then raises the error node-by-node order gives)."""
        changes, parts = versions.changes_since(since), self.__dict__.get("_parts")
        if changes is None or parts is None or parts[0] != id(self):
            return False
        _, roots, users = parts
        nodes: dict[int, Node] = {}
        fields = False
        for obj, kind in changes:
            if obj is None:  # gone: if it was part of this scene, removing it changed the structure
                continue
            if kind == "structure":
                return False
            if kind == "frame":
                fields = True
            elif kind == "node" and belongs(obj, roots):
                if obj.children:  # a subtree's world matrices: walk it all
                    return False
                nodes[id(obj)] = obj
            elif kind in ("material", "texture") and id(obj) in users:
                node = users[id(obj)]
                material = node.material
                if material is not obj and getattr(material, "texture", None) is not obj:
                    return False
                nodes[id(node)] = node  # its checks read the material's (and texture's) values
            elif kind == "mesh" and id(obj) in users:  # every node using it: walk it all
                return False
        try:
            if fields:
                self._check_fields()
            for node in nodes.values():
                _check_node(node)
                node.__dict__["_valid"] = _node_stamp(node)
                for part in (node.mesh, node.material, node.material.texture):  # what it uses now
                    if part is not None:
                        users.setdefault(id(part), node)
                world = self.world_of(node) if node.mesh is not None else None
                if node.mesh is not None and world is None:
                    return False
                if world is not None:
                    _check_world(node, world)
                    node.__dict__["_world_valid"] = (node.__dict__["_world"][2], node.mesh.content)
        except ShadeError:
            return False
        return True

    def _check_fields(self) -> None:
        """The scene's own fields, its camera and lights (validate's part that is not per node)."""
        checks.instance(self.camera, "scene.camera", Camera, "a shade.Camera")
        self.camera.validate()
        if not isinstance(self.lights, list | tuple):
            raise ShadeError(f"scene.lights: expected a list of lights, got {type(self.lights).__name__}")
        if len(self.lights) > MAX_LIGHTS:
            raise ShadeError(f"scene has {len(self.lights)} lights; at most {MAX_LIGHTS} are supported")
        for i, light in enumerate(self.lights):
            validation.check_light(light, f"lights[{i}]")
        checks.color(self.ambient, "scene.ambient")
        checks.color(self.background, "scene.background")
        checks.size(self.size, "scene.size")
        if self.model is None:
            raise ShadeError(f"scene.model: {checks.not_one_of(None, (m.value for m in ShadingModel))}")
        _normalise(self, "model", ShadingModel, "scene.model")
        _normalise(self, "rasterizer", Rasterizer, "rasterizer")
        _normalise(self, "scanline_mode", ScanlineMode, "scanline_mode")
        if not isinstance(self.roots, list):
            raise ShadeError(f"scene.roots: expected a list of nodes, got {type(self.roots).__name__}")

    def mark_valid(self) -> None:
        """Record this scene as ``validate`` would after passing, without checking: for a faithful copy
        of a scene that has just passed (renderer/api.py's owned copy of a cached load), whose nodes are
        new objects with equal values."""
        for node in self.walk():
            node.__dict__["_valid"] = _node_stamp(node)
        self.__dict__["_valid"] = versions.now()

    def _checked_nodes(self) -> list[Node]:
        """Every node, each reached once: a node reached twice (a cycle, or one node under two parents)
        is refused, since walking it would never end or draw it twice."""
        seen: set[int] = set()
        out, stack = [], list(reversed(self.roots))
        while stack:
            node = stack.pop()
            checks.instance(node, "scene node", Node, "a shade.Node")
            if id(node) in seen:
                raise ShadeError(f"node {checks.short(node.name)}: reached twice (a cycle, or two parents)")
            seen.add(id(node))
            out.append(node)
            if not isinstance(node.children, list):
                raise ShadeError(f"node {checks.short(node.name)}.children: expected a list of nodes")
            stack.extend(reversed(node.children))
        return out

    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """(centre, radius): the centre of the world-space bounds and the sphere about it that holds every
        vertex — tighter than the box's own sphere. Each node's vertices are transformed once."""
        points = [transforms.transform_points(world, node.mesh.positions) for node, world in self.drawables()]
        lo = np.minimum.reduce([p.min(axis=0) for p in points])
        hi = np.maximum.reduce([p.max(axis=0) for p in points])
        centre = (lo + hi) / 2.0
        return centre, max(float(np.linalg.norm(p - centre, axis=1).max()) for p in points)

    def bounding_volumes(self) -> list[tuple[np.ndarray, float, np.ndarray]]:
        """Per drawable, in drawables() order, two bounds of its mesh in world space: (the centre and
        radius of its bounding sphere, the radius scaled by the largest stretch; the eight corners of
        its model-space box). Each holds every vertex; a fit may use the tighter."""
        out = []
        for node, world in self.drawables():
            centre, radius = node.mesh.bounding_sphere
            lo, hi = node.mesh.positions.min(axis=0), node.mesh.positions.max(axis=0)
            corners = np.array([[(lo, hi)[(i >> k) & 1][k] for k in range(3)] for i in range(8)])
            stretch = float(np.linalg.norm(world[:3, :3], ord=2))
            where = transforms.transform_points(world, np.vstack([centre[None], corners]))
            out.append((where[0], radius * stretch, where[1:]))
        return out

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """World-space axis-aligned bounds of all meshes (float64)."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        for node, world in self.drawables():
            p = transforms.transform_points(world, node.mesh.positions)
            lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
        return lo, hi
