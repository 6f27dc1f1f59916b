"""Hostile and unlucky inputs (issue #18): node cycles, deep hierarchies, lying binary files, far and tiny
meshes, a bounded mesh cache. Each is a one-line ShadeError or a right image — never a hang, a traceback
or a silently wrong picture."""

import base64
import json
import os
import tracemalloc

import numpy as np
import pytest
import trimesh
from conftest import ROOT

from renderer.errors import ShadeError
from renderer.io import mesh_files
from renderer.io.scene_file import scene_for_mesh, scene_from_dict

SPOT = trimesh.load(ROOT / "meshes" / "spot.obj", process=False)


def gltf(path, nodes, roots=(0,)):
    """A glTF with one embedded triangle (mesh 0) and the given nodes."""
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    data = pos.tobytes() + np.array([0, 1, 2], np.uint16).tobytes() + b"\0\0"
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": list(roots)}],
        "nodes": nodes,
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": len(data), "uri": "data:;base64," + base64.b64encode(data).decode()}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0],
             "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"},
        ],
    }  # fmt: skip
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    "nodes, message",
    [
        ([{"name": "a", "children": [1], "mesh": 0}, {"name": "b", "children": [0]}], "node 'a' is its own"),
        ([{"name": "self", "children": [0], "mesh": 0}], "node 'self' is its own ancestor"),
    ],
)
def test_a_gltf_node_cycle_is_one_line_naming_the_node(tmp_path, nodes, message):
    with pytest.raises(ShadeError, match=message):
        mesh_files.load_mesh_file(gltf(tmp_path / "cycle.gltf", nodes))


def test_a_nan_gltf_matrix_names_the_node_and_matrix(tmp_path):
    bad = [1, 0, 0, 0, 0, float("nan"), 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    path = gltf(tmp_path / "nan.gltf", [{"name": "root", "children": [1]}, {"name": "wheel", "mesh": 0,
                                                                             "matrix": bad}])  # fmt: skip
    with pytest.raises(ShadeError, match=r"node 'wheel': transform matrix is not finite: \[\[1.0, 0.0, 0.0"):
        mesh_files.load_mesh_file(path)


def _peak_mib(fn) -> float:
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def test_a_deep_gltf_chain_is_linear(tmp_path):
    n = 10_000
    nodes = [{"name": f"n{i}", "children": [i + 1], "translation": [1e-4, 0, 0]} for i in range(n - 1)]
    path = gltf(tmp_path / "deep.gltf", [*nodes, {"name": "leaf", "mesh": 0}])
    scene = scene_for_mesh(path)
    (_, world), *_ = scene.drawables()
    np.testing.assert_allclose(world[:3, 3], [(n - 1) * 1e-4, 0, 0], rtol=1e-9)  # every level applied
    # The world-matrix cache key was the tuple of all ancestors: 10,000 levels made 50M-entry keys.
    for x in scene.walk():
        x.translate = x.translate  # invalidate everything: drawables recomputes the whole chain
    assert _peak_mib(scene.drawables) < 32


def test_a_deep_scene_file_chain_is_linear():
    n = 20_000
    nodes = [{"name": f"n{i}", **({"parent": f"n{i - 1}"} if i else {})} for i in range(n)]
    nodes[-1]["mesh"] = {"shape": "cube"}
    nodes[-1]["translate"] = [0.0, 1.0, 0.0]
    scene = scene_from_dict({"nodes": nodes}, "deep", base=ROOT)
    assert len(scene.drawables()) == 1
    scene.roots[0].translate = (1.0, 0.0, 0.0)
    assert _peak_mib(scene.drawables) < 32
    np.testing.assert_array_equal(scene.drawables()[0][1][:3, 3], [1.0, 1.0, 0.0])
    copied = scene.copy()  # compare's reference copy: no recursion limit on depth
    assert len(copied.drawables()) == 1
    # a cycle among 20,000 nodes is found, named, and found in linear time
    nodes[0]["parent"] = f"n{n - 1}"
    with pytest.raises(ShadeError, match="parent cycle through 'n0'"):
        scene_from_dict({"nodes": nodes}, "deep", base=ROOT)


def _obj(path, positions):
    faces = np.asarray(SPOT.faces)
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in positions]
    lines += [f"f {a} {b} {c}" for a, b, c in faces + 1]
    path.write_text("\n".join(lines) + "\n")
    return path


def _centred_spot():
    v = np.asarray(SPOT.vertices, dtype=np.float64)
    return v - (v.min(axis=0) + v.max(axis=0)) / 2


@pytest.mark.parametrize("scale, offset", [(1.0, 1e7), (1e-14, 0.0), (1e-25, 0.0), (1.0, 1e10)])
def test_far_and_tiny_meshes_render_as_at_the_origin(tmp_path, scale, offset):
    from renderer.gpu.offscreen_render import render_array

    v = _centred_spot()
    ref = render_array(scene_for_mesh(_obj(tmp_path / "ref.obj", v)), (64, 48))
    img = render_array(scene_for_mesh(_obj(tmp_path / "far.obj", v * scale + offset)), (64, 48))
    covered = ref[..., 3] > 0
    assert 0.1 < covered.mean() < 0.6
    assert (covered == (img[..., 3] > 0)).mean() > 0.998  # the same silhouette
    both = covered & (img[..., 3] > 0)
    assert np.abs(img - ref)[both].mean() < 1e-4  # and the same shading


def test_beyond_gpu_precision_is_refused_with_the_reason(tmp_path):
    with pytest.raises(ShadeError, match=r"too small to frame: .* across at 1e\+15 from the origin"):
        scene_for_mesh(_obj(tmp_path / "far.obj", _centred_spot() + 1e15))
    with pytest.raises(ShadeError, match="too small to frame"):
        scene_for_mesh(_obj(tmp_path / "tiny.obj", _centred_spot() * 1e-35))
    scene = {"nodes": [{"mesh": {"shape": "cube"}, "translate": [1e14, 0.0, 0.0], "scale": [1e-3] * 3}]}
    with pytest.raises(ShadeError, match="beyond the GPU's position precision"):
        scene_from_dict(scene, "far", base=ROOT)


def test_the_file_offset_travels_in_the_node_transform(tmp_path):
    v = _centred_spot() + np.array([1e7, -2e7, 3e7])
    mf = mesh_files.load_mesh_file(_obj(tmp_path / "far.obj", v))
    (node,) = mf.nodes
    assert np.abs(node.mesh.positions).max() < 2  # recentred in float64
    world = node.mesh.positions + node.matrix[:3, 3]  # (normals may split vertices: compare the boxes)
    for a, b in ((world.min(axis=0), v.min(axis=0)), (world.max(axis=0), v.max(axis=0))):
        np.testing.assert_allclose(a, b, rtol=0, atol=4e-9)  # float64 spacing at 3e7


@pytest.mark.parametrize("cut", [0.5, 0.01])
def test_a_truncated_or_lying_stl_reports_the_real_cause(tmp_path, cut):
    data = (ROOT / "meshes" / "featuretype.STL").read_bytes()
    path = tmp_path / "bad.stl"
    path.write_bytes(data[: int(len(data) * cut)])
    with pytest.raises(
        ShadeError, match=r"binary STL header says 3,476 triangles .* \(truncated or not an STL\)"
    ):
        mesh_files.load_mesh_file(path)
    garbage = np.random.default_rng(0).integers(0, 256, 3000, dtype=np.uint8).tobytes()
    for suffix in (".obj", ".off", ".stl", ".ply"):
        path = tmp_path / f"garbage{suffix}"
        path.write_bytes(garbage)
        with pytest.raises(ShadeError) as exc:
            mesh_files.load_mesh_file(path)
        assert "No module named" not in str(exc.value), str(exc.value)


def test_the_mesh_cache_is_bounded(tmp_path):
    mesh_files.clear_cache()
    path = _obj(tmp_path / "m.obj", _centred_spot())
    st = path.stat()
    for i in range(30):  # a file rewritten 30 times: every version is a new cache key
        os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + i * 1000))
        mesh_files.load_mesh_file(path)
    assert len(mesh_files._cache) <= mesh_files.CACHE_FILES
    mesh_files.clear_cache()


def test_the_runtime_folder_is_private_or_fresh(tmp_path, monkeypatch):
    import stat
    import tempfile

    from renderer.gpu.device import _quiet_wsi

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    squat = tmp_path / f"shade-runtime-{os.getuid()}"
    for make in (lambda: squat.symlink_to(tmp_path), lambda: (squat.mkdir(), squat.chmod(0o777))):
        make()
        monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
        _quiet_wsi()
        got = os.environ["XDG_RUNTIME_DIR"]
        st = os.lstat(got)
        assert got != str(squat) and stat.S_ISDIR(st.st_mode) and stat.S_IMODE(st.st_mode) == 0o700
        squat.unlink() if squat.is_symlink() else squat.rmdir()
    monkeypatch.delenv("XDG_RUNTIME_DIR", raising=False)
    _quiet_wsi()  # nothing there: made 0700 and used
    assert os.environ["XDG_RUNTIME_DIR"] == str(squat) and stat.S_IMODE(squat.stat().st_mode) == 0o700
    monkeypatch.setenv("XDG_RUNTIME_DIR", "/somewhere/set")
    _quiet_wsi()
    assert os.environ["XDG_RUNTIME_DIR"] == "/somewhere/set"  # a set one is left alone
