// The course's scanline rasterizer (the Gouraud slide "Interpolarea liniară a culorilor"), in compute:
// one invocation per triangle sets up the edge constants, walks the scanlines between its vertices and
// fills each span between P and Q from left to right. Every value the slide interpolates (colour for
// Gouraud, position and normal for Phong, and depth for all) follows the same steps:
//
//   vertices sorted by y: 1 top, 2 middle, 3 bottom; the long edge 1–3 carries Q, the short edges 1–2
//   (rows above vertex 2) and 2–3 (rows below) carry P, so every span lies between P and Q;
//   C12 = (I2 − I1) / (y2 − y1), C13 = (I3 − I1) / (y3 − y1) (and C23 below vertex 2), per triangle;
//   per scanline y_r: I_P = I1 + (y_r − y1)·C12, I_Q = I1 + (y_r − y1)·C13, C_PQ = (I_Q − I_P) / (x_Q − x_P);
//   per pixel x_M:    I_M = I_P + (x_M − x_P)·C_PQ.
//
// INCREMENTAL (the slide's "calcul incremental"): the first row of each edge and the first pixel of each
// span are evaluated as above, then I_P += C12, I_Q += C13, x_P += dx12, x_Q += dx13 per row and
// I_M += C_PQ per pixel, so float32 rounding accumulates along the walk. Otherwise every row and pixel is
// evaluated from the constants directly.
//
// Conventions, as the hardware path: pixel centres at +0.5, row 0 at the top; vertices snapped to a
// 1/SUBPIXEL pixel grid (llvmpipe's 8 bits); the top-left fill rule: a centre exactly on a left or top
// edge is inside, on a right or bottom edge outside (rows ceil(y1 − ½) .. ceil(y3 − ½) − 1, pixels
// ceil(x_left − ½) .. ceil(x_right − ½) − 1). Reversed Z: larger depth is nearer. Triangles are clipped
// against the near plane here; the far plane is a per-pixel test (depth is affine in screen space).
//
// Three passes over the same walk (one shader, the pass a uniform, so each pass computes the same depth
// bits): 0 keeps the nearest depth per pixel (atomicMax on the float's bits: non-negative floats order
// as their bits), 1 elects the first-drawn triangle among those at that depth (the hardware's strict
// `greater` test keeps the first), 2 lets that triangle write its colour. A present pass copies the
// buffers into the frame's target.
//
// One dispatch per pass for a whole batch: the nodes of a frame drawn with the same pipeline (model and
// override constants). Their vertices and indices lie end to end in one buffer (indices rebased), their
// Model and Material blocks in `instances` (group 1, the instanced draws' Instance blocks, loaded into
// u_model and u_material as instance_bindings.wgsl does: this module is built without node_bindings), and
// `nodes` says where each node's vertices and triangles start, the key of its first triangle and its cull
// mode; an invocation finds its node by binary search there.
//
// TRACE (the demo's stepping view): the colour pass also records one triangle's walk — its setup, each
// scanline's P, Q and C_PQ, each pixel's I_M and the colour written — into `trace`, so what the view shows
// are the values this shader computed (u_view.pass_index.y = that triangle's key + 1; only the first part
// of a triangle the near plane cut is recorded). Layout (vec4f): TRACE_HEADER setup slots, 4 per row, then
// 2 per pixel (renderer/gpu/scanline_trace.py reads it).
#include <uniforms>
#include <instance_uniforms>
#include <scanline_uniforms>

@group(1) @binding(0) var<storage, read> instances: array<Instance>;
// Per node of the batch: (first vertex, first triangle, key of its first triangle, cull mode), then one
// entry past the last node (the totals). A uniform block (64 KiB, WebGPU's default binding limit): as a
// storage array it made lavapipe crash with two batches in a frame; a batch has at most 4,095 nodes
// (renderer/gpu/scanline_batches.py: MAX_NODES).
@group(1) @binding(1) var<uniform> nodes: array<vec4u, 4096>;
var<private> u_model: Model;
var<private> u_material: Material;

#include <outputs>

override MODEL: u32 = 1u;  // 0 flat, 1 Gouraud, 2 Phong (renderer/gpu/scanline.py: MODEL_CONSTANT)
override INCREMENTAL: bool = true;  // I += C along the walk, or each value from the constants
override OUTPUTS: bool = false;  // the colour pass also writes the normal and view depth
override SUBPIXEL: f32 = 256.0;  // vertex positions snapped to 1/SUBPIXEL pixel
override STRIDE: u32 = 6u;  // floats per mesh vertex: 6 smooth (position, normal), 9 flat (+ centroid)
override TRACE: bool = false;  // record the traced triangle's walk in `trace`

const FLAT: u32 = 0u;
const GOURAUD: u32 = 1u;

// What the vertex pass leaves per vertex for the triangle passes.
struct Shaded {
    clip: vec4f,
    colour: vec4f,  // rgb: the vertex's (flat: its triangle's) colour; w: view depth
    position: vec4f,  // xyz: eye-relative position
    normal: vec4f,  // xyz: unit normal (flat: the face normal lighting used)
}

@group(2) @binding(0) var<uniform> u_raster: Raster;
// The batch's vertices (float32 bits) and then its indices, in one buffer: eight storage buffers per stage
// in all, WebGPU's default limit. u_raster.counts.w: the word where the indices start.
@group(2) @binding(1) var<storage, read> mesh: array<u32>;
@group(2) @binding(2) var<storage, read_write> shaded: array<Shaded>;

@group(3) @binding(0) var<uniform> u_view: View;
@group(3) @binding(1) var<storage, read_write> depth_bits: array<atomic<u32>>;
@group(3) @binding(2) var<storage, read_write> owner: array<atomic<u32>>;  // ~key of the winner, 0 none
@group(3) @binding(3) var<storage, read_write> colour_out: array<vec4f>;  // rgb, w: node index
@group(3) @binding(4) var<storage, read_write> extra_out: array<vec4f>;  // xyz: normal, w: view depth
@group(3) @binding(5) var<storage, read_write> trace: array<vec4f>;  // TRACE: one triangle's walk

const TRACE_HEADER: u32 = 16u;
var<private> tracing: bool;  // this invocation walks the traced triangle in the colour pass

fn invocation(gid: vec3u, groups: vec3u) -> u32 {
    return gid.x + gid.y * groups.x * 64u;  // 2-D dispatches past 65,535 workgroups
}

// The batch's node holding vertex (lane 0) or triangle (lane 1) `i`: the last whose first is ≤ i (nodes
// with nothing in that lane share their first with the next one, so they are passed over).
fn node_of(i: u32, lane: u32) -> u32 {
    var lo = 0u;
    var hi = u_raster.counts.x;  // nodes[hi]: the totals
    while hi - lo > 1u {
        let mid = (lo + hi) / 2u;
        if nodes[mid][lane] <= i {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    u_model = instances[lo].model;
    u_material = instances[lo].material;
    return lo;
}

fn mesh_index(j: u32) -> u32 {
    return mesh[u_raster.counts.w + j];
}

fn mesh_vec3(i: u32, offset: u32) -> vec3f {
    let k = i * STRIDE + offset;
    return bitcast<vec3f>(vec3u(mesh[k], mesh[k + 1u], mesh[k + 2u]));
}

// The vertex stage of the model's hardware pipeline, once per vertex.
@compute @workgroup_size(64)
fn cs_vertex(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let i = invocation(gid, groups);
    if i >= u_raster.counts.z {
        return;
    }
    node_of(i, 0u);
    let p = rel_position(mesh_vec3(i, 0u));
    var out: Shaded;
    out.clip = u_camera.clip_from_rel * vec4f(p, 1.0);
    out.position = vec4f(p, 0.0);
    if MODEL == FLAT {
        // flat.wgsl: the provoking vertex carries its triangle's centroid and face normal.
        let centroid = rel_position(mesh_vec3(i, 3u));
        let n = world_normal(mesh_vec3(i, 6u));
        out.colour = vec4f(lighting(centroid, n), view_depth(p));
        out.normal = vec4f(shading_normal(centroid, n), 0.0);
    } else {
        let n = world_normal(mesh_vec3(i, 3u));
        out.normal = vec4f(safe_normalize(n, vec3f(0.0)), 0.0);  // an undefined normal adds nothing
        out.colour = vec4f(0.0, 0.0, 0.0, view_depth(p));
        if MODEL == GOURAUD {
            out.colour = vec4f(lighting(p, n), view_depth(p));
        }
    }
    shaded[i] = out;
}

// The values the walk interpolates, as four lanes: a = (NDC depth, 1/w, view depth/w, 0), b = colour,
// c = position, e = normal. The view depth output is perspective-correct ((depth/w) / (1/w)); the rest
// is interpolated in screen space, as the slide does.
struct Lanes {
    a: vec4f,
    b: vec4f,
    c: vec4f,
    e: vec4f,
}

fn sub(x: Lanes, y: Lanes) -> Lanes {
    return Lanes(x.a - y.a, x.b - y.b, x.c - y.c, x.e - y.e);
}

fn add(x: Lanes, y: Lanes) -> Lanes {
    return Lanes(x.a + y.a, x.b + y.b, x.c + y.c, x.e + y.e);
}

fn scale(x: Lanes, s: f32) -> Lanes {
    return Lanes(x.a * s, x.b * s, x.c * s, x.e * s);
}

// x + t·c: one value at a distance t along an edge or span from the constants.
fn along(x: Lanes, t: f32, c: Lanes) -> Lanes {
    return add(x, scale(c, t));
}

// The lane the model interpolates, as the trace records it: Gouraud's (and flat's) colour, Phong's normal.
fn traced(x: Lanes) -> vec3f {
    return select(x.b.xyz, x.e.xyz, MODEL != FLAT && MODEL != GOURAUD);
}

fn trace_pixel_slot(pixel: u32) -> u32 {
    return TRACE_HEADER + 4u * u32(u_view.viewport.w) + 2u * pixel;
}

// A corner before projection (clip space), as the vertex pass left it or as clipping made it.
struct Corner {
    clip: vec4f,
    colour: vec3f,
    position: vec3f,
    normal: vec3f,
    depth: f32,
}

fn corner(index: u32) -> Corner {
    let s = shaded[mesh_index(index)];
    return Corner(s.clip, s.colour.xyz, s.position.xyz, s.normal.xyz, s.colour.w);
}

// ≥ 0 on the visible side of the near plane (reversed Z: NDC depth ≤ 1, z ≤ w).
fn near_distance(c: Corner) -> f32 {
    return c.clip.w - c.clip.z;
}

// Where edge p→q meets the near plane. The screen-space values go on as screen-space interpolation along
// the edge (A·w interpolated in clip space, divided by w: gouraud.wgsl's linear variant, which the
// hardware's clipper gets the same way); the view depth is the point's own.
fn cut(p: Corner, q: Corner) -> Corner {
    let t = near_distance(p) / (near_distance(p) - near_distance(q));
    let clip = mix(p.clip, q.clip, t);
    let wp = p.clip.w;
    let wq = q.clip.w;
    return Corner(
        clip,
        mix(p.colour * wp, q.colour * wq, t) / clip.w,
        mix(p.position * wp, q.position * wq, t) / clip.w,
        mix(p.normal * wp, q.normal * wq, t) / clip.w,
        mix(p.depth, q.depth, t),
    );
}

struct Vertex {
    xy: vec2f,  // target pixels relative to the viewport: where the values are
    grid: vec2f,  // the same snapped to the sub-pixel grid: what decides coverage
    v: Lanes,
}

fn project(c: Corner) -> Vertex {
    let inv_w = 1.0 / c.clip.w;
    let ndc = c.clip.xyz * inv_w;
    let half_size = 0.5 * u_view.viewport.zw;
    let xy = vec2f(ndc.x * half_size.x + half_size.x, half_size.y - ndc.y * half_size.y);
    let lanes = Lanes(
        vec4f(ndc.z, inv_w, c.depth * inv_w, 0.0),
        vec4f(c.colour, 0.0),
        vec4f(c.position, 0.0),
        vec4f(c.normal, 0.0),
    );
    return Vertex(xy, round(xy * SUBPIXEL) / SUBPIXEL, lanes);
}

// Per triangle: its key (draw order) and what flat shading gives every pixel of it.
struct Triangle {
    key: u32,
    colour: vec3f,
    normal: vec3f,
}

// One covered pixel centre, in the pass the frame is in.
fn fragment(pixel: u32, m: Lanes, tri: Triangle) {
    let z = min(m.a.x, 1.0);  // the hardware clamps depth to the viewport's [0, 1]
    if !(z >= 0.0) {
        return;  // beyond the far plane (the hardware clips there), or not a number
    }
    let bits = bitcast<u32>(z);
    let pass_index = u_view.pass_index.x;
    if pass_index == 0u {
        atomicMax(&depth_bits[pixel], bits);
    } else if pass_index == 1u {
        if atomicLoad(&depth_bits[pixel]) == bits {
            atomicMax(&owner[pixel], ~tri.key);  // the smallest key: the first drawn wins a tie
        }
    } else if atomicLoad(&owner[pixel]) == ~tri.key {
        var colour = tri.colour;
        var normal = tri.normal;
        if MODEL == GOURAUD {
            colour = m.b.xyz;
        } else if MODEL != FLAT {
            // Phong: the interpolated normal renormalised and the equation evaluated per pixel.
            colour = lighting(m.c.xyz, m.e.xyz);
        }
        colour_out[pixel] = vec4f(colour, u_model.translation_low.w);
        if TRACE && tracing {
            trace[trace_pixel_slot(pixel) + 1u] = vec4f(colour, 1.0);  // what this pixel shows
        }
        if OUTPUTS {
            if MODEL != FLAT {
                normal = shading_normal(m.c.xyz, m.e.xyz);
            }
            extra_out[pixel] = vec4f(normal, m.a.z / m.a.y);
        }
    }
}

// A point of an edge on the current scanline: x where the values are, g on the snapped edge, I.
struct EdgePoint {
    x: f32,
    g: f32,
    i: Lanes,
}

// An edge from vertex s: its slopes dx/dy (true and snapped) and constants C = dI/dy.
struct Edge {
    s: Vertex,
    dx: f32,
    dg: f32,
    c: Lanes,
}

// dI/dy along a → b; zero where the edge has no height (its rows then come from the other edge's).
fn edge(a: Vertex, b: Vertex) -> Edge {
    let dy = b.xy.y - a.xy.y;
    let dg = b.grid.y - a.grid.y;
    let k = select(0.0, 1.0 / dy, dy > 0.0);
    return Edge(a, (b.xy.x - a.xy.x) * k, select(0.0, (b.grid.x - a.grid.x) / dg, dg > 0.0), scale(sub(b.v, a.v), k));
}

// The edge's point on the scanline through y, from the constants (I_P = I_1 + (y − y_1)·C_12).
fn on_edge(e: Edge, y: f32) -> EdgePoint {
    let t = y - e.s.xy.y;
    return EdgePoint(e.s.xy.x + t * e.dx, e.s.grid.x + (y - e.s.grid.y) * e.dg, along(e.s.v, t, e.c));
}

// The next scanline's point: the slide's I_P' = I_P + C_12.
fn step(p: EdgePoint, e: Edge) -> EdgePoint {
    return EdgePoint(p.x + e.dx, p.g + e.dg, add(p.i, e.c));
}

// One span: pixel centres x_M = x + ½ from ceil(g_left − ½) to ceil(g_right − ½) − 1 on row `row`, with
// I_M = I_P + (x_M − x_P)·C_PQ, C_PQ = (I_Q − I_P) / (x_Q − x_P).
fn span(row: u32, p: EdgePoint, q: EdgePoint, p_left: bool, tri: Triangle) {
    let width = u_view.viewport.z;
    let left = select(q.g, p.g, p_left);
    let right = select(p.g, q.g, p_left);
    let first_x = clamp(ceil(left - 0.5), 0.0, width);
    let last_x = clamp(ceil(right - 0.5), 0.0, width);
    let dx = q.x - p.x;
    let c_pq = scale(sub(q.i, p.i), select(0.0, 1.0 / dx, dx != 0.0));
    if TRACE && tracing {
        let slot = TRACE_HEADER + 4u * row;
        trace[slot] = vec4f(p.x, q.x, p.g, q.g);
        trace[slot + 1u] = vec4f(traced(p.i), first_x);
        trace[slot + 2u] = vec4f(traced(q.i), last_x);
        trace[slot + 3u] = vec4f(traced(c_pq), 1.0);  // w: the row was walked
    }
    if !(first_x < last_x) {
        return;
    }
    var m = along(p.i, first_x + 0.5 - p.x, c_pq);
    let base = row * u32(width);
    for (var x = u32(first_x); x < u32(last_x); x++) {
        if !INCREMENTAL {
            m = along(p.i, f32(x) + 0.5 - p.x, c_pq);
        }
        if TRACE && tracing {
            trace[trace_pixel_slot(base + x)] = vec4f(traced(m), 1.0);  // I_M, walked
        }
        fragment(base + x, m, tri);
        if INCREMENTAL {
            m = add(m, c_pq);  // I_M' = I_M + C_PQ
        }
    }
}

// The rows [row_from, row_to) with P on `short` and Q on `long`; returns Q after the last row, where the
// incremental walk goes on below vertex 2.
fn half_rows(row_from: f32, row_to: f32, short: Edge, long: Edge, q_in: EdgePoint, p_left: bool, tri: Triangle)
    -> EdgePoint {
    var q = q_in;
    if !(row_from < row_to) {
        return q;
    }
    var p = on_edge(short, row_from + 0.5);
    for (var row = u32(row_from); row < u32(row_to); row++) {
        if !INCREMENTAL {
            let y = f32(row) + 0.5;
            p = on_edge(short, y);
            q = on_edge(long, y);
        }
        span(row, p, q, p_left, tri);
        if INCREMENTAL {
            p = step(p, short);
            q = step(q, long);
        }
    }
    return q;
}

fn finite2(v: vec2f) -> bool {
    return all((bitcast<vec2u>(v) & vec2u(0x7f800000u)) != vec2u(0x7f800000u));
}

// Triangle setup and the walk: vertices sorted by (snapped) y, the edge constants, the two halves.
fn raster_triangle(a: Vertex, b: Vertex, c: Vertex, tri: Triangle) {
    var v1 = a;
    var v2 = b;
    var v3 = c;
    if v2.grid.y < v1.grid.y {
        let t = v1;
        v1 = v2;
        v2 = t;
    }
    if v3.grid.y < v2.grid.y {
        let t = v2;
        v2 = v3;
        v3 = t;
    }
    if v2.grid.y < v1.grid.y {
        let t = v1;
        v1 = v2;
        v2 = t;
    }
    let height = u_view.viewport.w;
    let top = clamp(ceil(v1.grid.y - 0.5), 0.0, height);
    let middle = clamp(ceil(v2.grid.y - 0.5), 0.0, height);
    let bottom = clamp(ceil(v3.grid.y - 0.5), 0.0, height);
    let long = edge(v1, v3);  // C13
    let upper = edge(v1, v2);  // C12
    let lower = edge(v2, v3);  // C23
    // P's edge is left of Q's where vertex 2 lies left of the long edge (on the grid: coverage).
    let p_left = v2.grid.x < v1.grid.x + (v2.grid.y - v1.grid.y) * long.dg;
    if TRACE && tracing {
        trace_setup(array<Vertex, 3>(v1, v2, v3), array<Edge, 3>(upper, long, lower), vec4f(top, middle, bottom,
            select(0.0, 1.0, p_left)), tri);
    }
    if !(top < bottom) {
        return;  // no row centre between the top and bottom vertex (or a coordinate not a number)
    }
    var q = on_edge(long, top + 0.5);
    q = half_rows(top, middle, upper, long, q, p_left, tri);
    if !(top < middle) {
        q = on_edge(long, middle + 0.5);
    }
    half_rows(middle, bottom, lower, long, q, p_left, tri);
}

// The traced triangle's setup: rows (top, middle, bottom, P left of Q), then per vertex (x, y, snapped x,
// snapped y) and its value, per edge 1–2, 1–3, 2–3 (C, dx/dy), the flat colour and the key.
fn trace_setup(v: array<Vertex, 3>, e: array<Edge, 3>, rows: vec4f, tri: Triangle) {
    trace[0] = rows;
    trace[1] = vec4f(u_view.viewport.zw, 1.0, bitcast<f32>(tri.key));  // z: a triangle was traced
    for (var k = 0u; k < 3u; k++) {
        trace[2u + k] = vec4f(v[k].xy, v[k].grid);
        trace[5u + k] = vec4f(traced(v[k].v), 0.0);
        trace[8u + k] = vec4f(traced(e[k].c), e[k].dx);
    }
    trace[11] = vec4f(tri.colour, 0.0);
}

// Back-face culling on the projected winding, as the hardware pipeline's cull mode and front face.
// cull_mode: 0 none, 1 front faces counter-clockwise, 2 clockwise
fn culled(a: Vertex, b: Vertex, c: Vertex, cull_mode: u32) -> bool {
    // Twice the signed area with y down: negative for a triangle counter-clockwise on screen (y up).
    let area = (b.grid.x - a.grid.x) * (c.grid.y - a.grid.y) - (c.grid.x - a.grid.x) * (b.grid.y - a.grid.y);
    return (cull_mode == 1u && !(area < 0.0)) || (cull_mode == 2u && !(area > 0.0));
}

fn raster_part(a: Corner, b: Corner, c: Corner, tri: Triangle, cull_mode: u32) {
    let pa = project(a);
    let pb = project(b);
    let pc = project(c);
    if !(finite2(pa.grid) && finite2(pb.grid) && finite2(pc.grid)) || culled(pa, pb, pc, cull_mode) {
        return;
    }
    raster_triangle(pa, pb, pc, tri);
}

@compute @workgroup_size(64)
fn cs_raster(@builtin(global_invocation_id) gid: vec3u, @builtin(num_workgroups) groups: vec3u) {
    let t = invocation(gid, groups);
    if t >= u_raster.counts.y {
        return;
    }
    let corners = array<Corner, 3>(corner(3u * t), corner(3u * t + 1u), corner(3u * t + 2u));
    let node = nodes[node_of(t, 1u)];
    let provoking = shaded[mesh_index(3u * t)];  // flat: its colour is the triangle's
    let tri = Triangle(node.z + (t - node.y), provoking.colour.xyz, provoking.normal.xyz);
    // Clipped against the near plane (Sutherland–Hodgman, one plane): a triangle or a quad, drawn as a fan.
    var polygon: array<Corner, 4>;
    var n = 0u;
    for (var k = 0u; k < 3u; k++) {
        let here = corners[k];
        let next = corners[(k + 1u) % 3u];
        let inside = near_distance(here) >= 0.0;
        if inside {
            polygon[n] = here;
            n++;
        }
        if inside != (near_distance(next) >= 0.0) {
            polygon[n] = cut(here, next);
            n++;
        }
    }
    for (var k = 1u; k + 1u < n; k++) {
        // The trace follows the first part only (the whole triangle when the near plane does not cut it).
        tracing = TRACE && k == 1u && u_view.pass_index.x == 2u && u_view.pass_index.y == tri.key + 1u;
        if TRACE && tracing {
            trace[12] = vec4f(f32(n), 0.0, 0.0, 0.0);  // corners after clipping: 3, or 4 (two parts)
        }
        raster_part(polygon[0], polygon[k], polygon[k + 1u], tri, node.w);
    }
}

// The present pass: one triangle over the viewport copies each covered pixel into the target, depth-tested
// against what the target holds (as the hardware's draws are, with clear=False) and written to its depth
// buffer for whatever is drawn over it; uncovered pixels keep what the target had (its clear values).
@vertex
fn vs_present(@builtin(vertex_index) i: u32) -> @builtin(position) vec4f {
    let unit_xy = vec2f(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4f(unit_xy * 2.0 - 1.0, 0.0, 1.0);
}

fn present_pixel(position: vec4f) -> u32 {
    let xy = vec2u(position.xy - u_view.viewport.xy);
    return xy.y * u32(u_view.viewport.z) + xy.x;
}

struct Presented {
    @location(0) colour: vec4f,
    @builtin(frag_depth) depth: f32,
}

@fragment
fn fs_present(@builtin(position) position: vec4f) -> Presented {
    let pixel = present_pixel(position);
    if atomicLoad(&owner[pixel]) == 0u {
        discard;
    }
    return Presented(fragment_output(colour_out[pixel].rgb), bitcast<f32>(atomicLoad(&depth_bits[pixel])));
}

struct PresentedAll {
    @location(0) colour: vec4f,
    @location(1) depth: f32,
    @location(2) normal: vec4f,
    @location(3) id: i32,
    @builtin(frag_depth) z: f32,
}

@fragment
fn fs_present_outputs(@builtin(position) position: vec4f) -> PresentedAll {
    let pixel = present_pixel(position);
    if atomicLoad(&owner[pixel]) == 0u {
        discard;
    }
    let c = colour_out[pixel];
    let e = extra_out[pixel];
    let z = bitcast<f32>(atomicLoad(&depth_bits[pixel]));
    return PresentedAll(vec4f(c.rgb, 1.0), e.w, vec4f(e.xyz, 0.0), i32(c.w), z);
}
