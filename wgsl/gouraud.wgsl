// Gouraud: the equation per vertex with the vertex normal; the rasterizer interpolates the colour.
// vs_main/fs_main interpolate perspective-correctly; vs_linear/fs_linear in screen space, like the
// course's incremental scanline algorithm. (Interpolation qualifiers cannot be override constants.)
//
// Screen-space interpolation without @interpolate(linear): on Mesa 22.3 lavapipe, linear varyings come
// out NaN on every triangle the clipper has to cut (measured: a floor crossing the image edge). Instead
// colour·w and w are interpolated perspective-correctly and divided: with screen barycentrics b and
// clip w, persp(A·w) / persp(w) = (Σ bᵢAᵢ / Σ bᵢ/wᵢ) / (1 / Σ bᵢ/wᵢ) = Σ bᵢAᵢ, exactly the linear
// interpolation; and A·w is linear in clip space, so vertices made by clipping carry the right values.
#include <lighting>

struct VertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
}

struct VertexOut {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(perspective) colour: vec3f,
}

struct VertexOutLinear {
    @builtin(position) clip: vec4f,
    @location(0) colour_times_w: vec3f,
    @location(1) w: f32,
}

fn vertex_colour(v: VertexIn) -> vec3f {
    return lighting(rel_position(v.position), world_normal(v.normal));
}

fn clip_position(v: VertexIn) -> vec4f {
    return u_camera.clip_from_rel * vec4f(rel_position(v.position), 1.0);
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    return VertexOut(clip_position(v), vertex_colour(v));
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    return fragment_output(in.colour);
}

@vertex
fn vs_linear(v: VertexIn) -> VertexOutLinear {
    let clip = clip_position(v);
    return VertexOutLinear(clip, vertex_colour(v) * clip.w, clip.w);
}

@fragment
fn fs_linear(in: VertexOutLinear) -> @location(0) vec4f {
    return fragment_output(in.colour_times_w / in.w);
}

// Textured: the equation still per vertex, but as two interpolated colours — the part T multiplies and
// the part it does not ("separate specular") — combined with T per fragment (texturing.wgsl). One
// pre-multiplied colour would blur the texture down to vertex resolution. uv is always perspective-correct.
#include <texturing>

struct TexturedVertexIn {
    @location(0) position: vec3f,
    @location(1) normal: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
}

struct TexturedVertexOut {
    @builtin(position) clip: vec4f,
    @location(0) modulated: vec3f,
    @location(1) added: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
}

struct TexturedVertexOutLinear {
    @builtin(position) clip: vec4f,
    @location(0) modulated_times_w: vec3f,
    @location(1) added_times_w: vec3f,
    @location(2) w: f32,
    @location(3) uv: vec2f,
    @location(4) tint: vec3f,
}

fn textured_terms(v: TexturedVertexIn) -> Lit {
    return lighting_terms(rel_position(v.position), world_normal(v.normal));
}

fn textured_clip(v: TexturedVertexIn) -> vec4f {
    return u_camera.clip_from_rel * vec4f(rel_position(v.position), 1.0);
}

@vertex
fn vs_textured(v: TexturedVertexIn) -> TexturedVertexOut {
    let lit = textured_terms(v);
    return TexturedVertexOut(textured_clip(v), lit.modulated, lit.added, v.uv, v.tint);
}

@fragment
fn fs_textured(in: TexturedVertexOut) -> @location(0) vec4f {
    return textured(in.modulated, in.added, in.uv, in.tint);
}

@vertex
fn vs_textured_linear(v: TexturedVertexIn) -> TexturedVertexOutLinear {
    let clip = textured_clip(v);
    let lit = textured_terms(v);
    return TexturedVertexOutLinear(clip, lit.modulated * clip.w, lit.added * clip.w, clip.w, v.uv, v.tint);
}

@fragment
fn fs_textured_linear(in: TexturedVertexOutLinear) -> @location(0) vec4f {
    return textured(in.modulated_times_w / in.w, in.added_times_w / in.w, in.uv, in.tint);
}

// With the extra outputs (outputs.wgsl; separate entry points, so the ones above are unchanged): the unit
// vertex normals interpolated and renormalised (the normal the vertices were lit with, between them),
// depth from the interpolated position.
#include <outputs>

struct VertexOutAll {
    @builtin(position) clip: vec4f,
    @location(0) @interpolate(perspective) colour: vec3f,
    @location(1) rel_position: vec3f,
    @location(2) normal: vec3f,
}

struct VertexOutLinearAll {
    @builtin(position) clip: vec4f,
    @location(0) colour_times_w: vec3f,
    @location(1) w: f32,
    @location(2) rel_position: vec3f,
    @location(3) normal: vec3f,
}

fn unit_world_normal(normal: vec3f) -> vec3f {
    return safe_normalize(world_normal(normal), vec3f(0.0));
}

@vertex
fn vs_main_outputs(v: VertexIn) -> VertexOutAll {
    let p = rel_position(v.position);
    return VertexOutAll(clip_position(v), vertex_colour(v), p, unit_world_normal(v.normal));
}

@fragment
fn fs_main_outputs(in: VertexOutAll) -> Outputs {
    return frame_outputs(in.colour, in.rel_position, shading_normal(in.rel_position, in.normal));
}

@vertex
fn vs_linear_outputs(v: VertexIn) -> VertexOutLinearAll {
    let clip = clip_position(v);
    let p = rel_position(v.position);
    return VertexOutLinearAll(clip, vertex_colour(v) * clip.w, clip.w, p, unit_world_normal(v.normal));
}

@fragment
fn fs_linear_outputs(in: VertexOutLinearAll) -> Outputs {
    let n = shading_normal(in.rel_position, in.normal);
    return frame_outputs(in.colour_times_w / in.w, in.rel_position, n);
}

struct TexturedVertexOutAll {
    @builtin(position) clip: vec4f,
    @location(0) modulated: vec3f,
    @location(1) added: vec3f,
    @location(2) uv: vec2f,
    @location(3) tint: vec3f,
    @location(4) rel_position: vec3f,
    @location(5) normal: vec3f,
}

struct TexturedVertexOutLinearAll {
    @builtin(position) clip: vec4f,
    @location(0) modulated_times_w: vec3f,
    @location(1) added_times_w: vec3f,
    @location(2) w: f32,
    @location(3) uv: vec2f,
    @location(4) tint: vec3f,
    @location(5) rel_position: vec3f,
    @location(6) normal: vec3f,
}

@vertex
fn vs_textured_outputs(v: TexturedVertexIn) -> TexturedVertexOutAll {
    let lit = textured_terms(v);
    let p = rel_position(v.position);
    let n = unit_world_normal(v.normal);
    return TexturedVertexOutAll(textured_clip(v), lit.modulated, lit.added, v.uv, v.tint, p, n);
}

@fragment
fn fs_textured_outputs(in: TexturedVertexOutAll) -> Outputs {
    let colour = textured(in.modulated, in.added, in.uv, in.tint).rgb;
    return frame_outputs(colour, in.rel_position, shading_normal(in.rel_position, in.normal));
}

@vertex
fn vs_textured_linear_outputs(v: TexturedVertexIn) -> TexturedVertexOutLinearAll {
    let clip = textured_clip(v);
    let lit = textured_terms(v);
    let p = rel_position(v.position);
    return TexturedVertexOutLinearAll(
        clip, lit.modulated * clip.w, lit.added * clip.w, clip.w, v.uv, v.tint, p, unit_world_normal(v.normal)
    );
}

@fragment
fn fs_textured_linear_outputs(in: TexturedVertexOutLinearAll) -> Outputs {
    let colour = textured(in.modulated_times_w / in.w, in.added_times_w / in.w, in.uv, in.tint).rgb;
    return frame_outputs(colour, in.rel_position, shading_normal(in.rel_position, in.normal));
}
