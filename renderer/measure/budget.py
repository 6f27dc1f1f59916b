"""``shade render --error-budget E``: re-tessellate built-in spheres and tori with the cheapest measured
configuration (model, tessellation, normals) whose RMSE is at most E — or, with ``flip:E``, whose mean
ꟻLIP against the exact image is at most E: the cheapest a viewer at that distance (``--ppd``, the
table's own by default) would not tell from the exact image, when E is small (docs/flip.md).

The figures come from ``shade bench accuracy`` (the packaged ``renderer/io/data/accuracy.json``, or a
table of the user's own given with ``--accuracy-table``), measured on the benchmark's reference view of
each surface; they are a guide for other views, not a guarantee.
"""

from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.measure.report import format_params, load_table
from renderer.measure.variants import variant
from renderer.scene.materials import ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Scene

SURFACE_OF_SHAPE = {"icosphere": "sphere", "uv_sphere": "sphere", "torus": "torus"}


def _surface(node) -> str | None:
    if node.mesh is None or node.mesh.shape is None:
        return None
    surface = SURFACE_OF_SHAPE.get(node.mesh.shape[0])
    if surface == "sphere" and not np.allclose(node.scale, node.scale[0]):
        surface = "ellipsoid"  # a non-uniformly scaled sphere
    return surface


METRICS = ("rmse", "flip")


def parse_budget(text: str) -> tuple[str, float]:
    """``E`` or ``rmse:E`` → ("rmse", E); ``flip:E`` → ("flip", E); E a finite number > 0."""
    metric, _, value = text.rpartition(":")
    metric = metric.strip().lower() or "rmse"
    try:
        number = float(value)
    except ValueError:
        number = float("nan")
    if metric not in METRICS or not 0 < number < float("inf"):
        raise ShadeError(f"expected E, rmse:E or flip:E (E a finite number > 0), got {text!r}")
    return metric, number


def choose(
    results: list[dict], surface: str, budget: float, model: ShadingModel | None, metric: str = "rmse"
) -> dict | None:
    ok = [r for r in results if r["surface"] == surface and r.get(metric) is not None and r[metric] <= budget]
    if model is not None:
        ok = [r for r in ok if variant(r["variant"]).model is model]
    return min(ok, key=lambda r: r["render_ms"]) if ok else None


def _check_flip_table(meta: dict, results: list[dict], ppd: float | None) -> None:
    measured = meta.get("flip_ppd")
    if measured is None or not any(r.get("flip") is not None for r in results):
        raise ShadeError(
            "this accuracy table has no FLIP figures; measure one with shade bench accuracy -o DIR "
            "--save-table FILE and pass --accuracy-table FILE"
        )
    if ppd is not None and abs(ppd - measured) > 1e-3 * measured:
        raise ShadeError(
            f"the table's FLIP figures are for {measured:.1f} pixels per degree, not {ppd:g}: measure at "
            f"yours with shade bench accuracy --ppd {ppd:g} --save-table FILE, then --accuracy-table FILE"
        )


def apply_error_budget(
    scene: Scene,
    budget,
    forced_model: ShadingModel | None = None,
    table_path: Path | None = None,
    ppd: float | None = None,
) -> list[str]:
    """Change the scene in place; returns one line per node saying what was picked (or why nothing).
    ``budget``: an RMSE, or (metric, value) with metric "rmse" or "flip" (mean ꟻLIP at the table's
    ``flip_ppd``; ``ppd``, when given, must be that one). ``table_path``: a ``shade bench accuracy``
    JSON to choose from instead of the packaged table."""
    metric, budget = budget if isinstance(budget, tuple) else ("rmse", budget)
    if not budget > 0:
        raise ShadeError(f"--error-budget must be positive, got {budget}")
    table = load_table(table_path)
    results, meta = table["results"], table["meta"]
    if metric == "flip":
        _check_flip_table(meta, results, ppd)
    label = "RMSE" if metric == "rmse" else f"mean FLIP ({meta.get('flip_ppd', 0):.1f} ppd)"
    lines = []
    for node in scene.walk():
        surface = _surface(node)
        if surface is None:
            continue
        pick = choose(results, surface, budget, forced_model, metric)
        if pick is None:
            values = [r[metric] for r in results if r["surface"] == surface and r.get(metric) is not None]
            raise ShadeError(
                f"node {node.name!r}: no measured configuration reaches {label} {budget:g} on the {surface} "
                f"(best measured: {min(values, default=float('nan')):.2e})"
            )
        normals = "analytic" if pick["normals"] == "face" else pick["normals"]
        node.mesh = build_shape(pick["shape"], pick["params"], normals)
        picked = variant(pick["variant"])
        node.model, node.interpolation = picked.model, picked.interpolation
        lines.append(
            f"{node.name}: {picked.name}, {pick['shape']} {format_params(pick['params'])} "
            f"({pick['normals']} normals), "
            f"{pick['triangles']:,} triangles: {label} {pick[metric]:.2e} ≤ {budget:g} at "
            f"{pick['render_ms']:.2f} ms on the {surface} benchmark "
            f"({meta['size']}, {meta['machine']['adapter']})"
        )
    if not lines:
        lines.append("error budget: no built-in sphere or torus in the scene; nothing changed")
    return lines
