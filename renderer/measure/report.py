"""Outputs of ``shade bench accuracy``: the terminal table, CSV, JSON (with a summary) and the plot;
and the measured table that ``shade render --error-budget`` chooses from.
"""

import csv
import json
import platform
from collections.abc import Callable
from dataclasses import fields
from datetime import UTC, datetime
from importlib import resources
from pathlib import Path

from renderer.errors import ShadeError
from renderer.measure.accuracy import TARGETS, Result, as_dicts, cheapest, convergence_orders, normals_effect

HEADER = (
    f"{'surface':<9} {'shape':<9} {'params':<34} {'variant':<14} {'normals':<8} {'tris':>7} {'rmse':>9} "
    f"{'max':>8} {'p99':>8} {'psnr':>6} {'flip':>6} {'cov':>5} {'render ms':>12} {'+readback':>9}"
)
FLIP_TARGETS = (0.05, 0.02, 0.01)


def format_params(params: dict[str, int]) -> str:
    """A shape's parameters as the tables print them: ``subdivisions=3``, ``major=96 minor=48``."""
    return " ".join(f"{k}={v}" for k, v in params.items())


def table_row(r: Result) -> str:
    star = ("*" if r.pareto else " ") + ("+" if r.pareto_flip else " ")
    params = format_params(r.params)
    flip = f"{r.flip:>6.4f}" if r.flip is not None else f"{'-':>6}"
    return (
        f"{r.surface:<9} {r.shape:<9} {params:<34} {r.variant:<14} {r.normals:<8} {r.triangles:>7} "
        f"{r.rmse:>9.2e} {r.max_error:>8.1e} {r.p99:>8.1e} {r.psnr_db:>6.1f} {flip} {r.coverage_mismatch:>5} "
        f"{r.render_ms:>6.2f}±{r.render_iqr_ms:<5.2f} {r.readback_ms:>8.2f}{star}"
    )


def machine() -> dict:
    from importlib.metadata import version

    from renderer.gpu.device import adapter_summary

    return {
        "adapter": adapter_summary(),
        "wgpu": version("wgpu"),
        "python": platform.python_version(),
        "cpu_count": __import__("os").cpu_count(),
        "platform": platform.platform(),
    }


def summary(results: list[Result]) -> dict:
    surfaces = list(dict.fromkeys(r.surface for r in results))
    budget = {}
    for s in surfaces:
        budget[s] = {}
        for target in TARGETS:
            r = cheapest(results, s, target)
            budget[s][f"{target:g}"] = (
                None
                if r is None
                else {
                    "variant": r.variant,
                    "shape": r.shape,
                    "params": r.params,
                    "normals": r.normals,
                    "triangles": r.triangles,
                    "rmse": r.rmse,
                    "render_ms": r.render_ms,
                }
            )
    return {
        "cheapest_for_flip": _cheapest_for_flip(results, surfaces),
        "indistinguishable_at": _indistinguishable(results),
        "convergence_order_analytic": convergence_orders(results, "analytic"),
        "convergence_order_averaged": convergence_orders(results, "averaged"),
        "averaged_over_analytic_rmse": normals_effect(results),
        "cheapest_for_target": budget,
    }


def _pick(r) -> dict | None:
    if r is None:
        return None
    keys = ("variant", "shape", "params", "normals", "triangles", "rmse", "flip", "render_ms")
    return {k: (r[k] if isinstance(r, dict) else getattr(r, k)) for k in keys}


def _cheapest_for_flip(results: list[Result], surfaces) -> dict:
    out = {}
    for s in surfaces:
        out[s] = {}
        for target in FLIP_TARGETS:
            ok = [r for r in results if r.surface == s and r.flip is not None and r.flip <= target]
            out[s][f"{target:g}"] = _pick(min(ok, key=lambda r: r.render_ms) if ok else None)
    return out


def _indistinguishable(results: list[Result]) -> dict:
    from renderer.measure.perceived import indistinguishable_at

    return {k: _pick(r) for k, r in indistinguishable_at(as_dicts(results)).items()}


def _cheapest_lines(cheapest: dict, error: Callable[[dict], str]) -> list[str]:
    """One line per surface and target: the cheapest configuration reaching it, with ``error(c)`` its
    measured error (RMSE or mean FLIP), or "none measured"."""
    lines = []
    for surface, targets in cheapest.items():
        for target, c in targets.items():
            what = "none measured"
            if c is not None:
                what = f"{c['variant']:<14} {c['shape']} {format_params(c['params'])} ({c['normals']}), "
                what += f"{c['triangles']:,} triangles, {error(c)}, {c['render_ms']:.2f} ms"
            lines.append(f"  {surface:<9} ≤ {target:<6} {what}")
    return lines


def flip_lines(s: dict) -> list[str]:
    """The perceived-error part of the summary: cheapest per FLIP target, and where each model becomes
    indistinguishable (renderer.measure.perceived.INDISTINGUISHABLE)."""
    from renderer.measure.perceived import INDISTINGUISHABLE

    lines = ["", "Cheapest configuration (render time) reaching each mean FLIP (what a viewer sees):"]
    lines += _cheapest_lines(s["cheapest_for_flip"], lambda c: f"FLIP {c['flip']:.4f}")
    lines += ["", f"Indistinguishable (mean FLIP ≤ {INDISTINGUISHABLE:g} from there on), analytic normals:"]
    for key, c in s["indistinguishable_at"].items():
        what = "not within the measured tessellations"
        if c is not None:
            what = f"{c['shape']} {format_params(c['params'])}, {c['triangles']:,} triangles"
            what += f" (FLIP {c['flip']:.4f})"
        lines.append(f"  {key:<40} {what}")
    return lines


def summary_lines(results: list[Result]) -> list[str]:
    s = summary(results)
    lines = ["", "Convergence order (slope of log RMSE vs log mean edge length, analytic normals):"]
    lines += [f"  {k:<40} {v:5.2f}" for k, v in s["convergence_order_analytic"].items()]
    lines += ["", "Cheapest configuration (render time) reaching each RMSE:"]
    lines += _cheapest_lines(s["cheapest_for_target"], lambda c: f"RMSE {c['rmse']:.2e}")
    lines += ["", "RMSE with averaged normals / with analytic normals (median over tessellations):"]
    lines += [f"  {k:<40} {v:5.3f}" for k, v in s["averaged_over_analytic_rmse"].items()]
    return lines + flip_lines(s)


def write_outputs(results: list[Result], out_dir: Path, meta: dict) -> dict[str, Path]:
    """accuracy.csv, .json and .png in ``out_dir``, written together (all three or none)."""
    import io

    from renderer.io.image_io import pil_writer
    from renderer.io.writer import OutputSet
    from renderer.measure.plot import pareto_image

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {k: out_dir / f"accuracy.{k}" for k in ("csv", "json", "png")}
    table = io.StringIO(newline="")
    w = csv.DictWriter(table, fieldnames=[fl.name for fl in fields(Result)])
    w.writeheader()
    w.writerows({**d, "params": format_params(d["params"])} for d in as_dicts(results))  # flat text
    doc = {"meta": meta, "summary": summary(results), "results": as_dicts(results)}
    note = f"{meta['size']}, {meta['machine']['adapter']}, median of {meta['repeats']} frames"
    with OutputSet() as out:
        out.add(paths["csv"], table.getvalue().encode("utf-8"))
        out.add(paths["json"], json.dumps(doc, indent=1).encode("utf-8"))
        out.add(
            paths["png"],
            pil_writer(
                pareto_image(as_dicts(results), note=note, flip_ppd=meta.get("flip_ppd")), paths["png"]
            ),
        )
    return paths


def metadata(size, repeats, ppd: float | None = None) -> dict:
    from renderer.measure.perceived import FLIP_PPD

    return {
        "size": f"{size[0]}x{size[1]}",
        "repeats": repeats,
        "flip_ppd": FLIP_PPD if ppd is None else ppd,
        "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "machine": machine(),
    }


# --- the measured table behind --error-budget -------------------------------------------------------

TABLE = "accuracy.json"


def load_table(path: Path | None = None) -> dict:
    """The packaged table (measured on lavapipe), or ``path``: one ``shade bench accuracy`` wrote."""
    try:
        if path is None:
            text = resources.files("renderer.io.data").joinpath(TABLE).read_text()
        else:
            from renderer.io.paths import read_text_input  # a FIFO or device here cannot hang a render

            text = read_text_input(Path(path), what="accuracy table", confined=False, limit=64 * 2**20)
        return json.loads(text)
    except (OSError, ValueError) as exc:
        raise ShadeError(
            f"cannot read the accuracy table ({exc}); shade bench accuracy -o DIR writes DIR/accuracy.json"
        ) from None
