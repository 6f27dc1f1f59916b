"""The raw wgpu-py floor of ``shade bench speed --peers``: the workload of workload.py drawn by the shortest
loop wgpu-py allows — one pipeline per model with the WGSL equivalent of the moderngl peer's GLSL, one
uniform buffer written once, and per frame one command encoder holding the render pass and the copy into
a reused MAP_READ buffer, one submit, ``map_sync`` (``READ_NOSYNC``, as shade maps), one copy out of the
mapped memory, ``unmap``. Same targets as shade (rgba32float for ``readback: float``, rgba8unorm-srgb for
``display``, depth32float, reversed Z), back faces culled on closed meshes. What shade cannot go below on
this stack; not imported by shade itself.

    python -m renderer.measure.peers.wgpu_floor
"""

import numpy as np

from renderer.measure import workload
from renderer.measure.serve import main

WGSL = """
struct U { clip_from_world: mat4x4f, eye: vec4f, light: vec4f, ambient: vec4f, kd: vec4f, ks: vec4f }
@group(0) @binding(0) var<uniform> u: U;

fn lighting(p: vec3f, n_in: vec3f) -> vec3f {
    let n = normalize(n_in);
    let v = normalize(u.eye.xyz - p);
    let l = normalize(u.light.xyz - p);
    let nl = dot(n, l);
    var c = u.ambient.rgb + u.kd.rgb * max(nl, 0.0);
    if nl > 0.0 {
        let h = normalize(l + v);
        c += u.ks.rgb * pow(max(dot(n, h), 0.0), u.ks.w);
    }
    return c;
}

struct Flat { @builtin(position) clip: vec4f, @location(0) @interpolate(flat) colour: vec3f }
@vertex fn vs_flat(@location(0) p: vec3f, @location(1) c: vec3f, @location(2) n: vec3f) -> Flat {
    return Flat(u.clip_from_world * vec4f(p, 1.0), lighting(c, n));
}
@fragment fn fs_flat(i: Flat) -> @location(0) vec4f { return vec4f(i.colour, 1.0); }

struct Gouraud { @builtin(position) clip: vec4f, @location(0) colour: vec3f }
@vertex fn vs_gouraud(@location(0) p: vec3f, @location(1) n: vec3f) -> Gouraud {
    return Gouraud(u.clip_from_world * vec4f(p, 1.0), lighting(p, n));
}
@fragment fn fs_gouraud(i: Gouraud) -> @location(0) vec4f { return vec4f(i.colour, 1.0); }

struct Phong { @builtin(position) clip: vec4f, @location(0) p: vec3f, @location(1) n: vec3f }
@vertex fn vs_phong(@location(0) p: vec3f, @location(1) n: vec3f) -> Phong {
    return Phong(u.clip_from_world * vec4f(p, 1.0), p, n);
}
@fragment fn fs_phong(i: Phong) -> @location(0) vec4f { return vec4f(lighting(i.p, i.n), 1.0); }
"""
FORMATS = {"float": ("rgba32float", 16, np.float32), "display": ("rgba8unorm-srgb", 4, np.uint8)}


class WgpuFloor:
    def __init__(self):
        import wgpu

        from renderer.gpu.device import get_device
        from renderer.gpu.readback import map_for_read

        self.wgpu, self.map_for_read = wgpu, map_for_read
        self.device = get_device()
        self.module = self.device.create_shader_module(label="floor.wgsl", code=WGSL)
        self.uniforms = self.device.create_buffer(
            label="floor uniforms",
            size=64 + 5 * 16,
            usage=wgpu.BufferUsage.UNIFORM | wgpu.BufferUsage.COPY_DST,
        )
        self.pipelines: dict = {}
        self.objects: list = []

    def info(self) -> str:
        return f"wgpu-py {self.wgpu.__version__} raw loop"

    def _pipeline(self, model: str, fmt: str, cull: bool):
        key = (model, fmt, cull)
        if key not in self.pipelines:
            n = 3 if model == "flat" else 2
            layout = {
                "array_stride": 12 * n,
                "attributes": [
                    {"shader_location": i, "offset": 12 * i, "format": "float32x3"} for i in range(n)
                ],
            }
            self.pipelines[key] = self.device.create_render_pipeline(
                label=f"floor {model} {fmt}",
                layout="auto",
                vertex={"module": self.module, "entry_point": f"vs_{model}", "buffers": [layout]},
                primitive={"topology": "triangle-list", "cull_mode": "back" if cull else "none"},
                depth_stencil={"format": "depth32float", "depth_write_enabled": True,
                               "depth_compare": "greater"},
                fragment={"module": self.module, "entry_point": f"fs_{model}", "targets": [{"format": fmt}]},
            )  # fmt: skip
        return self.pipelines[key]

    def setup(self, spec: dict, camera=None) -> None:
        from renderer.gpu.readback import padded_row

        wgpu, device = self.wgpu, self.device
        for obj in self.objects:
            obj.destroy()
        w, h = self.size = tuple(spec["size"])
        fmt, self.texel, self.dtype = FORMATS[spec["readback"]]
        b = workload.buffers(spec)
        self.count = b.indices.size
        self.pipeline = self._pipeline(spec["model"], fmt, b.closed)
        self.bind_group = device.create_bind_group(
            label="floor group",
            layout=self.pipeline.get_bind_group_layout(0),
            entries=[{"binding": 0, "resource": {"buffer": self.uniforms}}],
        )
        usage = wgpu.BufferUsage
        self.vbo = device.create_buffer_with_data(label="floor vertices", data=b.vertices, usage=usage.VERTEX)
        self.ibo = device.create_buffer_with_data(label="floor indices", data=b.indices, usage=usage.INDEX)
        tex = wgpu.TextureUsage
        self.color = device.create_texture(
            label="floor colour", size=(w, h, 1), format=fmt, usage=tex.RENDER_ATTACHMENT | tex.COPY_SRC
        )
        self.depth = device.create_texture(
            label="floor depth", size=(w, h, 1), format="depth32float", usage=tex.RENDER_ATTACHMENT
        )
        self.color_view, self.depth_view = self.color.create_view(), self.depth.create_view()
        self.row = padded_row(w, self.texel)
        self.readback = device.create_buffer(
            label="floor readback", size=self.row * h, usage=usage.MAP_READ | usage.COPY_DST
        )
        self.objects = [self.vbo, self.ibo, self.color, self.depth, self.readback]
        self.set_camera(camera or workload.camera())

    def set_camera(self, camera) -> None:
        w, h = self.size
        m = workload.MATERIAL
        block = np.zeros(16 + 5 * 4, dtype=np.float32)
        block[:16] = camera.clip_from_world(w / h, reversed_z=True).T.ravel()
        block[16:20] = (*camera.eye, 1.0)
        block[20:24] = (*workload.LIGHT_POSITION, 1.0)
        block[24:28] = (*(a * k for a, k in zip(workload.AMBIENT, m.ambient, strict=True)), 0.0)
        block[28:32] = (*m.diffuse, 0.0)
        block[32:36] = (*m.specular, m.shininess)
        self.device.queue.write_buffer(self.uniforms, 0, block)

    def frame(self) -> np.ndarray:
        wgpu = self.wgpu
        w, h = self.size
        encoder = self.device.create_command_encoder(label="floor frame")
        rp = encoder.begin_render_pass(
            label="floor pass",
            color_attachments=[{"view": self.color_view, "clear_value": (*workload.BACKGROUND, 0.0),
                                "load_op": "clear", "store_op": "store"}],
            depth_stencil_attachment={"view": self.depth_view, "depth_clear_value": 0.0,
                                      "depth_load_op": "clear", "depth_store_op": "store"},
        )  # fmt: skip
        rp.set_pipeline(self.pipeline)
        rp.set_bind_group(0, self.bind_group)
        rp.set_vertex_buffer(0, self.vbo)
        rp.set_index_buffer(self.ibo, wgpu.IndexFormat.uint32)
        rp.draw_indexed(self.count)
        rp.end()
        encoder.copy_texture_to_buffer(
            {"texture": self.color},
            {"buffer": self.readback, "bytes_per_row": self.row, "rows_per_image": h},
            (w, h, 1),
        )
        self.device.queue.submit([encoder.finish()])
        # As shade maps its readback (renderer/gpu/readback.py): "READ_NOSYNC", without the empty submit
        # plain READ adds, which shade does not pay either.
        self.map_for_read(self.readback)
        try:
            data = np.frombuffer(self.readback.read_mapped(copy=False), np.uint8).reshape(h, self.row)
            return data[:, : w * self.texel].copy().view(self.dtype).reshape(h, w, 4)
        finally:
            self.readback.unmap()

    def turntable(self, spec: dict, frames: int, out: str) -> None:
        raise NotImplementedError("the floor has no turntable")


if __name__ == "__main__":
    main(WgpuFloor)
