// The one local illumination model, used unchanged by flat, Gouraud and Phong; only where it is
// evaluated differs. It is also written out in the README and mirrored in renderer/oracle/reference.py:
//
//   colour = ke + Ia·ka + Σ fatt·Is·( kd·max(N·L, 0) + ks·max(N·H, 0)^n · [N·L > 0] )
//   V = normalize(E − P), H = normalize(L + V)
//   point light:       L = normalize(Lp − P), fatt = min(1, 1 / (c0 + c1·d + c2·d²)), d = |Lp − P|
//   directional light: L = −normalize(D), fatt = 1
//
// The gate [N·L > 0] keeps highlights off the unlit side: a deliberate refinement of the course formula.
//
// A texture T multiplies ka and kd only, so textured models need the equation as two colours (README,
// "Textures"): colour = T · modulated + added, where
//   modulated = Ia·ka + Σ fatt·Is·kd·max(N·L, 0)                 (what T multiplies)
//   added     = ke + Σ fatt·Is·ks·max(N·H, 0)^n · [N·L > 0]      (what it does not)
// lighting_terms() returns both, and the untextured sum in the order untextured pipelines have always
// added it (the unused parts are dead code there, so untextured images stay bit-identical).
#include <bindings>

// True when no component is NaN or ±Inf. `x != x` cannot be used: naga emits an ordered compare, which
// is false for NaN; the exponent bits of the float say it directly.
fn all_finite(v: vec3f) -> bool {
    let exponent = bitcast<vec3u>(v) & vec3u(0x7f800000u);
    return all(exponent != vec3u(0x7f800000u));
}

// normalize() of a zero vector is NaN at run time on lavapipe, and overflows to zero above |v| ≈ 1e19;
// dividing by the largest component first avoids both, and undefined directions (zero, NaN, Inf) get a
// stated fallback.
fn safe_normalize(v: vec3f, fallback: vec3f) -> vec3f {
    let m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    if !all_finite(v) || !(m > 0.0) {
        return fallback;
    }
    return normalize(v / m);
}

// Where every input is already finite — the fragment stage of Phong, whose inputs its vertex stage made
// finite (positions are validated at load, undefined vertex normals became zero) — the exponent-bit
// tests are dead weight: FINITE_INPUTS drops them. Vectors of any length (V, L) still divide by their
// largest component (|v|² overflows above ≈ 1e19 and underflows below ≈ 1e-19); vectors no longer than 2
// (the interpolated normal, L + V) need only their zero case. Measured: 0.88 of the full version's
// Phong frame at 1,280 triangles, 512² (`shade bench speed`'s workload, the two alternated).
override FINITE_INPUTS: bool = false;

// Set per node where the renderer has bounded every V and L its fragments meet to lengths between 1e-11
// and 1e11, from the node's bounding sphere, the eye, the near plane and the lights
// (renderer/shading/specialize.py, reach_constants): |v|² is then a normal float, so v/|v| needs neither
// the division by the largest component nor the zero test. It rounds differently from the prescaled
// path in the last bits (docs/floor-vs-moderngl.md: the measured difference against the float64 oracle).
override BOUNDED_REACH: bool = false;

// safe_normalize() of a v known to be finite: the same value, without the exponent-bit tests.
fn finite_normalize(v: vec3f, fallback: vec3f) -> vec3f {
    let m = max(max(abs(v.x), abs(v.y)), abs(v.z));
    return select(fallback, normalize(v / m), m > 0.0);
}

// A unit vector along v, or fallback where v is zero (or, without FINITE_INPUTS, not finite).
fn unit(v: vec3f, fallback: vec3f) -> vec3f {
    if !FINITE_INPUTS {
        return safe_normalize(v, fallback);
    }
    if BOUNDED_REACH {
        return v * inverseSqrt(dot(v, v));
    }
    return finite_normalize(v, fallback);
}

// Set per node where every world-space vertex normal is finite: its mesh's float32 normals are, and
// the normal matrix is too small to overflow them (renderer/shading/specialize.py, vertex_constants).
override FINITE_NORMALS: bool = false;

// A vertex's unit world-space normal, zero where it is undefined (zero, NaN): it then adds nothing to
// the interpolation of the normals.
fn unit_vertex_normal(normal: vec3f) -> vec3f {
    let n = world_normal(normal);
    if FINITE_NORMALS {
        return finite_normalize(n, vec3f(0.0));
    }
    return safe_normalize(n, vec3f(0.0));
}

// The same for |v| ≤ 2: |v|² cannot overflow, and below 1e-30 (|v| < 1e-15) the direction is noise.
fn unit_short(v: vec3f, fallback: vec3f) -> vec3f {
    if !FINITE_INPUTS {
        return safe_normalize(v, fallback);
    }
    let length2 = dot(v, v);
    return select(fallback, v * inverseSqrt(length2), length2 > 1e-30);
}

// What a scene does not need is switched off per pipeline with override constants (the renderer passes
// the same values to the vertex and the fragment stage). Each default keeps the full equation, so a
// pipeline built without constants computes everything; the terms left out are exactly zero or one in
// the scenes that switch them off, so the image is the same.
override HAS_EMISSIVE: bool = true;  // false: ke = 0 for this node
override HAS_SPECULAR: bool = true;  // false: ks = 0 for this node
override HAS_ATTENUATION: bool = true;  // false: every point light has (c0, c1, c2) = (1, 0, 0)
override HAS_POINT_LIGHTS: bool = true;
override HAS_DIRECTIONAL_LIGHTS: bool = true;
override LIGHT_COUNT: u32 = 0u;  // > 0: a fixed loop bound the compiler can unroll; 0: read u_lights
override WHITE_LIGHTS: bool = false;  // true: every light's Is is exactly (1, 1, 1): fatt·Is = fatt
override POSITIVE_SHININESS: bool = false;  // true: n > 0 for this node, so no 0⁰ case
// Uniform components not read where their values are known (each one a fragment stage reads is a
// per-lane gather on llvmpipe): the same values, so the same image.
override UNIT_AMBIENT: bool = false;  // true: ka is exactly (1, 1, 1) for this node: Ia·ka = Ia
override GREY_AMBIENT: bool = false;  // true: Ia's three components are equal
override GREY_SPECULAR: bool = false;  // true: ks's three components are equal for this node

fn ambient_light() -> vec3f {
    if GREY_AMBIENT {
        return vec3f(u_lights.ambient.r);
    }
    return u_lights.ambient.rgb;
}

fn specular_colour() -> vec3f {
    if GREY_SPECULAR {
        return vec3f(u_material.specular.r);
    }
    return u_material.specular.rgb;
}

struct Lit {
    modulated: vec3f,  // Ia·ka + Σ fatt·Is·kd·max(N·L, 0)
    added: vec3f,  // ke + Σ fatt·Is·ks·spec
    total: vec3f,  // modulated + added, summed as ke + Ia·ka + Σ fatt·Is·(kd·max(N·L, 0) + ks·spec)
}

// What a fragment writes. Float targets keep NaN as NaN and alpha = coverage (1). An 8-bit display target
// cannot hold NaN (it would quietly become 0), so display pipelines set FINITE_ALPHA: alpha is 0 where the
// colour is not finite, over a background of alpha 1, and the readback can still refuse such an image.
override FINITE_ALPHA: bool = false;

fn fragment_output(colour: vec3f) -> vec4f {
    if FINITE_ALPHA {
        return vec4f(colour, select(0.0, 1.0, all_finite(colour)));
    }
    return vec4f(colour, 1.0);
}

// p: position in the shader's space (eye-relative: eye() is the origin); n_in: a normal of any
// length (at most 1 with FINITE_INPUTS: an interpolation of unit or zero vertex normals), or zero where
// it is undefined.
fn lighting_terms(p: vec3f, n_in: vec3f) -> Lit {
    let v = unit(eye() - p, vec3f(0.0, 0.0, 1.0));
    let n = unit_short(n_in, v);  // an undefined normal faces the viewer
    var colour = ambient_light();
    if !UNIT_AMBIENT {
        colour *= u_material.ambient.rgb;
    }
    var modulated = colour;
    var added = vec3f(0.0);
    if HAS_EMISSIVE {
        colour = u_material.emissive.rgb + colour;
        added = u_material.emissive.rgb;
    }
    var count = LIGHT_COUNT;
    if LIGHT_COUNT == 0u {
        count = min(u32(u_lights.ambient.w), MAX_LIGHTS);
    }
    let shininess = u_material.specular.w;
    for (var i = 0u; i < count; i++) {
        let light = u_lights.lights[i];
        var is_point = HAS_POINT_LIGHTS;
        if HAS_POINT_LIGHTS && HAS_DIRECTIONAL_LIGHTS {
            is_point = light.position_or_direction.w > 0.5;
        }
        var l: vec3f;
        var fatt = 1.0;
        if is_point {
            let to_light = light.position_or_direction.xyz - p;
            l = unit(to_light, n);  // a light exactly at the point shines head-on
            if HAS_ATTENUATION {
                let d = length(to_light);
                let c = light.attenuation.xyz;
                fatt = min(1.0, 1.0 / (c.x + c.y * d + c.z * d * d));  // 1/0 = inf → 1
            }
        } else {
            l = -unit(light.position_or_direction.xyz, -n);
        }
        let n_dot_l = dot(n, l);
        let diffuse = u_material.diffuse.rgb * max(n_dot_l, 0.0);
        var reflected = diffuse;
        var specular_part = vec3f(0.0);
        if HAS_SPECULAR && n_dot_l > 0.0 {
            let h = unit_short(l + v, n);  // L = −V: H undefined, take N
            var specular = pow(max(dot(n, h), 0.0), shininess);
            if !POSITIVE_SHININESS {
                specular = select(specular, 1.0, shininess == 0.0);  // 0⁰ is 1 (pow(0, 0) is 0 on lavapipe)
            }
            specular_part = specular_colour() * specular;
            reflected += specular_part;
        }
        var intensity = vec3f(fatt);
        if !WHITE_LIGHTS {
            intensity *= light.color.rgb;
        }
        colour += intensity * reflected;
        modulated += intensity * diffuse;
        added += intensity * specular_part;
    }
    return Lit(modulated, added, colour);
}

// The untextured equation: one colour.
fn lighting(p: vec3f, n_in: vec3f) -> vec3f {
    return lighting_terms(p, n_in).total;
}
