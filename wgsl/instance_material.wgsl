// An instanced draw's u_material where its members' materials differ: rebuilt per instance by the
// generated vertex stage from the instance attributes, and per fragment from flat varyings.
var<private> u_material: Material;
