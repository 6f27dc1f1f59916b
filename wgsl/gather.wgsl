// After the cull pass (wgsl/cull.wgsl) has compacted an instanced draw's kept members into `members` and
// their count into `args`, each kept member's per-instance vertex attributes are written in that order
// into `drawn`, the draw's vertex buffer 1 (renderer/shading/instance_attributes.py: `packed`, generated
// from the declaration; renderer/gpu/cull.py dispatches one invocation per member of the group).
#include <uniforms>
#include <instance_uniforms>
#include <instance_attributes>

@group(1) @binding(0) var<storage, read> instances: array<Instance>;
@group(1) @binding(1) var<storage, read_write> members: array<u32>;
@group(1) @binding(2) var<storage, read_write> args: DrawArgs;
@group(1) @binding(3) var<storage, read_write> drawn: array<InstanceAttributes>;

@compute @workgroup_size(64)
fn gather(@builtin(global_invocation_id) id: vec3u) {
    let k = id.x;
    if k < args.instance_count {
        drawn[k] = packed(instances[members[k]]);
    }
}
