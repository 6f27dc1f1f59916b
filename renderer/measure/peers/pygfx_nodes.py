"""The pygfx side of ``shade bench nodes``: nodes_bench's grid (the same mesh, camera, point light, ambient
and material colours) drawn by pygfx's MeshPhongMaterial (per-fragment Blinn-Phong) on the same
wgpu-py/lavapipe, through its offscreen canvas (no supersampling or anti-aliasing), back faces culled,
read back as its canvas's 8-bit RGBA, as ``shade bench speed``'s pygfx peer draws. Two ways, the spec's
``mode``: ``loop``, one ``gfx.Mesh`` per node (one geometry shared, a material each: pygfx culls each
mesh against the frustum itself); ``instanced``, one ``gfx.InstancedMesh`` with a matrix per node (pygfx
does not cull instances). Run as its own process (serve.py):

    python -m renderer.measure.peers.pygfx_nodes
"""

import json

import numpy as np

from renderer.measure.serve import main


class PygfxNodes:
    def __init__(self):
        import pygfx

        self.gfx = pygfx
        self.cases: dict[str, tuple] = {}

    def info(self) -> str:
        return f"pygfx {self.gfx.__version__}"

    def setup(self, spec: dict) -> None:
        """Make the spec's case, or switch back to it (each keeps its canvas, renderer and scene)."""
        key = json.dumps(spec, sort_keys=True)
        if key not in self.cases:
            self.cases[key] = self._make(spec)
        self.canvas, self.renderer, self.scene, self.camera = self.cases[key]

    def _make(self, spec: dict) -> tuple:
        from rendercanvas.offscreen import RenderCanvas

        from renderer.measure.nodes_bench import grid_scene

        gfx = self.gfx
        w, h = spec["size"]
        grid = grid_scene(int(spec["nodes"]), int(spec.get("hidden", 0)))
        canvas = RenderCanvas(size=(w, h), pixel_ratio=1)
        renderer = gfx.WgpuRenderer(canvas, pixel_ratio=1, pixel_filter=0)
        renderer.ppaa = "none"
        mesh = grid.roots[0].mesh
        geometry = gfx.Geometry(
            positions=mesh.positions.astype("f4"),
            normals=mesh.normals.astype("f4"),
            indices=mesh.faces.astype("i4"),
        )
        m = grid.roots[0].material
        scene = gfx.Scene()
        if spec["mode"] == "instanced":
            material = gfx.MeshPhongMaterial(color=m.diffuse, specular=m.specular, shininess=m.shininess)
            material.side = "front"
            instanced = gfx.InstancedMesh(geometry, material, len(grid.roots))
            for i, node in enumerate(grid.roots):
                matrix = np.eye(4, dtype="f4")
                matrix[:3, 3] = node.translate
                instanced.set_matrix_at(i, matrix)
            scene.add(instanced)
        else:
            for node in grid.roots:
                material = gfx.MeshPhongMaterial(
                    color=node.material.diffuse, specular=m.specular, shininess=m.shininess
                )
                material.side = "front"
                item = gfx.Mesh(geometry, material)
                item.local.position = node.translate
                scene.add(item)
        scene.add(gfx.AmbientLight(intensity=grid.ambient[0]))
        light = gfx.PointLight(intensity=1.0, decay=0)
        light.local.position = grid.lights[0].position
        scene.add(light)
        cam = grid.camera
        camera = gfx.PerspectiveCamera(cam.fov_y, w / h)
        camera.local.position = cam.eye
        camera.look_at(cam.target)
        return canvas, renderer, scene, camera

    def frame(self) -> np.ndarray:
        self.canvas.request_draw(lambda: self.renderer.render(self.scene, self.camera))
        return np.asarray(self.canvas.draw())


if __name__ == "__main__":
    main(PygfxNodes)
