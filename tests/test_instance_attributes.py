"""The packed per-instance vertex attributes (renderer/shading/instance_attributes.py): the vertex stage's
generated statements rebuild exactly the Model and Material blocks from them (read here as WGSL text,
evaluated on the packed floats), and what the cull pass's gather writes on the GPU is what the CPU packs
(both the drawn members' in draw order)."""

import re

import numpy as np

import renderer as shade
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen_render import get_renderer, new_target
from renderer.scene.meshes import build_shape
from renderer.scene.transforms import rotate_xyz
from renderer.shading import instance_attributes, uniforms

ATTRIBUTES = instance_attributes.STRUCT


def _worlds(rng, n: int) -> np.ndarray:
    """Affine worlds: turned, stretched (some mirrored), placed up to 1e7 away (high + low parts)."""
    worlds = np.tile(np.eye(4), (n, 1, 1))
    for w in worlds:
        scale = rng.uniform(0.1, 3.0, 3) * rng.choice([-1.0, 1.0], 3)
        w[:3, :3] = rotate_xyz(rng.uniform(-180, 180, 3))[:3, :3] @ np.diag(scale)
        w[:3, 3] = rng.uniform(-1e7, 1e7, 3)
    return worlds


def _blocks(rng, n: int) -> np.ndarray:
    materials = [
        shade.Material(
            emissive=tuple(rng.random(3)) if i % 2 else (0.0, 0.0, 0.0),
            ambient=tuple(rng.random(3)),
            diffuse=tuple(rng.random(3)),
            specular=tuple(rng.random(3)),
            shininess=float(rng.uniform(0, 100)),
        )
        for i in range(n)
    ]
    centres, radii = rng.uniform(-10, 10, (n, 3)), rng.uniform(0.1, 2, n)
    return uniforms.pack_instances(_worlds(rng, n), materials, rng.permutation(n), centres, radii)


def _evaluate(statement: str, row: np.ndarray) -> np.ndarray:
    """The float32 values of ``u_x = S(...vec4f(...)...);`` on one packed row: each vec4f argument a
    number or ``v.instance_NAME.SWIZZLE``; the vectors in the order they are written (a mat4x4f's
    columns in order: the struct's memory order)."""
    out = []
    for args in re.findall(r"vec4f\(([^()]*)\)", statement):
        for arg in args.split(", "):
            attribute = re.fullmatch(r"v\.instance_(\w+)\.([xyzw]+)", arg)
            if attribute is None:
                out.append(np.float32(float(arg)))
                continue
            name, lanes = attribute.groups()
            out += [row[name]["xyzw".index(c)] for c in lanes]
    return np.array(out, dtype=np.float32)


def test_the_vertex_stage_rebuilds_the_blocks_from_the_packed_attributes():
    rng = np.random.default_rng(11)
    blocks = _blocks(rng, 60)
    packed = instance_attributes.pack(blocks)
    assert packed.dtype.itemsize == 160 and len(ATTRIBUTES.fields) == 10  # 10 of WebGPU's 16 attributes
    model, material = instance_attributes.unpacked("v.")
    assert model.startswith("u_model = Model(") and material.startswith("u_material = Material(")
    for block, row in zip(blocks, packed, strict=True):
        # Every byte of both blocks, the fourth row and column of the matrices and the padding lanes too.
        assert _evaluate(model, row).tobytes() == block["model"].tobytes()
        assert _evaluate(material, row).tobytes() == block["material"].tobytes()
    # Each packed float is one of the blocks' (no float is converted on the way).
    flat = packed.view(np.float32).reshape(len(packed), -1)
    unused = [4 * i + 3 for i, p in enumerate(instance_attributes.PACKED) if p.w is None]
    assert flat.shape[1] == 40 and len(unused) == 2 and np.isin(flat[:, unused], 0.0).all()


def test_the_gather_writes_what_the_cpu_packs_in_draw_order():
    """300 spheres around the frustum, culled on the GPU: the draw's attributes are the kept members'
    packed blocks in the cull pass's order; culled on the CPU, the visible ones' in drawable order."""
    rng = np.random.default_rng(5)
    scene = shade.Scene(camera=shade.Camera(eye=(0.0, 0.0, 10.0), near=1.0, far=25.0))
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i, (x, y, z) in enumerate(rng.uniform((-14, -11, -22), (14, 11, 12), (300, 3))):
        material = shade.Material(diffuse=tuple(rng.random(3)), shininess=float(rng.uniform(1, 50)))
        scene.add(
            shade.Node(f"n{i}", mesh, translate=(x, y, z), rotate=(0.0, 30.0 * i, 0.0), material=material)
        )
    device = get_renderer().device
    read = device.queue.read_buffer
    for gpu_cull in (True, False):
        renderer = Renderer(device, gpu_cull=gpu_cull)
        target = new_target(device, (64, 48), 1, display=True, srgb=True).read_in_frame()
        stats = renderer.render(scene, target.target)
        (group,) = renderer.instances._groups.values()
        blocks = np.frombuffer(read(group.blocks), dtype=uniforms.INSTANCE.dtype)
        members = np.frombuffer(read(group.members), dtype=np.uint32)
        count = renderer.gpu_visible() if gpu_cull else stats.instanced_nodes
        assert 30 < count < 270 and group.attributes is not None
        drawn = np.frombuffer(read(group.attributes), dtype=ATTRIBUTES.dtype)[:count]
        assert drawn.tobytes() == instance_attributes.pack(blocks[members[:count]]).tobytes()
        if not gpu_cull:  # the CPU's list of the members it drew is what it packed
            assert members[:count].tolist() == group.visible.tolist()
