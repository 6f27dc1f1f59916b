"""The numerical-stability catalogue behind ``shade stress`` and ``tests/test_stability.py``.

Each case renders (or evaluates the real WGSL lighting function) on the GPU in float32, checks that the
output is finite, and measures its worst error against what it must equal: a float64 reference, a
documented fallback, or the same scene made harmless (moved to the origin, normals made unit, ...).
Where a fix in the renderer addressed the case, ``before`` is the same measurement with the fix switched
off (naive world space, standard depth, uniform normal averaging), so the table shows what it bought; a
case without such a switch has no ``before``. A case whose scene must first show the effect (colour
above 1, a clipped floor) states that precondition and fails on it by itself.
"""

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from renderer.measure import metrics
from renderer.oracle import reference
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Interpolation, Material, ShadingModel
from renderer.scene.meshes import (
    Mesh,
    area_weighted_normals,
    averaged_normals,
    build_shape,
    icosphere,
    make_mesh,
)
from renderer.scene.scene import Node, Scene

SIZE = (96, 96)


@dataclass
class CaseResult:
    case: str
    worst_error: float  # after the fix (the renderer as shipped)
    tolerance: float
    nan_count: int
    before: float | None = None  # the same measurement with the fix switched off, where there is one
    detail: str = ""
    # What must hold for the measurement to mean anything (the scene really tests the case); a failed
    # precondition fails the case by itself, never by inflating worst_error.
    precondition: str = ""
    precondition_met: bool = True

    @property
    def passed(self) -> bool:
        return self.precondition_met and self.nan_count == 0 and bool(self.worst_error <= self.tolerance)


def _render(scene: Scene, model=ShadingModel.PHONG, size=SIZE, renderer=None, **kw) -> np.ndarray:
    from renderer.gpu.offscreen_render import render_array

    return render_array(scene, size, model=model, renderer=renderer, **kw)


def _ball_scene(mesh: Mesh, offset=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0), material=None) -> Scene:
    o = np.asarray(offset, dtype=np.float64)
    scene = Scene(
        camera=Camera(eye=tuple(o + np.array([0.6, 0.8, 3.0])), target=tuple(o), near=0.5, far=10.0),
        lights=[PointLight(position=tuple(o + np.array([2.0, 2.0, 2.0])), attenuation=(1.0, 0.05, 0.01))],
        ambient=(0.05, 0.05, 0.05),
    )
    scene.add(Node("ball", mesh, translate=tuple(o), scale=scale, material=material or Material()))
    return scene


# --- cases -------------------------------------------------------------------------------------------


def case_hostile_normals() -> CaseResult:
    """Zero, NaN, Inf and huge (1e20) vertex normals; opposite normals across one triangle."""
    p, f, n = icosphere(2)
    clean = make_mesh(p, f, n, "clean")
    huge = make_mesh(p, f, n * 1e20, "huge")
    worst, nans = 0.0, 0
    for model in (ShadingModel.GOURAUD, ShadingModel.PHONG):
        ref = _render(_ball_scene(clean), model)
        img = _render(_ball_scene(huge), model)  # must equal unit normals: only the direction counts
        worst = max(worst, metrics.max_error(img, ref, metrics.everywhere(ref)))
        nans += metrics.nonfinite_pixels(img)
        hostile = n.copy()
        hostile[0], hostile[1], hostile[2], hostile[3] = 0.0, np.nan, np.inf, -1e30
        a, b = f[40, 0], f[40, 1]
        hostile[b] = -hostile[a]  # opposite normals across one triangle: the interpolant crosses zero
        nans += metrics.nonfinite_pixels(_render(_ball_scene(Mesh(p, hostile, f)), model))
    return CaseResult(
        "normals: zero/NaN/Inf/1e20/opposite",
        worst,
        1e-5,
        nans,
        detail="1e20-scaled normals vs unit normals; hostile ones must stay finite",
    )


def _with_degenerates(p, f, rng) -> tuple[np.ndarray, np.ndarray]:
    """Add a repeated-vertex face, a collinear face and a 1e-6 sliver at many edges of a clean mesh."""
    extra_p, extra_f = [], []
    for k in range(0, len(f), 7):
        i, j = f[k, 0], f[k, 1]
        mid = (p[i] + p[j]) / 2.0
        sliver = mid + 1e-6 * rng.normal(size=3)
        base = len(p) + len(extra_p)
        extra_p += [mid, sliver]
        extra_f += [[i, i, j], [i, j, base], [i, j, base + 1], [j, i, base + 1]]
    return np.concatenate([p, extra_p]), np.concatenate([f, np.array(extra_f)])


def case_degenerate_triangles() -> CaseResult:
    """Repeated-vertex, collinear and 1e-6 sliver faces must not change the vertex normals."""
    p, f, _ = icosphere(3)
    dp, df = _with_degenerates(p, f, np.random.default_rng(7))
    clean = make_mesh(p, f, area_weighted_normals(p, f), "clean")
    ref = _render(_ball_scene(clean))
    fixed = _render(_ball_scene(make_mesh(dp, df, area_weighted_normals(dp, df), "degenerate")))
    naive = _render(_ball_scene(make_mesh(dp, df, averaged_normals(dp, df), "degenerate")))
    everywhere = metrics.everywhere(ref)
    after, before = metrics.max_error(fixed, ref, everywhere), metrics.max_error(naive, ref, everywhere)
    return CaseResult(
        "degenerate triangles (area-weighted normals)",
        after,
        1e-5,
        metrics.nonfinite_pixels(fixed),
        before,
        "before: uniform mean of unit face normals, slivers count fully",
    )


def _probe(p, n, material, lights, ambient=(0.0, 0.0, 0.0)):
    from renderer.gpu.device import get_device
    from renderer.gpu.probe import evaluate_lighting

    return evaluate_lighting(get_device(), np.asarray(p), np.asarray(n), material, lights, ambient)


def case_specular_behind() -> CaseResult:
    """A light behind the surface (N·L ≤ 0) gives no highlight, even where N·H > 0."""
    rng = np.random.default_rng(3)
    n = rng.normal(size=(2048, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = -3.0 * n  # every normal faces the eye at the origin: V = N
    light = DirectionalLight((0.3, 0.2, 1.0))  # travels towards +Z: L = −normalize(direction)
    m = Material(ambient=(0.0, 0.0, 0.0), diffuse=(0.5, 0.5, 0.5), specular=(1.0, 1.0, 1.0), shininess=0.5)
    out = _probe(p, n, m, [light])
    l_dir = -np.array(light.direction) / np.linalg.norm(light.direction)
    h = (l_dir + n) / np.linalg.norm(l_dir + n, axis=1, keepdims=True)
    behind = n @ l_dir <= 0
    tempting = behind & (np.sum(n * h, axis=1) > 0)  # where an ungated highlight would show
    return CaseResult(
        "specular with N·L ≤ 0",
        float(np.abs(out[behind]).max()),
        0.0,
        metrics.nonfinite_pixels(out),
        detail=f"{behind.sum()} points lit from behind ({tempting.sum()} with N·H > 0) must be exactly black",
    )


def case_shininess_extremes() -> CaseResult:
    """n = 0 (0⁰ = 1: the specular term is ks wherever N·L > 0) and n = 1e4 (finite, sharp)."""
    rng = np.random.default_rng(5)
    n = rng.normal(size=(256, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    p = -2.0 * n
    lights = [DirectionalLight((0.3, -0.5, -1.0))]
    worst, nans = 0.0, 0
    for shininess in (0.0, 1e4):
        m = Material(
            diffuse=(0.0, 0.0, 0.0), specular=(1.0, 1.0, 1.0), ambient=(0, 0, 0), shininess=shininess
        )
        gpu = _probe(p, n, m, lights)
        ref = reference.shade(p, n, (0, 0, 0), m, lights, (0, 0, 0))
        worst, nans = max(worst, float(np.abs(gpu - ref).max())), nans + metrics.nonfinite_pixels(gpu)
    # Halfway vectors exactly along N make pow(1, n) = 1 also for n = 1e4, and 0 at N·H = 0.
    return CaseResult("shininess 0 and 1e4", worst, 1e-3, nans, detail="GPU vs float64 reference")


def case_light_at_point() -> CaseResult:
    """A point light exactly at the surface point (d = 0) with attenuation (0, 0, 1); L = −V."""
    n = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8]])
    p = np.array([[0.0, 0.0, -2.0], [0.5, 0.0, -3.0]])
    m = Material(ambient=(0, 0, 0), diffuse=(0.5, 0.5, 0.5), specular=(0.25, 0.25, 0.25), shininess=8.0)
    out = np.concatenate(
        [
            _probe(p[i : i + 1], n[i : i + 1], m, [PointLight(tuple(p[i]), attenuation=(0, 0, 1))])
            for i in range(2)
        ]
    )
    # Documented fallback: L = N (head-on), fatt = min(1, 1/0) = 1, H = normalize(N + V).
    v = -p / np.linalg.norm(p, axis=1, keepdims=True)
    h = (n + v) / np.linalg.norm(n + v, axis=1, keepdims=True)
    expected = 0.5 + 0.25 * np.maximum(np.sum(n * h, axis=1), 0) ** 8
    # L = −V: the light sits on the far side of the point, straight behind it from the eye.
    behind = _probe([[0.0, 0.0, -2.0]], [[0.0, 0.0, -1.0]], m, [PointLight((0.0, 0.0, -3.0))])
    err = max(float(np.abs(out - expected[:, None]).max()), float(np.abs(behind - (0.5 + 0.25)).max()))
    return CaseResult(
        "light at the point (d = 0), L = −V",
        err,
        1e-6,
        metrics.nonfinite_pixels(out, behind),
        detail="fallbacks: L = N, fatt = 1; H = N when L = −V",
    )


def case_large_coordinates() -> CaseResult:
    """The same scene translated by 1e3 … 1e7 renders as at the origin (camera-relative rendering)."""
    from renderer.gpu.device import get_device
    from renderer.gpu.frame import Renderer

    naive = Renderer(get_device(), camera_relative=False)
    mesh = build_shape("icosphere", {"subdivisions": 3})
    ref = _render(_ball_scene(mesh))
    worst_after, worst_before, nans, rows = 0.0, 0.0, 0, []
    for exponent in (3, 5, 6, 7):
        scene = _ball_scene(mesh, offset=(10.0**exponent, -(10.0**exponent), 10.0**exponent))
        after, before = _render(scene), _render(scene, renderer=naive)
        nans += metrics.nonfinite_pixels(after)
        # Over the reference's coverage alone: a pixel the moved sphere fails to cover is an error.
        e_after = metrics.rmse(after, ref, metrics.covered(ref))
        e_before = metrics.rmse(before, ref, metrics.covered(ref))
        worst_after, worst_before = max(worst_after, e_after), max(worst_before, e_before)
        rows.append(f"1e{exponent}: {e_before:.1e} → {e_after:.1e}")
    return CaseResult(
        "large coordinates 1e3…1e7 (RMSE)", worst_after, 1e-5, nans, worst_before, "; ".join(rows)
    )


def case_depth_precision() -> CaseResult:
    """near 0.01, far 1e5, two planes 1e-4 apart at distance 100: the nearer must win everywhere."""
    from renderer.gpu.device import get_device
    from renderer.gpu.frame import Renderer

    scene = Scene(
        camera=Camera(eye=(0.0, 0.0, 0.0), target=(0.0, 0.0, -1.0), fov_y=20.0, near=0.01, far=1e5),
        lights=[DirectionalLight((0.0, 0.0, -1.0))],
        ambient=(0.0, 0.0, 0.0),
    )
    quad = build_shape("plane", {"segments": 4})
    front = Material(ambient=(0, 0, 0), diffuse=(1.0, 0.0, 0.0), specular=(0, 0, 0))
    back = Material(ambient=(0, 0, 0), diffuse=(0.0, 1.0, 0.0), specular=(0, 0, 0))
    # Tilted 30° from facing the eye, so depth varies across the image (the classic striped z-fight), the
    # far plane 1e-4 behind the near one along their normal, and drawn first: where depths tie or round
    # the wrong way, it shows.
    tilt = np.radians(60.0)
    normal = np.array([0.0, np.cos(tilt), np.sin(tilt)])
    centre = np.array([0.0, 0.0, -100.0])
    for name, offset, material in (("far", -1e-4, back), ("near", 0.0, front)):
        scene.add(
            Node(
                name,
                quad,
                translate=tuple(centre + offset * normal),
                rotate=(60, 0, 0),
                scale=(60, 1, 60),
                material=material,
            )
        )
    standard = Renderer(get_device(), reversed_z=False)
    after, before = _render(scene), _render(scene, renderer=standard)
    share = [float((im[..., 1] > im[..., 0]).mean()) for im in (after, before)]
    return CaseResult(
        "depth: planes 1e-4 apart at 100 (share wrong)",
        share[0],
        0.0,
        metrics.nonfinite_pixels(after),
        share[1],
        "share of pixels where the far plane shows through",
    )


def case_transforms() -> CaseResult:
    """Mirror (negative scale) keeps normals outward; non-uniform scale and shear stay finite and exact."""
    mesh = build_shape("icosphere", {"subdivisions": 3})
    worst, nans = 0.0, 0
    for model in ShadingModel:
        ref = _render(_ball_scene(mesh), model)
        mirrored = _render(_ball_scene(mesh, scale=(-1.0, 1.0, 1.0)), model)  # the icosphere is x-symmetric
        worst, nans = (
            max(worst, metrics.max_error(mirrored, ref, eroded=True)),
            nans + metrics.nonfinite_pixels(mirrored),
        )
        stretched = _render(_ball_scene(mesh, scale=(1.0, 1.8, 0.6)), model)
        nans += metrics.nonfinite_pixels(stretched)
    sheared = _ball_scene(mesh)
    parent = Node("shear-parent", None, rotate=(0, 0, 30), scale=(1.6, 0.7, 1.0))
    child = sheared.roots.pop()
    child.rotate = (0, 0, -50)  # rotation between non-uniform scales: a sheared world matrix
    parent.add(child)
    sheared.add(parent)
    nans += metrics.nonfinite_pixels(_render(sheared))
    return CaseResult(
        "mirror, non-uniform scale, shear",
        worst,
        1e-5,
        nans,
        detail="mirrored vs unmirrored x-symmetric icosphere",
    )


def case_bright_lights() -> CaseResult:
    """Colour above 1 is kept in the float output; the PNG clamps to 255 without wrapping."""
    from renderer.io.image_io import to_8bit

    scene = _ball_scene(build_shape("icosphere", {"subdivisions": 3}))
    scene.lights[0].color = (20.0, 20.0, 20.0)
    img = _render(scene)
    over = img[..., :3] > 1.0
    png = to_8bit(img)
    wrapped = int((png[over] != 255).sum())
    return CaseResult(
        "colour above 1 (channels not 255 in PNG)",
        float(wrapped),
        0.0,
        metrics.nonfinite_pixels(img),
        detail=f"max {img[..., :3].max():.1f}; {over.sum()} channels > 1, {wrapped} of them not 255 in PNG",
        precondition="more than 100 channels above 1",
        precondition_met=bool(over.sum() > 100),
    )


def case_subpixel_triangles() -> CaseResult:
    """A 327,680-triangle sphere covering ~50 pixels looks like the same sphere at 20,480 triangles."""
    fine = make_mesh(*icosphere(7)[:2], icosphere(7)[2], "fine")
    coarse = build_shape("icosphere", {"subdivisions": 5})
    scenes = [_ball_scene(m) for m in (fine, coarse)]
    for s in scenes:
        s.camera = Camera(eye=(0.0, 0.0, 75.0), target=(0, 0, 0), fov_y=18.0, near=1.0, far=200.0)
    a, b = (_render(s) for s in scenes)
    covered = int((a[..., 3] == 1).sum())
    mean_diff = float(abs(a[..., :3][a[..., 3] == 1].mean() - b[..., :3][b[..., 3] == 1].mean()))
    return CaseResult(
        "sub-pixel triangles (327k in ~50 px)",
        mean_diff,
        2e-3,
        metrics.nonfinite_pixels(a),
        detail=f"{covered} pixels covered; mean colour vs a 20,480-triangle sphere",
    )


def case_near_plane() -> CaseResult:
    """A floor that extends behind the camera crosses the near plane: clipped, finite, exact where seen."""
    scene = Scene(
        camera=Camera(eye=(0.0, 1.0, 0.0), target=(0.0, 0.6, -5.0), near=0.1, far=200.0),
        lights=[DirectionalLight((0.2, -1.0, -0.3))],
        ambient=(0.05, 0.05, 0.05),
    )
    floor = build_shape("plane", {"segments": 2})
    scene.add(Node("floor", floor, scale=(50.0, 1.0, 50.0), material=Material(specular=(0, 0, 0))))
    img = _render(scene, ShadingModel.PHONG)
    # With no specular, a directional light and a flat floor, the colour is one constant everywhere.
    expected = reference.shade(
        np.zeros((1, 3)),
        np.array([[0.0, 1.0, 0.0]]),
        (0, 1, 0),
        scene.roots[0].material,
        scene.lights,
        scene.ambient,
    )[0]
    covered = img[..., 3] == 1
    err = float(np.abs(img[covered][:, :3] - expected).max())
    return CaseResult(
        "triangle crossing the near plane",
        err,
        1e-6,
        metrics.nonfinite_pixels(img),
        detail="floor from under the camera to the horizon",
        precondition="the bottom quarter of the image covered (the clipped part is drawn)",
        precondition_met=bool(covered[-SIZE[1] // 4 :].all()),
    )


def incremental_drift(span: int = 4096, c0: float = 0.1, c1: float = 0.9) -> tuple[float, float]:
    """The course's incremental form I += C over a span, in float32, against direct evaluation.

    Returns (max drift of the incremental form, max error of the direct form), both vs float64.
    """
    x = np.arange(span, dtype=np.float64)
    exact = c0 + (c1 - c0) * x / (span - 1)
    step = np.float32((c1 - c0) / (span - 1))
    inc = np.empty(span, dtype=np.float32)
    acc = np.float32(c0)
    for i in range(span):
        inc[i] = acc
        acc = np.float32(acc + step)
    t = (np.arange(span, dtype=np.float32)) / np.float32(span - 1)
    direct = np.float32(c0) + np.float32(c1 - c0) * t
    return float(np.abs(inc - exact).max()), float(np.abs(direct - exact).max())


DRIFT_WIDTH = 4096


def drift_scene(width: int = DRIFT_WIDTH, height: int = 4) -> tuple[Scene, np.ndarray]:
    """(a scene whose every row is one span across the whole image, the exact colour at each column's
    pixel centre). One Gouraud triangle, seen head-on: its bottom edge a little wider than the view,
    its apex far above, so each of the few rows is a single span of ``width`` pixels; the vertex colours
    are N·L under a light along −Z (normals tilted so that the colour is 0.5 + 0.4·x / (1.01·a), a ramp
    from about 0.1 to 0.9 across the image, depending on x only)."""
    a = width / height  # with fov_y 90° at distance 1 the view spans ±a by ±1
    p = np.array([[-1.01 * a, -1.01, 0.0], [1.01 * a, -1.01, 0.0], [0.0, 1e4, 0.0]])
    nl = np.array([0.1, 0.9, 0.5])
    normals = np.stack([np.sqrt(1 - nl**2), np.zeros(3), nl], axis=1)
    ramp = make_mesh(p, np.array([[0, 1, 2]]), normals, "ramp")
    scene = Scene(
        camera=Camera(eye=(0, 0, 1.0), target=(0, 0, 0), fov_y=90.0, near=0.5, far=2.0),
        lights=[DirectionalLight((0.0, 0.0, -1.0))],
        ambient=(0.0, 0.0, 0.0),
        size=(width, height),
    )
    material = Material(ambient=(0, 0, 0), diffuse=(1.0, 1.0, 1.0), specular=(0, 0, 0))
    scene.add(Node("ramp", ramp, material=material))
    x = ((np.arange(width) + 0.5) / width * 2.0 - 1.0) * a  # pixel centres in view units
    return scene, 0.5 + 0.4 * x / (1.01 * a)


def span_errors(image: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """Per column, the worst |red − expected| over the rows of a drift_scene image."""
    return np.abs(image[..., 0].astype(np.float64) - expected[None, :]).max(axis=0)


def drift_bound(pixels: int, magnitude: float = 1.0) -> float:
    """How far the incremental form may drift after ``pixels`` steps, values up to ``magnitude``: each
    I += C rounds to within u·|I| (u = 2⁻²⁴, float32's unit roundoff), and C itself carries a rounding
    of about 4u·|ΔI| spread over the span (one division, the rounded end values), so
    |drift(n)| ≤ n·u·magnitude + 4u·magnitude + the direct form's own error (a few u, counted as 8u)."""
    u = 2.0**-24
    return (pixels + 12) * u * magnitude


def case_incremental_drift() -> CaseResult:
    """Incremental I += C drifts in float32 along long spans; evaluating each pixel directly does not.
    The renderer measures it both ways: the hardware rasterizer (barycentrics, as shipped) and the
    scanline rasterizer in ``direct`` mode evaluate each pixel; ``incremental`` (the slide's form, the
    switch turned off) accumulates along each 4,096-pixel span."""
    from dataclasses import replace

    drift, direct = incremental_drift()
    scene, expected = drift_scene()
    w, h = scene.size
    images = {
        "hardware": _render(scene, ShadingModel.GOURAUD, size=(w, h), interpolation=Interpolation.LINEAR)
    }
    for mode in ("direct", "incremental"):
        scanline = replace(scene, rasterizer="scanline", scanline_mode=mode)
        images[mode] = _render(scanline, ShadingModel.GOURAUD, size=(w, h))
    errors = {name: float(span_errors(img, expected).max()) for name, img in images.items()}
    nans = sum(metrics.nonfinite_pixels(img) for img in images.values())
    return CaseResult(
        f"incremental interpolation drift ({w} px spans)",
        errors["hardware"],
        1e-5,
        nans,
        before=errors["incremental"],
        detail=f"vs the exact ramp: scanline direct {errors['direct']:.1e}, scanline incremental (before) "
        f"within the derived bound {drift_bound(w):.1e}; float32 I += C on the CPU drifts {drift:.1e} "
        f"(direct evaluation {direct:.1e})",
        precondition="the scanline incremental drift within n·u·max|I| (+12u)",
        precondition_met=errors["incremental"] <= drift_bound(w),
    )


CASES: list[tuple[str, Callable[[], CaseResult]]] = [
    ("normals", case_hostile_normals),
    ("degenerate", case_degenerate_triangles),
    ("specular-behind", case_specular_behind),
    ("shininess", case_shininess_extremes),
    ("light-at-point", case_light_at_point),
    ("large-coordinates", case_large_coordinates),
    ("depth", case_depth_precision),
    ("transforms", case_transforms),
    ("bright", case_bright_lights),
    ("subpixel", case_subpixel_triangles),
    ("near-plane", case_near_plane),
    ("drift", case_incremental_drift),
]


def format_table(rows: list[tuple[str, CaseResult]]) -> list[str]:
    """``shade stress``'s table, one line per case, and the pass/fail count."""
    lines = [f"{'case':<18} {'worst error':>11} {'tolerance':>9} {'before fix':>10} {'NaN':>4}  result  what"]
    for name, r in rows:
        before = "—" if r.before is None else f"{r.before:.2e}"
        verdict = "pass" if r.passed else "FAIL"
        unmet = "" if r.precondition_met else f" — precondition not met: {r.precondition}"
        lines.append(
            f"{name:<18} {r.worst_error:>11.2e} {r.tolerance:>9.0e} {before:>10} {r.nan_count:>4}  "
            f"{verdict:<6}  {r.case}: {r.detail}{unmet}"
        )
    failed = sum(not r.passed for _, r in rows)
    lines.append(f"{len(rows) - failed} passed, {failed} failed")
    return lines
