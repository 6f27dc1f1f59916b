"""``shade bench flip``: the GPU ꟻLIP beside the reference implementation (flip-evaluator, C++ with OpenMP on
the CPU), paired in one process: rounds alternate the two on the same pair, warm (one untimed run of each
first); medians of wall and CPU time (this process, all threads: lavapipe's and OpenMP's), their ratio,
the agreement of the two means, and the stages of one timed GPU run.
"""

import statistics
import time

import numpy as np

from renderer.measure.flip import flip

SIZES = ((1920, 1080), (512, 512))


def bench_pair(size: tuple[int, int], seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A display-valued pair: smooth colour gradients with a disc and stripes, and a noisy copy."""
    w, h = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    disc = ((x - w / 2) ** 2 + (y - h / 2) ** 2 < (min(w, h) / 3) ** 2).astype(np.float32)
    ref = np.stack([0.5 + 0.5 * np.sin(x / 9), y / max(h - 1, 1), 0.8 * disc], axis=-1).astype(np.float32)
    noise = np.random.default_rng(seed).normal(0.0, 0.03, ref.shape).astype(np.float32)
    return ref, np.clip(ref + noise, 0.0, 1.0)


def _timed(fn) -> tuple[float, float, object]:
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - wall, time.process_time() - cpu, out


def measure(size: tuple[int, int], rounds: int) -> dict:
    """Median wall and CPU seconds of ours and the reference's on one pair, alternated round by round."""
    ref, test = bench_pair(size)
    try:
        import flip_evaluator
    except ImportError:
        flip_evaluator = None
    ours = lambda: flip(ref, test)  # noqa: E731
    theirs = (lambda: flip_evaluator.evaluate(ref, test, "LDR")) if flip_evaluator else None
    ours()
    if theirs:
        theirs()
    samples: dict[str, list] = {"ours": [], "theirs": []}
    for _ in range(rounds):
        samples["ours"].append(_timed(ours))
        if theirs:
            samples["theirs"].append(_timed(theirs))
    out = {"size": size, "stages": flip(ref, test, timed=True).stages}
    for side, runs in samples.items():
        if runs:
            out[side] = {
                "wall_s": statistics.median(r[0] for r in runs),
                "cpu_s": statistics.median(r[1] for r in runs),
                "mean": float(runs[-1][2].mean if side == "ours" else runs[-1][2][1]),
            }
    return out


def report(rounds: int = 5) -> list[str]:
    lines = ["FLIP (LDR, 67 ppd), warm, medians of alternated rounds; wall and CPU seconds of this process"]
    for size in SIZES:
        m = measure(size, rounds)
        w, h = size
        o = m["ours"]
        line = f"{w}x{h}: shade (GPU) {o['wall_s']:.3f} s wall, {o['cpu_s']:.3f} s CPU"
        if "theirs" in m:
            t = m["theirs"]
            line += (
                f"; flip-evaluator {t['wall_s']:.3f} s wall, {t['cpu_s']:.3f} s CPU; "
                f"ratio shade/flip-evaluator {o['wall_s'] / t['wall_s']:.2f} wall, "
                f"{o['cpu_s'] / t['cpu_s']:.2f} CPU; "
                f"means {o['mean']:.6f} vs {t['mean']:.6f}"
            )
        else:
            line += " (flip-evaluator not installed: pip install flip-evaluator)"
        lines.append(line)
        stages = ", ".join(f"{k} {v * 1000:.1f}" for k, v in m["stages"].items())
        lines.append(f"  stages (ms, each submitted alone and waited for): {stages}")
    return lines
