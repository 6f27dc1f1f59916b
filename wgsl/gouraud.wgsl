// Gouraud: the equation per vertex with the vertex normal; the rasterizer interpolates the colour,
// perspective-correctly or (Interpolation.LINEAR) in screen space, like the course's incremental
// scanline algorithm: interpolation qualifiers cannot be override constants, so that is a variant.
// Textured: the equation still per vertex, but as two interpolated colours — the part T multiplies and
// the part it does not ("separate specular") — combined with T per fragment (texturing.wgsl). One
// pre-multiplied colour would blur the texture down to vertex resolution.
// The interface (VertexIn, Varyings, vs_main, fs_main) is generated: renderer/shading/variants.py.

fn vertex_lit(v: VertexIn) -> Lit {
    return lighting_terms(rel_position(v.position), world_normal(v.normal));
}

// The normal output: the unit vertex normals interpolated and renormalised (the normal the vertices
// were lit with, between them).
fn vertex_normal(v: VertexIn) -> vec3f {
    return unit_vertex_normal(v.normal);
}

fn fragment_normal(p: vec3f, n: vec3f) -> vec3f {
    return shading_normal(p, n);
}
