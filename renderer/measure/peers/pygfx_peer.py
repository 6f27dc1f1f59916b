"""The pygfx peer of ``shade bench speed --peers``: the workload of workload.py (the same mesh, camera,
one point light of the same colour, the material's colours and shininess) drawn by pygfx's
MeshPhongMaterial (per-fragment Blinn-Phong) on the same wgpu-py/lavapipe, through its offscreen canvas
with supersampling and anti-aliasing off, back faces culled (``side="front"``), read back as its canvas's
8-bit RGBA. So it joins the Phong display rows only (see bench_speed.supports). Run as its own process
(serve.py); not imported by shade.

    python -m renderer.measure.peers.pygfx_peer
"""

import numpy as np

from renderer.measure import workload
from renderer.measure.serve import main


class PygfxSide:
    def __init__(self):
        import pygfx

        self.gfx = pygfx

    def info(self) -> str:
        return f"pygfx {self.gfx.__version__}"

    def setup(self, spec: dict) -> None:
        gfx = self.gfx
        from rendercanvas.offscreen import RenderCanvas

        if spec["model"] != "phong" or spec["readback"] != "display":
            raise ValueError("pygfx draws Phong into an 8-bit canvas only")
        w, h = spec["size"]
        self.canvas = RenderCanvas(size=(w, h), pixel_ratio=1)
        self.renderer = gfx.WgpuRenderer(self.canvas, pixel_ratio=1, pixel_filter=0)
        self.renderer.ppaa = "none"
        mesh = workload.mesh_for(spec)
        geometry = gfx.Geometry(
            positions=mesh.positions.astype("f4"),
            normals=mesh.normals.astype("f4"),
            indices=mesh.faces.astype("i4"),
        )
        m = workload.MATERIAL
        material = gfx.MeshPhongMaterial(
            color=m.diffuse,
            specular=m.specular,
            shininess=m.shininess,
            side="front" if mesh.closed else "both",
        )
        self.scene = gfx.Scene()
        self.scene.add(gfx.Mesh(geometry, material))
        self.scene.add(gfx.AmbientLight(intensity=workload.AMBIENT[0]))
        light = gfx.PointLight(intensity=1.0, decay=0)
        light.local.position = workload.LIGHT_POSITION
        self.scene.add(light)
        cam = workload.camera()
        self.camera = gfx.PerspectiveCamera(cam.fov_y, w / h)
        self.camera.local.position = cam.eye

    def frame(self) -> np.ndarray:
        self.canvas.request_draw(lambda: self.renderer.render(self.scene, self.camera))
        return np.asarray(self.canvas.draw())

    def turntable(self, spec: dict, frames: int, out: str) -> None:
        raise NotImplementedError("no pygfx turntable")


if __name__ == "__main__":
    main(PygfxSide)
