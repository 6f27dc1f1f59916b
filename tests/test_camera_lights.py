"""Lights that follow the camera, and a mesh file's default view of its front.

A mesh file is lit by a key and a fill light in camera space (renderer/scene/lights.py ``camera_rig``),
placed in the world for each frame's camera on the CPU (``in_world``); the shaders are unchanged. The
default view looks at the side the file says is its front (``mesh_files.FRONT_RULE``).
"""

import dataclasses
import textwrap

import numpy as np
import pytest
from conftest import MESHES
from PIL import Image

from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import render_array
from renderer.io import mesh_files
from renderer.io.scene_file import load_scene_file, scene_for_mesh
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight, camera_rig, in_world
from renderer.scene.materials import Material
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

LUMA = np.array([0.2126, 0.7152, 0.0722])  # Rec. 709 luminance of linear RGB


def _basis(camera: Camera) -> np.ndarray:
    """Columns right, up, back of the camera, written out from eye/target/up (not through look_at)."""
    eye, target, up = (np.asarray(v, dtype=np.float64) for v in (camera.eye, camera.target, camera.up))
    back = (eye - target) / np.linalg.norm(eye - target)
    right = np.cross(up, back)
    right /= np.linalg.norm(right)
    return np.stack([right, np.cross(back, right), back], axis=1)


def test_camera_space_lights_are_carried_by_the_camera_pose():
    camera = Camera(eye=(3.0, 2.0, -1.0), target=(0.5, 0.0, 0.2), up=(0.0, 1.0, 0.0))
    b = _basis(camera)
    lights = [
        DirectionalLight((0.5, -0.6, -1.0), space="camera"),
        PointLight((1.0, 2.0, 0.5), color=(0.2, 0.4, 0.6), intensity=2.5, space="camera"),
    ]
    d, p = in_world(lights, camera)
    np.testing.assert_allclose(d.direction, b @ [0.5, -0.6, -1.0], atol=1e-14)
    np.testing.assert_allclose(p.position, np.asarray(camera.eye) + b @ [1.0, 2.0, 0.5], atol=1e-14)
    np.testing.assert_allclose(p.color, (0.5, 1.0, 1.5), atol=1e-15)  # intensity folded into Is
    assert (d.space, p.space, p.intensity) == ("world", "world", 1.0)
    assert lights[1].space == "camera"  # the scene's own lights are left as they are
    world = DirectionalLight((0.0, -1.0, 0.0))
    assert in_world([world], camera)[0] is world  # a world light is uploaded exactly as before


def _plane_scene(lights) -> Scene:
    scene = Scene(camera=Camera(eye=(1.5, 1.0, 3.0)), lights=lights, ambient=(0.0, 0.0, 0.0))
    scene.add(Node("sphere", build_shape("icosphere", {"subdivisions": 2}), material=Material()))
    return scene


def test_a_camera_space_light_renders_as_the_world_light_placed_by_hand():
    """Through the GPU: the renderer places camera-space lights itself, as the hand computation does."""
    scene = _plane_scene([PointLight((-1.0, 1.5, 0.5), intensity=0.8, space="camera")])
    b = _basis(scene.camera)
    by_hand = PointLight(tuple(np.asarray(scene.camera.eye) + b @ [-1.0, 1.5, 0.5]), color=(0.8,) * 3)
    a = render_array(scene, (48, 48))
    scene.lights = [by_hand]
    c = render_array(scene, (48, 48))
    assert np.abs(a - c).max() < 1e-6 and a[..., :3].max() > 0.3


def _turntable_luminance(scene: Scene, tmp_path) -> list[float]:
    """Mean linear luminance of the covered pixels of each of 8 ``shade turntable`` frames."""
    from renderer.app.turntable import turntable
    from renderer.scene.textures import srgb_to_linear

    turntable(scene, tmp_path, 8, (64, 64))
    out = []
    for i in range(8):
        rgb = np.asarray(Image.open(tmp_path / f"frame_{i:04d}.png").convert("RGB"), dtype=np.float64) / 255
        covered = rgb.max(axis=2) > 0  # the background is black
        out.append(float((srgb_to_linear(rgb) @ LUMA)[covered].mean()))
    return out


def test_every_turntable_frame_of_a_mesh_file_is_lit(tmp_path):
    means = _turntable_luminance(scene_for_mesh(MESHES / "spot.obj"), tmp_path / "camera")
    assert min(means) >= 0.5 * max(means), np.round(means, 3)
    # The same rig fixed in the world (what a mesh file had before) leaves the far side dark: the test
    # can fail (measured 0.19 of the brightest frame).
    world = scene_for_mesh(MESHES / "spot.obj")
    world.lights = [dataclasses.replace(light, space="world") for light in world.lights]
    means = _turntable_luminance(world, tmp_path / "world")
    assert min(means) < 0.3 * max(means), np.round(means, 3)


def test_the_default_view_looks_at_the_files_front():
    assert mesh_files.front_of(MESHES / "spot.obj") == "-z"  # its face is at its −Z end
    assert mesh_files.front_of(MESHES / "CesiumMilkTruck.glb") == "+z"  # glTF's rule
    for name, front in (("spot.obj", -1.0), ("CesiumMilkTruck.glb", 1.0), ("featuretype.STL", 1.0)):
        scene = scene_for_mesh(MESHES / name)
        eye, target = np.asarray(scene.camera.eye), np.asarray(scene.camera.target)
        assert np.sign(eye[2] - target[2]) == front, name
        assert scene.lights == camera_rig()


def test_spots_default_view_shows_its_face():
    """Spot's face is its pale muzzle and dark eyes: from the front, the muzzle (the texture's pink-brown)
    covers the middle of the picture; from behind, the body's white and black patches do."""
    scene = scene_for_mesh(MESHES / "spot.obj")
    front = render_array(scene, (64, 64))
    from renderer.app.cli.common import apply_camera_options

    args = type("A", (), {"fov": None, "view": (19.3, 15.9), "eye": None, "target": None, "up": None})
    apply_camera_options(scene, args)  # the old default: from +Z, its back
    back = render_array(scene, (64, 64))

    def reddish(image):  # muzzle pixels: red well above blue
        rgb = image[..., :3]
        return int(((rgb[..., 0] > 1.6 * rgb[..., 2]) & (image[..., 3] > 0.5)).sum())

    assert reddish(front) > 4 * max(reddish(back), 1)


@pytest.mark.parametrize(
    ("text", "front"),
    [
        ("# front -z\nv 0 0 0\n", "-z"),
        ("# a comment\n#front: +X\nv 0 0 0\n", "+x"),
        ("# front z\n", "+z"),
        ("# front up\n", "+z"),  # not one of FRONTS: ignored
        ("v 0 0 0\n# the front -z of it\n", "+z"),  # a sentence, not the hint
    ],
)
def test_the_front_hint(tmp_path, text, front):
    path = tmp_path / "m.obj"
    path.write_text(text)
    assert mesh_files.front_of(path) == front


def test_a_ply_says_its_front_in_a_header_comment(tmp_path):
    path = tmp_path / "m.ply"
    path.write_bytes(b"ply\nformat ascii 1.0\ncomment front -x\nelement vertex 0\nend_header\n")
    assert mesh_files.front_of(path) == "-x"


def _scene_text(light: str) -> str:
    return textwrap.dedent(
        f"""
        [camera]
        eye = [0, 0, 3]
        [[lights]]
        {light}
        [[nodes]]
        mesh = {{ shape = "icosphere", subdivisions = 1 }}
        """
    )


def test_scene_files_say_which_space_a_light_is_in(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(_scene_text('type = "directional"\ndirection = [0, 0, -1]\nspace = "camera"'))
    assert load_scene_file(path).lights[0].space == "camera"
    path.write_text(_scene_text("position = [1, 1, 1]\nintensity = 2.5\ncolor = [0.2, 0.2, 0.2]"))
    light = load_scene_file(path).lights[0]
    assert (light.space, light.intensity) == ("world", 2.5)  # world: the default, as before


@pytest.mark.parametrize(
    ("light", "message"),
    [
        ('position = [1, 1, 1]\nspace = "screen"', "lights[0].space: must be one of world, camera"),
        ("position = [1, 1, 1]\nintensity = -1", "lights[0].intensity: must be at least 0.0"),
        ('position = [1, 1, 1]\nintensity = "x"', "lights[0].intensity: expected a finite number"),
        ("position = [1, 1, 1]\ncolor = [1e6, 1, 1]\nintensity = 2", "color × intensity must stay within"),
    ],
)
def test_bad_light_keys_are_named(tmp_path, light, message):
    path = tmp_path / "s.toml"
    path.write_text(_scene_text(light))
    with pytest.raises(ShadeError, match=message.replace("[", r"\[").replace("]", r"\]")) as info:
        load_scene_file(path)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("light", "message"),
    [
        (PointLight((1, 1, 1), space="view"), "lights[0].space: must be one of world, camera; got 'view'"),
        (PointLight((1, 1, 1), intensity=float("nan")), "lights[0].intensity: expected a finite number"),
        (DirectionalLight((0, 0, -1), intensity="2"), "lights[0].intensity: expected a finite number"),
        (DirectionalLight((0, 0, -1), intensity=-0.5), "lights[0].intensity: must be in"),
    ],
)
def test_bad_lights_from_python_are_one_line_errors(light, message):
    scene = _plane_scene([light])
    with pytest.raises(ShadeError) as info:
        scene.validate()
    assert str(info.value).startswith(message) and "\n" not in str(info.value)


def test_intensity_scales_the_light():
    doubled = render_array(
        _plane_scene([PointLight((2.0, 2.0, 3.0), color=(0.2, 0.3, 0.4), intensity=2)]), (32, 32)
    )
    plain = render_array(_plane_scene([PointLight((2.0, 2.0, 3.0), color=(0.4, 0.6, 0.8))]), (32, 32))
    assert np.array_equal(doubled, plain)


def test_the_web_pages_lights_say_their_space():
    from renderer.app.web import page_data

    data = page_data(scene_for_mesh(MESHES / "spot.obj"), (64, 64), "spot")
    assert [light.get("space") for light in data["lights"]] == ["camera", "camera"]
    assert data["lights"][0]["direction"] == [0.5, -0.6, -1.0]  # placed by the page for its camera
    data = page_data(_plane_scene([PointLight((1.0, 1.0, 1.0))]), (64, 64), "plain")
    assert "space" not in data["lights"][0]  # world lights: the page data as before
