// forward.wgsl — the local scene: Phong / Blinn-Phong lights (eq. 5-8), diffuse IBL from SH
// irradiance, and mirror reflection by environment mapping; and `pbr` materials, glTF 2.0's
// metallic-roughness BRDF for the lights and the environment (shade_pbr, docs/pbr.md).
//
// Environment mapping is a port of the dissertation's HLSL (docs/dissertation.md, §5.4.1):
//   vertex shader:  Out.EyeVec = normalize(EyePos - worldPos); Out.Normal = mul(normal, world);
//   pixel shader:   return texCUBE(illumMap, -reflect(EyeVec, Normal));
// With v the unit vector towards the eye, -reflect(v, n) == reflect(-v, n) == R = E - 2(E.N)N.
//
// Three shading modes are three pipelines over the same lighting function `shade`:
//   flat     vs_lit + fs_flat:    evaluated once per triangle (at its centroid with its face
//                                 normal; the mesh carries both per vertex) and not interpolated
//   gouraud  vs_lit + fs_gouraud: evaluated per vertex, colour interpolated
//   phong    vs_main + fs_phong:  normal interpolated, evaluated per pixel
// and exact spheres (Phong shading of a `sphere` object): vs_main + fs_sphere, the mesh only
// bounds the sphere; each pixel intersects its ray with the sphere itself, for the exact
// normal, silhouette (per MSAA sample) and depth whatever the tessellation.

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) shade_pos: vec3<f32>,   // == position, or the face centroid for flat meshes
    @location(3) occlusion: f32,         // baked cosine-weighted visibility (1: none), src/bake/mod.rs
    @location(4) occlusion_uv: vec2<f32>, // a plane's baked grid in the atlas; negative: none
    @location(5) local_light: vec3<f32>, // baked light of the neighbours, ΔE (src/bake/local_light.rs)
    @location(6) uv: vec4<f32>,          // TEXCOORD_0 (xy), TEXCOORD_1 (zw)
    @location(7) tangent: vec4<f32>,     // xyz, and the bitangent's sign in w (0: none)
    @location(8) color: vec4<f32>,       // COLOR_0 (white: none)
}

// group 1: one object — where it is this frame and what it is made of
struct Object {
    model: mat4x4<f32>,
    normal_model: mat4x4<f32>,   // inverse transpose of model (upper 3x3 used)
    material: Material,
    sphere: vec4<f32>,           // exact spheres: rest centre (xyz) and radius (w); else unused
    occlusion: vec4<f32>,        // x: 1 = take the static occluders live (no bake of them); y: 1 = none at all
    capture: vec4<f32>,          // the live capture it reads: centre (xyz), w 1 (0: the static probe)
    // a plane's square: s = dot(plane_u.xyz, p_rest) + plane_u.w is −1 … 1 across it, t the
    // same with plane_v (COVERAGE); zero for other draws
    plane_u: vec4<f32>,
    plane_v: vec4<f32>,
}
@group(1) @binding(0) var<uniform> object: Object;
// The planes' baked grids side by side (src/render/mesh.rs OcclusionAtlas): rgb the local
// light ΔE, a the visibility.
@group(1) @binding(1) var occlusion_atlas: texture_2d<f32>;

// What is baked at a vertex (or pixel): the local light ΔE (rgb) and the visibility (a), its
// own values combined with its plane's grid.
fn baked(value: f32, light: vec3<f32>, uv: vec2<f32>) -> vec4<f32> {
    if (uv.x < 0.0) { return vec4<f32>(light, value); }
    let t = textureSampleLevel(occlusion_atlas, env_sampler, uv, 0.0);
    return vec4<f32>(light + t.rgb, value * t.a);
}

// Diffuse IBL method (0 none, 1 SH, 2 irradiance cube), fixed per scene when the pipelines are
// built: llvmpipe runs both sides of a branch under a lane mask, and the unused irradiance-cube
// lookup alone cost ~5 ms a frame at 1280x720.
override DIFFUSE_MODE: u32 = 1u;
// fs_phong for mirror-like materials (reflectivity > 0) or not: the same masked-branch cost.
override MIRROR: bool = true;
// With MIRROR: the reflection is glossy (`reflection_shininess`), read from the glossy cube.
override GLOSSY: bool = false;
// MSAA samples per pixel of the target (1, 2, 4, 8): fs_sphere tests each sample's ray.
override SAMPLES: u32 = 1u;
// Cube lookups a mirror pixel averages over its footprint (1 or 4, `[render] reflection_taps`).
override REFLECTION_TAPS: u32 = 4u;
// The draw's reflection model (a LIGHTING_ code), fixed per pipeline: a per-pixel branch on
// the material's model ran both specular powers under a lane mask; with the model constant the
// frame of assets/dynamic.toml went from 86 to 80 ms at 1280x720 on llvmpipe. (The light count
// stays a uniform: as a constant too it made the capture faces 3x slower, unexplained;
// docs/benchmarks.md.)
override LIGHTING: u32 = 0u;
// The scene has live occluders (`occlusion = "baked"` with moving objects, or `"live"`): without
// them the occluder loops are not compiled in (their setup alone cost ~7 ms a frame).
override LIVE_OCCLUSION: bool = false;
// fs_sphere writes the exact hit's depth (false: the bounding mesh's, at most 0.12 % of the
// radius nearer with 64 segments). Off on llvmpipe: Mesa 22.3's lavapipe leaks about 1 MB a
// draw whose fragment shader writes a depth of its own (docs/reliability.md, "Soak"); the
// constant folds the write to the rasterised depth, which it does not leak on.
override SPHERE_DEPTH: bool = true;
// Capture faces: alpha holds the drawn surface's distance from the capture's centre (the
// distance impostor `parallax_dir` reads; the background writes AT_INFINITY).
override WRITE_DISTANCE: bool = false;
// Steps of `parallax_dir` (docs/reflections.md; 0 = looked up from the capture's centre).
override PARALLAX_STEPS: u32 = 4u;
// Exact spheres anti-aliased by their analytic coverage (docs/antialiasing.md, "Analytic
// coverage"): the camera's single-sample pass. fs_sphere's alpha is the fraction of the pixel
// the sphere's disc covers, blended over what was drawn behind it (these draws come after the
// background, back to front), and vs_main moves the bounding mesh's rim out by a pixel and a
// half on screen so that every pixel the disc touches is shaded. A plane's square (fs_phong)
// the same at its border (`plane_coverage`; planes are drawn first of these).
override COVERAGE: bool = false;
// A covered plane's interior, drawn opaque before the background (src/render/pipelines.rs
// `interior`): only the pixels it covers whole, so that the background skips them; its late,
// blended draw then shades only the border (its interior fails the Less depth test).
override PLANE_INTERIOR: bool = false;

struct World {
    position: vec3<f32>,
    normal: vec3<f32>,
    shade_pos: vec3<f32>,
    occlusion: f32,
    occlusion_uv: vec2<f32>,
    local_light: vec3<f32>,
    uv: vec4<f32>,
    tangent: vec4<f32>,
    color: vec4<f32>,
}

fn to_world(vin: Vertex) -> World {
    return World(
        (object.model * vec4<f32>(vin.position, 1.0)).xyz,
        (object.normal_model * vec4<f32>(vin.normal, 0.0)).xyz,
        (object.model * vec4<f32>(vin.shade_pos, 1.0)).xyz,
        vin.occlusion,
        vin.occlusion_uv,
        vin.local_light,
        vin.uv,
        vec4<f32>((object.model * vec4<f32>(vin.tangent.xyz, 0.0)).xyz, vin.tangent.w),
        vin.color);
}

// ---- surface textures (src/render/surfaces.rs, docs/pbr.md "Textures") ----

// Per slot (SLOT_BASE … SLOT_EMISSIVE) two rows of its KHR_texture_transform, the first's w the
// TEXCOORD set; params: normal scale, occlusion strength, alpha cutoff, base colour alpha;
// flags: the slots present (bits), alpha mode (0 opaque, 1 mask, 2 blend), unlit, double-sided.
struct Surface {
    slots: array<vec4<f32>, 10>,
    params: vec4<f32>,
    flags: vec4<u32>,
}
@group(3) @binding(0) var<uniform> surface: Surface;
@group(3) @binding(1) var base_color_map: texture_2d<f32>;
@group(3) @binding(2) var metal_rough_map: texture_2d<f32>;
@group(3) @binding(3) var normal_map: texture_2d<f32>;
@group(3) @binding(4) var occlusion_map: texture_2d<f32>;
@group(3) @binding(5) var emissive_map: texture_2d<f32>;
@group(3) @binding(6) var base_color_sampler: sampler;
@group(3) @binding(7) var metal_rough_sampler: sampler;
@group(3) @binding(8) var normal_sampler: sampler;
@group(3) @binding(9) var occlusion_sampler: sampler;
@group(3) @binding(10) var emissive_sampler: sampler;

const SLOT_BASE: u32 = 0u;
const SLOT_METAL_ROUGH: u32 = 1u;
const SLOT_NORMAL: u32 = 2u;
const SLOT_OCCLUSION: u32 = 3u;
const SLOT_EMISSIVE: u32 = 4u;

// Packed slots (src/render/surfaces.rs `texture_bits`, docs/pbr.md "Packed slots"): one lookup
// serves two slots that read alike.
const PACKED_MR: u32 = 5u;         // metal-rough's G, B in the normal texel's B, A
const PACKED_OCCLUSION: u32 = 6u;  // occlusion in the emissive texel's A
const OCCLUSION_IN_MR: u32 = 7u;   // occlusion is the metal-rough texel's R (one ORM image)

// The slots the draw's surface looks up, and how they are packed, as bits (a pipeline constant:
// every texture lookup a pipeline holds runs on llvmpipe, taken or not; an untextured `pbr`
// draw holds none).
override TEXTURES: u32 = 0u;
fn has_slot(k: u32) -> bool { return (TEXTURES & (1u << k)) != 0u; }

// Where slot k reads: its TEXCOORD set through its transform, uv' = M (u, v, 1).
fn slot_uv(k: u32, uv: vec4<f32>) -> vec2<f32> {
    let r0 = surface.slots[2u * k];
    let r1 = surface.slots[2u * k + 1u];
    let st = select(uv.xy, uv.zw, r0.w > 0.5);
    return vec2<f32>(dot(r0.xyz, vec3<f32>(st, 1.0)), dot(r1.xyz, vec3<f32>(st, 1.0)));
}

// The five slots' texels at a point (neutral where the surface has none: white, the flat
// normal). Fragments sample with the pixel's own derivatives (textureSampleGrad's explicit
// ones made llvmpipe choose a mip per pixel: twice the cost); vertices read mip 0.
struct Texels { base: vec4<f32>, metal_rough: vec4<f32>, normal: vec4<f32>, occlusion: vec4<f32>, emissive: vec4<f32> }
const NEUTRAL_NORMAL: vec4<f32> = vec4<f32>(0.5, 0.5, 1.0, 1.0);

fn texels_fragment(uv: vec4<f32>) -> Texels {
    var t = Texels(vec4<f32>(1.0), vec4<f32>(1.0), NEUTRAL_NORMAL, vec4<f32>(1.0), vec4<f32>(1.0));
    if (has_slot(SLOT_BASE)) { t.base = textureSample(base_color_map, base_color_sampler, slot_uv(SLOT_BASE, uv)); }
    if (has_slot(SLOT_METAL_ROUGH)) { t.metal_rough = textureSample(metal_rough_map, metal_rough_sampler, slot_uv(SLOT_METAL_ROUGH, uv)); }
    if (has_slot(SLOT_NORMAL)) { t.normal = textureSample(normal_map, normal_sampler, slot_uv(SLOT_NORMAL, uv)); }
    if (has_slot(SLOT_OCCLUSION)) { t.occlusion = textureSample(occlusion_map, occlusion_sampler, slot_uv(SLOT_OCCLUSION, uv)); }
    if (has_slot(SLOT_EMISSIVE)) { t.emissive = textureSample(emissive_map, emissive_sampler, slot_uv(SLOT_EMISSIVE, uv)); }
    return unpack(t);
}

fn texels_vertex(uv: vec4<f32>) -> Texels {
    var t = Texels(vec4<f32>(1.0), vec4<f32>(1.0), NEUTRAL_NORMAL, vec4<f32>(1.0), vec4<f32>(1.0));
    if (has_slot(SLOT_BASE)) { t.base = textureSampleLevel(base_color_map, base_color_sampler, slot_uv(SLOT_BASE, uv), 0.0); }
    if (has_slot(SLOT_METAL_ROUGH)) { t.metal_rough = textureSampleLevel(metal_rough_map, metal_rough_sampler, slot_uv(SLOT_METAL_ROUGH, uv), 0.0); }
    if (has_slot(SLOT_NORMAL)) { t.normal = textureSampleLevel(normal_map, normal_sampler, slot_uv(SLOT_NORMAL, uv), 0.0); }
    if (has_slot(SLOT_OCCLUSION)) { t.occlusion = textureSampleLevel(occlusion_map, occlusion_sampler, slot_uv(SLOT_OCCLUSION, uv), 0.0); }
    if (has_slot(SLOT_EMISSIVE)) { t.emissive = textureSampleLevel(emissive_map, emissive_sampler, slot_uv(SLOT_EMISSIVE, uv), 0.0); }
    return unpack(t);
}

// The packed slots' texels from the lookups that carry them. A packed normal keeps x, y; its z
// is the unit vector's (as a two-channel normal map's).
fn unpack(looked_up: Texels) -> Texels {
    var t = looked_up;
    if (has_slot(PACKED_MR)) {
        t.metal_rough = vec4<f32>(1.0, t.normal.b, t.normal.a, 1.0);
        let xy = t.normal.rg * 2.0 - 1.0;
        t.normal = vec4<f32>(t.normal.rg, 0.5 + 0.5 * sqrt(max(1.0 - dot(xy, xy), 0.0)), 1.0);
    }
    if (has_slot(PACKED_OCCLUSION)) {
        t.occlusion = vec4<f32>(t.emissive.a);
        t.emissive.a = 1.0;
    }
    if (has_slot(OCCLUSION_IN_MR)) { t.occlusion = vec4<f32>(t.metal_rough.r); }
    return t;
}

// What the material is at a surface point: its factors times its textures and COLOR_0, and the
// normal bent by the normal map (tangent frame from the vertex: the file's or MikkTSpace's).
struct SurfacePoint {
    n: vec3<f32>,
    base: vec3<f32>,
    alpha: f32,
    metallic: f32,
    rough: f32,
    occlusion: f32,   // the occlusion texture's, 1 + strength (R − 1)
    emissive: vec3<f32>,
}

fn surface_point(n_in: vec3<f32>, front: bool, t: Texels, tangent: vec4<f32>, color: vec4<f32>) -> SurfacePoint {
    let m = object.material;
    var n = normalize(n_in);
    if (!front) { n = -n; }
    var base = m.base_color * color * t.base;
    base.a *= surface.params.w;
    let occlusion = 1.0 + surface.params.y * (t.occlusion.r - 1.0);
    if (has_slot(SLOT_NORMAL) && dot(tangent.xyz, tangent.xyz) > 0.0) {
        var tn = t.normal.xyz * 2.0 - 1.0;
        tn = vec3<f32>(tn.xy * surface.params.x, tn.z);
        let tt = normalize(tangent.xyz - n * dot(n, tangent.xyz));
        let b = cross(n, tt) * select(1.0, -1.0, tangent.w < 0.0);
        let bent = tt * tn.x + b * tn.y + n * tn.z;
        if (dot(bent, bent) > 1e-12) { n = normalize(bent); }
    }
    return SurfacePoint(n, base.rgb, base.a, clamp(m.pbr.x * t.metal_rough.b, 0.0, 1.0),
                        clamp(m.pbr.y * t.metal_rough.g, 0.0, 1.0), occlusion, m.emissive.rgb * t.emissive.rgb);
}

// The factors alone (exact spheres: no texture coordinates).
fn factors_point(n: vec3<f32>) -> SurfacePoint {
    let m = object.material;
    return SurfacePoint(normalize(n), m.base_color.rgb, m.base_color.a * surface.params.w, m.pbr.x, m.pbr.y, 1.0, m.emissive.rgb);
}

// ---- live occlusion (docs/occlusion.md) ----

// The cosine-weighted fraction of the hemisphere around n that the sphere (c, r) hides from p:
// the sphere's form factor. Above the horizon it is cos θ · (r/d)² (θ the angle from n to the
// centre, d its distance); where the horizon cuts the sphere, the cut is integrated exactly
// (the closed form of the spherical cap clipped by a plane, as in Quilez's sphere occlusion).
fn sphere_occlusion(p: vec3<f32>, n: vec3<f32>, c: vec3<f32>, r: f32) -> f32 {
    let to_c = c - p;
    let d = length(to_c);
    let cos_t = dot(n, to_c) / d;
    let h = d / r;                  // > 1 outside the sphere
    let h2 = h * h;
    let k2 = 1.0 - h2 * cos_t * cos_t;
    if (k2 <= 0.0) {
        return max(cos_t, 0.0) / h2;   // wholly above (or below) the horizon
    }
    let s = sqrt(max(1.0 - cos_t * cos_t, 1e-12));
    let a = cos_t * acos(clamp(-cos_t * sqrt(h2 - 1.0) / s, -1.0, 1.0)) - sqrt(k2 * (h2 - 1.0));
    return clamp((a / h2 + atan(sqrt(k2 / (h2 - 1.0)))) / PI, 0.0, 1.0);
}

// Visibility of the environment at p (normal n) past the live occluders: the moving spheres
// always, the static spheres and planes when this object has no bake of them. A sphere that p
// lies on (the object itself, or a bounding sphere around it) is skipped.
fn live_visibility(p: vec3<f32>, n_in: vec3<f32>) -> f32 {
    if (!LIVE_OCCLUSION || object.occlusion.y > 0.5) { return 1.0; }
    let n = normalize(n_in);
    var v = 1.0;
    var count = occluders.counts.x;
    if (object.occlusion.x > 0.5) { count += occluders.counts.y; }
    for (var i = 0u; i < min(count, MAX_OCCLUDER_SPHERES); i++) {
        let s = occluders.spheres[i];
        if (distance(p, s.xyz) > s.w * 1.001 + 1e-4) {
            v *= 1.0 - sphere_occlusion(p, n, s.xyz, s.w);
        }
    }
    if (object.occlusion.x > 0.5) {
        for (var i = 0u; i < min(occluders.counts.z, MAX_OCCLUDER_PLANE_ROWS / 2u); i++) {
            let pl = occluders.planes[2u * i];
            let extent = occluders.planes[2u * i + 1u];
            let above = dot(pl.xyz, p) - pl.w;          // signed distance to the plane
            let foot = p - above * pl.xyz;
            // over the plane (a box test in world axes: exact for axis-aligned planes), not on it
            if (abs(above) > 1e-3 && all(abs(foot - extent.xyz) <= vec3<f32>(extent.w + 1e-3))) {
                let m = select(-pl.xyz, pl.xyz, above > 0.0);   // the plane's normal on p's side
                v *= 0.5 * (1.0 + clamp(dot(n, m), -1.0, 1.0));
            }
        }
    }
    return v;
}

// Everything a point receives: ambient + direct lights + diffuse IBL, blended with the mirror
// reflection by `reflectivity`. `env` is the environment radiance along reflect(-v, n);
// `occlusion` the point's cosine-weighted visibility of the environment (docs/dissertation.md,
// §5.4.2.1: the irradiance modulated by the ambient-occlusion map) in `.a`, and in `.rgb` the baked
// light of the local scene, ΔE, added to the irradiance (E = V·E_env(n) + ΔE; 0 without the bake).
fn shade(p: vec3<f32>, n_in: vec3<f32>, env: vec3<f32>, occlusion: vec4<f32>) -> vec3<f32> {
    let n = normalize(n_in);
    let v = to_viewer(p);
    var c = object.material.ambient.rgb * frame.ambient.rgb;                 // eq. 5-7
    for (var i = 0u; i < frame.flags.x; i++) {
        c += phong_direct(lights[i], object.material, LIGHTING, p, n, v);    // eq. 5-8
    }
    // Lambert under the probe: albedo * E(n) / pi
    if (DIFFUSE_MODE == DIFFUSE_SH) {
        let e = env_irradiance(irradiance_sh, n);
        c += occlusion.a * (object.material.diffuse.rgb * e / PI);
        // ΔE takes away at most what is there (the bake's noise and the SH's ringing disagree)
        c += object.material.diffuse.rgb * max(occlusion.rgb, -occlusion.a * e) / PI;
    } else if (DIFFUSE_MODE == DIFFUSE_IRRADIANCE_MAP) {
        // the map leaves the dominant light out where it was made at load (as the SH does; a
        // prefiltered folder's has all of it and no light: light.rgb = 0)
        let light = irradiance_sh.light.rgb * max(dot(n, irradiance_sh.light_cone.xyz), 0.0);
        let e = textureSampleLevel(irradiance_cube, env_sampler, n, 0.0).rgb + light;
        c += occlusion.a * (object.material.diffuse.rgb * e / PI);
        c += object.material.diffuse.rgb * max(occlusion.rgb, -occlusion.a * e) / PI;
    }
    return mix(c, env, object.material.params.y);
}

// The environment seen in a mirror pixel whose reflected ray is r, r_dx and r_dy its change
// across one pixel. A curved mirror minifies the environment anisotropically (on a sphere far
// more across the silhouette than along it), and one trilinear lookup takes its mip from the
// longer axis: blurred one way, aliased near the edge. Four lookups on a rotated grid inside
// the footprint, each with a quarter of it, are a 2x2 supersample of the reflection alone.
fn mirror_radiance(r: vec3<f32>, r_dx: vec3<f32>, r_dy: vec3<f32>) -> vec3<f32> {
    if (REFLECTION_TAPS == 1u) {
        return textureSampleGrad(env_cube, env_sampler, r, r_dx, r_dy).rgb;
    }
    var offsets = array(vec2(-0.125, -0.375), vec2(0.375, -0.125), vec2(-0.375, 0.125), vec2(0.125, 0.375));
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < 4u; i++) {
        let o = offsets[i];
        let ri = r + o.x * r_dx + o.y * r_dy;
        sum += textureSampleGrad(env_cube, env_sampler, ri, 0.5 * r_dx, 0.5 * r_dy).rgb;
    }
    return 0.25 * sum;
}

// Lobe widths add as variances: the Phong lobe of exponent n spreads 1/n per axis (cos^n θ ≈
// exp(-n θ²/2)), a pixel's footprint |dr|²/12 (a box of the reflected ray's change across it),
// a light the mean 1 - d·dir of its cone (sh_project.wgsl). The exponent of their sum:
fn widened(n: f32, variance: f32) -> f32 {
    return 1.0 / (1.0 / max(n, 1e-6) + variance);
}

// The dominant light's glossy reflection (src/ibl/glossy.rs: it is masked out of the glossy
// cube): its cone's radiance integral E_light through the lobe widened by its spread, for the
// material's own n, (n'+1)/(2π) max(r·dir, 0)^n' E_light. Zero where there is no light.
fn light_lobe(r: vec3<f32>, n: f32, footprint: f32) -> vec3<f32> {
    let light = irradiance_sh.light;
    let cone = irradiance_sh.light_cone;
    if (cone.w > 1.0) { return vec3<f32>(0.0); }
    let m = widened(n, light.w + footprint);
    return light.rgb * ((m + 1.0) / TWO_PI * pow(max(dot(r, cone.xyz), 0.0), m));
}

// The environment reflected through the normalised Phong lobe of exponent n about r: the
// glossy cubes (src/ibl/glossy.rs) at the two rungs around n widened by the pixel's footprint
// (glossy_lookup), plus the dominant light's lobe. Lobes sharper than level 0's blend it with the
// mirror (by the same mean rule as glossy_lookup).
fn glossy_radiance(r: vec3<f32>, n: f32, r_dx: vec3<f32>, r_dy: vec3<f32>) -> vec3<f32> {
    let top = f32(textureDimensions(glossy_a).x);
    let levels = f32(textureNumLevels(glossy_a));
    let footprint = max(dot(r_dx, r_dx), dot(r_dy, r_dy)) / 12.0;
    let nf = widened(n, footprint);
    let at = glossy_lookup(nf, top, levels);
    let a = textureSampleLevel(glossy_a, env_sampler, r, at.lod_a).rgb;
    let b = textureSampleLevel(glossy_b, env_sampler, r, at.lod_b).rgb;
    let g = mix(a, b, at.weight_b) + light_lobe(r, n, footprint);
    let n0 = glossy_rung_shininess(top, 0.0);
    if (nf <= n0) { return g; }
    let mirror = textureSampleGrad(env_cube, env_sampler, r, r_dx, r_dy).rgb;
    return mix(mirror, g, (n0 + 2.0) / (nf + 2.0));
}

// The distance impostor (Szirmay-Kalos, Aszódi, Lazányi & Premecz, "Approximate ray-tracing
// on the GPU with distance impostors", Eurographics 2005; docs/reflections.md). A live
// capture is a picture of the local scene from its centre c, and its alpha holds each
// texel's distance ρ = |q − c| of the surface q drawn there. Looked up by r alone it shows
// what c sees along r: right only for what is infinitely far. The ray from the shading point
// x, p(t) = o + t·r (o = x − c), meets that surface where g(t) = |p| − ρ(p/|p|) turns from
// negative (in front of what c sees there) to positive (behind it).
//  - A linear search at t = s·a/(1 − a), a = i/(N + 1), i = 1 … N (N = PARALLAX_STEPS,
//    s = 2 |o|, the object's own size: it reaches N·s), and one step far out, finds a sign
//    change;
//  - PARALLAX_BISECTIONS halvings narrow it. A surface crosses g continuously, so the bracket's
//    g closes with it and the hit is interpolated there (regula falsi); a jump that stays open
//    is a silhouette seen from c, which the ray passes behind, and the search goes on.
//  - Without a hit, a ray that met nothing leaves for the background along r. One that went
//    behind something meets what the capture does not hold: w = 1 says so, and a mirror reads
//    the static probe along r there (the lobes of glossy and pbr lookups keep r).
// What c cannot see (the far side of a neighbour) the ray cannot hit (docs/reflections.md,
// "Where it fails"). One lookup in one loop, branch-free: lavapipe of Mesa 22.3 crashed on
// searches with a second lookup site, an inner loop, a `break` or a `return`. The loop's own
// condition ends it once the lane is done (a hit, or every step taken without a bracket to
// narrow): llvmpipe leaves a loop when no lane of the group is left in it, which saved 12 % of
// the dynamic scene's forward pass (docs/benchmarks.md, "The distance correction's search").
const PARALLAX_BISECTIONS: u32 = 4u;

fn parallax_dir(x: vec3<f32>, r: vec3<f32>) -> vec4<f32> {
    if (object.capture.w == 0.0) {
        return vec4<f32>(r, 0.0);
    }
    let o = x - object.capture.xyz;
    let lo = length(o);
    let s = 2.0 * lo;
    let da = 1.0 / f32(PARALLAX_STEPS + 1u);
    var a = 0.0;            // the linear search's parameter
    var ta = 0.0;           // the bracket [ta, tb] and g at its ends
    var fa = -lo;           // g(0) < 0: the shading point is in front of what its capture shows
    var tb = 0.0;
    var fb = 0.0;
    var halving = 0.0;      // > 0: narrowing a sign change (1 + the halvings done)
    var met = 0.0;          // 1: a sign change was met
    var done = 0.0;         // 1: a hit, at t_hit
    var t_hit = 0.0;
    let last_a = 1.0 - da / 256.0;
    for (var i = 0u; i < PARALLAX_STEPS + 1u + 2u * PARALLAX_BISECTIONS && done == 0.0 && (halving > 0.0 || a < last_a); i++) {
        let narrowing = halving > 0.0;
        // N steps, then one far out (a → 1, t ~ 2300 s): whether c sees past the ray's end
        let a_next = select(a + da, last_a, a + da > 1.0 - 0.5 * da);
        let steps_left = a < last_a;
        let live = done == 0.0 && (narrowing || steps_left);
        let step = live && !narrowing;
        a = select(a, a_next, step);
        let t = select(min(s * a / (1.0 - a), 0.25 * AT_INFINITY), 0.5 * (ta + tb), narrowing);
        let p = o + t * r;
        let l = max(length(p), 1e-12);
        let f = l - textureSampleLevel(env_cube, env_sampler, p / l, 0.0).a;
        let front = f < 0.0;
        // narrowing: keep the half with the sign change
        let half = live && narrowing;
        ta = select(ta, t, half && front);
        fa = select(fa, f, half && front);
        tb = select(tb, t, half && !front);
        fb = select(fb, f, half && !front);
        halving = select(halving, halving + 1.0, half);
        let decide = half && halving > f32(PARALLAX_BISECTIONS);
        let closes = fb - fa <= 2.0 * (tb - ta) + 0.05 * length(o + tb * r);
        t_hit = select(t_hit, ta - fa * (tb - ta) / max(fb - fa, 1e-12), decide && closes);
        done = select(done, 1.0, decide && closes);
        halving = select(halving, 0.0, decide);
        ta = select(ta, tb, decide && !closes);   // a silhouette: go on behind it
        fa = select(fa, fb, decide && !closes);
        // searching: a point in front moves the bracket's near end; the first one behind opens it
        let opens = step && !front && fa < 0.0;
        tb = select(tb, t, opens);
        fb = select(fb, f, opens);
        halving = select(halving, 1.0, opens);
        met = select(met, 1.0, opens);
        ta = select(ta, t, step && !opens);
        fa = select(fa, f, step && !opens);
    }
    let hit_dir = normalize(o + t_hit * r);
    return select(vec4<f32>(r, met), vec4<f32>(hit_dir, 0.0), done > 0.0);
}

// A capture face's alpha: the surface's distance from the capture's centre (WRITE_DISTANCE),
// unless it is blended (`alpha` then weighs the colour and the blend keeps the distance behind).
fn target_alpha(alpha: f32, blended: bool, frag: vec4<f32>) -> f32 {
    if (!WRITE_DISTANCE || blended) {
        return alpha;
    }
    let q = frame.inv_view_proj * vec4<f32>(pixel_ndc(frag.xy), frag.z, 1.0);
    return length(q.xyz / q.w - frame.eye.xyz);
}

// What a reflecting pixel sees along r, tinted by the material: the mirror image, or (GLOSSY)
// the glossy one.
fn reflected_radiance(r: vec3<f32>, r_dx: vec3<f32>, r_dy: vec3<f32>) -> vec3<f32> {
    if (GLOSSY) {
        return object.material.reflection.rgb * glossy_radiance(r, object.material.reflection.w, r_dx, r_dy);
    }
    return object.material.reflection.rgb * mirror_radiance(r, r_dx, r_dy);
}

// What a mirror pixel sees: `seen` from parallax_dir for the geometric mirror direction r —
// its capture along the corrected direction, or where the capture cannot see (w = 1) the
// static probe along r (a mirror; a glossy lobe stays with the capture).
fn seen_radiance(seen: vec4<f32>, r: vec3<f32>, r_dx: vec3<f32>, r_dy: vec3<f32>) -> vec3<f32> {
    let local = reflected_radiance(seen.xyz, r_dx, r_dy);
    if (GLOSSY) {
        return local;
    }
    let far = object.material.reflection.rgb * textureSampleGrad(probe_cube, env_sampler, r, r_dx, r_dy).rgb;
    return select(local, far, seen.w > 0.5);
}

fn reflect_dir(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let v = to_viewer(p);
    return reflect(-v, normalize(n));
}

// ---- `pbr`: glTF 2.0 metallic-roughness (common.wgsl's BRDF; docs/pbr.md) ----

// The environment through the GGX lobe of perceptual roughness `rough` about r, the split sum's
// first factor: the two rungs around it (src/ibl/ggx.rs) blended by α², as the lobe's variance
// (for a narrow GGX lobe about α²/2 per axis in h) is the mixture's: linear in r, r = 0.05
// would be half mirror and half the r = 0.1 lobe, four times too wide. Rung 0 is the radiance
// cube read as a mirror (with the pixel's footprint r_dx, r_dy); it alone holds the dominant
// light, which the other rungs leave to `pbr_light` (`light_share` is the light's share).
// Branch-free, four lookups: llvmpipe runs every side of a branch under a lane mask, and the
// three-way branch cost six.
struct Prefiltered { radiance: vec3<f32>, light_share: f32 }
fn ggx_prefiltered(r: vec3<f32>, rough: f32, r_dx: vec3<f32>, r_dy: vec3<f32>) -> Prefiltered {
    let top = f32(GGX_SHARP_LEVELS + GGX_ROUGH_LAYERS);
    let sharp = f32(GGX_SHARP_LEVELS);
    let x = clamp(rough / GGX_ROUGHNESS_STEP, 0.0, top);
    let k = min(floor(x), top - 1.0);          // the rung below (k + 1 above)
    let lo = pow(k * GGX_ROUGHNESS_STEP, 4.0);
    let hi = pow((k + 1.0) * GGX_ROUGHNESS_STEP, 4.0);
    let t = clamp((pow(rough, 4.0) - lo) / (hi - lo), 0.0, 1.0);   // rung k + 1's weight
    // the sharp cube's mip for rungs 1 … sharp (the pair k, k + 1 when both are in it)
    let sharp_lod = clamp(k - 1.0 + t, 0.0, sharp - 1.0);
    let s = textureSampleLevel(ggx_sharp, env_sampler, r, sharp_lod).rgb;
    // the rough array's layers for rungs sharp + 1 …: rung k + 1 and, above the first, rung k
    let layer_hi = i32(clamp(k - sharp, 0.0, f32(GGX_ROUGH_LAYERS) - 1.0));
    let layer_lo = max(layer_hi - 1, 0);
    let a_hi = textureSampleLevel(ggx_rough, env_sampler, r, layer_hi, 0.0).rgb;
    let a_lo = textureSampleLevel(ggx_rough, env_sampler, r, layer_lo, 0.0).rgb;
    let mirror = textureSampleGrad(env_cube, env_sampler, r, r_dx, r_dy).rgb;
    var c = s;                                                   // 1 ≤ k < sharp
    c = select(c, mix(mirror, s, t), k < 1.0);                   // k = 0: the mirror and rung 1
    c = select(c, mix(s, a_hi, t), k >= sharp);                  // k = sharp: its last mip, layer 0
    c = select(c, mix(a_lo, a_hi, t), k > sharp);                // both in the array
    return Prefiltered(c, select(1.0, t, k < 1.0));
}

// Specular samples per pixel of `pbr` materials: 0 for the split sum (prefiltered rungs × DFG),
// else the BRDF integral itself estimated with this many GGX samples and filtered lookups.
override PBR_SAMPLES: u32 = 0u;
// Under the split sum, the rim (n·v below RIM_NV_HI) integrates its specular with this many
// samples instead, blended in from RIM_NV_HI down to RIM_NV_LO: at grazing angles the lobe the
// view sees is stretched furthest from the split sum's n = v = R lobe (docs/pbr.md, "The rim").
override PBR_RIM_SAMPLES: u32 = 0u;
const RIM_NV_LO: f32 = 0.1;
const RIM_NV_HI: f32 = 0.3;
// The surface is alphaMode MASK: only its pipelines hold the `discard` (which turns early depth
// testing off for the draw).
override ALPHA_MASK: bool = false;

// ∫ L(l) f_spec(l, v) (n·l) dl by sampling the GGX normals the view sees (Dupuy & Benyoub
// 2023's spherical caps for Heitz 2018's VNDF) with filtered lookups (Colbert & Křivánek 2007):
// the lobe the view sees, stretched at grazing angles, which the split sum's n = v = R lobe is
// not. It reads the radiance without the dominant light (`ggx_source`; `pbr_light` adds it).
// With l from the VNDF, D V (n·l) / pdf(l) = 2 V (n·l) (n·v + √(α² + (1 − α²)(n·v)²)),
// pdf(l) = D(h) G1(v) / (4 n·v).
fn pbr_sampled(s: PbrSurface, count: u32) -> vec3<f32> {
    let frame_n = tangent_frame(s.n);
    let v_local = transpose(frame_n) * s.v;
    let size = f32(textureDimensions(ggx_source).x);
    let texel_omega = 4.0 * PI / (6.0 * size * size);
    let max_lod = f32(textureNumLevels(ggx_source)) - 1.0;
    let a = max(s.a, 1e-4);
    let root = sqrt(a * a + (1.0 - a * a) * s.n_dot_v * s.n_dot_v);
    let g1 = 2.0 * s.n_dot_v / (s.n_dot_v + root);
    let wv = normalize(vec3<f32>(a * v_local.x, a * v_local.y, v_local.z));
    var s1 = vec3<f32>(0.0);
    var s2 = vec3<f32>(0.0);
    for (var i = 0u; i < count; i++) {
        let u = hammersley(i, count);
        let phi = TWO_PI * u.x;
        let z = (1.0 - u.y) * (1.0 + wv.z) - wv.z;
        let sin_t = sqrt(clamp(1.0 - z * z, 0.0, 1.0));
        let cap = vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), z) + wv;
        let h_local = normalize(vec3<f32>(a * cap.x, a * cap.y, max(cap.z, 0.0)));
        let h = frame_n * h_local;
        let vh = dot(s.v, h);
        let l = 2.0 * vh * h - s.v;
        let nl = dot(s.n, l);
        if (nl <= 0.0 || vh <= 0.0) { continue; }
        let pdf = ggx_d(max(h_local.z, 1e-6), a) * g1 / (4.0 * s.n_dot_v);
        let omega_s = 1.0 / (f32(count) * max(pdf, 1e-30));
        let lod = clamp(0.5 * log2(omega_s / texel_omega) + GLOSSY_LOD_BIAS, 0.0, max_lod);
        let radiance = textureSampleLevel(ggx_source, env_sampler, l, lod).rgb;
        let w = 2.0 * smith_visibility(nl, s.n_dot_v, a) * nl * (s.n_dot_v + root);
        s1 += radiance * w;
        s2 += radiance * (w * schlick_weight(vh));
    }
    return (s.f0 * s1 + (1.0 - s.f0) * s2) / f32(max(count, 1u)) * s.compensation;
}

// What the surface point needs of its material, once.
struct PbrSurface {
    n: vec3<f32>,
    v: vec3<f32>,
    n_dot_v: f32,
    c_diff: vec3<f32>,      // base · (1 − metallic)
    f0: vec3<f32>,          // mix(dielectric F0, base, metallic)
    a: f32,                 // α = r²
    rough: f32,
    compensation: vec3<f32>, // 1 + F0 (1/E_ss − 1): the energy multiple scattering would add
    dfg: vec4<f32>,          // the DFG table at (n·v, r): A, B, C and the centroid's lean
}

fn pbr_surface(p: vec3<f32>, pt: SurfacePoint) -> PbrSurface {
    let m = object.material;
    let n = pt.n;
    let v = to_viewer(p);
    let base = pt.base;
    let metallic = pt.metallic;
    let rough = pt.rough;
    let nv = clamp(dot(n, v), 1e-4, 1.0);
    let f0 = mix(vec3<f32>(m.pbr.z), base, metallic);
    let dfg = textureSampleLevel(dfg_table, env_sampler, dfg_uv(nv, rough), 0.0);
    let e_ss = max(dfg.x + dfg.y, 1e-3);
    return PbrSurface(n, v, nv, base * (1.0 - metallic), f0, rough * rough, rough, 1.0 + f0 * (1.0 / e_ss - 1.0), dfg);
}

// The BRDF (specification Appendix B) times n·l for light from l: diffuse and specular apart.
struct Reflected { diffuse: vec3<f32>, specular: vec3<f32> }
fn pbr_brdf_cos(s: PbrSurface, l: vec3<f32>, a_spec: f32) -> Reflected {
    let nl = dot(s.n, l);
    if (nl <= 0.0) { return Reflected(vec3<f32>(0.0), vec3<f32>(0.0)); }
    let h = normalize(l + s.v);
    let vh = max(dot(s.v, h), 0.0);
    let fc = schlick_weight(vh);
    let f = s.f0 + (1.0 - s.f0) * fc;
    let spec = f * (ggx_d(max(dot(s.n, h), 0.0), a_spec) * smith_visibility(nl, s.n_dot_v, s.a)) * s.compensation;
    return Reflected((1.0 - f) * s.c_diff / PI * nl, spec * nl);
}

// A scene light through the BRDF. Its `color` is what a white Lambert surface facing it
// reflects (phong_direct), so its irradiance is π·color. α is kept above 0.002: a point light
// in a perfect mirror is a single texel of infinite radiance.
fn pbr_direct(light: Light, p: vec3<f32>, s: PbrSurface) -> vec3<f32> {
    let inc = light_incidence(light, p);
    let f = pbr_brdf_cos(s, inc.l, max(s.a, 0.002));
    return PI * light.color.rgb * inc.atten * (f.diffuse + f.specular);
}

// The dominant light (docs/stability.md), the cone the prefiltered rungs leave out, through the
// BRDF: a directional light of irradiance E_light whose spread (light.w, the mean 1 − d·dir of
// its cone) widens the distribution as variances add. The half vector turns half as far as l,
// so per axis α'²/2 = α²/2 + w/4 (for small angles D is a Gaussian of variance α²/2 in h).
// The specular normalised by α' keeps the light's energy, so the highlight is smooth at every
// roughness and a mirror shows the sun's disc blurred to its cone.
fn pbr_light(s: PbrSurface, footprint: f32) -> Reflected {
    let light = irradiance_sh.light;
    let cone = irradiance_sh.light_cone;
    if (cone.w > 1.0) { return Reflected(vec3<f32>(0.0), vec3<f32>(0.0)); }
    let a_light = sqrt(s.a * s.a + 0.5 * light.w + 0.25 * footprint);
    let f = pbr_brdf_cos(s, cone.xyz, a_light);
    return Reflected(light.rgb * f.diffuse, light.rgb * f.specular);
}

// Everything a `pbr` point sends to the eye: the scene's lights and the dominant one through the
// BRDF, the environment by the split sum (prefiltered radiance × (F0·A + B), energy-compensated),
// the diffuse from the irradiance with the Fresnel weight (1 − F0)(1 − C), the bake's ΔE, the
// emission. Occlusion (docs/pbr.md, "Occlusion"): the visibility V darkens the diffuse and,
// as specular occlusion (Lagarde & de Rousiers 2014), the environment's specular.
// `shift`: how the distance impostor moves the geometric mirror direction at p (parallax_dir's
// result less its input; zero without a capture), applied to the lobe's direction: computing
// it here, in this shader, crashed lavapipe (Mesa 22.3).
fn shade_pbr(p: vec3<f32>, pt: SurfacePoint, r_dx: vec3<f32>, r_dy: vec3<f32>, occlusion_in: vec4<f32>, shift: vec3<f32>) -> vec3<f32> {
    let m = object.material;
    if (surface.flags.z != 0u) {
        return pt.base;   // KHR_materials_unlit: the base colour is the radiance
    }
    let s = pbr_surface(p, pt);
    var occlusion = occlusion_in;
    occlusion.a *= pt.occlusion;
    var c = m.ambient.rgb * frame.ambient.rgb + pt.emissive;
    for (var i = 0u; i < frame.flags.x; i++) {
        c += pbr_direct(lights[i], p, s);
    }
    let dfg = s.dfg;
    let ao = occlusion.a;
    let spec_occlusion = clamp(pow(s.n_dot_v + ao, exp2(-16.0 * s.rough - 1.0)) - 1.0 + ao, 0.0, 1.0);
    // the lobe's dominant direction: the rougher, the nearer the normal (the split sum's n = v = R
    // lobe is centred on R; the true one leans towards n): the true lobe's centroid (the DFG
    // table's w) for sharp lobes, Lagarde & de Rousiers 2014's eq. 56 for rough ones
    // (docs/pbr.md, "The lookup direction")
    let r_mirror = reflect(-s.v, s.n);
    let lagarde = (1.0 - s.a) * (sqrt(1.0 - s.a) + s.a);   // (their "roughness" is α)
    let lean = mix(dfg.w, lagarde, clamp((s.rough - GGX_CENTROID_UNTIL) / (GGX_LAGARDE_FROM - GGX_CENTROID_UNTIL), 0.0, 1.0));
    let r = normalize(normalize(mix(s.n, r_mirror, lean)) + shift);
    let footprint = max(dot(r_dx, r_dx), dot(r_dy, r_dy)) / 12.0;
    let pre = ggx_prefiltered(r, s.rough, r_dx, r_dy);
    var light_share = 1.0;
    if (PBR_SAMPLES == 0u) {
        var spec = pre.radiance * (s.f0 * dfg.x + dfg.y) * s.compensation;
        light_share = pre.light_share;
        // (a pipeline constant: without a rim the pipeline holds no sample loop)
        if (PBR_RIM_SAMPLES > 0u) {
            let rim = 1.0 - smoothstep(RIM_NV_LO, RIM_NV_HI, s.n_dot_v);
            // a per-pixel trip count: lanes off the rim take no sample
            spec = mix(spec, pbr_sampled(s, select(0u, PBR_RIM_SAMPLES, rim > 0.0)), rim);
            light_share = mix(light_share, 1.0, rim);
        }
        c += spec_occlusion * spec;
    } else {
        c += spec_occlusion * pbr_sampled(s, PBR_SAMPLES);
    }
    let sun = pbr_light(s, footprint);
    c += ao * sun.diffuse + spec_occlusion * light_share * sun.specular;
    // the irradiance without the dominant light (which `pbr_light` brought, with its own Fresnel)
    var e = vec3<f32>(0.0);
    if (DIFFUSE_MODE == DIFFUSE_SH) {
        e = sh_irradiance(irradiance_sh.sh, s.n);
    } else if (DIFFUSE_MODE == DIFFUSE_IRRADIANCE_MAP) {
        e = textureSampleLevel(irradiance_cube, env_sampler, s.n, 0.0).rgb;
    }
    let diffuse = s.c_diff / PI * (1.0 - s.f0) * (1.0 - dfg.z);
    c += diffuse * (ao * e + max(occlusion.rgb, -ao * e));
    return c;
}

// ---- per-pixel (Phong shading) ----
struct VsOut {
    // invariant: the depth prepass and the shading pass must compute the same depth
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) occlusion: f32,
    @location(3) occlusion_uv: vec2<f32>,
    @location(4) local_light: vec3<f32>,
    @location(5) uv: vec4<f32>,
    @location(6) tangent: vec4<f32>,
    @location(7) color: vec4<f32>,
    @location(9) plane_st: vec2<f32>,   // a plane's (s, t) (COVERAGE; else 0)
}

// Is the draw a plane whose border COVERAGE draws?
fn is_plane() -> bool {
    return COVERAGE && dot(object.plane_u.xyz, object.plane_u.xyz) > 0.0;
}

// The fraction of the pixel a plane's square covers: per axis ½ + (1 − |s|) / |∇s| (the signed
// distance to that edge in pixels, as for a sphere's silhouette), the two axes multiplied (a
// corner's box filter). Called in uniform control flow (screen derivatives).
fn plane_coverage(st: vec2<f32>) -> f32 {
    let ds = length(vec2<f32>(dpdx(st.x), dpdy(st.x)));
    let dt = length(vec2<f32>(dpdx(st.y), dpdy(st.y)));
    let cs = clamp(0.5 + (1.0 - abs(st.x)) / max(ds, 1e-9), 0.0, 1.0);
    let ct = clamp(0.5 + (1.0 - abs(st.y)) / max(dt, 1e-9), 0.0, 1.0);
    return cs * ct;
}

@vertex
fn vs_main(vin: Vertex) -> VsOut {
    let w = to_world(vin);
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(w.position, 1.0);
    if (COVERAGE && object.sphere.w > 0.0) {
        // the rim's vertices 1.5 px away from the sphere's projected centre (the depth stays the
        // mesh's); the rest stay, so that the bake's interpolated attributes inside the disc are
        // where they were
        let c = frame.view_proj * object.model * vec4<f32>(object.sphere.xyz, 1.0);
        let away = out.clip.xy / out.clip.w - c.xy / c.w;
        let px = 3.0 / frame.viewport.zw;   // 1.5 px in NDC units (2 / size a pixel)
        let len = length(away * frame.viewport.zw);
        let rim = smoothstep(0.75, 0.95, 1.0 - abs(dot(normalize(w.normal), to_viewer(w.position))));
        if (len > 0.0 && c.w > 0.0 && out.clip.w > 0.0) {
            out.clip = vec4<f32>(out.clip.xy + away * frame.viewport.zw / len * px * (rim * out.clip.w), out.clip.zw);
        }
    }
    if (is_plane()) {
        // the border's vertices 1.5 px outwards on screen, along the square's own outward
        // direction (s or t = ±1; a corner both), and (s, t) carried along by as much, so that
        // every pixel the square touches is shaded and knows how far outside it lies
        let st = vec2<f32>(dot(object.plane_u.xyz, vin.position) + object.plane_u.w,
                           dot(object.plane_v.xyz, vin.position) + object.plane_v.w);
        out.plane_st = st;
        let edge = select(vec2<f32>(0.0), sign(st), abs(st) > vec2<f32>(0.999));
        if (any(edge != vec2<f32>(0.0)) && out.clip.w > 0.0) {
            // a small step outwards in the rest frame, and where it lands on screen
            let step = 1e-3 * normalize(edge.x * object.plane_u.xyz + edge.y * object.plane_v.xyz);
            let ahead = frame.view_proj * (object.model * vec4<f32>(vin.position + step, 1.0));
            let shift = ahead.xy / ahead.w - out.clip.xy / out.clip.w;   // NDC
            let len = length(shift * frame.viewport.zw * 0.5);   // pixels the step moves
            if (ahead.w > 0.0 && len > 0.0) {
                let k = 1.5 / len;
                out.clip = vec4<f32>(out.clip.xy + shift * (k * out.clip.w), out.clip.zw);
                out.plane_st = st + k * vec2<f32>(dot(object.plane_u.xyz, step), dot(object.plane_v.xyz, step));
            }
        }
    }
    out.world = w.position;
    out.normal = w.normal;
    out.occlusion = w.occlusion;
    out.occlusion_uv = w.occlusion_uv;
    out.local_light = w.local_light;
    out.uv = w.uv;
    out.tangent = w.tangent;
    out.color = w.color;
    return out;
}

@fragment
fn fs_phong(in: VsOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    // Only mirror-like materials pay for the cube lookup (a pipeline constant, see MIRROR).
    let r_geometric = reflect_dir(in.world, in.normal);
    var seen = vec4<f32>(r_geometric, 0.0);
    if (MIRROR || LIGHTING == LIGHTING_PBR) {
        seen = parallax_dir(in.world, r_geometric);
    }
    // the footprint of the mirror's own curvature: the corrected direction jumps at a
    // neighbour's silhouette, and its differences there would blur the neighbour across it
    let r_dx = dpdx(r_geometric);
    let r_dy = dpdy(r_geometric);
    // a plane's border: the fraction of the pixel its square covers (1 elsewhere)
    let cover = select(1.0, plane_coverage(in.plane_st), is_plane());
    if (cover <= 0.0 || (PLANE_INTERIOR && cover < 1.0)) {
        discard;
    }
    var env = vec3<f32>(0.0);
    if (MIRROR) {
        env = seen_radiance(seen, r_geometric, r_dx, r_dy);
    }
    var occlusion = baked(in.occlusion, in.local_light, in.occlusion_uv);
    occlusion.a *= live_visibility(in.world, in.normal);
    if (LIGHTING == LIGHTING_PBR) {
        let pt = surface_point(in.normal, front, texels_fragment(in.uv), in.tangent, in.color);
        if (ALPHA_MASK && pt.alpha < surface.params.z) {
            discard;   // alphaMode MASK
        }
        let blended = surface.flags.y == 2u;
        let alpha = target_alpha(select(1.0, pt.alpha, blended), blended, in.clip);
        return vec4<f32>(shade_pbr(in.world, pt, r_dx, r_dy, occlusion, seen.xyz - r_geometric), alpha * cover);
    }
    return vec4<f32>(shade(in.world, select(-in.normal, in.normal, front), env, occlusion), target_alpha(cover, false, in.clip));
}

// ---- exact spheres ----

// Sample positions within a pixel, from its top-left corner: Vulkan's standard sample
// locations (VkPhysicalDeviceLimits::standardSampleLocations; llvmpipe uses them too).
fn sample_position(i: u32) -> vec2<f32> {
    if (SAMPLES == 2u) {
        var p2 = array(vec2(0.75, 0.75), vec2(0.25, 0.25));
        return p2[i];
    } else if (SAMPLES == 4u) {
        var p4 = array(vec2(0.375, 0.125), vec2(0.875, 0.375), vec2(0.125, 0.625), vec2(0.625, 0.875));
        return p4[i];
    } else if (SAMPLES == 8u) {
        var p8 = array(vec2(0.5625, 0.3125), vec2(0.4375, 0.6875), vec2(0.8125, 0.5625), vec2(0.3125, 0.1875),
                       vec2(0.1875, 0.8125), vec2(0.0625, 0.4375), vec2(0.6875, 0.9375), vec2(0.9375, 0.0625));
        return p8[i];
    }
    return vec2(0.5, 0.5);
}

fn pixel_ndc(px: vec2<f32>) -> vec2<f32> {
    let uv = (px - frame.viewport.xy) / frame.viewport.zw;
    return vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
}

// Where the view ray through framebuffer position `px` starts: the eye, or for an orthographic
// view (eye.w = 0) the near plane.
fn pixel_origin(px: vec2<f32>) -> vec3<f32> {
    if (frame.eye.w != 0.0) {
        return frame.eye.xyz;
    }
    let near = frame.inv_view_proj * vec4<f32>(pixel_ndc(px), 0.0, 1.0);
    return near.xyz / near.w;
}

// The view ray (unnormalised direction) through framebuffer position `px`.
fn pixel_ray(px: vec2<f32>) -> vec3<f32> {
    let far = frame.inv_view_proj * vec4<f32>(pixel_ndc(px), 1.0, 1.0);
    return far.xyz / far.w - pixel_origin(px);
}

// Does the ray eye + t·d (t > 0) hit the sphere (c, r)?
fn hits_sphere(d: vec3<f32>, oc: vec3<f32>, r: f32) -> bool {
    let a = dot(d, d);
    let b = dot(d, oc);
    return b * b - a * (dot(oc, oc) - r * r) >= 0.0 && b < 0.0;
}

struct SphereOut {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
    @builtin(sample_mask) mask: u32,
}

// The hit is never nearer than the bounding mesh, so the depth test may still run early
// (conservative depth; without it, writing frag_depth costs every occluded fragment in full).
@fragment @early_depth_test(greater_equal)
fn fs_sphere(in: VsOut) -> SphereOut {
    // the object's sphere this frame (animations are rigid: length of a column is the scale)
    let c = (object.model * vec4<f32>(object.sphere.xyz, 1.0)).xyz;
    let r = object.sphere.w * length(object.model[0].xyz);
    // coverage: one ray per MSAA sample (the hardware ANDs it with the bounding mesh's)
    var mask = 0u;
    for (var i = 0u; i < SAMPLES; i++) {
        let px = floor(in.clip.xy) + sample_position(i);
        mask |= select(0u, 1u << i, hits_sphere(pixel_ray(px), pixel_origin(px) - c, r));
    }
    let o = pixel_origin(in.clip.xy);
    let oc = o - c;
    // shade where the pixel-centre ray meets the sphere; at a silhouette pixel whose centre
    // misses, where that ray passes closest to it
    let d = normalize(pixel_ray(in.clip.xy));
    let b = dot(d, oc);
    // COVERAGE: the pixel-centre ray's closest approach h to the centre is r on the
    // silhouette; h − r over its change per pixel is the signed distance to the edge in pixels,
    // and a box pixel straddling a straight edge at distance s is ½ − s covered
    let edge = sqrt(max(dot(oc, oc) - b * b, 0.0)) - r;
    let edge_per_px = length(vec2<f32>(dpdx(edge), dpdy(edge)));
    let coverage = select(1.0, clamp(0.5 - edge / max(edge_per_px, 1e-9), 0.0, 1.0), COVERAGE);
    if (COVERAGE) {
        mask = select(0u, 1u, coverage > 0.0 && b < 0.0);
    }
    let t = -b - sqrt(max(b * b - dot(oc, oc) + r * r, 0.0));
    let n = normalize(o + t * d - c);
    let p = c + r * n;
    let refl_geometric = reflect(d, n);
    var seen = vec4<f32>(refl_geometric, 0.0);
    if (MIRROR || LIGHTING == LIGHTING_PBR) {
        seen = parallax_dir(p, refl_geometric);
    }
    // (the footprint of the sphere's curvature, as in fs_phong)
    let refl_dx = dpdx(refl_geometric);
    let refl_dy = dpdy(refl_geometric);
    var env = vec3<f32>(0.0);
    if (MIRROR) {
        env = seen_radiance(seen, refl_geometric, refl_dx, refl_dy);
    }
    let clip = frame.view_proj * vec4<f32>(p, 1.0);
    if (mask == 0u) {
        discard;
    }
    // the bounding mesh's interpolated occlusion: its vertices are baked on the sphere itself
    var occlusion = baked(in.occlusion, in.local_light, in.occlusion_uv);
    occlusion.a *= live_visibility(p, n);
    let depth = select(in.clip.z, clip.z / clip.w, SPHERE_DEPTH);
    if (LIGHTING == LIGHTING_PBR) {
        return SphereOut(vec4<f32>(shade_pbr(p, factors_point(n), refl_dx, refl_dy, occlusion, seen.xyz - refl_geometric), coverage), depth, mask);
    }
    return SphereOut(vec4<f32>(shade(p, n, env, occlusion), coverage), depth, mask);
}

// ---- per-vertex (Gouraud) and per-face (flat) ----
struct VsLitOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
}
struct VsFlatOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) @interpolate(flat) color: vec3<f32>,
}

fn lit_vertex(w: World) -> vec3<f32> {
    if (LIGHTING == LIGHTING_PBR) {
        let pt = surface_point(w.normal, true, texels_vertex(w.uv), w.tangent, w.color);
        let r = reflect_dir(w.shade_pos, w.normal);
        let shift = parallax_dir(w.shade_pos, r).xyz - r;
        return shade_pbr(w.shade_pos, pt, vec3<f32>(0.0), vec3<f32>(0.0), vec4<f32>(w.local_light, w.occlusion), shift);
    }
    let r = parallax_dir(w.shade_pos, reflect_dir(w.shade_pos, w.normal)).xyz;
    var env = textureSampleLevel(env_cube, env_sampler, r, 0.0).rgb;
    if (object.material.reflection.w >= 0.0) {
        env = glossy_radiance(r, object.material.reflection.w, vec3<f32>(0.0), vec3<f32>(0.0));
    }
    env *= object.material.reflection.rgb;
    // the bake per vertex; the plane grid and the live occluders are bound to the fragment stage
    // only (src/render/pipelines.rs: lavapipe crashed with the occluders in the vertex stage)
    return shade(w.shade_pos, w.normal, env, vec4<f32>(w.local_light, w.occlusion));
}

@vertex
fn vs_gouraud(vin: Vertex) -> VsLitOut {
    let w = to_world(vin);
    var out: VsLitOut;
    out.clip = frame.view_proj * vec4<f32>(w.position, 1.0);
    out.color = lit_vertex(w);
    return out;
}

@vertex
fn vs_flat(vin: Vertex) -> VsFlatOut {
    let w = to_world(vin);
    var out: VsFlatOut;
    out.clip = frame.view_proj * vec4<f32>(w.position, 1.0);
    out.color = lit_vertex(w);
    return out;
}

@fragment
fn fs_gouraud(in: VsLitOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, target_alpha(1.0, false, in.clip));
}

@fragment
fn fs_flat(in: VsFlatOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, target_alpha(1.0, false, in.clip));
}

// The depth prepass (src/render/pipelines.rs `prepassed`): depth only, no colour written.
@fragment
fn fs_depth() -> @location(0) vec4<f32> {
    return vec4<f32>(0.0);
}
