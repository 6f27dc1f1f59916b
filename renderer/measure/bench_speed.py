"""``shade bench speed``: warm frame times (render + float readback to NumPy) of an icosphere with smooth
normals under one point light, for each model at the issue's sizes; the cold start of ``shade render``;
peak memory; and, with ``--peers``, the same scenes through moderngl in separate processes, so the ratios
come from one run on one machine. With ``--peers`` the same scenes also run through moderngl and pygfx
(each when installed: ``pip install -e '.[peers]'``), each in its own processes.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np

from renderer.measure.timing import time_frames
from renderer.scene.camera import Camera
from renderer.scene.lights import PointLight
from renderer.scene.materials import Material
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

SUBDIVISIONS = (3, 5, 7)  # 1,280, 20,480 and 327,680 triangles
SIZES = ((512, 512), (1920, 1080))


def icosphere_scene(subdivisions: int) -> Scene:
    scene = Scene(
        camera=Camera(eye=(0.0, 0.0, 3.2)),
        lights=[PointLight(position=(3.0, 3.0, 3.0))],
        ambient=(0.1, 0.1, 0.1),
    )
    scene.add(Node("sphere", build_shape("icosphere", {"subdivisions": subdivisions}), material=Material()))
    return scene


def warm(configs, models, repeats: int, progress) -> list[dict]:
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer

    renderer = get_renderer()
    out, total, done = [], len(configs) * len(models), 0
    for subdivisions, size in configs:
        scene = icosphere_scene(subdivisions)
        target = Offscreen(renderer.device, size)
        for model in models:
            done += 1
            progress(
                f"[{done}/{total}] {model.value} {scene.roots[0].mesh.triangle_count:,} triangles {size}"
            )

            def frame(model=model, scene=scene, target=target):
                renderer.render(scene, target.target, model=model)
                target.read()

            t = time_frames(frame, repeats)
            median, iqr = t["median_ms"], t["iqr_ms"]
            out.append(
                {
                    "model": model.value,
                    "subdivisions": subdivisions,
                    "size": list(size),
                    "triangles": scene.roots[0].mesh.triangle_count,
                    "median_ms": median,
                    "iqr_ms": iqr,
                }
            )
        renderer.forget(scene.roots[0])
    return out


def peak_rss_mib() -> float:
    """This process's own peak resident memory. VmHWM belongs to the address space made at exec; the
    rusage figure would also count the parent's memory copied at fork (a Linux quirk)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _timed_child(cmd: list[str]) -> tuple[float, float, str]:
    """(wall seconds, the child's own peak RSS in MiB from its last output line, the rest of stdout)."""
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t
    if r.returncode != 0:
        raise RuntimeError(f"{cmd[:3]} failed: {r.stderr.strip().splitlines()[-1:]}")
    *body, last = r.stdout.strip().splitlines()
    return wall, float(last.split()[-1]), "\n".join(body)


PEERS = {"moderngl": "moderngl", "pygfx": "pygfx"}  # peer name → the package it needs


def run_peer(name: str, configs, repeats: int, tmp: str) -> dict | None:
    """The peer's warm figures and cold start, each from its own process; None when not installed."""
    import importlib.util

    if importlib.util.find_spec(PEERS[name]) is None:
        return None
    script = [sys.executable, "-m", f"renderer.measure.peers.{name}_peer"]
    spec = json.dumps([[s, w, h] for s, (w, h) in configs])
    _, warm_rss, stdout = _timed_child([*script, "warm", spec, str(repeats)])
    result = json.loads(stdout)
    colds, rss = [], []
    for i in range(3):
        wall, peak, _ = _timed_child([*script, "cold", os.path.join(tmp, f"{name}{i}.png")])
        colds.append(wall)
        rss.append(peak)
    result.update(
        cold_median_s=float(np.median(colds)), cold_peak_rss_mib=max(rss), warm_peak_rss_mib=warm_rss
    )
    return result


def table(ours: list[dict], peers: dict) -> list[str]:
    """Our medians, and for each peer present its median and our ratio to it (< 1: shade is faster)."""
    present = {name: p for name, p in peers.items() if p}
    medians = {
        name: {(r["subdivisions"], tuple(r["size"])): r["median_ms"] for r in p["results"]}
        for name, p in present.items()
    }
    head = f"{'model':<8} {'triangles':>9} {'size':>9} {'median ms':>10} {'IQR':>6}"
    head += "".join(f" {name + ' ms':>12} {'ratio':>6}" for name in present)
    lines = [head]
    for r in ours:
        size = tuple(r["size"])
        line = f"{r['model']:<8} {r['triangles']:>9,} {size[0]}x{size[1]:<4} "
        line += f"{r['median_ms']:>10.2f} {r['iqr_ms']:>6.2f}"
        for name in present:
            m = medians[name].get((r["subdivisions"], size))
            line += f" {m:>12.2f} {r['median_ms'] / m:>6.2f}" if m else ""
        lines.append(line)
    return lines


def run(
    models, configs, repeats: int, peers: bool, progress, cold_runs: int = 7, inline: bool = True
) -> dict:
    import tempfile

    from renderer.measure import bench_cold
    from renderer.measure.report import machine

    with tempfile.TemporaryDirectory() as tmp:
        cold = bench_cold.run(cold_runs, progress, inline)  # first: before this process holds a device
        ours = warm(configs, models, repeats, progress)
        found = {}
        for name in PEERS if peers else ():
            progress(f"{name} peer")
            found[name] = run_peer(name, configs, repeats, tmp)
    return {
        "machine": machine(),
        "repeats": repeats,
        "cold": cold,
        "warm": ours,
        "peers": found,
        "warm_peak_rss_mib": peak_rss_mib(),
    }
