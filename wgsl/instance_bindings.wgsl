// Group 1 of an instanced draw (renderer/gpu/instances.py): one Instance (a node's Model and Material
// blocks, in the group's member order) per node of the group, and the members this draw covers, in draw
// order (all of them, or the visible ones the cull pass compacted). The generated vertex stage loads the
// instance's blocks into u_model and u_material, which the model and lighting text reads as it reads a
// single node's uniforms; the generated fragment stage fills the fields it reads from flat varyings
// (renderer/shading/variants.py: instance_carried). bindings.wgsl's per-node uniforms (node_bindings)
// are left out of this module.
#include <uniforms>
#include <instance_uniforms>

@group(1) @binding(0) var<storage, read> instances: array<Instance>;
@group(1) @binding(1) var<storage, read> instance_nodes: array<u32>;

var<private> u_model: Model;
var<private> u_material: Material;
