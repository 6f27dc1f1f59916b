"""``shade bench frame``: warm frame time of one icosphere scene, render + float readback, as medians."""

import time

from renderer.measure.bench_speed import icosphere_scene
from renderer.measure.timing import time_frames
from renderer.scene.materials import ShadingModel


def bench_frame(
    subdivisions: int, size: tuple[int, int], model: ShadingModel, repeats: int, progress=lambda msg: None
) -> dict:
    from renderer.gpu.offscreen_render import render_array

    t0 = time.perf_counter()
    scene = icosphere_scene(subdivisions)
    render_array(scene, size, model=model)  # first frame: device, pipeline, upload
    first = time.perf_counter() - t0
    # The readback maps the texture, so each timed frame includes finishing the GPU work.
    t = time_frames(lambda: render_array(scene, size, model=model), repeats, warmup=0, progress=progress)
    progress("")
    return {
        "triangles": scene.roots[0].mesh.triangle_count,
        "size": f"{size[0]}x{size[1]}",
        "model": model.value,
        "first_frame_s": first,
        "median_ms": t["median_ms"],
        "min_ms": t["min_ms"],
        "max_ms": t["max_ms"],
        "repeats": repeats,
    }


def bench_skips(
    repeats: int = 30, size=(1920, 1080), progress=lambda msg: None
) -> list[tuple[str, float, float]]:
    """What two skips save, as (case, with the skip ms, without ms) medians of synchronised frames:
    pipeline specialisation (a 20,480-triangle Phong sphere under one directional light, with and without
    specular) and culling (the same sphere plus two copies behind the camera and off to the side)."""
    from renderer.gpu.frame import Renderer
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.scene.camera import Camera
    from renderer.scene.lights import DirectionalLight
    from renderer.scene.materials import Material
    from renderer.scene.meshes import build_shape
    from renderer.scene.scene import Node, Scene

    device = get_renderer().device
    target = Offscreen(device, size)
    mesh = build_shape("icosphere", {"subdivisions": 5})

    def scene(ks, extra=False):
        s = Scene(camera=Camera(eye=(0.0, 0.0, 3.2)), lights=[DirectionalLight((0.3, -1.0, -0.5))])
        s.add(Node("sphere", mesh, material=Material(specular=ks)))
        if extra:
            s.add(Node("behind", mesh, translate=(0, 0, 8)))
            s.add(Node("aside", mesh, translate=(30, 0, 0)))
        return s

    def median_ms(renderer, s):
        def frame():
            renderer.render(s, target.target, model=ShadingModel.PHONG)
            target.sync()

        return time_frames(frame, repeats)["median_ms"]

    cases = [
        ("specialised pipeline, ks = 0", scene((0, 0, 0)), {"specialize": False}),
        ("specialised pipeline, ks = 0.5", scene((0.5, 0.5, 0.5)), {"specialize": False}),
        ("frustum + back-face culling", scene((0.5, 0.5, 0.5), extra=True), {"cull": False}),
    ]
    out = []
    for i, (name, s, off) in enumerate(cases):
        progress(f"[{i + 1}/{len(cases)}] {name}")
        out.append((name, median_ms(Renderer(device), s), median_ms(Renderer(device, **off), s)))
    return out
