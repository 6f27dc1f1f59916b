// Flat (Lambert): the equation once per triangle, with the geometric normal and L, V at the centroid.
// Every vertex of a triangle carries the triangle's centroid and normal, so each computes the same
// colour; @interpolate(flat) hands the provoking (first) vertex's colour to every fragment unchanged.
#include <lighting>

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) centroid: vec3f,
    @location(2) face_normal: vec3f,
}

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(flat) colour: vec3f,
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.clip = u_camera.clip_from_rel * vec4f(rel_position(v.position), 1.0);
    out.colour = lighting(rel_position(v.centroid), world_normal(v.face_normal));
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    return fragment_output(in.colour);  // alpha = coverage
}

// Textured: the same two colours of the equation (the part T multiplies, the part it does not) once per
// triangle through @interpolate(flat); T, with its perspective-correct uv, per fragment (texturing.wgsl).
#include <texturing>

struct TexturedVertexIn {
    @location(0) position: vec3f,
    @location(1) centroid: vec3f,
    @location(2) face_normal: vec3f,
    @location(3) uv: vec2f,
    @location(4) tint: vec3f,
}

struct TexturedVertexOut {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(flat) modulated: vec3f,
    @location(1) @interpolate(flat) added: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
}

@vertex
fn vs_textured(v: TexturedVertexIn) -> TexturedVertexOut {
    let lit = lighting_terms(rel_position(v.centroid), world_normal(v.face_normal));
    let clip = u_camera.clip_from_rel * vec4f(rel_position(v.position), 1.0);
    return TexturedVertexOut(clip, lit.modulated, lit.added, v.uv, v.tint);
}

@fragment
fn fs_textured(in: TexturedVertexOut) -> @location(0) vec4f {
    return textured(in.modulated, in.added, in.uv, in.tint);
}

// With the extra outputs (outputs.wgsl; separate entry points, so the ones above are unchanged): depth
// from the interpolated position, the face normal lighting used, per triangle.
#include <outputs>

struct VertexOutAll {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(flat) colour: vec3f,
    @location(1) rel_position: vec3f,
    @location(2) @interpolate(flat) normal: vec3f,
}

@vertex
fn vs_main_outputs(v: VertexIn) -> VertexOutAll {
    let p = rel_position(v.position);
    let centroid = rel_position(v.centroid);
    let n = world_normal(v.face_normal);
    let clip = u_camera.clip_from_rel * vec4f(p, 1.0);
    return VertexOutAll(clip, lighting(centroid, n), p, shading_normal(centroid, n));
}

@fragment
fn fs_main_outputs(in: VertexOutAll) -> Outputs {
    return frame_outputs(in.colour, in.rel_position, in.normal);
}

struct TexturedVertexOutAll {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(flat) modulated: vec3f,
    @location(1) @interpolate(flat) added: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
    @location(4) rel_position: vec3f,
    @location(5) @interpolate(flat) normal: vec3f,
}

@vertex
fn vs_textured_outputs(v: TexturedVertexIn) -> TexturedVertexOutAll {
    let centroid = rel_position(v.centroid);
    let n = world_normal(v.face_normal);
    let lit = lighting_terms(centroid, n);
    let p = rel_position(v.position);
    let clip = u_camera.clip_from_rel * vec4f(p, 1.0);
    return TexturedVertexOutAll(clip, lit.modulated, lit.added, v.uv, v.tint, p, shading_normal(centroid, n));
}

@fragment
fn fs_textured_outputs(in: TexturedVertexOutAll) -> Outputs {
    let colour = textured(in.modulated, in.added, in.uv, in.tint).rgb;
    return frame_outputs(colour, in.rel_position, in.normal);
}
