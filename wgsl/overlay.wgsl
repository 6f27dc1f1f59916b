// The demo's 2-D overlay: labels, the help panel, the profile line and plot. Each is an RGBA image
// (sRGB, straight alpha) drawn texel for texel at a pixel rectangle of the target and alpha-blended
// over the frame. No sampler: a fragment reads the one texel under it, so text stays pixel-exact.

@group(0) @binding(0) var t_image: texture_2d<f32>;

struct VertexOut {
    @builtin(position) position: vec4f,
    @location(0) @interpolate(flat) origin: vec2f,  // the image's top-left corner, target pixels
};

@vertex
fn vs_main(@location(0) ndc: vec2f, @location(1) origin: vec2f) -> VertexOut {
    var out: VertexOut;
    out.position = vec4f(ndc, 0.0, 1.0);
    out.origin = origin;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4f {
    let texel = vec2i(floor(in.position.xy - in.origin));
    return textureLoad(t_image, texel, 0);  // rgba8unorm-srgb: decoded to linear, blended in linear
}
