// The wireframe overlay of the demo: each mesh edge once, unlit, drawn over the shaded surfaces. The
// clip position is pulled a little towards the eye (reversed Z: larger depth is nearer) because WebGPU
// applies no depth bias to lines.
#include <bindings>

@vertex
fn vs_main(@location(0) position: vec3f) -> @builtin(position) vec4f {
    var clip = u_camera.clip_from_rel * vec4f(rel_position(position), 1.0);
    clip.z += 2e-4 * clip.w;
    return clip;
}

@fragment
fn fs_main() -> @location(0) vec4f {
    return vec4f(0.02, 0.02, 0.02, 1.0);
}
