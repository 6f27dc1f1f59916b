"""glTF ``EXT_mesh_gpu_instancing`` (renderer/io/gltf_instancing.py): each instance a node sharing the
mesh, drawn with one instanced draw, the image byte for byte the one of the same file written with a
plain child node per instance; what is wrong with the extension is one line naming the node, the
attribute and the problem, from ``shade.load`` (ShadeError), ``shade render`` (exit 1, no traceback) and
a scene file naming the mesh. The files are made here."""

import base64
import json
import struct

import numpy as np
import pytest
from conftest import shade as shade_command

import renderer as shade
from renderer.app.cli import main
from renderer.errors import ShadeError
from renderer.gpu.device import get_device
from renderer.gpu.frame import Renderer
from renderer.gpu.offscreen_render import new_target

# A tetrahedron (four faces, closed) off the origin, so the recentring offset is in play too.
POSITIONS = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], np.float32) + np.float32(
    2.5
)  # recentred: its box is off the origin
INDICES = np.array([0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3], np.uint16)
T = np.array([[0, 0, 0], [2.5, 0, 0], [0, 2.25, 0], [-2, -1, 0.5], [1.5, 1.5, -1]], np.float32)
_axis = np.array([[0, 0, 1], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.6, 0, 0.8]], np.float64)
_axis /= np.linalg.norm(_axis, axis=1, keepdims=True)
_angle = np.radians([0.0, 30.0, 75.0, 120.0, 200.0])
R = np.concatenate([_axis * np.sin(_angle / 2)[:, None], np.cos(_angle / 2)[:, None]], axis=1).astype(
    np.float32
)
S = np.array([[1, 1, 1], [0.5, 0.5, 0.5], [1, 2, 1], [-1, 1, 1], [0.75, 0.75, 1.25]], np.float32)
NODE = {"name": "tet", "translation": [0.25, -0.5, 0.0], "rotation": [0.0, 0.0, 0.0, 1.0], "scale": [1, 1, 1]}
MESH = {"primitives": [{"attributes": {"POSITION": 0}, "indices": 1, "material": 0}]}
MATERIAL = {"name": "paint", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.3, 0.2, 1.0]}}


def _doc(nodes: list, accessors: list, views: list) -> dict:
    return {
        "asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}], "nodes": nodes,
        "meshes": [MESH], "materials": [MATERIAL], "accessors": accessors, "bufferViews": views,
        "extensionsUsed": ["EXT_mesh_gpu_instancing"],
    }  # fmt: skip


def _columns(rotation=R, kind=5126):
    """The accessors and bytes of the mesh and of TRANSLATION, ROTATION, SCALE (in that order)."""
    arrays = [POSITIONS, INDICES, T, rotation, S]
    accessors = [
        {"componentType": 5126, "count": 4, "type": "VEC3", "min": [2.5, 2.5, 2.5], "max": [4.5, 4.5, 4.5]},
        {"componentType": 5123, "count": 12, "type": "SCALAR"},
        {"componentType": 5126, "count": len(T), "type": "VEC3"},
        {
            "componentType": kind,
            "count": len(T),
            "type": "VEC4",
            **({"normalized": True} if kind != 5126 else {}),
        },
        {"componentType": 5126, "count": len(T), "type": "VEC3"},
    ]
    blob, views = b"", []
    for i, (a, array) in enumerate(zip(accessors, arrays, strict=True)):
        a["bufferView"] = i
        views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": array.nbytes})
        blob += array.tobytes() + b"\0" * (-array.nbytes % 4)
    return accessors, views, blob


def instanced(rotation=R, kind=5126, edit=None) -> tuple[dict, bytes]:
    accessors, views, blob = _columns(rotation, kind)
    ext = {"attributes": {"TRANSLATION": 2, "ROTATION": 3, "SCALE": 4}}
    doc = _doc([{**NODE, "mesh": 0, "extensions": {"EXT_mesh_gpu_instancing": ext}}], accessors, views)
    if edit is not None:
        edit(doc)
    return doc, blob


def plain(rotations) -> tuple[dict, bytes]:
    """The same instances as child nodes with translation, rotation and scale of their own."""
    accessors, views, blob = _columns()
    children = [
        {"name": f"tet[{i}]", "mesh": 0, "translation": [float(x) for x in T[i]],
         "rotation": [float(x) for x in rotations[i]], "scale": [float(x) for x in S[i]]}
        for i in range(len(T))
    ]  # fmt: skip
    return _doc([{**NODE, "children": list(range(1, len(T) + 1))}, *children], accessors[:2], views), blob


def glb(path, doc: dict, blob: bytes):
    doc = {**doc, "buffers": [{"byteLength": len(blob)}]}
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    chunks = (
        struct.pack("<II", len(text), 0x4E4F534A) + text + struct.pack("<II", len(blob), 0x004E4942) + blob
    )
    path.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks)
    return path


def gltf(path, doc: dict, blob: bytes, uri: str | None = None):
    """A .gltf whose buffer is the file ``uri`` beside it (written unless it names none), or a data: URI."""
    if uri is None:
        buffer = {
            "byteLength": len(blob),
            "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode(),
        }
    else:
        buffer = {"byteLength": len(blob), "uri": uri}
        if not uri.startswith("missing"):
            (path.parent / uri).write_bytes(blob)
    path.write_text(json.dumps({**doc, "buffers": [buffer]}), encoding="utf-8")
    return path


def _outputs(path) -> dict:
    """The 8-bit image, float colour, depth and normals as bytes, and the id output as node names (a
    plain file's children come in trimesh's order, the instances in the accessors')."""
    names = ("color", "depth", "normal", "id")
    scene = shade.load(path)
    colour = shade.render(scene, (96, 80), dtype="uint8")
    floats = dict(zip(names, shade.render(scene, (96, 80), outputs=names), strict=True))
    drawn = np.array([node.name.rpartition("/")[2] for node, _ in scene.drawables()] + ["-"])
    ids = floats.pop("id")
    ids = np.where(ids < len(drawn) - 1, ids, len(drawn) - 1)
    return {
        "8-bit": colour.tobytes(),
        **{k: a.tobytes() for k, a in floats.items()},
        "id": drawn[ids].tolist(),
    }


def test_instances_draw_the_image_of_plain_nodes(tmp_path):
    want = _outputs(glb(tmp_path / "plain.glb", *plain(R.astype(np.float64))))
    for path in (
        glb(tmp_path / "inst.glb", *instanced()),
        gltf(tmp_path / "inst.gltf", *instanced(), uri="inst.bin"),
        gltf(tmp_path / "inline.gltf", *instanced()),
    ):
        got = _outputs(path)
        assert got.keys() == want.keys()
        for name in want:
            assert got[name] == want[name], (path.name, name)
    lit = np.frombuffer(want["8-bit"], np.uint8).reshape(80, 96, 4)[..., :3].max(axis=2) > 0
    assert 0.02 < lit.mean() < 0.9  # the tetrahedra are in view


def test_normalized_short_rotations_read_as_the_spec_says(tmp_path):
    shorts = np.round(R * 32767).astype(np.int16)
    want = _outputs(glb(tmp_path / "plain.glb", *plain(np.maximum(shorts / 32767.0, -1.0))))
    assert _outputs(glb(tmp_path / "inst.glb", *instanced(shorts, 5122))) == want


def test_instances_share_the_mesh_and_are_one_instanced_draw(tmp_path):
    scene = shade.load(glb(tmp_path / "inst.glb", *instanced()))
    drawn = scene.drawables()
    assert [n.name for n, _ in drawn] == [f"inst/tet[{i}]" for i in range(len(T))]
    assert len({id(n.mesh) for n, _ in drawn}) == 1
    renderer = Renderer(get_device())
    target = new_target(renderer.device, (64, 64), 1, display=True, srgb=True).read_in_frame()
    stats = renderer.render(scene, target.target)
    # The three turned and scaled ones in one instanced draw; instance 3 is mirrored (scale -1: another
    # winding) and instance 0 neither turns nor scales (the vertex stage's IDENTITY_LINEAR): their
    # pipelines differ, so each has a draw of its own.
    assert (stats.draws, stats.instanced_draws, stats.instanced_nodes) == (5, 1, 3)
    assert stats.draw_calls == 3


def _set(path: str, value):
    def edit(doc):
        *keys, last = path.split(".")
        at = doc
        for key in keys:
            at = at[int(key)] if isinstance(at, list) else at[key]
        at[int(last) if isinstance(at, list) else last] = value

    return edit


ATTRS = "nodes.0.extensions.EXT_mesh_gpu_instancing.attributes"
HOSTILE = [
    (_set(f"{ATTRS}.TRANSLATION", 99), r"TRANSLATION: accessor 99 does not exist \(the file has 5\)"),
    (_set(f"{ATTRS}.SCALE", "2"), r"SCALE: accessor '2' does not exist"),
    (_set("accessors.2.type", "SCALAR"), r"TRANSLATION: accessor 2 is 'SCALAR', expected VEC3"),
    (_set("accessors.4.componentType", 5123), r"SCALE: accessor 4 has componentType 5123, expected float"),
    (_set("accessors.3.count", 4), r"attributes of different counts: TRANSLATION 5, ROTATION 4, SCALE 5"),
    (_set("accessors.2.count", 6), r"TRANSLATION: accessor 2: 6 elements read past the end of bufferView 2"),
    (_set("accessors.2.count", 0), r"TRANSLATION: accessor 2: count must be a positive integer, got 0"),
    (_set("accessors.2.sparse", {"count": 1}), r"TRANSLATION: accessor 2 is sparse"),
    (_set("accessors.4.bufferView", 17), r"SCALE: accessor 4: bufferView 17 does not exist"),
    (_set("bufferViews.4.buffer", 3), r"buffer 3 does not exist \(the file has 1\)"),
    (_set(f"{ATTRS}.COLOR", 2), r"unknown attribute 'COLOR'"),
    (_set("nodes.0.extensions.EXT_mesh_gpu_instancing", {"attributes": []}), r"expected attributes"),
]


@pytest.mark.parametrize("edit, message", HOSTILE)
def test_a_bad_extension_is_one_line_from_the_api_and_the_command(tmp_path, capsys, edit, message):
    path = glb(tmp_path / "bad.glb", *instanced(edit=edit))
    with pytest.raises(ShadeError, match=r"bad\.glb: node 'tet': EXT_mesh_gpu_instancing: " + message):
        shade.load(path)
    assert main(["render", str(path), "--size", "16x16", "-o", str(tmp_path / "out.png")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "EXT_mesh_gpu_instancing" in err and "Traceback" not in err
    assert not (tmp_path / "out.png").exists()


def test_nan_values_a_non_unit_rotation_and_a_missing_buffer_are_refused(tmp_path):
    t = T.copy()
    t[3, 1] = np.nan
    doc, blob = instanced()
    start = doc["bufferViews"][2]["byteOffset"]
    blob = blob[:start] + t.tobytes() + blob[start + t.nbytes :]
    with pytest.raises(ShadeError, match=r"TRANSLATION: instance 3 is not finite: \[-2.0, nan, 0.5\]"):
        shade.load(glb(tmp_path / "nan.glb", doc, blob))
    long = R.copy()
    long[2] *= 2
    with pytest.raises(ShadeError, match=r"ROTATION: instance 2 is not a unit quaternion \(length 2\)"):
        shade.load(glb(tmp_path / "long.glb", *instanced(rotation=long)))
    with pytest.raises(ShadeError, match=r"ROTATION: instance 0 is not a unit quaternion \(length 0\)"):
        shade.load(glb(tmp_path / "zero.glb", *instanced(rotation=np.zeros_like(R))))
    # The instances' accessors in a second buffer, a file that is not there (the mesh's is inline).
    doc, blob = instanced()
    for view in doc["bufferViews"][2:]:
        view["buffer"] = 1
    path = tmp_path / "gone.gltf"
    inline = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
    buffers = [{"byteLength": len(blob), "uri": inline}, {"byteLength": len(blob), "uri": "missing.bin"}]
    path.write_text(json.dumps({**doc, "buffers": buffers}), encoding="utf-8")
    with pytest.raises(ShadeError, match=r"node 'tet': EXT_mesh_gpu_instancing: buffer 1: .*missing\.bin"):
        shade.load(path)


def test_the_command_and_a_scene_file_refuse_it_in_one_line(tmp_path):
    path = glb(tmp_path / "bad.glb", *instanced(edit=_set(f"{ATTRS}.ROTATION", 42)))
    done = shade_command("render", path, "--size", "16x16", "-o", tmp_path / "out.png")
    assert done.returncode == 1 and "Traceback" not in done.stderr
    line = (
        f"{path}: node 'tet': EXT_mesh_gpu_instancing: ROTATION: accessor 42 does not exist (the file has 5)"
    )
    assert done.stderr.strip().splitlines() == [f"shade: error: {line}"]
    scene = tmp_path / "s.toml"
    scene.write_text('[[nodes]]\nname = "n"\nmesh = "bad.glb"\n', encoding="utf-8")
    with pytest.raises(ShadeError, match=r"ROTATION: accessor 42 does not exist"):
        shade.load(scene)
