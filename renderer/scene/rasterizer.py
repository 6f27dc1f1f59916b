"""Which rasterizer draws a scene: the GPU's own (the default) or the course's scanline algorithm run in a
compute shader (wgsl/scanline.wgsl, docs/scanline.md), and how the scanline one evaluates its values."""

from enum import StrEnum


class Rasterizer(StrEnum):
    HARDWARE = "hardware"  # the GPU's rasterizer: barycentric interpolation, perspective-correct
    SCANLINE = "scanline"  # the course's edge walk and spans in WGSL compute, screen-space interpolation


class ScanlineMode(StrEnum):
    """How the scanline rasterizer gets each value along edges and spans."""

    INCREMENTAL = "incremental"  # the slide's I += C: rounding accumulates along the walk
    DIRECT = "direct"  # I = I1 + (y − y1)·C12 and I_P + (x − x_P)·C_PQ at every row and pixel
