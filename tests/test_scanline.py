"""The scanline rasterizer (``--rasterizer scanline``, wgsl/scanline.wgsl) against the hardware one and
the float64 oracle: the same coverage (top-left rule, pixel centres), flat bit-identical, Gouraud
``direct`` equal to ``--interpolation linear`` to float32 rounding, ``incremental`` within its drift
bound, Phong equal to the screen-space float64 image and measurably not the perspective-correct one.
Small images; each render is made once per module.
"""

from dataclasses import replace

import numpy as np
import pytest
from conftest import ROOT, shade
from PIL import Image

from renderer.app.cli import batch, build_parser
from renderer.app.render_job import render_job
from renderer.errors import ShadeError
from renderer.gpu.offscreen_render import render_array, render_display, render_outputs
from renderer.io import scene_file
from renderer.io.scene_file import load_default_scene
from renderer.measure import stress
from renderer.oracle.images import clip_corners, edge_distance, float64_images
from renderer.scene.camera import Camera
from renderer.scene.lights import PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import make_mesh
from renderer.scene.scene import Node, Scene

SIZE = (192, 96)
MODELS = list(ShadingModel)
# Measured at SIZE on lavapipe (Mesa 22.3), max over RGB: scanline Gouraud direct vs hardware linear 1.4e-6
# on interior pixels (centre ≥ 1 px from its triangle's edges), 5.9e-6 on all covered pixels; the hardware
# itself is 1.5e-6 and 8.5e-6 from the float64 screen-space image there: the vertex colours' float32
# rounding dominates, and at a centre 0.001 px from an edge both evaluate nearly degenerate steps.
INTERIOR_TOL = 3e-6
COVERED_TOL = 1.5e-5
INCREMENTAL_TOL = INTERIOR_TOL + stress.drift_bound(2 * SIZE[0])  # a span and the rows above it


def _scanline(scene: Scene, mode: str) -> Scene:
    return replace(scene, rasterizer="scanline", scanline_mode=mode)


@pytest.fixture(scope="module")
def default():
    scene = load_default_scene()
    images = {}
    for model in MODELS:
        linear = Interpolation.LINEAR if model is ShadingModel.GOURAUD else None
        images["hardware", model] = render_array(scene, SIZE, model, linear)
        images["hardware-perspective", model] = render_array(scene, SIZE, model)
        for mode in ("direct", "incremental"):
            images[mode, model] = render_array(_scanline(scene, mode), SIZE, model)
    return scene, images, float64_images(scene, SIZE)


def _colour_error(a: np.ndarray, b: np.ndarray, where: np.ndarray) -> float:
    return float(np.abs(a[..., :3].astype(np.float64) - b[..., :3]).max(axis=2)[where].max())


@pytest.mark.parametrize("mode", ["direct", "incremental"])
@pytest.mark.parametrize("model", MODELS)
def test_coverage_is_the_hardwares(default, model, mode):
    """The same pixel centres covered (and by the same node); any that differ lie on an edge."""
    scene, images, _ = default
    hw, sc = images["hardware", model], images[mode, model]
    differ = (hw[..., 3] == 1) != (sc[..., 3] == 1)
    assert differ.sum() <= 0.001 * SIZE[0] * SIZE[1]
    if differ.any():
        distance = edge_distance(clip_corners(scene, SIZE), SIZE, np.argwhere(differ))
        assert distance.max() < 1e-3, distance.max()


def test_flat_is_bit_identical(default):
    _, images, _ = default
    for mode in ("direct", "incremental"):
        np.testing.assert_array_equal(images[mode, ShadingModel.FLAT], images["hardware", ShadingModel.FLAT])


def test_gouraud_direct_and_incremental_equal_the_linear_interpolation(default):
    _, images, (exact, raster) = default
    hw = images["hardware", ShadingModel.GOURAUD]
    direct, incremental = images["direct", ShadingModel.GOURAUD], images["incremental", ShadingModel.GOURAUD]
    covered = (hw[..., 3] == 1) & (direct[..., 3] == 1)
    interior = raster.margin >= 1.0
    assert _colour_error(direct, hw, covered) <= COVERED_TOL
    assert _colour_error(direct, hw, interior) <= INTERIOR_TOL
    assert _colour_error(direct, exact["gouraud-linear"], interior) <= INTERIOR_TOL
    assert _colour_error(incremental, hw, interior) <= INCREMENTAL_TOL
    assert _colour_error(incremental, hw, covered) <= COVERED_TOL + stress.drift_bound(2 * SIZE[0])


def test_phong_is_the_screen_space_oracle_and_not_the_perspective_one(default):
    """The slide interpolates position and normal in screen space; the hardware perspective-correctly.
    Each equals its own float64 image; between them is the perspective error, far above rounding."""
    _, images, (exact, raster) = default
    interior = raster.margin >= 1.0
    for mode in ("direct", "incremental"):
        assert _colour_error(images[mode, ShadingModel.PHONG], exact["phong-linear"], interior) < 2e-5
    hw = images["hardware-perspective", ShadingModel.PHONG]
    assert _colour_error(hw, exact["phong"], interior) < 2e-5
    lesson = _colour_error(images["direct", ShadingModel.PHONG], hw, interior)
    assert lesson > 1e-2, lesson  # measured 6.3e-2 on the default scene's floor


def test_outputs_and_display_image_match_the_hardware_path():
    scene = load_default_scene()
    size = (96, 48)
    hw = render_outputs(scene, size, ShadingModel.GOURAUD, Interpolation.LINEAR)
    sc = render_outputs(_scanline(scene, "direct"), size, ShadingModel.GOURAUD)
    np.testing.assert_array_equal(sc["id"], hw["id"])
    covered = hw["id"] >= 0
    assert (sc["depth"][~covered] == 0).all() and (sc["normal"][~covered] == 0).all()
    # The view depth is perspective-correct in both ((depth/w) / (1/w) here): equal to float32 rounding.
    assert np.abs(sc["depth"] - hw["depth"])[covered].max() <= 2e-6 * hw["depth"].max()
    norm = np.linalg.norm(sc["normal"][covered], axis=1)
    assert np.abs(norm - 1).max() < 1e-5
    flat = _scanline(scene, "incremental")
    np.testing.assert_array_equal(
        render_display(flat, size, ShadingModel.FLAT), render_display(scene, size, "flat")
    )


def test_drift_grows_with_the_span_and_stays_within_its_bound():
    """One span per row across 4,096 pixels: the incremental form's error after n pixels is within the
    derived n·u·max|I| bound at every n and grows with n; the direct form stays at rounding."""
    scene, expected = stress.drift_scene()
    errors = {}
    for mode in ("direct", "incremental"):
        img = render_array(_scanline(scene, mode), scene.size, ShadingModel.GOURAUD)
        errors[mode] = stress.span_errors(img, expected)
    lengths = (64, 256, 1024, 4096)
    inc = [errors["incremental"][:n].max() for n in lengths]
    for n, e in zip(lengths, inc, strict=True):
        assert e <= stress.drift_bound(n), (n, e)
    assert inc[-1] > 10 * inc[0] and inc[-1] > 20 * errors["direct"].max()
    assert errors["direct"].max() < 1e-6


def _triangles(points: np.ndarray, faces) -> Scene:
    """A scene of raw triangles (screen-filling camera at z = 1, looking down −Z) under a point light."""
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    scene = Scene(
        camera=Camera(eye=(0, 0, 1.0), target=(0, 0, 0), fov_y=90.0, near=0.1, far=10.0),
        lights=[PointLight((0.3, 0.5, 2.0))],
        ambient=(0.1, 0.1, 0.1),
    )
    mesh = make_mesh(np.asarray(points, dtype=np.float64), np.asarray(faces), normals, "raw")
    scene.add(Node("raw", mesh, material=Material()))
    return scene


HOSTILE = {
    # repeated vertex, collinear, a 1e-6 sliver, a needle across the image under a quarter pixel thick
    "degenerate": ([[0, 0, 0], [0, 0, 0], [0.5, 0.5, 0], [-1, -1, 0], [0, 0, 0], [1, 1, 0], [0, 0, 0],
                    [0.5, 0, 0], [0.5, 1e-6, 0], [-1, -0.75, 0], [1, 0.75, 0], [1, 0.77, 0]],
                   [[0, 1, 2], [3, 4, 5], [6, 7, 8], [9, 10, 11]]),
    "off-screen": ([[5, 5, 0], [6, 5, 0], [5, 6, 0], [-3, -0.5, 0], [-1.2, 0.5, 0], [-2.5, 0, -1]],
                   [[0, 1, 2], [3, 4, 5]]),
    "huge": ([[-1e4, -1e4, 0], [1e4, -1e4, 0], [0, 1e4, 0]], [[0, 1, 2]]),
    # from beside the eye to behind it: the near plane cuts it (and the eye plane w = 0)
    "near-plane": ([[-0.5, -0.3, 0.5], [0.5, -0.3, 0.5], [0.0, -0.3, 3.0], [-2, -0.5, -2], [2, -0.5, -2],
                    [0, -0.5, 1.5]], [[0, 1, 2], [3, 4, 5]]),
}  # fmt: skip


@pytest.mark.parametrize("case", HOSTILE)
def test_hostile_triangles_draw_what_the_hardware_draws(case):
    scene = _triangles(*HOSTILE[case])
    size = (64, 48)
    hw = render_array(scene, size, ShadingModel.GOURAUD, Interpolation.LINEAR)
    assert (hw[..., 3] == 1).sum() >= 4  # each case has something on screen to agree about
    for mode in ("direct", "incremental"):
        sc = render_array(_scanline(scene, mode), size, ShadingModel.GOURAUD)
        assert np.isfinite(sc).all()
        differ = (hw[..., 3] == 1) != (sc[..., 3] == 1)
        assert differ.sum() <= 2, (mode, np.argwhere(differ)[:5])
        both = (hw[..., 3] == 1) & (sc[..., 3] == 1)
        if both.any():
            assert _colour_error(sc, hw, both) < 1e-4, mode


def test_what_the_scanline_path_cannot_do_is_one_line_each():
    scene = _scanline(load_default_scene(), "direct")
    with pytest.raises(ShadeError, match="msaa 1"):
        render_array(scene, (32, 16), msaa=4)
    with pytest.raises(ShadeError, match="screen space"):
        render_array(scene, (32, 16), ShadingModel.GOURAUD, Interpolation.PERSPECTIVE)
    textured = load_default_scene()
    node = textured.drawables()[0][0]
    node.mesh = replace(node.mesh, colors=np.ones((len(node.mesh.positions), 3)))
    with pytest.raises(ShadeError, match="untextured meshes only"):
        render_array(_scanline(textured, "direct"), (32, 16))


def test_cli_render_scene_file_and_batch_select_the_rasterizer(tmp_path):
    """``--rasterizer scanline`` (CLI), ``rasterizer = "scanline"`` (scene file) and a batch job's key all
    reach the scanline path: the flat PNG is byte-identical to the hardware's, the Gouraud one is not
    (perspective-correct by default on the hardware, screen-space on the scanline path)."""
    common = ("--size", "48x24", "-q")
    hw = shade("render", *common, "--model", "flat", "-o", tmp_path / "hw.png")
    sc = shade("render", *common, "--model", "flat", "--rasterizer", "scanline", "-o", tmp_path / "sc.png")
    assert hw.returncode == 0 and sc.returncode == 0, hw.stderr + sc.stderr
    assert (tmp_path / "hw.png").read_bytes() == (tmp_path / "sc.png").read_bytes()
    source = ROOT / "tests" / "scenes" / "torus_cube.toml"
    (tmp_path / "s.toml").write_text(
        'rasterizer = "scanline"\nscanline_mode = "direct"\n' + source.read_text()
    )
    scene = scene_file.load_scene_file(tmp_path / "s.toml")
    assert (scene.rasterizer, scene.scanline_mode) == ("scanline", "direct")
    argv = ["batch", str(source), "--rasterizer", "scanline", "--models", "gouraud", "-o", str(tmp_path)]
    jobs = batch.build_jobs(build_parser().parse_args(argv))[0]
    assert [(j.rasterizer, j.scanline_mode) for j in jobs] == [("scanline", None)]
    plain = batch.build_jobs(build_parser().parse_args(argv[:2] + argv[4:]))[0]
    assert "rasterizer" not in plain[0].spec()  # unset: the digests of existing manifests hold
    result = render_job(jobs[0])
    assert result.ok, result.error
    png = np.asarray(Image.open(jobs[0].outputs["color"]))
    scene.scanline_mode = "incremental"
    np.testing.assert_array_equal(png, render_display(scene, (128, 128), "gouraud")[..., :3])


@pytest.mark.parametrize(
    ("args", "code", "message"),
    [
        (("--rasterizer", "scanlines"), 2, "must be one of hardware, scanline; got 'scanlines'"),
        (("--rasterizer", "scanline", "--msaa", "4"), 1, "msaa 1"),
        (
            ("--rasterizer", "scanline", "--interpolation", "perspective", "--model", "gouraud"),
            1,
            "screen space",
        ),
        (("--scanline-mode", "sideways"), 2, "must be one of incremental, direct; got 'sideways'"),
    ],
)
def test_cli_refusals_are_one_line(tmp_path, args, code, message):
    r = shade("render", "--size", "16x8", "-o", tmp_path / "x.png", *args)
    assert r.returncode == code and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "x.png").exists()


def test_nodes_sharing_a_mesh_keep_their_own_vertices():
    """Each node's vertex pass writes its own buffer: two nodes of one mesh are drawn where each is."""
    scene = _triangles([[-0.9, -0.5, 0], [-0.1, -0.5, 0], [-0.5, 0.4, 0]], [[0, 1, 2]])
    node = scene.roots[0]
    scene.add(Node("twin", node.mesh, translate=(1.0, 0.0, 0.0), material=node.material))
    hw = render_array(scene, (64, 32), ShadingModel.GOURAUD, Interpolation.LINEAR)
    sc = render_array(_scanline(scene, "direct"), (64, 32), ShadingModel.GOURAUD)
    assert (hw[..., 3] == 1)[:, 32:].sum() > 50
    np.testing.assert_array_equal(sc[..., 3], hw[..., 3])


def test_a_viewport_draws_into_its_part_of_the_target_only():
    """The demo's side-by-side panels: a viewport of a larger target, the rest kept (clear=False)."""
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer

    renderer = get_renderer()
    scene = load_default_scene()
    images = []
    for s in (scene, _scanline(scene, "direct")):
        target = Offscreen(renderer.device, (96, 40))
        renderer.render(s, target.target, model="flat", viewport=(0, 0, 96, 40))
        renderer.render(s, target.target, model="flat", viewport=(50, 4, 40, 30), clear=False)
        images.append(target.read())
        target.destroy()
    np.testing.assert_array_equal(images[1], images[0])


def test_edges_through_pixel_centres_follow_the_hardwares_top_left_rule():
    """Ties decided by the fill rule: an orthographic camera, one unit a pixel, and two triangles that
    share a diagonal through pixel centres, with horizontal and vertical edges on centre rows and columns.
    Every centre on a shared edge goes to exactly one triangle, and each to the one the hardware picks."""

    def at(px, py):  # pixel coordinates (y down) → world, on a 32×32 view of 32 units
        return [px - 16.0, 16.0 - py, 0.0]

    corners = [at(2.5, 2.5), at(20.5, 2.5), at(2.5, 20.5), at(20.5, 20.5), at(26.0, 9.5), at(29.5, 29.25)]
    scene = _triangles(corners, [[0, 2, 1], [1, 2, 3], [1, 3, 4], [3, 5, 4]])
    scene.camera = Camera(eye=(0, 0, 1.0), target=(0, 0, 0), projection="orthographic", ortho_height=32.0,
                          near=0.5, far=2.0)  # fmt: skip
    node = scene.roots[0]
    scene.roots = []  # one node per triangle, so the id output says which triangle took a centre
    for i, face in enumerate(node.mesh.faces):
        points = node.mesh.positions[face]
        scene.add(Node(f"t{i}", make_mesh(points, np.array([[0, 1, 2]]), node.mesh.normals[face], "t")))
    size = (32, 32)
    hw = render_outputs(scene, size, ShadingModel.FLAT)["id"]
    on_centres = (hw >= 0).sum()
    assert on_centres > 300 and (hw == 0).any() and (hw == 1).any()
    assert all(hw[22 - k, k] in (0, 1) for k in range(3, 20))  # the shared diagonal's centres: no gap
    assert (hw[2, 3:20] == 0).all()  # the top edge's centres are inside (top-left rule)
    for mode in ("direct", "incremental"):
        np.testing.assert_array_equal(
            render_outputs(_scanline(scene, mode), size, ShadingModel.FLAT)["id"], hw
        )


def test_nodes_of_one_pipeline_are_one_dispatch_per_pass():
    """Eight nodes with one model and material: one batch, so the frame is 4 dispatches (a vertex pass
    and three walks), and each node is still drawn with its own Model and Material blocks (its place and
    its id) and its own triangle keys: coverage and ids as the hardware's, Gouraud as its linear one."""
    from renderer.gpu.offscreen_render import get_renderer

    sphere = load_default_scene().roots[1]
    scene = Scene(camera=Camera(eye=(0.0, 0.0, 9.0), fov_y=40.0), lights=[PointLight((2.0, 3.0, 6.0))])
    for i in range(8):
        scene.add(Node(f"ball {i}", sphere.mesh, translate=((i % 4) * 1.6 - 2.4, (i // 4) * 1.6 - 0.8, 0.0)))
    size = (128, 64)
    hardware = render_outputs(scene, size, ShadingModel.GOURAUD, Interpolation.LINEAR)
    scan = render_outputs(_scanline(scene, "direct"), size, ShadingModel.GOURAUD)
    assert get_renderer().scanline.dispatches == 4
    assert len(np.unique(hardware["id"])) == 9  # every ball is in view, and the background
    np.testing.assert_array_equal(scan["id"], hardware["id"])
    covered = hardware["id"] >= 0
    assert _colour_error(scan["color"], hardware["color"], covered) < COVERED_TOL
