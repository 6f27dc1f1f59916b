"""Draw a scene into any colour/depth target: the one render function the offscreen command and the
window share. It does only what the frame needs: uniform blocks are written only when their bytes change,
pipelines are specialised to the terms the scene uses (override constants), nodes outside the view are
not drawn, closed meshes are back-face culled, and GPU objects are cached per mesh, node and pipeline key.
"""

import dataclasses
import functools
import weakref
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import wgpu

from renderer.errors import ShadeError
from renderer.gpu import heap
from renderer.gpu.bundles import Bundles, record_draws
from renderer.gpu.changes import Collected, Entry, affected
from renderer.gpu.cull import Culling
from renderer.gpu.frame_pass import begin_frame_pass
from renderer.gpu.instances import InstanceGroups, Pending, batched
from renderer.gpu.later_count import LaterCounts
from renderer.gpu.mesh_buffers import GpuMesh, upload
from renderer.gpu.pipelines import PipelineKey, Pipelines
from renderer.gpu.textures import GpuTextures
from renderer.gpu.watched import Watched
from renderer.scene import bulk, transforms, versions
from renderer.scene.lights import in_world
from renderer.scene.materials import Interpolation, ShadingModel
from renderer.scene.rasterizer import Rasterizer
from renderer.scene.scene import Node, Scene
from renderer.scene.textures import Texture
from renderer.shading import specialize, uniforms
from renderer.shading.variants import ShaderVariant, VertexLayout, instanced_variant, variant

# A scene's first collection of this many nodes or more gives the heap's free memory back after it
# (renderer/gpu/heap.py): its one-off blocks (~1.6 KiB a node at 100,000) would stay resident; below it
# they are not worth a trim. Only the first: a scene collected anew every frame (nodes added each frame,
# wireframe with changes) would otherwise trim and fault its working set again every frame.
GIVE_BACK_AFTER = 10_000
# What a vertex-coloured mesh without a texture samples: the colours are the tint, T is 1.
WHITE = Texture(np.full((1, 1, 4), 255, dtype=np.uint8), "white 1x1")


@dataclass
class Target:
    """Where a frame goes: views for colour (and its MSAA resolve) and depth, and their formats."""

    color_view: object
    depth_view: object
    color_format: str
    size: tuple[int, int]
    sample_count: int = 1
    resolve_view: object | None = None
    # Called with the frame's command encoder after the render pass, before it is finished: an offscreen
    # target records its readback copy here, so a frame is one submit.
    after_pass: Callable[[object], None] | None = None
    # Views for the extra outputs (pipelines.OUTPUT_FORMATS: depth, normal, id), or () for colour only.
    output_views: tuple = ()


@dataclass
class FrameStats:
    """What one ``Renderer.render`` call did: the public report tests and benchmarks count through."""

    draws: int = 0  # nodes drawn (an instanced draw counts each of its nodes)
    culled: int = 0  # nodes outside the view, not drawn
    draw_calls: int = 0  # draw calls issued: one per node drawn alone, one per instanced group
    instanced_draws: int = 0  # of those, instanced draws (gpu/instances.py)
    instanced_nodes: int = 0  # nodes drawn by them
    # Of the nodes counted in ``draws``, those the cull pass tests on the GPU (gpu/cull.py): how many it
    # kept is ``Renderer.gpu_visible()``, read on request.
    gpu_tested: int = 0
    # How many the cull pass kept in an earlier frame of ``render`` (``gpu_visible_lag`` frames before this
    # one; 1: the previous frame), read back without waiting (gpu/later_count.py); None until one is back.
    gpu_visible_before: int | None = None
    gpu_visible_lag: int = 0
    triangles: int = 0
    uniform_bytes: int = 0  # written this frame
    uniform_writes: int = 0
    pipelines_created: int = 0
    pipeline_keys: tuple[PipelineKey, ...] = ()  # the pipeline of each draw call, in draw order
    meshes_uploaded: int = 0  # (mesh, vertex layout) copies made this frame
    nodes_created: int = 0  # nodes given uniform buffers and a bind group this frame
    world_matrices: int = 0  # world matrices the scene recomputed for this frame
    meshes_held: int = 0  # after the frame: GPU copies of meshes the renderer keeps (one per layout)
    nodes_held: int = 0  # after the frame: nodes with uniform buffers and a bind group
    textured_draws: int = 0  # draws through a textured pipeline (texture bind group 2)
    textures_held: int = 0  # after the frame: textures uploaded (with their mip chains) and kept


@dataclass
class Draw:
    """One indexed draw, decided by ``_collect`` and issued by ``_encode``."""

    pipeline: object
    group: object  # the node's bind group (u_model, u_material)
    vertex_buffer: object
    index_buffer: object
    count: int  # indices
    texture_group: object | None = None  # group 2 (texture + sampler) of a textured pipeline
    instances: int = 1  # an instanced draw's member count (its group 1 holds their blocks)
    indirect: object | None = None  # its indirect arguments, where the cull pass writes the count
    instance_buffer: object | None = None  # vertex buffer 1 of an instanced draw: its instance attributes


@dataclass
class Frame:
    """Everything a frame's render pass needs, collected before any encoding starts."""

    draws: list[Draw]
    wireframe: list[Draw]  # line draws of every drawn mesh's edges, over the shaded ones
    viewport: tuple[int, int, int, int]
    background: tuple[float, float, float]
    frame_group: object  # group 0 (u_camera, u_lights) of the view's slot
    cull_frame_group: object | None = None  # the cull pass's group 0 (camera, frustum) of that slot
    cull_groups: list = dataclasses.field(default_factory=list)  # gpu/instances.Group, one dispatch each
    slot: int = 0  # id() of the slot it was collected for (its render bundle is kept per slot)


def _plain(v):
    """A value as something ``==`` compares whatever type the user gave: numbers as floats, sequences as
    tuples of floats, strings and None as they are, anything else (a texture) by identity."""
    if v is None or isinstance(v, str):
        return v
    if isinstance(v, bool | int | float):
        return float(v)
    if isinstance(v, tuple | list | np.ndarray):
        return tuple(float(x) for x in np.asarray(v, dtype=np.float64).ravel())
    return ("object", id(v))


def camera_key(camera):
    """What changes whenever the projection may (any field of the camera): its rev."""
    return _rev(camera)


def lights_key(scene: Scene) -> tuple:
    """What changes whenever the Lights block or the frame's override constants may."""
    return _plain(scene.ambient), tuple(map(_rev, scene.lights))


def material_key(material) -> tuple:
    return tuple(_plain(v) for v in vars(material).values())


def _rev(obj):
    """What changes whenever ``obj`` does: its rev (renderer/scene/versions.py), or for an object that is
    not one of the scene's classes (a renderer driven directly, unvalidated) its values."""
    rev = getattr(obj, "_rev", None)
    return rev if rev is not None else tuple(_plain(v) for v in vars(obj).values())


@dataclass
class _FrameMemo:
    """What the camera and lights gave last frame; recomputed only when their values change."""

    camera: tuple
    lights: tuple
    size: tuple[int, int]
    clip_from_rel: np.ndarray
    origin: np.ndarray
    planes: np.ndarray
    constants: dict
    reach: specialize.Reach | None  # what bounds V and L (with skip_terms)
    keys: dict = dataclasses.field(default_factory=dict)  # _pipeline_key's keys made for this frame state


@dataclass
class _FrameSlot:
    """One view's u_camera and u_lights blocks, their bind group, and what they were last written from."""

    camera_buffer: object
    lights_buffer: object
    frame_group: object
    memo: _FrameMemo | None = None
    collected: Collected | None = None


@dataclass
class _NodeMemo:
    """A node's per-frame work, valid while its world matrix (the same cached array), material and mesh
    contents stay."""

    content: object  # the mesh's Content it was made for
    world: np.ndarray
    material: object  # the material's rev (versions.py): equal revs, equal values
    index: int  # the node's id output (its place in the drawable order)
    centre: np.ndarray  # bounding sphere in world space
    radius: float
    culling: tuple[str, str]  # (cull mode, front face) were the mesh closed and culling on
    constants: dict
    vertex_constants: dict  # for the SMOOTH layouts (specialize.vertex_constants)
    written: bool = False  # its uniform blocks written (only once it is drawn: a culled node gets none)
    reach: specialize.Reach | None = None  # the frame's reach that reach_constants were worked out for
    reach_constants: dict | None = None


# What a reused (or patched) frame reports as its last full collect did: its draws are the same.
_REUSED_STATS = (
    "draws", "culled", "triangles", "textured_draws", "pipeline_keys", "draw_calls", "instanced_draws",
    "instanced_nodes", "gpu_tested",
)  # fmt: skip


def frustum_planes(clip_from_rel: np.ndarray) -> np.ndarray:
    """(6, 4) inward planes (n, d), |n| = 1, from a reversed-Z projection (Gribb & Hartmann)."""
    r = clip_from_rel
    planes = np.stack([r[3] + r[0], r[3] - r[0], r[3] + r[1], r[3] - r[1], r[2], r[3] - r[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


# variant() of the same choices, looked up once per distinct choice instead of once per node.
_variant = functools.lru_cache(maxsize=256)(variant)


def _batches(pending: list[Pending]) -> dict[tuple, list[Pending]]:
    """The drawables grouped by ``Pending.batch_key`` (pipeline key, mesh contents, texture), in order
    of each group's first member. Grouped by the identities instead of hashing each key's fields:
    ``Renderer._pipeline_key`` hands out one key object per value, so equal identities are equal keys."""
    by_identity = batched(pending, lambda p: (id(p.key), id(p.node.mesh.content), id(p.texture)))
    return {batch[0].batch_key(): batch for batch in by_identity.values()}


class Renderer:
    """Draws scenes. Switches exist to *measure* what the fixes and skips buy, and stay on otherwise:
    ``camera_relative=False`` uploads float32 world coordinates (the naive way), ``reversed_z=False`` uses
    the conventional depth mapping, ``skip_terms=False`` evaluates every term, ``cull=False`` draws all,
    ``instancing=False`` draws every node with a call of its own (gpu/instances.py groups them otherwise),
    ``gpu_cull=False`` tests an instanced draw's nodes against the frustum on the CPU (gpu/cull.py's
    compute pass does otherwise), ``bundles=False`` encodes the draw calls every frame (gpu/bundles.py
    replays them otherwise), ``instance_attributes=False`` has instanced draws load their nodes' blocks
    from storage (as the web page does) instead of reading them as per-instance vertex attributes.
    """

    def __init__(
        self,
        device,
        camera_relative: bool = True,
        reversed_z: bool = True,
        skip_terms: bool = True,
        cull: bool = True,
        instancing: bool = True,
        gpu_cull: bool = True,
        bundles: bool = True,
        instance_attributes: bool = True,
    ):
        self.device = device
        self.camera_relative, self.reversed_z = camera_relative, reversed_z
        self.skip_terms, self.cull, self.instancing = skip_terms, cull, instancing
        self.pipelines = Pipelines(device)
        self.culling = Culling(device) if gpu_cull and cull else None
        self.instance_attributes = instance_attributes
        layout = self.pipelines.instance_layout
        self.instances = InstanceGroups(device, layout, self.culling, instance_attributes)
        self._last_cull_groups: list = []  # the GPU-culled groups of the last frame (gpu_visible)
        self._later = LaterCounts(device) if self.culling is not None else None  # FrameStats' count
        self.bundles = Bundles(device) if bundles else None
        self.textures = GpuTextures(device, self.pipelines.texture_layout)
        # One camera + lights block per view of a multi-view submit (render_views); a single frame uses
        # the first. Each view needs its own: queue writes land before the submit, so views sharing one
        # buffer would all see the last camera.
        self._slots: list[_FrameSlot] = []
        self._frame_slot(0)
        # Meshes by their Content (renderer/scene/content.py): copies of a loaded mesh share one upload,
        # and a mesh given new arrays is uploaded again.
        self._meshes: dict[tuple[int, VertexLayout], GpuMesh] = {}  # (id(content), layout) → its buffers
        self._edges: dict[int, tuple[object, int]] = {}  # id(content) → (line-list index buffer, count)
        self._nodes: dict[int, tuple[object, object, object]] = {}  # id(node) → (u_model, u_material, group)
        self._watched = Watched(self._release)  # GPU objects go with their node or mesh (gpu/watched.py)
        self._written: dict[int, bytes] = {}  # id(buffer) → the bytes it holds
        self._writes = 0  # blocks written so far: a slot's collected frame is reused only while unchanged
        # Per-frame CPU work kept while its inputs are unchanged (a warm frame of a static scene computes
        # no matrix, plane, norm or uniform block): measured with cProfile in the README's Speed section.
        # The frame's part is kept per slot (_FrameSlot.memo).
        self._node_memo: dict[int, _NodeMemo] = {}
        self._constant_sets: dict[tuple, dict] = {}  # _interned
        self._keys: dict[PipelineKey, PipelineKey] = {}  # _pipeline_key's keys, one object per value
        self._material_constants: dict[tuple, dict] = {}  # _constants_of
        self._scanline = None

    def _frame_slot(self, index: int) -> "_FrameSlot":
        """The ``index``-th set of per-view blocks (u_camera, u_lights and their bind group), made on first
        use and kept."""
        while len(self._slots) <= index:
            n = len(self._slots)
            usage = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST
            camera = self.device.create_buffer(label=f"u_camera {n}", size=uniforms.CAMERA.size, usage=usage)
            lights = self.device.create_buffer(label=f"u_lights {n}", size=uniforms.LIGHTS.size, usage=usage)
            group = self.device.create_bind_group(
                label=f"frame bind group {n}",
                layout=self.pipelines.frame_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": camera}},
                    {"binding": 1, "resource": {"buffer": lights}},
                ],
            )
            self._slots.append(_FrameSlot(camera, lights, group))
            if self.bundles is not None:
                self.bundles.keep_for(len(self._slots))
        return self._slots[index]

    # --- cached GPU objects ------------------------------------------------------------------------

    # GPU objects are cached by the id() of their node or mesh, and released when that object is
    # garbage-collected (renderer/gpu/watched.py), so an id is never reused for a stale entry.

    def _release(self, oid: int) -> None:
        for slot in self._slots:  # a collected frame may hold the released buffers
            slot.collected = None
        self._node_memo.pop(oid, None)
        entry = self._nodes.pop(oid, None)
        if entry is not None:
            for buffer in entry[:2]:
                self._written.pop(id(buffer), None)
                buffer.destroy()
        for key in [k for k in self._meshes if k[0] == oid]:
            gpu = self._meshes.pop(key)
            gpu.vertex_buffer.destroy()
            gpu.index_buffer.destroy()
        edges = self._edges.pop(oid, None)
        if edges is not None:
            edges[0].destroy()

    def gpu_mesh(self, node: Node, layout: VertexLayout, stats: FrameStats | None = None) -> GpuMesh:
        """The node's mesh in ``layout`` on the GPU, uploaded on first use (counted in ``stats``)."""
        key = (id(node.mesh.content), layout)
        if key not in self._meshes:
            self._meshes[key] = upload(self.device, node.mesh, layout, label=node.name)
            self._watched.add(node.mesh.content)
            if stats is not None:
                stats.meshes_uploaded += 1
        return self._meshes[key]

    def edge_buffer(self, node: Node) -> tuple[object, int]:
        """(index buffer, count) of the mesh's unique edges, as line-list pairs."""
        key = id(node.mesh.content)
        if key not in self._edges:
            f = node.mesh.faces
            edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
            edges = np.unique(edges, axis=0).astype(np.uint32)
            buf = self.device.create_buffer_with_data(
                label=f"{node.name} edges", data=edges, usage=wgpu.BufferUsage.INDEX
            )
            self._edges[key] = (buf, edges.size)
            self._watched.add(node.mesh.content)
        return self._edges[key]

    def forget(self, node: Node) -> None:
        """Release a node's uniform buffers and its mesh's buffers now (when replacing its mesh)."""
        self._watched.release(id(node))
        if node.mesh is not None:
            self._watched.release(id(node.mesh.content))

    def _node_resources(self, node: Node, stats: FrameStats | None = None):
        if id(node) not in self._nodes:
            usage = wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST
            mb = self.device.create_buffer(
                label=f"{node.name} u_model", size=uniforms.MODEL.size, usage=usage
            )
            mat = self.device.create_buffer(
                label=f"{node.name} u_material", size=uniforms.MATERIAL.size, usage=usage
            )
            group = self.device.create_bind_group(
                label=f"{node.name} bind group",
                layout=self.pipelines.node_layout,
                entries=[
                    {"binding": 0, "resource": {"buffer": mb}},
                    {"binding": 1, "resource": {"buffer": mat}},
                ],
            )
            self._nodes[id(node)] = (mb, mat, group)
            self._watched.add(node)
            if stats is not None:
                stats.nodes_created += 1
        return self._nodes[id(node)]

    # --- uniforms: written only when their bytes change ----------------------------------------------

    def _write(self, buffer, value: np.ndarray, stats: FrameStats) -> None:
        data = value.tobytes()
        if self._written.get(id(buffer)) == data:
            return
        self.device.queue.write_buffer(buffer, 0, data)
        self._written[id(buffer)] = data
        self._writes += 1
        stats.uniform_bytes += len(data)
        stats.uniform_writes += 1

    def _origin(self, scene: Scene) -> np.ndarray:
        """What positions are taken relative to before they become float32: the eye, or nothing."""
        return np.asarray(scene.camera.eye, dtype=np.float64) * (1.0 if self.camera_relative else 0.0)

    def _clip_from_rel(self, scene: Scene, size: tuple[int, int]) -> np.ndarray:
        eye_in_shader = np.asarray(scene.camera.eye, dtype=np.float64) - self._origin(scene)
        clip_from_rel = scene.camera.clip_from_rel(size[0] / size[1], self.reversed_z, size=size)
        return clip_from_rel @ transforms.translate(-eye_in_shader)

    def _frame_state(
        self, scene: Scene, size: tuple[int, int], stats: FrameStats, slot: "_FrameSlot"
    ) -> _FrameMemo:
        """Projection, frustum planes, constants and the slot's per-frame blocks, redone only when the
        camera, the lights or the viewport's size changed since the slot's last frame."""
        cam, lights, memo = camera_key(scene.camera), lights_key(scene), slot.memo
        if memo is not None and memo.camera == cam and memo.lights == lights and memo.size == size:
            return memo
        clip_from_rel = self._clip_from_rel(scene, size)
        self._write_frame(scene, clip_from_rel, stats, slot)
        slot.memo = _FrameMemo(
            camera=cam,
            lights=lights,
            size=size,
            clip_from_rel=clip_from_rel,
            origin=self._origin(scene),
            planes=frustum_planes(clip_from_rel),
            constants=self._frame_constants(scene),
            reach=specialize.frame_reach(scene) if self.skip_terms else None,
        )
        return slot.memo

    def _frame_constants(self, scene: Scene) -> dict:
        """The frame's override constants: the terms the scene needs, and EYE_AT_ORIGIN where positions are
        eye-relative (``_origin`` is then the eye, so the Camera block's eye is exactly the origin)."""
        if not self.skip_terms:
            return {}
        constants = {**specialize.frame_constants(scene), **specialize.frame_reads(scene)}
        return {**constants, "EYE_AT_ORIGIN": float(self.camera_relative)}

    def _write_frame(self, scene: Scene, clip_from_rel: np.ndarray, stats: FrameStats, slot) -> None:
        origin = self._origin(scene)
        eye_in_shader = np.asarray(scene.camera.eye, dtype=np.float64) - origin
        forward = scene.camera.forward()
        cam = uniforms.pack_camera(clip_from_rel, eye_in_shader, origin, forward)
        self._write(slot.camera_buffer, cam, stats)
        # Camera-space lights are placed in the world for this camera here, on the CPU: the shaders and
        # the one lighting equation only ever see world-space lights.
        lit = uniforms.pack_lights(in_world(scene.lights, scene.camera), scene.ambient, origin)
        self._write(slot.lights_buffer, lit, stats)

    def _write_node(self, node: Node, world_from_model: np.ndarray, index: int, stats: FrameStats) -> None:
        model_buffer, material_buffer, _ = self._node_resources(node, stats)
        self._write(model_buffer, uniforms.pack_model(world_from_model, index, self.camera_relative), stats)
        self._write(material_buffer, uniforms.pack_material(node.material), stats)

    # --- what to draw ---------------------------------------------------------------------------------

    def _node_memo_for(self, node: Node, world: np.ndarray, index: int) -> _NodeMemo:
        """The node's bounding sphere in world space, winding and constants, redone only when its world
        matrix or material changed since the last frame (then its uniform blocks are due again)."""
        memo = self._node_memo.get(id(node))
        material = _rev(node.material)
        content = node.mesh.content  # another mesh, or new arrays: another bounding sphere
        if (
            memo is None
            or memo.world is not world
            or memo.material != material
            or memo.index != index
            or memo.content is not content
        ):
            centre, radius = transforms.place_sphere(world, *node.mesh.bounding_sphere)
            memo = _NodeMemo(
                content=content,
                world=world,
                material=material,
                index=index,
                centre=centre,
                radius=radius,
                culling=specialize.culling(True, world),  # (back, the winding a mirror may flip)
                constants=self._constants_of(node.material),
                vertex_constants=self._interned(
                    specialize.vertex_constants(world, node.mesh) if self.skip_terms else {}
                ),
            )
            self._node_memo[id(node)] = memo
        return memo

    def _node_memos(self, drawables: list, frame: _FrameMemo) -> list[_NodeMemo]:
        """``_node_memo_for`` of every drawable, the ones due made together (a first frame of 100,000
        copies): their spheres, stretches and windings from stacked matrices, which NumPy works out with
        the same LAPACK and BLAS call per matrix as one at a time (the same bits: tested), and their
        reach constants for this frame (``specialize.reach_flags``)."""
        memos, due = self._node_memo, []
        out: list = [None] * len(drawables)
        for index, (node, world) in enumerate(drawables):
            memo = memos.get(id(node))
            if (
                memo is None
                or memo.world is not world
                or memo.material != _rev(node.material)
                or memo.index != index
                or memo.content is not node.mesh.content
            ):
                due.append(index)
            else:
                out[index] = memo
        if len(due) < 64:
            for index in due:
                out[index] = self._node_memo_for(*drawables[index], index)
            return out
        worlds = np.stack([drawables[i][1] for i in due])
        linear = worlds[:, :3, :3]
        spheres = [drawables[i][0].mesh.bounding_sphere for i in due]
        centres = np.stack([c for c, _ in spheres])
        where, radii = transforms.place_spheres(worlds, centres, np.array([r for _, r in spheres]))
        upright = (np.linalg.det(linear) > 0).tolist()  # a mirror (det < 0) flips the winding
        flags = specialize.reach_flags(frame.reach, where, radii) if frame.reach is not None else None
        vertex = [{}] * len(due)
        if self.skip_terms:
            vertex = specialize.vertex_flags(linear, [drawables[i][0].mesh.float32_facts for i in due])
        radii = radii.tolist()
        for k, index in enumerate(due):
            node, world = drawables[index]
            memo = _NodeMemo(
                content=node.mesh.content, world=world, material=_rev(node.material), index=index,
                centre=where[k], radius=radii[k], culling=("back", "ccw" if upright[k] else "cw"),
                constants=self._constants_of(node.material), vertex_constants=self._interned(vertex[k]),
            )  # fmt: skip
            if flags is not None:
                memo.reach = frame.reach
                memo.reach_constants = self._interned({"BOUNDED_REACH": flags[k]})
            memos[id(node)] = out[index] = memo
        return out

    def _constants_of(self, material) -> dict:
        """``specialize.node_constants`` and ``node_reads`` of the material, interned; looked up by the values
        they are made of where those are hashable (tuples, as the loaders give), so copies cost one."""
        if not self.skip_terms:
            return self._interned({})
        try:
            values = (material.emissive, material.specular, material.shininess, material.ambient)
            return self._material_constants[values]
        except TypeError:  # a list or an array given for a colour: worked out each time
            return self._interned(self._material_constants_of(material))
        except KeyError:
            if len(self._material_constants) >= 4096:  # a long run of ever new colours: start again
                self._material_constants.clear()
            constants = self._material_constants[values] = self._interned(
                self._material_constants_of(material)
            )
            return constants

    @staticmethod
    def _material_constants_of(material) -> dict:
        return {**specialize.node_constants(material), **specialize.node_reads(material)}

    def _interned(self, constants: dict) -> dict:
        """One shared dict per set of constant values (100,000 nodes hold a handful, not 100,000)."""
        return self._constant_sets.setdefault(tuple(constants.items()), constants)

    def _visible(self, memo: _NodeMemo, origin: np.ndarray, planes: np.ndarray) -> bool:
        c = memo.centre - origin
        return bool((planes[:, :3] @ c + planes[:, 3] >= -memo.radius).all())

    @staticmethod
    def texture_of(node: Node) -> Texture | None:
        """What a node's draw samples: its material's texture where the mesh has texture coordinates,
        white where it has only vertex colours, None (the untextured pipeline) otherwise."""
        mesh = node.mesh
        if node.material.texture is not None and mesh.uvs is not None:
            return node.material.texture
        return WHITE if mesh.colors is not None else None

    def _pipeline_key(
        self, node, shader: ShaderVariant, target, memo: _NodeMemo, frame: _FrameMemo
    ) -> PipelineKey:
        constants = {}
        if self.skip_terms and memo.reach is not frame.reach:  # the camera or the lights moved, or the node
            memo.reach = frame.reach
            memo.reach_constants = self._interned(
                specialize.reach_constants(frame.reach, memo.centre, memo.radius)
            )
        cull, front = memo.culling if self.cull and node.mesh.closed else ("none", "ccw")
        # The same key object for the same choices: the constants' dicts are interned (their ids stand
        # for their values while the renderer keeps them), and the table lives with the frame's memo.
        choice = (shader, target.color_format, target.sample_count, id(memo.constants),
                  id(memo.reach_constants), id(memo.vertex_constants), cull, front)  # fmt: skip
        key = frame.keys.get(choice)
        if key is None:
            if self.skip_terms:
                constants = {**frame.constants, **memo.constants, **memo.reach_constants}
                if not shader.vertex_layout.flat:  # flat's centroids and face normals are not checked
                    constants.update(memo.vertex_constants)
            key = PipelineKey(
                shader, target.color_format, target.sample_count, self.reversed_z,
                tuple(sorted(constants.items())), cull, front,
            )  # fmt: skip
            key = frame.keys[choice] = self._keys.setdefault(key, key)  # one object per value
        return key

    @property
    def scanline(self):
        """The course's scanline rasterizer on this renderer's device and state, made on first use."""
        if self._scanline is None:
            from renderer.gpu.scanline import Scanline

            self._scanline = Scanline(self)
        return self._scanline

    # --- the frame ------------------------------------------------------------------------------------

    def render(
        self,
        scene: Scene,
        target: Target,
        model: ShadingModel | None = None,
        interpolation: Interpolation | None = None,
        statistics=None,
        viewport: tuple[int, int, int, int] | None = None,
        clear: bool = True,
        wireframe: bool = False,
    ) -> FrameStats:
        """Encode and submit one frame; returns what it did. ``model`` and ``interpolation`` override
        every node's. ``statistics``: a PipelineStatistics to record vertex/clipper/fragment invocation
        counts into. ``viewport`` (x, y, w, h) draws into part of the target (``clear=False`` keeps what
        is there, for side-by-side views); ``wireframe`` overlays every mesh edge."""
        stats = FrameStats()
        w, h = target.size
        viewport = viewport or (0, 0, w, h)
        if Rasterizer(scene.rasterizer) is Rasterizer.SCANLINE:
            if statistics is not None or wireframe:
                raise ShadeError("the scanline rasterizer has no pipeline statistics or wireframe overlay")
            self.scanline.render(scene, target, model, interpolation, viewport, clear, stats, self._slots[0])
            return self._held(stats)
        if self._later is not None:
            earlier = self._later.collect()
            if earlier is not None:
                stats.gpu_visible_before = earlier[1]
                stats.gpu_visible_lag = self._later.frame + 1 - earlier[0]
        frame = self._collect(scene, target, model, interpolation, viewport, wireframe, stats, self._slots[0])
        self._encode(frame, target, clear, statistics)
        return self._held(stats)

    def encode_views(
        self,
        scenes: list[Scene],
        targets: list[Target],
        model: ShadingModel | None = None,
        interpolation: Interpolation | None = None,
        after_passes: Callable[[object], None] | None = None,
        viewports: list[tuple[int, int, int, int]] | None = None,
    ):
        """One frame per (scene, target) recorded into ONE command buffer, returned for the caller to
        submit: each view has its own camera and light blocks (a slot), so the scenes may differ in
        camera, lights or nodes. ``after_passes(encoder)`` records what follows the last pass (the views'
        readback copy); ``viewports`` place the views in a shared target (an atlas). Each view is drawn as
        ``render`` would draw it alone: the same pipelines, draws and blocks."""
        encoder = self.device.create_command_encoder(label=f"{len(scenes)} views encoder")
        for i, (scene, target) in enumerate(zip(scenes, targets, strict=True)):
            if Rasterizer(scene.rasterizer) is Rasterizer.SCANLINE:
                raise ShadeError("the scanline rasterizer draws one view per submit: use render()")
            stats = FrameStats()
            viewport = viewports[i] if viewports else (0, 0, *target.size)
            slot = self._frame_slot(i)
            frame = self._collect(scene, target, model, interpolation, viewport, False, stats, slot)
            self._encode(frame, target, True, None, encoder)
        if after_passes is not None:
            after_passes(encoder)
        return encoder.finish()

    def _held(self, stats: FrameStats) -> FrameStats:
        stats.meshes_held, stats.nodes_held = len(self._meshes), len(self._nodes)
        stats.textures_held = self.textures.held
        return stats

    def _collect(
        self,
        scene: Scene,
        target: Target,
        model: ShadingModel | None,
        interpolation: Interpolation | None,
        viewport: tuple[int, int, int, int],
        wireframe: bool,
        stats: FrameStats,
        slot: _FrameSlot,
    ) -> Frame:
        """The frame to draw: the slot's last one when nothing it was made from has changed (O(1): one
        look at the scene's clock, renderer/scene/versions.py); that one with the blocks of the changed
        drawables written again when the change log names only some and their draws stay (O(k)); else
        collected anew."""
        key = (
            model, interpolation, viewport, wireframe, target.color_format, target.sample_count,
            bool(target.output_views), self.camera_relative, self.reversed_z, self.skip_terms, self.cull,
            self.instancing, self.culling is not None,
        )  # fmt: skip
        last = slot.collected
        if last is not None and last.writes == self._writes and last.scene() is scene and last.key == key:
            if last.clock == versions.now():
                return self._reused(last, stats, slot)
            changes = versions.changes_since(last.clock)
            todo = None if changes is None or wireframe else affected(last, changes)
            if todo is not None and self._patch(last, todo, scene, target, model, interpolation, stats, slot):
                return self._reused(last, stats, slot)
        slot.collected = None  # what it holds (GPU objects, a frame) is not kept while collecting anew
        with bulk.paused_collector():  # a first frame of many nodes makes a few objects for each
            frame, entries = self._collect_all(
                scene, target, model, interpolation, viewport, wireframe, stats, slot
            )
        if len(entries) >= GIVE_BACK_AFTER and (last is None or last.scene() is not scene):
            heap.give_back()  # the blocks a first collection of many nodes freed are not kept resident
        done = FrameStats(**{name: getattr(stats, name) for name in _REUSED_STATS})
        collected = Collected(
            weakref.ref(scene), versions.now(), key, self._writes, frame, done, entries,
            frozenset(map(id, scene.roots)),
        )  # fmt: skip
        for i, entry in enumerate(entries):
            collected.register(i, entry.node())
        slot.collected = collected
        return frame

    def _reused(self, last: Collected, stats: FrameStats, slot: _FrameSlot) -> Frame:
        """The slot's collected frame again, its counts in ``stats`` (nothing else made or written)."""
        last.clock, last.writes = versions.now(), self._writes
        for name in _REUSED_STATS:
            setattr(stats, name, getattr(last.stats, name))
        if slot is self._slots[0]:
            self._last_cull_groups = last.frame.cull_groups
        return last.frame

    def _patch(
        self, last: Collected, todo: set[int], scene, target, model, interpolation, stats, slot
    ) -> bool:
        """Write the blocks of the drawables ``todo`` again (a node's own, or its member block of an
        instanced draw), every draw kept as it is; False when one of them changes its batch (pipeline,
        mesh, texture) or goes into or out of view on the CPU: then the whole frame is collected. (A
        group culled on the GPU keeps all its members: the cull pass tests the new block.)"""
        frame, updates = slot.memo, scene.world_matrix_updates
        for i in sorted(todo):
            entry = last.entries[i]
            node = entry.node()
            world = scene.world_of(node) if node is not None else None
            if world is None:
                return False
            memo = self._node_memo_for(node, world, i)
            visible = entry.gpu or not self.cull or self._visible(memo, frame.origin, frame.planes)
            if visible != (entry.batch is not None):
                return False
            if visible:
                pending = self._pending(node, world, i, memo, scene, target, model, interpolation, frame)
                if pending.batch_key() != entry.batch:
                    return False
                if entry.grouped:
                    where = (id(slot), entry.batch, entry.position)
                    if not self.instances.rewrite(*where, pending, self.camera_relative, stats):
                        return False
                elif not memo.written:
                    self._write_node(node, world, i, stats)
                    memo.written = True
            last.register(i, node)
        stats.world_matrices = scene.world_matrix_updates - updates
        return True

    def _pending(self, node, world, index, memo, scene, target, model, interpolation, frame) -> Pending:
        """A node's pipeline key and texture: what batches it (gpu/instances.py)."""
        # variant() applies each model's rules (an interpolation a model lacks falls back) and takes
        # strings wherever the enums work (model="flat"; ValueError naming an unknown value).
        texture = self.texture_of(node)
        choice = (model or node.model or scene.model, interpolation or node.interpolation,
                  texture is not None, bool(target.output_views))  # fmt: skip
        try:
            shader = _variant(*choice)
        except TypeError:  # an unhashable value: variant() names what is wrong with it
            shader = variant(*choice)
        key = self._pipeline_key(node, shader, target, memo, frame)
        return Pending(node, world, index, memo, key, texture)

    def _collect_all(
        self,
        scene: Scene,
        target: Target,
        model: ShadingModel | None,
        interpolation: Interpolation | None,
        viewport: tuple[int, int, int, int],
        wireframe: bool,
        stats: FrameStats,
        slot: _FrameSlot,
    ) -> tuple[Frame, list[Entry]]:
        """Decide what to draw and get it onto the GPU: cull, write changed uniforms, fetch or build
        each draw's pipeline and buffers. Nothing is encoded yet. Also returns, per drawable, where it
        is drawn (what a later frame patches)."""
        updates = scene.world_matrix_updates
        frame = self._frame_state(scene, (viewport[2], viewport[3]), stats, slot)
        created = self.pipelines.created
        if wireframe and target.output_views:
            raise ShadeError("the wireframe overlay cannot be drawn with depth/normal/id outputs")
        # A node's id is its index here, culled or not, so ids do not depend on the view.
        drawables = scene.drawables()
        memos = self._node_memos(drawables, frame)
        pending = [
            self._pending(node, world, index, memos[index], scene, target, model, interpolation, frame)
            for index, (node, world) in enumerate(drawables)
        ]
        # The wireframe overlay reads each node's own u_model: such a frame is drawn node by node.
        grouped = self.instancing and not wireframe
        batches = _batches(pending)
        draws, drawn, keys, culled = self._batch(batches, slot, frame, stats, grouped)
        lines = []
        if wireframe:
            pipeline = self.pipelines.wireframe(target.color_format, target.sample_count)
            for node, group in drawn:
                index_buffer, count = self.edge_buffer(node)
                positions = self.gpu_mesh(node, VertexLayout.SMOOTH, stats).vertex_buffer
                lines.append(Draw(pipeline, group, positions, index_buffer, count))
        stats.pipelines_created = self.pipelines.created - created
        stats.pipeline_keys = tuple(keys)
        stats.world_matrices = scene.world_matrix_updates - updates
        result = Frame(draws, lines, viewport, scene.background, slot.frame_group, None, culled, id(slot))
        if culled:
            write = lambda buffer, block: self._write(buffer, block, stats)  # noqa: E731
            result.cull_frame_group = self.culling.frame_group(slot, frame.planes, write)
        if slot is self._slots[0]:
            self._last_cull_groups = culled
        return result, self._placed(pending, batches, grouped)

    def _placed(self, pending: list[Pending], batches: dict, grouped: bool) -> list[Entry]:
        """Per drawable, where ``_batch`` drew it (the same batching, the same order): its batch key
        (None: culled on the CPU), its place in the batch, whether the batch is one instanced draw and
        whether that draw is culled on the GPU (all its members stay in it)."""
        entries: list[Entry] = [None] * len(pending)
        for batch_key, batch in batches.items():
            instanced = grouped and self.instances.fits(len(batch))
            gpu = instanced and self.culling is not None
            for position, p in enumerate(batch):
                shown = gpu or p.visible
                entries[p.index] = Entry(
                    weakref.ref(p.node), batch_key if shown else None, position, instanced, gpu
                )
        return entries

    def _batch(self, batches: dict, slot, frame: _FrameMemo, stats: FrameStats, grouped: bool):
        """The draw calls of the frame's nodes: one instanced draw per batch of nodes sharing a mesh, a
        pipeline key and a texture (where the group fits the storage-buffer limit), one draw per visible
        node otherwise; in the order of each batch's first node (see docs/many-nodes.md for the one case
        where that order shows: nodes of different batches at exactly equal depth). Also returns the
        groups the cull pass tests on the GPU (every node of theirs is given to it, in view or not)."""
        draws, drawn, keys, culled = [], [], [], []
        for batch_key, batch in batches.items():
            gpu = grouped and self.instances.fits(len(batch)) and self.culling is not None
            if not gpu:
                for p in batch:
                    p.visible = not self.cull or self._visible(p.memo, frame.origin, frame.planes)
                stats.culled += sum(not p.visible for p in batch)
            shown = batch if gpu else [p for p in batch if p.visible]
            # A batch shares one mesh's contents (so its triangle count) and one texture.
            stats.draws += len(shown)
            stats.triangles += len(shown) * batch[0].node.mesh.triangle_count
            stats.textured_draws += len(shown) if batch[0].texture is not None else 0
            if grouped and self.instances.fits(len(batch)):
                if shown:
                    draw, key, group = self._instanced_draw(batch_key, batch, id(slot), stats, gpu)
                    draws.append(draw)
                    keys.append(key)
                    culled += [group] if gpu else []
                continue
            for p in shown:
                if not p.memo.written:
                    self._write_node(p.node, p.world, p.index, stats)
                    p.memo.written = True
                draw = self._node_draw(p.node, p.key, p.texture, self._node_resources(p.node)[2], stats)
                draws.append(draw)
                drawn.append((p.node, draw.group))
                keys.append(p.key)
        stats.draw_calls = len(draws)
        return draws, drawn, keys, culled

    def _node_draw(self, node: Node, key: PipelineKey, texture, group, stats: FrameStats, instances=1):
        mesh = self.gpu_mesh(node, key.variant.vertex_layout, stats)
        texture_group = self.textures.bind_group(texture) if texture is not None else None
        pipeline = self.pipelines.get(key)
        return Draw(
            pipeline, group, mesh.vertex_buffer, mesh.index_buffer, mesh.count, texture_group, instances
        )

    def _instanced_draw(self, batch_key: tuple, batch: list[Pending], slot: int, stats: FrameStats, gpu):
        """(the draw, its pipeline key, its group) of one batch: the batch's key with the instanced
        variant (reading the group's one material where its members share it; without the emissive
        varying where the key's HAS_EMISSIVE is 0); drawn indirectly where the cull pass (``gpu``) writes
        the instance count."""
        first = batch[0]
        mesh = self.gpu_mesh(first.node, first.key.variant.vertex_layout, stats)
        group = self.instances.group(slot, batch_key, batch, self.camera_relative, stats, mesh.count)
        choice = (first.key.constants, self.instance_attributes, group.shared)
        key = dataclasses.replace(first.key, variant=instanced_variant(first.key.variant, *choice))
        shown = len(batch) if gpu else len(group.drawn) // 4
        draw = self._node_draw(first.node, key, first.texture, group.bind_group, stats, shown)
        draw.indirect, draw.instance_buffer = group.args, group.attributes
        stats.instanced_draws += 1
        stats.instanced_nodes += shown
        stats.gpu_tested += len(batch) if gpu else 0
        return draw, key, group

    def gpu_visible(self) -> int:
        """How many of the last frame's ``gpu_tested`` nodes (slot 0) the cull pass kept: read back
        from the draws' indirect arguments now, so it waits for that frame (ask when you want it)."""
        return self.instances.visible(self._last_cull_groups)

    def _encode(self, frame: Frame, target: Target, clear: bool, statistics, encoder=None) -> None:
        """Record the collected draws into one render pass and submit it; into ``encoder`` (not
        submitted, no after_pass: render_views does both) when one is given."""
        own = encoder is None
        if own:
            encoder = self.device.create_command_encoder(label="frame encoder")
        if frame.cull_groups:
            self.culling.encode(encoder, frame.cull_frame_group, frame.cull_groups)
        rp = begin_frame_pass(encoder, target, frame.background, clear, self.reversed_z, frame.viewport)
        if statistics is not None:
            statistics.begin(rp)
        draws = frame.draws + frame.wireframe
        if self.bundles is not None and draws:
            rp.execute_bundles([self.bundles.bundle(frame.slot, target, frame.frame_group, draws)])
        else:
            rp.set_bind_group(0, frame.frame_group)
            record_draws(rp, draws)
        if statistics is not None:
            statistics.end(rp)
        rp.end()
        if statistics is not None:
            statistics.resolve(encoder)
        if not own:
            return
        if self._later is not None:
            self._later.record(encoder, frame.cull_groups)
        if target.after_pass is not None:
            target.after_pass(encoder)
        self.device.queue.submit([encoder.finish()])
        if self._later is not None:
            self._later.submitted()
