// probe_to_cube.wgsl — resample a decoded light probe (any layout) into mip 0 of the HDR cube.
// One invocation per cube texel: d = cube_dir(face, texel centre), rotate into the probe's frame,
// bilinear lookup in the source layout. Crosses and strips clamp the bilinear footprint to the
// face's own cell so the unused (black) cells never bleed in; disc layouts drop the taps outside
// the disc.

struct Params {
    src_layout: u32,    // LAYOUT_* (generated from the Rust enum)
    src_w: u32,
    src_h: u32,
    face_size: u32,
    rot_cos: f32,       // rotation_y_deg about +Y, applied as R_y(-angle) to the lookup direction
    rot_sin: f32,
    intensity: f32,
    // k: k x k bilinear lookups averaged per cube texel, where a cube texel covers several probe
    // texels (src/probe/setup.rs resample_supersample); 1 at the automatic cube size
    supersample: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> src: array<f32>;          // linear RGB, row 0 on top
@group(0) @binding(2) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;

fn texel(x: i32, y: i32) -> vec3<f32> {
    let i = (u32(y) * params.src_w + u32(x)) * 3u;
    return vec3<f32>(src[i], src[i + 1u], src[i + 2u]);
}

// Bilinear lookup at pixel-centre coordinates p (integer = texel centre) inside the rectangle
// [lo, hi] (inclusive texel indices); wrap_x wraps horizontally instead of clamping (lat-long seam).
fn bilinear(p: vec2<f32>, lo: vec2<i32>, hi: vec2<i32>, wrap_x: bool) -> vec3<f32> {
    let f = floor(p);
    let t = p - f;
    var x0 = i32(f.x);
    var x1 = x0 + 1;
    let width = hi.x - lo.x + 1;
    if (wrap_x) {
        x0 = lo.x + ((x0 - lo.x) % width + width) % width;
        x1 = lo.x + ((x1 - lo.x) % width + width) % width;
    } else {
        x0 = clamp(x0, lo.x, hi.x);
        x1 = clamp(x1, lo.x, hi.x);
    }
    let y0 = clamp(i32(f.y), lo.y, hi.y);
    let y1 = clamp(i32(f.y) + 1, lo.y, hi.y);
    let top = mix(texel(x0, y0), texel(x1, y0), t.x);
    let bottom = mix(texel(x0, y1), texel(x1, y1), t.x);
    return mix(top, bottom, t.y);
}

// Bilinear lookup in a disc layout (angular map, mirror ball) at pixel-centre coordinates p:
// taps whose texel centre lies outside the unit disc carry no weight and the rest are
// renormalised, so the black corners never leak into the rim (docs/stability.md §2); all four
// outside (right at the rim): the nearest texel. CPU twin: `Image::bilinear_in_disc`
// (src/probe/sample.rs).
fn bilinear_disc(p: vec2<f32>) -> vec3<f32> {
    let wh = vec2<f32>(f32(params.src_w), f32(params.src_h));
    let hi = vec2<i32>(i32(params.src_w) - 1, i32(params.src_h) - 1);
    let q = clamp(p, vec2<f32>(0.0), wh - 1.0);
    let f = floor(q);
    let t = q - f;
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var k = 0; k < 4; k++) {
        let o = vec2<i32>(k & 1, k >> 1);
        let tap = min(vec2<i32>(f) + o, hi);
        let w = select(1.0 - t.x, t.x, o.x == 1) * select(1.0 - t.y, t.y, o.y == 1);
        let centre = (vec2<f32>(tap) + 0.5) / wh * 2.0 - 1.0;
        if (w > 0.0 && dot(centre, centre) <= 1.0) {
            sum += w * texel(tap.x, tap.y);
            weight += w;
        }
    }
    if (weight > 0.0) { return sum / weight; }
    let nearest = min(vec2<i32>(round(q)), hi);
    return texel(nearest.x, nearest.y);
}

fn sample_probe(d: vec3<f32>) -> vec3<f32> {
    let wh = vec2<f32>(f32(params.src_w), f32(params.src_h));
    let full_hi = vec2<i32>(i32(params.src_w) - 1, i32(params.src_h) - 1);
    switch params.src_layout {
        case LAYOUT_LATLONG: { return bilinear(latlong_uv(d) * wh - 0.5, vec2<i32>(0), full_hi, true); }
        case LAYOUT_ANGULAR: { return bilinear_disc(angular_uv(d) * wh - 0.5); }
        case LAYOUT_SPHERE: { return bilinear_disc(sphere_uv(d) * wh - 0.5); }
        case LAYOUT_VCROSS, LAYOUT_HCROSS: {
            let horizontal = params.src_layout == LAYOUT_HCROSS;
            let hit = cross_hit(d, horizontal);
            let n = select(wh.x / 3.0, wh.x / 4.0, horizontal);
            let ni = i32(n);
            let origin = vec2<i32>(hit.cell) * ni;
            let local = vec2<f32>((hit.st.x + 1.0) * 0.5 * n - 0.5, (1.0 - hit.st.y) * 0.5 * n - 0.5);
            return bilinear(vec2<f32>(origin) + local, origin, origin + vec2<i32>(ni - 1), false);
        }
        case LAYOUT_STRIP: {
            let n = wh.x;
            let hit = strip_face_pos(d, n);
            let origin = vec2<i32>(0, i32(hit.face) * i32(n));
            return bilinear(vec2<f32>(origin) + hit.p, origin, origin + vec2<i32>(i32(n) - 1), false);
        }
        default: {   // LAYOUT_FACES
            // six faces in the GPU cube convention, stacked as an N x 6N strip
            let n = wh.x;
            let hit = cube_face_uv(d);
            let origin = vec2<i32>(0, i32(hit.face) * i32(n));
            return bilinear(vec2<f32>(origin) + hit.p * n - 0.5, origin, origin + vec2<i32>(i32(n) - 1), false);
        }
    }
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.face_size;
    if (id.x >= n || id.y >= n) { return; }
    let k = max(params.supersample, 1u);
    var sum = vec3<f32>(0.0);
    for (var sy = 0u; sy < k; sy++) {
        for (var sx = 0u; sx < k; sx++) {
            // k = 1: the texel centre
            let sub = (vec2<f32>(f32(sx), f32(sy)) + 0.5) / f32(k);
            let d = normalize(cube_dir(id.z, (vec2<f32>(id.xy) + sub) / f32(n)));
            // R_y(-angle) * d: the environment turns by +angle about +Y.
            let c = params.rot_cos;
            let s = params.rot_sin;
            sum += sample_probe(vec3<f32>(c * d.x - s * d.z, d.y, s * d.x + c * d.z));
        }
    }
    // an RGBA16F cube (adapters without f32 filtering) holds at most 65504: clamp, not Inf
    let radiance = min(sum / f32(k * k) * params.intensity, vec3<f32>(CUBE_MAX));
    textureStore(dst, vec2<u32>(id.xy), id.z, vec4<f32>(radiance, AT_INFINITY));   // a = distance
}
