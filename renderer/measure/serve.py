"""The loop a side of ``shade bench speed`` runs in its own process: one JSON request per line on stdin,
one JSON reply per line on stdout, so the benchmark can interleave shade and every peer frame by frame
(round by round, in shuffled order) on one machine. Requests:

- ``{"op": "setup", "spec": {...}}``: build the workload (see workload.py) and draw a few untimed frames;
- ``{"op": "time", "frames": N}``: draw N frames, reply their wall times and this process's CPU times
  in ms (``time.process_time``: every thread of the process, so a side's GPU driver threads — lavapipe's,
  llvmpipe's — count with it; less moved by other jobs on a shared machine than the wall time);
- ``{"op": "image", "out": FILE}``: save the last frame as .npy, row 0 at the top (for the check that
  every side draws the same picture);
- ``{"op": "turntable", "spec": {...}, "frames": N, "out": DIR}``: N frames orbiting the camera, written
  as PNGs (the spec's readback is "display");
- ``{"op": "views", "spec": {...}, "frames": N}``: the same N cameras drawn and read back, no files;
- ``{"op": "quit"}``: reply this process's peak memory and exit.

``python -m PEER cold OUT.png`` instead draws the cold-start workload once (process start to PNG) and prints
its peak memory on the last line.

A side is an object with ``info() -> str``, ``setup(spec)``, ``frame() -> ndarray`` and
``turntable(spec, frames, out) -> None``.
"""

import json
import sys
import time

import numpy as np

from renderer.gpu import heap

WARMUP = 3


def peak_rss_mib() -> float:
    """This process's own peak resident memory (VmHWM: the address space made at exec)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def timed_frames(frame, frames: int, state: dict) -> tuple[list[float], list[float]]:
    """``frames`` calls of ``frame`` (the last result kept in ``state``): each one's wall time and this
    process's CPU time (all its threads), in ms."""
    wall, cpu = [], []
    for _ in range(frames):
        t, c = time.perf_counter(), time.process_time()
        state["last"] = frame()
        cpu.append(1e3 * (time.process_time() - c))
        wall.append(1e3 * (time.perf_counter() - t))
    return wall, cpu


def handle(side, msg: dict, state: dict) -> dict:
    op = msg["op"]
    if op == "info":
        return {"renderer": f"{side.info()}; C heap {heap.describe()}"}
    if op == "setup":
        side.setup(msg["spec"])
        for _ in range(WARMUP):
            state["last"] = side.frame()
        return {"ok": True}
    if op == "time":
        times, cpu = timed_frames(side.frame, int(msg["frames"]), state)
        return {"times_ms": times, "cpu_ms": cpu}
    if op == "image":
        np.save(msg["out"], np.ascontiguousarray(state["last"]))
        return {"ok": True}
    if op == "views":
        t = time.perf_counter()
        side.views(msg["spec"], int(msg["frames"]))
        return {"seconds": time.perf_counter() - t}
    if op == "turntable":
        t = time.perf_counter()
        threads = {"workers": int(msg["workers"])} if "workers" in msg else {}  # moderngl's PNG pool
        side.turntable(msg["spec"], int(msg["frames"]), msg["out"], **threads)
        return {"seconds": time.perf_counter() - t}
    if op == "quit":
        return {"peak_rss_mib": peak_rss_mib()}
    raise ValueError(f"unknown op {op!r}")


COLD = {"mesh": "icosphere", "subdivisions": 3, "model": "phong", "size": [512, 512], "readback": "display"}


def main(make_side) -> None:
    """A peer module's entry point: the serve loop, or ``cold OUT.png``."""
    heap.keep_heap()  # the heap shade keeps (renderer/gpu/heap.py): every side runs on the same one
    if sys.argv[1:2] == ["cold"]:
        from renderer.io.image_io import save_png_8bit

        side = make_side()
        side.setup(COLD)
        save_png_8bit(sys.argv[2], np.ascontiguousarray(side.frame()))
        print("peak", peak_rss_mib())
        return
    serve(make_side())


def serve(side) -> None:
    state: dict = {}
    out = sys.stdout
    sys.stdout = sys.stderr  # nothing a library prints may corrupt the replies
    for line in sys.stdin:
        msg = json.loads(line)
        try:
            reply = handle(side, msg, state)
        except Exception as exc:  # the parent reports it as this peer's failure, with its message
            reply = {"error": f"{type(exc).__name__}: {exc}"}
        out.write(json.dumps(reply) + "\n")
        out.flush()
        if msg["op"] == "quit":
            break
