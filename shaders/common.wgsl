// common.wgsl — shared by every pass (prepended at load time by src/gpu/shader.rs).
// Conventions are documented once in docs/conventions.md; the Rust twin is src/probe/layout.rs
// and the Python twin pytools/pytools/layouts.py. Tests hold the three against each other.

const PI: f32 = 3.14159265358979;
const TWO_PI: f32 = 6.28318530717959;
// A cube texel's alpha for "infinitely far": the probe, and the background of a live capture
// (forward.wgsl `parallax_dir`). The largest f16, so it survives an RGBA16F cube; squared it
// stays finite in f32, and a texel mixed from it and a near surface still reads as far.
const AT_INFINITY: f32 = 65504.0;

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

// The exact solid angle of texel (i, j) of an n × n cube face (src/probe/layout.rs
// cube_texel_solid_angle, its CPU twin): the area element's integral over the texel.
fn area_element(x: f32, y: f32) -> f32 {
    return atan2(x * y, sqrt(x * x + y * y + 1.0));
}

fn texel_solid_angle(i: u32, j: u32, n: u32) -> f32 {
    let inv = 2.0 / f32(n);
    let x0 = f32(i) * inv - 1.0;
    let y0 = f32(j) * inv - 1.0;
    let x1 = x0 + inv;
    let y1 = y0 + inv;
    return area_element(x0, y0) - area_element(x0, y1) - area_element(x1, y0) + area_element(x1, y1);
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

// Mirror-ball sphere map (docs/dissertation.md, §5.3.1), evaluated in the stable form
// r = 1/(2 sqrt(2(1 - z))).
fn sphere_uv(d: vec3<f32>) -> vec2<f32> {
    let k = 1.0 - d.z;
    if (k < 1e-6) { return vec2<f32>(0.5, 1.0); } // d = +Z: the singular rim
    let r = 1.0 / (2.0 * sqrt(2.0 * k));
    return vec2<f32>(0.5 + r * d.x, 0.5 - r * d.y);
}

// Largest-axis face selection with the tie order x, y, z: the cube face d points into and the
// magnitude of its major coordinate (d / major lies on the face plane).
struct MajorAxis { face: u32, major: f32 }
fn major_axis(d: vec3<f32>) -> MajorAxis {
    let a = abs(d);
    if (a.x >= a.y && a.x >= a.z) { return MajorAxis(select(1u, 0u, d.x > 0.0), a.x); }
    if (a.y >= a.z) { return MajorAxis(select(3u, 2u, d.y > 0.0), a.y); }
    return MajorAxis(select(5u, 4u, d.z > 0.0), a.z);
}

// Cross layouts: a face cell (col, row) and (s, t) in [-1,1]^2, t pointing up inside the cell.
struct CrossHit { cell: vec2<u32>, st: vec2<f32> }
// The two crosses share every cell but +Z: below -Y and rotated 180 degrees in the vertical
// cross, right of +X in the horizontal one.
fn cross_hit(d: vec3<f32>, horizontal: bool) -> CrossHit {
    let h = major_axis(d);
    let q = d / h.major;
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

// A cube face and a position on it (texels or uv, as the function says).
struct FacePoint { face: u32, p: vec2<f32> }

// OpenEXR cube strip: pixel-centre position (px, py) inside the face, scaled by N - 1.
fn strip_face_pos(d: vec3<f32>, n: f32) -> FacePoint {
    let h = major_axis(d);
    let q = d / h.major;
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
    return FacePoint(h.face, p);
}

// GPU cube forward mapping: face and uv (v down) for a direction.
fn cube_face_uv(d: vec3<f32>) -> FacePoint {
    let h = major_axis(d);
    let q = d / h.major;
    var sc: f32; var tc: f32;
    switch h.face {
        case 0u: { sc = -q.z; tc = -q.y; }
        case 1u: { sc = q.z; tc = -q.y; }
        case 2u: { sc = q.x; tc = q.z; }
        case 3u: { sc = q.x; tc = -q.z; }
        case 4u: { sc = q.x; tc = -q.y; }
        default: { sc = -q.x; tc = -q.y; }
    }
    return FacePoint(h.face, vec2<f32>(0.5 * (sc + 1.0), 0.5 * (tc + 1.0)));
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

// Diffuse irradiance of an environment: its SH (the radiance outside the dominant light's cone)
// plus the dominant light as a directional light of irradiance `light.rgb` towards
// `light_cone.xyz` (zero where the probe has none). Written by sh_project.wgsl.
struct Irradiance {
    sh: array<vec4<f32>, 9>,
    light: vec4<f32>,
    light_cone: vec4<f32>,
}

fn env_irradiance(e: Irradiance, n: vec3<f32>) -> vec3<f32> {
    return sh_irradiance(e.sh, n) + e.light.rgb * max(dot(n, e.light_cone.xyz), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Glossy reflection: the normalised Phong lobe (n+1)/(2π) max(R·ω, 0)^n about R (src/ibl/glossy.rs).
// ---------------------------------------------------------------------------------------------

// An orthonormal frame (t, b, n) about the unit vector n: pytools prefilter.py `_frame`.
fn tangent_frame(n: vec3<f32>) -> mat3x3<f32> {
    let up = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 0.0, 1.0), abs(n.z) < 0.999);
    let t = normalize(cross(up, n));
    return mat3x3<f32>(t, cross(n, t), n);
}

// Rung j of the glossy ladder whose cubes are `top` texels wide: n_j = (top / F)² / 2^j, held
// by cube A at mip j/2 (j even) and by cube B at mip (j - 1)/2 (j odd). The Rust twin is
// src/ibl/glossy.rs `rung_shininess`.
fn glossy_rung_shininess(top: f32, j: f32) -> f32 {
    let f = top / GLOSSY_FACE_PER_ROOT_N;
    return f * f * exp2(-j);
}

// Where the lobe of exponent n lies on the ladder of `levels` mips a cube: the mip to read in
// A and in B and B's weight. Between the rungs j and j + 1 around n the two are blended so that
// the mixture has the lobe's mean 1 - R·ω, 1/(n+2).
struct GlossyLookup { lod_a: f32, lod_b: f32, weight_b: f32 }
fn glossy_lookup(n: f32, top: f32, levels: f32) -> GlossyLookup {
    let x = log2(glossy_rung_shininess(top, 0.0) / max(n, 1e-9));
    if (x <= 0.0) { return GlossyLookup(0.0, 0.0, 0.0); }
    if (x >= 2.0 * levels - 1.0) { return GlossyLookup(levels - 1.0, levels - 1.0, 1.0); }
    let j = floor(x);
    let wa = 1.0 / (glossy_rung_shininess(top, j) + 2.0);
    let wb = 1.0 / (glossy_rung_shininess(top, j + 1.0) + 2.0);
    let t = clamp((1.0 / (n + 2.0) - wa) / (wb - wa), 0.0, 1.0);   // rung j + 1's weight
    let k = floor(0.5 * j);
    if (j - 2.0 * k < 0.5) { return GlossyLookup(k, k, t); }          // A_k, B_k
    return GlossyLookup(k + 1.0, k, 1.0 - t);                         // B_k, A_(k+1)
}

// ---------------------------------------------------------------------------------------------
// Lighting: the full Phong model of eq. 5-8 (docs/dissertation.md, §5.1.1), with Blinn-Phong
// (5-4, 5-5) as an option.
// ---------------------------------------------------------------------------------------------
// LIGHTING_LAMBERT, LIGHTING_PHONG, LIGHTING_BLINN: generated from the Rust enum
// (src/codes.rs)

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
    // rgb the reflection's tint, w reflection_shininess n (glossy) or -1 (a mirror)
    reflection: vec4<f32>,
    // `pbr` (docs/pbr.md): rgb the base colour, a its alpha
    base_color: vec4<f32>,
    // `pbr`: x metallic, y perceptual roughness, z the dielectric F0, w unused
    pbr: vec4<f32>,
    // rgb emitted radiance
    emissive: vec4<f32>,
}

// Where a light comes from at p (unit l, towards it) and its attenuation: 1 for a directional
// light, 1/(c + l·d + q·d²) for a point light d away. Every reflection model's lights start here.
struct Incidence { l: vec3<f32>, atten: f32 }
fn light_incidence(light: Light, p: vec3<f32>) -> Incidence {
    if (light.pos_or_dir.w > 0.5) {
        return Incidence(-normalize(light.pos_or_dir.xyz), 1.0);
    }
    let to_light = light.pos_or_dir.xyz - p;
    let dist = length(to_light);
    let k = light.attenuation.xyz;
    return Incidence(to_light / max(dist, 1e-6), 1.0 / max(k.x + k.y * dist + k.z * dist * dist, 1e-6));
}

// Direct lighting at p with unit normal n, seen from the unit direction v (towards the viewer),
// for the reflection model `model` (a LIGHTING_ code: the material's, fixed per pipeline by the
// forward pass's LIGHTING constant, so a Lambert surface never pays for a specular power).
fn phong_direct(light: Light, m: Material, model: u32, p: vec3<f32>, n: vec3<f32>, v: vec3<f32>) -> vec3<f32> {
    let inc = light_incidence(light, p);
    let l = inc.l;
    let atten = inc.atten;
    let n_dot_l = dot(n, l);
    if (n_dot_l <= 0.0) { return vec3<f32>(0.0); } // light behind the surface: no diffuse, no specular
    let radiance = light.color.rgb * atten;
    var c = m.diffuse.rgb * radiance * n_dot_l;                       // eq. 5-2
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

// ---------------------------------------------------------------------------------------------
// Microfacet BRDF: glTF 2.0 metallic-roughness (the specification's Appendix B; docs/pbr.md).
//   f = mix(f_dielectric, f_metal, metallic)
//   f_metal      = F(F0 = base) · D · V
//   f_dielectric = (1 − F(F0 = f0)) · base/π + F(F0 = f0) · D · V
// with α = roughness², D the GGX (Trowbridge-Reitz) distribution, V the height-correlated
// Smith visibility G/(4 n·l n·v), F Schlick's F0 + (1 − F0)(1 − v·h)⁵. The Rust twin is
// src/ibl/dfg.rs, the Python one pytools/pytools/brdf.py.
// ---------------------------------------------------------------------------------------------

fn ggx_d(n_dot_h: f32, a: f32) -> f32 {
    let a2 = a * a;
    let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

fn smith_visibility(n_dot_l: f32, n_dot_v: f32, a: f32) -> f32 {
    let a2 = a * a;
    let gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - a2) + a2);
    let gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - a2) + a2);
    return select(0.0, 0.5 / (gv + gl), gv + gl > 0.0);
}

// (1 − v·h)⁵: Schlick's Fresnel is F0 + (1 − F0) · this.
fn schlick_weight(v_dot_h: f32) -> f32 {
    let m = clamp(1.0 - v_dot_h, 0.0, 1.0);
    let m2 = m * m;
    return m2 * m2 * m;
}

// Where the DFG table (dfg.wgsl) holds n·v and perceptual roughness r: its end texels' centres
// are 0 and 1.
fn dfg_uv(n_dot_v: f32, r: f32) -> vec2<f32> {
    let n = f32(DFG_SIZE);
    return (vec2<f32>(n_dot_v, r) * (n - 1.0) + 0.5) / n;
}

// A GGX half vector about +Z from a point of the unit square: its density is D(h) (h·n).
fn ggx_sample(xi: vec2<f32>, a: f32) -> vec3<f32> {
    let cos_t = sqrt((1.0 - xi.y) / (1.0 + (a * a - 1.0) * xi.y));
    let sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    let phi = TWO_PI * xi.x;
    return vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}

// Point i of an n-point Hammersley set: ((i + ½)/n, radical inverse of i) (pytools `hammersley`).
fn hammersley(i: u32, n: u32) -> vec2<f32> {
    return vec2<f32>((f32(i) + 0.5) / f32(n), f32(reverseBits(i)) * 2.3283064365386963e-10);
}

// ---------------------------------------------------------------------------------------------
// Post chain (docs/post.md): luminance, the NaN/Inf firewall, bilinear taps, tone mappers.
// ---------------------------------------------------------------------------------------------
fn luminance(c: vec3<f32>) -> f32 {
    return dot(c, vec3<f32>(0.2126, 0.7152, 0.0722));
}

fn is_finite3(c: vec3<f32>) -> bool {
    // NaN fails every comparison; |x| <= max f32 rejects both infinities
    let a = abs(c);
    return all(a <= vec3<f32>(3.402823e38));
}

// A non-finite pixel becomes black; negative components become 0.
fn firewall(c: vec3<f32>) -> vec3<f32> {
    if (!is_finite3(c)) { return vec3<f32>(0.0); }
    return max(c, vec3<f32>(0.0));
}

// TONEMAP_LINEAR … TONEMAP_AGX: generated from the Rust enum (src/codes.rs)

fn hable_curve(x: vec3<f32>) -> vec3<f32> {
    let A = 0.15; let B = 0.50; let C = 0.10; let D = 0.20; let E = 0.02; let F = 0.30;
    return ((x * (A * x + C * B) + D * E) / (x * (A * x + B) + D * F)) - E / F;
}

fn pbr_neutral(color: vec3<f32>) -> vec3<f32> {
    let start = 0.8 - 0.04;
    let desat = 0.15;
    let x = min(color.r, min(color.g, color.b));
    let offset = select(0.04, x - 6.25 * x * x, x < 0.08);
    var c = color - offset;
    let peak = max(c.r, max(c.g, c.b));
    if (peak < start) { return c; }
    let d = 1.0 - start;
    let new_peak = 1.0 - d * d / (peak + d - start);
    c = c * (new_peak / peak);
    let g = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0);
    return mix(c, vec3<f32>(new_peak), g);
}

fn agx(color: vec3<f32>) -> vec3<f32> {
    // WGSL matrices are column-major: these are the transposes of docs/post.md's row-major ones.
    let to_2020 = mat3x3<f32>(vec3<f32>(0.6274, 0.0691, 0.0164), vec3<f32>(0.3293, 0.9195, 0.0880), vec3<f32>(0.0433, 0.0113, 0.8956));
    let to_709 = mat3x3<f32>(vec3<f32>(1.6605, -0.1246, -0.0182), vec3<f32>(-0.5876, 1.1329, -0.1006), vec3<f32>(-0.0728, -0.0083, 1.1187));
    let inset = mat3x3<f32>(
        vec3<f32>(0.856627153315983, 0.137318972929847, 0.11189821299995),
        vec3<f32>(0.0951212405381588, 0.761241990602591, 0.0767994186031903),
        vec3<f32>(0.0482516061458583, 0.101439036467562, 0.811302368396859));
    let outset = mat3x3<f32>(
        vec3<f32>(1.1271005818144368, -0.1413297634984383, -0.14132976349843826),
        vec3<f32>(-0.11060664309660323, 1.157823702216272, -0.11060664309660294),
        vec3<f32>(-0.016493938717834573, -0.016493938717834257, 1.2519364065950405));
    var c = inset * (to_2020 * color);
    c = clamp((log2(max(c, vec3<f32>(1e-10))) + 12.47393) / 16.5, vec3<f32>(0.0), vec3<f32>(1.0));
    let c2 = c * c;
    let c4 = c2 * c2;
    c = 15.5 * c4 * c2 - 40.14 * c4 * c + 31.96 * c4 - 6.868 * c2 * c + 0.4298 * c2 + 0.1191 * c - 0.00232;
    c = pow(max(outset * c, vec3<f32>(0.0)), vec3<f32>(2.2));
    return to_709 * c;
}

// Display-linear result in [0, 1] of the operator `op` (docs/post.md §8).
fn tonemap(x: vec3<f32>, op: u32, white_point: f32) -> vec3<f32> {
    var d: vec3<f32>;
    switch op {
        case TONEMAP_REINHARD, TONEMAP_REINHARD_EXTENDED: {
            let l = luminance(x);
            var ld = l / (1.0 + l);
            if (op == TONEMAP_REINHARD_EXTENDED) { ld = l * (1.0 + l / (white_point * white_point)) / (1.0 + l); }
            d = select(vec3<f32>(0.0), x * (ld / l), l > 0.0);
        }
        case TONEMAP_HABLE: { d = hable_curve(2.0 * x) / hable_curve(vec3<f32>(11.2)); }
        case TONEMAP_ACES: { d = x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14); }
        case TONEMAP_PBR_NEUTRAL: { d = pbr_neutral(x); }
        case TONEMAP_AGX: { d = agx(x); }
        default: { d = x; }
    }
    return clamp(d, vec3<f32>(0.0), vec3<f32>(1.0));
}

// sRGB OETF (docs/post.md §9; the CPU twin is output::srgb_encode): display.wgsl, and
// post_final.wgsl drawing straight into an 8-bit target
fn srgb_encode(x: vec3<f32>) -> vec3<f32> {
    let c = clamp(x, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, 12.92 * c, c <= vec3<f32>(0.0031308));
}

// One triangle covering the viewport, (-1,-1), (3,-1), (-1,3) in NDC: the vertex of every
// full-screen pass (background, post_final, app_display), drawn with 3 vertices and no buffer.
fn fullscreen_triangle(i: u32) -> vec2<f32> {
    return vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u)) * 2.0 - 1.0;
}

// The exposure state post_exposure.wgsl writes and post_final.wgsl reads (docs/post.md §6).
struct Exposure {
    log_average: f32,
    adapted: f32,
    scale: f32,
    frames: u32,
}
