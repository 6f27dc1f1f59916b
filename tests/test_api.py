"""The Python API as the README shows it: its example runs as written; trimesh objects in memory, strings
for enums, several outputs of one frame, many views on one device, every file format written and read
back by another reader; and one-line errors."""

import re
import struct
import zlib

import numpy as np
import pytest
from conftest import ROOT
from PIL import Image

import renderer as shade
from renderer.gpu.device import get_device
from renderer.io.scene_file import frame


def _readme_block(title: str) -> str:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split(f"## {title}\n", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_as_written(tmp_path, monkeypatch):
    code = _readme_block("Python API")
    assert len([line for line in code.splitlines() if line.strip()]) <= 5
    (tmp_path / "meshes").symlink_to(ROOT / "meshes")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(code, "README.md", "exec"), namespace)
    color, depth = namespace["color"], namespace["depth"]
    assert color.shape == (256, 256, 4) and depth.shape == (256, 256)
    assert ((depth > 0) == (color[..., 3] > 0)).all() and 0.1 < (depth > 0).mean() < 0.9
    png = np.asarray(Image.open(tmp_path / "spot.png"))
    assert png.shape == (256, 256, 3)
    np.testing.assert_array_equal(np.load(tmp_path / "spot_depth.npy"), depth)


def test_trimesh_objects_and_strings_for_enums():
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    box = trimesh.creation.box(extents=(1.0, 1.0, 1.0))
    color = shade.render(shade.load(sphere), (48, 48), model="FLAT")
    assert color[..., 3].mean() > 0.2
    both = trimesh.Scene()
    both.add_geometry(
        sphere, node_name="ball", transform=trimesh.transformations.translation_matrix([-1.5, 0, 0])
    )
    both.add_geometry(box, node_name="box", transform=trimesh.transformations.translation_matrix([1.5, 0, 0]))
    scene = shade.load(both, view=(0, 0))
    ids = shade.render(scene, (96, 48), model="gouraud", interpolation="linear", outputs="id")
    names = [node.name.split("/")[-1] for node, _ in scene.drawables()]
    assert sorted(names) == ["ball", "box"]
    # Each node's id where its centre projects; from +Z the ball (at −x) is left of the box.
    centres = {}
    for index, (_node, world) in enumerate(scene.drawables()):
        u, v = np.round(scene.camera.project(world[:3, 3][None], (96, 48))[0]).astype(int)
        assert ids[v, u] == index
        centres[names[index]] = u
    assert centres["ball"] < 48 < centres["box"]
    with pytest.raises(shade.ShadeError, match="model: must be one of flat, gouraud, phong; got 'toon'"):
        shade.render(scene, (8, 8), model="toon")
    with pytest.raises(shade.ShadeError, match="'depthh' is not one of color, depth, normal, id"):
        shade.render(scene, (8, 8), outputs=("color", "depthh"))
    with pytest.raises(shade.ShadeError, match="load\\(\\) takes a path"):
        shade.load(42)
    with pytest.raises(shade.ShadeError, match="no triangles found"):
        shade.load(trimesh.PointCloud(np.random.default_rng(0).random((10, 3))))


def test_one_name_gives_an_array_a_sequence_gives_a_tuple_of_one_frame():
    scene = shade.load(None)
    color = shade.render(scene, (40, 30))
    assert isinstance(color, np.ndarray) and color.shape == (30, 40, 4)
    normal, color2, ids = shade.render(scene, (40, 30), outputs=["normal", "color", "id"])
    assert normal.shape == (30, 40, 3) and ids.shape == (30, 40)
    np.testing.assert_array_equal(color, color2)  # the same frame whether or not the outputs ride along
    # camera= is for this call only.
    cam = shade.Camera(eye=(0.0, 6.0, 0.1), near=0.5, far=20.0)
    other = shade.render(scene, (40, 30), camera=cam)
    assert not np.array_equal(other, color) and scene.camera.eye != cam.eye


def test_many_views_share_one_device():
    scene = shade.load(None)
    before = get_device.cache_info()
    depths = []
    for az in range(0, 360, 45):
        frame(scene, (az, 10))  # only the camera changes, as in the README's loop
        depths.append(shade.render(scene, (32, 32), outputs="depth"))
    after = get_device.cache_info()
    assert after.misses == before.misses  # no new device
    assert len({d.tobytes() for d in depths}) == len(depths)  # each view differs


def _png16(path):
    """Decode a 16-bit PNG by the spec (filter 0 rows, as written), independent of Pillow."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, chunks = 8, {}
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + length]
        assert struct.unpack(">I", data[pos + 8 + length : pos + 12 + length])[0] == zlib.crc32(kind + body)
        chunks[kind] = chunks.get(kind, b"") + body
        pos += 12 + length
    w, h, bits, colour_type = struct.unpack(">IIBB", chunks[b"IHDR"][:10])
    channels = {0: 1, 2: 3, 6: 4}[colour_type]
    raw = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(h, 1 + w * channels * 2)
    assert bits == 16 and (raw[:, 0] == 0).all()
    return raw[:, 1:].copy().view(">u2").reshape(h, w, channels).astype(np.uint16)


def test_every_format_round_trips(tmp_path):
    import OpenEXR

    scene = shade.load(None)
    color, depth, normal, ids = shade.render(scene, (48, 32), outputs=("color", "depth", "normal", "id"))
    for name, array, kind in [("c.npy", color, None), ("d.npy", depth, None), ("n.npy", normal, "normal"),
                              ("i.npy", ids, None)]:  # fmt: skip
        shade.save(tmp_path / name, array, kind)
        loaded = np.load(tmp_path / name)
        assert loaded.dtype == array.dtype
        np.testing.assert_array_equal(loaded, array)
    shade.save(tmp_path / "c.exr", color)
    shade.save(tmp_path / "d.exr", depth)
    shade.save(tmp_path / "n.exr", normal, "normal")
    with OpenEXR.File(str(tmp_path / "c.exr")) as f:
        np.testing.assert_array_equal(f.channels()["RGBA"].pixels, color)
    with OpenEXR.File(str(tmp_path / "d.exr")) as f:
        np.testing.assert_array_equal(f.channels()["Z"].pixels, depth)
    with OpenEXR.File(str(tmp_path / "n.exr")) as f:
        np.testing.assert_array_equal(f.channels()["RGB"].pixels, normal)
    # 16-bit depth PNG: round(depth · 1000) (millimetres for metres), read by Pillow.
    shade.save(tmp_path / "d.png", depth)
    np.testing.assert_array_equal(
        np.asarray(Image.open(tmp_path / "d.png")), np.round(depth.astype(np.float64) * 1000)
    )
    shade.save(tmp_path / "i.png", ids)
    np.testing.assert_array_equal(np.asarray(Image.open(tmp_path / "i.png")), ids + 1)
    # 16-bit colour: sRGB of the clamped linear value at 65535 levels; its top byte is what Pillow's
    # 8-bit view shows.
    shade.save(tmp_path / "c16.png", color, bits=16)
    c16 = _png16(tmp_path / "c16.png")
    srgb = np.clip(color[..., :3], 0, 1)
    srgb = np.where(srgb <= 0.0031308, 12.92 * srgb, 1.055 * srgb ** (1 / 2.4) - 0.055)
    np.testing.assert_array_equal(c16, np.round(srgb * 65535).astype(np.uint16))
    # Transparent: alpha = coverage, straight colour.
    shade.save(tmp_path / "t.png", color, transparent=True)
    rgba = np.asarray(Image.open(tmp_path / "t.png"))
    assert rgba.shape == (32, 48, 4)
    np.testing.assert_array_equal(rgba[..., 3], np.round(color[..., 3] * 255))
    shade.save(tmp_path / "n16.png", normal, "normal")
    n16 = _png16(tmp_path / "n16.png")
    covered = ids >= 0
    np.testing.assert_allclose(n16[covered] / 65535 * 2 - 1, normal[covered], atol=2e-5)
    assert (n16[~covered] == 0).all()


def test_exr_without_the_optional_package_is_a_one_line_error(tmp_path, monkeypatch):
    import sys

    from renderer.io import image_io

    monkeypatch.setitem(sys.modules, "OpenEXR", None)  # as if not installed: import raises ImportError
    with pytest.raises(shade.ShadeError, match=r"pip install 'shade-wgpu\[exr\]'"):
        image_io.check_output(tmp_path / "d.exr", "depth")  # what the CLI checks before rendering
    with pytest.raises(shade.ShadeError, match="needs the optional OpenEXR bindings"):
        shade.save(tmp_path / "c.exr", np.zeros((2, 2, 4), np.float32))
    assert not list(tmp_path.iterdir())


def test_save_errors_are_one_line(tmp_path):
    depth = np.zeros((4, 4), np.float32)
    with pytest.raises(shade.ShadeError, match="does not exist"):
        shade.save(tmp_path / "missing" / "d.npy", depth)
    with pytest.raises(shade.ShadeError, match=r"a depth output is written as \.npy, \.exr, \.png"):
        shade.save(tmp_path / "d.jpg", depth)
    with pytest.raises(shade.ShadeError, match="exceeds 16 bits"):
        shade.save(tmp_path / "d.png", depth + 100.0)
    with pytest.raises(shade.ShadeError, match="unknown option 'bits'"):
        shade.save(tmp_path / "d.npy", depth, bits=16)


def test_api_mistakes_are_one_line_errors_not_tracebacks(tmp_path):
    scene = shade.load(None)
    cases = [
        (lambda: shade.render("meshes/spot.obj"), "render() takes a Scene"),
        (lambda: shade.render(scene, camera={"eye": (0, 0, 3)}), "camera must be a shade.Camera"),
        (lambda: shade.render(scene, size=16), "size: must be (width, height)"),
        (lambda: shade.render(scene, size=(16.0, 8)), "size[0] (width): expected an integer"),
        (lambda: shade.render(scene, camera=shade.Camera(eye=(0, 4))), "camera.eye: expected 3 finite"),
        (lambda: shade.render(scene, camera=shade.Camera(fov_y="40")), "camera.fov_y: expected a finite"),
        (lambda: shade.save(tmp_path / "x.png", np.zeros((4, 4, 3), np.float32)), "pass kind='normal'"),
        (lambda: shade.save(tmp_path / "d.npy", np.full((4, 4), np.nan, np.float32)), "16 non-finite"),
    ]
    for call, message in cases:
        with pytest.raises(shade.ShadeError, match=re.escape(message)):
            call()
    assert not list(tmp_path.iterdir())  # nothing written by a refused save


def test_models_as_strings_in_any_case_and_bad_ones_named():
    scene = shade.load(None)
    scene.model = "FLAT"
    for node in scene.walk():
        node.model = None
    flat = shade.render(scene, (32, 24))
    np.testing.assert_array_equal(flat, shade.render(shade.load(None), (32, 24), model="flat"))
    next(iter(scene.walk())).model = "bogus"
    with pytest.raises(shade.ShadeError, match="model: must be one of flat, gouraud, phong; got 'bogus'"):
        shade.render(scene, (8, 8))


@pytest.mark.parametrize(
    ("light", "message"),
    [
        (shade.PointLight(position=(float("nan"), 0, 0)), "lights[0].position: expected 3 finite"),
        (shade.PointLight(position=(0, 0, 3), color=(float("inf"), 1, 1)), "lights[0].color: expected 3"),
        (shade.PointLight(position=(0, 0, 3), color=(-1, 1, 1)), "lights[0].color: each channel"),
        (shade.DirectionalLight(direction=(0, 0, 0)), "lights[0].direction: must be non-zero"),
    ],
)
def test_lights_the_gpu_would_get_wrong_are_refused(light, message):
    scene = shade.load(None)
    scene.lights = [light]
    with pytest.raises(shade.ShadeError, match=re.escape(message)):
        shade.render(scene, (8, 8))


def test_a_mesh_framed_for_one_aspect_is_framed_again_for_another():
    scene = shade.load("meshes/spot.obj")
    before = (scene.size, scene.camera)
    for size in [(40, 160), (160, 40)]:  # portrait and panoramic: the whole mesh, nothing cut at an edge
        alpha = shade.render(scene, size)[..., 3]
        assert alpha.any()
        assert not (alpha[0].any() or alpha[-1].any() or alpha[:, 0].any() or alpha[:, -1].any()), size
    assert (scene.size, scene.camera) == before  # framed on a copy: the caller's scene is untouched


def test_a_camera_set_by_hand_is_never_reframed():
    # Re-framing for another aspect applies only to the camera the framing made; one the caller set since
    # is theirs, at any size.
    from dataclasses import replace

    scene = shade.load("meshes/spot.obj")
    scene.camera = replace(scene.camera, eye=(0.0, 0.0, 6.0))
    np.testing.assert_array_equal(
        shade.render(scene, (40, 100)), shade.render(scene, (40, 100), camera=scene.camera)
    )
