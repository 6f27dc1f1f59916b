"""Built-in shapes and vertex normals: orientation, closure, unit normals, validation, speed of averaging."""

import itertools
import time

import numpy as np
import pytest

from renderer.errors import ShadeError
from renderer.scene.meshes import SHAPES, averaged_normals, build_shape, face_normals, make_mesh

CLOSED = {"icosphere": {"subdivisions": 2}, "uv_sphere": {"segments": 12, "rings": 7},
          "torus": {"major_segments": 16, "minor_segments": 8}, "cube": {}}  # fmt: skip


def _edges_shared_twice(faces):
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return counts


@pytest.mark.parametrize("shape", list(SHAPES))
@pytest.mark.parametrize("normals", ["analytic", "averaged"])
def test_shapes_have_unit_normals_agreeing_with_ccw_faces(shape, normals):
    params = CLOSED.get(shape, {"segments": 3})
    mesh = build_shape(shape, params, normals)
    np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-12)
    fn, area = face_normals(mesh.positions, mesh.faces)
    assert (area > 0).all(), "no degenerate triangles in built-in shapes"
    # Counter-clockwise front: the geometric normal agrees with the vertex normals of its corners.
    corner_agreement = np.einsum("fd,fkd->fk", fn, mesh.normals[mesh.faces])
    assert (corner_agreement > 0).all()


@pytest.mark.parametrize("shape", ["icosphere", "uv_sphere", "torus"])
def test_smooth_shapes_are_closed(shape):
    mesh = build_shape(shape, CLOSED[shape])
    # A closed surface: every edge is shared by exactly two faces (the cube's split faces are not welded).
    assert (_edges_shared_twice(mesh.faces) == 2).all()


def test_triangle_counts():
    assert build_shape("icosphere", {"subdivisions": 3}).triangle_count == 20 * 4**3
    assert build_shape("torus", {"major_segments": 10, "minor_segments": 6}).triangle_count == 120
    assert build_shape("uv_sphere", {"segments": 8, "rings": 4}).triangle_count == 2 * 8 * 4 - 2 * 8
    assert build_shape("cube", {}).triangle_count == 12


def test_sphere_vertices_lie_on_the_unit_sphere_and_analytic_normals_are_radial():
    mesh = build_shape("icosphere", {"subdivisions": 3})
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(mesh.normals, mesh.positions, atol=1e-12)


def test_averaged_normals_converge_to_analytic():
    errs = []
    for s in (2, 3, 4, 5):  # at 0 and 1 symmetry makes the mean exact
        m = build_shape("icosphere", {"subdivisions": s}, "averaged")
        errs.append(np.degrees(np.arccos(np.clip(np.sum(m.normals * m.positions, 1), -1, 1))).max())
    assert all(a > b for a, b in itertools.pairwise(errs)) and errs[-1] < 0.2


def test_averaged_normals_weld_seams_and_ignore_degenerate_faces():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 0], [0, 0, 0.0]])
    faces = np.array([[0, 1, 2], [3, 4, 5]])  # the second face is degenerate and reuses position 0/1
    n = averaged_normals(p, faces)
    assert np.isfinite(n).all()
    np.testing.assert_allclose(n[:3], [[0, 0, 1]] * 3)
    np.testing.assert_allclose(n[3], [0, 0, 1])  # welded to vertex 1's position


def test_averaged_normals_are_fast_on_a_large_mesh():
    from renderer.scene.meshes import icosphere

    p, f, _ = icosphere(7)  # 327,680 triangles: trimesh's pure-Python fallback took 464 s here
    start = time.process_time()  # CPU time: a loaded machine stretches the wall clock (3.3 s at load 11)
    n = averaged_normals(p, f)
    elapsed = time.process_time() - start  # 0.3 s of CPU here
    assert np.isfinite(n).all()
    assert elapsed < 10.0, f"averaged normals took {elapsed:.1f} s of CPU for {len(f):,} triangles"


@pytest.mark.parametrize(
    ("positions", "faces", "message"),
    [([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], "vertex position 2 is not finite"),
     ([[0, 0, 0], [1, 0, 0], [0, np.inf, 0]], [[0, 1, 2]], "vertex position 2"),
     ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 3]], "face 0 has a vertex index out of range"),
     ([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.zeros((0, 3)), "no triangles")],
)  # fmt: skip
def test_bad_meshes_are_rejected_with_the_first_bad_index(positions, faces, message):
    with pytest.raises(ShadeError, match=message):
        make_mesh(np.array(positions, dtype=float), np.array(faces), None, "test.obj")


def test_absurd_shape_sizes_are_rejected():
    with pytest.raises(ShadeError, match="triangles is more than"):
        build_shape("icosphere", {"subdivisions": 12})
    with pytest.raises(ShadeError, match="too small"):
        build_shape("torus", {"major_segments": 2})
