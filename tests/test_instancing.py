"""Instanced draws (renderer/gpu/instances.py) against the per-node path they replace: the same scene drawn
with ``instancing=False`` (one draw per node, uniform blocks) is the reference, and the instanced frame
must equal it byte for byte — the 8-bit display image, the float32 colour, and the depth/normal/id
outputs — for every model, textured or not, mirrored nodes, far from the origin. The frame must also
really be instanced (fewer draw calls than nodes), and fall back node by node past the buffer limit."""

import numpy as np
import pytest

import renderer as shade
from renderer.gpu.frame import Renderer
from renderer.gpu.instances import INSTANCE_BYTES
from renderer.gpu.offscreen_render import get_renderer, new_target, render_array, render_outputs
from renderer.scene.meshes import build_shape
from renderer.scene.textures import Texture

SIZE = (96, 72)


def _scene(offset=(0.0, 0.0, 0.0), glow: bool = False) -> shade.Scene:
    """Eight spheres sharing one mesh in three models and two colours (one mirrored: its own winding),
    interleaved in drawable order, two textured planes, and one sphere behind another (depth decides);
    ``glow``: two more Phong spheres with ke."""
    ox, oy, oz = offset
    scene = shade.Scene(
        camera=shade.Camera(eye=(ox, oy + 1.5, oz + 9.0), target=(ox, oy, oz), near=1.0, far=30.0),
        lights=[
            shade.PointLight(position=(ox + 3.0, oy + 4.0, oz + 6.0)),
            shade.DirectionalLight((0, -1, -1)),
        ],
    )
    sphere = build_shape("icosphere", {"subdivisions": 2})
    plane = build_shape("plane", {})
    texels = np.random.default_rng(3).integers(0, 256, (8, 8, 4), dtype=np.uint8)
    texels[..., 3] = 255
    texture = Texture(texels, "random 8x8")
    models = ["phong", "flat", "gouraud", "phong", "flat", "gouraud", "phong", "phong"]
    for i, model in enumerate(models):
        colour = (0.8, 0.3, 0.2) if i % 2 else (0.2, 0.5, 0.9)
        node = shade.Node(
            f"s{i}", sphere, translate=(ox + (i % 4) * 2.2 - 3.3, oy + (i // 4) * 2.2 - 1.1, oz),
            scale=(-1.0, 1.0, 1.0) if i == 3 else (1.0, 1.0, 1.0),
            material=shade.Material(diffuse=colour, shininess=20.0 + i), model=model,
        )  # fmt: skip
        scene.add(node)
        if i == 1:  # a textured plane between the spheres in drawable order
            scene.add(
                shade.Node(
                    "p0", plane, translate=(ox - 2.0, oy - 2.6, oz), material=shade.Material(texture=texture)
                )
            )
    scene.add(
        shade.Node("p1", plane, translate=(ox + 2.0, oy - 2.6, oz), material=shade.Material(texture=texture))
    )
    scene.add(shade.Node("behind", sphere, translate=(ox - 3.3, oy - 1.1, oz - 1.5)))
    for i in range(2 * glow):  # Phong with ke: its instanced variant hands ke on (the others' leave it out)
        glow = shade.Material(diffuse=(0.3, 0.6, 0.3 * i), emissive=(0.2, 0.1, 0.0), shininess=8.0)
        scene.add(shade.Node(f"glow{i}", sphere, translate=(ox + 1.1 + 2.2 * i, oy + 2.2, oz - 2.0),
                             material=glow, model="phong"))  # fmt: skip
    return scene


def _display(renderer: Renderer, scene):
    target = new_target(renderer.device, SIZE, 1, display=True, srgb=True).read_in_frame()
    stats = renderer.render(scene, target.target)
    return stats, target.read_display()


@pytest.mark.parametrize("offset", [(0.0, 0.0, 0.0), (1e7, -3e6, 2e7)], ids=["origin", "far"])
def test_instanced_frames_equal_the_per_node_frames_byte_for_byte(offset):
    """Both instanced inputs: the blocks read as packed instance attributes (native) and loaded from
    storage (the web page's)."""
    scene = _scene(offset, glow=True)
    device = get_renderer().device
    per_node = Renderer(device, instancing=False, bundles=False)
    s0, image0 = _display(per_node, scene)
    assert s0.instanced_draws == 0 and s0.draw_calls == s0.draws == len(scene.drawables())
    array0 = render_array(scene, SIZE, renderer=per_node).tobytes()
    outputs0 = render_outputs(scene, SIZE, renderer=per_node)
    for attributes in (True, False):
        instanced = Renderer(device, instance_attributes=attributes)
        s1, image1 = _display(instanced, scene)
        # Batches: phong, flat, gouraud sphere in two colours (one key each: colours are instance data),
        # the mirrored phong sphere, the default-material sphere (other constants), the two planes.
        assert s1.draws == s0.draws and s1.instanced_draws >= 3 and s1.draw_calls < s0.draw_calls
        assert image0.tobytes() == image1.tobytes()
        # Phong's instanced draws with and without the emissive varying (the key's HAS_EMISSIVE) both
        # ran, and reading instance attributes, the planes' (one material) from the group's one block.
        names = {k.variant.name for k in instanced.pipelines._pipelines if k.variant.instanced}
        tail = "/attributes" * attributes
        expected = {f"phong/perspective/instanced{tail}", f"phong/perspective/instanced{tail}/no-emissive"}
        if attributes:
            expected.add("phong/perspective/textured/instanced/attributes/shared-material")
        assert names >= expected
        assert array0 == render_array(scene, SIZE, renderer=instanced).tobytes()
        outputs1 = render_outputs(scene, SIZE, renderer=instanced)
        for name in ("color", "depth", "normal", "id"):
            assert outputs0[name].tobytes() == outputs1[name].tobytes(), name
        # Every node's id is in the instanced id output (the per-node path's ids: test_outputs).
        assert set(np.unique(outputs1["id"])) == {-1, *range(len(scene.drawables()))}


def test_members_with_one_material_read_the_groups_block_until_one_differs():
    """Six Phong spheres with equal materials (six Material objects): one instanced draw reading the
    group's one Material block; one sphere recoloured: the draw hands the materials on per instance
    again; coloured back: one block again — each frame the per-node frame's bytes."""
    scene = shade.Scene(camera=shade.Camera(eye=(0.0, 0.0, 9.0), near=1.0, far=30.0))
    sphere = build_shape("icosphere", {"subdivisions": 2})
    for i in range(6):
        material = shade.Material(diffuse=(0.2, 0.5, 0.9), specular=(0.4, 0.4, 0.4), shininess=12.0)
        scene.add(shade.Node(f"s{i}", sphere, translate=((i % 3) * 2.2 - 2.2, (i // 3) * 2.2 - 1.1, 0.0),
                             material=material, model="phong"))  # fmt: skip
    device = get_renderer().device
    renderer, reference = Renderer(device), Renderer(device, instancing=False)

    def drawn() -> str:
        (group,) = renderer.instances._groups.values()
        return "shared" if group.shared else "per instance"

    for diffuse, how in (
        ((0.2, 0.5, 0.9), "shared"),
        ((0.9, 0.1, 0.1), "per instance"),
        ((0.2, 0.5, 0.9), "shared"),
    ):
        scene.roots[4].material.diffuse = diffuse
        stats, image = _display(renderer, scene)
        assert stats.instanced_draws == 1 and drawn() == how
        assert image.tobytes() == _display(reference, scene)[1].tobytes()
    names = {k.variant.name for k in renderer.pipelines._pipelines}
    assert names == {
        "phong/perspective/instanced/attributes/shared-material",
        "phong/perspective/instanced/attributes/no-emissive",
    }
    static, _ = _display(renderer, scene)
    assert (static.uniform_writes, static.uniform_bytes) == (0, 0)


def test_one_moved_node_rewrites_one_instance_block_and_a_culled_one_is_not_drawn():
    scene = _scene()
    device = get_renderer().device
    renderer, reference = Renderer(device), Renderer(device, instancing=False)
    _display(renderer, scene)
    static, _ = _display(renderer, scene)
    assert (static.uniform_writes, static.uniform_bytes) == (0, 0)
    node = scene.drawables()[0][0]
    node.translate = (node.translate[0], node.translate[1] + 0.25, node.translate[2])
    moved, image = _display(renderer, scene)
    assert (moved.uniform_writes, moved.uniform_bytes) == (1, INSTANCE_BYTES)
    assert image.tobytes() == _display(reference, scene)[1].tobytes()
    node.translate = (100.0, 0.0, 0.0)  # out of view: the cull pass leaves it out of its draw
    culled, image = _display(renderer, scene)
    assert (culled.culled, culled.gpu_tested) == (0, 10) and renderer.gpu_visible() == 9
    assert image.tobytes() == _display(reference, scene)[1].tobytes()
    # Culled on the CPU instead, the group's member list is rewritten without it.
    cpu = Renderer(device, gpu_cull=False)
    stats, image = _display(cpu, scene)
    assert (stats.culled, stats.gpu_tested, stats.instanced_nodes) == (1, 0, 9)
    assert image.tobytes() == _display(reference, scene)[1].tobytes()


def test_the_cull_pass_keeps_exactly_the_nodes_the_cpu_test_keeps_in_their_order():
    """300 spheres scattered in and around the frustum (many across its planes): the members the GPU
    compacts are the CPU's visible ones (frame.py's float64 test), in drawable order."""
    rng = np.random.default_rng(7)
    scene = shade.Scene(camera=shade.Camera(eye=(0.0, 0.0, 10.0), near=1.0, far=25.0))
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i, (x, y, z) in enumerate(rng.uniform((-14, -11, -22), (14, 11, 12), (300, 3))):
        scene.add(shade.Node(f"n{i}", mesh, translate=(x, y, z), scale=(0.5, 0.5, 0.5)))
    renderer = Renderer(get_renderer().device)
    stats, _ = _display(renderer, scene)
    (group,) = renderer._last_cull_groups
    memos = [renderer._node_memo[id(node)] for node, _ in scene.drawables()]
    frame = renderer._slots[0].memo
    expected = [i for i, m in enumerate(memos) if renderer._visible(m, frame.origin, frame.planes)]
    assert 30 < len(expected) < 270 and stats.gpu_tested == 300
    assert renderer.gpu_visible() == len(expected)
    members = np.frombuffer(renderer.device.queue.read_buffer(group.members), dtype=np.uint32)
    assert members[: len(expected)].tolist() == expected


def test_the_gpu_skips_the_culled_instances():
    """Pipeline statistics: 9 spheres in view and 40 beside it cost the vertex shader, the clipper and
    the fragment shader exactly what the 9 alone cost, and change no pixel."""
    from renderer.gpu.statistics import PipelineStatistics, supported
    from renderer.measure.nodes_bench import grid_scene

    device = get_renderer().device
    if not supported(device):
        pytest.skip("the adapter has no pipeline-statistics queries")
    counts, images = [], []
    for scene in (grid_scene(9), grid_scene(9, 40)):
        statistics = PipelineStatistics(device)
        target = new_target(device, SIZE, 1, display=True, srgb=True).read_in_frame()
        stats = Renderer(device).render(scene, target.target, model="phong", statistics=statistics)
        counts.append(statistics.read())
        images.append(target.read_display())
        assert stats.instanced_draws == 1 and stats.gpu_tested == len(scene.drawables())
    assert counts[0] == counts[1] and counts[0]["vertex-shader-invocations"] > 0
    assert images[0].tobytes() == images[1].tobytes()


def test_a_group_past_the_storage_buffer_limit_is_drawn_node_by_node(monkeypatch):
    scene = _scene()
    device = get_renderer().device
    renderer = Renderer(device)
    monkeypatch.setattr(renderer.instances, "max_instances", 2)  # as if a binding held two instances
    stats, image = _display(renderer, scene)
    assert stats.instanced_nodes == 2 * stats.instanced_draws  # only the two-member groups
    assert stats.draw_calls > stats.instanced_draws and stats.draws == len(scene.drawables())
    assert image.tobytes() == _display(Renderer(device, instancing=False), scene)[1].tobytes()


def test_a_render_bundle_is_recorded_once_and_replayed_while_the_draws_stay():
    scene = _scene()
    device = get_renderer().device
    renderer, direct = Renderer(device), Renderer(device, bundles=False, instancing=False)
    target = new_target(device, SIZE, 1, display=True, srgb=True).read_in_frame()
    images = []
    for _ in range(3):  # static frames: one recording, then replays
        renderer.render(scene, target.target)
        images.append(target.read_display())
    assert renderer.bundles.recorded == 1
    node = scene.drawables()[0][0]  # s0, a Phong sphere of shininess 20
    node.material.shininess = 64.0  # an instance block changes, not the draw list
    renderer.render(scene, target.target)
    images.append(target.read_display())
    assert renderer.bundles.recorded == 1
    node.model = "gouraud"  # another pipeline for that node: the draws change
    renderer.render(scene, target.target)
    images.append(target.read_display())
    assert renderer.bundles.recorded == 2
    references = []
    for shininess, model in ((20.0, "phong"), (64.0, "phong"), (64.0, "gouraud")):
        node.material.shininess, node.model = shininess, model
        references.append(_display(direct, scene)[1].tobytes())
    assert len(set(references)) == 3  # each change shows
    assert [i.tobytes() for i in images] == [references[0]] * 3 + references[1:]


def test_many_instance_blocks_packed_at_once_are_the_bytes_of_one_by_one():
    """An instanced draw's blocks are packed as stacked arrays (uniforms.pack_instances): the bytes of
    pack_instance node by node — rotations, mirrors, non-uniform scales, 1e7 translations, any material."""
    from renderer.errors import ShadeError
    from renderer.scene import transforms
    from renderer.shading import uniforms

    rng = np.random.default_rng(11)
    worlds, materials, centres, radii = [], [], [], []
    for _ in range(40):
        world = transforms.translate(rng.uniform(-1e7, 1e7, 3)) @ transforms.rotate_xyz(
            rng.uniform(-180, 180, 3)
        )
        worlds.append(world @ np.diag([*rng.uniform(0.1, 3.0, 3) * rng.choice([-1, 1], 3), 1.0]))
        materials.append(
            shade.Material(diffuse=tuple(rng.uniform(0, 1, 3)), shininess=float(rng.uniform(1, 90)))
        )
        centres.append(rng.uniform(-1e7, 1e7, 3))
        radii.append(float(rng.uniform(0.1, 5)))
    for relative in (True, False):
        one_by_one = b"".join(
            uniforms.pack_instance(w, m, i, (c, r), relative).tobytes()
            for i, (w, m, c, r) in enumerate(zip(worlds, materials, centres, radii, strict=True))
        )
        at_once = uniforms.pack_instances(worlds, materials, range(40), centres, radii, relative)
        assert at_once.tobytes() == one_by_one
    worlds[5] = np.diag([1.0, 0.0, 1.0, 1.0])
    with pytest.raises(ShadeError, match="transform is singular"):
        uniforms.pack_instances(worlds, materials, range(40), centres, radii)


def test_framestats_gives_the_cull_pass_count_a_frame_later_without_waiting():
    """A frame reports what the cull pass kept in the frame before (read back without waiting: the
    previous frame's readback has finished it); the count follows the camera, one frame behind, and
    equals the CPU's float64 test of the same nodes. Frames drawn without any readback in between wait
    for no count (each reports an earlier frame's, or none yet) and keep at most DEPTH buffers in flight."""
    from renderer.gpu import later_count

    rng = np.random.default_rng(11)
    scene = shade.Scene(camera=shade.Camera(eye=(0.0, 0.0, 10.0), near=1.0, far=25.0))
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i, (x, y, z) in enumerate(rng.uniform((-14, -11, -22), (14, 11, 12), (120, 3))):
        scene.add(shade.Node(f"n{i}", mesh, translate=(x, y, z), scale=(0.5, 0.5, 0.5)))
    renderer = Renderer(get_renderer().device)

    def cpu_visible() -> int:
        memos = [renderer._node_memo[id(node)] for node, _ in scene.drawables()]
        frame = renderer._slots[0].memo
        return sum(renderer._visible(m, frame.origin, frame.planes) for m in memos)

    first, _ = _display(renderer, scene)
    assert first.gpu_tested == 120 and first.gpu_visible_before is None
    counts = [cpu_visible()]
    for eye in [(4.0, 0.0, 10.0), (-6.0, 3.0, 6.0), (0.0, 0.0, 10.0)]:
        scene.camera = shade.Camera(eye=eye, near=1.0, far=25.0)
        stats, _ = _display(renderer, scene)
        assert (stats.gpu_visible_before, stats.gpu_visible_lag) == (counts[-1], 1)
        counts.append(cpu_visible())
    assert len(set(counts)) >= 3  # the camera moves change the count: the one reported is that frame's
    assert renderer.gpu_visible() == counts[-1]
    # Without a readback between frames: each count reported is the one of the frame it names.
    target = new_target(renderer.device, SIZE, 1, display=True, srgb=True)
    for _ in range(8):
        stats = renderer.render(scene, target.target)
        assert stats.gpu_visible_before in (None, counts[-1]) and stats.gpu_visible_lag >= 1
    assert len(renderer._later._flights) <= later_count.DEPTH
