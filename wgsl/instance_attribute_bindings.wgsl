// The node data of an instanced draw that reads it as per-instance vertex attributes (the variants with
// `attributes`: renderer/shading/instance_attributes.py): the drawn members' packed blocks are vertex
// buffer 1, and the generated vertex stage rebuilds u_model (and u_material: instance_material.wgsl)
// from them, which the model and lighting text reads as it reads a single node's uniforms; the
// generated fragment stage fills the fields it reads from flat varyings. No storage is read: the draw's
// group 1 (the blocks and the member list) is the cull pass's. bindings.wgsl's per-node uniforms
// (node_bindings) are left out of this module.
#include <uniforms>

var<private> u_model: Model;
