"""Change detection by version counters (renderer/scene/versions.py): every public way of changing a scene
moves the clock, arrays cannot be edited behind the renderer's back, a renderer that reuses what did not
change draws exactly what a fresh renderer draws (random mutation sequences, byte for byte), a static frame
collects nothing, and validation runs once until something changes — without letting a bad value through."""

from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from renderer.errors import ShadeError
from renderer.gpu import frame as frame_module
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen import Offscreen
from renderer.gpu.offscreen_render import get_renderer
from renderer.scene import validation, versions
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.scene.textures import Texture
from renderer.shading import uniforms

SIZE = (48, 40)
BALL = build_shape("icosphere", {"subdivisions": 1})
CUBE = build_shape("cube", {})


@pytest.fixture(scope="module")
def device():
    return get_renderer().device


def _scene() -> Scene:
    shared = Material(diffuse=(0.2, 0.6, 0.3))
    scene = Scene(
        camera=Camera(eye=(0.0, 0.5, 6.0)),
        lights=[PointLight((2.0, 2.0, 3.0)), DirectionalLight((0.0, -1.0, -1.0), color=(0.3, 0.3, 0.3))],
    )
    scene.add(Node("a", BALL, translate=(-1.5, 0.0, 0.0), material=shared))
    b = scene.add(Node("b", CUBE, translate=(1.5, 0.0, 0.0), rotate=(10.0, 20.0, 0.0)))
    b.add(Node("b/child", BALL, translate=(0.0, 1.2, 0.0), scale=(0.4, 0.4, 0.4), material=shared))
    scene.add(Node("c", BALL, translate=(0.0, -1.2, 0.0), material=Material(shininess=4.0)))
    return scene


# --- every public path of change moves the clock ------------------------------------------------------

_CHANGES = {
    "node field": lambda s: setattr(s.roots[0], "translate", (0.1, 0.0, 0.0)),
    "node model": lambda s: setattr(s.roots[0], "model", "flat"),
    "material field": lambda s: setattr(s.roots[0].material, "diffuse", (1.0, 0.0, 0.0)),
    "mesh array": lambda s: setattr(s.roots[2].mesh, "positions", s.roots[2].mesh.positions * 0.5),
    "camera field": lambda s: setattr(s.camera, "fov_y", 30.0),
    "light field": lambda s: setattr(s.lights[0], "intensity", 0.5),
    "scene field": lambda s: setattr(s, "background", (0.0, 0.0, 1.0)),
    "roots.append": lambda s: s.roots.append(Node("d", BALL)),
    "roots.pop": lambda s: s.roots.pop(),
    "roots[i] =": lambda s: s.roots.__setitem__(0, Node("e", BALL)),
    "del roots[i]": lambda s: s.roots.__delitem__(0),
    "roots +=": lambda s: s.roots.__iadd__([Node("f", BALL)]),
    "roots.reverse": lambda s: s.roots.reverse(),
    "roots.insert": lambda s: s.roots.insert(0, Node("g", BALL)),
    "roots.remove": lambda s: s.roots.remove(s.roots[0]),
    "roots.clear": lambda s: s.roots.clear(),
    "children.append": lambda s: s.roots[1].children.append(Node("h", BALL)),
    "node.add": lambda s: s.roots[0].add(Node("i", BALL)),
    "lights.append": lambda s: s.lights.append(PointLight((0.0, 3.0, 0.0))),
    "lights[i] =": lambda s: s.lights.__setitem__(0, PointLight((0.0, 3.0, 0.0))),
    "scene.add": lambda s: s.add(Node("j", BALL)),
}


@pytest.mark.parametrize("name", sorted(_CHANGES))
def test_every_public_change_moves_the_clock(name):
    scene = _scene()
    scene.validate()
    before = versions.now()
    _CHANGES[name](scene)
    assert versions.now() > before
    assert versions.changes_since(before)  # and it is in the log a renderer reads


def test_a_texture_change_moves_the_clock():
    texture = Texture(np.zeros((2, 2, 4), np.uint8), "t")
    for change in (lambda: setattr(texture, "wrap", ("clamp-to-edge", "repeat")),
                   lambda: setattr(texture, "texels", np.ones((2, 2, 4), np.uint8))):  # fmt: skip
        before = versions.now()
        change()
        assert versions.changes_since(before)[-1] == (texture, "texture")


def test_arrays_cannot_change_behind_the_renderers_back():
    node = Node("n", BALL)
    translate = np.array([1.0, 2.0, 3.0])
    node.translate = translate  # small: the node keeps a read-only copy, the caller's array is untouched
    translate[0] = 5.0
    assert translate.flags.writeable and tuple(node.translate) == (1.0, 2.0, 3.0)
    with pytest.raises(ValueError, match="read-only"):
        node.translate[0] = 5.0  # the node's own array: editing it in place is refused
    matrix = np.eye(4)  # 16 values: copied too
    node.matrix = matrix
    matrix[0, 3] = 7.0
    assert node.matrix[0, 3] == 0.0 and not node.matrix.flags.writeable
    view = np.eye(8)[:4, :4]  # a view of a larger array: its base could still be written, so a copy
    node.matrix = view
    view.base[0, 3] = 7.0
    assert node.matrix[0, 3] == 0.0
    frozen = node.matrix
    node.matrix = frozen  # read-only already, and nobody can write its base: shared, not copied again
    assert node.matrix is frozen
    positions = np.array(BALL.positions)  # mesh-sized (> versions.SMALL values): frozen in place, not copied
    assert positions.size > versions.SMALL
    mesh = build_shape("icosphere", {"subdivisions": 1})
    mesh.positions = positions
    assert mesh.positions is positions
    with pytest.raises(ValueError, match="read-only"):
        positions[0, 0] = np.nan
    camera = Camera()
    eye = np.array([0.0, 0.0, 5.0])
    camera.eye = eye
    eye[2] = 1.0
    assert camera.eye[2] == 5.0
    with pytest.raises(ValueError, match="read-only"):
        camera.eye[2] = 1.0


# --- reuse draws exactly what a fresh renderer draws ----------------------------------------------------


def _mutations(scene: Scene):
    """(name, function of a random float) per kind of change the property test draws from."""
    a, b, child, c = scene.roots[0], scene.roots[1], scene.roots[1].children[0], scene.roots[2]
    return [
        lambda x: setattr(a, "translate", (x - 1.5, 0.0, 0.0)),
        lambda x: setattr(b, "rotate", (x * 90.0, 20.0, 0.0)),
        lambda x: setattr(child, "scale", (0.3 + x, 0.4, 0.4)),
        lambda x: setattr(a.material, "diffuse", (x, 0.5, 0.2)),  # shared with the child
        lambda x: setattr(c.material, "shininess", 1.0 + 60 * x),
        lambda x: setattr(c, "material", Material(diffuse=(x, x, 0.9))),
        lambda x: setattr(c, "mesh", CUBE if x > 0.5 else BALL),
        lambda x: setattr(c.mesh, "positions", c.mesh.positions * (0.8 + 0.4 * x)),
        lambda x: setattr(scene.camera, "eye", (x, 0.5, 6.0)),
        lambda x: setattr(scene.camera, "target", (0.0, 10 * x - 5, -1.0)),  # culls some
        lambda x: setattr(scene.lights[0], "position", (2.0, 4 * x, 3.0)),
        lambda x: setattr(scene, "ambient", (x / 4, 0.1, 0.1)),
        lambda x: setattr(a, "model", "flat" if x > 0.5 else None),
        lambda x: scene.add(Node(f"new {x}", BALL, translate=(x, 1.5, 0.0))),
        lambda x: len(scene.roots) > 3 and scene.roots.pop(),
        lambda x: b.add(Node(f"child {x}", CUBE, translate=(0.0, -1.0, x), scale=(0.3, 0.3, 0.3))),
        lambda x: setattr(a, "translate", (40.0 * x, 0.0, 0.0)),  # far to the side: culled, then back
        lambda x: None,  # nothing: a static frame between changes
    ]


def _fresh(device, shared_pipelines) -> Renderer:
    """A renderer with no caches but the compiled pipelines (so the test does not compile them again)."""
    with mock.patch.object(frame_module, "Pipelines", lambda device: shared_pipelines):
        return Renderer(device)


@settings(max_examples=20, deadline=None, derandomize=True, database=None)
@given(st.lists(st.tuples(st.integers(0, 17), st.floats(0.0, 1.0)), min_size=1, max_size=6))
def test_random_changes_draw_what_a_fresh_renderer_draws(device, steps):
    scene, kept = _scene(), Renderer(device)
    target = Offscreen(device, SIZE)
    kept.render(scene, target.target)
    for index, x in steps:
        _mutations(scene)[index](x)
        scene.validate()
        stats = kept.render(scene, target.target)
        image = target.read()
        fresh = _fresh(device, kept.pipelines)
        reference = fresh.render(scene, target.target)
        assert image.tobytes() == target.read().tobytes()
        assert (stats.draws, stats.culled, stats.pipeline_keys) == (
            reference.draws, reference.culled, reference.pipeline_keys,
        )  # fmt: skip


# --- what a static frame and a small change cost, counted ----------------------------------------------


@pytest.mark.parametrize("instancing", [True, False])
def test_a_static_frame_collects_nothing_and_k_changed_nodes_cost_k(device, monkeypatch, instancing):
    scene = Scene(camera=Camera(eye=(0.0, 0.0, 30.0)), lights=[PointLight((0.0, 0.0, 30.0))])
    for i in range(50):
        scene.add(Node(f"n{i}", BALL, translate=(i % 10 * 2.5 - 11, i // 10 * 2.5 - 5, 0.0)))
    renderer, target = Renderer(device, instancing=instancing), Offscreen(device, SIZE)
    block = (uniforms.INSTANCE if instancing else uniforms.MODEL).size  # one node's bytes
    renderer.render(scene, target.target)
    walked = []
    real = Renderer._node_memo_for
    monkeypatch.setattr(Renderer, "_node_memo_for", lambda *a: walked.append(1) or real(*a))
    static = renderer.render(scene, target.target)
    assert (static.draws, static.uniform_writes, len(walked)) == (50, 0, 0)  # not one node looked at
    scene.roots[7].translate = (0.5, 0.5, 0.0)
    moved = renderer.render(scene, target.target)
    assert (moved.uniform_writes, moved.uniform_bytes) == (1, block)
    assert (moved.draws, moved.world_matrices, len(walked)) == (50, 1, 1)  # that node alone looked at
    shared = Material(diffuse=(0.1, 0.2, 0.9))
    for i in (3, 4, 5):
        scene.roots[i].material = shared
    renderer.render(scene, target.target)
    walked.clear()
    shared.diffuse = (0.9, 0.2, 0.1)
    recoloured = renderer.render(scene, target.target)
    assert (recoloured.uniform_writes, len(walked)) == (3, 3)  # the material's three nodes
    walked.clear()
    scene.roots[9].translate = (500.0, 0.0, 0.0)  # out of view: culled (on the GPU, in a group)
    gone = renderer.render(scene, target.target)
    image = target.read()
    if instancing:  # the group keeps it and the cull pass drops it: still one block written
        assert (gone.uniform_writes, len(walked), renderer.gpu_visible()) == (1, 1, 49)
    else:  # culled on the CPU: the draw list changes, so the frame is collected whole
        assert (gone.draws, gone.culled) == (49, 1)
    fresh = Renderer(device, instancing=instancing)
    again = fresh.render(scene, target.target)
    assert (again.draws, again.culled, again.draw_calls) == (gone.draws, gone.culled, gone.draw_calls)
    assert image.tobytes() == target.read().tobytes()


# --- validation: once until changed, never weaker -------------------------------------------------------


def test_a_shared_mesh_is_scanned_once_and_a_static_scene_is_not_walked_again(monkeypatch):
    scene = Scene()
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i in range(200):
        scene.add(Node(f"n{i}", mesh, translate=(float(i), 0.0, 0.0)))
    scans, nodes = [], []
    real_scan, real_node = validation.validate, validation.check_material
    monkeypatch.setattr(validation, "validate", lambda *a: scans.append(1) or real_scan(*a))
    monkeypatch.setattr(validation, "check_material", lambda *a: nodes.append(1) or real_node(*a))
    scene.validate()
    assert (len(scans), len(nodes)) == (1, 200)
    scene.validate()
    assert (len(scans), len(nodes)) == (1, 200)  # nothing changed: not walked
    walks = []
    real_walk = Scene._checked_nodes
    monkeypatch.setattr(Scene, "_checked_nodes", lambda self: walks.append(1) or real_walk(self))
    scene.roots[3].material.shininess = 2.0
    scene.roots[5].translate = (5.0, 1.0, 0.0)
    scene.validate()
    assert (len(scans), len(nodes), len(walks)) == (1, 202, 0)  # those two nodes again, no walk
    scene.roots.append(Node("more", mesh))
    scene.validate()
    assert len(walks) == 1  # a change of structure: the whole scene walked (its stamps skip the rest)


@pytest.mark.parametrize(
    "spoil, message",
    [
        (lambda n: setattr(n.mesh, "positions", np.where(n.mesh.positions > 0.5, np.nan, n.mesh.positions)),
         "not finite"),
        (lambda n: setattr(n, "translate", (np.nan, 0.0, 0.0)), "translate"),
        (lambda n: setattr(n.material, "diffuse", (np.inf, 0.0, 0.0)), "diffuse"),
        (lambda n: setattr(n, "scale", (0.0, 1.0, 1.0)), "singular"),
        (lambda n: n.parent.children.append(n), "reached twice"),
    ],
)  # fmt: skip
def test_a_bad_value_set_after_a_first_render_is_still_refused(spoil, message):
    import renderer as shade

    scene = _scene()
    shade.render(scene, SIZE)
    node = scene.roots[1].children[0]
    node.mesh = build_shape("icosphere", {"subdivisions": 1})  # its own mesh, spoiled below
    shade.render(scene, SIZE)
    spoil(node)
    with pytest.raises(ShadeError, match=message):
        shade.render(scene, SIZE)


@pytest.mark.parametrize(
    "spoil, message",
    [
        (lambda n: setattr(n, "scale", (1.0, 0.0, 1.0)), r"node 'n13': transform is singular"),
        (lambda n: setattr(n, "translate", (1e20, 0.0, 0.0)), r"node 'n13': .* beyond the GPU's position"),
    ],
)
def test_many_world_matrices_checked_at_once_name_the_first_bad_node(spoil, message):
    scene = Scene()
    for i in range(40):
        scene.add(Node(f"n{i}", BALL, translate=(float(i), 0.0, 0.0)))
    spoil(scene.roots[13])  # before any validation: all 40 are checked in one batch
    spoil(scene.roots[27])
    with pytest.raises(ShadeError, match=message):
        scene.validate()
