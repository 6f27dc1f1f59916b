"""The pygfx peer for ``shade bench speed --peers``: the same icosphere scene (smooth normals, one
point light, MeshPhongMaterial) through pygfx's offscreen canvas on the same wgpu/lavapipe, with
supersampling and anti-aliasing off, read back to NumPy. Run as a script; prints one JSON object and its
peak memory. Not imported by shade itself.

    python -m renderer.measure.peers.pygfx_peer warm '[[3, 512, 512], ...]' REPEATS
    python -m renderer.measure.peers.pygfx_peer cold OUT.png
"""

import json
import sys
import time

import numpy as np

from renderer.measure.timing import time_frames


def main(argv):
    t0 = time.perf_counter()
    import pygfx as gfx
    from rendercanvas.offscreen import RenderCanvas

    from renderer.scene.meshes import icosphere

    configs = [[3, 512, 512]] if argv[0] == "cold" else json.loads(argv[1])
    repeats = 0 if argv[0] == "cold" else int(argv[2])
    out = {"renderer": "pygfx " + gfx.__version__, "results": []}
    for subdivisions, w, h in configs:
        canvas = RenderCanvas(size=(w, h), pixel_ratio=1)
        renderer = gfx.WgpuRenderer(canvas, pixel_ratio=1, pixel_filter=0)
        renderer.ppaa = "none"
        p, f, n = icosphere(subdivisions)
        geometry = gfx.Geometry(positions=p.astype("f4"), normals=n.astype("f4"), indices=f.astype("i4"))
        scene = gfx.Scene()
        scene.add(gfx.Mesh(geometry, gfx.MeshPhongMaterial(color=(0.7, 0.3, 0.2), shininess=32)))
        scene.add(gfx.AmbientLight(intensity=0.1))
        light = gfx.PointLight(intensity=1.0)
        light.local.position = (3, 3, 3)
        scene.add(light)
        camera = gfx.PerspectiveCamera(40, w / h)
        camera.local.position = (0, 0, 3.2)

        def frame(canvas=canvas, renderer=renderer, scene=scene, camera=camera):
            canvas.request_draw(lambda: renderer.render(scene, camera))
            return np.asarray(canvas.draw())

        if argv[0] == "cold":
            from PIL import Image

            Image.fromarray(frame()[..., :3]).save(argv[1])
            out["cold_s"] = time.perf_counter() - t0
            break
        out["results"].append({"subdivisions": subdivisions, "size": [w, h], **time_frames(frame, repeats)})
    print(json.dumps(out))
    from renderer.measure.bench_speed import peak_rss_mib

    print("peak", peak_rss_mib())


if __name__ == "__main__":
    main(sys.argv[1:])
