"""Real meshes and hostile input: every format, glTF hierarchies, normals from files or computed with
creases, framing at any scale, million-triangle meshes, and one-line errors for broken files."""

import shutil
import struct
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from conftest import MESHES, ROOT, shade

from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import get_renderer, render_array
from renderer.io import mesh_files
from renderer.io.scene_file import scene_for_mesh
from renderer.scene.materials import ShadingModel

ALL = ["spot.obj", "featuretype.STL", "groups.obj", "CesiumMilkTruck.glb", "skull.obj"]


def _angles_deg(a, b):
    return np.degrees(np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)))


@pytest.mark.parametrize("name", ALL)
def test_every_shipped_mesh_renders_with_every_model(name):
    scene = scene_for_mesh(MESHES / name)
    for model in ShadingModel:
        img = render_array(scene, (96, 72), model=model)
        assert np.isfinite(img).all()
        covered = img[..., 3] == 1
        assert 0.05 < covered.mean() < 0.95, f"{name} {model}: framed badly ({covered.mean():.2f})"
        assert not covered[0].any() and not covered[-1].any() and not covered[:, 0].any()
        assert len(np.unique(img[covered][:, :3], axis=0)) > 20  # lit, not flat black or one colour


def test_gltf_keeps_its_hierarchy_and_shares_the_wheel_mesh():
    scene = scene_for_mesh(MESHES / "CesiumMilkTruck.glb")
    drawn = scene.drawables()
    assert len(drawn) == 5
    meshes = {id(n.mesh) for n, _ in drawn}
    assert len(meshes) == 4  # the wheels are one mesh drawn twice
    wheels = [(n, w) for n, w in drawn if n.name.endswith(("/2", "/4"))]
    assert len(wheels) == 2 and wheels[0][0].mesh is wheels[1][0].mesh
    # Each wheel's world transform = its parent's translation × its own rotation: they differ in x.
    assert wheels[0][0].parent.matrix[0, 3] == pytest.approx(-1.352, abs=1e-3)
    assert abs(wheels[0][1][0, 3] - wheels[1][1][0, 3]) > 2.5
    from renderer.gpu.frame import Renderer
    from renderer.gpu.offscreen import Offscreen

    stats = Renderer(get_renderer().device).render(scene, Offscreen(get_renderer().device, (64, 48)).target)
    assert (stats.draws, stats.meshes_uploaded, stats.meshes_held) == (5, 4, 4)  # once per mesh, not instance
    # The two wheels (one mesh, one pipeline key) are one instanced draw; the other three nodes have
    # uniform blocks of their own.
    assert (stats.draw_calls, stats.instanced_draws, stats.instanced_nodes) == (4, 1, 2)
    assert stats.nodes_created == stats.nodes_held == 3


def test_stored_normals_are_used_and_missing_ones_computed():
    import trimesh

    groups = mesh_files.load_mesh_file(MESHES / "groups.obj").meshes()[0]
    raw = trimesh.load(str(MESHES / "groups.obj"), process=False)
    stored = np.asarray(raw.vertex_normals)
    np.testing.assert_allclose(groups.normals, stored / np.linalg.norm(stored, axis=1, keepdims=True))
    with pytest.raises(ShadeError, match="stores no vertex normals"):
        mesh_files.load_mesh_file(MESHES / "spot.obj", normals="file")
    spot = mesh_files.load_mesh_file(MESHES / "spot.obj").meshes()[0]
    np.testing.assert_allclose(np.linalg.norm(spot.normals, axis=1), 1.0, atol=1e-12)


def test_crease_keeps_cad_edges_sharp():
    path = ROOT / "meshes" / "featuretype.STL"
    creased = mesh_files.load_mesh_file(path, normals="area", crease=30.0).meshes()[0]
    smooth = mesh_files.load_mesh_file(path, normals="area").meshes()[0]
    from renderer.scene.normals import face_normals

    def worst_corner_angle(mesh):
        fn, _ = face_normals(mesh.positions, mesh.faces)
        return _angles_deg(mesh.normals[mesh.faces], fn[:, None, :]).max()

    assert worst_corner_angle(creased) <= 30.0 + 1e-9  # every corner stays within the crease of its face
    assert worst_corner_angle(smooth) > 40.0  # smoothing across the 90° edges bends normals by ~45°
    assert len(creased.positions) > len(smooth.positions)  # vertices were split along the creases


def test_mesh_cache_reuses_and_notices_changes(tmp_path):
    path = tmp_path / "tri.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    a = mesh_files.load_mesh_file(path)
    assert mesh_files.load_mesh_file(path) is a
    path.write_text("v 0 0 0\nv 2 0 0\nv 0 2 0\nv 2 2 0\nf 1 2 3\nf 2 4 3\n")
    b = mesh_files.load_mesh_file(path)
    assert b is not a and b.triangle_count == 2


@pytest.mark.parametrize("scale_offset", [(0.15, 0.0), (1.0, 1e5), (1e-3, -30.0), (500.0, 7.0)])
def test_default_camera_frames_any_scale_and_offset(tmp_path, scale_offset):
    import trimesh

    scale, offset = scale_offset
    raw = trimesh.load(str(ROOT / "meshes" / "spot.obj"), process=False)
    raw.vertices = raw.vertices * scale + offset
    path = tmp_path / "moved.ply"
    raw.export(str(path))
    img = render_array(scene_for_mesh(path), (96, 72))
    covered = img[..., 3] == 1
    assert np.isfinite(img).all() and 0.1 < covered.mean() < 0.9
    assert not covered[0].any() and not covered[-1].any()


def test_a_million_triangles_render_with_bounded_memory(tmp_path):
    scene = tmp_path / "big.toml"
    scene.write_text(
        '[[lights]]\ntype = "directional"\ndirection = [0, -1, -1]\n'
        '[camera]\neye = [0, 2, 3]\n[[nodes]]\nmesh = { shape = "torus", major_segments = 2048, '
        "minor_segments = 256 }\n"
    )
    out = tmp_path / "big.npy"
    code = (
        "import sys; from renderer.app.cli import main; "
        "from renderer.measure.bench_speed import peak_rss_mib; "
        f"rc = main(['render', {str(scene)!r}, '-o', {str(tmp_path / 'big.png')!r}, '--size', '256x256', "
        f"'--float-out', {str(out)!r}, '--model', 'flat']); "
        "print('peak_rss_mib', peak_rss_mib()); sys.exit(rc)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "1,048,576 triangles" in r.stdout
    peak = float(r.stdout.split("peak_rss_mib")[1])
    # Measured 571 MiB at 256x256 (`shade render big.toml --model flat --size 256x256 --timings` prints
    # it); the bound is that figure plus 20 % for allocator and library differences.
    assert peak < 700, f"peak RSS {peak:.0f} MiB"
    img = np.load(out)
    assert np.isfinite(img).all() and (img[..., 3] == 1).mean() > 0.2


# --- hostile files ------------------------------------------------------------------------------------


def _truncate(src, dst, keep):
    data = src.read_bytes()
    dst.write_bytes(data[: int(len(data) * keep)])
    return dst


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda d: _truncate(MESHES / "featuretype.STL", d / "cut.stl", 0.5), "binary STL header says 3,476"),
        (lambda d: _truncate(MESHES / "CesiumMilkTruck.glb", d / "cut.glb", 0.3), "cannot read mesh"),
        (lambda d: _truncate(_ply(d / "full.ply"), d / "cut.ply", 0.7), "cannot read mesh"),
        (lambda d: _write(d / "bad.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n"), "index 8 is out of bounds"),
        (lambda d: _ply(d / "bad.ply", last_index=7), "face 1 has a vertex index out of range 0..3"),
        (
            lambda d: _write(d / "flat.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\nf 1 1 2\n"),
            "no triangles left after dropping 2 degenerate",
        ),
        (
            lambda d: _write(d / "inf.obj", "v 0 0 0\nv 1 0 inf\nv 0 1 0\nf 1 2 3\n"),
            "vertex position 1 is not finite",
        ),
        (lambda d: _write(d / "mesh.glb", "not a glb at all"), "cannot read mesh"),
    ],
)
def test_broken_files_are_one_line_errors_and_write_nothing(tmp_path, make, message):
    path = make(tmp_path)
    out = tmp_path / "out.png"
    r = shade("render", path, "-o", out)
    assert r.returncode == 1, r.stdout
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr, r.stderr
    assert not out.exists()


def _write(path, text):
    path.write_text(text)
    return path


def _ply(path, last_index=3):
    """A binary little-endian PLY of one quad, written by hand."""
    header = (
        b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        b"property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
    )
    verts = struct.pack("<12f", 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0)
    faces = struct.pack("<B3i", 3, 0, 1, 2) + struct.pack("<B3i", 3, 0, 2, last_index)
    path.write_bytes(header + verts + faces)
    return path


def test_hand_written_binary_ply_and_ascii_stl_and_off_load(tmp_path):
    assert mesh_files.load_mesh_file(_ply(tmp_path / "q.ply")).triangle_count == 2
    stl = tmp_path / "t.stl"
    stl.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )
    assert mesh_files.load_mesh_file(stl).triangle_count == 1
    off = tmp_path / "t.off"
    off.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    assert mesh_files.load_mesh_file(off).triangle_count == 1


def test_gltf_with_external_buffer(tmp_path):
    import trimesh

    scene = trimesh.load(str(MESHES / "CesiumMilkTruck.glb"))
    path = tmp_path / "model.gltf"
    for name, data in scene.export(file_type="gltf").items():
        (tmp_path / name).write_bytes(data)
    assert path.exists()
    loaded = mesh_files.load_mesh_file(path)
    assert len([n for n in loaded.nodes if n.mesh is not None]) == 5


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--normals", "file"], "stores no vertex normals"),
        (["--crease", "0"], "argument --crease: expected a number in (0, 180] degrees"),
        (
            ["--normals", "smooth"],
            "argument --normals: must be one of auto, file, averaged, area, angle, flat; got 'smooth'",
        ),
    ],
)
def test_normal_options_are_checked(tmp_path, args, message):
    shutil.copy(ROOT / "meshes" / "spot.obj", tmp_path / "spot.obj")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "renderer",
            "render",
            str(tmp_path / "spot.obj"),
            *args,
            "-o",
            str(tmp_path / "o.png"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode != 0 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_a_base_frame_listed_as_its_own_child_is_not_walked_forever():
    # trimesh < 4.5 puts a world -> world edge into a loaded glTF's graph; the walk must skip it, not loop.
    import trimesh

    box = trimesh.creation.box()

    class Graph:
        base_frame = "world"

        def to_edgelist(self):
            eye = {"matrix": np.eye(4).tolist()}
            return [["world", "world", eye], ["world", "a", eye], ["a", "b", {**eye, "geometry": "box"}]]

    fake_scene = SimpleNamespace(graph=Graph(), geometry={"box": box})
    out = mesh_files.MeshFile(path=ROOT / "x.glb", nodes=[])
    mesh_files._from_scene(fake_scene, ROOT / "x.glb", "auto", None, out)
    assert [(n.name, n.parent) for n in out.nodes] == [("a", None), ("b", 0)]
    assert out.nodes[1].mesh is not None and out.nodes[0].mesh is None
