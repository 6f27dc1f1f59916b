"""``shade bench frame``: warm frame time of one icosphere scene, render + float readback, as medians."""

import statistics
import time

from renderer.bench_speed import icosphere_scene
from renderer.materials import ShadingModel


def bench_frame(
    subdivisions: int, size: tuple[int, int], model: ShadingModel, repeats: int, progress=lambda msg: None
) -> dict:
    from renderer.offscreen_render import render_array

    t0 = time.perf_counter()
    scene = icosphere_scene(subdivisions)
    render_array(scene, size, model=model)  # first frame: device, pipeline, upload
    first = time.perf_counter() - t0
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        render_array(scene, size, model=model)  # the readback maps the texture: GPU work is finished
        times.append(time.perf_counter() - t)
        progress(f"frame {i + 1}/{repeats}")
    progress("")
    result = {
        "triangles": scene.roots[0].mesh.triangle_count,
        "size": f"{size[0]}x{size[1]}",
        "model": model.value,
        "first_frame_s": first,
        "median_ms": 1e3 * statistics.median(times),
        "min_ms": 1e3 * min(times),
        "max_ms": 1e3 * max(times),
        "repeats": repeats,
    }
    return result
