"""Run time against error: sweep model × interpolation × surface × tessellation × normals against the
exact images of ``renderer.oracle.analytic``, and summarise (Pareto fronts, convergence orders, budgets).

Errors are measured in linear RGB on rgba32float readback, over the pixels both the mesh and the exact
surface cover, eroded by one pixel so silhouette pixels (where the two disagree on coverage) are left
out; those are counted separately as the coverage mismatch. Times are medians over repeated warm frames,
the GPU synchronised by a readback before the clock is read: ``render_ms`` waits by reading one texel,
``readback_ms`` reads the whole float image.
"""

import math
import statistics
from dataclasses import asdict, dataclass, field

import numpy as np

from renderer.measure import metrics, timing
from renderer.measure.perceived import FLIP_PPD, display_flip
from renderer.measure.variants import VARIANTS
from renderer.oracle.analytic import Surface, exact_image
from renderer.scene import transforms
from renderer.scene.camera import Camera
from renderer.scene.lights import DirectionalLight, PointLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.meshes import build_shape, triangle_count
from renderer.scene.scene import Node, Scene

NORMALS = ("analytic", "averaged")
TARGETS = (1e-2, 3e-3, 1e-3, 3e-4)


@dataclass
class Study:
    """One analytic surface, how to tessellate it, and how it is placed (the node's rotate and scale)."""

    name: str
    kind: str  # the analytic surface in model space: "sphere" or "torus"
    families: list[tuple[str, list[dict]]]  # (shape, parameter sets from coarse to fine)
    bounding_radius: float
    rotate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)

    @property
    def surface(self) -> Surface:
        return Surface(self.name, transforms.trs((0, 0, 0), self.rotate, self.scale), self.kind)


STUDIES = {
    "sphere": Study(
        "sphere",
        "sphere",
        [
            ("icosphere", [{"subdivisions": s} for s in range(1, 7)]),
            ("uv_sphere", [{"segments": n, "rings": n // 2} for n in (12, 24, 48, 96, 192)]),
        ],
        1.0,
    ),
    "torus": Study(
        "torus",
        "torus",
        [("torus", [{"major_segments": 2 * k, "minor_segments": k} for k in (6, 12, 24, 48, 96, 192)])],
        1.35,
        rotate=(35.0, 0.0, 0.0),
    ),
    # A sphere under a non-uniform scale: its curvature varies over the surface.
    "ellipsoid": Study(
        "ellipsoid",
        "sphere",
        [("icosphere", [{"subdivisions": s} for s in range(1, 7)])],
        1.3,
        rotate=(20.0, 30.0, 0.0),
        scale=(1.3, 0.8, 1.0),
    ),
}

MATERIAL = Material(
    ambient=(1.0, 1.0, 1.0), diffuse=(0.6, 0.45, 0.35), specular=(0.5, 0.5, 0.5), shininess=32.0
)
LIGHTS = [
    PointLight(position=(2.5, 2.5, 3.5), attenuation=(1.0, 0.02, 0.005)),
    DirectionalLight(direction=(1.0, 0.3, -0.5), color=(0.15, 0.15, 0.2)),
]
AMBIENT = (0.08, 0.08, 0.08)


def study_camera(study: Study) -> Camera:
    direction = np.array([0.0, 0.25, 1.0]) / np.linalg.norm([0.0, 0.25, 1.0])
    dist = study.bounding_radius / math.sin(math.radians(20.0)) * 1.1
    return Camera(eye=tuple(direction * dist), target=(0.0, 0.0, 0.0), fov_y=40.0, near=0.5, far=20.0)


def study_scene(study: Study, shape: str, params: dict, normals: str) -> Scene:
    scene = Scene(camera=study_camera(study), lights=list(LIGHTS), ambient=AMBIENT)
    mesh = build_shape(shape, params, normals)
    scene.add(Node(study.name, mesh, rotate=study.rotate, scale=study.scale, material=MATERIAL))
    return scene


@dataclass
class Result:
    surface: str
    shape: str
    params: dict[str, int]  # the shape's tessellation parameters, e.g. {"subdivisions": 3}
    level: int
    variant: str
    normals: str
    triangles: int
    vertices: int
    bytes_uploaded: int
    edge: float  # mean edge length, world units
    rmse: float
    max_error: float
    p99: float
    psnr_db: float  # peak 1.0 (linear)
    coverage_mismatch: int
    pixels: int
    render_ms: float
    render_iqr_ms: float
    readback_ms: float
    readback_iqr_ms: float
    pareto: bool = False
    # Mean FLIP of the display image against the exact one's (renderer.measure.perceived, 67 ppd unless
    # the sweep says otherwise): the error a viewer sees; and the front of render time against it.
    flip: float | None = None
    pareto_flip: bool = False


def error_metrics(image: np.ndarray, exact: np.ndarray) -> dict:
    """The metrics module's error statistics over the pixels both cover, eroded by one pixel, and the
    silhouette disagreement counted apart."""
    mismatch = int((metrics.covered(image) != metrics.covered(exact)).sum())
    return {**metrics.error_stats(image, exact, eroded=True), "coverage_mismatch": mismatch}


def mean_edge_length(mesh, world_from_model: np.ndarray) -> float:
    p = transforms.transform_points(world_from_model, mesh.positions)
    f = mesh.faces
    e = np.concatenate([p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 1]], p[f[:, 0]] - p[f[:, 2]]])
    return float(np.linalg.norm(e, axis=1).mean())


def time_frames(renderer, scene, offscreen, model, interpolation, repeats: int) -> tuple:
    """(render median, IQR, readback median, IQR) in ms, and the last float image."""
    images = []

    def render_only():
        renderer.render(scene, offscreen.target, model=model, interpolation=interpolation)
        offscreen.sync()

    def with_readback():
        renderer.render(scene, offscreen.target, model=model, interpolation=interpolation)
        images[:] = [offscreen.read()]

    # Two untimed frames first: pipeline creation, upload, driver caches.
    render = timing.time_frames(render_only, repeats, warmup=2)
    readback = timing.time_frames(with_readback, repeats, warmup=0)
    return render["median_ms"], render["iqr_ms"], readback["median_ms"], readback["iqr_ms"], images[0]


@dataclass
class Sweep:
    size: tuple[int, int] = (512, 512)
    surfaces: list[str] = field(default_factory=lambda: list(STUDIES))
    variants: list[str] = field(default_factory=lambda: list(VARIANTS))
    normals: list[str] = field(default_factory=lambda: list(NORMALS))
    max_triangles: int = 200_000
    repeats: int = 7
    ppd: float = FLIP_PPD  # FLIP's viewing distance, pixels per degree

    def configurations(self):
        for surface in self.surfaces:
            study = STUDIES[surface]
            for shape, levels in study.families:
                for level, params in enumerate(levels):
                    if triangle_count(shape, params) > self.max_triangles:
                        continue
                    for normals in self.normals:
                        variants = [
                            v for v in self.variants if not (v == "flat" and normals != self.normals[0])
                        ]
                        if variants:
                            yield surface, shape, level, params, normals, variants

    def count(self) -> int:
        return sum(len(c[-1]) for c in self.configurations())


# This process's exact images and offscreen target, kept across configurations (and across the tasks a
# Dask worker runs for a distributed sweep): the exact image is the same for every tessellation.
_cache: dict = {}


def _exact(surface: str, size: tuple[int, int]) -> np.ndarray:
    if ("exact", surface, size) not in _cache:
        study = STUDIES[surface]
        _cache["exact", surface, size] = exact_image(
            study.surface, study_camera(study), size, MATERIAL, LIGHTS, AMBIENT, (0.0, 0.0, 0.0)
        )
    return _cache["exact", surface, size]


def _offscreen(renderer, size: tuple[int, int]):
    from renderer.gpu.offscreen import Offscreen

    if _cache.get("offscreen_size") != size:
        if "offscreen" in _cache:
            _cache["offscreen"].destroy()
        _cache["offscreen"], _cache["offscreen_size"] = Offscreen(renderer.device, size, 1), size
    return _cache["offscreen"]


def run_configuration(sweep: Sweep, configuration: tuple) -> list[Result]:
    """The results of one of ``sweep.configurations()`` (every variant of one tessellation), on this
    process's renderer: the unit a distributed sweep sends to a worker."""
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.shading.variants import variant as shader_variant

    renderer = get_renderer()
    offscreen = _offscreen(renderer, sweep.size)
    surface, shape, level, params, normals, variants = configuration
    study = STUDIES[surface]
    scene = study_scene(study, shape, params, normals)
    node = scene.roots[0]
    edge = mean_edge_length(node.mesh, study.surface.world_from_model)
    results = []
    for variant in variants:
        model, interpolation = VARIANTS[variant].model, VARIANTS[variant].interpolation
        r_ms, r_iqr, rb_ms, rb_iqr, image = time_frames(
            renderer, scene, offscreen, model, interpolation, sweep.repeats
        )
        gpu_mesh = renderer.gpu_mesh(node, shader_variant(model).vertex_layout)
        flat = model is ShadingModel.FLAT
        results.append(
            Result(
                surface=surface,
                shape=shape,
                params=dict(params),
                level=level,
                variant=variant,
                normals="face" if flat else normals,
                triangles=node.mesh.triangle_count,
                vertices=gpu_mesh.vertices,
                bytes_uploaded=gpu_mesh.bytes_uploaded,
                edge=edge,
                **error_metrics(image, _exact(surface, sweep.size)),
                flip=display_flip(image, _exact(surface, sweep.size), sweep.ppd),
                render_ms=r_ms,
                render_iqr_ms=r_iqr,
                readback_ms=rb_ms,
                readback_iqr_ms=rb_iqr,
            )
        )
    renderer.forget(node)  # the next tessellation replaces this one: free its buffers
    return results


def run_sweep(sweep: Sweep, on_result=lambda r, i, n: None, run_all=None) -> list[Result]:
    """Every configuration, in the sweep's order. ``run_all(configurations, done)``, when given, runs
    ``run_configuration`` for each somewhere else (a Dask cluster) and calls ``done(i, results)`` as each
    finishes, in any order; the results are put back in the sweep's order, so they are the same rows."""
    configurations = list(sweep.configurations())
    total = sweep.count()
    by_configuration: dict[int, list[Result]] = {}
    finished = []

    def done(i: int, rs: list[Result]) -> None:
        by_configuration[i] = rs
        for r in rs:
            finished.append(r)
            on_result(r, len(finished), total)

    if run_all is None:
        for i, c in enumerate(configurations):
            done(i, run_configuration(sweep, c))
    else:
        run_all(configurations, done)
    results = [r for i in range(len(configurations)) for r in by_configuration[i]]
    mark_pareto(results)
    return results


def mark_pareto(results: list[Result]) -> None:
    """Per surface: a configuration is on the front when nothing is both faster and more accurate — by
    RMSE (``pareto``) and by perceived error, mean FLIP (``pareto_flip``)."""
    for surface in {r.surface for r in results}:
        best = math.inf
        for r in sorted((r for r in results if r.surface == surface), key=lambda r: (r.render_ms, r.rmse)):
            r.pareto = r.rmse < best
            best = min(best, r.rmse)
        best = math.inf
        seen = [r for r in results if r.surface == surface and r.flip is not None]
        for r in sorted(seen, key=lambda r: (r.render_ms, r.flip)):
            r.pareto_flip = r.flip < best
            best = min(best, r.flip)


def cheapest(results: list[Result], surface: str, target: float) -> Result | None:
    ok = [r for r in results if r.surface == surface and r.rmse <= target]
    return min(ok, key=lambda r: r.render_ms) if ok else None


def convergence_orders(results: list[Result], normals: str = "analytic") -> dict:
    """Slope of log(RMSE) against log(mean edge length), per surface, tessellation family and variant."""
    out = {}
    keys = {(r.surface, r.shape, r.variant) for r in results}
    for surface, shape, variant in sorted(keys):
        want = "face" if variant == "flat" else normals
        rs = sorted(
            (
                r
                for r in results
                if (r.surface, r.shape, r.variant, r.normals) == (surface, shape, variant, want)
            ),
            key=lambda r: r.edge,
        )
        if len(rs) >= 3:
            slope = np.polyfit(np.log([r.edge for r in rs]), np.log([r.rmse for r in rs]), 1)[0]
            out[f"{surface}/{shape}/{variant}"] = float(slope)
    return out


def normals_effect(results: list[Result]) -> dict:
    """Median over tessellations of RMSE(averaged) / RMSE(analytic), per surface and variant."""
    pairs: dict = {}
    index = {(r.surface, r.shape, r.level, r.variant, r.normals): r for r in results}
    for (surface, shape, level, variant, normals), r in index.items():
        if normals == "averaged" and (surface, shape, level, variant, "analytic") in index:
            ref = index[(surface, shape, level, variant, "analytic")]
            pairs.setdefault(f"{surface}/{variant}", []).append(r.rmse / ref.rmse)
    return {k: float(statistics.median(v)) for k, v in sorted(pairs.items())}


def as_dicts(results: list[Result]) -> list[dict]:
    return [asdict(r) for r in results]


def _render_row(row: dict, size: tuple[int, int]) -> np.ndarray:
    """The display frame of one table row's configuration, re-rendered."""
    from renderer.gpu.offscreen_render import get_renderer

    study = STUDIES[row["surface"]]
    normals = NORMALS[0] if row["normals"] == "face" else row["normals"]
    scene = study_scene(study, row["shape"], row["params"], normals)
    renderer = get_renderer()
    offscreen = _offscreen(renderer, size)
    v = VARIANTS[row["variant"]]
    renderer.render(scene, offscreen.target, model=v.model, interpolation=v.interpolation)
    image = offscreen.read()
    renderer.forget(scene.roots[0])
    return image


def add_flip(table: dict, ppd: float = FLIP_PPD, progress=lambda i, n: None) -> dict:
    """``table`` (a ``shade bench accuracy`` JSON document) with ``flip`` set on every result and
    ``meta["flip_ppd"]``; every other figure is left as it was."""
    w, h = (int(v) for v in table["meta"]["size"].split("x"))
    results = table["results"]
    for i, row in enumerate(results):
        row["flip"] = display_flip(_render_row(row, (w, h)), _exact(row["surface"], (w, h)), ppd)
        progress(i + 1, len(results))
    table["meta"]["flip_ppd"] = ppd
    return table
