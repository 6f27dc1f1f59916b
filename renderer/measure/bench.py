"""``shade bench frame|skips|textures``: warm frame times as medians of synchronised frames."""

import time

import numpy as np

from renderer.measure.bench_speed import icosphere_scene
from renderer.measure.timing import time_frames
from renderer.scene.materials import ShadingModel


def bench_frame(
    subdivisions: int,
    size: tuple[int, int],
    model: ShadingModel,
    repeats: int,
    progress=lambda msg: None,
    profile: bool = False,
) -> dict:
    """``profile``: also run the timed frames under cProfile and return its report (``"profile"``): where
    a warm frame's time goes, per function, as the claims about it in the README come from."""
    from renderer.gpu.offscreen_render import render_array

    t0 = time.perf_counter()
    scene = icosphere_scene(subdivisions)
    render_array(scene, size, model=model)  # first frame: device, pipeline, upload
    first = time.perf_counter() - t0
    # The readback maps the texture, so each timed frame includes finishing the GPU work.
    t = time_frames(lambda: render_array(scene, size, model=model), repeats, warmup=0, progress=progress)
    progress("")
    report = None
    if profile:
        import cProfile
        import io
        import pstats

        profiler = cProfile.Profile()
        profiler.enable()
        for _ in range(repeats):
            render_array(scene, size, model=model)
        profiler.disable()
        out = io.StringIO()
        stats = pstats.Stats(profiler, stream=out).sort_stats("cumulative")
        out.write(f"cProfile of {repeats} warm frames (per-call times: divide cumtime by {repeats})\n")
        stats.print_stats(30)
        report = out.getvalue()
    return {
        "profile": report,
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
        ("specialised pipeline, ks = 0", scene((0, 0, 0)), {"skip_terms": False}),
        ("specialised pipeline, ks = 0.5", scene((0.5, 0.5, 0.5)), {"skip_terms": False}),
        ("frustum + back-face culling", scene((0.5, 0.5, 0.5), extra=True), {"cull": False}),
    ]
    out = []
    for i, (name, s, off) in enumerate(cases):
        progress(f"[{i + 1}/{len(cases)}] {name}")
        out.append((name, median_ms(Renderer(device), s), median_ms(Renderer(device, **off), s)))
    return out


def bench_textures(
    size=(1024, 768), repeats: int = 20, progress=lambda msg: None
) -> list[tuple[str, str, float, float]]:
    """What texturing costs per frame: (case, model, textured ms, untextured ms), medians of synchronised
    frames (render only; the GPU waited for by a one-texel read), the two alternated frame by frame so
    that load on a shared machine hits both alike. The untextured frame is the same scene with every
    texture removed (the same nodes, meshes, lights, material constants and culling): it draws through
    the untextured pipelines. Cases: spot.obj framed (5,856 triangles, 1024² texture), and a plane
    filling the view head-on under a 1024² texture (every pixel samples: the fragment cost alone)."""
    from dataclasses import replace
    from pathlib import Path

    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.io.scene_file import scene_for_mesh
    from renderer.io.textures import load_texture
    from renderer.scene.camera import Camera
    from renderer.scene.lights import DirectionalLight
    from renderer.scene.materials import Material
    from renderer.scene.meshes import build_shape
    from renderer.scene.scene import Node, Scene

    meshes = Path(__file__).resolve().parents[2] / "meshes"
    renderer = get_renderer()
    target = Offscreen(renderer.device, size)
    spot = scene_for_mesh(meshes / "spot.obj")
    plane = Scene(
        camera=Camera(eye=(0.0, 0.0, 1.2), fov_y=90.0), lights=[DirectionalLight((0.2, -0.3, -1.0))]
    )
    texture = load_texture(meshes / "spot_texture.png")
    plane.add(
        Node("plane", build_shape("plane", {}), rotate=(90.0, 0.0, 0.0), material=Material(texture=texture))
    )

    def untextured(scene: Scene) -> Scene:
        copy = Scene(camera=scene.camera, lights=scene.lights, ambient=scene.ambient, model=scene.model)
        for node, world in scene.drawables():
            copy.add(Node(node.name, node.mesh, matrix=world, material=replace(node.material, texture=None)))
        return copy

    out = []
    cases = [("spot.obj", spot), ("full-view plane", plane)]
    for i, (name, scene) in enumerate(cases):
        bare = untextured(scene)
        assert any(n.material.texture is not None for n, _ in scene.drawables())
        for model in ShadingModel:
            progress(f"[{i + 1}/{len(cases)}] {name} {model.value}")
            times: dict[bool, list[float]] = {True: [], False: []}
            for s in (scene, bare):  # warm: pipelines, uploads, mip chains
                renderer.render(s, target.target, model=model)
                target.sync()
            for _ in range(repeats):
                for textured, s in ((True, scene), (False, bare)):
                    t = time.perf_counter()
                    renderer.render(s, target.target, model=model)
                    target.sync()
                    times[textured].append(time.perf_counter() - t)
            med = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
            out.append((name, model.value, med[True], med[False]))
    target.destroy()
    return out


# --- what the commands print ---------------------------------------------------------------------------


def format_frame(r: dict) -> str:
    """``shade bench frame``'s line."""
    return (
        f"{r['model']} {r['triangles']:,} triangles {r['size']}: median {r['median_ms']:.1f} ms "
        f"(min {r['min_ms']:.1f}, max {r['max_ms']:.1f}, n={r['repeats']}), "
        f"first frame {r['first_frame_s']:.2f} s"
    )


def format_skips(rows: list[tuple[str, float, float]]) -> list[str]:
    """``shade bench skips``'s table: each skip on and off, and the ratio."""
    lines = [f"{'skip':<34} {'on ms':>8} {'off ms':>8} {'on/off':>7}"]
    lines += [f"{name:<34} {on:>8.2f} {off:>8.2f} {on / off:>7.2f}" for name, on, off in rows]
    return lines


def format_textures(
    rows: list[tuple[str, str, float, float]], size: tuple[int, int], repeats: int
) -> list[str]:
    """``shade bench textures``'s table."""
    lines = [f"{size[0]}x{size[1]}, median of {repeats} synchronised frames each, alternated"]
    lines.append(f"{'scene':<16} {'model':<8} {'textured ms':>12} {'untextured ms':>14} {'ratio':>6}")
    lines += [
        f"{name:<16} {model:<8} {textured:>12.2f} {bare:>14.2f} {textured / bare:>6.2f}"
        for name, model, textured, bare in rows
    ]
    return lines


def skip_counts() -> list[tuple[str, str]]:
    """What the skips leave undone, counted through ``FrameStats`` (no timing): the figures the README's
    skip list quotes, as (what, count) rows."""
    from renderer.gpu.frame import Renderer
    from renderer.gpu.mesh_buffers import flat_buffers
    from renderer.gpu.offscreen import Offscreen
    from renderer.gpu.offscreen_render import get_renderer
    from renderer.io.scene_file import load_default_scene
    from renderer.scene.lights import PointLight
    from renderer.scene.meshes import build_shape

    device = get_renderer().device
    target = Offscreen(device, (64, 32))
    scene = load_default_scene()
    scene.lights.append(PointLight((0, 3, 3)))
    r = Renderer(device)
    first = r.render(scene, target.target)
    static = r.render(scene, target.target)
    scene.roots[1].translate = (0.0, 0.2, 0.0)
    moved = r.render(scene, target.target)
    scene.camera.eye = (0.3, 1.3, 6.0)
    camera = r.render(scene, target.target)
    mesh = build_shape("icosphere", {"subdivisions": 6})
    vertices, _ = flat_buffers(mesh)
    return [
        ("default scene, first frame: uniform bytes written", f"{first.uniform_bytes:,}"),
        ("the same frame again: uniform bytes written", f"{static.uniform_bytes:,}"),
        (
            "one node moved: uniform bytes, world matrices recomputed",
            f"{moved.uniform_bytes:,}, {moved.world_matrices}",
        ),
        ("camera moved: uniform bytes (per-frame blocks only)", f"{camera.uniform_bytes:,}"),
        ("pipelines created after the first frame", f"{static.pipelines_created + moved.pipelines_created}"),
        (
            f"flat buffers of {mesh.triangle_count:,} triangles: vertices (mesh's, naive 3 per triangle)",
            f"{len(vertices):,} ({len(mesh.positions):,}, {3 * mesh.triangle_count:,})",
        ),
    ]


def format_skip_counts(rows: list[tuple[str, str]]) -> list[str]:
    """``shade bench skips``'s counts, before its timings."""
    return [f"{what:<76} {count:>22}" for what, count in rows]
