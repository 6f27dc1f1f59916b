"""Textures and materials read from mesh files and scene files: UV origin conventions (OBJ's v up,
glTF's t down) with an asymmetric texture, MTL and glTF constants, sampler wrap modes, seams, scene-file
overrides, and hostile input (missing/corrupt/huge images, NaN texture coordinates)."""

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest
from conftest import MESHES, ROOT, shade
from PIL import Image

from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import render_array
from renderer.io import file_materials, mesh_files
from renderer.io.scene_file import load_scene_file, scene_for_mesh
from renderer.io.textures import load_texture
from renderer.oracle.texture_reference import bilinear
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.scene import Node, Scene
from renderer.scene.textures import decode_8bit

# Row 0 (the top of the image): red, green; row 1: blue, white. Mirrored or flipped, it reads differently.
QUADRANTS = np.array(
    [[[255, 0, 0, 255], [0, 255, 0, 255]], [[0, 0, 255, 255], [255, 255, 255, 255]]], np.uint8
)
QUAD_POSITIONS = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]  # facing +Z, counter-clockwise


def _png(path: Path, texels=QUADRANTS) -> Path:
    Image.fromarray(texels).save(path)
    return path


def _obj_quad(tmp_path: Path, mtl_extra: str = "", map_kd: str | None = "quadrants.png") -> Path:
    if map_kd == "quadrants.png":
        _png(tmp_path / "quadrants.png")
    lines = ["mtllib quad.mtl"] + [f"v {x} {y} {z}" for x, y, z in QUAD_POSITIONS]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1", "usemtl m", "f 1/1 2/2 3/3", "f 1/1 3/3 4/4"]
    (tmp_path / "quad.obj").write_text("\n".join(lines) + "\n")
    mtl = "newmtl m\nKa 0 0 0\nKd 1 1 1\nKs 0 0 0\n" + mtl_extra
    if map_kd:
        mtl += f"map_Kd {map_kd}\n"
    (tmp_path / "quad.mtl").write_text(mtl)
    return tmp_path / "quad.obj"


def _gltf_quad(tmp_path: Path, sampler: dict | None = None, uvs=None) -> Path:
    positions = np.array(QUAD_POSITIONS, dtype=np.float32)
    # glTF: (0, 0) is the top-left of the image, t grows downwards.
    uv = np.array(uvs if uvs is not None else [(0, 1), (1, 1), (1, 0), (0, 0)], dtype=np.float32)
    indices = np.array([0, 1, 2, 0, 2, 3], dtype=np.uint16)
    blob = positions.tobytes() + uv.tobytes() + indices.tobytes()
    png = tmp_path / "q.png"
    _png(png)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [
            {"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}
        ],
        "materials": [
            {
                "name": "quad",
                "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0},
                "emissiveFactor": [0.0, 0.0, 0.0],
            }
        ],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [sampler or {}],
        "images": [{"uri": "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode()}],
        "buffers": [
            {"byteLength": len(blob), "uri": "data:;base64," + base64.b64encode(blob).decode()}
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12},
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        ],
    }  # fmt: skip
    path = tmp_path / "quad.gltf"
    path.write_text(json.dumps(doc))
    return path


def _head_on(path: Path) -> Scene:
    """The file's quad filling the view head-on, lit head-on: each pixel is T (plus glTF's 4 % specular)."""
    scene = Scene(
        camera=Camera(eye=(0, 0, 2), target=(0, 0, 0), fov_y=float(np.degrees(2 * np.arctan(0.5))), near=0.5),
        lights=[DirectionalLight(direction=(0, 0, -1))],
        ambient=(0, 0, 0),
    )
    node = scene.add(Node("quad", material=Material(ambient=(0,) * 3, diffuse=(1,) * 3, specular=(0,) * 3)))
    scene.attach_file(node, mesh_files.load_mesh_file(path))
    return scene


def _quadrant_colours(image: np.ndarray) -> np.ndarray:
    h, w = image.shape[:2]
    return np.array([[image[h // 4, w // 4, :3], image[h // 4, 3 * w // 4, :3]],
                     [image[3 * h // 4, w // 4, :3], image[3 * h // 4, 3 * w // 4, :3]]])  # fmt: skip


@pytest.mark.parametrize("make", [_obj_quad, _gltf_quad], ids=["obj", "gltf"])
@pytest.mark.parametrize("model", list(ShadingModel))
def test_uv_origin_convention_keeps_the_image_upright(tmp_path, make, model):
    """Each quadrant's centre pixel shows its texel: the picture is upright and unmirrored (a flip in u or
    t, or both, would swap the quadrants: colour differences of 1)."""
    image = render_array(_head_on(make(tmp_path)), (64, 64), model=model)
    got = _quadrant_colours(image)
    want = decode_8bit(QUADRANTS)[..., :3]
    # The pixel centre is 1/128 from the texel centre: 1.6 % of each neighbour texel blends in; glTF maps
    # metallic 0 to ks = 0.04 (a highlight of at most 0.04); OBJ's Ks is 0.
    assert np.abs(got - want).max() < 0.08, got


def test_obj_material_constants_and_texture(tmp_path):
    path = _obj_quad(tmp_path, "Ks 0.25 0.5 0.75\nNs 77\nKe 0.1 0.2 0.3\nKa 0.3 0.3 0.3\n")
    mesh_files.clear_cache()
    f = mesh_files.load_mesh_file(path)
    m = f.nodes[0].material
    assert m["diffuse"] == (1.0, 1.0, 1.0) and m["specular"] == (0.25, 0.5, 0.75)
    assert m["shininess"] == 77.0 and m["emissive"] == (0.1, 0.2, 0.3) and m["ambient"] == (0.3, 0.3, 0.3)
    np.testing.assert_array_equal(m["texture"].texels, QUADRANTS)
    assert m["texture"].wrap == ("repeat", "repeat")


@pytest.mark.parametrize(
    "sampler, wrap",
    [({}, ("repeat", "repeat")), ({"wrapS": 33071, "wrapT": 33648}, ("clamp-to-edge", "mirror-repeat"))],
)
def test_gltf_sampler_wrap_modes_are_read_and_used(tmp_path, sampler, wrap):
    # t from −0.5 to 1.5 across the quad: the wrap mode decides what the outer halves show.
    path = _gltf_quad(tmp_path, sampler, uvs=[(-0.5, 1.5), (1.5, 1.5), (1.5, -0.5), (-0.5, -0.5)])
    mesh_files.clear_cache()
    scene = _head_on(path)
    node = next(n for n, _ in scene.drawables())
    assert node.material.texture.wrap == wrap
    image = render_array(scene, (64, 64), model=ShadingModel.PHONG)[..., :3]
    x = -0.5 + 2.0 * (np.arange(64) + 0.5) / 64
    uv = np.stack(np.meshgrid(x, x), axis=-1)
    linear = decode_8bit(QUADRANTS)
    expected = bilinear(linear, uv, wrap)[..., :3]
    # glTF's metallic 0 adds ks = 0.04 times (N·H)^1: at most 0.04 on top of T.
    assert (image - expected).min() > -4e-3 and (image - expected).max() < 0.045
    other = bilinear(
        linear, uv, ("clamp-to-edge", "clamp-to-edge") if wrap[0] == "repeat" else ("repeat",) * 2
    )
    assert np.abs(image - other[..., :3]).max() > 0.3


def test_gltf_factors_and_metallic_roughness_mapping(tmp_path):
    from renderer.io.file_materials import metallic_roughness

    m = metallic_roughness(np.array([0.5, 0.25, 1.0]), metallic=0.0, roughness=0.5)
    assert m["diffuse"] == (0.5, 0.25, 1.0) and m["specular"] == (0.04, 0.04, 0.04)
    assert m["shininess"] == pytest.approx(2 / 0.25**2 - 2)  # α = 0.25: 30
    metal = metallic_roughness(np.array([0.9, 0.6, 0.2]), metallic=1.0, roughness=0.0)
    assert metal["diffuse"] == (0.0, 0.0, 0.0) and metal["specular"] == pytest.approx((0.9, 0.6, 0.2))
    assert metal["shininess"] == 1e4
    assert metallic_roughness(np.ones(3), 0.0, 1.0)["shininess"] == 1.0


def test_truck_materials_and_shared_texture():
    scene = scene_for_mesh(ROOT / "meshes" / "CesiumMilkTruck.glb")
    materials = {n.name.rsplit("/", 1)[-1]: n.material for n, _ in scene.drawables()}
    textured = [m for m in materials.values() if m.texture is not None]
    assert len(textured) == 3  # body and both wheels
    assert len({id(m.texture) for m in textured}) == 1  # one image, uploaded once
    glass = [m for m in materials.values() if m.texture is None and m.diffuse[0] == 0.0]
    assert glass and glass[0].diffuse[1] == pytest.approx(0.04050629958510399)  # not rounded to 8 bits


def test_spot_is_textured_and_keeps_its_seams():
    scene = scene_for_mesh(ROOT / "meshes" / "spot.obj")
    node = next(n for n, _ in scene.drawables())
    assert node.material.texture is not None and node.material.texture.size == (1024, 1024)
    mesh = node.mesh
    # Vertices at one position with different texture coordinates: the seam was not welded away.
    _, inverse = np.unique(mesh.positions, axis=0, return_inverse=True)
    pairs = np.unique(np.concatenate([inverse.reshape(-1, 1), np.round(mesh.uvs, 9)], axis=1), axis=0)
    assert len(pairs) - len(np.unique(inverse)) > 20


def test_a_uv_seam_keeps_both_coordinates_and_one_smooth_normal(tmp_path):
    """Two triangles bent 30° along a shared edge, the edge's vertices written twice with different UVs
    (a seam): loading keeps four distinct (position, uv) corners on the edge, and both copies of an
    edge vertex get the same smoothed normal (the average across the edge, not a face normal)."""
    s = np.sin(np.radians(30.0))
    c = np.cos(np.radians(30.0))
    lines = ["v 0 0 0", "v 0 1 0", "v -1 0 0", "v 0 0 0", "v 0 1 0", f"v {c} 0 {s}"]
    lines += ["vt 0.5 0", "vt 0.5 1", "vt 0 0", "vt 0.6 0", "vt 0.6 1", "vt 1 0"]
    lines += ["f 1/1 3/3 2/2", "f 4/4 5/5 6/6"]
    (tmp_path / "seam.obj").write_text("\n".join(lines) + "\n")
    mesh_files.clear_cache()
    mesh = mesh_files.load_mesh_file(tmp_path / "seam.obj").nodes[0].mesh
    edge = np.flatnonzero(mesh.positions[:, 0] == 0.0)
    assert len(edge) == 4  # (0,0,0) and (0,1,0), each with two texture coordinates
    for y in (0.0, 1.0):
        copies = edge[mesh.positions[edge, 1] == y]
        assert len(copies) == 2 and not np.allclose(mesh.uvs[copies[0]], mesh.uvs[copies[1]])
        np.testing.assert_array_equal(mesh.normals[copies[0]], mesh.normals[copies[1]])
    face_normal = mesh.normals[np.flatnonzero(mesh.positions[:, 0] == -1.0)[0]]
    assert np.dot(mesh.normals[edge[0]], face_normal) < 0.99  # smoothed across the edge


def test_scene_file_texture_overrides_the_file(tmp_path):
    _obj_quad(tmp_path)
    green = np.zeros((1, 1, 4), np.uint8)
    green[..., 1] = green[..., 3] = 255
    _png(tmp_path / "green.png", green)
    (tmp_path / "s.toml").write_text(
        'model = "phong"\n[camera]\neye = [0, 0, 2]\nfov_y = 53.13\n[ambient]\ncolor = [0, 0, 0]\n'
        '[[lights]]\ntype = "directional"\ndirection = [0, 0, -1]\n'
        '[[nodes]]\nmesh = "quad.obj"\n[nodes.material]\ntexture = "green.png"\ndiffuse = [0.5, 0.5, 0.5]\n'
    )
    mesh_files.clear_cache()
    scene = load_scene_file(tmp_path / "s.toml")
    node = next(n for n, _ in scene.drawables())
    assert node.material.diffuse == (0.5, 0.5, 0.5) and node.material.specular == (0.0, 0.0, 0.0)  # MTL's Ks
    image = render_array(scene, (32, 32))
    assert np.abs(image[16, 16, :3] - (0.0, 0.5, 0.0)).max() < 1e-3  # 1×1 texture: a constant colour


def test_texture_on_a_shape_without_coordinates_is_an_error(tmp_path):
    _png(tmp_path / "t.png")
    (tmp_path / "s.toml").write_text(
        '[[nodes]]\nmesh = { shape = "icosphere" }\n[nodes.material]\ntexture = "t.png"\n'
    )
    with pytest.raises(ShadeError, match=r"nodes\[0\]\.material\.texture: shape icosphere has no texture"):
        load_scene_file(tmp_path / "s.toml")


def _huge_png_header(path: Path, w: int = 16384, h: int = 16384) -> Path:
    """A PNG that declares 16k×16k (its data is one empty IDAT): the size must be refused unread."""
    import zlib

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", w, h, 8, 6, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")
    )
    return path


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda d: None, "t.png: no such texture file"),
        (lambda d: (d / "t.png").write_bytes(b""), "t.png: texture file is empty"),
        (lambda d: (d / "t.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really"), "t.png: cannot read texture"),
        (lambda d: _huge_png_header(d / "t.png"), "16384x16384 (268,435,456 texels); at most 67,108,864"),
    ],
    ids=["missing", "empty", "corrupt", "16k"],
)
def test_bad_scene_textures_are_one_line_errors(tmp_path, make, message):
    make(tmp_path)
    (tmp_path / "s.toml").write_text(
        '[[nodes]]\nmesh = { shape = "plane" }\n[nodes.material]\ntexture = "t.png"\n'
    )
    r = shade("render", "s.toml", "-o", "out.png", cwd=tmp_path)
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr, r.stderr
    assert r.stderr.startswith("shade: error: ") and "nodes[0].material.texture" in r.stderr, r.stderr
    assert message in r.stderr, r.stderr
    assert not (tmp_path / "out.png").exists()


@pytest.mark.parametrize(
    "map_kd, note",
    [("gone.png", "gone.png: no such texture file; rendering it untextured"),
     ("bad.png", "bad.png: cannot read texture")],
)  # fmt: skip
def test_a_mesh_files_unreadable_texture_is_a_note_and_untextured(tmp_path, map_kd, note):
    (tmp_path / "bad.png").write_bytes(b"GIF89a broken")
    _obj_quad(tmp_path, map_kd=map_kd)
    r = shade("render", "quad.obj", "-o", "out.png", "--size", "32x32", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "shade: note: " in r.stderr and note in r.stderr, r.stderr
    assert (tmp_path / "out.png").exists()


def test_nan_texture_coordinates_are_a_note_and_untextured(tmp_path):
    path = _obj_quad(tmp_path)
    path.write_text(path.read_text().replace("vt 1 1", "vt nan 1"))
    mesh_files.clear_cache()
    f = mesh_files.load_mesh_file(path)
    assert f.nodes[0].mesh.uvs is None
    assert any("texture coordinate" in n and "not finite" in n for n in f.notes)
    scene = _head_on(path)
    assert next(n for n, _ in scene.drawables()).material.texture is None
    assert np.isfinite(render_array(scene, (16, 16))).all()


def test_oversized_texture_is_reduced_with_a_note(tmp_path, monkeypatch):
    from renderer.io import textures

    monkeypatch.setattr(textures, "MAX_SIDE", 64)
    texels = np.random.default_rng(0).integers(0, 256, (100, 256, 4), dtype=np.uint8)
    texture = load_texture(_png(tmp_path / "big.png", texels))
    assert texture.size == (64, 25)  # mip level 2 of 256×100
    assert "more than 64 per side; using its mip level 2 (64x25)" in texture.notes[0]


def _ply_quad(tmp_path: Path, uvs: bool = True, colours: bool = True) -> Path:
    props = ["x", "y", "z"] + (["s", "t"] if uvs else [])
    header = ["ply", "format ascii 1.0", "element vertex 4"] + [f"property float {p}" for p in props]
    header += [f"property uchar {c}" for c in ("red", "green", "blue")] if colours else []
    header += ["element face 2", "property list uchar int vertex_indices", "end_header"]
    st = [(0, 0), (1, 0), (1, 1), (0, 1)]  # PLY's v grows upwards, like OBJ's
    rgb = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)]
    rows = []
    for (x, y, z), uv, c in zip(QUAD_POSITIONS, st, rgb, strict=True):
        rows.append(" ".join(map(str, (x, y, z, *(uv if uvs else ()), *(c if colours else ())))))
    (tmp_path / "quad.ply").write_text("\n".join([*header, *rows, "3 0 1 2", "3 0 2 3"]) + "\n")
    return tmp_path / "quad.ply"


@pytest.mark.parametrize("model", list(ShadingModel))
def test_ply_texture_coordinates_keep_the_image_upright(tmp_path, model):
    path = _ply_quad(tmp_path, colours=False)
    mesh_files.clear_cache()
    scene = _head_on(path)
    node = next(n for n, _ in scene.drawables())
    from renderer.scene.textures import Texture

    node.material.texture = Texture(QUADRANTS, "quadrants")
    got = _quadrant_colours(render_array(scene, (64, 64), model=model))
    assert np.abs(got - decode_8bit(QUADRANTS)[..., :3]).max() < 0.08, got


def test_ply_vertex_colours_multiply_like_a_texture(tmp_path):
    """Colours only (no texture): the corners show their sRGB colours decoded to linear, kd = 1."""
    mesh_files.clear_cache()
    scene = _head_on(_ply_quad(tmp_path, uvs=False))
    mesh = next(n for n, _ in scene.drawables()).mesh
    assert mesh.uvs is None and mesh.colors is not None
    image = render_array(scene, (64, 64), model=ShadingModel.GOURAUD)
    # Bottom-left vertex red, bottom-right green, top-right blue, top-left white; one pixel in from each.
    for (y, x), want in (
        ((62, 1), (1, 0, 0)),
        ((62, 62), (0, 1, 0)),
        ((1, 62), (0, 0, 1)),
        ((1, 1), (1, 1, 1)),
    ):
        assert np.abs(image[y, x, :3] - want).max() < 0.06, (y, x, image[y, x, :3])
    # With texture coordinates too, the colours are still read (trimesh keeps them apart).
    mesh_files.clear_cache()
    both = mesh_files.load_mesh_file(_ply_quad(tmp_path)).nodes[0].mesh
    assert both.uvs is not None and both.colors is not None


def test_compare_shows_the_three_models_on_a_textured_mesh():
    """shade compare's panels on textured spot: each model's image is textured (it differs from the
    untextured render by more than shading does), Phong is the file mesh's own reference, and flat's
    error exceeds Gouraud's."""
    from dataclasses import replace

    from renderer.measure.compare import panels

    scene = scene_for_mesh(ROOT / "meshes" / "spot.obj")
    size = (120, 90)
    result = panels(scene, size)
    assert result[ShadingModel.PHONG]["rmse"] == 0.0
    assert result[ShadingModel.FLAT]["rmse"] > result[ShadingModel.GOURAUD]["rmse"] > 0.0
    for node, _ in scene.drawables():
        node.material = replace(node.material, texture=None)
    for model in ShadingModel:
        bare = render_array(scene, size, model=model)
        assert np.abs(result[model]["image"] - bare)[..., :3].max() > 0.3  # spot's black patches


def test_mesh_cache_notices_a_changed_texture_or_material(tmp_path):
    import os

    path = _obj_quad(tmp_path)
    mesh_files.clear_cache()
    first = mesh_files.load_mesh_file(path)
    assert mesh_files.load_mesh_file(path) is first  # unchanged: cached
    green = np.zeros((2, 2, 4), np.uint8)
    green[..., 1] = green[..., 3] = 255
    _png(tmp_path / "quadrants.png", green)
    os.utime(tmp_path / "quadrants.png", ns=(1, 10**18))  # a different mtime even on a coarse clock
    second = mesh_files.load_mesh_file(path)
    assert second is not first
    np.testing.assert_array_equal(second.nodes[0].material["texture"].texels, green)
    (tmp_path / "quad.mtl").unlink()
    third = mesh_files.load_mesh_file(path)
    assert third.nodes[0].material is None and any("quad.mtl not found" in n for n in third.notes)


@pytest.mark.parametrize(
    "extra, outcome",
    [
        ('texture_wrap = "mirror-repeat"\n', ("mirror-repeat", "mirror-repeat")),
        ('texture_wrap = "wrap"\n', "texture_wrap: must be one of repeat, clamp-to-edge, mirror-repeat"),
        ("texture = 3\n", "texture: expected a string"),
    ],
)
def test_scene_file_texture_keys(tmp_path, extra, outcome):
    _png(tmp_path / "t.png")
    text = '[[nodes]]\nmesh = { shape = "plane" }\n[nodes.material]\n'
    text += extra if extra.startswith("texture =") else 'texture = "t.png"\n' + extra
    (tmp_path / "s.toml").write_text(text)
    if isinstance(outcome, tuple):
        node = next(n for n, _ in load_scene_file(tmp_path / "s.toml").drawables())
        assert node.material.texture.wrap == outcome
    else:
        with pytest.raises(ShadeError, match=outcome):
            load_scene_file(tmp_path / "s.toml")


@pytest.mark.parametrize(
    ("tokens", "options", "name"),
    [
        (["quadrants.png"], {}, "quadrants.png"),
        (["spot", "texture.png"], {}, "spot texture.png"),  # a name with a space
        (["tex\\quadrants.png"], {}, "tex/quadrants.png"),  # a Windows exporter's separator
        (["-s", "4", "4", "1", "-clamp", "on", "a.png"], {"-s": ["4", "4", "1"], "-clamp": ["on"]}, "a.png"),
        (["-o", "0.5", "a", "b.png"], {"-o": ["0.5"]}, "a b.png"),  # -o takes only the numbers it is given
        (["-bm", "0.2", "-mm", "0", "1", "n.png"], {"-bm": ["0.2"], "-mm": ["0", "1"]}, "n.png"),
    ],
)
def test_map_statements_split_into_options_and_a_file_name(tokens, options, name):
    assert file_materials.split_map_statement(tokens) == (options, name)


def test_map_kd_with_spaces_backslashes_and_options_loads_the_texture(tmp_path):
    (tmp_path / "tex dir").mkdir()
    _png(tmp_path / "tex dir" / "my quadrants.png")
    path = _obj_quad(tmp_path, map_kd="-s 4 4 1 -clamp on tex dir\\my quadrants.png")
    mesh_files.clear_cache()
    f = mesh_files.load_mesh_file(path)
    texture = f.nodes[0].material["texture"]
    np.testing.assert_array_equal(texture.texels, QUADRANTS)
    assert texture.wrap == ("clamp-to-edge", "clamp-to-edge")
    assert any("map_Kd -s 4 4 1 (UV scale/offset) is not applied" in n for n in f.notes)


def test_a_relative_path_or_a_linked_folder_finds_the_same_materials(tmp_path, monkeypatch):
    # The resolver joined a relative folder twice (meshes/meshes/spot.mtl): trimesh then skipped the MTL
    # without a word and spot rendered untextured, from the README's own `shade.load("meshes/spot.obj")`.
    (tmp_path / "linked").symlink_to(MESHES)
    reference = mesh_files.load_mesh_file(MESHES / "spot.obj").nodes[0].material["texture"].texels
    for cwd, relative in ((MESHES.parent, "meshes/spot.obj"), (tmp_path, "linked/spot.obj")):
        monkeypatch.chdir(cwd)
        mesh_files.clear_cache()
        material = mesh_files.load_mesh_file(Path(relative)).nodes[0].material
        assert material is not None and material.get("texture") is not None, relative
        np.testing.assert_array_equal(material["texture"].texels, reference)
