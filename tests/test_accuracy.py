"""The accuracy benchmark: its ground truth is right, and the errors it measures behave as theory says."""

import csv
import itertools
import json
import math
from importlib import resources

import numpy as np
import pytest
from conftest import shade
from PIL import Image

from renderer.measure import accuracy, metrics
from renderer.measure.variants import VARIANTS
from renderer.oracle import reference
from renderer.oracle.analytic import Surface, _torus_sdf, camera_rays, exact_image, intersect
from renderer.oracle.raster_reference import rasterize
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.meshes import build_shape

SPHERE = Surface("sphere", np.eye(4), "sphere")


def test_sphere_rays_hit_the_closed_form_points():
    d = 3.0
    cam = Camera(eye=(0.0, 0.0, d), fov_y=40.0)
    size = (65, 65)  # odd: the centre pixel's centre is on the optical axis
    dirs, origin = camera_rays(cam, size)
    p, n, hit = intersect(SPHERE, origin, dirs)
    np.testing.assert_allclose(p[32, 32], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(p[hit], axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(n[hit], p[hit], atol=1e-12)
    # The nearest of the two roots: the hit faces the eye.
    assert (np.sum(n[hit] * (origin - p[hit]), axis=-1) > 0).all()
    # On the axis the silhouette is a circle of angular radius asin(1/d): compare the pixel count.
    radius_px = math.tan(math.asin(1.0 / d)) / math.tan(math.radians(20.0)) * size[1] / 2
    assert abs(hit.sum() / (math.pi * radius_px**2) - 1.0) < 0.02


def test_torus_hits_lie_on_the_surface_and_are_the_nearest():
    surf = Surface("torus", transforms.rotate_xyz((35.0, 0.0, 0.0)), "torus")
    cam = accuracy.study_camera(accuracy.STUDIES["torus"])
    dirs, origin = camera_rays(cam, (48, 48))
    p, _n, hit = intersect(surf, origin, dirs)
    assert 0.2 < hit.mean() < 0.8
    q = transforms.transform_points(np.linalg.inv(surf.world_from_model), p[hit])
    big, small = 1.0, 0.35
    implicit = (np.sum(q * q, axis=1) + big**2 - small**2) ** 2 - 4 * big**2 * (q[:, 0] ** 2 + q[:, 2] ** 2)
    assert np.abs(implicit).max() < 1e-9
    # Nothing of the torus lies on the ray before the hit (sampled densely).
    t_hit = np.linalg.norm(p[hit] - origin, axis=1)
    model_from_world = np.linalg.inv(surf.world_from_model)
    for s in np.linspace(0.0, 0.999, 200):
        pts = origin + (s * t_hit)[:, None] * dirs[hit]
        assert (_torus_sdf(transforms.transform_points(model_from_world, pts), big, small) > -1e-12).all()
    # Rays that miss really miss: the closest approach of the distance function stays positive.
    miss_dirs = dirs[~hit]
    for s in np.linspace(0.0, 12.0, 400):
        pts = origin + s * miss_dirs
        assert (_torus_sdf(transforms.transform_points(model_from_world, pts), big, small) > -1e-9).all()


def test_exact_sphere_image_agrees_with_fine_float64_tessellations():
    """An independent path to the same image: float64 rasterization of ever finer icospheres with
    interpolated exact normals converges to the ray-cast image."""
    study = accuracy.STUDIES["sphere"]
    cam, size = accuracy.study_camera(study), (96, 96)
    exact = exact_image(SPHERE, cam, size, accuracy.MATERIAL, accuracy.LIGHTS, accuracy.AMBIENT, (0, 0, 0))
    errors = []
    for s in (2, 3, 4):
        mesh = build_shape("icosphere", {"subdivisions": s})
        tri_p, tri_n = mesh.positions[mesh.faces], mesh.normals[mesh.faces]
        clip = np.concatenate([tri_p, np.ones((*tri_p.shape[:2], 1))], -1) @ cam.clip_from_world(1.0).T
        r = rasterize(clip, size)
        inside = metrics.erode((r.tri >= 0) & (exact[..., 3] == 1))
        idx = r.tri[inside]
        b = r.bary_persp[inside]
        p = np.einsum("kc,kcd->kd", b, tri_p[idx])
        n = np.einsum("kc,kcd->kd", b, tri_n[idx])
        colour = reference.shade(p, n, cam.eye, accuracy.MATERIAL, accuracy.LIGHTS, accuracy.AMBIENT)
        errors.append(float(np.sqrt(np.mean((colour - exact[inside][:, :3]) ** 2))))
    assert errors[0] > 3 * errors[1] > 9 * errors[2] and errors[2] < 1e-3, errors


@pytest.fixture(scope="module")
def sphere_sweep():
    sweep = accuracy.Sweep(
        size=(192, 192), surfaces=["sphere"], normals=["analytic"], max_triangles=20_480, repeats=1
    )
    return [r for r in accuracy.run_sweep(sweep) if r.shape == "icosphere"]


def _rmse(results, variant, level):
    return next(r.rmse for r in results if r.variant == variant and r.level == level)


def test_phong_beats_gouraud_beats_flat_at_equal_tessellation(sphere_sweep):
    for level in (1, 2, 3, 4):  # subdivisions 2..5; at 1, Gouraud's missed highlight makes it worse than flat
        assert _rmse(sphere_sweep, "phong", level) < _rmse(sphere_sweep, "gouraud", level)
        assert _rmse(sphere_sweep, "gouraud", level) < _rmse(sphere_sweep, "flat", level)


@pytest.mark.parametrize(
    ("variant", "low", "high"),
    [("flat", 0.8, 1.2), ("gouraud", 1.4, 2.2), ("gouraud-linear", 1.4, 2.2), ("phong", 1.8, 2.2)],
)
def test_errors_fall_with_tessellation_at_the_expected_order(sphere_sweep, variant, low, high):
    rs = sorted((r for r in sphere_sweep if r.variant == variant), key=lambda r: r.level)
    assert all(a.rmse > b.rmse for a, b in itertools.pairwise(rs))
    order = accuracy.convergence_orders(rs)[f"sphere/icosphere/{variant}"]
    assert low <= order <= high, f"{variant}: order {order:.2f}"


def test_metrics_and_pareto_on_synthetic_data():
    exact = np.zeros((8, 8, 4))
    exact[..., 3] = 1.0
    image = exact.astype(np.float32).copy()
    image[4, 4, 0] = 0.5
    m = accuracy.error_metrics(image, exact)
    assert m["pixels"] == 36 and m["max_error"] == 0.5 and m["coverage_mismatch"] == 0
    assert m["rmse"] == pytest.approx(math.sqrt(0.25 / (36 * 3)))

    def r(ms, rmse):
        return accuracy.Result(
            surface="s", shape="x", params={}, level=0, variant="flat", normals="face", triangles=1,
            vertices=1, bytes_uploaded=1, edge=1.0, rmse=rmse, max_error=0, p99=0, psnr_db=0,
            coverage_mismatch=0, pixels=1, render_ms=ms, render_iqr_ms=0, readback_ms=ms, readback_iqr_ms=0,
        )  # fmt: skip

    rs = [r(1, 0.1), r(2, 0.2), r(3, 0.05), r(4, 0.05), r(5, 0.01)]
    accuracy.mark_pareto(rs)
    assert [x.pareto for x in rs] == [True, False, True, False, True]
    assert accuracy.cheapest(rs, "s", 0.06).render_ms == 3


def test_quick_sweep_writes_table_csv_json_and_plot(tmp_path):
    out = tmp_path / "acc"
    packaged = resources.files("renderer.io.data").joinpath("accuracy.json").read_bytes()
    r = shade("bench", "accuracy", "--quick", "--surfaces", "sphere,torus", "--max-triangles", "1280",
              "-o", out, "--save-table", tmp_path / "mine.json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert resources.files("renderer.io.data").joinpath("accuracy.json").read_bytes() == packaged
    assert (tmp_path / "mine.json").read_bytes() == (out / "accuracy.json").read_bytes()
    # --error-budget reads the user's table when told to: this 256x256 sweep, not the packaged 512x512 one.
    picked = shade("render", "--error-budget", "0.05", "--accuracy-table", tmp_path / "mine.json",
                   "-o", tmp_path / "b.png")  # fmt: skip
    assert picked.returncode == 0 and "on the sphere benchmark (256x256" in picked.stdout, picked.stderr
    picked = shade("render", "--error-budget", "flip:0.2", "--accuracy-table", tmp_path / "mine.json",
                   "-o", tmp_path / "f.png")  # fmt: skip
    assert picked.returncode == 0 and "mean FLIP (67.0 ppd)" in picked.stdout, picked.stderr
    assert "reaching each mean FLIP" in r.stdout and "Indistinguishable" in r.stdout
    assert "variant" in r.stdout and "Convergence order" in r.stdout and "Cheapest configuration" in r.stdout
    with open(out / "accuracy.csv") as f:
        rows = list(csv.DictReader(f))
    # sphere: icosphere 1-3 and uv 12/24 (5 levels); torus: 12x6, 24x12 (2 levels); 7 configs each
    assert len(rows) == (5 + 2) * 7
    assert all(float(row["rmse"]) > 0 for row in rows)
    assert all(0 < float(row["flip"]) < 1 for row in rows)  # every configuration differs visibly a little
    doc = json.loads((out / "accuracy.json").read_text())
    assert doc["meta"]["size"] == "256x256" and "llvmpipe" in doc["meta"]["machine"]["adapter"]
    assert Image.open(out / "accuracy.png").size == (2 * 460, 2 * 400 + 46)  # rows: RMSE, FLIP; legend


def test_plot_draws_the_flip_front_in_its_own_row():
    from renderer.measure.plot import PANEL_H, pareto_image

    table = json.loads(resources.files("renderer.io.data").joinpath("accuracy.json").read_text())
    rows = [r for r in table["results"] if r["surface"] == "sphere"]
    both = np.asarray(pareto_image(rows))
    rmse_only = np.asarray(pareto_image([{**r, "flip": None} for r in rows]))
    assert both.shape[0] == rmse_only.shape[0] + PANEL_H
    assert (both[:PANEL_H] == rmse_only[:PANEL_H]).all()  # the RMSE row is as it was
    assert (both[PANEL_H : 2 * PANEL_H] < 128).any(axis=2).sum() > 1000  # axes, labels, points, front
    # Another front by FLIP (every point on it) changes the FLIP row alone.
    moved = np.asarray(pareto_image([{**r, "pareto_flip": True} for r in rows]))
    assert (moved[:PANEL_H] == both[:PANEL_H]).all()
    assert (moved[PANEL_H : 2 * PANEL_H] != both[PANEL_H : 2 * PANEL_H]).any(axis=2).sum() > 500


def test_bad_sweep_options_are_one_line(tmp_path):
    for args in (["--surfaces", "cone"], ["--models", "toon"], ["--max-triangles", "1"]):
        r = shade("bench", "accuracy", *args, "-o", tmp_path)
        assert r.returncode != 0 and len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_error_budget_picks_the_cheapest_measured_configuration(tmp_path):
    from renderer.io.scene_file import load_default_scene
    from renderer.measure.budget import apply_error_budget
    from renderer.measure.report import load_table

    table = load_table()["results"]
    scene = load_default_scene()
    lines = apply_error_budget(scene, 3e-3)
    spheres = [n for n in scene.walk() if n.mesh.shape and n.mesh.shape[0] == "icosphere"]
    assert len(lines) == len(spheres) == 3
    ok = [r for r in table if r["surface"] == "sphere" and r["rmse"] <= 3e-3]
    best = min(ok, key=lambda r: r["render_ms"])
    for node in spheres:
        assert node.model is VARIANTS[best["variant"]].model
        assert node.mesh.shape[0] == best["shape"]
    assert all("≤ 0.003" in line for line in lines)


def test_error_budget_from_the_command_line(tmp_path):
    r = shade("render", "--error-budget", "1e-3", "--size", "96x48", "-o", tmp_path / "b.png")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("RMSE") == 3 and (tmp_path / "b.png").exists()
    r = shade("render", "--error-budget", "1e-9", "-o", tmp_path / "c.png")
    assert r.returncode == 1 and "no measured configuration reaches RMSE 1e-09" in r.stderr
    assert not (tmp_path / "c.png").exists()


def test_flip_budget_picks_the_cheapest_configuration_a_viewer_cannot_tell_apart():
    from renderer.io.scene_file import load_default_scene
    from renderer.measure.budget import apply_error_budget
    from renderer.measure.report import load_table

    table = load_table()
    assert table["meta"]["flip_ppd"] == pytest.approx(67.02, abs=0.01)
    rows = table["results"]
    assert all(0.0 <= r["flip"] <= 1.0 for r in rows)
    scene = load_default_scene()
    lines = apply_error_budget(scene, ("flip", 0.02))
    ok = [r for r in rows if r["surface"] == "sphere" and r["flip"] <= 0.02]
    best = min(ok, key=lambda r: r["render_ms"])
    for node in (n for n in scene.walk() if n.mesh.shape and n.mesh.shape[0] in ("icosphere", "uv_sphere")):
        assert node.model is VARIANTS[best["variant"]].model and node.mesh.shape[0] == best["shape"]
    assert all("mean FLIP (67.0 ppd)" in line and "≤ 0.02" in line for line in lines)
    # The README's claim: on the sphere, flat needs 16x Phong's triangles before a viewer at 67 ppd cannot
    # tell it from the exact image (mean FLIP ≤ 0.01 from there on).
    from renderer.measure.perceived import indistinguishable_at

    seen = indistinguishable_at(rows)
    flat, phong = seen["sphere/icosphere/flat"], seen["sphere/icosphere/phong"]
    assert flat["triangles"] == 16 * phong["triangles"]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--error-budget", "flip:x"], "expected E, rmse:E or flip:E"),
        (["--error-budget", "ssim:0.1"], "expected E, rmse:E or flip:E"),
        (
            ["--error-budget", "flip:0.05", "--ppd", "30"],
            "the table's FLIP figures are for 67.0 pixels per degree",
        ),
        (["--error-budget", "flip:1e-9"], "no measured configuration reaches mean FLIP (67.0 ppd) 1e-09"),
    ],
)
def test_flip_budget_errors_are_one_line(tmp_path, args, message):
    r = shade("render", *args, "--size", "64x32", "-o", tmp_path / "x.png")
    assert r.returncode in (1, 2) and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, (
        r.stderr
    )
