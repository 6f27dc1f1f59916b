"""``shade bench scanline``: the scanline rasterizer beside the hardware one. Coverage agreement and value
differences on the built-in scenes and the meshes in meshes/ (textures and vertex colours set aside:
the scanline path draws untextured meshes), and warm frame times with triangles/s and megapixels/s,
the two rasterizers alternated frame by frame so that load on a shared machine hits both alike.
"""

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from renderer.oracle.images import clip_corners, edge_distance
from renderer.scene.materials import Interpolation, ShadingModel

MESHES = Path(__file__).resolve().parents[2] / "meshes"
MODES = ("direct", "incremental")


@dataclass
class CoverageRow:
    name: str
    mode: str
    triangles: int
    covered: int  # pixel centres the hardware covers
    differ: int  # pixel centres one covers and the other not
    farthest: float  # the largest distance (px) of a differing centre from a projected edge (float64)
    gouraud: float  # max |scanline Gouraud − hardware linear| where both cover, same node
    gouraud_p99: float

    @property
    def agreement(self) -> float:
        return 1.0 - self.differ / max(self.covered, 1)


def untextured(scene):
    """The scene with textures and vertex colours taken off (the same meshes otherwise)."""
    for node, _ in scene.drawables():
        node.material = replace(node.material, texture=None)
        if node.mesh.colors is not None or node.mesh.uvs is not None:
            node.mesh = replace(node.mesh, colors=None, uvs=None)
    return scene


def inputs() -> list[tuple[str, object]]:
    """(name, scene) of the built-in scenes and every mesh file in meshes/, framed as ``shade render``."""
    from renderer.io import mesh_files, scene_file

    out = [(name, scene_file.load_packaged_scene(name)) for name in scene_file.packaged_scenes()]
    for path in sorted(MESHES.iterdir()):
        if path.suffix.lower() in mesh_files.SUFFIXES:
            out.append((path.name, scene_file.scene_for_mesh(path)))
    return [(name, untextured(scene)) for name, scene in out]


def coverage_row(name: str, scene, size: tuple[int, int], mode: str, hardware: dict) -> CoverageRow:
    from renderer.gpu.offscreen_render import render_outputs

    scan = render_outputs(
        replace(scene, rasterizer="scanline", scanline_mode=mode), size, ShadingModel.GOURAUD
    )
    hw_cov, sc_cov = hardware["id"] >= 0, scan["id"] >= 0
    differ = np.argwhere(hw_cov != sc_cov)
    farthest = 0.0
    if len(differ):
        clip = clip_corners(scene, size)
        front = (clip[..., 3] > 0).all(axis=1)  # the edge distance needs triangles in front of the eye
        farthest = float(edge_distance(clip[front], size, differ).max())
    same = hw_cov & sc_cov & (hardware["id"] == scan["id"])
    diff = np.abs(scan["color"][..., :3] - hardware["color"][..., :3]).max(axis=2)[same]
    triangles = sum(n.mesh.triangle_count for n, _ in scene.drawables())
    worst, p99 = (float(diff.max()), float(np.quantile(diff, 0.99))) if diff.size else (0.0, 0.0)
    return CoverageRow(name, mode, triangles, int(hw_cov.sum()), len(differ), farthest, worst, p99)


def coverage(size: tuple[int, int], progress=lambda msg: None) -> list[CoverageRow]:
    from renderer.gpu.offscreen_render import render_outputs

    rows = []
    for name, scene in inputs():
        progress(f"coverage: {name}")
        hardware = render_outputs(scene, size, ShadingModel.GOURAUD, Interpolation.LINEAR)
        rows += [coverage_row(name, scene, size, mode, hardware) for mode in MODES]
    return rows


def format_coverage(rows: list[CoverageRow], size: tuple[int, int]) -> list[str]:
    lines = [
        f"coverage at {size[0]}x{size[1]}, scanline vs hardware (Gouraud; hardware: linear)",
        f"{'input':<22} {'mode':<11} {'triangles':>9} {'covered':>8} {'differ':>6} {'agree %':>8} "
        f"{'farthest px':>11} {'Gouraud max':>11} {'p99':>8}",
    ]
    for r in rows:
        lines.append(
            f"{r.name:<22} {r.mode:<11} {r.triangles:>9,} {r.covered:>8,} {r.differ:>6} "
            f"{100 * r.agreement:>8.3f} {r.farthest:>11.1e} {r.gouraud:>11.1e} {r.gouraud_p99:>8.1e}"
        )
    return lines


def _timed(renderer, target, scene, model) -> float:
    t = time.perf_counter()
    renderer.render(scene, target.target, model=model)
    target.sync()
    return time.perf_counter() - t


def speed(size: tuple[int, int], repeats: int, progress=lambda msg: None) -> list[tuple]:
    """(case, model, triangles, hardware ms, scanline incremental ms, scanline direct ms): medians of warm
    frames (render only, the GPU waited for by a one-texel read), the three alternated frame by frame."""
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.io.scene_file import load_default_scene
    from renderer.scene.camera import Camera
    from renderer.scene.lights import PointLight
    from renderer.scene.meshes import build_shape
    from renderer.scene.scene import Node, Scene

    renderer = get_renderer()
    target = Offscreen(renderer.device, size)
    cases = [("default scene", load_default_scene())]
    for subdivisions in (2, 4, 6):
        ball = Scene(camera=Camera(eye=(0.0, 0.0, 2.6), fov_y=50.0), lights=[PointLight((2.0, 2.0, 3.0))])
        ball.add(Node("ball", build_shape("icosphere", {"subdivisions": subdivisions}, "analytic")))
        cases.append((f"icosphere {subdivisions}", ball))
    # Sixteen nodes of one mesh and material: one batch, so 4 dispatches a frame (it was 4 per node).
    grid = Scene(camera=Camera(eye=(0.0, 0.0, 9.0), fov_y=40.0), lights=[PointLight((2.0, 3.0, 6.0))])
    ball = build_shape("icosphere", {"subdivisions": 2}, "analytic")
    for i in range(16):
        position = ((i % 4) * 1.6 - 2.4, (i // 4) * 1.6 - 2.4, 0.0)
        grid.add(Node(f"ball {i}", ball, translate=position, scale=(0.7, 0.7, 0.7)))
    cases.append(("16 nodes", grid))
    rows = []
    for name, scene in cases:
        triangles = sum(n.mesh.triangle_count for n, _ in scene.drawables())
        variants = [scene] + [replace(scene, rasterizer="scanline", scanline_mode=m) for m in MODES[::-1]]
        for model in ShadingModel:
            progress(f"speed: {name} {model.value}")
            for s in variants:  # warm: pipelines, uploads
                _timed(renderer, target, s, model)
            times = [[_timed(renderer, target, s, model) for s in variants] for _ in range(repeats)]
            rows.append((name, model.value, triangles, *(1e3 * np.median(times, axis=0))))
    target.destroy()
    return rows


def format_speed(rows: list[tuple], size: tuple[int, int], repeats: int) -> list[str]:
    megapixels = size[0] * size[1] / 1e6
    lines = [
        f"warm frames at {size[0]}x{size[1]}, median of {repeats}, the three alternated; Mtri/s = "
        "triangles / frame time, MP/s = image megapixels / frame time",
        f"{'case':<14} {'model':<8} {'triangles':>9} {'hardware ms':>11} {'scan incr ms':>12} "
        f"{'scan dir ms':>11} {'hw Mtri/s':>9} {'scan Mtri/s':>11} {'hw MP/s':>8} {'scan MP/s':>9}",
    ]
    for name, model, tris, hw, inc, direct in rows:
        lines.append(
            f"{name:<14} {model:<8} {tris:>9,} {hw:>11.2f} {inc:>12.2f} {direct:>11.2f} "
            f"{tris / hw / 1e3:>9.2f} {tris / inc / 1e3:>11.2f} {megapixels / hw * 1e3:>8.1f} "
            f"{megapixels / inc * 1e3:>9.1f}"
        )
    return lines
