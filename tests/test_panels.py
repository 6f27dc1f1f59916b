"""Side-by-side panels framed tighter (``camera.fitted``): what is whole in the view fills each panel.

The demo's C mode, the notebook's compare frame and the web page's side by side use it; a panel never
cuts a sphere that the full view shows whole, and never shows less of the scene than ``widened`` would
hold farther back than needed. No window: the cameras are checked by projecting the meshes."""

import numpy as np
import pytest
from conftest import MESHES

import renderer as shade
from renderer.scene import transforms
from renderer.scene.camera import Camera, fitted, widened
from renderer.scene.framing import frame_for_size


def _extent(scene, camera, size) -> tuple[np.ndarray, np.ndarray]:
    """Pixel bounds (min, max) of every vertex of the nodes whole in the scene's own view."""
    pts = [transforms.transform_points(w, n.mesh.positions) for n, w in scene.drawables()]
    own = [p for p in pts if _inside(scene.camera, p, scene.size)]
    uv = camera.project(np.concatenate(own), size)
    return uv.min(axis=0), uv.max(axis=0)


def _inside(camera, points, size) -> bool:
    uv = camera.project(points, size)
    return bool(((uv >= -0.5) & (uv <= np.array(size) - 0.5)).all())


@pytest.mark.parametrize("projection", ["perspective", "orthographic"])
def test_a_mesh_fills_its_panel_whole(projection):
    scene = shade.load(MESHES / "spot.obj")
    frame_for_size(scene, (1200, 620))  # the demo's window
    if projection == "orthographic":
        scene.camera = Camera(**{**vars(scene.camera), "projection": "orthographic"})
    panel = (400, 620)
    cam = fitted(scene.camera, scene.bounding_volumes(), 1200 / 620, 400 / 620)
    lo, hi = _extent(scene, cam, panel)
    assert (lo >= 0).all() and (hi <= np.array(panel) - 1).all()  # whole
    width_share = (hi - lo)[0] / panel[0]
    wide = widened(scene.camera, 1200 / 620, 400 / 620)
    lo_w, hi_w = _extent(scene, wide, panel)
    # measured 0.56 (0.23 with widened): spot's box bounds it tighter than its sphere from the front
    assert width_share > 0.5 and width_share > 2 * (hi_w - lo_w)[0] / panel[0], width_share


def test_the_default_scenes_spheres_stay_whole_and_grow():
    scene = shade.load()
    sw, sh = scene.size
    for panel in ((300, 300), (400, 620), (256, 128)):
        cam = fitted(scene.camera, scene.bounding_volumes(), sw / sh, panel[0] / panel[1])
        wide = widened(scene.camera, sw / sh, panel[0] / panel[1])
        for node, world in scene.drawables():
            if node.mesh.shape[0] != "icosphere":
                continue
            p = transforms.transform_points(world, node.mesh.positions)
            assert _inside(cam, p, panel), (panel, node.name)
        d = lambda c: np.linalg.norm(np.subtract(c.eye, c.target))  # noqa: E731
        assert d(cam) <= d(wide) + 1e-9  # never farther back than widened


def test_nothing_whole_in_view_or_intrinsics_fall_back_to_widened():
    cam = Camera(eye=(0, 0, 4))
    cube = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    far_away = [(np.array([50.0, 0.0, 0.0]), 1.8, cube + np.array([50.0, 0.0, 0.0]))]  # out of view
    assert fitted(cam, far_away, 2.0, 0.5) == widened(cam, 2.0, 0.5)
    assert fitted(cam, [], 2.0, 0.5) == widened(cam, 2.0, 0.5)
    pinhole = Camera(eye=(0, 0, 4), fx=100.0, fy=100.0, cx=50.0, cy=50.0)
    assert fitted(pinhole, [(np.zeros(3), 1.8, cube)], 2.0, 0.5) is pinhole


def test_the_notebooks_compare_frame_uses_the_fitted_camera():
    from renderer.app import notebook as nb
    from renderer.gpu.offscreen_render import render_array

    scene = shade.load(MESHES / "spot.obj")
    frame = nb.frame(scene, (96, 64), model="compare")
    panel = scene.copy()
    panel.camera = fitted(scene.camera, scene.bounding_volumes(), 1.0, 96 / 64)
    expected = render_array(panel, (96, 64), shade.ShadingModel.GOURAUD)
    np.testing.assert_array_equal(frame.color[:, 96:192], expected)
    assert scene.camera != panel.camera  # the caller's scene keeps its camera
