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
    return vec4f(lighting(in.rel_position, in.normal), 1.0);
}
