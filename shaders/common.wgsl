// common.wgsl — shared by every pass (prepended at load time by src/gpu/shader.rs).
// Conventions are documented once in docs/conventions.md; the Rust twin is src/probe/layout.rs
// and the Python twin pytools/pytools/layouts.py. Tests hold the three against each other.

const PI: f32 = 3.14159265358979;
const TWO_PI: f32 = 6.28318530717959;

// ---------------------------------------------------------------------------------------------
// Direction <-> texel mappings. World: right-handed, +Y up. Cube faces +X, -X, +Y, -Y, +Z, -Z.
// ---------------------------------------------------------------------------------------------

// GPU cube convention (what textureSample on a texture_cube does): face uv, v pointing down.
fn cube_dir(face: u32, uv: vec2<f32>) -> vec3<f32> {
    let sc = 2.0 * uv.x - 1.0;
    let tc = 2.0 * uv.y - 1.0;
    switch face {
        case 0u: { return vec3<f32>(1.0, -tc, -sc); }
        case 1u: { return vec3<f32>(-1.0, -tc, sc); }
        case 2u: { return vec3<f32>(sc, 1.0, tc); }
        case 3u: { return vec3<f32>(sc, -1.0, -tc); }
        case 4u: { return vec3<f32>(sc, -tc, 1.0); }
        default: { return vec3<f32>(-sc, -tc, -1.0); }
    }
}

// Lat-long as OpenEXR envmap / Mitsuba 3: centre +Z, u = 0.25 is +X, top row +Y.
fn latlong_uv(d: vec3<f32>) -> vec2<f32> {
    var u = atan2(d.x, -d.z) / TWO_PI;
    u = u - floor(u);
    let v = acos(clamp(d.y, -1.0, 1.0)) / PI;
    return vec2<f32>(u, v);
}

fn latlong_dir(uv: vec2<f32>) -> vec3<f32> {
    let phi = TWO_PI * uv.x;
    let theta = PI * uv.y;
    return vec3<f32>(sin(theta) * sin(phi), cos(theta), -sin(theta) * cos(phi));
}

// Debevec angular map: centre -Z, right +X, up +Y; returns image uv (v down).
fn angular_uv(d: vec3<f32>) -> vec2<f32> {
    let s = length(d.xy);
    if (s < 1e-7) {
        // -Z is the centre (0/0 limit); +Z is the whole rim: pick its bottom point.
        if (d.z < 0.0) { return vec2<f32>(0.5, 0.5); }
        return vec2<f32>(0.5, 1.0);
    }
    let r = acos(clamp(-d.z, -1.0, 1.0)) / (PI * s);
    let ab = d.xy * r;
    return vec2<f32>(0.5 * (ab.x + 1.0), 0.5 * (1.0 - ab.y));
}

// Mirror-ball sphere map (seed §5.3.1), evaluated in the stable form r = 1/(2 sqrt(2(1 - z))).
fn sphere_uv(d: vec3<f32>) -> vec2<f32> {
    let k = 1.0 - d.z;
    if (k < 1e-6) { return vec2<f32>(0.5, 1.0); } // d = +Z: the singular rim
    let r = 1.0 / (2.0 * sqrt(2.0 * k));
    return vec2<f32>(0.5 + r * d.x, 0.5 - r * d.y);
}

// Largest-axis face selection with the tie order x, y, z. Returns (face, a, b) where a and b are
// the two minor coordinates divided by the major one, still signed.
struct FaceHit { face: u32, m: f32 }
fn major_axis(d: vec3<f32>) -> FaceHit {
    let a = abs(d);
    if (a.x >= a.y && a.x >= a.z) { return FaceHit(select(1u, 0u, d.x > 0.0), a.x); }
    if (a.y >= a.z) { return FaceHit(select(3u, 2u, d.y > 0.0), a.y); }
    return FaceHit(select(5u, 4u, d.z > 0.0), a.z);
}

// Cross layouts: a face cell (col, row) and (s, t) in [-1,1]^2, t pointing up inside the cell.
struct CrossHit { cell: vec2<u32>, st: vec2<f32> }
// The two crosses share every cell but +Z: below -Y and rotated 180 degrees in the vertical
// cross, right of +X in the horizontal one.
fn cross_hit(d: vec3<f32>, horizontal: bool) -> CrossHit {
    let h = major_axis(d);
    let q = d / h.m;
    switch h.face {
        case 0u: { return CrossHit(vec2<u32>(2u, 1u), vec2<f32>(q.z, q.y)); }   // +X (1, t, s)
        case 1u: { return CrossHit(vec2<u32>(0u, 1u), vec2<f32>(-q.z, q.y)); }  // -X (-1, t, -s)
        case 2u: { return CrossHit(vec2<u32>(1u, 0u), vec2<f32>(q.x, q.z)); }   // +Y (s, 1, t)
        case 3u: { return CrossHit(vec2<u32>(1u, 2u), vec2<f32>(q.x, -q.z)); }  // -Y (s, -1, -t)
        case 4u: {
            if (horizontal) { return CrossHit(vec2<u32>(3u, 1u), vec2<f32>(-q.x, q.y)); } // +Z (-s, t, 1)
            return CrossHit(vec2<u32>(1u, 3u), vec2<f32>(q.x, -q.y));                     // +Z (s, -t, 1)
        }
        default: { return CrossHit(vec2<u32>(1u, 1u), vec2<f32>(q.x, q.y)); }   // -Z (s, t, -1)
    }
}

// OpenEXR cube strip: pixel-centre position (px, py) inside the face, scaled by N - 1.
fn strip_face_pos(d: vec3<f32>, n: f32) -> FaceHit2 {
    let h = major_axis(d);
    let q = d / h.m;
    let mm = n - 1.0;
    var ab: vec2<f32>;
    if (h.face < 2u) { ab = vec2<f32>(q.y, q.z); } else if (h.face < 4u) { ab = vec2<f32>(q.x, q.z); } else { ab = vec2<f32>(q.x, q.y); }
    let A = (ab.x + 1.0) * 0.5 * mm;
    let B = (ab.y + 1.0) * 0.5 * mm;
    var p: vec2<f32>;
    switch h.face {
        case 0u: { p = vec2<f32>(B, mm - A); }
        case 1u: { p = vec2<f32>(mm - B, mm - A); }
        case 2u: { p = vec2<f32>(A, mm - B); }
        case 3u: { p = vec2<f32>(A, B); }
        case 4u: { p = vec2<f32>(mm - A, mm - B); }
        default: { p = vec2<f32>(A, mm - B); }
    }
    return FaceHit2(h.face, p);
}
struct FaceHit2 { face: u32, p: vec2<f32> }

// GPU cube forward mapping: face and uv (v down) for a direction.
fn cube_face_uv(d: vec3<f32>) -> FaceHit2 {
    let h = major_axis(d);
    let q = d / h.m;
    var sc: f32; var tc: f32;
    switch h.face {
        case 0u: { sc = -q.z; tc = -q.y; }
        case 1u: { sc = q.z; tc = -q.y; }
        case 2u: { sc = q.x; tc = q.z; }
        case 3u: { sc = q.x; tc = -q.z; }
        case 4u: { sc = q.x; tc = -q.y; }
        default: { sc = -q.x; tc = -q.y; }
    }
    return FaceHit2(h.face, vec2<f32>(0.5 * (sc + 1.0), 0.5 * (tc + 1.0)));
}

// ---------------------------------------------------------------------------------------------
// Spherical harmonics (real orthonormal, Ramamoorthi-Hanrahan order) and SH irradiance.
// ---------------------------------------------------------------------------------------------
// E(n) = sum_lm A_l L_lm Y_lm(n), with A_0 = pi, A_1 = 2pi/3, A_2 = pi/4 (R&H 2001, eq. 8-9).
// Written out term by term (the basis is listed in docs/conventions.md; sh_project.wgsl
// projects onto the same nine functions).
fn sh_irradiance(c: array<vec4<f32>, 9>, n: vec3<f32>) -> vec3<f32> {
    let a1 = 2.0 * PI / 3.0 * 0.488603;
    let a2 = PI / 4.0;
    var e = PI * 0.282095 * c[0].xyz;
    e += a1 * (n.y * c[1].xyz + n.z * c[2].xyz + n.x * c[3].xyz);
    e += a2 * (1.092548 * (n.x * n.y * c[4].xyz + n.y * n.z * c[5].xyz + n.x * n.z * c[7].xyz)
             + 0.315392 * (3.0 * n.z * n.z - 1.0) * c[6].xyz
             + 0.546274 * (n.x * n.x - n.y * n.y) * c[8].xyz);
    return max(e, vec3<f32>(0.0));
}

// ---------------------------------------------------------------------------------------------
// Lighting: the full Phong model of the seed's eq. 5-8, with Blinn-Phong (5-4, 5-5) as an option.
// ---------------------------------------------------------------------------------------------
const LIGHTING_LAMBERT: u32 = 0u;
const LIGHTING_PHONG: u32 = 1u;
const LIGHTING_BLINN: u32 = 2u;

struct Light {
    // xyz: position (point) or direction the light travels (directional); w: 0 point, 1 directional
    pos_or_dir: vec4<f32>,
    color: vec4<f32>,        // rgb radiance scale
    attenuation: vec4<f32>,  // constant, linear, quadratic
}

struct Material {
    ambient: vec4<f32>,
    diffuse: vec4<f32>,
    specular: vec4<f32>,
    // x shininess, y reflectivity, z lighting model, w unused
    params: vec4<f32>,
}

// Direct lighting at p with unit normal n, seen from the unit direction v (towards the viewer).
fn phong_direct(light: Light, m: Material, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    var l: vec3<f32>;
    var atten = 1.0;
    if (light.pos_or_dir.w > 0.5) {
        l = -normalize(light.pos_or_dir.xyz);
    } else {
        let to_light = light.pos_or_dir.xyz - p;
        let dist = length(to_light);
        l = to_light / max(dist, 1e-6);
        let k = light.attenuation.xyz;
        atten = 1.0 / max(k.x + k.y * dist + k.z * dist * dist, 1e-6);
    }
    let n_dot_l = dot(n, l);
    if (n_dot_l <= 0.0) { return vec3<f32>(0.0); } // light behind the surface: no diffuse, no specular
    let radiance = light.color.rgb * atten;
    var c = m.diffuse.rgb * radiance * n_dot_l;                       // eq. 5-2
    let model = u32(m.params.z + 0.5);
    let shininess = m.params.x;
    if (model == LIGHTING_PHONG) {
        let r = reflect(-l, n);                                       // eq. 5-6
        c += m.specular.rgb * radiance * pow(max(dot(r, v), 0.0), shininess);
    } else if (model == LIGHTING_BLINN) {
        let h = normalize(l + v);                                     // eq. 5-5
        c += m.specular.rgb * radiance * pow(max(dot(n, h), 0.0), shininess);
    }
    return c;
}
