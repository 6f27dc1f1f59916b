"""``shade bench speed``: warm frames of the one workload (renderer/measure/workload.py: an icosphere
with smooth normals under one point light, or one triangle for the fixed cost) for each model, size and
readback — ``display`` (8-bit sRGB, what a PNG needs) and ``float`` (linear float32, what measuring
needs) — and, with ``--peers``, the same workloads through the moderngl peer, a raw wgpu-py loop (the floor
of this stack) and pygfx, each in its own process, interleaved with shade round by round in shuffled order
so that a noisy shared machine slows every side alike; ratios are taken round by round and their median
reported. Also the cold start (bench_cold.py), peak memory, and the turntable against moderngl's loop
writing the same PNGs.
"""

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.measure import workload
from renderer.measure.serve import WARMUP, peak_rss_mib, timed_frames
from renderer.scene.camera import Camera
from renderer.scene.lights import PointLight
from renderer.scene.materials import Material, ShadingModel
from renderer.scene.meshes import build_shape
from renderer.scene.scene import Node, Scene

__all__ = ["peak_rss_mib"]

SUBDIVISIONS = (3, 5, 7)  # 1,280, 20,480 and 327,680 triangles
SIZES = ((512, 512), (1920, 1080))
READBACKS = ("display", "float")
FIXED = {"mesh": "triangle", "size": [64, 64]}  # the fixed cost of a frame: one triangle at 64²
# Peer processes: name → (module, the package it needs).
PEERS = {
    "moderngl": ("renderer.measure.peers.moderngl_peer", "moderngl"),
    "wgpu floor": ("renderer.measure.peers.wgpu_floor", "wgpu"),
    "pygfx": ("renderer.measure.peers.pygfx_peer", "pygfx"),
}


def icosphere_scene(subdivisions: int) -> Scene:
    """The workload as a shade scene (``shade bench frame`` uses it too)."""
    return workload_scene({"mesh": "icosphere", "subdivisions": subdivisions})


def workload_scene(spec: dict) -> Scene:
    scene = Scene(
        camera=Camera(eye=workload.EYE),
        lights=[PointLight(position=workload.LIGHT_POSITION)],
        ambient=workload.AMBIENT,
        background=workload.BACKGROUND,
    )
    mesh = workload.mesh_for(spec) if spec["mesh"] == "triangle" else None
    if mesh is None:
        mesh = build_shape("icosphere", {"subdivisions": int(spec["subdivisions"])})
    scene.add(Node("sphere" if spec["mesh"] != "triangle" else "triangle", mesh, material=Material()))
    return scene


class ShadeSide:
    """shade in this process, behind the same interface as the peers' serve loop."""

    def __init__(self):
        from renderer.gpu.offscreen_render import get_renderer

        self.renderer = get_renderer()
        self.target = self.scene = None

    def info(self) -> str:
        from renderer.gpu.device import adapter_summary
        from renderer.gpu.heap import describe

        return f"shade, {adapter_summary()}; C heap {describe()}"

    def setup(self, spec: dict) -> None:
        from renderer.gpu.offscreen import Offscreen

        self.release()
        self.scene = workload_scene(spec)
        self.model = ShadingModel(spec["model"])
        self.display = spec["readback"] == "display"
        self.target = Offscreen(self.renderer.device, tuple(spec["size"]), display=self.display)
        self.target.read_in_frame()  # as render_array / render_display do
        for _ in range(WARMUP):
            self.last = self.frame()

    def frame(self) -> np.ndarray:
        self.renderer.render(self.scene, self.target.target, model=self.model)
        return self.target.read_display() if self.display else self.target.read()

    def times(self, frames: int) -> tuple[list[float], list[float]]:
        """Wall and CPU ms of each of ``frames`` frames (CPU: this process, lavapipe's threads with it;
        the peers sit idle in their own processes meanwhile)."""
        state: dict = {}
        wall, cpu = timed_frames(self.frame, frames, state)
        self.last = state["last"]
        return wall, cpu

    def image(self) -> np.ndarray:
        return self.last

    def release(self) -> None:
        if self.target is not None:
            self.target.destroy()
            self.renderer.forget(self.scene.roots[0])
            self.target = None

    def quit(self) -> float:
        self.release()
        return peak_rss_mib()


class PeerProcess:
    """A peer's serve loop in a child process (its memory and start-up are its own)."""

    def __init__(self, name: str, module: str):
        self.name = name
        self.proc = subprocess.Popen(
            [sys.executable, "-m", module],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self.tmp = tempfile.mkdtemp(prefix=f"shade-{name.replace(' ', '-')}-")

    def ask(self, **msg) -> dict:
        self.proc.stdin.write(json.dumps(msg) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise ShadeError(f"the {self.name} peer exited (code {self.proc.poll()})")
        reply = json.loads(line)
        if "error" in reply:
            raise ShadeError(f"the {self.name} peer failed: {reply['error'].splitlines()[0]}")
        return reply

    def info(self) -> str:
        return self.ask(op="info")["renderer"]

    def setup(self, spec: dict) -> None:
        self.ask(op="setup", spec=spec)

    def time(self, frames: int) -> list[float]:
        return self.ask(op="time", frames=frames)["times_ms"]

    def times(self, frames: int) -> tuple[list[float], list[float]]:
        reply = self.ask(op="time", frames=frames)
        return reply["times_ms"], reply["cpu_ms"]

    def image(self) -> np.ndarray:
        path = os.path.join(self.tmp, "last.npy")
        self.ask(op="image", out=path)
        return np.load(path)

    def turntable(self, spec: dict, frames: int, out: str) -> float:
        return self.ask(op="turntable", spec=spec, frames=frames, out=out)["seconds"]

    def quit(self) -> float:
        try:
            return self.ask(op="quit")["peak_rss_mib"]
        finally:
            self.proc.wait(timeout=60)


def start_peers(names, progress) -> dict:
    import importlib.util

    found = {}
    for name in names:
        module, package = PEERS[name]
        if importlib.util.find_spec(package) is None:
            found[name] = None
            continue
        progress(f"starting the {name} peer")
        found[name] = PeerProcess(name, module)
    return found


def supports(name: str, spec: dict) -> bool:
    """pygfx reads back only its 8-bit canvas and has no per-vertex (Gouraud) or per-triangle (flat)
    lighting, so it joins the Phong display rows only."""
    return name != "pygfx" or (spec["model"] == "phong" and spec["readback"] == "display")


def picture_check(ours: np.ndarray, theirs: np.ndarray) -> float:
    """Share of pixels within 2 levels (display) or 2/255 (float) in every channel: evidence the two sides
    drew the same picture, not just the same number of triangles."""
    a, b = ours[..., :3].astype(np.float64), theirs[..., :3].astype(np.float64)
    tol = 2.0 if ours.dtype == np.uint8 else 2.0 / 255.0
    return float((np.abs(a - b) <= tol).all(axis=2).mean())


def measure(spec: dict, sides: dict, rounds: int, frames: int, rng) -> dict:
    """Each side set up, then ``rounds`` rounds of ``frames`` frames, sides in a new random order each
    round; per side the median of each round and of all its frames, in wall time and in CPU time (each
    side's own process, every thread); against shade, the ratio of each round and their median."""
    active = {name: side for name, side in sides.items() if name == "shade" or supports(name, spec)}
    for side in active.values():
        side.setup(spec)
    clocks = ("wall", "cpu")
    per_round = {clock: {name: [] for name in active} for clock in clocks}
    every = {clock: {name: [] for name in active} for clock in clocks}
    for _ in range(rounds):
        for name in rng.permutation(list(active)):
            for clock, t in zip(clocks, active[name].times(frames), strict=True):
                per_round[clock][name].append(float(np.median(t)))
                every[clock][name] += t
    out = {"spec": spec, "sides": {}}
    for name in active:
        entry = {}
        for clock, prefix in zip(clocks, ("", "cpu_"), strict=True):
            entry[f"{prefix}median_ms"] = float(np.median(every[clock][name]))
            entry[f"{prefix}round_ms"] = per_round[clock][name]
            if name != "shade":
                ratios = np.array(per_round[clock]["shade"]) / np.array(per_round[clock][name])
                entry[f"{prefix}round_ratios"] = [float(r) for r in ratios]
                entry[f"{prefix}ratio"] = float(np.median(ratios))  # shade / this side, round by round
        if name != "shade" and spec["mesh"] != "triangle" and tuple(spec["size"]) == (512, 512):
            entry["same_picture"] = picture_check(active["shade"].image(), active[name].image())
        out["sides"][name] = entry
    return out


def specs(models, configs, readbacks) -> list[dict]:
    out = []
    for readback in readbacks:
        for model in models:
            out.append({**FIXED, "model": model, "readback": readback})
        for size in sorted({size for _, size in configs}, key=lambda s: s[0] * s[1]):
            for model in models:
                for s in sorted({s for s, sz in configs if sz == size}):
                    spec = {"mesh": "icosphere", "subdivisions": s, "model": model, "size": list(size)}
                    out.append({**spec, "readback": readback})
    return out


def turntable_race(shade_turntable, peer, frames: int, rounds: int, rng, progress) -> dict:
    """frames/s of ``shade turntable`` (the function the command runs, 8-bit display path, PNG encoding
    overlapped with the next frame) against the moderngl loop writing the same PNGs the same way, at
    512², Phong, 20,480 triangles, rounds alternated in random order."""
    spec = {"mesh": "icosphere", "subdivisions": 5, "model": "phong", "size": [512, 512],
            "readback": "display"}  # fmt: skip
    fps: dict[str, list[float]] = {"shade": [], "moderngl": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for name in rng.permutation(list(fps)):
                progress(f"turntable round {r + 1}/{rounds}: {name}")
                out = os.path.join(tmp, name)
                os.makedirs(out, exist_ok=True)
                if name == "shade":
                    scene = workload_scene(spec)
                    fps[name].append(shade_turntable(scene, Path(out), frames, tuple(spec["size"])))
                else:
                    fps[name].append(frames / peer.turntable(spec, frames, out))
        same = np.asarray(_png(os.path.join(tmp, "shade", "frame_0001.png"))).astype(int) - np.asarray(
            _png(os.path.join(tmp, "moderngl", "frame_0001.png"))
        )
    ratios = np.array(fps["shade"]) / np.array(fps["moderngl"])
    return {
        "spec": spec,
        "frames": frames,
        "fps": fps,
        "round_ratios": [float(x) for x in ratios],
        "ratio": float(np.median(ratios)),
        "same_picture": float((np.abs(same) <= 2).all(axis=2).mean()),
    }


def _png(path):
    from PIL import Image

    return Image.open(path).convert("RGB")


def run(
    models,
    configs,
    readbacks,
    rounds: int,
    frames: int,
    peers: bool,
    progress,
    shade_turntable=None,
    turntable_frames: int = 30,
    seed: int = 0,
    cold_runs: int = 7,
    inline: bool = True,
) -> dict:
    from renderer.measure import bench_cold
    from renderer.measure.report import machine

    rng = np.random.default_rng(seed)
    cold = bench_cold.run(cold_runs, progress, inline)  # first: before this process holds a device
    found = start_peers(PEERS if peers else (), progress)
    sides: dict = {"shade": ShadeSide()}
    sides.update({name: p for name, p in found.items() if p is not None})
    info = {name: side.info() for name, side in sides.items()}
    results = []
    todo = specs([m.value for m in models], configs, readbacks)
    try:
        for i, spec in enumerate(todo):
            progress(f"[{i + 1}/{len(todo)}] {workload.label(spec)}")
            results.append(measure(spec, sides, rounds, frames, rng))
        race = None
        if shade_turntable is not None and "moderngl" in sides:
            race = turntable_race(shade_turntable, sides["moderngl"], turntable_frames, rounds, rng, progress)
    finally:
        peaks = {name: side.quit() for name, side in sides.items()}
    return {
        "machine": machine(),
        "rounds": rounds,
        "frames_per_round": frames,
        "seed": seed,
        "sides": info,
        "missing": [name for name, p in found.items() if p is None],
        "cold": cold,
        "warm": results,
        "turntable": race,
        "peak_rss_mib": peaks,
    }


def table(result: dict) -> list[str]:
    """One row per workload: shade's median wall and CPU ms and, per peer, its median wall ms and shade's
    ratios to it in wall and CPU time (each the median of the round-by-round ratios; < 1: shade is
    faster)."""
    peers = [name for name in result["sides"] if name != "shade"]
    head = f"{'workload':<40} {'shade ms':>9} {'cpu ms':>7}"
    head += "".join(f" {name + ' ms':>13} {'ratio':>6} {'cpu':>5}" for name in peers)
    lines = [head]
    for r in result["warm"]:
        shade = r["sides"]["shade"]
        line = f"{workload.label(r['spec']):<40} {shade['median_ms']:>9.2f} {shade['cpu_median_ms']:>7.2f}"
        for name in peers:
            e = r["sides"].get(name)
            if e:
                line += f" {e['median_ms']:>13.2f} {e['ratio']:>6.2f} {e['cpu_ratio']:>5.2f}"
            else:
                line += f" {'—':>13} {'':>6} {'':>5}"
        lines.append(line)
    return lines


def round_lines(result: dict) -> list[str]:
    """The ratios round by round (shade / peer), wall then CPU, so the spread behind each median shows."""
    lines = []
    for r in result["warm"]:
        for name, e in r["sides"].items():
            if name == "shade":
                continue
            wall = " ".join(f"{x:.2f}" for x in e["round_ratios"])
            cpu = " ".join(f"{x:.2f}" for x in e["cpu_round_ratios"])
            same = f"  same picture {100 * e['same_picture']:.1f} %" if "same_picture" in e else ""
            lines.append(f"{workload.label(r['spec']):<40} shade/{name:<10} wall {wall}{same}")
            lines.append(f"{'':<40} {'':<16} cpu  {cpu}")
    return lines
