"""The names a pyrender or trimesh user reaches for: textured trimesh objects, ``Mesh.from_arrays``,
``Camera(camera_from_world=…)``, ``PointLight(intensity=…)``, ``render(dtype="uint8")``, the adapter in
``--version`` and ``--timings``, and the small wordings of issue 25. Hostile inputs are one-line errors."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest
from conftest import MESHES, ROOT
from conftest import shade as shade_cli  # shade is the package here
from PIL import Image

import renderer as shade
from renderer.errors import ShadeError
from renderer.scene import normals as normals_module
from renderer.scene.camera import Camera
from renderer.scene.meshes import icosphere


def _one_line(info) -> str:
    text = str(info.value)
    assert "\n" not in text and text
    return text


# --- trimesh objects keep their textures and vertex colours --------------------------------------------


def test_a_textured_trimesh_object_renders_textured_as_the_file_does():
    import trimesh

    from_file = shade.load(MESHES / "spot.obj")
    in_memory = shade.load(trimesh.load(MESHES / "spot.obj"), front="-z")
    material = in_memory.roots[0].material
    assert material.texture is not None and material.texture.size == (1024, 1024)
    assert in_memory.notes == []
    a = shade.render(in_memory, (64, 64))
    b = shade.render(from_file, (64, 64))
    # The same picture but for trimesh's 8-bit copy of Ks (0.3 → 76/255): a highlight's share.
    assert np.abs(a - b).max() < 5e-3
    untextured = shade.render(from_file, (64, 64), camera=from_file.camera)
    from_file.roots[0].material.texture = None
    assert np.abs(shade.render(from_file, (64, 64)) - untextured).max() > 0.2  # the texture matters


def test_a_mesh_file_named_by_a_relative_path_keeps_its_mtl_and_texture(monkeypatch):
    """`shade render meshes/spot.obj` from the clone: the MTL and texture beside a relative OBJ path are
    found (they were looked for at meshes/meshes/spot.mtl, and spot rendered grey with no note)."""
    monkeypatch.chdir(ROOT)
    from renderer.io import mesh_files

    mesh_files.clear_cache()
    scene = shade.load("meshes/spot.obj")
    assert scene.roots[0].material.texture is not None and scene.notes == []
    assert scene.roots[0].material.specular == (0.3, 0.3, 0.3)  # spot.mtl's Ks


def test_a_trimesh_objects_vertex_colours_are_kept():
    import trimesh

    p, f, _ = icosphere(1)
    red = trimesh.Trimesh(p, f, vertex_colors=np.tile([255, 0, 0, 255], (len(p), 1)), process=False)
    mesh = shade.load(red).roots[0].mesh
    np.testing.assert_allclose(mesh.colors, np.tile([1.0, 0.0, 0.0], (len(mesh.positions), 1)))
    color = shade.render(shade.load(red), (32, 32))
    covered = color[..., 3] > 0.5
    # red modulates ka and kd: green and blue keep only the white highlight, so their median is ~0
    assert np.median(color[..., 1][covered]) < 0.1 * np.median(color[..., 0][covered])


# --- Mesh.from_arrays -------------------------------------------------------------------------------------


def test_from_arrays_computes_normals_as_a_mesh_file_does():
    p, f, exact = icosphere(2)
    mesh = shade.Mesh.from_arrays(p, f)  # normals="auto": area-weighted, 60° crease
    cp, cf, cn = normals_module.compute(p, f, "area", 60.0)
    assert np.array_equal(mesh.positions, cp) and np.array_equal(mesh.faces, cf)
    np.testing.assert_array_equal(mesh.normals, cn)
    # and they are a sphere's normals, to the tessellation's accuracy
    assert np.degrees(np.arccos(np.clip(np.sum(mesh.normals * mesh.positions, axis=1), -1, 1))).max() < 3
    flat = shade.Mesh.from_arrays(p, f, "flat")
    assert len(flat.positions) == 3 * len(f)
    given = shade.Mesh.from_arrays(p, f, normals=exact * 3.0)  # normalised
    np.testing.assert_allclose(np.linalg.norm(given.normals, axis=1), 1.0)


def test_from_arrays_carries_uvs_and_colours_across_a_weld():
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    uvs = np.array([[0, 1], [1, 1], [0, 0], [0.5, 1], [1, 0], [0, 0]], dtype=float)  # a seam at (1, 0, 0)
    mesh = shade.Mesh.from_arrays(positions, faces, uvs=uvs, colors=np.full((6, 3), 0.5))
    corner_uvs = mesh.uvs[mesh.faces].reshape(-1, 2)
    np.testing.assert_array_equal(corner_uvs, uvs[faces].reshape(-1, 2))  # every corner keeps its UV
    assert len(mesh.positions) == 5  # (0, 1, 0) welded (same UV), (1, 0, 0) split by the seam
    scene = shade.Scene(lights=[shade.DirectionalLight((0, 0, -1))])
    scene.add(shade.Node("quad", mesh))
    assert shade.render(scene, (16, 16))[..., 3].max() == 1.0


HOSTILE = [
    ({"positions": [[0, 0, 0], [1, 0, 0], [0, float("nan"), 0]]}, "positions: row 2 is not finite"),
    (
        {"positions": np.zeros((3, 2))},
        "positions: expected an (n, 3) array of numbers, got float64 array of shape (3, 2)",
    ),
    ({"positions": "abc"}, "positions: expected an (n, 3) array of numbers, got <U3 array"),
    ({"positions": [[0, 0, 0], [1, 0]]}, "positions: expected an (n, 3) array of numbers, got list"),
    ({"faces": [[0, 1, 2.5]]}, "faces: expected an (n, 3) array of integers, got float64"),
    ({"faces": [[0, 1, 3]]}, "face 0 has a vertex index out of range 0..2"),
    ({"faces": [[True, False, True]]}, "faces: expected an (n, 3) array of integers, got bool"),
    ({"faces": np.zeros((0, 3), dtype=int)}, "no triangles"),
    ({"faces": [0, 1, 2]}, "faces: expected an (n, 3) array of integers, got int64 array of shape (3,)"),
    ({"normals": "smooth"}, "normals must be an (n, 3) array or one of auto, averaged, area, angle, flat"),
    ({"normals": np.zeros((3, 3))}, "normal 0 is zero (3 such vertices)"),
    ({"normals": np.ones((2, 3))}, "normals: expected 3 rows (one per vertex), got 2"),
    ({"uvs": np.full((3, 2), np.inf)}, "uvs: row 0 is not finite"),
    ({"colors": np.full((3, 3), 2.0)}, "colors must be linear RGB in [0, 1]"),
    ({"crease": -5}, "crease must be in (0, 180] degrees"),
    ({"crease": "sharp"}, "crease must be in (0, 180] degrees"),
]


@pytest.mark.parametrize(("bad", "message"), HOSTILE)
def test_from_arrays_refuses_bad_arrays_in_one_line(bad, message):
    args = {"positions": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], "faces": [[0, 1, 2]], **bad}
    with pytest.raises(ShadeError) as info:
        shade.Mesh.from_arrays(**args)
    text = _one_line(info)
    assert text.startswith("Mesh.from_arrays: ") and message in text, text


# --- Camera(camera_from_world=…) as the scene file --------------------------------------------------------


POSE = np.array([[0.0, 0.0, -1.0, 0.5], [0.0, -1.0, 0.0, 0.2], [-1.0, 0.0, 0.0, 4.0], [0.0, 0.0, 0.0, 1.0]])


def test_camera_takes_the_scene_files_pose(tmp_path):
    cam = Camera(camera_from_world=POSE, fov_y=50.0)
    np.testing.assert_allclose(cam.view_from_world(), np.diag([1.0, -1, -1, 1]) @ POSE, atol=1e-15)
    rows = ", ".join(str(list(r)) for r in POSE.tolist())
    path = tmp_path / "s.toml"
    path.write_text(
        f"[camera]\ncamera_from_world = [{rows}]\nfov_y = 50.0\n"
        '[[lights]]\nposition = [1, 1, 1]\n[[nodes]]\nmesh = { shape = "cube" }\n'
    )
    from_file = shade.load(path).camera
    assert (from_file.eye, from_file.target, from_file.up) == (cam.eye, cam.target, cam.up)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"eye": (1.0, 2.0, 3.0), "camera_from_world": POSE},
            "give either eye/target/up or camera_from_world",
        ),
        ({"camera_from_world": "pose"}, "camera_from_world must be a 4×4 matrix"),
        ({"camera_from_world": np.eye(4) * 2}, "camera_from_world"),
    ],
)
def test_a_bad_camera_pose_is_one_line(kwargs, message):
    with pytest.raises(ShadeError) as info:
        Camera(**kwargs)
    assert message in _one_line(info)


# --- render(dtype="uint8"): the display PNG's bytes ---------------------------------------------------------


def test_uint8_colour_is_the_png_shade_render_writes(tmp_path):
    out = tmp_path / "spot.png"
    cli = [
        sys.executable,
        "-m",
        "renderer",
        "render",
        str(MESHES / "spot.obj"),
        "--size",
        "64x48",
        "-o",
        str(out),
    ]
    r = subprocess.run(cli, capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert ": 64x48, phong, 1 node, 5,856 triangles" in r.stdout  # "1 node", not "1 nodes"
    color = shade.render(shade.load(MESHES / "spot.obj"), (64, 48), dtype="uint8")
    assert color.dtype == np.uint8 and color.shape == (48, 64, 4) and (color[..., 3] == 255).all()
    assert np.array_equal(color[..., :3], np.asarray(Image.open(out).convert("RGB")))
    assert Image.fromarray(color).mode == "RGBA"
    color, depth = shade.render(
        shade.load(MESHES / "spot.obj"), (64, 48), dtype="uint8", outputs=("color", "depth")
    )
    assert color.dtype == np.uint8 and depth.dtype == np.float32 and depth.max() > 0


def test_saving_the_uint8_display_image_writes_shade_renders_png(tmp_path):
    """``save(path, render(..., dtype="uint8"))``: the display image written as it is, the very bytes of
    ``shade render``'s PNG; what it cannot be (float, 16-bit, linear, transparent) is one line, nothing
    written."""
    r = shade_cli("render", str(MESHES / "spot.obj"), "--size", "64x48", "-o", str(tmp_path / "cli.png"))
    assert r.returncode == 0, r.stderr
    display = shade.render(shade.load(MESHES / "spot.obj"), (64, 48), dtype="uint8")
    shade.save(tmp_path / "display.png", display)
    assert (tmp_path / "display.png").read_bytes() == (tmp_path / "cli.png").read_bytes()
    shade.save(tmp_path / "display.bmp", display)
    assert np.array_equal(np.asarray(Image.open(tmp_path / "display.bmp")), display[..., :3])
    refused = [
        ("a.npy", {}, ".npy needs render's float32 array"),
        ("a.exr", {}, ".exr needs render's float32 array"),
        ("a.png", {"bits": 16}, "bits=16 needs render's float32 array"),
        ("a.png", {"linear": True}, "linear needs render's float32 array"),
        ("a.png", {"transparent": True}, "transparent needs render's float32 array"),
    ]
    for name, options, message in refused:
        with pytest.raises(ShadeError) as info:
            shade.save(tmp_path / name, display, **options)
        assert _one_line(info).startswith(
            "save: a uint8 array is the 8-bit display image"
        ) and message in str(info.value), (name, options)
        assert not (tmp_path / name).exists()
    with pytest.raises(ShadeError) as info:
        shade.save(tmp_path / "b.png", display.astype(np.int32))
    assert (
        _one_line(info) == "save: a colour array is float32 (linear) or uint8 (the display image), got int32"
    )


@pytest.mark.parametrize("dtype", ["float64", "uint16", np.uint8, None])
def test_other_dtypes_are_refused(dtype):
    with pytest.raises(ShadeError) as info:
        shade.render(shade.load(), (8, 8), dtype=dtype)
    assert _one_line(info).startswith("dtype: must be one of float32, uint8; got ")


# --- the adapter, named ---------------------------------------------------------------------------------


def test_version_and_timings_name_the_adapter(tmp_path):
    from renderer.gpu.device import get_device

    device = get_device().adapter.info["device"]
    r = shade_cli("--version")
    assert r.returncode == 0 and r.stdout.splitlines()[1].startswith(f"adapter: {device} (Vulkan")
    r = shade_cli("render", "--size", "16x16", "-o", tmp_path / "a.png", "--timings")
    assert r.returncode == 0 and f"  adapter {device} (Vulkan" in r.stderr


# --- the small ones ---------------------------------------------------------------------------------------


def test_a_materials_repr_does_not_dump_its_texels():
    material = shade.load(MESHES / "spot.obj").roots[0].material
    text = repr(material)
    assert len(text) < 400 and "Texture(" in text and "1024x1024" in text and "array" not in text


def test_the_demos_start_label_says_what_the_scene_uses():
    from renderer.app.demo import Demo

    assert Demo(shade.load()).labels()[0][1][0] == "each sphere its own model"  # the default scene
    spot = Demo(shade.load(MESHES / "spot.obj")).labels()[0][1]
    assert spot[0] == "Phong: per fragment, normals interpolated"
    scene = shade.load(ROOT / "tests" / "scenes" / "torus_cube.toml")
    label = Demo(scene).labels()[0][1][0]
    models = {n.model or scene.model for n, _ in scene.drawables()}
    assert label == ("each node its own model" if len(models) > 1 else label)
    assert "sphere" not in label


def test_the_compare_sheet_says_when_phong_is_its_own_reference():
    from renderer.measure.compare import format_panels, panels

    spot = format_panels(panels(shade.load(MESHES / "spot.obj"), (48, 48)))
    assert spot[2].startswith("phong    the reference ") and "RMSE" not in spot[2]
    assert spot[0].startswith("flat     RMSE ")
    default = format_panels(panels(shade.load(), (48, 24)))
    assert default[2].startswith("phong    RMSE ")  # a real reference: Phong on finer spheres


def test_multi_input_lines_say_each_inputs_own_time(tmp_path, monkeypatch, capsys):
    """With a clock that advances one second per reading, each INPUT's line must report a few seconds,
    not the time since the command started (which grows with every INPUT)."""
    import itertools
    import time as time_module

    from renderer.app import cli

    seconds = itertools.count(0.0, 1.0)
    monkeypatch.setattr(time_module, "perf_counter", lambda: next(seconds))
    scene = tmp_path / "s.toml"
    scene.write_text(
        textwrap.dedent('[[lights]]\nposition = [1, 1, 1]\n[[nodes]]\nmesh = { shape = "cube" }\n')
    )
    inputs = [str(scene), str(MESHES / "spot.obj"), str(MESHES / "featuretype.STL")]
    assert cli.main(["render", *inputs, "--size", "16x16", "-o", str(tmp_path / "{stem}.png")]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.endswith(" s")]
    times = [float(line.rsplit(", ", 1)[1][:-2]) for line in lines]
    assert len(times) == 3 and times[1] < times[0] and times[2] < times[0], lines  # cumulative: rising
