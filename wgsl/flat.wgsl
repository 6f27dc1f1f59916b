// Flat (Lambert): the equation once per triangle, with the geometric normal and L, V at the centroid.
// Every vertex of a triangle carries the triangle's centroid and normal, so each computes the same
// colour; @interpolate(flat) hands the provoking (first) vertex's colour to every fragment unchanged.
// Textured, the two colours of the equation (the part T multiplies, the part it does not) travel the
// same way, and T, with its perspective-correct uv, is sampled per fragment (texturing.wgsl).
// The interface (VertexIn, Varyings, vs_main, fs_main) is generated: renderer/shading/variants.py.

fn vertex_lit(v: VertexIn) -> Lit {
    return lighting_terms(rel_position(v.centroid), world_normal(v.face_normal));
}

// The depth and normal outputs: the face normal lighting used, per triangle.
fn vertex_normal(v: VertexIn) -> vec3f {
    return shading_normal(rel_position(v.centroid), world_normal(v.face_normal));
}

fn fragment_normal(p: vec3f, n: vec3f) -> vec3f {
    return n;
}
