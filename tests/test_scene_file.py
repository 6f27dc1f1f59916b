"""Scene files: the documented keys load, hierarchies compose, and every mistake is named (no GPU)."""

import textwrap

import numpy as np
import pytest

from renderer.errors import ShadeError
from renderer.io.scene_file import load_default_scene, load_scene_file, parse_size
from renderer.scene import transforms
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import ShadingModel

FULL = """
size = [320, 200]
model = "gouraud"
background = [0.1, 0.2, 0.3]
[camera]
eye = [0.0, 1.0, 5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y = 45.0
near = 0.2
far = 50.0
[ambient]
color = [0.1, 0.1, 0.1]
[[lights]]
type = "point"
position = [3.0, 3.0, 3.0]
color = [1.0, 1.0, 1.0]
attenuation = [1.0, 0.1, 0.01]
[[lights]]
type = "directional"
direction = [0.0, -1.0, 0.0]
[[nodes]]
name = "base"
mesh = { shape = "torus", major_segments = 24, minor_segments = 12, normals = "averaged" }
translate = [1.0, 0.0, 0.0]
rotate = [0.0, 90.0, 0.0]
scale = [2.0, 2.0, 2.0]
[nodes.material]
emissive = [0.0, 0.0, 0.0]
ambient = [1.0, 1.0, 1.0]
diffuse = [0.7, 0.3, 0.2]
specular = [0.5, 0.5, 0.5]
shininess = 32.0
[[nodes]]
name = "child"
parent = "base"
model = "flat"
mesh = { shape = "icosphere", subdivisions = 1 }
translate = [0.0, 1.0, 0.0]
"""


def _write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_full_scene_loads(tmp_path):
    scene = load_scene_file(_write(tmp_path, FULL))
    assert scene.size == (320, 200) and scene.model is ShadingModel.GOURAUD
    assert isinstance(scene.lights[0], PointLight) and isinstance(scene.lights[1], DirectionalLight)
    assert scene.lights[0].attenuation == (1.0, 0.1, 0.01)
    (base, base_world), (child, child_world) = scene.drawables()
    assert child.parent is base and child.model is ShadingModel.FLAT
    assert base.mesh.triangle_count == 2 * 24 * 12
    # World transform = parent's world × own local: the child's origin is the parent's (0, 1, 0).
    expected = base_world @ np.append([0.0, 1.0, 0.0], 1.0)
    np.testing.assert_allclose(child_world @ [0, 0, 0, 1.0], expected)
    np.testing.assert_allclose(expected[:3], [1.0, 2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(base_world, transforms.trs((1, 0, 0), (0, 90, 0), (2, 2, 2)))


def test_default_scene_mixes_the_three_models():
    scene = load_default_scene()
    assert {n.model for n, _ in scene.drawables()} >= {
        ShadingModel.FLAT,
        ShadingModel.GOURAUD,
        ShadingModel.PHONG,
    }


def test_mesh_paths_are_relative_to_the_scene_file(tmp_path):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    scene = load_scene_file(
        _write(sub, '[[nodes]]\nmesh = "tri.obj"\n[[lights]]\ndirection = [0,0,-1]\ntype = "directional"\n')
    )
    assert scene.drawables()[0][0].mesh.triangle_count == 1


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('[[nodes]]\nname = "a"\nmesh = { shape = "cube" }\n[nodes.material]\nshinyness = 3\n',
         r"nodes\[0\]\.material\.shinyness: unknown key"),
        ("colour = [1, 1, 1]\n", "colour: unknown key"),
        ('[camera]\nfov_y = "wide"\n', r"camera\.fov_y: expected a finite number"),
        ("[camera]\neye = [1, 2]\n", r"camera\.eye: expected 3 finite numbers"),
        ('model = "toon"\n', "model: must be one of flat, gouraud, phong"),
        ('[[nodes]]\nmesh = { shape = "teapot" }\n', r"nodes\[0\]\.mesh\.shape: must be one of"),
        ('[[nodes]]\nmesh = { shape = "cube", sides = 3 }\n', r"nodes\[0\]\.mesh\.sides: unknown key"),
        ('[[nodes]]\nmesh = { shape = "icosphere", subdivisions = 100000 }\n',
         "subdivisions = 100000 is more than 12"),
        ('[[nodes]]\nmesh = { shape = "torus", normals = "area", crease = 500 }\n',
         r"crease must be in \(0, 180\]"),
        ('[[nodes]]\nmesh = "missing.obj"\n', r"nodes\[0\]\.mesh: .*missing.obj: no such file"),
        ('[[nodes]]\nname = "a"\nparent = "b"\n[[nodes]]\nname = "b"\nparent = "a"\n', "parent cycle"),
        ('[[nodes]]\nname = "a"\nparent = "zz"\n', r"nodes\[0\]\.parent: no node named 'zz'"),
        ('[[nodes]]\nname = "a"\n[[nodes]]\nname = "a"\n', "duplicate node name"),
        ("[[lights]]\ntype = 'point'\n", r"lights\[0\]\.position: expected 3 finite numbers"),
        ("[[lights]]\ntype = 'spot'\nposition = [0, 0, 0]\n", r"lights\[0\]\.type: must be one of"),
        ("[[lights]]\nposition = [0,0,0]\nattenuation = [0, 0, 0]\n", "not all 0"),
        ('[[nodes]]\nmesh = { shape = "cube" }\n[nodes.material]\nshininess = -1\n', "at least 0"),
        ('[[nodes]]\nmesh = { shape = "cube" }\nscale = [1, 0, 1]\n', "node 'node0': transform is singular"),
        ("size = [0, 10]\n", "size: .*out of range"),
        ("[camera]\neye = [0, 0, 0]\ntarget = [0, 0, 0]\n", "eye and target are the same point"),
        ("this is = not toml [\n", r"TOML syntax error: .*line 1"),
        ("[[lights]]\n" * 9 + "direction = [0, 0, -1]\ntype = 'directional'\n", None),
    ],
)  # fmt: skip
def test_mistakes_are_named(tmp_path, text, message):
    if message is None:  # nine lights: more than the uniform block holds
        lights = "".join("[[lights]]\ntype = 'directional'\ndirection = [0, 0, -1]\n" for _ in range(9))
        text, message = lights, "9 lights; at most 8"
    with pytest.raises(ShadeError, match=message):
        load_scene_file(_write(tmp_path, text))


@pytest.mark.parametrize("text", ["0x0", "100000x100000", "12", "axb", "-5x5"])
def test_bad_sizes(text):
    with pytest.raises(ShadeError):
        parse_size(text)


def test_good_size():
    assert parse_size("640x480") == (640, 480)


def test_keys_left_out_take_the_dataclasses_defaults():
    from pathlib import Path

    from renderer.io.scene_file import scene_from_dict
    from renderer.scene.camera import Camera
    from renderer.scene.materials import Material
    from renderer.scene.scene import Node, Scene

    data = {
        "lights": [{"position": [1.0, 2.0, 3.0]}, {"type": "directional", "direction": [0.0, -1.0, 0.0]}],
        "nodes": [{"mesh": {"shape": "cube"}}],
    }
    scene = scene_from_dict(data, origin="test", base=Path("."))
    blank, node = Scene(), scene.roots[0]
    assert scene.camera == Camera() and node.material == Material()
    assert (scene.model, scene.ambient, scene.background) == (blank.model, blank.ambient, blank.background)
    assert scene.lights == [PointLight((1.0, 2.0, 3.0)), DirectionalLight((0.0, -1.0, 0.0))]
    bare = Node("bare")
    assert (node.translate, node.rotate, node.scale) == (bare.translate, bare.rotate, bare.scale)


def test_orbit_zoom_and_pan_keep_every_camera_field_they_do_not_move():
    from dataclasses import fields

    from renderer.scene import orbit
    from renderer.scene.camera import Camera

    cam = Camera(
        eye=(1.0, 2.0, 5.0), target=(0.5, 0.0, 0.0), up=(0.0, 0.0, 1.0), fov_y=27.0, near=0.3, far=70.0
    )
    moved = {"orbit": {"eye"}, "zoom": {"eye", "near", "far", "ortho_height"}, "pan": {"eye", "target"}}
    for name, changed in moved.items():
        out = getattr(orbit, name)(cam, *((0.5,) if name == "zoom" else (10.0, 5.0)))
        for f in fields(Camera):
            same = getattr(out, f.name) == getattr(cam, f.name)
            assert same != (f.name in changed), f"{name} {f.name}"
