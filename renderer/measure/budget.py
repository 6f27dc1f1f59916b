"""``shade render --error-budget E``: re-tessellate built-in spheres and tori with the cheapest measured
configuration (model, tessellation, normals) whose RMSE is at most E.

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


def choose(results: list[dict], surface: str, budget: float, model: ShadingModel | None) -> dict | None:
    ok = [r for r in results if r["surface"] == surface and r["rmse"] <= budget]
    if model is not None:
        ok = [r for r in ok if variant(r["variant"]).model is model]
    return min(ok, key=lambda r: r["render_ms"]) if ok else None


def apply_error_budget(
    scene: Scene, budget: float, forced_model: ShadingModel | None = None, table_path: Path | None = None
) -> list[str]:
    """Change the scene in place; returns one line per node saying what was picked (or why nothing).
    ``table_path``: a ``shade bench accuracy`` JSON to choose from instead of the packaged table."""
    if not budget > 0:
        raise ShadeError(f"--error-budget must be positive, got {budget}")
    table = load_table(table_path)
    results, meta = table["results"], table["meta"]
    lines = []
    for node in scene.walk():
        surface = _surface(node)
        if surface is None:
            continue
        pick = choose(results, surface, budget, forced_model)
        if pick is None:
            best = min((r["rmse"] for r in results if r["surface"] == surface), default=float("nan"))
            raise ShadeError(
                f"node {node.name!r}: no measured configuration reaches RMSE {budget:g} on the {surface} "
                f"(best measured: {best:.2e})"
            )
        normals = "analytic" if pick["normals"] == "face" else pick["normals"]
        node.mesh = build_shape(pick["shape"], pick["params"], normals)
        picked = variant(pick["variant"])
        node.model, node.interpolation = picked.model, picked.interpolation
        lines.append(
            f"{node.name}: {picked.name}, {pick['shape']} {format_params(pick['params'])} "
            f"({pick['normals']} normals), "
            f"{pick['triangles']:,} triangles: RMSE {pick['rmse']:.2e} ≤ {budget:g} at "
            f"{pick['render_ms']:.2f} ms on the {surface} benchmark "
            f"({meta['size']}, {meta['machine']['adapter']})"
        )
    if not lines:
        lines.append("error budget: no built-in sphere or torus in the scene; nothing changed")
    return lines
