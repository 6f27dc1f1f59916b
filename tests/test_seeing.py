"""Edge visibility (the Mach-band metric) and the error-budget choice on synthetic inputs whose answers
are known exactly."""

import numpy as np
import pytest

from renderer.measure.budget import choose
from renderer.measure.seeing import edge_visibility
from renderer.scene.camera import Camera
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import make_mesh
from renderer.scene.scene import Node, Scene

SIZE = (160, 160)


def _quad_scene() -> tuple[Scene, np.ndarray]:
    """A square facing the camera, split along one diagonal (the only interior edge); the screen
    positions of its four corners."""
    p = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    quad = make_mesh(p, np.array([[0, 1, 2], [0, 2, 3]]), np.tile([0.0, 0.0, 1.0], (4, 1)), "quad")
    scene = Scene(camera=Camera(eye=(0.0, 0.0, 3.0)))
    scene.add(Node("quad", quad))
    clip = np.concatenate([p, np.ones((4, 1))], axis=1) @ scene.camera.clip_from_world(1.0).T
    w, h = SIZE
    screen = np.stack(
        [(clip[:, 0] / clip[:, 3] * 0.5 + 0.5) * w, (0.5 - clip[:, 1] / clip[:, 3] * 0.5) * h], 1
    )
    return scene, screen


def _piecewise_planar(screen, c1, g1, c2, g2) -> np.ndarray:
    """Grey levels c + g·s on each side of the diagonal, s the signed pixel distance across it."""
    a, b = screen[0], screen[2]
    d = (b - a) / np.linalg.norm(b - a)
    n = np.array([-d[1], d[0]])
    ys, xs = np.mgrid[0 : SIZE[1], 0 : SIZE[0]] + 0.5
    s = (xs - a[0]) * n[0] + (ys - a[1]) * n[1]
    grey = np.where(s < 0, c1 + g1 * s, c2 + g2 * s)
    image = np.ones((SIZE[1], SIZE[0], 4))
    image[..., :3] = grey[..., None]  # Rec. 709 weights sum to 1: luminance = grey
    return image


@pytest.mark.parametrize(
    ("c1", "g1", "c2", "g2"),
    [(0.5, 0.0, 0.5, 0.0), (0.3, 0.0, 0.5, 0.0), (0.5, 0.01, 0.5, -0.01), (0.2, 0.002, 0.6, 0.007)],
)
def test_edge_visibility_reads_the_jump_and_the_gradient_jump_it_was_given(c1, g1, c2, g2):
    scene, screen = _quad_scene()
    report = edge_visibility(scene, _piecewise_planar(screen, c1, g1, c2, g2))
    assert report.edges == 1  # the diagonal; the four outer edges are silhouettes, not interior
    assert report.intensity_jump[0] == pytest.approx(abs(c2 - c1), abs=1e-9)
    assert report.gradient_jump[0] == pytest.approx(abs(g2 - g1), abs=1e-9)


def test_edges_shorter_than_the_minimum_are_not_measured():
    scene, screen = _quad_scene()
    diagonal = float(np.linalg.norm(screen[2] - screen[0]))
    image = _piecewise_planar(screen, 0.3, 0.0, 0.5, 0.0)
    assert edge_visibility(scene, image, min_length_px=diagonal + 1).edges == 0


def _row(variant, rmse, ms, surface="sphere"):
    return {"surface": surface, "variant": variant, "rmse": rmse, "render_ms": ms}


def test_budget_choose_takes_the_fastest_row_within_the_budget():
    rows = [
        _row("flat", 5e-3, 1.0),
        _row("gouraud", 2e-3, 2.0),
        _row("gouraud-linear", 1e-3, 1.5),
        _row("phong", 2e-4, 4.0),
        _row("flat", 1e-4, 0.5, surface="torus"),  # another surface: never chosen for the sphere
    ]
    assert choose(rows, "sphere", 1e-2, None) is rows[0]  # everything qualifies: the fastest
    assert choose(rows, "sphere", 2e-3, None) is rows[2]  # flat is out; linear beats perspective
    assert choose(rows, "sphere", 2e-3, ShadingModel.GOURAUD) is rows[2]  # both Gouraud variants count
    assert choose(rows, "sphere", 2e-3, ShadingModel.PHONG) is rows[3]
    assert choose(rows, "sphere", 1e-3, ShadingModel.FLAT) is None
    assert choose(rows, "sphere", 1e-4, None) is None
    assert choose(rows, "torus", 1e-4, None) is rows[4]  # the bound is inclusive
