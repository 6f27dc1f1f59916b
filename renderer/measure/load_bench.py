"""``shade bench nodes --load 10000,100000``: how long many nodes take to load and to draw their first
frame, what a warm frame then costs, and how much memory they take, beside the scene file's estimate.

Each count and source runs in a fresh process of its own (so its memory growth is its own): the device
is made and one tiny frame drawn first, then the process's resident memory is read; then the scene is
loaded, drawn once (the first frame: validation, node memos, instance blocks, pipelines, the draw) and
three times more (warm frames, the median shown); its memory is read again. Two sources of the same
nodes, 80-triangle icospheres on a grid, all in view, Phong, 8-bit readback: a scene file placing them
with ``copies = { grid = ... }`` (read by ``shade.load``), and a scene built through the Python API, one
``Node`` each (a material each, one shared mesh). Both draw the same image (checked: the table says).
Process CPU time includes lavapipe's threads; garbage-collector pauses are timed with ``gc.callbacks``.
"""

import gc
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from renderer.errors import ShadeError

SPACING = 2.5  # sphere centres apart (radius 1), as in nodes_bench
SOURCES = ("copies", "api")
CHILD = "renderer.app.load_bench_child"  # the process of one row: child() with the API's load and render


def grid(count: int) -> tuple[int, int]:
    """(nx, ny) with nx · ny = count, as square as the count allows (a copies grid needs exact counts)."""
    nx = max(d for d in range(1, math.isqrt(count) + 1) if count % d == 0)
    return count // nx, nx


def scene_text(count: int) -> str:
    """A scene file of ``count`` icospheres placed by one ``copies`` grid, framed like nodes_bench's."""
    nx, ny = grid(count)
    ex, ey = (nx - 1) * SPACING / 2, (ny - 1) * SPACING / 2
    distance = (max(ex, ey) + 1.5) / math.tan(math.radians(20)) + 1.0
    return (
        f"[camera]\neye = [0.0, 0.0, {distance!r}]\ntarget = [0.0, 0.0, 0.0]\nnear = 1.0\n"
        f"far = {distance + 10!r}\n\n"
        f'[[lights]]\ntype = "point"\nposition = [{ex!r}, {ey!r}, {distance!r}]\n\n'
        '[[nodes]]\nname = "s"\nmesh = { shape = "icosphere", subdivisions = 1 }\n'
        f"translate = [{-ex!r}, {-ey!r}, 0.0]\nmaterial = {{ diffuse = [0.7, 0.3, 0.2] }}\n"
        f"copies = {{ grid = [{nx}, {ny}, 1], spacing = [{SPACING!r}, {SPACING!r}, {SPACING!r}] }}\n"
    )


def api_scene(count: int):
    """The nodes of ``scene_text(count)``'s copies grid built one ``Node`` at a time (the Python API's
    classes), with the same camera and light, translates worked out as the copies' are (the node's own
    plus the offset)."""
    from renderer.scene.camera import Camera
    from renderer.scene.lights import PointLight
    from renderer.scene.materials import Material
    from renderer.scene.meshes import build_shape
    from renderer.scene.scene import Node, Scene

    nx, ny = grid(count)
    ex, ey = (nx - 1) * SPACING / 2, (ny - 1) * SPACING / 2
    distance = (max(ex, ey) + 1.5) / math.tan(math.radians(20)) + 1.0
    camera = Camera(eye=(0.0, 0.0, distance), target=(0.0, 0.0, 0.0), near=1.0, far=distance + 10)
    scene = Scene(camera=camera, lights=[PointLight(position=(ex, ey, distance))])
    mesh = build_shape("icosphere", {"subdivisions": 1})
    for i in range(count):
        translate = (-ex + (i % nx) * SPACING, -ey + (i // nx) * SPACING, 0.0 + 0 * SPACING)
        scene.add(Node(f"s[{i}]", mesh, translate=translate, material=Material(diffuse=(0.7, 0.3, 0.2))))
    return scene


def _rss() -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    return 0


class _Pauses:
    """Garbage-collector pauses (gc.callbacks): their total and the longest, in seconds."""

    def __init__(self):
        self.total, self.longest, self._start = 0.0, 0.0, 0.0
        gc.callbacks.append(self)

    def __call__(self, phase, info):
        if phase == "start":
            self._start = time.perf_counter()
        else:
            pause = time.perf_counter() - self._start
            self.total, self.longest = self.total + pause, max(self.longest, pause)


def _timed(fn):
    wall, cpu = time.perf_counter(), time.process_time()
    value = fn()
    return value, time.perf_counter() - wall, time.process_time() - cpu


def child(count: int, source: str, size: tuple[int, int], out: Path, load, render) -> dict:
    """One measurement, in a process of its own (``run`` starts renderer/app/load_bench_child.py, which
    passes the API's ``load`` and ``render``); the image goes to ``out`` (.npy)."""
    import numpy as np

    from renderer.scene.memory import NODE_BYTES

    path = out.with_suffix(".toml")
    path.write_text(scene_text(count), encoding="utf-8")
    render(load(None), size=(16, 16))  # the device and its first pipelines
    base, pauses = _rss(), _Pauses()
    loader = (lambda: load(path)) if source == "copies" else (lambda: api_scene(count))
    scene, load_s, load_cpu = _timed(loader)
    loaded = _rss()
    image, first_s, first_cpu = _timed(lambda: render(scene, size=size, dtype="uint8"))
    warm = [_timed(lambda: render(scene, size=size, dtype="uint8"))[1:] for _ in range(3)]
    np.save(out, image)
    return {
        "count": count, "source": source, "load_s": load_s, "load_cpu": load_cpu, "first_s": first_s,
        "first_cpu": first_cpu, "warm_s": statistics.median(w for w, _ in warm),
        "warm_cpu": statistics.median(c for _, c in warm), "rss_load": loaded - base, "rss": _rss() - base,
        "gc_total": pauses.total, "gc_longest": pauses.longest, "estimate": count * NODE_BYTES,
    }  # fmt: skip


def run(counts: list[int], size: tuple[int, int], progress) -> list[dict]:
    """Every (count, source) in a fresh process, in order; each row as ``child`` returns it, with
    ``same_image``: whether the two sources of one count drew the same pixels."""
    import numpy as np

    rows = []
    with tempfile.TemporaryDirectory(prefix="shade-load-") as tmp:
        for count in counts:
            for source in SOURCES:
                progress(f"load bench: {count:,} nodes from {source}")
                out = Path(tmp) / f"{source}-{count}.npy"
                command = [
                    sys.executable,
                    "-m",
                    CHILD,
                    str(count),
                    source,
                    f"{size[0]}x{size[1]}",
                    str(out),
                ]
                done = subprocess.run(command, capture_output=True, text=True, env={**os.environ})
                if done.returncode != 0:
                    raise ShadeError(f"load bench child failed: {done.stderr.strip()[-400:]}")
                rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
            images = [np.load(Path(tmp) / f"{source}-{count}.npy") for source in SOURCES]
            rows[-1]["same_image"] = rows[-2]["same_image"] = bool(np.array_equal(*images))
    return rows


def format_rows(rows: list[dict], size: tuple[int, int]) -> list[str]:
    mib = 2**20
    lines = [
        f"Many nodes: load, first frame, warm frame and memory ({size[0]}x{size[1]}, 80-triangle icospheres, "
        "all in view, Phong, 8-bit readback; each row a fresh process; wall s (process CPU s))",
        "",
        "| nodes | source | load | first frame | warm frame | RSS after load | RSS after frames | a node | "
        "estimate | GC total (longest) | same image |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['count']:,} | {r['source']} | {r['load_s']:.2f} ({r['load_cpu']:.2f}) | "
            f"{r['first_s']:.2f} ({r['first_cpu']:.2f}) | {r['warm_s']:.2f} ({r['warm_cpu']:.2f}) | "
            f"{r['rss_load'] / mib:.0f} MiB | {r['rss'] / mib:.0f} MiB | "
            f"{r['rss'] / r['count'] / 1024:.1f} KiB | "
            f"{r['estimate'] / mib:.0f} MiB | {r['gc_total']:.2f} ({r['gc_longest']:.2f}) s | "
            f"{'yes' if r.get('same_image') else 'NO'} |"
        )
    lines += ["", f"load average: {' '.join(f'{x:.2f}' for x in os.getloadavg())}"]
    return lines
