// silhouette.wgsl — the silhouettes of meshes by their analytic coverage (`[render]
// mesh_coverage`; docs/antialiasing.md, "Silhouettes of meshes"). CPU side and the coverage's
// twin: src/render/silhouette.rs.
//
// Each instance is one silhouette edge a–b (world space) with c, the third vertex of the face
// towards the camera. The vertex stage draws it as a quad 0.75 px either side of the edge on
// screen and 0.75 px past its ends: a pixel whose centre is farther than √½ px from the edge
// lies wholly on one side, and the quad covers every centre nearer. The fragment stage knows its pixel centre's signed distance
// s to the edge (positive on c's side), so the fraction of its box the face covers; it mixes
// the camera's one sample here with the sample of its neighbour across the edge (along the
// edge normal's larger axis) by that fraction:
//   centre inside:  cov · own + (1 − cov) · across      centre outside: cov · across + (1 − cov) · own
// The edge is seen where the pixel on its outer side is no nearer than the edge: a hardware
// depth test cannot say so, because the surface just inside a convex silhouette is nearer than
// the silhouette itself (a sphere's rim is the far edge of the hemisphere the camera sees).

struct Silhouette {
    view_proj: mat4x4<f32>,
    size: vec4<f32>,    // width, height, the depth tolerance (a fraction of the distance), _
    depth: vec4<f32>,   // near, far, 1 for an orthographic camera, _
}

@group(0) @binding(0) var<uniform> sil: Silhouette;
@group(0) @binding(1) var src: texture_2d<f32>;      // the camera's one-sample frame
@group(0) @binding(2) var depth: texture_depth_2d;   // and its depth

struct EdgeOut {
    @builtin(position) position: vec4<f32>,
    @location(0) @interpolate(flat) a: vec2<f32>,        // the edge's first end, pixels
    @location(1) @interpolate(flat) along: vec2<f32>,    // unit, a → b
    @location(2) @interpolate(flat) inside: vec2<f32>,   // unit normal towards the face
    @location(3) @interpolate(flat) length: f32,
    @location(4) @interpolate(flat) z: vec2<f32>,        // the ends' depth (0..1)
}

fn to_pixels(clip: vec4<f32>) -> vec2<f32> {
    let ndc = clip.xy / clip.w;
    return vec2<f32>(0.5 + 0.5 * ndc.x, 0.5 - 0.5 * ndc.y) * sil.size.xy;
}

// the distance along the view of depth z (glam's perspective_rh / orthographic_rh, 0..1)
fn view_distance(z: f32) -> f32 {
    let n = sil.depth.x;
    let f = sil.depth.y;
    if (sil.depth.z > 0.5) { return n + z * (f - n); }
    return n * f / (f - z * (f - n));
}

@vertex
fn vs_edge(@builtin(vertex_index) i: u32, @location(0) a: vec4<f32>, @location(1) b: vec4<f32>,
           @location(2) c: vec4<f32>) -> EdgeOut {
    var out: EdgeOut;
    // a quad that the clipper drops
    out.position = vec4<f32>(0.0, 0.0, 2.0, 1.0);
    let ca = sil.view_proj * vec4<f32>(a.xyz, 1.0);
    let cb = sil.view_proj * vec4<f32>(b.xyz, 1.0);
    let cc = sil.view_proj * vec4<f32>(c.xyz, 1.0);
    // an edge that crosses the eye's plane is left as one sample draws it
    if (min(ca.w, min(cb.w, cc.w)) <= 1e-6) { return out; }
    let pa = to_pixels(ca);
    let pb = to_pixels(cb);
    let length = distance(pa, pb);
    if (length < 1e-3) { return out; }
    let along = (pb - pa) / length;
    var inside = vec2<f32>(-along.y, along.x);
    if (dot(to_pixels(cc) - pa, inside) < 0.0) { inside = -inside; }
    // corners: (end, side) = (0,−) (1,−) (1,+) (0,−) (1,+) (0,+)
    let end = select(0.0, 1.0, i == 1u || i == 2u || i == 4u);
    let side = select(-1.0, 1.0, i == 2u || i == 4u || i == 5u);
    let p = mix(pa, pb, end) + along * (1.5 * end - 0.75) + inside * (0.75 * side);
    out.position = vec4<f32>(p.x / sil.size.x * 2.0 - 1.0, 1.0 - p.y / sil.size.y * 2.0, 0.5, 1.0);
    out.z = vec2<f32>(ca.z / ca.w, cb.z / cb.w);
    out.a = pa;
    out.along = along;
    out.inside = inside;
    out.length = length;
    return out;
}

// src/render/silhouette.rs `box_coverage`
fn box_coverage(s: f32, n: vec2<f32>) -> f32 {
    let a = max(abs(n.x), abs(n.y));
    let b = min(abs(n.x), abs(n.y));
    let h0 = 0.5 * (a - b);
    let h1 = 0.5 * (a + b);
    if (s <= -h1) { return 0.0; }
    if (s >= h1) { return 1.0; }
    if (s < -h0) { return (s + h1) * (s + h1) / (2.0 * a * b); }
    if (s > h0) { return 1.0 - (h1 - s) * (h1 - s) / (2.0 * a * b); }
    return 0.5 + s / a;
}

@fragment
fn fs_edge(in: EdgeOut) -> @location(0) vec4<f32> {
    let rel = in.position.xy - in.a;
    let t = dot(rel, in.along);
    // past the edge's ends its coverage is another edge's
    if (t < -0.5 || t > in.length + 0.5) { discard; }
    let s = dot(rel, in.inside);
    let cov = box_coverage(s, in.inside);
    let p = vec2<i32>(in.position.xy);
    let own = textureLoad(src, p, 0).rgb;
    // the neighbour across the edge: one pixel along the normal's larger axis
    let step = select(vec2<i32>(0, i32(sign(in.inside.y))), vec2<i32>(i32(sign(in.inside.x)), 0),
                      abs(in.inside.x) >= abs(in.inside.y));
    let last = vec2<i32>(textureDimensions(src)) - 1;
    let inner = s >= 0.0;
    let q = clamp(select(p + step, p - step, inner), vec2<i32>(0), last);
    // hidden: the outer pixel is nearer than the edge (depth is linear in screen space)
    let outer = select(p, q, inner);
    let z_edge = mix(in.z.x, in.z.y, clamp(t / in.length, 0.0, 1.0));
    let d_edge = view_distance(z_edge);
    if (view_distance(textureLoad(depth, outer, 0)) < d_edge * (1.0 - sil.size.z)) { discard; }
    let across = textureLoad(src, q, 0).rgb;
    // the face's share: its sample is `own` inside, `across` outside
    let face = select(across, own, inner);
    let behind = select(own, across, inner);
    let mixed = cov * face + (1.0 - cov) * behind;
    // a non-finite sample is neither mixed in nor mixed (mix(c, inf, 0) is NaN)
    let keep = !(is_finite3(own) && is_finite3(across)) || (inner && cov >= 1.0) || (!inner && cov <= 0.0);
    return vec4<f32>(select(mixed, own, keep), 1.0);
}
