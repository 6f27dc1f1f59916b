"""Uniform layouts follow WGSL's alignment rules, and the GPU reads the fields where we write them."""

import numpy as np
import pytest

from renderer.shading import uniforms
from renderer.shading.uniforms import Field, Struct


def test_offsets_follow_wgsl_rules_on_awkward_types():
    # WGSL spec worked example style: vec3f aligns to 16 and a following f32 packs into its tail.
    inner = Struct("Inner", [Field("a", "f32"), Field("b", "vec2f")])  # b at 8, size 16
    s = Struct("S", [Field("x", "f32"), Field("v", "vec3f"), Field("t", "f32"), Field("m", "mat4x4f"),
                     Field("inner", inner, 3), Field("u", "u32")])  # fmt: skip
    assert (inner.size, inner.align, inner.offsets["b"]) == (16, 8, 8)
    assert s.offsets == {"x": 0, "v": 16, "t": 28, "m": 32, "inner": 96, "u": 144}
    assert (s.size, s.align) == (160, 16)
    assert s.dtype.itemsize == s.size


def test_project_structs_have_no_padding_surprises():
    assert uniforms.CAMERA.offsets == {
        "clip_from_rel": 0,
        "eye": 64,
        "eye_high": 80,
        "eye_low": 96,
        "forward": 112,
    }
    assert uniforms.LIGHT.size == 48
    assert uniforms.LIGHTS.offsets == {"ambient": 0, "lights": 16}
    assert uniforms.LIGHTS.size == 16 + 48 * uniforms.MAX_LIGHTS
    assert uniforms.MODEL.offsets == {
        "linear_from_model": 0,
        "normal_from_model": 64,
        "translation_high": 128,
        "translation_low": 144,
    }
    assert uniforms.MATERIAL.size == 64
    for s in uniforms.ALL:
        assert s.size % 16 == 0


def test_matrices_are_stored_column_major():
    m = np.arange(16, dtype=np.float64).reshape(4, 4)
    cam = uniforms.CAMERA.zeros()
    cam["clip_from_rel"] = uniforms.mat(m)
    floats = np.frombuffer(cam.tobytes(), dtype=np.float32)
    np.testing.assert_array_equal(floats[:4], m[:, 0])  # first column first
    np.testing.assert_array_equal(floats[12:16], m[:, 3])  # translation column last


def test_nested_array_fields_land_at_their_offsets():
    lights = uniforms.LIGHTS.zeros()
    lights["lights"][2]["color"] = (1.0, 2.0, 3.0, 4.0)
    floats = np.frombuffer(lights.tobytes(), dtype=np.float32)
    start = (16 + 2 * 48 + 16) // 4
    np.testing.assert_array_equal(floats[start : start + 4], [1, 2, 3, 4])
    assert np.count_nonzero(floats) == 4


def test_generated_wgsl_declares_every_struct_once():
    src = uniforms.wgsl_source()
    for s in uniforms.ALL:
        assert src.count(f"struct {s.name} {{") == 1
    assert "lights: array<Light, 8>," in src


@pytest.mark.parametrize("struct", uniforms.ALL, ids=lambda s: s.name)
def test_gpu_reads_each_field_where_numpy_wrote_it(struct):
    """A compute shader copies the struct back as raw words; every field must round-trip in place."""
    import wgpu

    from renderer.gpu.device import get_device

    device = get_device()
    value = struct.zeros()
    raw = np.frombuffer(value.tobytes(), dtype=np.float32).copy()
    raw[:] = np.arange(1, len(raw) + 1)  # every word distinct
    copy_lines = []
    for f in struct.fields:
        if f.count is None and f.type == "vec4f":
            copy_lines.append(f"store4({struct.offsets[f.name] // 4}u, u.{f.name});")
        elif f.count is None and f.type == "mat4x4f":
            for c in range(4):
                copy_lines.append(f"store4({struct.offsets[f.name] // 4 + 4 * c}u, u.{f.name}[{c}]);")
        else:  # an array of Light structs
            for i in range(f.count):
                for g in f.type.fields:
                    off = (struct.offsets[f.name] + i * f.type.size + f.type.offsets[g.name]) // 4
                    copy_lines.append(f"store4({off}u, u.{f.name}[{i}].{g.name});")
    code = (
        uniforms.wgsl_source()
        + f"""
@group(0) @binding(0) var<uniform> u: {struct.name};
@group(0) @binding(1) var<storage, read_write> out: array<f32>;
fn store4(i: u32, v: vec4f) {{ out[i] = v.x; out[i + 1u] = v.y; out[i + 2u] = v.z; out[i + 3u] = v.w; }}
@compute @workgroup_size(1) fn main() {{ {" ".join(copy_lines)} }}
"""
    )
    module = device.create_shader_module(label=f"layout probe {struct.name}", code=code)
    pipeline = device.create_compute_pipeline(
        label=f"layout probe {struct.name}", layout="auto", compute={"module": module, "entry_point": "main"}
    )
    ubuf = device.create_buffer_with_data(label="probe in", data=raw, usage=wgpu.BufferUsage.UNIFORM)
    obuf = device.create_buffer(
        label="probe out", size=raw.nbytes, usage=wgpu.BufferUsage.STORAGE | wgpu.BufferUsage.COPY_SRC
    )
    group = device.create_bind_group(
        label="probe", layout=pipeline.get_bind_group_layout(0),
        entries=[{"binding": 0, "resource": {"buffer": ubuf}}, {"binding": 1, "resource": {"buffer": obuf}}],
    )  # fmt: skip
    enc = device.create_command_encoder(label="probe")
    cp = enc.begin_compute_pass(label="probe")
    cp.set_pipeline(pipeline)
    cp.set_bind_group(0, group)
    cp.dispatch_workgroups(1)
    cp.end()
    device.queue.submit([enc.finish()])
    back = np.frombuffer(device.queue.read_buffer(obuf), dtype=np.float32)
    np.testing.assert_array_equal(back, raw)
