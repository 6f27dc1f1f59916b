"""A lean moderngl script: the cold-start peer of ``shade render`` (``shade bench speed --cold-only``).

What a user who wants one PNG as fast as possible would write: a NumPy icosphere (20·4^s triangles,
smooth normals), one point light with per-fragment Blinn-Phong (shade's equation and default material,
ambient 0.1, light at (3, 3, 3), camera at (0, 0, 3.2), 40° field of view), back-face culling, depth
test, sRGB encoding in the fragment shader, an RGBA8 framebuffer read back and written by Pillow at its
default PNG settings. It imports nothing from shade (so it pays for no more than NumPy, moderngl and
Pillow) and runs headless on EGL (llvmpipe on a machine without a GPU).

    python -m renderer.measure.peers.moderngl_lean OUT.png [SUBDIVISIONS [WIDTH HEIGHT]]

Prints nothing; the caller times the process from start to exit.
"""

import sys

import numpy as np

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
vec3 srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    return mix(12.92 * c, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
}
void main() {
    vec3 N = normalize(n), V = normalize(eye - p), L = normalize(light - p), H = normalize(L + V);
    float nl = dot(N, L);
    float spec = nl > 0.0 ? pow(max(dot(N, H), 0.0), 32.0) : 0.0;
    vec3 c = vec3(0.1) + vec3(0.7, 0.3, 0.2) * max(nl, 0.0) + vec3(0.5) * spec;
    colour = vec4(srgb(c), 1.0);
}
"""


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit-sphere positions (float32, also the normals) and counter-clockwise faces (uint32)."""
    t = (1.0 + 5.0**0.5) / 2.0
    p = np.array(
        [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
         [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]],
    )  # fmt: skip
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
    )  # fmt: skip
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    for _ in range(subdivisions):
        edges = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        unique, inverse = np.unique(edges, axis=0, return_inverse=True)
        mid = p[unique].sum(axis=1)
        p = np.concatenate([p, mid / np.linalg.norm(mid, axis=1, keepdims=True)])
        m = inverse.reshape(3, -1).T + len(p) - len(unique)  # midpoints of edges 01, 12, 20
        a, b, c = f.T
        f = np.concatenate(
            [np.stack(x, axis=1) for x in ((a, m[:, 0], m[:, 2]), (m[:, 0], b, m[:, 1]),
                                            (m[:, 2], m[:, 1], c), (m[:, 0], m[:, 1], m[:, 2]))]
        )  # fmt: skip
    return p.astype("f4"), f.astype("u4")


def clip_from_world(eye, aspect: float, fov_y: float = 40.0, near: float = 0.1, far: float = 100.0):
    """OpenGL perspective times a look-at of the origin from ``eye`` (up +Y)."""
    eye = np.asarray(eye, dtype=float)
    z = eye / np.linalg.norm(eye)
    x = np.cross([0.0, 1.0, 0.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    view = np.eye(4)
    view[:3, :3] = np.stack([x, y, z])
    view[:3, 3] = -view[:3, :3] @ eye
    f = 1.0 / np.tan(np.radians(fov_y) / 2.0)
    proj = np.zeros((4, 4))
    proj[0, 0], proj[1, 1] = f / aspect, f
    proj[2, 2], proj[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    proj[3, 2] = -1.0
    return proj @ view


def main(argv: list[str]) -> None:
    out = argv[0]
    subdivisions = int(argv[1]) if len(argv) > 1 else 5
    w, h = (int(argv[2]), int(argv[3])) if len(argv) > 3 else (512, 512)
    import moderngl
    from PIL import Image

    ctx = moderngl.create_standalone_context(backend="egl")
    prog = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
    p, f = icosphere(subdivisions)
    vbo = ctx.buffer(np.concatenate([p, p], axis=1).tobytes())
    ibo = ctx.buffer(f.tobytes())
    vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "position", "normal")], ibo)
    fbo = ctx.framebuffer([ctx.renderbuffer((w, h), 4)], ctx.depth_renderbuffer((w, h)))
    eye = (0.0, 0.0, 3.2)
    prog["clip_from_world"].write(clip_from_world(eye, w / h).T.astype("f4").tobytes())
    prog["eye"].value, prog["light"].value = eye, (3.0, 3.0, 3.0)
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    fbo.use()
    fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
    vao.render()
    rgba = np.frombuffer(fbo.read(components=4), dtype=np.uint8).reshape(h, w, 4)[::-1]
    Image.fromarray(np.ascontiguousarray(rgba[..., :3]), "RGB").save(out)


if __name__ == "__main__":
    main(sys.argv[1:])
