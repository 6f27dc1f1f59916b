// Colour spaces of ꟻLIP (Andersson et al., HPG 2020; the reference implementation's FLIP.h, v1.2+):
// sRGB → linear RGB → XYZ (D65) → YCxCz, its inverse, CIELab, the Hunt adjustment and HyAB.
//
// Every constant is the float32 value the reference computes in float32 arithmetic (10135552.0f /
// 24577794.0f and so on, printed with the shortest decimal that reads back to the same float32), so the
// matrices agree bit for bit; the expressions keep the reference's order of operations.

const RGB_TO_XYZ_0 = vec3f(0.41238657, 0.35759148, 0.18045048);
const RGB_TO_XYZ_1 = vec3f(0.21263683, 0.71518296, 0.0721802);
const RGB_TO_XYZ_2 = vec3f(0.019330619, 0.11919716, 0.9503726);
const XYZ_TO_RGB_0 = vec3f(3.241003275, -1.537398934, -0.498615861);
const XYZ_TO_RGB_1 = vec3f(-0.969224334, 1.875930071, 0.041554224);
const XYZ_TO_RGB_2 = vec3f(0.055639423, -0.204011202, 1.057148933);
const ILLUMINANT = vec3f(0.950428545, 1.0, 1.088900371);
const INV_ILLUMINANT = vec3f(1.052156925, 1.0, 0.918357670);
// CIELab's linear segment: delta = 6/29, delta³, 1 / (3·delta²), 4/29 (float32, as the reference).
const LAB_DELTA_CUBE = 0.008856452;
const LAB_FACTOR = 7.787036;
const LAB_TERM = 0.13793103;
const ONE_THIRD = 0.33333334;

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        return c / 12.92;
    }
    return pow((c + 0.055) / 1.055, 2.4);
}

// a·x + b·y + c·z summed left to right, as the reference's matrix rows.
fn row(a: vec3f, v: vec3f) -> f32 {
    return a.x * v.x + a.y * v.y + a.z * v.z;
}

fn linear_rgb_to_xyz(rgb: vec3f) -> vec3f {
    return vec3f(row(RGB_TO_XYZ_0, rgb), row(RGB_TO_XYZ_1, rgb), row(RGB_TO_XYZ_2, rgb));
}

fn xyz_to_linear_rgb(xyz: vec3f) -> vec3f {
    return vec3f(row(XYZ_TO_RGB_0, xyz), row(XYZ_TO_RGB_1, xyz), row(XYZ_TO_RGB_2, xyz));
}

fn xyz_to_ycxcz(xyz_in: vec3f) -> vec3f {
    let xyz = xyz_in * INV_ILLUMINANT;
    return vec3f(116.0 * xyz.y - 16.0, 500.0 * (xyz.x - xyz.y), 200.0 * (xyz.y - xyz.z));
}

fn ycxcz_to_xyz(ycc: vec3f) -> vec3f {
    let y = (ycc.x + 16.0) / 116.0;
    let cx = ycc.y / 500.0;
    let cz = ycc.z / 200.0;
    return vec3f(y + cx, y, y - cz) * ILLUMINANT;
}

fn lab_f(t: f32) -> f32 {
    if t > LAB_DELTA_CUBE {
        return pow(t, ONE_THIRD);
    }
    return LAB_FACTOR * t + LAB_TERM;
}

fn xyz_to_cielab(xyz_in: vec3f) -> vec3f {
    let xyz = xyz_in * INV_ILLUMINANT;
    let f = vec3f(lab_f(xyz.x), lab_f(xyz.y), lab_f(xyz.z));
    return vec3f(116.0 * f.y - 16.0, 500.0 * (f.x - f.y), 200.0 * (f.y - f.z));
}

// Hunt effect: chroma scales with lightness (0.01·L·C).
fn hunt(lab: vec3f) -> vec3f {
    return vec3f(lab.x, 0.01 * lab.x * lab.y, 0.01 * lab.x * lab.z);
}

// HyAB: city-block distance in lightness plus Euclidean distance in the chromatic plane.
fn hyab(a: vec3f, b: vec3f) -> f32 {
    let d = a - b;
    return abs(d.x) + sqrt(d.y * d.y + d.z * d.z);
}

// x^y for x ≥ 0, with 0^y = 0 for y > 0 as C's powf (pow() is exp2(y·log2 x) on GPUs: log2(0) = −inf).
fn pow0(x: f32, y: f32) -> f32 {
    return select(pow(x, y), 0.0, x <= 0.0);
}
