// An instanced draw's u_material where every member has the same material values (the variants with
// `shared_material`): the group's one Material block, packed as a node drawn alone has it
// (renderer/gpu/instances.py writes it), so no vector of it travels as a varying.
@group(1) @binding(2) var<uniform> u_material: Material;
