// forward.wgsl — the local scene: Phong / Blinn-Phong lights (eq. 5-8), diffuse IBL from SH
// irradiance, and mirror reflection by environment mapping.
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
}

// group 1: one object — where it is this frame and what it is made of
struct Object {
    model: mat4x4<f32>,
    normal_model: mat4x4<f32>,   // inverse transpose of model (upper 3x3 used)
    material: Material,
    sphere: vec4<f32>,           // exact spheres: rest centre (xyz) and radius (w); else unused
    occlusion: vec4<f32>,        // x: 1 = take the static occluders live (no bake of them); y: 1 = none at all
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

struct World {
    position: vec3<f32>,
    normal: vec3<f32>,
    shade_pos: vec3<f32>,
    occlusion: f32,
    occlusion_uv: vec2<f32>,
    local_light: vec3<f32>,
}

fn to_world(vin: Vertex) -> World {
    return World(
        (object.model * vec4<f32>(vin.position, 1.0)).xyz,
        (object.normal_model * vec4<f32>(vin.normal, 0.0)).xyz,
        (object.model * vec4<f32>(vin.shade_pos, 1.0)).xyz,
        vin.occlusion,
        vin.occlusion_uv,
        vin.local_light);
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
    let v = normalize(frame.eye.xyz - p);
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
        let e = textureSampleLevel(irradiance_cube, env_sampler, n, 0.0).rgb;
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

// What a reflecting pixel sees along r, tinted by the material: the mirror image, or (GLOSSY)
// the glossy one.
fn reflected_radiance(r: vec3<f32>, r_dx: vec3<f32>, r_dy: vec3<f32>) -> vec3<f32> {
    if (GLOSSY) {
        return object.material.reflection.rgb * glossy_radiance(r, object.material.reflection.w, r_dx, r_dy);
    }
    return object.material.reflection.rgb * mirror_radiance(r, r_dx, r_dy);
}

fn reflect_dir(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let v = normalize(frame.eye.xyz - p);
    return reflect(-v, normalize(n));
}

// ---- per-pixel (Phong shading) ----
struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) occlusion: f32,
    @location(3) occlusion_uv: vec2<f32>,
    @location(4) local_light: vec3<f32>,
}

@vertex
fn vs_main(vin: Vertex) -> VsOut {
    let w = to_world(vin);
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(w.position, 1.0);
    out.world = w.position;
    out.normal = w.normal;
    out.occlusion = w.occlusion;
    out.occlusion_uv = w.occlusion_uv;
    out.local_light = w.local_light;
    return out;
}

@fragment
fn fs_phong(in: VsOut) -> @location(0) vec4<f32> {
    // Only mirror-like materials pay for the cube lookup (a pipeline constant, see MIRROR).
    let r = reflect_dir(in.world, in.normal);
    let r_dx = dpdx(r);
    let r_dy = dpdy(r);
    var env = vec3<f32>(0.0);
    if (MIRROR) {
        env = reflected_radiance(r, r_dx, r_dy);
    }
    var occlusion = baked(in.occlusion, in.local_light, in.occlusion_uv);
    occlusion.a *= live_visibility(in.world, in.normal);
    return vec4<f32>(shade(in.world, in.normal, env, occlusion), 1.0);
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

// The view ray (unnormalised direction) through framebuffer position `px`.
fn pixel_ray(px: vec2<f32>) -> vec3<f32> {
    let uv = (px - frame.viewport.xy) / frame.viewport.zw;
    let ndc = vec2<f32>(2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    let far = frame.inv_view_proj * vec4<f32>(ndc, 1.0, 1.0);
    return far.xyz / far.w - frame.eye.xyz;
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
    let oc = frame.eye.xyz - c;
    // coverage: one ray per MSAA sample (the hardware ANDs it with the bounding mesh's)
    var mask = 0u;
    for (var i = 0u; i < SAMPLES; i++) {
        let px = floor(in.clip.xy) + sample_position(i);
        mask |= select(0u, 1u << i, hits_sphere(pixel_ray(px), oc, r));
    }
    // shade where the pixel-centre ray meets the sphere; at a silhouette pixel whose centre
    // misses, where that ray passes closest to it
    let d = normalize(pixel_ray(in.clip.xy));
    let b = dot(d, oc);
    let t = -b - sqrt(max(b * b - dot(oc, oc) + r * r, 0.0));
    let n = normalize(frame.eye.xyz + t * d - c);
    let p = c + r * n;
    let refl = reflect(d, n);
    var env = vec3<f32>(0.0);
    if (MIRROR) {
        env = reflected_radiance(refl, dpdx(refl), dpdy(refl));
    }
    let clip = frame.view_proj * vec4<f32>(p, 1.0);
    if (mask == 0u) {
        discard;
    }
    // the bounding mesh's interpolated occlusion: its vertices are baked on the sphere itself
    var occlusion = baked(in.occlusion, in.local_light, in.occlusion_uv);
    occlusion.a *= live_visibility(p, n);
    let depth = select(in.clip.z, clip.z / clip.w, SPHERE_DEPTH);
    return SphereOut(vec4<f32>(shade(p, n, env, occlusion), 1.0), depth, mask);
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
    let r = reflect_dir(w.shade_pos, w.normal);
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
fn fs_gouraud(in: VsLitOut) -> @location(0) vec4<f32> { return vec4<f32>(in.color, 1.0); }

@fragment
fn fs_flat(in: VsFlatOut) -> @location(0) vec4<f32> { return vec4<f32>(in.color, 1.0); }
