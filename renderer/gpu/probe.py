"""Run the real WGSL ``lighting()`` in a compute shader over arrays of inputs (for hostile-input tests).

Positions and normals arrive through a storage buffer, never as literals, because naga folds constant
expressions at compile time differently from the GPU at run time (literal pow(0, 0) folds to 1, run time
gives 0 on lavapipe). Note: compute shaders keep denormals, fragment shaders flush them.
"""

import numpy as np
import wgpu

from renderer.scene.materials import Material
from renderer.shading import uniforms
from renderer.wgsl import load_wgsl

_PROBE = """
struct ProbeInput { p: vec4f, n: vec4f, }
@group(2) @binding(0) var<storage, read> probe_in: array<ProbeInput>;
@group(2) @binding(1) var<storage, read_write> probe_out: array<vec4f>;

@compute @workgroup_size(64)
fn probe_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= arrayLength(&probe_in) {
        return;
    }
    probe_out[id.x] = vec4f(lighting(probe_in[id.x].p.xyz, probe_in[id.x].n.xyz), 0.0);
}
"""

_pipelines: dict = {}


def _pipeline(device):
    if id(device) not in _pipelines:
        module = device.create_shader_module(label="lighting probe", code=load_wgsl("lighting") + _PROBE)
        _pipelines[id(device)] = device.create_compute_pipeline(
            label="lighting probe", layout="auto", compute={"module": module, "entry_point": "probe_main"}
        )
    return _pipelines[id(device)]


def evaluate_lighting(
    device, p: np.ndarray, n: np.ndarray, material: Material, lights: list, ambient, eye=(0.0, 0.0, 0.0)
) -> np.ndarray:
    """``lighting(p, n)`` on the GPU for (k, 3) float32 inputs (eye-relative if eye is the origin)."""
    k = len(p)
    data = np.zeros((k, 8), dtype=np.float32)
    data[:, 0:3], data[:, 4:7] = p, n
    cam = uniforms.CAMERA.zeros()
    cam["eye"] = (*eye, 1.0)
    lit = uniforms.pack_lights(lights, ambient, np.zeros(3))
    mat = uniforms.pack_material(material)

    pipeline = _pipeline(device)
    u, s = wgpu.BufferUsage.UNIFORM, wgpu.BufferUsage.STORAGE

    def buffer(label, array, usage):
        return device.create_buffer_with_data(label=f"probe {label}", data=array.tobytes(), usage=usage)

    out = device.create_buffer(label="probe out", size=k * 16, usage=s | wgpu.BufferUsage.COPY_SRC)
    groups = [
        [(0, buffer("u_camera", cam, u)), (1, buffer("u_lights", lit, u))],
        [(1, buffer("u_material", mat, u))],
        [(0, buffer("in", data, s)), (1, out)],
    ]
    enc = device.create_command_encoder(label="lighting probe")
    cp = enc.begin_compute_pass(label="lighting probe")
    cp.set_pipeline(pipeline)
    for g, entries in enumerate(groups):
        group = device.create_bind_group(
            label=f"probe group {g}",
            layout=pipeline.get_bind_group_layout(g),
            entries=[{"binding": b, "resource": {"buffer": buf}} for b, buf in entries],
        )
        cp.set_bind_group(g, group)
    cp.dispatch_workgroups((k + 63) // 64)
    cp.end()
    device.queue.submit([enc.finish()])
    return np.frombuffer(device.queue.read_buffer(out), dtype=np.float32).reshape(k, 4)[:, :3].copy()
