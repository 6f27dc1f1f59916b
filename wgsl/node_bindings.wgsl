@group(1) @binding(0) var<uniform> u_model: Model;
@group(1) @binding(1) var<uniform> u_material: Material;
