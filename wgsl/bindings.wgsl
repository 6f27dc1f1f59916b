// Bind groups shared by every shading model: group 0 changes per frame, group 1 per node.
#include <uniforms>

@group(0) @binding(0) var<uniform> u_camera: Camera;
@group(0) @binding(1) var<uniform> u_lights: Lights;
#include <node_bindings>
// Set per node (renderer/shading/specialize.py, vertex_constants) where its linear part and normal
// matrix are the identity in float32 and no float32 position or normal component of its mesh is −0.
// Then each component of M·v is one term 1·vᵢ, not −0, plus terms that are ±0: the sum is vᵢ bit for
// bit, in any order and with or without fused multiply-adds, so the products are skipped.
override IDENTITY_LINEAR: bool = false;

// Positions are eye-relative: world − eye, so the eye is the origin here. The node's translation and
// the eye arrive as float32 high + low parts; subtracting high from high first is exact for nearby
// values (Sterbenz), so a scene at 1e7 keeps float32 precision near the camera. (u_camera.eye says
// where the eye is, for the naive world-space mode used to measure the difference.)
// EYE_AT_ORIGIN: set wherever positions are eye-relative (renderer/gpu/frame.py), where u_camera.eye is
// exactly the origin, so eye() is the same value without reading the block. On llvmpipe (Mesa 22.3) every
// uniform component a fragment stage reads is a bounds-checked per-lane gather (invocation 0 may be
// inactive there): measured with callgrind, the three of the eye cost 3.4 M instructions a 512² frame
// (docs/floor-vs-moderngl.md).
override EYE_AT_ORIGIN: bool = false;

fn eye() -> vec3f {
    if EYE_AT_ORIGIN {
        return vec3f(0.0);
    }
    return u_camera.eye.xyz;
}
fn rel_position(position: vec3f) -> vec3f {
    let offset = (u_model.translation_high.xyz - u_camera.eye_high.xyz)
        + (u_model.translation_low.xyz - u_camera.eye_low.xyz);
    if IDENTITY_LINEAR {
        return position + offset;
    }
    return (u_model.linear_from_model * vec4f(position, 0.0)).xyz + offset;
}

fn world_normal(normal: vec3f) -> vec3f {
    if IDENTITY_LINEAR {
        return normal;
    }
    return (u_model.normal_from_model * vec4f(normal, 0.0)).xyz;
}
