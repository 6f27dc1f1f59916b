"""``shade bench nodes``: the frame time of many small nodes, as the per-node path draws them today.

N icospheres of 80 triangles (one shared mesh, a material each) on a square grid, all in view, Phong,
8-bit display readback; each scene has its own Renderer on the one device (so switching scenes between
frames does not rewrite another scene's uniforms) and the scenes' warm frames are alternated round by
round; medians. The off-screen case adds nodes beside the visible grid, outside the same camera's view.
A cProfile of static frames (nothing changed, no uniform written) gives the Python time per node (all
of it but lock waits: the readback waiting for the GPU), and within it shade's own functions and
wgpu-py's. The moderngl per-object loop is not implemented here yet: it is reported as skipped, with
the reason.
"""

import math
import time

import numpy as np

from renderer.scene.camera import Camera
from renderer.scene.lights import PointLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

SPACING = 2.5  # sphere centres apart (radius 1)


def grid_scene(visible: int, hidden: int = 0) -> Scene:
    """``visible`` spheres on a square grid framed by the camera; ``hidden`` more in a row far to its
    side, outside the view (the camera is the same whatever ``hidden``)."""
    side = math.ceil(math.sqrt(visible))
    extent = (side - 1) * SPACING / 2
    distance = (extent + 1.5) / math.tan(math.radians(20)) + 1.0  # fov_y 40: the grid fills the view
    scene = Scene(
        camera=Camera(eye=(0.0, 0.0, distance), target=(0.0, 0.0, 0.0), near=1.0, far=distance + 10),
        lights=[PointLight(position=(extent, extent, distance))],
    )
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i in range(visible):
        x, y = (i % side) * SPACING - extent, (i // side) * SPACING - extent
        scene.add(Node(f"s{i}", mesh, translate=(x, y, 0.0), material=Material(diffuse=(0.7, 0.3, 0.2))))
    for i in range(hidden):  # 40 view-widths to the right, in rows: outside the frustum, in front of the eye
        x, y = 40 * distance + (i % side) * SPACING, (i // side) * SPACING - extent
        scene.add(Node(f"h{i}", mesh, translate=(x, y, 0.0), material=Material(diffuse=(0.7, 0.3, 0.2))))
    return scene


class _Case:
    """One scene, its own Renderer and 8-bit target; ``frame()`` renders and reads back."""

    def __init__(self, label: str, scene: Scene, size: tuple[int, int]):
        from renderer.gpu.device import get_device
        from renderer.gpu.frame import Renderer
        from renderer.gpu.offscreen_render import new_target

        self.label, self.scene = label, scene
        self.renderer = Renderer(get_device())
        self.target = new_target(self.renderer.device, size, 1, display=True, srgb=True).read_in_frame()
        self.times: list[float] = []

    def frame(self):
        stats = self.renderer.render(self.scene, self.target.target, model=ShadingModel.PHONG)
        image = self.target.read_display()
        return stats, image


def cases(counts: list[int], offscreen: bool, size: tuple[int, int]) -> list[_Case]:
    made = [_Case(f"{n:,} visible", grid_scene(n), size) for n in counts]
    if offscreen:
        made.append(_Case("1,000 visible + 9,000 off-screen", grid_scene(1000, 9000), size))
    return made


def run(
    counts: list[int], offscreen: bool, size: tuple[int, int], rounds: int, frames: int, progress
) -> list[dict]:
    """Warm frames of each case, alternated: ``rounds`` rounds of ``frames`` timed frames per case."""
    all_cases = cases(counts, offscreen, size)
    rows = []
    for case in all_cases:
        stats, image = case.frame()  # first frame: pipelines, upload, uniforms
        case.first = stats
        case.lit = int((image[..., :3].max(axis=2) > 0).sum())
    for r in range(rounds):
        for case in all_cases:
            progress(f"round {r + 1}/{rounds}: {case.label}")
            for _ in range(frames):
                t = time.perf_counter()
                stats, _ = case.frame()
                case.times.append(time.perf_counter() - t)
            case.last = stats
    for case in all_cases:
        rows.append(
            {
                "label": case.label,
                "nodes": len(case.scene.roots),
                "median_ms": 1e3 * float(np.median(case.times)),
                "iqr_ms": 1e3 * float(np.subtract(*np.percentile(case.times, [75, 25]))),
                "draws": case.last.draws,
                "culled": case.last.culled,
                "uniform_writes": case.last.uniform_writes,
                "lit_pixels": case.lit,
            }
        )
    return rows


def profile_static(n: int, size: tuple[int, int], frames: int) -> dict:
    """cProfile of ``frames`` static frames of ``n`` visible nodes: Python time per node per frame in
    shade's own functions (renderer/) and in wgpu-py's, and the costliest functions."""
    import cProfile
    import io
    import pstats

    case = _Case(f"{n}", grid_scene(n), size)
    case.frame()
    case.frame()
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(frames):
        stats, _ = case.frame()
    profiler.disable()
    p = pstats.Stats(profiler)
    own = wgpu = wait = 0.0
    for (filename, _, name), (_, _, tottime, _, _) in p.stats.items():
        if "/renderer/" in filename:
            own += tottime
        elif "/wgpu/" in filename:
            wgpu += tottime
        elif "acquire" in name:  # waiting on a lock: the readback waiting for the GPU, not Python work
            wait += tottime
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(12)
    per = 1e6 / (frames * n)
    return {
        "nodes": n,
        "frames": frames,
        "uniform_writes": stats.uniform_writes,
        "own_us_per_node": own * per,
        "wgpu_us_per_node": wgpu * per,
        "total_us_per_node": (p.total_tt - wait) * per,
        "wait_us_per_node": wait * per,
        "top": out.getvalue(),
    }


def moderngl_status() -> str:
    try:
        import moderngl  # noqa: F401
    except ImportError as exc:
        return (
            f"moderngl per-object loop: skipped (moderngl not importable: {exc}; pip install -e '.[peers]')"
        )
    return "moderngl per-object loop: skipped (not implemented in this bench yet; moderngl is installed)"


def format_rows(rows: list[dict], size: tuple[int, int], rounds: int, frames: int) -> list[str]:
    lines = [
        f"shade bench nodes: icospheres of 80 triangles, {size[0]}x{size[1]}, Phong, 8-bit display readback; "
        f"warm frames, {rounds} rounds x {frames} frames per case, alternated; median (IQR)",
        f"{'case':>34}  {'frame ms':>16}  {'µs/node':>8}  {'draws':>6}  {'culled':>6}  {'writes':>6}",
    ]
    for r in rows:
        frame = f"{r['median_ms']:.1f} ({r['iqr_ms']:.1f})"
        per = 1e3 * r["median_ms"] / r["nodes"]
        counts = f"{r['draws']:>6}  {r['culled']:>6}  {r['uniform_writes']:>6}"
        lines.append(f"{r['label']:>34}  {frame:>16}  {per:>8.0f}  {counts}")
    by = {r["label"]: r for r in rows}
    if "1,000 visible" in by and "1,000 visible + 9,000 off-screen" in by:
        ratio = by["1,000 visible + 9,000 off-screen"]["median_ms"] / by["1,000 visible"]["median_ms"]
        lines.append(f"10,000 nodes, 90 % off-screen / the 1,000 visible alone, same camera: {ratio:.2f}x")
    return lines


def format_profile(p: dict) -> list[str]:
    return [
        f"static frame, {p['nodes']:,} nodes, cProfile of {p['frames']} frames "
        f"({p['uniform_writes']} uniform writes in the last): Python time per node per frame "
        f"{p['total_us_per_node']:.1f} µs, of which "
        f"shade's own functions {p['own_us_per_node']:.1f} µs and wgpu-py's {p['wgpu_us_per_node']:.1f} µs "
        f"(waits on the GPU, {p['wait_us_per_node']:.1f} µs, left out; under cProfile, which inflates "
        "call-heavy code)",
        p["top"].rstrip(),
    ]
