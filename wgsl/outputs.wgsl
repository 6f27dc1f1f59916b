// The extra outputs of one frame beside the colour (renderer/gpu/pipelines.py builds them only when they
// are asked for, from separate entry points, so a plain pipeline is unchanged):
//   location 1, r32float:    view-space depth, the distance from the eye along the viewing direction;
//   location 2, rgba32float: xyz the unit world-space normal the model shades with;
//   location 3, r32sint:     the node's index in the scene's drawable order.
// Uncovered pixels keep the clear values 0, 0 and −1.
#include <lighting>

struct Outputs {
    @location(0) colour: vec4f,
    @location(1) depth: f32,
    @location(2) normal: vec4f,
    @location(3) id: i32,
}

// p: a position in the shader's (eye-relative) space, interpolated perspective-correctly: depth is linear
// in it, so the value at the pixel centre is exact to float32 rounding on the triangle drawn.
fn view_depth(p: vec3f) -> f32 {
    return dot(p - eye(), u_camera.forward.xyz);
}

// What lighting() does to its normal: renormalise, an undefined one facing the viewer.
fn shading_normal(p: vec3f, n: vec3f) -> vec3f {
    let v = safe_normalize(eye() - p, vec3f(0.0, 0.0, 1.0));
    return safe_normalize(n, v);
}

fn frame_outputs(colour: vec3f, p: vec3f, unit_normal: vec3f) -> Outputs {
    // The node index travels as a float32 in translation_low.w: exact below 2^24 nodes.
    return Outputs(vec4f(colour, 1.0), view_depth(p), vec4f(unit_normal, 0.0), i32(u_model.translation_low.w));
}
