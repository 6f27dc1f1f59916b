"""The cold start of ``shade render``, process start to PNG, side by side with a lean moderngl script.

Each configuration runs in a fresh process, in alternation (A B C D, A B C D, ...), after one untimed
warm-up run of each (which fills the per-user caches a second start finds: wgpu's precompiled FFI,
Mesa's shader cache, Python's bytecode). Per run: wall time from spawn to exit, the child's CPU time
(user + system, all threads: steadier than wall on a shared machine), its peak RSS, and for shade the
``--timings`` stages plus Python's start-up before them and the exit after them. Medians throughout;
ratios are shade's median over the lean script's (below 1: shade starts faster).

The lean script (``renderer/measure/peers/moderngl_lean.py``) renders the same 20,480-triangle
icosphere scene as shade's icosphere row: one point light, per-fragment Blinn-Phong, back-face culling,
depth test, RGBA8 readback, Pillow PNG; it imports nothing from shade.
"""

import os
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

from renderer.errors import ShadeError

LEAN = Path(__file__).resolve().parent / "peers" / "moderngl_lean.py"
SIZE = (512, 512)
SUBDIVISIONS = 5  # 20,480 triangles

# The same scene as bench_speed.icosphere_scene(5) and the lean script: the material left at its defaults.
ICOSPHERE_TOML = f"""\
size = [{SIZE[0]}, {SIZE[1]}]
model = "phong"
background = [0.0, 0.0, 0.0]
[camera]
eye = [0.0, 0.0, 3.2]
[ambient]
color = [0.1, 0.1, 0.1]
[[lights]]
type = "point"
position = [3.0, 3.0, 3.0]
[[nodes]]
name = "icosphere"
mesh = {{ shape = "icosphere", subdivisions = {SUBDIVISIONS}, normals = "analytic" }}
"""

# ``shade render --timings`` through the console entry (renderer.app.start) in a child that also reports
# when its own code started, when the command had finished (an atexit hook: the entry runs them before its
# os._exit) and its peak memory (VmHWM: the address space made at exec, not the parent's copied at fork).
_SHADE_CHILD = (
    "import time; t0 = time.time()\n"
    "import atexit, sys\n"
    "def report():\n"
    "    peak = [line.split()[1] for line in open('/proc/self/status') if line.startswith('VmHWM:')]\n"
    "    print('cold-child', t0, time.time(), int(peak[0]) / 1024 if peak else 0.0, file=sys.stderr)\n"
    "atexit.register(report)\n"
    "from renderer.app.start import main\n"
    "main()\n"
)
_STAGE = re.compile(r"^  (\S.*?)\s+(-?\d+\.\d) ms$")


def _run(cmd: list[str], env: dict) -> dict:
    """One child: wall seconds, CPU seconds, and what a shade child reports about itself."""
    t = time.time()
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    end = time.time()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        # The child's own last line (a shade child's report line, printed at its exit, is not it), as the
        # command's one-line error: a RuntimeError was a traceback echoing the child's whole script.
        said = [line for line in err.strip().splitlines() if not line.startswith("cold-child ")]
        program = "shade render" if _SHADE_CHILD in cmd else Path(cmd[1]).name
        raise ShadeError(
            f"cold start: {program} ended {proc.returncode}: {said[-1] if said else 'no message'}"
        )
    # ru_maxrss of a child started by vfork + exec (what subprocess does here) is its own peak; a shade
    # child reports VmHWM itself below, which is the same figure.
    out = {"wall_s": wall, "cpu_s": usage.ru_utime + usage.ru_stime, "stages_ms": {}, "ffi": None}
    out["peak_rss_mib"] = usage.ru_maxrss / 1024.0
    stages, child = {}, None
    for line in err.splitlines():
        if line.startswith("cold-child "):
            child = [float(x) for x in line.split()[1:]]
        elif line.startswith("  wgpu FFI: "):
            out["ffi"] = line.strip()
        elif m := _STAGE.match(line):
            stages[m[1]] = float(m[2])
    if child:
        t0, t1, out["peak_rss_mib"] = child
        out["stages_ms"] = {
            "Python start-up": 1e3 * (t0 - t),
            # from the child's first line to render's first stage: importing the CLI, parsing arguments
            # (and the little after the last stage: the summary line, atexit handlers)
            "CLI import + arguments": 1e3 * (t1 - t0) - sum(stages.values()),
            **stages,
            "exit": 1e3 * (end - t1),
        }
    return out


def configurations(tmp: str, inline: bool = True) -> list[tuple[str, list[str], dict]]:
    """(name, command, extra environment) of each cold start measured: the lean script's when moderngl is
    installed, and with ``inline`` shade on wgpu-py's own in-line FFI (what it did before the cache)."""
    import importlib.util

    scene = Path(tmp) / "icosphere-20k.toml"
    scene.write_text(ICOSPHERE_TOML)
    shade = [sys.executable, "-c", _SHADE_CHILD, "render", "--timings", "-q"]
    size = f"{SIZE[0]}x{SIZE[1]}"
    configs = [
        ("shade default scene", [*shade, "--size", size, "-o", f"{tmp}/default.png"], {}),
        ("shade icosphere 20,480", [*shade, str(scene), "-o", f"{tmp}/icosphere.png"], {}),
    ]
    if importlib.util.find_spec("moderngl") is not None:
        lean = [sys.executable, str(LEAN), f"{tmp}/lean.png", str(SUBDIVISIONS), *map(str, SIZE)]
        configs.append(("moderngl lean 20,480", lean, {}))
    if inline:
        cmd = [*shade, "--size", size, "-o", f"{tmp}/inline.png"]
        configs.append(("shade default, in-line FFI", cmd, {"SHADE_FFI_CACHE": "0"}))
    return configs


def run(runs: int, progress, inline: bool = True) -> dict:
    """Alternating cold starts of every configuration; per configuration its runs and medians."""
    import tempfile

    # Python's default (bytecode cached), whatever this shell says: a clean checkout run once by a user
    # has its __pycache__; PYTHONDONTWRITEBYTECODE would make every shade start compile ~60 modules.
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if env.pop("SHADE_SET_OPENBLAS_NUM_THREADS", None):  # set by shade's entry(), not by the user:
        env.pop("OPENBLAS_NUM_THREADS", None)  # each child (shade or not) starts as it would from a shell
    with tempfile.TemporaryDirectory() as tmp:
        configs = configurations(tmp, inline)
        results = {name: [] for name, _, _ in configs}
        total = len(configs) * (runs + 1)
        for i in range(runs + 1):  # round 0 is the untimed warm-up
            for j, (name, cmd, extra) in enumerate(configs):
                progress(f"cold start [{i * len(configs) + j + 1}/{total}] {name}")
                r = _run(cmd, {**env, **extra})
                if i:
                    results[name].append(r)
    out = {"runs": runs, "load_average": os.getloadavg(), "configs": {}}
    for name, rs in results.items():
        stages = {k: statistics.median(r["stages_ms"].get(k, 0.0) for r in rs) for k in rs[0]["stages_ms"]}
        out["configs"][name] = {
            "wall_median_s": statistics.median(r["wall_s"] for r in rs),
            "cpu_median_s": statistics.median(r["cpu_s"] for r in rs),
            "walls_s": [r["wall_s"] for r in rs],
            "peak_rss_mib": max(r["peak_rss_mib"] for r in rs),
            "stages_median_ms": stages,
            "ffi": rs[0]["ffi"],
        }
    return out


def report(result: dict) -> list[str]:
    """The table: per configuration wall and CPU medians, ratios to the lean script, shade's stages."""
    configs = result["configs"]
    lean = configs.get("moderngl lean 20,480")
    load = ", ".join(f"{x:.1f}" for x in result["load_average"])
    lines = [
        f"cold start, process start to exit (PNG written), {SIZE[0]}x{SIZE[1]}, median of {result['runs']} "
        f"alternating runs after one warm-up each (load average {load})",
        f"{'':<28} {'wall s':>7} {'CPU s':>6} {'wall/lean':>9} {'CPU/lean':>8} {'peak MiB':>8}",
    ]
    for name, c in configs.items():
        ratio = cpu_ratio = ""
        if lean and c is not lean:
            ratio = f"{c['wall_median_s'] / lean['wall_median_s']:.2f}"
            cpu_ratio = f"{c['cpu_median_s'] / lean['cpu_median_s']:.2f}"
        peak = f"{c['peak_rss_mib']:.0f}"
        lines.append(
            f"{name:<28} {c['wall_median_s']:>7.3f} {c['cpu_median_s']:>6.3f} {ratio:>9} {cpu_ratio:>8} "
            f"{peak:>8}"
        )
    if lean is None:
        lines.append("moderngl is not installed (pip install -e '.[peers]'): no lean-script figures")
    for name, c in configs.items():
        if c["stages_median_ms"]:
            parts = ", ".join(f"{k} {v:.0f}" for k, v in c["stages_median_ms"].items())
            lines.append(f"  {name} (median ms): {parts}")
    ffi = next((c["ffi"] for c in configs.values() if c["ffi"]), None)
    if ffi:
        lines.append(f"  {ffi}")
    return lines
