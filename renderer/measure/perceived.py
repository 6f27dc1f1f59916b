"""Perceived error of the accuracy study: the mean ꟻLIP of each configuration's display image against the
exact image's, at a viewing distance (default 67 pixels per degree) — what ``shade bench accuracy``'s FLIP
column, its Pareto front by perceived error, ``--error-budget flip:E`` and the README's claims use.

Both images are compared as a viewer sees them: the 8-bit sRGB display image (the PNG), the whole frame
(background included: it is part of what is seen, and equal in both). ``accuracy.add_flip`` fills the
figures into a table measured before the column existed (it re-renders the study's configurations, so it
lives with the study: this module imports nothing of it).
"""

import math

import numpy as np

from renderer.measure.flip import DEFAULT_PPD, flip

FLIP_PPD = DEFAULT_PPD
# "Indistinguishable" in the README's claims: a mean FLIP at most this — below the 0.015 that ±1 level of
# 8-bit noise on every pixel measures (docs/flip.md), so below what quantization alone shows.
INDISTINGUISHABLE = 0.01


def display_flip(image: np.ndarray, exact: np.ndarray, ppd: float = FLIP_PPD) -> float:
    """Mean ꟻLIP of two linear float frames (H, W, 4) as their 8-bit display images."""
    from renderer.io.image_io import to_8bit

    return flip(to_8bit(exact), to_8bit(image), ppd=ppd, magma=False).mean


def pareto_by_flip(rows: list[dict]) -> set[int]:
    """Indices of the rows on each surface's front of render time against mean FLIP."""
    front = set()
    for surface in {r["surface"] for r in rows}:
        best = math.inf
        mine = [(i, r) for i, r in enumerate(rows) if r["surface"] == surface and r.get("flip") is not None]
        for i, r in sorted(mine, key=lambda ir: (ir[1]["render_ms"], ir[1]["flip"])):
            if r["flip"] < best:
                front.add(i)
            best = min(best, r["flip"])
    return front


def indistinguishable_at(rows: list[dict], threshold: float = INDISTINGUISHABLE) -> dict:
    """Per surface and variant (analytic normals where there is a choice): the coarsest tessellation whose
    mean FLIP is at most ``threshold`` and stays so at every finer one measured, or None."""
    out: dict = {}
    keys = sorted({(r["surface"], r["shape"], r["variant"]) for r in rows})
    for surface, shape, variant in keys:
        want = "face" if variant == "flat" else "analytic"
        rs = sorted(
            (
                r
                for r in rows
                if (r["surface"], r["shape"], r["variant"], r["normals"]) == (surface, shape, variant, want)
            ),
            key=lambda r: r["triangles"],
        )
        pick = None
        for r in reversed(rs):  # from the finest down, while it stays below the threshold
            if r.get("flip") is None or r["flip"] > threshold:
                break
            pick = r
        out[f"{surface}/{shape}/{variant}"] = pick
    return out
