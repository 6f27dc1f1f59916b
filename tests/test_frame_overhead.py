"""Less Python per warm frame, proved by counting: what the renderer memoises (camera matrices, frustum
planes, the cull test's norm, uniform packing) is redone when — and only when — a value it depends on
changes, even when the change is made in place; and a frame read back is one submit (no second one for
the copy, no empty one for the mapping)."""

import numpy as np
import pytest

from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen import Offscreen
from renderer.gpu.offscreen_render import get_renderer, render_array
from renderer.scene.camera import Camera
from renderer.scene.lights import PointLight
from renderer.scene.materials import Material
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.shading import uniforms

SIZE = (96, 64)


@pytest.fixture(scope="module")
def device():
    return get_renderer().device


def _scene():
    scene = Scene(camera=Camera(eye=(0.0, 0.3, 3.5)), lights=[PointLight((2.0, 2.0, 2.0))])
    scene.add(Node("ball", build_shape("icosphere", {"subdivisions": 2}), material=Material()))
    return scene


def _draw(renderer, scene, target):
    stats = renderer.render(scene, target.target, model="phong")
    return stats, target.read()


@pytest.mark.parametrize(
    "change, blocks",
    [
        (lambda s: setattr(s.roots[0].material, "diffuse", (0.1, 0.8, 0.2)), {uniforms.MATERIAL.size}),
        (lambda s: setattr(s.roots[0].material, "shininess", 4.0), {uniforms.MATERIAL.size}),
        (lambda s: setattr(s.lights[0], "position", (-2.0, 1.0, 2.0)), {uniforms.LIGHTS.size}),
        (lambda s: setattr(s.lights[0], "color", (0.5, 0.5, 1.0)), {uniforms.LIGHTS.size}),
        (lambda s: setattr(s, "ambient", (0.3, 0.0, 0.0)), {uniforms.LIGHTS.size}),
        # The eye moves: the camera block and the eye-relative light positions, not the node's blocks.
        (lambda s: setattr(s.camera, "eye", (0.5, 0.3, 3.4)), {uniforms.CAMERA.size, uniforms.LIGHTS.size}),
        (lambda s: setattr(s.camera, "fov_y", 30.0), {uniforms.CAMERA.size}),
        (lambda s: setattr(s.camera, "projection", "orthographic"), {uniforms.CAMERA.size}),
        (lambda s: setattr(s.roots[0], "translate", (0.2, 0.0, 0.0)), {uniforms.MODEL.size}),
    ],
)
def test_an_in_place_change_is_seen_and_only_its_blocks_are_written(device, change, blocks):
    renderer, target, scene = Renderer(device), Offscreen(device, SIZE), _scene()
    _draw(renderer, scene, target)
    stats, before = _draw(renderer, scene, target)
    assert stats.uniform_bytes == 0  # warm and static: nothing recomputed, nothing written
    change(scene)
    stats, after = _draw(renderer, scene, target)
    assert stats.uniform_bytes == sum(blocks) and stats.uniform_writes == len(blocks)
    assert not np.array_equal(before, after)
    # The memoised frame equals a fresh renderer's first frame of the changed scene.
    np.testing.assert_array_equal(after, _draw(Renderer(device), scene, target)[1])


def test_culling_follows_an_in_place_camera_turn(device):
    renderer, target, scene = Renderer(device), Offscreen(device, SIZE), _scene()
    assert _draw(renderer, scene, target)[0].culled == 0
    scene.camera.target = (0.0, 0.3, 10.0)  # look away: the ball is behind the camera
    stats, image = _draw(renderer, scene, target)
    assert stats.culled == 1 and stats.draws == 0 and (image[..., 3] == 0).all()


def test_a_node_culled_from_the_start_gets_no_uniform_blocks(device):
    renderer, target, scene = Renderer(device), Offscreen(device, SIZE), _scene()
    scene.camera.target = (0.0, 0.3, 10.0)
    stats, _ = _draw(renderer, scene, target)
    assert stats.culled == 1 and stats.nodes_created == 0
    scene.camera.target = (0.0, 0.0, 0.0)  # turned back: now it is drawn, and written once
    stats, image = _draw(renderer, scene, target)
    assert stats.nodes_created == 1 and (image[..., 3] == 1).sum() > 1000


def test_a_mirror_made_in_place_flips_the_winding(device):
    renderer, target, scene = Renderer(device), Offscreen(device, SIZE), _scene()
    (key,) = _draw(renderer, scene, target)[0].pipeline_keys
    assert key.front_face == "ccw"
    scene.roots[0].scale = (-1.0, 1.0, 1.0)
    stats, image = _draw(renderer, scene, target)
    assert stats.pipeline_keys[0].front_face == "cw" and (image[..., 3] == 1).sum() > 1000


def test_a_frame_read_back_is_one_submit(device, monkeypatch):
    scene = _scene()
    render_array(scene, SIZE)  # pipelines, buffers and the target made
    queue = device.queue
    submits = []
    real = type(queue).submit

    def counting(self, buffers):
        submits.append(len(buffers))
        return real(self, buffers)

    monkeypatch.setattr(type(queue), "submit", counting)
    for _ in range(3):
        image = render_array(scene, SIZE)
    assert submits == [1, 1, 1]  # render pass and copy together; the mapping adds none
    monkeypatch.undo()
    np.testing.assert_array_equal(image, render_array(scene, SIZE))
