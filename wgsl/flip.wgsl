// ꟻLIP as compute passes (renderer/gpu/flip.py runs them; docs/flip.md explains the metric):
//   prepare_main   input → (sRGB decode | exposure + tone map) → clamp → YCxCz, reference and test
//   filter_x_main  the separable filters along x: contrast sensitivity (Y, Cx, and Cz as two Gaussians)
//                  and the feature detectors (Gaussian, its 1st and 2nd derivative)
//   filter_y_main  the same along y, then colour difference (clamp to linear RGB, CIELab, Hunt, HyAB,
//                  re-mapped to [0, 1]), feature difference (edges, points) and the ꟻLIP error
//                  e = ΔE^(1 − ΔF); an HDR evaluation keeps the largest error over its exposures
//   reduce_main, reduce_final_main   the sum (for the mean), the maximum and a 100-bin histogram
//   magma_main     the error map in the magma colour map, as the reference draws it
// Reference and test share each dispatch: a buffer of 2·N texels holds the reference in [0, N), the test
// in [N, 2N). Image borders are clamped (the reference's Min(Max(0, x + i), w − 1)).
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

@group(0) @binding(0) var<uniform> u_flip: FlipParams;
@group(0) @binding(1) var<storage, read> reference_in: array<vec4f>;
@group(0) @binding(2) var<storage, read> test_in: array<vec4f>;
@group(0) @binding(3) var<storage, read_write> ycxcz: array<vec4f>;
@group(0) @binding(4) var<storage, read> spatial_weights: array<vec4f>; // Y, Cx, Cz₁, Cz₂
@group(0) @binding(5) var<storage, read> feature_weights: array<vec4f>; // G, G', G'', 0
@group(0) @binding(6) var<storage, read_write> spatial_x: array<vec4f>;
@group(0) @binding(7) var<storage, read_write> feature_x: array<vec4f>;
@group(0) @binding(8) var<storage, read_write> error_map: array<f32>;
@group(0) @binding(9) var<storage, read_write> exposure_map: array<f32>;
@group(0) @binding(10) var<storage, read_write> partial_sums: array<f32>;
@group(0) @binding(11) var<storage, read_write> stats: FlipStats;
@group(0) @binding(12) var<storage, read_write> magma_out: array<u32>;
@group(0) @binding(13) var<uniform> magma: array<vec4f, 256>;

fn pixel_count() -> u32 {
    return u_flip.width * u_flip.height;
}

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

@compute @workgroup_size(8, 8)
fn prepare_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u_flip.width || id.y >= u_flip.height {
        return;
    }
    let i = id.y * u_flip.width + id.x;
    let n = pixel_count();
    ycxcz[i] = vec4f(xyz_to_ycxcz(linear_rgb_to_xyz(to_ldr_linear(reference_in[i]))), 0.0);
    ycxcz[n + i] = vec4f(xyz_to_ycxcz(linear_rgb_to_xyz(to_ldr_linear(test_in[i]))), 0.0);
}

// Along x for one image (base 0: reference, N: test): the CSF filter of Y and Cx, the two Gaussians of Cz,
// and the feature filters of Y normalised to [0, 1] — each summed from −r to r, as the reference.
fn filter_row(base: u32, x: i32, y: u32) {
    let w = i32(u_flip.width);
    let row = base + y * u_flip.width;
    var s = vec4f(0.0);
    for (var k = -SPATIAL_RADIUS; k <= SPATIAL_RADIUS; k++) {
        let c = ycxcz[row + u32(clamp(x + k, 0, w - 1))];
        let wt = spatial_weights[k + SPATIAL_RADIUS];
        s += vec4f(wt.x * c.x, wt.y * c.y, wt.z * c.z, wt.w * c.z);
    }
    var dx = 0.0;
    var ddx = 0.0;
    var g = 0.0;
    for (var k = -FEATURE_RADIUS; k <= FEATURE_RADIUS; k++) {
        let luma = ycxcz[row + u32(clamp(x + k, 0, w - 1))].x * ONE_OVER_116 + SIXTEEN_OVER_116;
        let wt = feature_weights[k + FEATURE_RADIUS];
        dx += wt.y * luma;
        ddx += wt.z * luma;
        g += wt.x * luma;
    }
    let i = row + u32(x);
    spatial_x[i] = s;
    feature_x[i] = vec4f(dx, ddx, g, 0.0);
}

@compute @workgroup_size(8, 8)
fn filter_x_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u_flip.width || id.y >= u_flip.height {
        return;
    }
    filter_row(0u, i32(id.x), id.y);
    filter_row(pixel_count(), i32(id.x), id.y);
}

// The filtered colour of one image at (x, y), turned into Hunt-adjusted CIELab (clamped in linear RGB
// first, as the reference).
fn filtered_lab(base: u32, x: u32, y: i32) -> vec3f {
    let h = i32(u_flip.height);
    var s = vec4f(0.0);
    for (var k = -SPATIAL_RADIUS; k <= SPATIAL_RADIUS; k++) {
        let c = spatial_x[base + u32(clamp(y + k, 0, h - 1)) * u_flip.width + x];
        s += spatial_weights[k + SPATIAL_RADIUS] * c;
    }
    let ycc = vec3f(s.x, s.y, s.z + s.w);
    let rgb = clamp(xyz_to_linear_rgb(ycxcz_to_xyz(ycc)), vec3f(0.0), vec3f(1.0));
    return hunt(xyz_to_cielab(linear_rgb_to_xyz(rgb)));
}

// Edge and point strengths of one image at (x, y): |∇| of the 1st and 2nd derivative filters.
fn features(base: u32, x: u32, y: i32) -> vec2f {
    let h = i32(u_flip.height);
    var dx = 0.0;
    var ddx = 0.0;
    var dy = 0.0;
    var ddy = 0.0;
    for (var k = -FEATURE_RADIUS; k <= FEATURE_RADIUS; k++) {
        let f = feature_x[base + u32(clamp(y + k, 0, h - 1)) * u_flip.width + x];
        let wt = feature_weights[k + FEATURE_RADIUS];
        dx += wt.x * f.x;
        ddx += wt.x * f.y;
        dy += wt.y * f.z;
        ddy += wt.z * f.z;
    }
    return vec2f(sqrt(dx * dx + dy * dy), sqrt(ddx * ddx + ddy * ddy));
}

// HyAB^0.7 re-mapped so that [0, PCCMAX) covers [0, 0.95) and [PCCMAX, CMAX] the rest up to 1.
fn color_difference(x: u32, y: i32) -> f32 {
    let d = pow0(hyab(filtered_lab(0u, x, y), filtered_lab(pixel_count(), x, y)), GQC);
    if d < PCCMAX {
        return d * (GPT / PCCMAX);
    }
    return GPT + ((d - PCCMAX) / (CMAX - PCCMAX)) * (1.0 - GPT);
}

fn feature_difference(x: u32, y: i32) -> f32 {
    let r = features(0u, x, y);
    let t = features(pixel_count(), x, y);
    let d = abs(r - t);
    // pow(v, 0.5) in the reference: sqrt is the same correctly rounded value.
    return sqrt(FEATURE_NORMALIZATION * max(d.x, d.y));
}

@compute @workgroup_size(8, 8)
fn filter_y_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u_flip.width || id.y >= u_flip.height {
        return;
    }
    let e = pow0(color_difference(id.x, i32(id.y)), 1.0 - feature_difference(id.x, i32(id.y)));
    let i = id.y * u_flip.width + id.x;
    // The error map starts at 0 (cleared); each exposure replaces a pixel only where it is larger.
    if e > error_map[i] {
        error_map[i] = e;
        exposure_map[i] = u_flip.exposure_index;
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
    let n = pixel_count();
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
    if id.x >= u_flip.width || id.y >= u_flip.height {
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

@group(0) @binding(14) var<storage, read_write> key_histogram: array<atomic<u32>, 65536>;
@group(0) @binding(15) var<storage, read_write> key_max: atomic<u32>;
@group(0) @binding(16) var<uniform> u_luminance: LuminanceParams;

// The float's bits, flipped so that unsigned order is the float order (negative values included).
fn order_key(v: f32) -> u32 {
    let bits = bitcast<u32>(v);
    return select(bits | 0x80000000u, ~bits, (bits & 0x80000000u) != 0u);
}

fn reference_key(id: vec3u) -> u32 {
    let c = reference_in[id.y * u_flip.width + id.x].xyz;
    return order_key(0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z);
}

@compute @workgroup_size(8, 8)
fn luminance_high_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u_flip.width || id.y >= u_flip.height {
        return;
    }
    let key = reference_key(id);
    atomicAdd(&key_histogram[key >> 16u], 1u);
    atomicMax(&key_max, key);
}

@compute @workgroup_size(8, 8)
fn luminance_low_main(@builtin(global_invocation_id) id: vec3u) {
    if id.x >= u_flip.width || id.y >= u_flip.height {
        return;
    }
    let key = reference_key(id);
    if key >> 16u == u_luminance.high {
        atomicAdd(&key_histogram[key & 0xffffu], 1u);
    }
}
