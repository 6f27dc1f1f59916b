"""The moderngl peer for ``shade bench speed --peers``: the same icosphere scene (smooth normals, one
point light, per-fragment Blinn-Phong written by hand in GLSL), rendered offscreen on llvmpipe through EGL
into an RGBA32F framebuffer and read back to NumPy. Run as a script so its memory and start-up are its
own; prints one JSON object. Not imported by shade itself.

    python -m renderer.measure.peers.moderngl_peer warm '[[3, 512, 512], ...]' REPEATS
    python -m renderer.measure.peers.moderngl_peer cold OUT.png
"""

import json
import sys
import time

import numpy as np

from renderer.measure.timing import time_frames

VERTEX = """
#version 330
uniform mat4 clip_from_world;
in vec3 position;
in vec3 normal;
out vec3 p;
out vec3 n;
void main() { p = position; n = normal; gl_Position = clip_from_world * vec4(position, 1.0); }
"""
FRAGMENT = """
#version 330
uniform vec3 eye;
uniform vec3 light;
in vec3 p;
in vec3 n;
out vec4 colour;
void main() {
    vec3 N = normalize(n), V = normalize(eye - p), L = normalize(light - p), H = normalize(L + V);
    float nl = dot(N, L);
    float spec = nl > 0.0 ? pow(max(dot(N, H), 0.0), 32.0) : 0.0;
    vec3 c = vec3(0.1) + vec3(0.7, 0.3, 0.2) * max(nl, 0.0) + vec3(0.5) * spec;
    colour = vec4(c, 1.0);
}
"""


def _scene(subdivisions):
    from renderer.scene.camera import Camera
    from renderer.scene.meshes import icosphere

    p, f, n = icosphere(subdivisions)
    return p.astype("f4"), n.astype("f4"), f.astype("u4"), Camera(eye=(0.0, 0.0, 3.2))


def main(argv):
    t0 = time.perf_counter()
    import moderngl

    ctx = moderngl.create_standalone_context(backend="egl")
    prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
    if argv[0] == "cold":
        configs, repeats = [[3, 512, 512]], 0
    else:
        configs, repeats = json.loads(argv[1]), int(argv[2])
    out = {"renderer": ctx.info["GL_RENDERER"], "results": []}
    for subdivisions, w, h in configs:
        p, n, f, cam = _scene(subdivisions)
        vbo = ctx.buffer(np.concatenate([p, n], axis=1).tobytes())
        ibo = ctx.buffer(f.tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "position", "normal")], ibo)
        fbo = ctx.framebuffer([ctx.renderbuffer((w, h), 4, dtype="f4")], ctx.depth_renderbuffer((w, h)))
        prog["clip_from_world"].write(cam.clip_from_world(w / h, reversed_z=False).T.astype("f4").tobytes())
        prog["eye"].value, prog["light"].value = tuple(cam.eye), (3.0, 3.0, 3.0)
        ctx.enable(moderngl.DEPTH_TEST)

        def frame(fbo=fbo, vao=vao, w=w, h=h):
            fbo.use()
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
            vao.render()
            return np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(h, w, 4)

        if argv[0] == "cold":
            from PIL import Image

            img = frame()[::-1]
            rgb = np.clip(img[..., :3], 0, 1) ** (1 / 2.2)
            Image.fromarray((rgb * 255).astype("u1")).save(argv[1])
            out["cold_s"] = time.perf_counter() - t0
            break
        out["results"].append({"subdivisions": subdivisions, "size": [w, h], **time_frames(frame, repeats)})
        for obj in (vao, vbo, ibo, fbo):
            obj.release()
    print(json.dumps(out))
    from renderer.measure.bench_speed import peak_rss_mib

    print("peak", peak_rss_mib())


if __name__ == "__main__":
    main(sys.argv[1:])
