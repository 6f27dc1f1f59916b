// ꟻLIP as compute passes (renderer/gpu/flip.py runs them; docs/flip.md explains the metric):
//   prepare_main   input → (sRGB decode | exposure + tone map) → clamp → YCxCz, reference and test
//   filter_x_main  the separable filters along x: contrast sensitivity (Y, Cx, and Cz as two Gaussians)
//                  and the feature detectors (Gaussian, its 1st and 2nd derivative)
//   filter_y_main  the same along y, then colour difference (clamp to linear RGB, CIELab, Hunt, HyAB,
//                  re-mapped to [0, 1]), feature difference (edges, points) and the ꟻLIP error
//                  e = ΔE^(1 − ΔF); an HDR evaluation keeps the largest error over its exposures
//   reduce_main, reduce_final_main   the sum (for the mean), the maximum and a 100-bin histogram
//   magma_main     the error map in the magma colour map, as the reference draws it
// Reference and test share each dispatch: layer 0 of each image texture holds the reference, layer 1 the
// test. Image borders are clamped (the reference's Min(Max(0, x + i), w − 1)).
#include <flip_color>

// Filter radii from the viewing distance (pixels per degree), and the colour-difference scale: set per
// pipeline by renderer/measure/flip.py, which computes them as the reference does.
override SPATIAL_RADIUS: i32;
override FEATURE_RADIUS: i32;
override CMAX: f32;
override PCCMAX: f32;
override SRGB_INPUT: bool = false;
// 0: none (LDR-FLIP), 1: Reinhard, 2: rational (ACES, Hable): coefficients in u_flip.tone_*.
override TONE_MAPPER: u32 = 0u;

const GQC = 0.7;
const GPT = 0.95;
const GQF = 0.5;
const FEATURE_NORMALIZATION = 0.70710677; // 1 / sqrt(2) in float32
const ONE_OVER_116 = 0.00862069;
const SIXTEEN_OVER_116 = 0.13793103;
const HISTOGRAM_BINS = 100u;
const REDUCE_GROUP = 256u;
const REDUCE_PER_THREAD = 16u;

struct FlipParams {
    width: u32,
    height: u32,
    exposure_scale: f32, // 2^exposure (HDR); 1 otherwise
    exposure_index: f32, // i / (n − 1) of this exposure, for the exposure map
    tone_num: vec4f,     // c², c, 1 coefficients of the rational tone curve's numerator (w unused)
    tone_den: vec4f,     // and of its denominator
}

struct FlipStats {
    sum: f32,
    max_bits: atomic<u32>, // the largest error's bits: for x ≥ 0 the float order is the integer order
    histogram: array<atomic<u32>, 100>,
}

// The images between the passes are 2-layer rgba32float textures (layer 0 the reference, 1 the test),
// written as storage textures and read by textureLoad: lavapipe gathers a texel's four channels in one
// vector fetch, where a storage buffer's vec4 costs four lane-by-lane loads, and a texture is not held to
// the 128 MiB limit of a storage binding. The filter weights are a uniform array: its index is the same
// for every pixel, so each weight is one scalar load.
@group(0) @binding(0) var<uniform> u_flip: FlipParams;
@group(0) @binding(1) var input_images: texture_2d_array<f32>;
@group(0) @binding(2) var<uniform> weights: array<vec4f, 4096>; // spatial Y, Cx, Cz₁, Cz₂; then G, G', G''
@group(0) @binding(3) var ycxcz_out: texture_storage_2d_array<rgba32float, write>;
@group(0) @binding(4) var ycxcz: texture_2d_array<f32>;
@group(0) @binding(5) var spatial_x_out: texture_storage_2d_array<rgba32float, write>;
@group(0) @binding(6) var feature_x_out: texture_storage_2d_array<rgba32float, write>;
@group(0) @binding(7) var spatial_x: texture_2d_array<f32>;
@group(0) @binding(8) var feature_x: texture_2d_array<f32>;
@group(0) @binding(9) var<storage, read_write> error_map: array<f32>;
@group(0) @binding(10) var<storage, read_write> exposure_map: array<f32>;
@group(0) @binding(11) var<storage, read_write> partial_sums: array<f32>;
@group(0) @binding(12) var<storage, read_write> stats: FlipStats;
@group(0) @binding(13) var<storage, read_write> magma_out: array<u32>;
@group(0) @binding(14) var<uniform> magma: array<vec4f, 256>;

// `weights` holds both filters, each in a block of WEIGHT_BLOCK slots: over the larger radius, the
// smaller filter padded with zeros, and one zero more at each end. The spatial weight of offset k is at
// SPATIAL_CENTRE + k, the feature weights at FEATURE_CENTRE + k. A zero weight leaves a sum as it is, so
// one loop can run over both filters' radii, and over two neighbouring outputs' taps at once (a pass
// computes two pixels per invocation: each texel it loads is used by both).
override FILTER_RADIUS: i32;
override WEIGHT_BLOCK: i32 = 2 * FILTER_RADIUS + 3;
override SPATIAL_CENTRE: i32 = FILTER_RADIUS + 1;
override FEATURE_CENTRE: i32 = WEIGHT_BLOCK + FILTER_RADIUS + 1;

fn tone_map(c: vec3f) -> vec3f {
    if TONE_MAPPER == 1u {
        let luminance = 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
        return c * (1.0 / (1.0 + luminance));
    }
    let n = u_flip.tone_num;
    let d = u_flip.tone_den;
    return ((c * c) * n.x + c * n.y + n.z) / (c * c * d.x + c * d.y + d.z);
}

// One input texel as the reference's LDR_FLIP receives it: linear RGB in [0, 1].
fn to_ldr_linear(texel: vec4f) -> vec3f {
    var c = texel.xyz;
    if SRGB_INPUT {
        c = vec3f(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z));
    }
    if TONE_MAPPER != 0u {
        c = tone_map(c * u_flip.exposure_scale);
    }
    return clamp(c, vec3f(0.0), vec3f(1.0));
}

fn inside(id: vec3u) -> bool {
    return id.x < u_flip.width && id.y < u_flip.height;
}

@compute @workgroup_size(8, 8)
fn prepare_main(@builtin(global_invocation_id) id: vec3u) {
    if !inside(id) {
        return;
    }
    let p = vec2i(id.xy);
    for (var image = 0; image < 2; image++) {
        let c = xyz_to_ycxcz(linear_rgb_to_xyz(to_ldr_linear(textureLoad(input_images, p, image, 0))));
        textureStore(ycxcz_out, p, image, vec4f(c, 0.0));
    }
}

// Along x for one image (0: reference, 1: test), at p and its right neighbour: the CSF filter of Y and Cx,
// the two Gaussians of Cz, and the feature filters of Y normalised to [0, 1] — each summed from −r to r
// in order, as the reference, with the image's border clamped (its Min(Max(0, x + i), w − 1)).
fn filter_row(image: i32, p: vec2i) {
    let last = i32(u_flip.width) - 1;
    var s0 = vec4f(0.0);
    var s1 = vec4f(0.0);
    var f0 = vec3f(0.0);
    var f1 = vec3f(0.0);
    for (var k = -FILTER_RADIUS; k <= FILTER_RADIUS + 1; k++) {
        let c = textureLoad(ycxcz, vec2i(clamp(p.x + k, 0, last), p.y), image, 0);
        let cs = c.xyzz;
        s0 += weights[SPATIAL_CENTRE + k] * cs;
        s1 += weights[SPATIAL_CENTRE + k - 1] * cs;
        let luma = c.x * ONE_OVER_116 + SIXTEEN_OVER_116;
        f0 += weights[FEATURE_CENTRE + k].yzx * luma;
        f1 += weights[FEATURE_CENTRE + k - 1].yzx * luma;
    }
    textureStore(spatial_x_out, p, image, s0);
    textureStore(feature_x_out, p, image, vec4f(f0, 0.0));
    if p.x < last {
        textureStore(spatial_x_out, p + vec2i(1, 0), image, s1);
        textureStore(feature_x_out, p + vec2i(1, 0), image, vec4f(f1, 0.0));
    }
}

// One invocation: pixels (2x, y) and (2x + 1, y).
@compute @workgroup_size(8, 8)
fn filter_x_main(@builtin(global_invocation_id) id: vec3u) {
    let p = vec2i(i32(2u * id.x), i32(id.y));
    if p.x >= i32(u_flip.width) || id.y >= u_flip.height {
        return;
    }
    filter_row(0, p);
    filter_row(1, p);
}

// The filtered colour of one image, turned into linear RGB clamped to [0, 1] (as the reference), then
// Hunt-adjusted CIELab.
fn filtered_lab(s: vec4f) -> vec3f {
    let ycc = vec3f(s.x, s.y, s.z + s.w);
    let rgb = clamp(xyz_to_linear_rgb(ycxcz_to_xyz(ycc)), vec3f(0.0), vec3f(1.0));
    return hunt(xyz_to_cielab(linear_rgb_to_xyz(rgb)));
}

// Edge and point strengths from the y-filtered (dx, ddx) and (dy, ddy): |∇| of the 1st and 2nd
// derivative filters.
fn features(d: vec4f) -> vec2f {
    return vec2f(sqrt(d.x * d.x + d.z * d.z), sqrt(d.y * d.y + d.w * d.w));
}

// HyAB^0.7 re-mapped so that [0, PCCMAX) covers [0, 0.95) and [PCCMAX, CMAX] the rest up to 1.
fn color_difference(reference: vec4f, test: vec4f) -> f32 {
    let d = pow0(hyab(filtered_lab(reference), filtered_lab(test)), GQC);
    if d < PCCMAX {
        return d * (GPT / PCCMAX);
    }
    return GPT + ((d - PCCMAX) / (CMAX - PCCMAX)) * (1.0 - GPT);
}

fn feature_difference(reference: vec4f, test: vec4f) -> f32 {
    let d = abs(features(reference) - features(test));
    // pow(v, 0.5) in the reference: sqrt is the same correctly rounded value.
    return sqrt(FEATURE_NORMALIZATION * max(d.x, d.y));
}

// The y-filtered values of one image at p and the pixel below it.
struct Filtered {
    spatial0: vec4f, // Y, Cx, Cz₁, Cz₂
    spatial1: vec4f,
    features0: vec4f, // dx, ddx, dy, ddy
    features1: vec4f,
}

fn filter_column(image: i32, p: vec2i) -> Filtered {
    let last = i32(u_flip.height) - 1;
    var out: Filtered;
    for (var k = -FILTER_RADIUS; k <= FILTER_RADIUS + 1; k++) {
        let q = vec2i(p.x, clamp(p.y + k, 0, last));
        let c = textureLoad(spatial_x, q, image, 0);
        out.spatial0 += weights[SPATIAL_CENTRE + k] * c;
        out.spatial1 += weights[SPATIAL_CENTRE + k - 1] * c;
        let f = textureLoad(feature_x, q, image, 0).xyzz; // dx, ddx, G, G
        out.features0 += weights[FEATURE_CENTRE + k].xxyz * f;
        out.features1 += weights[FEATURE_CENTRE + k - 1].xxyz * f;
    }
    return out;
}

// e = ΔE^(1 − ΔF) at one pixel; the error map starts at 0 (cleared) and each exposure replaces a pixel
// only where it is larger.
fn store_error(p: vec2i, reference_spatial: vec4f, test_spatial: vec4f, reference_features: vec4f,
               test_features: vec4f) {
    let color = color_difference(reference_spatial, test_spatial);
    let e = pow0(color, 1.0 - feature_difference(reference_features, test_features));
    let i = u32(p.y) * u_flip.width + u32(p.x);
    if e > error_map[i] {
        error_map[i] = e;
        exposure_map[i] = u_flip.exposure_index;
    }
}

// One invocation: pixels (x, 2y) and (x, 2y + 1).
@compute @workgroup_size(8, 8)
fn filter_y_main(@builtin(global_invocation_id) id: vec3u) {
    let p = vec2i(i32(id.x), i32(2u * id.y));
    if id.x >= u_flip.width || p.y >= i32(u_flip.height) {
        return;
    }
    let r = filter_column(0, p);
    let t = filter_column(1, p);
    store_error(p, r.spatial0, t.spatial0, r.features0, t.features0);
    if p.y + 1 < i32(u_flip.height) {
        store_error(p + vec2i(0, 1), r.spatial1, t.spatial1, r.features1, t.features1);
    }
}

var<workgroup> wg_sum: array<f32, REDUCE_GROUP>;
var<workgroup> wg_max: array<f32, REDUCE_GROUP>;
var<workgroup> wg_histogram: array<atomic<u32>, HISTOGRAM_BINS>;

// Tree reduction of wg_sum and wg_max within the workgroup; the result lands in element 0.
fn reduce_workgroup(lid: u32) {
    for (var stride = REDUCE_GROUP / 2u; stride > 0u; stride /= 2u) {
        workgroupBarrier();
        if lid < stride {
            wg_sum[lid] += wg_sum[lid + stride];
            wg_max[lid] = max(wg_max[lid], wg_max[lid + stride]);
        }
    }
    workgroupBarrier();
}

@compute @workgroup_size(REDUCE_GROUP)
fn reduce_main(@builtin(local_invocation_index) lid: u32, @builtin(workgroup_id) wid: vec3u) {
    if lid < HISTOGRAM_BINS {
        atomicStore(&wg_histogram[lid], 0u);
    }
    workgroupBarrier();
    let n = u_flip.width * u_flip.height;
    let start = wid.x * REDUCE_GROUP * REDUCE_PER_THREAD + lid;
    var s = 0.0;
    var m = 0.0;
    for (var k = 0u; k < REDUCE_PER_THREAD; k++) {
        let i = start + k * REDUCE_GROUP;
        if i < n {
            let e = error_map[i];
            s += e;
            m = max(m, e);
            // Bins of width 0.01 over [0, 1], 1.0 in the last, as the reference tool's histogram.
            atomicAdd(&wg_histogram[min(u32(e * f32(HISTOGRAM_BINS)), HISTOGRAM_BINS - 1u)], 1u);
        }
    }
    wg_sum[lid] = s;
    wg_max[lid] = m;
    reduce_workgroup(lid);
    if lid == 0u {
        partial_sums[wid.x] = wg_sum[0];
        atomicMax(&stats.max_bits, bitcast<u32>(wg_max[0]));
    }
    if lid < HISTOGRAM_BINS {
        atomicAdd(&stats.histogram[lid], atomicLoad(&wg_histogram[lid]));
    }
}

@compute @workgroup_size(REDUCE_GROUP)
fn reduce_final_main(@builtin(local_invocation_index) lid: u32) {
    var s = 0.0;
    for (var i = lid; i < arrayLength(&partial_sums); i += REDUCE_GROUP) {
        s += partial_sums[i];
    }
    wg_sum[lid] = s;
    wg_max[lid] = 0.0;
    reduce_workgroup(lid);
    if lid == 0u {
        stats.sum = wg_sum[0];
    }
}

@compute @workgroup_size(8, 8)
fn magma_main(@builtin(global_invocation_id) id: vec3u) {
    if !inside(id) {
        return;
    }
    let i = id.y * u_flip.width + id.x;
    // The reference's index: int(e·255 + 0.5) % 256.
    let c = magma[u32(error_map[i] * 255.0 + 0.5) % 256u].xyz;
    magma_out[i] = pack4x8unorm(vec4f(c, 1.0));
}

// HDR-FLIP's exposure range needs the reference's largest and median luminance: an exact selection in two
// histogram passes over the luminance's order-preserving 32-bit key — its high 16 bits, then, within the
// bin that holds the median (found by the host from the first histogram), its low 16 bits.
struct LuminanceParams {
    high: u32, // the high 16 bits of the median's key (second pass)
}

@group(0) @binding(15) var<storage, read_write> key_histogram: array<atomic<u32>, 65536>;
@group(0) @binding(16) var<storage, read_write> key_max: atomic<u32>;
@group(0) @binding(17) var<uniform> u_luminance: LuminanceParams;

// The float's bits, flipped so that unsigned order is the float order (negative values included).
fn order_key(v: f32) -> u32 {
    let bits = bitcast<u32>(v);
    return select(bits | 0x80000000u, ~bits, (bits & 0x80000000u) != 0u);
}

fn reference_key(id: vec3u) -> u32 {
    let c = textureLoad(input_images, vec2i(id.xy), 0, 0).xyz;
    return order_key(0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z);
}

@compute @workgroup_size(8, 8)
fn luminance_high_main(@builtin(global_invocation_id) id: vec3u) {
    if !inside(id) {
        return;
    }
    let key = reference_key(id);
    atomicAdd(&key_histogram[key >> 16u], 1u);
    atomicMax(&key_max, key);
}

@compute @workgroup_size(8, 8)
fn luminance_low_main(@builtin(global_invocation_id) id: vec3u) {
    if !inside(id) {
        return;
    }
    let key = reference_key(id);
    if key >> 16u == u_luminance.high {
        atomicAdd(&key_histogram[key & 0xffffu], 1u);
    }
}
