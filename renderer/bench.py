"""``shade bench frame``: warm frame time of one icosphere scene, render + float readback, as medians."""

import statistics
import time

from renderer.camera import Camera
from renderer.lights import PointLight
from renderer.materials import Material, ShadingModel
from renderer.meshes import build_shape
from renderer.scene import Node, Scene


def icosphere_scene(subdivisions: int) -> Scene:
    scene = Scene(camera=Camera(eye=(0.0, 0.0, 3.2)), lights=[PointLight(position=(3.0, 3.0, 3.0))])
    scene.add(Node("sphere", build_shape("icosphere", {"subdivisions": subdivisions}), material=Material()))
    return scene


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
