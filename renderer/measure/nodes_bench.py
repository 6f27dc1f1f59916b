"""``shade bench nodes``: the frame time of many small nodes, beside moderngl's per-object loop and
instanced draw.

N icospheres of 80 triangles (one shared mesh, a material each) on a square grid, all in view, Phong,
8-bit display readback; each scene has its own Renderer on the one device (so switching scenes between
frames does not rewrite another scene's uniforms) and the scenes' warm frames are alternated round by
round; medians. The off-screen case adds nodes beside the visible grid, outside the same camera's view.
A cProfile of static frames (nothing changed, no uniform written) gives the Python time per node (all
of it but lock waits: the readback waiting for the GPU), and within it shade's own functions and
wgpu-py's. Beside each case, moderngl and pygfx, each in its own process (renderer/measure/peers/
moderngl_nodes.py, pygfx_nodes.py: each one's per-object loop and its instanced draw of the same grid,
light, Phong and 8-bit readback), are timed in the same rounds.
"""

import math
import time

import numpy as np

from renderer.gpu import heap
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

    def __init__(self, label: str, visible: int, hidden: int, size: tuple[int, int]):
        from renderer.gpu.device import get_device
        from renderer.gpu.frame import Renderer
        from renderer.gpu.offscreen_render import new_target

        self.label, self.visible, self.hidden, self.size = label, visible, hidden, size
        self.scene = grid_scene(visible, hidden)
        self.renderer = Renderer(get_device())
        self.target = new_target(self.renderer.device, size, 1, display=True, srgb=True).read_in_frame()
        self.times: list[float] = []
        self.cpu: list[float] = []  # process CPU time per frame (lavapipe's threads included), s
        self.peer_times: dict[str, list[float]] = {column: [] for column, _, _ in COLUMNS}
        self.peer_cpu: dict[str, list[float]] = {column: [] for column, _, _ in COLUMNS}
        # Per round, each side's (wall, CPU) medians: shade's over a peer's are the paired ratios, and
        # they pair this case with another of the same round.
        self.rounds: dict[str, list[tuple[float, float]]] = {
            column: [] for column in ("shade", *self.peer_times)
        }

    def frame(self):
        stats = self.renderer.render(self.scene, self.target.target, model=ShadingModel.PHONG)
        image = self.target.read_display()
        return stats, image

    def peer_spec(self, mode: str) -> dict:
        return {"nodes": self.visible, "hidden": self.hidden, "size": list(self.size), "mode": mode}


# The other sides, each in its own process (renderer/measure/peers/): name → (module, package).
PEERS = {
    "moderngl": ("renderer.measure.peers.moderngl_nodes", "moderngl"),
    "pygfx": ("renderer.measure.peers.pygfx_nodes", "pygfx"),
}
# The table's peer columns: (column, side, mode): each side's per-object loop and its instanced draw.
COLUMNS = [(f"{name} {mode}", name, mode) for name in PEERS for mode in ("loop", "instanced")]


OFFSCREEN, ALONE = "1,000 visible + 9,000 off-screen", "1,000 visible"


def cases(counts: list[int], offscreen: bool, size: tuple[int, int]) -> list[_Case]:
    made = [_Case(f"{n:,} visible", n, 0, size) for n in counts]
    if offscreen:
        made.append(_Case(OFFSCREEN, 1000, 9000, size))
    return made


def _timed_order(all_cases: list[_Case]) -> list[_Case]:
    """The order each round times the cases in: the table's, except that the off-screen case comes
    straight after the 1,000 visible alone, so that the two its ratio pairs run seconds apart, not a
    10,000-node case (and its peers) apart, on a machine whose load changes meanwhile."""
    order = [c for c in all_cases if c.label != OFFSCREEN]
    for i, c in enumerate(order):
        if c.label == ALONE:
            order[i + 1 : i + 1] = [c for c in all_cases if c.label == OFFSCREEN]
            return order
    return all_cases


def start_peers(peers: list[str], progress) -> tuple[dict, list[str]]:
    """({name: the side in its own process}, a line per side saying what it is or why it did not run)."""
    import importlib.util

    if not peers:
        return {}, ["peers: not run (--no-peers)"]
    from renderer.measure.bench_speed import PeerProcess

    started, lines = {}, []
    for name, (module, package) in PEERS.items():
        if name not in peers:
            continue
        if importlib.util.find_spec(package) is None:
            lines.append(f"{name}: skipped ({package} not importable; pip install -e '.[peers]')")
            continue
        progress(f"starting the {name} side")
        started[name] = PeerProcess(name, module)
        lines.append(f"{name} side: {started[name].info()}, in its own process")
    return started, lines


def run(
    counts: list[int],
    offscreen: bool,
    size: tuple[int, int],
    rounds: int,
    frames: int,
    progress,
    peers: list[str] = ("moderngl", "pygfx"),
) -> tuple[list[dict], list[str]]:
    """Warm frames of each case, alternated: ``rounds`` rounds of ``frames`` timed frames per case, each
    case's shade frames followed by each peer's loop and instanced draw."""
    all_cases = cases(counts, offscreen, size)
    sides, lines = start_peers(peers, progress)
    lines.insert(0, f"shade side: C heap {heap.describe()}")  # its device exists: the heap is set
    for case in all_cases:
        stats, case.image = case.frame()  # first frame: pipelines, upload, uniforms
        case.lit = int((case.image[..., :3].max(axis=2) > 0).sum())
    try:
        for r in range(rounds):
            for case in _timed_order(all_cases):
                progress(f"round {r + 1}/{rounds}: {case.label}")
                wall, cpu = [], []
                for _ in range(frames):
                    t, c = time.perf_counter(), time.process_time()
                    stats, _ = case.frame()
                    wall.append(time.perf_counter() - t)
                    cpu.append(time.process_time() - c)
                case.times += wall
                case.cpu += cpu
                case.rounds["shade"].append((float(np.median(wall)), float(np.median(cpu))))
                case.last = stats
                for column, name, mode in COLUMNS:
                    if name in sides:
                        sides[name].setup(case.peer_spec(mode))
                        peer_wall, peer_cpu = ([1e-3 * t for t in ms] for ms in sides[name].times(frames))
                        case.peer_times[column] += peer_wall
                        case.peer_cpu[column] += peer_cpu
                        case.rounds[column].append((float(np.median(peer_wall)), float(np.median(peer_cpu))))
        rows = [_row(case, sides) for case in all_cases]
    finally:
        for side in sides.values():
            side.quit()
    return rows, lines


def _row(case: _Case, sides: dict) -> dict:
    last = case.last
    # Culled: on the CPU (nodes drawn alone), and by the cull pass (read back once, after the timing).
    culled = last.culled + last.gpu_tested - (case.renderer.gpu_visible() if last.gpu_tested else 0)
    row = {
        "label": case.label,
        "nodes": len(case.scene.roots),
        "median_ms": 1e3 * float(np.median(case.times)),
        "cpu_ms": 1e3 * float(np.median(case.cpu)),
        "iqr_ms": 1e3 * float(np.subtract(*np.percentile(case.times, [75, 25]))),
        "draws": last.draws - (culled - last.culled),  # nodes drawn: less those the cull pass dropped
        "calls": last.draw_calls,
        "culled": culled,
        "uniform_writes": last.uniform_writes,
        "lit_pixels": case.lit,
        "rounds": case.rounds["shade"],
        "peers": {},
    }
    for column, name, mode in COLUMNS:
        if name not in sides:
            continue
        sides[name].setup(case.peer_spec(mode))
        image = sides[name].image()[..., :3].astype(np.int16)
        # How alike the pictures are: the pixels covered, and the mean 8-bit difference from shade's.
        lit = int((image.max(axis=2) > 0).sum())
        diff = float(np.abs(image - case.image[..., :3].astype(np.int16)).mean())
        paired = np.asarray(case.rounds["shade"]) / np.asarray(case.rounds[column])
        row["peers"][column] = {
            "ms": 1e3 * float(np.median(case.peer_times[column])),
            "cpu_ms": 1e3 * float(np.median(case.peer_cpu[column])),
            "paired": float(np.median(paired[:, 0])),
            "paired_cpu": float(np.median(paired[:, 1])),
            "lit": lit,
            "diff": diff,
            "rounds": case.rounds[column],
        }
    return row


def format_rows(rows: list[dict], size: tuple[int, int], rounds: int, frames: int) -> list[str]:
    columns = list(rows[0]["peers"])
    lines = [
        f"shade bench nodes: icospheres of 80 triangles, {size[0]}x{size[1]}, Phong, 8-bit display readback; "
        f"warm frames, {rounds} rounds x {frames} frames per case, alternated; median ms (IQR); "
        "shade/X = shade's frame over X's",
        f"{'case':>34}  {'shade ms':>16}  {'µs/node':>7}  {'draws':>6}  {'calls':>5}  {'culled':>6}  "
        f"{'writes':>6}" + "".join(f"  {c:>18}  {'shade/' + c.split()[1][:4]:>10}" for c in columns),
    ]
    for r in rows:
        frame = f"{r['median_ms']:.1f} ({r['iqr_ms']:.1f})"
        per = 1e3 * r["median_ms"] / r["nodes"]
        counts = f"{r['draws']:>6}  {r['calls']:>5}  {r['culled']:>6}  {r['uniform_writes']:>6}"
        line = f"{r['label']:>34}  {frame:>16}  {per:>7.0f}  {counts}"
        for c in columns:
            ms = r["peers"][c]["ms"]
            line += f"  {ms:>18.1f}  {r['median_ms'] / ms:>10.2f}"
        lines.append(line)
    lines.append(
        "process CPU time per frame, median ms (shade's process includes lavapipe's threads; each peer's its "
        "own), and the medians of the per-round paired ratios (shade's round median over the peer's), "
        "wall and CPU:"
    )
    for r in rows:
        parts = [f"shade cpu {r['cpu_ms']:.1f}"]
        parts += [
            f"{c} cpu {p['cpu_ms']:.1f}, paired shade/{c.split()[1][:4]} wall {p['paired']:.2f} cpu "
            f"{p['paired_cpu']:.2f}"
            for c, p in r["peers"].items()
        ]
        # "in view": the table's rows are the lines that say "visible"
        lines.append(f"{r['label'].replace('visible', 'in view'):>34}  " + "; ".join(parts))
    by = {r["label"]: r for r in rows}
    if ALONE in by and OFFSCREEN in by:
        lines += _offscreen_lines(by[OFFSCREEN], by[ALONE], columns)
    for c in columns:
        worst = max(rows, key=lambda r: r["peers"][c]["diff"])
        same = all(r["peers"][c]["lit"] == r["lit_pixels"] for r in rows)
        lines.append(
            f"{c}: pixels covered {'the same as' if same else 'NOT the same as'} shade's in every case; "
            f"mean 8-bit difference from shade's image at most {worst['peers'][c]['diff']:.2f} levels"
        )
    return lines


def paired(off: list[tuple[float, float]], alone: list[tuple[float, float]]) -> tuple[float, float]:
    """The medians over the rounds of one case's round medians over another's of the same round, wall
    and CPU: what the two differ by, with the load each round ran under common to both."""
    ratios = np.asarray(off) / np.asarray(alone)
    return float(np.median(ratios[:, 0])), float(np.median(ratios[:, 1]))


def _offscreen_lines(off: dict, alone: dict, columns: list[str]) -> list[str]:
    """The off-screen case over the visible alone: the ratio of the medians, and the per-round pairs."""
    ratios = [f"shade {off['median_ms'] / alone['median_ms']:.2f}x"]
    ratios += [f"{c} {off['peers'][c]['ms'] / alone['peers'][c]['ms']:.2f}x" for c in columns]
    pairs = [("shade", off["rounds"], alone["rounds"])]
    pairs += [(c, off["peers"][c]["rounds"], alone["peers"][c]["rounds"]) for c in columns]
    each = ", ".join(f"{name} {' · '.join(f'{x:.2f}' for x in paired(a, b))}" for name, a, b in pairs)
    return [
        f"10,000 nodes, 90 % off-screen / the 1,000 visible alone, same camera: {', '.join(ratios)}",
        f"  the same, medians of the per-round paired ratios (timed one after the other), wall · CPU: {each}",
    ]


def profile_static(n: int, size: tuple[int, int], frames: int) -> dict:
    """cProfile of ``frames`` static frames of ``n`` visible nodes: Python time per node per frame in
    shade's own functions (renderer/, and the three of them that take most) and in wgpu-py's, and the
    costliest functions; then ``frames`` frames with one node moved before each: Python time per frame
    and what each wrote (one node's block is what change detection should leave to write)."""
    import cProfile

    case = _Case(f"{n}", n, 0, size)
    case.frame()
    case.frame()
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(frames):
        stats, _ = case.frame()
    profiler.disable()
    out = _split(profiler, frames * n)
    out.update(nodes=n, frames=frames, uniform_writes=stats.uniform_writes)
    node = case.scene.roots[n // 2]
    x, y, z = node.translate
    moved = cProfile.Profile()
    writes = []
    for i in range(frames):
        node.translate = (x + 0.01 * (i % 2 + 1), y, z)
        moved.enable()
        stats, _ = case.frame()
        moved.disable()
        writes.append((stats.uniform_writes, stats.uniform_bytes))
    out["moved"] = _split(moved, frames)
    out["moved_writes"] = writes
    return out


def _split(profiler, per: int) -> dict:
    """A profile's Python time per ``per`` (µs): all of it but lock waits (the readback waiting for the
    GPU), shade's own functions (and their three costliest), wgpu-py's; the top 12 by own time."""
    import io
    import pstats

    p = pstats.Stats(profiler)
    own = wgpu = wait = 0.0
    shade: list[tuple[float, str]] = []
    for (filename, _, name), (_, _, tottime, _, _) in p.stats.items():
        if "/renderer/" in filename:
            own += tottime
            shade.append((tottime, f"{filename.rsplit('/', 1)[-1]}:{name}"))
        elif "/wgpu/" in filename:
            wgpu += tottime
        elif "acquire" in name:  # waiting on a lock: the readback waiting for the GPU, not Python work
            wait += tottime
    text = io.StringIO()
    pstats.Stats(profiler, stream=text).sort_stats("tottime").print_stats(12)
    scale = 1e6 / per
    return {
        "own_us": own * scale,
        "wgpu_us": wgpu * scale,
        "total_us": (p.total_tt - wait) * scale,
        "wait_us": wait * scale,
        "own_top": [(t * scale, name) for t, name in sorted(shade, reverse=True)[:3]],
        "top": text.getvalue(),
    }


def format_profile(p: dict) -> list[str]:
    top = ", ".join(f"{name} {us:.1f}" for us, name in p["own_top"])
    m = p["moved"]
    writes = sorted(set(p["moved_writes"]))
    return [
        f"static frame, {p['nodes']:,} nodes, cProfile of {p['frames']} frames "
        f"({p['uniform_writes']} uniform writes in the last): Python time per node per frame "
        f"{p['total_us']:.1f} µs, of which shade's own functions {p['own_us']:.1f} µs "
        f"(the most: {top}) and wgpu-py's {p['wgpu_us']:.1f} µs "
        f"(waits on the GPU, {p['wait_us']:.1f} µs, left out; under cProfile, which inflates "
        "call-heavy code)",
        f"one node moved before each of {p['frames']} frames: Python time per frame {m['total_us']:.0f} µs "
        f"(shade's {m['own_us']:.0f}, wgpu-py's {m['wgpu_us']:.0f}); uniform (writes, bytes) per frame: "
        f"{', '.join(f'({w}, {b})' for w, b in writes)}",
        p["top"].rstrip(),
    ]
