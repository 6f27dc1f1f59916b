"""BOUNDED_REACH: where the renderer has bounded every V and L of a node's fragments, Phong's fragment
stage normalises them without the prescale. The bound is checked against scenes that break it (a light
inside the node, a scene far out, a tiny direction, a node moved), and the image against the prescaled
path and the float64 oracle."""

import numpy as np
import pytest

from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen import Offscreen
from renderer.gpu.offscreen_render import get_renderer
from renderer.oracle.images import clip_corners, edge_distance, float64_images
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene
from renderer.shading.specialize import LONGEST, frame_reach, reach_constants

SIZE = (96, 96)


def _scene(light=(3.0, 3.0, 3.0)) -> Scene:
    """The bench's workload: a unit icosphere at the origin, the eye at 3.2, one point light."""
    scene = Scene(camera=Camera(eye=(0.0, 0.0, 3.2)), lights=[PointLight(light)])
    scene.add(Node("ball", build_shape("icosphere", {"subdivisions": 3})))
    return scene


def _bounded(scene: Scene, centre=(0.0, 0.0, 0.0), radius=1.0) -> float:
    return reach_constants(frame_reach(scene), centre, radius)["BOUNDED_REACH"]


def test_reach_is_bounded_only_where_every_length_is():
    assert _bounded(_scene()) == 1.0
    assert _bounded(_scene(light=(0.2, 0.0, 0.0))) == 0.0  # the light inside the ball: L may be 0
    far = 10 * LONGEST
    assert _bounded(_scene(light=(far, 0.0, 0.0))) == 0.0  # |L|² would overflow
    assert _bounded(_scene(), radius=far) == 0.0  # |V| up to 1e12
    tiny = _scene()
    tiny.lights = [DirectionalLight((1e-20, 0.0, -1e-20))]
    assert _bounded(tiny) == 0.0
    tiny.lights = [DirectionalLight((0.3, -1.0, -0.5))]
    assert _bounded(tiny) == 1.0
    # A camera-space light is placed in the world first: (0, 0, 0) in camera space is the eye.
    rig = _scene()
    rig.lights = [PointLight((0.0, 0.0, 0.0), space="camera")]
    assert _bounded(rig) == 1.0
    assert _bounded(rig, centre=rig.camera.eye) == 0.0


@pytest.fixture(scope="module")
def device():
    return get_renderer().device


def _draw(renderer, scene, model=ShadingModel.PHONG):
    target = Offscreen(renderer.device, SIZE)
    stats = renderer.render(scene, target.target, model=model)
    return dict(stats.pipeline_keys[0].constants), target.read()


def test_a_node_moved_next_to_its_light_leaves_the_bounded_path(device):
    renderer = Renderer(device)
    scene = _scene(light=(0.0, 0.0, -2.0))  # behind the ball, 1 from its surface
    constants, _ = _draw(renderer, scene)
    assert constants["BOUNDED_REACH"] == 1.0
    scene.roots[0].translate = (0.0, 0.0, -1.5)  # the light is now inside the ball's bounding sphere
    constants, _ = _draw(renderer, scene)
    assert constants["BOUNDED_REACH"] == 0.0
    scene.roots[0].translate = (0.0, 0.0, 0.0)
    constants, _ = _draw(renderer, scene)
    assert constants["BOUNDED_REACH"] == 1.0
    scene.lights[0].position = (0.1, 0.0, 0.0)  # the light moved inside instead
    constants, _ = _draw(renderer, scene)
    assert constants["BOUNDED_REACH"] == 0.0


def _interior_error(scene, image) -> float:
    """Worst error against the float64 oracle over covered pixels more than a pixel from any edge."""
    exact, raster = float64_images(scene, SIZE)
    rows, cols = np.nonzero(raster.tri >= 0)
    far = edge_distance(clip_corners(scene, SIZE), SIZE, np.stack([rows, cols], axis=1)) > 1.0
    rows, cols = rows[far], cols[far]
    return float(np.abs(image[rows, cols, :3] - exact["phong"][rows, cols]).max())


def test_bounded_path_draws_the_prescaled_picture_within_float32_rounding(device):
    scene = _scene()
    bounded, image = _draw(Renderer(device), scene)
    _, prescaled = _draw(Renderer(device, skip_terms=False), scene)
    assert bounded["BOUNDED_REACH"] == 1.0
    assert ((image[..., 3] > 0) == (prescaled[..., 3] > 0)).all() and (image[..., 3] > 0).sum() > 2000
    # The last bits of V and L only, raised to the shininess 32 in the highlight.
    assert np.abs(image - prescaled).max() <= 5e-6
    # Against the float64 equation the bounded path is as close as the prescaled one (both ~3e-6 here).
    assert _interior_error(scene, image) <= 1e-5
    assert _interior_error(scene, prescaled) <= 1e-5
