// Phong: position and normal interpolated (perspective-correct), the normal renormalized and the
// equation evaluated per fragment.
#include <lighting>

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
}

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) rel_position: vec3f,
    @location(1) normal: vec3f,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    let p = rel_position(v.position);
    // Unit at the vertices, as in the course; lighting() renormalizes the interpolated normal. An
    // undefined (zero, NaN) vertex normal becomes zero, so it adds nothing to the interpolation; where
    // all three are undefined the fragment's normal faces the viewer.
    let n = safe_normalize(world_normal(v.normal), vec3f(0.0));
    return VertexOut(u_camera.clip_from_rel * vec4f(p, 1.0), p, n);
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    return fragment_output(lighting(in.rel_position, in.normal));
}

// Textured: the same, with T sampled per fragment (texturing.wgsl).
#include <texturing>

struct TexturedVertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
}

struct TexturedVertexOut {
    @builtin(position) clip: vec4f,
    @location(0) rel_position: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
}

@vertex
fn vs_textured(v: TexturedVertexIn) -> TexturedVertexOut {
    let p = rel_position(v.position);
    let n = safe_normalize(world_normal(v.normal), vec3f(0.0));
    return TexturedVertexOut(u_camera.clip_from_rel * vec4f(p, 1.0), p, n, v.uv, v.tint);
}

@fragment
fn fs_textured(in: TexturedVertexOut) -> @location(0) vec4f {
    let lit = lighting_terms(in.rel_position, in.normal);
    return textured(lit.modulated, lit.added, in.uv, in.tint);
}

// With the extra outputs (outputs.wgsl; separate fragment entry points, the vertex stages above already
// hand over the position and normal): the renormalised interpolated normal lighting() uses.
#include <outputs>

@fragment
fn fs_main_outputs(in: VertexOut) -> Outputs {
    let colour = lighting(in.rel_position, in.normal);
    return frame_outputs(colour, in.rel_position, shading_normal(in.rel_position, in.normal));
}

@fragment
fn fs_textured_outputs(in: TexturedVertexOut) -> Outputs {
    let lit = lighting_terms(in.rel_position, in.normal);
    let colour = textured(lit.modulated, lit.added, in.uv, in.tint).rgb;
    return frame_outputs(colour, in.rel_position, shading_normal(in.rel_position, in.normal));
}
