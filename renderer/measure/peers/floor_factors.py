"""Where the raw wgpu-py floor's fragment-bound frame goes, one factor at a time, beside moderngl.

Both draw the Phong workload of ``renderer/measure/workload.py`` on the same llvmpipe rasterizer (lavapipe
for Vulkan, llvmpipe's GL driver for moderngl). Each variant changes one thing of the floor's frame: the
target format (the sRGB encode on write), the depth format and compare (GL's default 24-bit, less, cleared
to 1), whether the frame is read back, and what the fragment shader computes (a constant colour: the
rasterizer and the interpolation alone). moderngl is timed with and without its read-back. All variants
are alternated round by round in one process, so a loaded machine slows each alike; the figures are
medians of per-round ratios to the floor as ``shade bench speed --peers`` draws it.

    python -m renderer.measure.peers.floor_factors [--size WxH] [--rounds N] [--frames N]
"""

import argparse
import time

import numpy as np

from renderer.measure import workload
from renderer.measure.peers.wgpu_floor import WGSL, WgpuFloor

# A fragment stage that computes nothing but keeps both varyings alive (one compare each), on both sides.
CONSTANT_FS = """
@fragment fn fs_constant(i: Phong) -> @location(0) vec4f {
    if i.p.x > 1e30 || i.n.x > 1e30 { return vec4f(1.0); }
    return vec4f(0.5, 0.25, 0.125, 1.0);
}
"""


class FloorVariant(WgpuFloor):
    """The floor's Phong frame with one factor changed."""

    def __init__(
        self, fmt="rgba8unorm-srgb", depth="depth32float", readback=True, fragment="fs_phong", reversed_z=True
    ):
        super().__init__()
        self.module = self.device.create_shader_module(label="floor factors.wgsl", code=WGSL + CONSTANT_FS)
        self.fmt, self.depth_format, self.read, self.fragment = fmt, depth, readback, fragment
        self.reversed_z = reversed_z and depth == "depth32float"

    def _pipeline(self, model: str, fmt: str, cull: bool):
        reversed_z = self.reversed_z
        layout = {
            "array_stride": 24,
            "attributes": [{"shader_location": i, "offset": 12 * i, "format": "float32x3"} for i in range(2)],
        }
        return self.device.create_render_pipeline(
            label=f"floor factors {self.fmt} {self.depth_format} {self.fragment}",
            layout="auto",
            vertex={"module": self.module, "entry_point": "vs_phong", "buffers": [layout]},
            primitive={"topology": "triangle-list", "cull_mode": "back" if cull else "none"},
            depth_stencil={
                "format": self.depth_format,
                "depth_write_enabled": True,
                "depth_compare": "greater" if reversed_z else "less",
            },
            fragment={"module": self.module, "entry_point": self.fragment, "targets": [{"format": self.fmt}]},
        )

    def setup(self, spec: dict, camera=None) -> None:
        super().setup(spec, camera)
        if self.fmt != "rgba8unorm-srgb" or self.depth_format != "depth32float" or not self.reversed_z:
            tex = self.wgpu.TextureUsage
            w, h = self.size
            self.color = self.device.create_texture(
                label="factors colour",
                size=(w, h, 1),
                format=self.fmt,
                usage=tex.RENDER_ATTACHMENT | tex.COPY_SRC,
            )
            self.depth = self.device.create_texture(
                label="factors depth", size=(w, h, 1), format=self.depth_format, usage=tex.RENDER_ATTACHMENT
            )
            self.color_view, self.depth_view = self.color.create_view(), self.depth.create_view()
            self.objects += [self.color, self.depth]
        if not self.reversed_z:  # the conventional mapping GL uses: near 0, far 1
            w, h = self.size
            camera = camera or workload.camera()
            block = np.zeros(16, dtype=np.float32)
            block[:16] = camera.clip_from_world(w / h, reversed_z=False).T.ravel()
            self.device.queue.write_buffer(self.uniforms, 0, block)

    def frame(self):
        """The floor's frame with this variant's depth clear; without read-back, one texel copied and
        mapped (the wait for the frame, not the copy of it)."""
        w, h = self.size
        encoder = self.device.create_command_encoder(label="factors frame")
        rp = encoder.begin_render_pass(
            label="factors pass",
            color_attachments=[
                {
                    "view": self.color_view,
                    "clear_value": (0, 0, 0, 0),
                    "load_op": "clear",
                    "store_op": "store",
                }
            ],
            depth_stencil_attachment={
                "view": self.depth_view,
                "depth_clear_value": 0.0 if self.reversed_z else 1.0,
                "depth_load_op": "clear",
                "depth_store_op": "store",
            },
        )
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(0, self.bind_group)
        rp.set_vertex_buffer(0, self.vbo)
        rp.set_index_buffer(self.ibo, self.wgpu.IndexFormat.uint32)
        rp.draw_indexed(self.count)
        rp.end()
        extent = (w, h, 1) if self.read else (1, 1, 1)
        encoder.copy_texture_to_buffer(
            {"texture": self.color},
            {"buffer": self.readback, "bytes_per_row": self.row, "rows_per_image": extent[1]},
            extent,
        )
        self.device.queue.submit([encoder.finish()])
        self.readback.map_sync(self.wgpu.MapMode.READ)
        try:
            if not self.read:
                return None
            data = np.frombuffer(self.readback.read_mapped(copy=False), np.uint8).reshape(h, self.row)
            return data[:, : w * self.texel].copy().view(self.dtype).reshape(h, w, 4)
        finally:
            self.readback.unmap()


CONSTANT_GLSL = """
#version 330
in vec3 p; in vec3 n; out vec4 colour;
void main() {
    colour = (p.x > 1e30 || n.x > 1e30) ? vec4(1.0) : vec4(0.5, 0.25, 0.125, 1.0);
}
"""


def _moderngl(readback: bool, constant: bool = False):
    from renderer.measure.peers.moderngl_peer import SHADERS, ModernglSide

    side = ModernglSide()
    if constant:  # the same vertex stage, a fragment stage that computes nothing
        vs = SHADERS["phong"][0]
        side.programs["phong"] = side.ctx.program(vertex_shader=vs, fragment_shader=CONSTANT_GLSL)
    if not readback:

        def frame():
            side.fbo.use()
            side.fbo.clear(*workload.BACKGROUND, 0.0, depth=1.0)
            side.vao.render()
            side.fbo.read(viewport=(0, 0, 1, 1), components=4, dtype="f1")  # waits for the frame
            return None

        side.frame = frame
    return side


SIDES = {
    "floor (rgba8unorm-srgb, depth32float >, read back)": lambda: FloorVariant(),
    "floor, rgba8unorm (no sRGB encode)": lambda: FloorVariant(fmt="rgba8unorm"),
    "floor, depth24plus <, cleared to 1 (GL's default)": lambda: FloorVariant(depth="depth24plus"),
    "floor, depth32float <, cleared to 1 (standard Z)": lambda: FloorVariant(reversed_z=False),
    "floor, no read-back": lambda: FloorVariant(readback=False),
    "floor, constant fragment colour": lambda: FloorVariant(fragment="fs_constant"),
    "floor, depth24plus + no read-back": lambda: FloorVariant(depth="depth24plus", readback=False),
    "moderngl (SRGB8_ALPHA8, depth 24 <, read back)": lambda: _moderngl(True),
    "moderngl, no read-back": lambda: _moderngl(False),
    "moderngl, constant fragment colour": lambda: _moderngl(True, constant=True),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--subdivisions", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--frames", type=int, default=3)
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    spec = {"mesh": "icosphere", "subdivisions": args.subdivisions, "model": "phong", "size": [w, h]}
    spec["readback"] = "display"
    sides = {name: make() for name, make in SIDES.items()}
    for side in sides.values():
        side.setup(spec)
        for _ in range(3):
            side.frame()
    times: dict[str, list[float]] = {name: [] for name in sides}
    rng = np.random.default_rng(0)
    for _ in range(args.rounds):
        for i in rng.permutation(len(sides)):
            name = list(sides)[i]
            t = time.perf_counter()
            for _ in range(args.frames):
                sides[name].frame()
            times[name].append(1e3 * (time.perf_counter() - t) / args.frames)
    base = np.array(times[next(iter(sides))])
    triangles = 20 * 4**args.subdivisions
    print(f"Phong, {w}x{h}, {triangles:,} triangles, {args.rounds} rounds x {args.frames} frames")
    print(f"{'side':56} {'median ms':>10} {'÷ floor':>8}")
    for name, t in times.items():
        ratio = np.median(np.array(t) / base)
        print(f"{name:56} {np.median(t):10.2f} {ratio:8.3f}")


if __name__ == "__main__":
    main()
