"""Timing warm frames: the one loop every benchmark uses (the caller's ``frame`` decides what a frame is
and how the GPU is synchronised before the clock is read)."""

import time

import numpy as np


def time_frames(frame, repeats: int, warmup: int = 3, progress=None) -> dict:
    """Median, IQR, min and max (ms) of ``repeats`` calls of ``frame`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        frame()
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        frame()
        times.append(time.perf_counter() - t)
        if progress is not None:
            progress(f"frame {i + 1}/{repeats}")
    q = np.percentile(times, [25, 50, 75]) * 1e3
    return {
        "median_ms": float(q[1]),
        "iqr_ms": float(q[2] - q[0]),
        "min_ms": 1e3 * min(times),
        "max_ms": 1e3 * max(times),
    }
