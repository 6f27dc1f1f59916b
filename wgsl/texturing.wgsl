// Group 2, bound by textured pipelines only: the base colour (diffuse) texture and its sampler. It is an
// rgba8unorm-srgb texture, so textureSample returns linear values, filtered (trilinear) in linear space.
// tint: the vertex colour, interpolated (1 where the mesh has none); it multiplies like the texture.
// Untextured entry points never reference these, so their pipelines use the two-group layout unchanged.
@group(2) @binding(0) var t_base_colour: texture_2d<f32>;
@group(2) @binding(1) var s_base_colour: sampler;

fn base_colour(uv: vec2f, tint: vec3f) -> vec3f {
    return textureSample(t_base_colour, s_base_colour, uv).rgb * tint;
}

// colour = T · (Ia·ka + Σ fatt·Is·kd·max(N·L, 0)) + (ke + Σ fatt·Is·ks·spec)
fn textured(modulated: vec3f, added: vec3f, uv: vec2f, tint: vec3f) -> vec4f {
    return fragment_output(modulated * base_colour(uv, tint) + added);
}
