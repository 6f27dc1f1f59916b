// Frustum culling of one instanced draw's members on the GPU (renderer/gpu/cull.py): each member's
// bounding sphere against the six planes, the test frame.py's _visible makes on the CPU, in float32 on
// the eye-relative centre (high parts subtracted first, as rel_position does). The visible members are
// compacted IN ORDER into `members` (the list the instanced draw reads through instance_index), so the
// draw covers the same nodes in the same order as when the CPU culls, and their count is written into
// the draw's indirect arguments. One workgroup per draw: each invocation takes a contiguous run of
// members, counts its visible ones, and writes them after the runs before it (a prefix sum over the
// workgroup's counts), so the order does not depend on scheduling.
#include <uniforms>
#include <instance_uniforms>

@group(0) @binding(0) var<uniform> u_camera: Camera;
@group(0) @binding(1) var<uniform> u_frustum: Frustum;
@group(1) @binding(0) var<storage, read> instances: array<Instance>;
@group(1) @binding(1) var<storage, read_write> members: array<u32>;
@group(1) @binding(2) var<storage, read_write> args: DrawArgs;

const WORKGROUP: u32 = 64u;
var<workgroup> counts: array<u32, WORKGROUP>;

fn visible(i: u32) -> bool {
    let sphere = instances[i];
    let c = (sphere.sphere_high.xyz - u_camera.eye_high.xyz)
        + (sphere.sphere_low.xyz - u_camera.eye_low.xyz);
    let radius = sphere.sphere_high.w;
    for (var k = 0u; k < 6u; k++) {
        let plane = u_frustum.planes[k];
        if dot(plane.xyz, c) + plane.w < -radius {
            return false;
        }
    }
    return true;
}

@compute @workgroup_size(64)
fn cull(@builtin(local_invocation_index) t: u32) {
    let n = arrayLength(&instances);
    let run = (n + WORKGROUP - 1u) / WORKGROUP;
    let first = min(t * run, n);
    let end = min(first + run, n);
    var count = 0u;
    for (var i = first; i < end; i++) {
        count += u32(visible(i));
    }
    counts[t] = count;
    workgroupBarrier();
    var offset = 0u;
    for (var k = 0u; k < t; k++) {
        offset += counts[k];
    }
    for (var i = first; i < end; i++) {
        if visible(i) {
            members[offset] = i;
            offset += 1u;
        }
    }
    if t == WORKGROUP - 1u {
        args.instance_count = offset;
    }
}
