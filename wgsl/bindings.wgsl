// Bind groups shared by every shading model: group 0 changes per frame, group 1 per node.
#include <uniforms>

@group(0) @binding(0) var<uniform> u_camera: Camera;
@group(0) @binding(1) var<uniform> u_lights: Lights;
#include <node_bindings>
// Positions are eye-relative: world − eye, so the eye is the origin here. The node's translation and
// the eye arrive as float32 high + low parts; subtracting high from high first is exact for nearby
// values (Sterbenz), so a scene at 1e7 keeps float32 precision near the camera. (u_camera.eye says
// where the eye is, for the naive world-space mode used to measure the difference.)
fn rel_position(position: vec3f) -> vec3f {
    let offset = (u_model.translation_high.xyz - u_camera.eye_high.xyz)
        + (u_model.translation_low.xyz - u_camera.eye_low.xyz);
    return (u_model.linear_from_model * vec4f(position, 0.0)).xyz + offset;
}

fn world_normal(normal: vec3f) -> vec3f {
    return (u_model.normal_from_model * vec4f(normal, 0.0)).xyz;
}
