"""``shade bench views``: many views of one scene per second — shade's multi-view path against the lean
moderngl loop (renderer/measure/peers/moderngl_peer.py, in its own process), the same 20,480-triangle
Phong sphere and the same orbiting cameras on every side, rounds in a new random order each, medians of
the per-round ratios.

Rows: the views written as PNGs (shade's turntable and ``shade.render(views=, out=)`` — many views per
submit, PNGs encoded by a small pool — against moderngl rendering, reading back 8-bit and encoding each
PNG in a worker thread with the same PNG writer, and the same moderngl loop on shade's pool); rendering
alone with 8-bit readback, no files; the views as float arrays through ``shade.render(views=...)``
against one ``shade.render`` call per view; the CPU of each side by thread
(main, lavapipe's queue thread, llvmpipe's rasterizers, the PNG pool). Then the timeline of one
multi-view run (when each batch was encoded, submitted and mapped: whether they overlap), optionally the
three target layouts, and optionally a long turntable's memory.
"""

import itertools
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from renderer.gpu import heap
from renderer.io.image_io import PNG_WORKERS
from renderer.measure import workload
from renderer.measure.bench_speed import PEERS, PeerProcess, workload_scene
from renderer.scene.materials import ShadingModel
from renderer.scene.orbit import orbit

# The lean moderngl loop of issue 27's goal writes its PNGs on one thread; the same loop on shade's pool
# shows how much of shade's lead is the pool (the fsyncs overlapping) rather than the rendering.
PEER_POOL = f"png: moderngl, {PNG_WORKERS} PNG threads"
# shade's turntable with its PNG threads at a lower priority: on an otherwise idle machine they should
# then take the cores where lavapipe's binning and rasterizing leave one idle, instead of slowing the
# rasterizer (an experiment; the default stays at the same priority). Under load other processes fill
# those gaps and it measured level (docs/views.md).
NICE_PNG = 10
NICED = f"png: shade, PNG threads at nice {NICE_PNG}"
PAIRS = (
    ("png: shade", "png: moderngl"),
    (NICED, "png: moderngl"),
    (NICED, "png: shade"),
    ("png: shade", PEER_POOL),
    ("png: shade.render(out=)", "png: moderngl"),
    ("png: shade 1 view/submit, 1 PNG thread", "png: moderngl"),
    ("render 8-bit: shade views", "render 8-bit: moderngl"),
    ("render 8-bit: shade views", "render 8-bit: shade 1 view/call"),
    ("render 8-bit: shade views", "render 8-bit: shade views, map first"),
    ("arrays: shade.render(views=)", "render 8-bit: moderngl"),
    ("arrays: shade.render(views=)", "arrays: shade.render per view"),
)


def spec_for(size: tuple[int, int], subdivisions: int) -> dict:
    return {"mesh": "icosphere", "subdivisions": subdivisions, "model": "phong", "size": list(size),
            "readback": "display"}  # fmt: skip


def cameras(views: int) -> list:
    """The turntable's cameras: the workload camera turned by 360°/views about the vertical axis."""
    start = workload.camera()
    return [orbit(start, 360.0 * i / views, 0.0) for i in range(views)]


def _timed(fn) -> tuple[float, float, dict]:
    """(wall, CPU, CPU by thread role) seconds of ``fn()`` in this process, every thread counted (the
    rasterizer's too)."""
    pid = os.getpid()
    t, c, threads = time.perf_counter(), time.process_time(), thread_cpu(pid)
    fn()
    wall, used = time.perf_counter() - t, time.process_time() - c
    return wall, used, by_role(threads, thread_cpu(pid), used)


ROLES = ("main", "driver", "rasterizer", "ended", "other")


def thread_cpu(pid: int) -> dict[int, tuple[str, float]]:
    """Each live thread's role and CPU seconds so far: ``main``; ``rasterizer``, llvmpipe's threads
    (named llvmpipe-N); in this process ``driver``, the threads Python did not start (lavapipe's queue
    thread, which runs the vertex stage and bins), and ``other``, Python's (wgpu-py's poll thread); in a
    peer every other thread is ``other``."""
    import threading

    python = {t.native_id for t in threading.enumerate()} if pid == os.getpid() else None
    out = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{tid}/stat") as f:
                text = f.read()
        except OSError:  # the thread ended meanwhile
            continue
        comm, fields = text[text.index("(") + 1 : text.rindex(")")], text.rsplit(")", 1)[1].split()
        if int(tid) == pid:
            role = "main"
        elif comm.startswith("llvmpipe"):
            role = "rasterizer"
        else:
            role = "other" if python is None or int(tid) in python else "driver"
        out[int(tid)] = (role, (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK"))
    return out


def by_role(before: dict, after: dict, total: float) -> dict[str, float]:
    """CPU seconds by role between two ``thread_cpu`` snapshots; ``ended``: what the process used beyond
    its threads alive at both (a pool started and shut down in between: the PNG writers)."""
    out = dict.fromkeys(ROLES, 0.0)
    for tid, (role, seconds) in after.items():
        if tid in before:
            out[role] += seconds - before[tid][1]
    out["ended"] = max(0.0, total - sum(out.values()))
    return out


def _cpu_of(pid: int) -> float:
    """CPU seconds (user + system) a process has used so far, every thread counted."""
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _peer_timed(peer, **msg) -> tuple[float, float, dict]:
    """(the peer's own wall clock, its CPU, its CPU by thread role) seconds for one request."""
    pid = peer.proc.pid
    c, threads = _cpu_of(pid), thread_cpu(pid)
    seconds = peer.ask(**msg)["seconds"]
    used = _cpu_of(pid) - c
    return seconds, used, by_role(threads, thread_cpu(pid), used)


def shade_sides(spec: dict, views: int, tmp: str, shade_turntable, api_render) -> dict:
    """name -> a function doing one round of that side's work and returning its seconds. The app layer
    hands in the turntable and ``shade.render`` (measure sits below both)."""
    from renderer.gpu.offscreen_render import render_display
    from renderer.gpu.views import render_views

    size = tuple(spec["size"])
    scene = workload_scene(spec)
    cams = cameras(views)
    scenes = [replace(scene, camera=c) for c in cams]
    phong = ShadingModel.PHONG

    def png(name: str, **options):
        out = Path(tmp) / name
        out.mkdir()
        # A new scene each round, as the moderngl side sets up its buffers each round.
        return lambda: _timed(
            lambda: shade_turntable(workload_scene(spec), out, views, size, phong, **options)
        )

    api_out = Path(tmp) / "api"
    api_out.mkdir()
    pattern = str(api_out / "frame_{i:04d}.png")

    return {
        "png: shade": png("shade"),
        "png: shade.render(out=)": lambda: _timed(
            lambda: api_render(workload_scene(spec), size, model="phong", views=cams, out=pattern)
        ),
        "png: shade 1 view/submit, 1 PNG thread": png("shade-1", batch=1, workers=1),
        NICED: png("shade-nice", png_nice=NICE_PNG),
        "render 8-bit: shade views": lambda: _timed(
            lambda: list(render_views(scenes, size, phong, display=True))
        ),
        "render 8-bit: shade views, map first": lambda: _timed(
            lambda: list(render_views(scenes, size, phong, display=True, submit_ahead=False))
        ),
        "render 8-bit: shade 1 view/call": lambda: _timed(
            lambda: [render_display(s, size, phong, check=False) for s in scenes]
        ),
        "arrays: shade.render(views=)": lambda: _timed(
            lambda: api_render(scene, size, model="phong", views=cams)
        ),
        "arrays: shade.render per view": lambda: _timed(
            lambda: [api_render(scene, size, model="phong", camera=c) for c in cams]
        ),
    }


def run(
    size: tuple[int, int] = (256, 256),
    views: int = 64,
    rounds: int = 5,
    subdivisions: int = 5,
    seed: int = 0,
    shade_turntable=None,
    api_render=None,
    progress=lambda msg: None,
) -> dict:
    """Seconds per side and round (each side's own clock), frames/s, the paired per-round ratios and
    their medians, and whether shade's and moderngl's PNGs show the same picture."""
    import importlib.util

    rng = np.random.default_rng(seed)
    spec = spec_for(size, subdivisions)
    peer = None
    if importlib.util.find_spec("moderngl") is not None:
        progress("starting the moderngl peer")
        peer = PeerProcess("moderngl", PEERS["moderngl"][0])
    seconds: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    roles: dict[str, dict[str, list[float]]] = {}  # side → role → CPU ms a frame, per round
    with tempfile.TemporaryDirectory(prefix="shade-bench-views-") as tmp:
        sides = shade_sides(spec, views, tmp, shade_turntable, api_render)
        if peer is not None:
            out = os.path.join(tmp, "moderngl")
            os.makedirs(out)
            sides["png: moderngl"] = lambda: _peer_timed(
                peer, op="turntable", spec=spec, frames=views, out=out
            )
            pool_out = os.path.join(tmp, "moderngl-pool")
            os.makedirs(pool_out)
            sides[PEER_POOL] = lambda: _peer_timed(
                peer, op="turntable", spec=spec, frames=views, out=pool_out, workers=PNG_WORKERS
            )
            sides["render 8-bit: moderngl"] = lambda: _peer_timed(peer, op="views", spec=spec, frames=views)
        for name, fn in sides.items():  # warm: pipelines, targets, the peer's context
            progress(f"warming {name}")
            fn()
        for r in range(rounds):
            for name in rng.permutation(list(sides)):
                progress(f"round {r + 1}/{rounds}: {name}")
                wall, used, by_role = sides[name]()
                seconds.setdefault(name, []).append(wall)
                cpu.setdefault(name, []).append(used)
                for role, used in by_role.items():
                    roles.setdefault(name, {}).setdefault(role, []).append(1e3 * used / views)
        same = _same_png(tmp) if peer is not None else None
        api_files = _same_files(Path(tmp) / "api", Path(tmp) / "shade")
        if (Path(tmp) / "shade-nice").is_dir():  # the niced turntable's files are the same files too
            api_files = api_files and _same_files(Path(tmp) / "shade-nice", Path(tmp) / "shade")
    info = peer.info() if peer is not None else "moderngl not installed (pip install -e '.[peers]')"
    if peer is not None:
        peer.quit()
    fps = {name: [views / s for s in values] for name, values in seconds.items()}
    cpu_ms = {name: [1e3 * c / views for c in values] for name, values in cpu.items()}
    return {"spec": spec, "views": views, "rounds": rounds, "fps": fps, "cpu_ms": cpu_ms, "peer": info,
            "heap": heap.describe(), "same_picture": same, "api_files_identical": api_files,
            "pairs": pairs(fps), "thread_cpu_ms": roles}  # fmt: skip


def pairs(fps: dict) -> list[dict]:
    """Per-round ratios a ÷ b of frames/s for each pair both sides of which ran, and their median."""
    out = []
    for a, b in PAIRS:
        if a in fps and b in fps:
            ratios = np.array(fps[a]) / np.array(fps[b])
            out.append(
                {"a": a, "b": b, "ratios": [float(x) for x in ratios], "median": float(np.median(ratios))}
            )
    return out


def _same_files(a: Path, b: Path) -> bool:
    """Whether two folders hold the same files, byte for byte (the API's and the turntable's PNGs)."""
    names = sorted(p.name for p in a.iterdir())
    if names != sorted(p.name for p in b.iterdir()):
        return False
    return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)


def _same_png(tmp: str) -> float:
    """Share of pixels within 2 levels between shade's and moderngl's second PNG."""
    from PIL import Image

    a = np.asarray(Image.open(os.path.join(tmp, "shade", "frame_0001.png")), dtype=int)
    b = np.asarray(Image.open(os.path.join(tmp, "moderngl", "frame_0001.png")), dtype=int)
    return float((np.abs(a - b) <= 2).all(axis=2).mean())


def timeline(
    size=(256, 256), views: int = 64, subdivisions: int = 5, batch=None, ring=None, submit_ahead=True
) -> dict:
    """One multi-view run of ``views`` 8-bit frames with its per-batch clock (ms from the start)."""
    from renderer.gpu import views as multi

    scene = workload_scene(spec_for(size, subdivisions))
    scenes = [replace(scene, camera=c) for c in cameras(views)]
    options = {"batch": batch or multi.DEFAULT_BATCH, "ring": ring or multi.DEFAULT_RING}
    options["submit_ahead"] = submit_ahead
    list(multi.render_views(scenes, size, ShadingModel.PHONG, display=True, **options))  # warm
    clock = multi.Timeline()
    t0 = time.perf_counter()
    list(multi.render_views(scenes, size, ShadingModel.PHONG, display=True, timeline=clock, **options))
    total = time.perf_counter() - t0
    rows = [[row[0]] + [1e3 * (t - t0) for t in row[1:]] for row in clock.rows]
    return {"views": views, "seconds": total, "rows": rows, **options}


def layouts(size=(256, 256), views: int = 64, subdivisions: int = 5, batch: int = 16, repeats: int = 3):
    """frames/s of each target layout (median of ``repeats``) and whether its frames equal the one-view
    path's byte for byte."""
    from renderer.gpu import views as multi
    from renderer.gpu.offscreen_render import get_renderer, render_display

    renderer = get_renderer()
    scene = workload_scene(spec_for(size, subdivisions))
    scenes = [replace(scene, camera=c) for c in cameras(views)]
    alone = [render_display(s, size, ShadingModel.PHONG, check=False) for s in scenes]
    out = {}
    for layout in multi.LAYOUTS:
        targets = multi.ViewTargets(renderer.device, size, batch, True, layout=layout)
        try:
            frames = list(multi.stream(renderer, targets, scenes, ShadingModel.PHONG))
            same = all(a.tobytes() == b.tobytes() for a, b in zip(frames, alone, strict=True))
            times = [_timed(lambda t=targets: list(multi.stream(renderer, t, scenes, ShadingModel.PHONG)))
                     for _ in range(repeats)]  # fmt: skip
        finally:
            targets.destroy()
        out[layout] = {"fps": views / float(np.median([t[0] for t in times])), "identical": same}
    return out


THREADS = (1, 2, 4, 8)  # PNG pool sizes png_threads compares


def png_threads(size=(256, 256), views: int = 64, subdivisions: int = 5, rounds: int = 5, threads=THREADS):
    """Files a second writing the views' PNGs through the writer alone (``PngWriter``: encode_png, a
    temporary, two fsyncs, a rename) on each number of ``threads``, alternated in a new order each round;
    the frames are drawn once beforehand."""
    from renderer.gpu.views import render_views
    from renderer.io.image_io import PngWriter

    scene = workload_scene(spec_for(size, subdivisions))
    frames = list(render_views([replace(scene, camera=c) for c in cameras(views)], size, ShadingModel.PHONG,
                               display=True))  # fmt: skip
    rng = np.random.default_rng(0)
    rates: dict[int, list[float]] = {n: [] for n in threads}
    with tempfile.TemporaryDirectory(prefix="shade-bench-png-") as tmp:
        for _ in range(rounds):
            for n in rng.permutation(threads):
                t = time.perf_counter()
                with PngWriter(True, int(n)) as pool:
                    for i, frame in enumerate(frames):
                        pool.write(Path(tmp) / f"{n}-{i:05d}.png", frame)
                rates[int(n)].append(views / (time.perf_counter() - t))
        split = png_cpu_split(frames, Path(tmp), rounds)
    return {"views": views, "size": list(size), "files_per_s": rates, "cpu_ms_a_file": split}


def png_cpu_split(frames: list, folder: Path, rounds: int = 5) -> dict[str, float]:
    """Where one PNG's CPU goes, in this thread alone (medians over ``rounds`` passes over the frames, ms
    a file): ``encode_png`` whole, the zlib stream alone (the same level, on the same filtered rows),
    hence the rest of the encoder (rows, chunks, CRCs), and the writer with the encoded bytes (temporary,
    its fsync, rename, the folder's fsync) with its wall time (the fsyncs wait on the disk)."""
    import zlib

    from renderer.io import image_io

    pngs = [image_io.encode_png(f[..., :3]) for f in frames]
    rows = [zlib.decompress(_idat(p)) for p in pngs]  # the encoder's own filtered rows, back from its stream
    timed: dict[str, list[float]] = {"encode_png": [], "zlib": [], "writer": [], "writer_wall": []}
    for _ in range(rounds):
        c = time.thread_time()
        for f in frames:
            image_io.encode_png(f[..., :3])
        timed["encode_png"].append(time.thread_time() - c)
        c = time.thread_time()
        for r in rows:
            zlib.compress(r, image_io.PNG_COMPRESS_LEVEL)
        timed["zlib"].append(time.thread_time() - c)
        c, t = time.thread_time(), time.perf_counter()
        for i, data in enumerate(pngs):
            image_io.write_bytes(folder / f"split-{i:05d}.png", data)
        timed["writer"].append(time.thread_time() - c)
        timed["writer_wall"].append(time.perf_counter() - t)
    out = {k: 1e3 * float(np.median(v)) / len(frames) for k, v in timed.items()}
    out["encoder_rest"] = out["encode_png"] - out["zlib"]
    return out


def _idat(png: bytes) -> bytes:
    """The IDAT data of a PNG encode_png wrote (its one zlib stream), through the PNG reader's chunks."""
    from renderer.io.image_read import png_chunks

    idat = b"".join(body for kind, body in png_chunks(png) if kind == b"IDAT")
    if not idat:
        raise ValueError("not a PNG of encode_png's layout (IHDR, one IDAT, IEND)")
    return idat


def format_png_threads(result: dict) -> list[str]:
    w, h = result["size"]
    lines = [f"{result['views']} PNGs of {w}x{h} through the writer alone (files/s, median and per round):"]
    for n, rates in result["files_per_s"].items():
        lines.append(f"  {n} thread(s) {np.median(rates):7.1f}  ({' '.join(f'{x:.0f}' for x in rates)})")
    if split := result.get("cpu_ms_a_file"):
        lines.append(
            f"CPU ms a file, one thread alone: encode_png {split['encode_png']:.2f} (zlib "
            f"{split['zlib']:.2f}, rows, chunks and CRCs {split['encoder_rest']:.2f}); the writer "
            f"{split['writer']:.2f} "
            f"(temporary, fsync, rename, the folder's fsync; {split['writer_wall']:.2f} ms wall)"
        )
    return lines


def turntable_memory(shade_turntable, frames: int, size=(256, 256), subdivisions: int = 5, at=1000) -> dict:
    """Peak resident memory (VmHWM) of this process after frame ``at`` and after the last frame of a
    ``frames``-frame turntable of the sphere (written to a temporary folder)."""
    from renderer.measure.serve import peak_rss_mib

    marks: dict[int, float] = {}

    def progress(msg: str) -> None:
        done = int(msg.split()[1].split("/")[0])
        if done in (at, frames):
            marks[done] = peak_rss_mib()

    with tempfile.TemporaryDirectory(prefix="shade-bench-memory-") as tmp:
        scene = workload_scene(spec_for(size, subdivisions))
        fps = shade_turntable(scene, Path(tmp), frames, size, ShadingModel.PHONG, progress=progress)
    return {"frames": frames, "at": at, "peak_mib": marks, "fps": fps}


def format_views(result: dict) -> list[str]:
    spec, views = result["spec"], result["views"]
    w, h = spec["size"]
    tris = 20 * 4 ** int(spec["subdivisions"])
    lines = [
        f"{views} views of the {tris:,}-triangle Phong sphere at {w}x{h}, {result['rounds']} rounds in "
        "random order (each side's own clock; the machine may be shared: ratios, not absolute rates)",
        f"peer: {result['peer']}",
        f"shade: C heap {result.get('heap', 'not recorded')}",
        "",
        f"{'side':42s} {'frames/s':>9s} {'CPU ms/frame':>13s}  frames/s per round",
    ]
    for name, fps in result["fps"].items():
        cpu = np.median(result["cpu_ms"][name])
        lines.append(f"{name:42s} {np.median(fps):9.1f} {cpu:13.2f}  {' '.join(f'{x:.1f}' for x in fps)}")
    lines.append("(medians; CPU: every thread of the side's process, the rasterizer's included)")
    if result.get("thread_cpu_ms"):
        lines += ["", f"{'CPU ms/frame by thread (medians)':42s} " + " ".join(f"{r:>10s}" for r in ROLES)]
        for name, by_role in result["thread_cpu_ms"].items():
            cells = " ".join(f"{np.median(by_role[r]):10.2f}" for r in ROLES)
            lines.append(f"{name:42s} {cells}")
        lines += [
            "(driver: lavapipe's queue thread, the vertex stage and binning; rasterizer: llvmpipe's",
            " threads; ended: threads started and stopped in the round, the PNG pool; a peer draws in main)",
        ]
    lines += ["", f"{'ratio (frames/s, per round)':84s} median"]
    for p in result["pairs"]:
        label = f"{p['a']} ÷ {p['b']}"
        lines.append(f"{label:84s} {p['median']:.2f}  ({' '.join(f'{x:.2f}' for x in p['ratios'])})")
    if "api_files_identical" in result:
        same = "identical" if result["api_files_identical"] else "NOT identical"
        lines.append(
            f"shade.render(out=)'s PNGs and shade turntable's (at either priority), byte for byte: {same}"
        )
    if result["same_picture"] is not None:
        lines.append(
            f"same picture (shade vs moderngl frame 1, pixels within 2 levels): {result['same_picture']:.1%}"
        )
    return lines


def format_timeline(t: dict) -> list[str]:
    schedule = (
        "batch i+1 submitted before batch i is mapped (the default)"
        if t["submit_ahead"]
        else "map first: batch i+1 encoded before batch i is mapped, submitted right after"
    )
    lines = [
        f"timeline: {t['views']} views, {t['batch']} per submit, {t['ring']} readback buffers, {schedule}: "
        f"{t['views'] / t['seconds']:.1f} frames/s (ms from the start)",
        f"{'batch':>5s} {'views':>5s} {'encode':>17s} {'submit':>17s} {'map (wait + map)':>17s}",
    ]
    for i, (n, enc0, enc1, sub0, sub1, map0, map1) in enumerate(t["rows"]):
        lines.append(
            f"{i:5d} {n:5.0f} {enc0:8.1f}–{enc1:8.1f} {sub0:8.1f}–{sub1:8.1f} {map0:8.1f}–{map1:8.1f}"
        )
    rows = t["rows"]
    # Batch i+1 was encoded while batch i was being drawn when its encoding ended before i's map returned.
    encoded_ahead = sum(1 for a, b in itertools.pairwise(rows) if b[2] <= a[6])
    # Handed to the driver before the previous batch's map returned: lavapipe then starts it the moment
    # the previous one is done (its submit returns then), instead of when Python has woken to the map.
    handed = sum(1 for a, b in itertools.pairwise(rows) if b[3] < a[6])
    lines += [
        f"batches encoded while the previous one was still being drawn: {encoded_ahead} of {len(rows) - 1}",
        f"batches submitted before the previous one's map returned: {handed} of {len(rows) - 1}",
        f"median ms a batch: encode {np.median([r[2] - r[1] for r in rows]):.1f}, submit "
        f"{np.median([r[4] - r[3] for r in rows]):.1f}, map {np.median([r[6] - r[5] for r in rows]):.1f} "
        "(a long submit or map is a wait for the rasterizer)",
    ]
    return lines


def format_layouts(rows: dict) -> list[str]:
    lines = ["target layouts (8-bit, 16 views per submit):"]
    for name, r in rows.items():
        same = "byte-identical to one view per render" if r["identical"] else "NOT identical to one view"
        lines.append(f"  {name:9s} {r['fps']:7.1f} frames/s  {same}")
    return lines


def format_memory(m: dict) -> list[str]:
    peaks = m["peak_mib"]
    first, last = peaks.get(m["at"]), peaks.get(m["frames"])
    growth = f"{(last / first - 1):+.1%}" if first and last else "n/a"
    return [
        f"turntable of {m['frames']:,} frames: peak RSS {first:.0f} MiB after frame {m['at']:,}, "
        f"{last:.0f} MiB after frame {m['frames']:,} ({growth}); {m['fps']:.1f} frames/s"
    ]
