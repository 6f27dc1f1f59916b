"""The moderngl side of ``shade bench nodes``: the same grid of 80-triangle icospheres (nodes_bench's
``grid_scene``: the same mesh, camera, point light, ambient and material), drawn on llvmpipe through EGL
with the Phong GLSL of ``shade bench speed``'s moderngl peer (Blinn-Phong per fragment with the same
gate), back faces culled (the mesh is closed, as shade culls), depth-tested, into an SRGB8_ALPHA8 target
read back as 8-bit RGBA each frame (shade's display readback). Two ways, the spec's ``mode``:

- ``loop``: per object, a frustum test of its bounding sphere in Python (the planes and the test of
  shade's ``frustum_planes``/``_visible``), then one uniform write (its translation and colour) and one
  draw: the plain per-object loop a Python renderer writes;
- ``instanced``: the same test on every sphere at once (NumPy), the visible ones' translation and colour
  written to a per-instance vertex buffer, one instanced draw.

Each side culls on the CPU every frame (the frames are static, but neither keeps last frame's answer).
Run as its own process (serve.py), as the peers of ``shade bench speed`` are:

    python -m renderer.measure.peers.moderngl_nodes
"""

import json

import numpy as np

from renderer.measure.peers.moderngl_peer import GL_FRAMEBUFFER_SRGB, GL_SRGB8_ALPHA8, LIGHTING
from renderer.measure.serve import main

# The node's translation and colour: uniforms written per object (loop), or per-instance attributes.
VERTEX = """#version 330
uniform mat4 clip_from_world;
in vec3 position; in vec3 normal; {0} vec3 offset; {0} vec3 colour;
out vec3 p; out vec3 n; flat out vec3 c;
void main() {{ p = position + offset; n = normal; c = colour; gl_Position = clip_from_world * vec4(p, 1.0); }}
"""
FRAGMENT = (
    "#version 330\n"
    + LIGHTING.replace("uniform vec3 kd;\n", "vec3 kd;\n")
    + "in vec3 p; in vec3 n; flat in vec3 c; out vec4 out_colour;\n"
    "void main() { kd = c; out_colour = vec4(lighting(p, n), 1.0); }"
)


def frustum_planes(clip_from_world: np.ndarray) -> np.ndarray:
    """(6, 4) inward unit planes (Gribb & Hartmann), as renderer/gpu/frame.py makes them."""
    r = clip_from_world
    planes = np.stack([r[3] + r[0], r[3] - r[0], r[3] + r[1], r[3] - r[1], r[3] + r[2], r[3] - r[2]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


class ModernglNodes:
    def __init__(self):
        import moderngl

        self.mgl = moderngl
        self.ctx = moderngl.create_standalone_context(backend="egl")
        self.programs = {
            mode: self.ctx.program(vertex_shader=VERTEX.format(kind), fragment_shader=FRAGMENT)
            for mode, kind in (("loop", "uniform"), ("instanced", "in"))
        }
        self.cases: dict[str, dict] = {}

    def info(self) -> str:
        return f"moderngl {self.mgl.__version__}, {self.ctx.info['GL_RENDERER']}"

    def setup(self, spec: dict) -> None:
        """Make the spec's case, or switch back to it (the bench alternates cases round by round, and
        each keeps its buffers, as each shade case keeps its renderer)."""
        key = json.dumps(spec, sort_keys=True)
        if key not in self.cases:
            self._make(spec)
            self.cases[key] = dict(vars(self))
            del self.cases[key]["cases"]
        vars(self).update(self.cases[key])
        # The two programs are shared by the cases: each case's camera and light set again.
        self.prog["clip_from_world"].write(self.clip_from_world)
        for name, value in self.uniforms.items():
            self.prog[name].value = value
        self.ctx.enable(self.mgl.DEPTH_TEST | self.mgl.CULL_FACE)
        self.ctx.front_face, self.ctx.cull_face = "ccw", "back"
        self.ctx.enable_direct(GL_FRAMEBUFFER_SRGB)

    def _make(self, spec: dict) -> None:
        from renderer.measure.nodes_bench import grid_scene
        from renderer.scene.lights import in_world

        scene = grid_scene(int(spec["nodes"]), int(spec.get("hidden", 0)))
        self.mode = spec["mode"]
        ctx, prog = self.ctx, self.programs[self.mode]
        self.prog = prog
        w, h = self.size = tuple(spec["size"])
        mesh = scene.roots[0].mesh
        centre, radius = mesh.bounding_sphere
        translations = np.array([n.translate for n in scene.roots], dtype=np.float64)
        self.translations = translations.astype(np.float32)
        self.centres, self.radius = translations + centre, float(radius)
        self.colors = np.array([n.material.diffuse for n in scene.roots], dtype=np.float32)
        # Python floats for the loop's test and the bytes of its two uniforms: what a loop keeps per object.
        self.rows = [
            (tuple(map(float, c)), t.tobytes(), k.tobytes())
            for c, t, k in zip(self.centres, self.translations, self.colors, strict=True)
        ]
        vertices = np.concatenate([mesh.positions, mesh.normals], axis=1).astype(np.float32)
        vbo, ibo = ctx.buffer(vertices.tobytes()), ctx.buffer(mesh.faces.astype(np.uint32).tobytes())
        self.instances = ctx.buffer(reserve=len(self.centres) * 24)
        if self.mode == "instanced":
            layout = [(vbo, "3f 3f", "position", "normal"), (self.instances, "3f 3f/i", "offset", "colour")]
        else:
            layout = [(vbo, "3f 3f", "position", "normal")]
        self.vao = ctx.vertex_array(prog, layout, ibo)
        color = ctx.texture((w, h), 4, dtype="f1", internal_format=GL_SRGB8_ALPHA8)
        depth = ctx.depth_renderbuffer((w, h))
        self.fbo = ctx.framebuffer([color], depth)
        self.objects = [self.vao, vbo, ibo, self.instances, self.fbo, color, depth]
        m = scene.camera.clip_from_world(w / h, reversed_z=False)
        self.clip_from_world = m.T.astype("f4").tobytes()
        self.planes = frustum_planes(m)
        self.plane_rows = [tuple(map(float, p)) for p in self.planes]
        (light,) = in_world(scene.lights, scene.camera)
        material = scene.roots[0].material
        self.uniforms = {
            "eye": tuple(scene.camera.eye),
            "light_position": tuple(light.position),
            "ambient": tuple(a * k for a, k in zip(scene.ambient, material.ambient, strict=True)),
            "ks": tuple(material.specular),
            "shininess": float(material.shininess),
        }

    def frame(self) -> np.ndarray:
        w, h = self.size
        self.fbo.use()
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        if self.mode == "instanced":
            c = self.centres
            visible = ((c @ self.planes[:, :3].T + self.planes[:, 3]) >= -self.radius).all(axis=1)
            data = np.concatenate([self.translations[visible], self.colors[visible]], axis=1)
            self.instances.write(data.tobytes())
            self.vao.render(instances=int(visible.sum()))
        else:
            self._loop()
        return np.frombuffer(self.fbo.read(components=4, dtype="f1"), np.uint8).reshape(h, w, 4)[::-1]

    def _loop(self) -> None:
        planes, r, vao = self.plane_rows, -self.radius, self.vao
        offset, color = self.prog["offset"], self.prog["colour"]
        for (x, y, z), o, k in self.rows:
            if all(a * x + b * y + c * z + d >= r for a, b, c, d in planes):
                offset.write(o)
                color.write(k)
                vao.render()


if __name__ == "__main__":
    main(ModernglNodes)
