"""The moderngl peer of ``shade bench speed --peers``: the workload of workload.py (the same mesh buffers,
camera, one point light and material) drawn on llvmpipe through EGL with hand-written GLSL for each model —
flat (the lit colour of the face's provoking vertex, ``flat`` varying), Gouraud (per vertex) and Phong (per
fragment, Blinn-Phong with the same gate) — back faces culled on closed meshes as shade does, and read back
as RGBA float32 (``readback: float``) or as sRGB-encoded RGBA 8-bit from an SRGB8_ALPHA8 target with
GL_FRAMEBUFFER_SRGB on (``readback: display``). Run as its own process (serve.py); not imported by shade.

    python -m renderer.measure.peers.moderngl_peer
"""

import numpy as np

from renderer.measure import workload
from renderer.measure.serve import main

LIGHTING = """
uniform vec3 eye;
uniform vec3 light_position;
uniform vec3 ambient;  // Ia * ka
uniform vec3 kd;
uniform vec3 ks;
uniform float shininess;
vec3 lighting(vec3 p, vec3 n_in) {
    vec3 n = normalize(n_in), v = normalize(eye - p), l = normalize(light_position - p);
    float nl = dot(n, l);
    vec3 c = ambient + kd * max(nl, 0.0);
    if (nl > 0.0) {
        vec3 h = normalize(l + v);
        c += ks * pow(max(dot(n, h), 0.0), shininess);
    }
    return c;
}
"""
HEAD = "#version 330\nuniform mat4 clip_from_world;\n"
SHADERS = {
    "flat": (
        HEAD
        + LIGHTING
        + "in vec3 position; in vec3 face_centroid; in vec3 face_normal; flat out vec3 colour;\n"
        "void main() { colour = lighting(face_centroid, face_normal);"
        " gl_Position = clip_from_world * vec4(position, 1.0); }",
        "#version 330\nflat in vec3 colour; out vec4 out_colour;\n"
        "void main() { out_colour = vec4(colour, 1.0); }",
        "3f 3f 3f",
        ("position", "face_centroid", "face_normal"),
    ),
    "gouraud": (
        HEAD + LIGHTING + "in vec3 position; in vec3 normal; out vec3 colour;\n"
        "void main() { colour = lighting(position, normal);"
        " gl_Position = clip_from_world * vec4(position, 1.0); }",
        "#version 330\nin vec3 colour; out vec4 out_colour;\nvoid main() { out_colour = vec4(colour, 1.0); }",
        "3f 3f",
        ("position", "normal"),
    ),
    "phong": (
        HEAD + "in vec3 position; in vec3 normal; out vec3 p; out vec3 n;\n"
        "void main() { p = position; n = normal; gl_Position = clip_from_world * vec4(position, 1.0); }",
        "#version 330\n" + LIGHTING + "in vec3 p; in vec3 n; out vec4 out_colour;\n"
        "void main() { out_colour = vec4(lighting(p, n), 1.0); }",
        "3f 3f",
        ("position", "normal"),
    ),
}
GL_SRGB8_ALPHA8 = 0x8C43
GL_FRAMEBUFFER_SRGB = 0x8DB9


class ModernglSide:
    def __init__(self):
        import moderngl

        self.mgl = moderngl
        self.ctx = moderngl.create_standalone_context(backend="egl")
        self.ctx.provoking_vertex = moderngl.FIRST_VERTEX_CONVENTION  # shade's (WebGPU's) convention
        self.programs: dict = {}
        self.objects: list = []
        self.spec = None

    def info(self) -> str:
        return f"moderngl {self.mgl.__version__}, {self.ctx.info['GL_RENDERER']}"

    def _program(self, model: str):
        if model not in self.programs:
            vs, fs, _, _ = SHADERS[model]
            prog = self.ctx.program(vertex_shader=vs, fragment_shader=fs)
            m = workload.MATERIAL
            for name, value in {
                "light_position": workload.LIGHT_POSITION,
                "eye": workload.EYE,
                "ambient": tuple(a * k for a, k in zip(workload.AMBIENT, m.ambient, strict=True)),
                "kd": m.diffuse,
                "ks": m.specular,
                "shininess": m.shininess,
            }.items():
                if name in prog:
                    prog[name].value = value
            self.programs[model] = prog
        return self.programs[model]

    def _release(self) -> None:
        for obj in self.objects:
            obj.release()
        self.objects = []

    def setup(self, spec: dict, camera=None) -> None:
        self._release()
        self.spec = spec
        ctx, mgl = self.ctx, self.mgl
        w, h = self.size = tuple(spec["size"])
        b = workload.buffers(spec)
        prog = self.prog = self._program(spec["model"])
        _, _, fmt, names = SHADERS[spec["model"]]
        vbo, ibo = ctx.buffer(b.vertices.tobytes()), ctx.buffer(b.indices.tobytes())
        self.vao = ctx.vertex_array(prog, [(vbo, fmt, *names)], ibo)
        self.display = spec["readback"] == "display"
        if self.display:
            color = ctx.texture((w, h), 4, dtype="f1", internal_format=GL_SRGB8_ALPHA8)
        else:
            color = ctx.renderbuffer((w, h), 4, dtype="f4")
        depth = ctx.depth_renderbuffer((w, h))
        self.fbo = ctx.framebuffer([color], depth)
        self.objects = [self.vao, vbo, ibo, self.fbo, color, depth]
        self.set_camera(camera or workload.camera())
        ctx.enable(mgl.DEPTH_TEST)
        if b.closed:
            ctx.enable(mgl.CULL_FACE)
            ctx.front_face, ctx.cull_face = "ccw", "back"
        else:
            ctx.disable(mgl.CULL_FACE)
        if self.display:
            ctx.enable_direct(GL_FRAMEBUFFER_SRGB)  # linear → sRGB on write, as an -srgb target in WebGPU
        else:
            ctx.disable_direct(GL_FRAMEBUFFER_SRGB)

    def set_camera(self, camera) -> None:
        w, h = self.size
        m = camera.clip_from_world(w / h, reversed_z=False)
        self.prog["clip_from_world"].write(m.T.astype("f4").tobytes())
        if "eye" in self.prog:
            self.prog["eye"].value = tuple(camera.eye)

    def frame(self) -> np.ndarray:
        """Draw and read back; rows come bottom first from GL, so the flip is a view (no copy)."""
        w, h = self.size
        self.fbo.use()
        self.fbo.clear(*workload.BACKGROUND, 0.0, depth=1.0)
        self.vao.render()
        if self.display:
            return np.frombuffer(self.fbo.read(components=4, dtype="f1"), np.uint8).reshape(h, w, 4)[::-1]
        return np.frombuffer(self.fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)[::-1]

    def views(self, spec: dict, frames: int) -> None:
        """The render + 8-bit read loop over the turntable's cameras, no files (``shade bench views``)."""
        from renderer.scene.orbit import orbit

        if spec != self.spec:  # set up once, as shade's side keeps its scene
            self.setup(spec)
        start = workload.camera()
        for i in range(frames):
            self.set_camera(orbit(start, 360.0 * i / frames, 0.0))
            self.frame()

    def turntable(self, spec: dict, frames: int, out: str, workers: int = 1) -> None:
        """The loop ``shade turntable`` runs, in moderngl: orbit, draw, read 8-bit sRGB, write the PNG with
        the same writer as shade (the same bytes: encode_png; each file and its folder fsynced, renamed
        into place), on ``workers`` threads: one, the lean loop of issue 27's goal, by default."""
        from pathlib import Path

        from renderer.io.image_io import PngWriter
        from renderer.scene.orbit import orbit

        self.setup(spec)
        start = workload.camera()
        with PngWriter(workers=workers) as writer:
            for i in range(frames):
                self.set_camera(orbit(start, 360.0 * i / frames, 0.0))
                writer.write(Path(out) / f"frame_{i:04d}.png", self.frame()[..., :3])


if __name__ == "__main__":
    main(ModernglSide)
