// Phong: position and normal interpolated (perspective-correct), the normal renormalized and the
// equation evaluated per fragment; textured, with T sampled per fragment (texturing.wgsl).
// The interface (VertexIn, Varyings, vs_main, fs_main) is generated: renderer/shading/variants.py.

// Unit at the vertices, as in the course; lighting_terms() renormalizes the interpolated normal. An
// undefined (zero, NaN) vertex normal becomes zero, so it adds nothing to the interpolation; where all
// three are undefined the fragment's normal faces the viewer.
fn vertex_normal(v: VertexIn) -> vec3f {
    return unit_vertex_normal(v.normal);
}

fn fragment_lit(p: vec3f, n: vec3f) -> Lit {
    return lighting_terms(p, n);
}

// The normal output: the renormalised interpolated normal lighting_terms() uses.
fn fragment_normal(p: vec3f, n: vec3f) -> vec3f {
    return shading_normal(p, n);
}
