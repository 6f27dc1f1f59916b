"""The profile measurement on synthetic input with known answers: samples are the image's own pixels,
crossings are where the segments meet, and the jumps are those of a known piecewise-linear image."""

import numpy as np
import pytest
from conftest import shade

from renderer.measure import profile
from renderer.measure.seeing import ScreenEdges, luminance, measure_edge
from renderer.scene.camera import Camera, widened


class _Raster:
    def __init__(self, tri):
        self.tri = tri


def _two_faces(w=40, h=40, edge_x=20):
    """Face 0 left of x = edge_x, face 1 right of it; luminance 0.2 + 0.01·u left, 0.5 + 0.03·u right
    (u = x − edge_x at pixel centres): intensity jump 0.3, gradient jump 0.02 per pixel."""
    x = np.arange(w) + 0.5
    u = np.tile(x - edge_x, (h, 1))
    tri = np.where(u < 0, 0, 1)
    lum = np.where(u < 0, 0.2 + 0.01 * u, 0.5 + 0.03 * u)
    image = np.repeat(lum[..., None], 4, axis=2)  # grey: the luminance weights sum to 1
    edges = ScreenEdges(
        a=np.array([[edge_x, 5.0]]),
        b=np.array([[edge_x, 35.0]]),
        third=np.array([[5.0, 20.0]]),
        face1=np.array([0]),
        face2=np.array([1]),
        raster=_Raster(tri),
        size=(w, h),
    )
    return image, lum, tri, edges


def test_samples_are_the_pixels_under_the_line():
    img = np.arange(20)[None, :] + 100.0 * np.arange(10)[:, None]  # value = x + 100·y
    dist, pixels, values = profile.sample_line(img, (0.5, 2.5), (9.5, 2.5))
    assert len(values) == 10
    np.testing.assert_array_equal(values, np.arange(10) + 200.0)
    np.testing.assert_allclose(dist, np.arange(10.0))
    # A diagonal: every sample is the value of the pixel containing its point.
    dist, pixels, values = profile.sample_line(img, (1.2, 0.3), (17.9, 9.6))
    np.testing.assert_array_equal(values, img[pixels[:, 1], pixels[:, 0]])
    # Off the image: NaN, not a clamped neighbour.
    _, _, values = profile.sample_line(img, (-3.0, 1.5), (3.0, 1.5))
    assert np.isnan(values[:3]).all() and np.isfinite(values[-3:]).all()


def test_segment_crossings_known_answer():
    a = np.array([[2.0, -1.0], [5.0, 1.0], [0.0, 1.0], [8.0, 0.5]])
    b = np.array([[2.0, 1.0], [5.0, -1.0], [10.0, 1.0], [8.0, 3.0]])  # vertical, vertical, parallel, short
    idx, s = profile.segment_crossings((0.0, 0.0), (10.0, 0.0), a, b)
    assert idx.tolist() == [0, 1]
    np.testing.assert_allclose(s, [0.2, 0.5])


def test_measure_edge_recovers_the_jumps():
    _, lum, tri, edges = _two_faces()
    jump, grad = measure_edge(tri, lum, edges.a[0], edges.b[0], edges.third[0], 0, 1)
    assert jump == pytest.approx(0.3, abs=1e-12)
    assert grad == pytest.approx(0.02, abs=1e-12)


def test_profile_marks_the_visible_crossing_with_its_jumps():
    image, lum, tri, edges = _two_faces()
    p = profile.luminance_profile(None, image, (4.0, 20.5), (36.0, 20.5), edges=edges)
    np.testing.assert_array_equal(p.luminance, luminance(image)[20, p.pixels[:, 0]])
    np.testing.assert_allclose(p.luminance, lum[20, p.pixels[:, 0]], rtol=1e-15)
    assert len(p.crossings) == 1
    c = p.crossings[0]
    assert c.distance == pytest.approx(16.0) and c.point == pytest.approx((20.0, 20.5))
    assert (c.intensity_jump, c.gradient_jump) == pytest.approx((0.3, 0.02), abs=1e-12)
    # Occluded where the line crosses it (another face owns those pixels): not marked.
    tri[15:26, :] = 7
    hidden = profile.luminance_profile(None, image, (4.0, 20.5), (36.0, 20.5), edges=edges)
    assert hidden.crossings == []
    # A line that stops short of the edge crosses nothing.
    assert profile.luminance_profile(None, image, (4.0, 30.5), (18.0, 30.5), edges=edges).crossings == []


def test_parse_line_errors():
    assert profile.parse_line("1,2,3.5,4") == (1.0, 2.0, 3.5, 4.0)
    with pytest.raises(ValueError, match="four finite numbers"):
        profile.parse_line("1,2,3")
    with pytest.raises(ValueError, match="no length"):
        profile.parse_line("1,2,1,2")


def test_widened_camera_shows_the_full_width_in_a_narrow_panel():
    cam = Camera(eye=(0.0, 1.0, 6.0), target=(0.0, 0.0, 0.0), fov_y=36.0)
    narrow = widened(cam, 3.0, 1.0)
    # A point at the right edge of the wide view projects to the right edge of the narrow one.
    half_w = np.tan(np.radians(18.0)) * 3.0 * np.linalg.norm(cam.eye)
    right = cam.target + half_w * np.cross(cam.forward(), [0.0, 1.0, 0.0]) / np.linalg.norm(
        np.cross(cam.forward(), [0.0, 1.0, 0.0])
    )
    wide_px = cam.project(right[None], (300, 100))[0, 0]
    narrow_px = narrow.project(right[None], (100, 100))[0, 0]
    assert wide_px == pytest.approx(299.5, abs=1e-6) and narrow_px == pytest.approx(99.5, abs=1e-6)
    assert widened(cam, 1.0, 3.0) is cam  # a wider view needs nothing
    ortho = Camera(projection="orthographic", ortho_height=2.0)
    assert widened(ortho, 3.0, 1.0).ortho_height == pytest.approx(6.0)


def test_compare_profile_draws_the_plot_and_prints_each_edge(tmp_path):
    from PIL import Image

    from renderer.gpu.offscreen_render import render_array
    from renderer.io.scene_file import load_default_scene
    from renderer.scene.materials import ShadingModel

    plain, with_profile = tmp_path / "plain.png", tmp_path / "profile.png"
    assert shade("compare", "--size", "160x80", "-o", str(plain)).returncode == 0
    r = shade("compare", "--size", "160x80", "--profile", "8,36,152,22", "-o", str(with_profile))
    assert r.returncode == 0, r.stderr
    assert Image.open(with_profile).size[1] == Image.open(plain).size[1] + 220  # the plot under the sheet
    scene = load_default_scene()
    for model in ShadingModel:
        p = profile.luminance_profile(scene, render_array(scene, (160, 80), model=model), (8, 36), (152, 22))
        header = next(line for line in r.stdout.splitlines() if line.startswith(f"profile {model.value}:"))
        assert f"{len(p.distance)} samples" in header and f"{len(p.crossings)} edges crossed" in header
        assert len(p.crossings) > 5
    assert r.stdout.count("  edge at ") == 3 * len(p.crossings)
    bad = shade("compare", "--size", "160x80", "--profile", "8,36,400,22", "-o", str(tmp_path / "x.png"))
    assert bad.returncode == 1 and bad.stderr.strip() == (
        "shade: error: --profile 8,36,400,22 lies outside the 160x80 panel"
    )
    assert shade("compare", "--profile", "1,2,3", "-o", str(tmp_path / "x.png")).returncode == 2


def test_default_scene_has_one_material_and_three_colours_is_a_named_scene(tmp_path):
    from renderer.io.scene_file import load_default_scene, load_packaged_scene

    spheres = [n for n in load_default_scene().walk() if n.model is not None]
    assert [n.model.value for n in spheres] == ["flat", "gouraud", "phong"]
    assert len({(n.material.diffuse, n.material.specular, n.material.shininess) for n in spheres}) == 1
    coloured = [n for n in load_packaged_scene("three_colours").walk() if n.model is not None]
    assert len({n.material.diffuse for n in coloured}) == 3
    out = tmp_path / "three.png"
    r = shade("render", "three_colours", "--size", "96x48", "-o", str(out))
    assert r.returncode == 0 and out.exists(), r.stderr
    missing = shade("render", "no_such_scene", "-o", str(tmp_path / "n.png"))
    assert missing.returncode == 1 and "nor a built-in scene (default, three_colours)" in missing.stderr
