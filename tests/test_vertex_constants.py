"""The vertex stage's exact specialisations (renderer/shading/specialize.py, vertex_constants):
IDENTITY_LINEAR skips the products by a linear part and normal matrix that are the identity, and
FINITE_NORMALS the finiteness test of world normals that cannot overflow. Where they are set, every
output must equal the general path's byte for byte; where the reasons do not hold (a rotation, a −0 or
subnormal coordinate, a scale that could overflow the normals, a singular matrix) they stay off."""

import numpy as np
import pytest

import renderer as shade
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen_render import get_renderer, new_target, render_array, render_outputs
from renderer.scene.meshes import Mesh, build_shape
from renderer.shading import specialize

SIZE = (96, 72)


def _world(translate=(0.0, 0.0, 0.0), linear=None) -> np.ndarray:
    world = np.eye(4)
    if linear is not None:
        world[:3, :3] = linear
    world[:3, 3] = translate
    return world


def _ball() -> Mesh:
    return build_shape("icosphere", {"subdivisions": 2})


def test_identity_linear_needs_an_identity_matrix_and_plain_float32_coordinates():
    ball = _ball()
    assert specialize.vertex_constants(_world((1e7, -2.0, 3.5)), ball) == {
        "IDENTITY_LINEAR": 1.0,
        "FINITE_NORMALS": 1.0,
    }
    turned = _world(linear=[[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert specialize.vertex_constants(turned, ball)["IDENTITY_LINEAR"] == 0.0
    nearly = _world(linear=np.diag([1.0, 1.0, 1.0 + 1e-12]))  # 1 in float32, but not exactly 1
    assert specialize.vertex_constants(nearly, ball)["IDENTITY_LINEAR"] == 0.0
    # A −0 coordinate (or one that becomes −0 in float32), or a subnormal one: 1·(−0) + 0·y may be +0.
    for bad in (-0.0, -1e-50, 1e-40):
        positions = ball.positions.copy()
        positions[5, 1] = bad
        mesh = Mesh(positions, ball.normals, ball.faces)
        assert not mesh.float32_facts.plain
        assert specialize.vertex_constants(_world(), mesh)["IDENTITY_LINEAR"] == 0.0
    normals = ball.normals.copy()
    normals[0] = (-0.0, 1.0, 0.0)
    assert specialize.vertex_constants(_world(), Mesh(ball.positions, normals, ball.faces)) == {
        "IDENTITY_LINEAR": 0.0,
        "FINITE_NORMALS": 1.0,
    }


def test_finite_normals_need_room_below_the_float32_range():
    ball = _ball()
    squashed = _world(linear=np.diag([1.0, 1.0, 1e-36]))  # the normal matrix scales z by 1e36
    assert specialize.vertex_constants(squashed, ball)["FINITE_NORMALS"] == 1.0
    flattened = _world(linear=np.diag([1e-20, 1e-20, 1.0]))  # cofactors up to 1e-20 over det 1e-40
    assert specialize.vertex_constants(flattened, ball)["FINITE_NORMALS"] == 1.0
    assert specialize.vertex_constants(_world(linear=np.diag([1.0, 1.0, 1e-39])), ball)["FINITE_NORMALS"] == 0
    singular = _world(linear=np.diag([1.0, 1.0, 0.0]))
    assert specialize.vertex_constants(singular, ball) == {"IDENTITY_LINEAR": 0.0, "FINITE_NORMALS": 0.0}
    huge = ball.normals * 1e38  # finite float64, ±inf in float32
    assert (
        specialize.vertex_constants(_world(), Mesh(ball.positions, huge, ball.faces))["FINITE_NORMALS"] == 0
    )


def test_the_facts_are_worked_out_again_when_an_array_is_replaced():
    ball = _ball()
    assert ball.float32_facts.plain and ball.float32_facts.largest_normal == pytest.approx(1.0)
    positions = ball.positions.copy()
    positions[0, 0] = -0.0
    ball.positions = positions
    assert not ball.float32_facts.plain


def _scene() -> shade.Scene:
    """Phong and Gouraud spheres translated only (both constants on), one rotated and one scaled (on
    for FINITE_NORMALS only), a grid of four translated copies (one instanced draw), and a flat one."""
    scene = shade.Scene(
        camera=shade.Camera(eye=(0.3, 1.0, 9.0), target=(0.0, 0.0, 0.0), near=1.0, far=30.0),
        lights=[shade.PointLight(position=(3.0, 4.0, 6.0))],
    )
    ball = _ball()
    places = [(-3.0, 1.2, 0.0), (-1.0, 1.2, 0.0), (1.0, 1.2, 0.0), (3.0, 1.2, 0.0)]
    for i, place in enumerate(places):
        scene.add(shade.Node(f"grid{i}", ball, translate=place, model="phong"))
    scene.add(shade.Node("gouraud", ball, translate=(-3.0, -1.2, 0.0), model="gouraud"))
    scene.add(
        shade.Node("turned", ball, translate=(-1.0, -1.2, 0.0), rotate=(20.0, 35.0, 0.0), model="phong")
    )
    scene.add(shade.Node("scaled", ball, translate=(1.0, -1.2, 0.0), scale=(1.0, 0.6, 1.3), model="gouraud"))
    scene.add(shade.Node("flat", ball, translate=(3.0, -1.2, 0.0), model="flat"))
    return scene


def _off(world, mesh):
    return {"IDENTITY_LINEAR": 0.0, "FINITE_NORMALS": 0.0}


def _display(renderer, scene):
    target = new_target(renderer.device, SIZE, 1, display=True, srgb=True).read_in_frame()
    stats = renderer.render(scene, target.target)
    return stats, target.read_display()


def test_specialised_vertex_stages_draw_every_output_unchanged(monkeypatch):
    scene = _scene()
    device = get_renderer().device
    special = Renderer(device)
    stats, display = _display(special, scene)
    constants = [dict(key.constants) for key in stats.pipeline_keys]
    assert stats.instanced_draws >= 1
    assert {c.get("IDENTITY_LINEAR") for c in constants} == {None, 0.0, 1.0}  # None: flat's pipeline
    assert {c.get("FINITE_NORMALS") for c in constants} == {None, 1.0}
    floats = render_array(scene, SIZE, renderer=special)
    outputs = render_outputs(scene, SIZE, renderer=special)
    monkeypatch.setattr(specialize, "vertex_constants", _off)
    general = Renderer(device)
    stats, display0 = _display(general, scene)
    assert {dict(key.constants).get("IDENTITY_LINEAR") for key in stats.pipeline_keys} == {None, 0.0}
    np.testing.assert_array_equal(display, display0)
    np.testing.assert_array_equal(floats, render_array(scene, SIZE, renderer=general))
    outputs0 = render_outputs(scene, SIZE, renderer=general)
    for name in ("color", "depth", "normal", "id"):
        assert outputs[name].tobytes() == outputs0[name].tobytes(), name


def test_many_nodes_at_once_get_the_values_one_node_gets():
    """``vertex_flags`` (the first frame of many copies) against ``vertex_constants`` one by one, over
    matrices that reach every branch: the identity, rotations, scales near the room's edge, singular and
    ill-conditioned ones, and a mesh with a −0 coordinate."""
    rng = np.random.default_rng(5)
    ball = _ball()
    positions = ball.positions.copy()
    positions[0, 0] = -0.0
    signed = Mesh(positions, ball.normals, ball.faces)
    linear = [np.eye(3), np.diag([1.0, 1.0, 1e-36]), np.diag([1.0, 1.0, 1e-39]), np.diag([1.0, 1.0, 0.0])]
    linear += [np.diag([1e-20, 1e-20, 1.0]), np.array([[1.0, 1.0, 0.0], [1.0, 1.0 + 1e-12, 0.0], [0, 0, 1]])]
    linear += list(rng.normal(size=(20, 3, 3)) * 10.0 ** rng.integers(-30, 30, size=(20, 1, 1)))
    meshes = [ball, signed] * (len(linear) // 2)
    worlds = [_world(linear=m) for m in linear]
    one_by_one = [specialize.vertex_constants(w, mesh) for w, mesh in zip(worlds, meshes, strict=True)]
    at_once = specialize.vertex_flags(np.stack(linear), [mesh.float32_facts for mesh in meshes])
    assert at_once == one_by_one
    assert {c["IDENTITY_LINEAR"] for c in at_once} == {0.0, 1.0}
    assert {c["FINITE_NORMALS"] for c in at_once} == {0.0, 1.0}
