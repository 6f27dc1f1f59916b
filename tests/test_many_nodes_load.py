"""Many nodes loaded and drawn for the first time: the work done for all of them at once (stacked
matrices, copies checked once) gives the same values, bit for bit, as the work done one node at a time,
and a copy whose value is made bad after loading is still refused."""

import math

import numpy as np
import pytest

from renderer.errors import ShadeError
from renderer.gpu.device import get_device
from renderer.gpu.frame import FrameStats, Renderer
from renderer.io.scene_file import load_scene_file
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material
from renderer.scene.meshes import Mesh, build_shape
from renderer.scene.scene import Node, Scene
from renderer.shading import specialize

_BALL = build_shape("icosphere", {"subdivisions": 1})
# Off the origin, so the bounding sphere's centre is moved by every digit of the world matrix.
SPHERE = Mesh(_BALL.positions + np.array([0.3, -0.2, 0.7]), _BALL.normals, _BALL.faces)


def _scattered(n: int, seed: int = 3) -> Scene:
    """``n`` roots moved, turned, scaled (some mirrored, some given as a matrix, some far away), with
    children, in several materials."""
    rng = np.random.default_rng(seed)
    scene = Scene(
        camera=Camera(eye=(0.0, 0.0, 30.0), target=(0.0, 0.0, 0.0)),
        lights=[PointLight(position=(5.0, 5.0, 20.0)), DirectionalLight(direction=(0.0, -1.0, -1.0))],
    )
    for i in range(n):
        far = 1e7 if i % 17 == 0 else 1.0
        translate = tuple(float(x) for x in rng.uniform(-10, 10, 3) * far)
        if i % 11 == 0:
            translate = (-0.0, 0.0, -0.0)
        material = Material(
            emissive=(0.1, 0.0, 0.0) if i % 3 == 0 else (0.0, 0.0, 0.0), shininess=float(i % 2)
        )
        node = Node(f"n{i}", SPHERE, translate=translate, material=material)
        if i % 4 == 1:
            node.rotate = tuple(float(x) for x in rng.uniform(-180, 180, 3))
            node.scale = tuple(float(x) for x in rng.uniform(0.2, 3.0, 3) * (-1.0 if i % 8 == 1 else 1.0))
        if i % 9 == 2:
            m = transforms.trs(translate, (10.0, 20.0, 30.0), (1.0, -2.0, 0.5))
            node.matrix = m
        if i % 13 == 0:
            node.add(Node(f"n{i}/child", SPHERE, translate=(1.0, 2.0, 3.0)))
        scene.add(node)
    return scene


def test_stacked_root_world_matrices_are_those_made_one_at_a_time():
    scene = _scattered(150)
    worlds = {id(node): world for node, world in scene.drawables()}
    for root in scene.roots:
        alone = transforms.translate((0.0, 0.0, 0.0)) @ root.parent_from_model()
        assert worlds[id(root)].tobytes() == alone.tobytes(), root.name
    assert np.signbit(worlds[id(scene.roots[0])][:3, 3]).tolist() == [False, False, False]  # as I @ m gives


def test_memos_made_together_equal_those_made_one_at_a_time():
    scene = _scattered(150)
    drawables = scene.drawables()
    together, alone = Renderer(get_device()), Renderer(get_device())
    frame = together._frame_state(scene, (64, 64), FrameStats(), together._slots[0])
    memos = together._node_memos(drawables, frame)
    assert len(memos) == len(drawables) > 150
    for index, (node, world) in enumerate(drawables):
        one = alone._node_memo_for(node, world, index)
        got = memos[index]
        assert got.centre.tobytes() == one.centre.tobytes(), node.name
        assert (got.radius, got.culling, got.constants) == (one.radius, one.culling, one.constants), node.name
        assert got.vertex_constants == one.vertex_constants, node.name
        assert got.reach is frame.reach
        assert got.reach_constants == specialize.reach_constants(frame.reach, one.centre, one.radius)
    assert {m.culling for m in memos} == {("back", "ccw"), ("back", "cw")}  # mirrors among them
    assert len({id(m.constants) for m in memos}) == len({tuple(m.constants.items()) for m in memos})


def test_reach_flags_equal_reach_constants_at_the_bounds():
    lo, hi = specialize.SHORTEST, specialize.LONGEST
    reach = specialize.Reach(eye=(0.0, 0.0, 0.0), near=0.01, points=((3.0, 0.0, 0.0),), directions=(1.0,))
    rng = np.random.default_rng(5)
    centres = [tuple(rng.uniform(-50, 50, 3)) for _ in range(200)]
    radii = [float(r) for r in rng.uniform(0.1, 5.0, 200)]
    # Spheres whose nearest point lies at SHORTEST from the eye, within a few ulps either way, and
    # spheres reaching out to LONGEST: where rounding decides, reach_constants must be the one asked.
    for _ in range(300):  # any direction: NumPy's norm and math.dist differ in the last bit here and there
        c = tuple(float(x) for x in rng.normal(size=3) * rng.uniform(1.0, 1e5))
        d = math.dist(c, (1.0, 2.0, 3.0))  # from the second reach's eye
        for k in range(-2, 3):
            centres.append(c)
            radii.append(d - lo + k * math.ulp(d))
    for k in range(-3, 4):
        centres.append((hi / 2, 0.0, 0.0))
        radii.append(hi / 2 + k * math.ulp(hi))
    # With the point light, and without it (a near plane closer than SHORTEST: the eye's bound decides).
    for one in (reach, specialize.Reach(eye=(1.0, 2.0, 3.0), near=1e-12, points=(), directions=())):
        flags = specialize.reach_flags(one, np.array(centres), np.array(radii))
        pairs = zip(centres, radii, strict=True)
        want = [specialize.reach_constants(one, c, r)["BOUNDED_REACH"] for c, r in pairs]
        assert flags == want
        assert 0.0 in want and 1.0 in want


def _copies(tmp_path, extra: str = "") -> Scene:
    path = tmp_path / "c.toml"
    path.write_text(
        '[[nodes]]\nname = "s"\nmesh = { shape = "icosphere", subdivisions = 1 }\n'
        f"copies = {{ grid = [10, 10, 1], spacing = [2.0, 2.0, 2.0] }}\n{extra}",
        encoding="utf-8",
    )
    return load_scene_file(path)


def test_copies_checked_once_are_still_refused_when_made_bad(tmp_path):
    scene = _copies(tmp_path)
    scene.validate()
    nodes = scene.roots
    assert [n.name for n in nodes[:3]] == ["s[0]", "s[1]", "s[2]"] and len(nodes) == 100
    assert len({id(n.material) for n in nodes}) == 100  # a material each
    nodes[57].translate = (float("nan"), 0.0, 0.0)
    with pytest.raises(ShadeError, match=r"node 's\[57\]': translate: expected 3 finite numbers"):
        scene.validate()
    nodes[57].translate = (0.0, 0.0, 0.0)
    nodes[63].material.diffuse = (-1.0, 0.0, 0.0)
    with pytest.raises(ShadeError, match=r"node 's\[63\]': material\.diffuse"):
        scene.validate()


def test_copies_of_a_singular_node_name_the_first_copy(tmp_path):
    with pytest.raises(ShadeError, match=r"node 's\[0\]': transform is singular"):
        _copies(tmp_path, "scale = [1.0, 0.0, 1.0]\n")


def test_the_load_bench_draws_the_same_nodes_from_both_sources(tmp_path):
    from renderer.measure import load_bench

    assert load_bench.grid(100_000) == (400, 250) and load_bench.grid(10_000) == (100, 100)
    path = tmp_path / "grid.toml"
    path.write_text(load_bench.scene_text(12), encoding="utf-8")
    copies, api = load_scene_file(path), load_bench.api_scene(12)
    assert [(n.name, n.translate) for n in copies.roots] == [(n.name, n.translate) for n in api.roots]
    assert copies.roots[5].translate == (-3.75 + 1 * 2.5, -2.5 + 1 * 2.5, 0.0)  # 4 x 3, x fastest
    for a, b in ((copies.camera, api.camera), (copies.lights[0], api.lights[0])):
        assert {k: v for k, v in vars(a).items()} == {k: v for k, v in vars(b).items()}
    row = {"count": 12, "source": "api", "load_s": 1, "load_cpu": 1, "first_s": 1, "first_cpu": 1,
           "warm_s": 1, "warm_cpu": 1, "rss_load": 2**20, "rss": 12 * 2**10, "gc_total": 0, "gc_longest": 0,
           "estimate": 2**21, "same_image": False}  # fmt: skip
    assert "| 12 | api | 1.00 (1.00) | 1.00 (1.00) | 1.00 (1.00) | 1 MiB | 0 MiB | 1.0 KiB | 2 MiB |" in (
        "\n".join(load_bench.format_rows([row], (8, 8)))
    )
