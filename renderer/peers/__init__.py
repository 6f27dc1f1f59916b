"""Peer renderers for ``shade bench speed --peers``, each run as its own script (see bench_speed.py)."""

import time

import numpy as np


def time_frames(frame, repeats: int, warmup: int = 3) -> dict:
    """Median and IQR (ms) of ``repeats`` calls of ``frame`` after ``warmup`` untimed ones."""
    for _ in range(warmup):
        frame()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        frame()
        times.append(time.perf_counter() - t)
    q = np.percentile(times, [25, 50, 75]) * 1e3
    return {"median_ms": float(q[1]), "iqr_ms": float(q[2] - q[0])}
