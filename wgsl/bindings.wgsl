// Bind groups shared by every shading model: group 0 changes per frame, group 1 per node.
#include <uniforms>

@group(0) @binding(0) var<uniform> u_camera: Camera;
@group(0) @binding(1) var<uniform> u_lights: Lights;
@group(1) @binding(0) var<uniform> u_model: Model;
@group(1) @binding(1) var<uniform> u_material: Material;

// Positions are eye-relative: the CPU subtracted the eye in float64, so the eye is the origin here.
// (u_camera.eye says where the eye is, for the naive world-space mode used to measure the difference.)
fn rel_position(position: vec3f) -> vec3f {
    return (u_model.rel_from_model * vec4f(position, 1.0)).xyz;
}

fn world_normal(normal: vec3f) -> vec3f {
    return (u_model.normal_from_model * vec4f(normal, 0.0)).xyz;
}
