// forward.wgsl — the local scene: Phong / Blinn-Phong lights (eq. 5-8), diffuse IBL from SH
// irradiance, and mirror reflection by environment mapping.
//
// Environment mapping is a port of the seed's HLSL (§5.4.1):
//   vertex shader:  Out.EyeVec = normalize(EyePos - worldPos); Out.Normal = mul(normal, world);
//   pixel shader:   return texCUBE(illumMap, -reflect(EyeVec, Normal));
// With v the unit vector towards the eye, -reflect(v, n) == reflect(-v, n) == R = E - 2(E.N)N.
//
// Three shading modes are three pipelines over the same lighting function `shade`:
//   flat     vs_lit + fs_flat:    evaluated once per triangle (at its centroid with its face
//                                 normal; the mesh carries both per vertex) and not interpolated
//   gouraud  vs_lit + fs_gouraud: evaluated per vertex, colour interpolated
//   phong    vs_main + fs_phong:  normal interpolated, evaluated per pixel

struct Vertex {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) shade_pos: vec3<f32>,   // == position, or the face centroid for flat meshes
}

// group 1: one object — where it is this frame and what it is made of
struct Object {
    model: mat4x4<f32>,
    normal_model: mat4x4<f32>,   // inverse transpose of model (upper 3x3 used)
    material: Material,
}
@group(1) @binding(0) var<uniform> object: Object;

// Diffuse IBL method (0 none, 1 SH, 2 irradiance cube), fixed per scene when the pipelines are
// built: llvmpipe runs both sides of a branch under a lane mask, and the unused irradiance-cube
// lookup alone cost ~5 ms a frame at 1280x720.
override DIFFUSE_MODE: u32 = 1u;
// fs_phong for mirror-like materials (reflectivity > 0) or not: the same masked-branch cost.
override MIRROR: bool = true;

struct World {
    position: vec3<f32>,
    normal: vec3<f32>,
    shade_pos: vec3<f32>,
}

fn to_world(vin: Vertex) -> World {
    return World(
        (object.model * vec4<f32>(vin.position, 1.0)).xyz,
        (object.normal_model * vec4<f32>(vin.normal, 0.0)).xyz,
        (object.model * vec4<f32>(vin.shade_pos, 1.0)).xyz);
}

// Everything a point receives: ambient + direct lights + diffuse IBL, blended with the mirror
// reflection by `reflectivity`. `env` is the environment radiance along reflect(-v, n).
fn shade(p: vec3<f32>, n_in: vec3<f32>, env: vec3<f32>) -> vec3<f32> {
    let n = normalize(n_in);
    let v = normalize(frame.eye.xyz - p);
    var c = object.material.ambient.rgb * frame.ambient.rgb;                 // eq. 5-7
    for (var i = 0u; i < frame.flags.x; i++) {
        c += phong_direct(lights[i], object.material, p, n, v);              // eq. 5-8
    }
    // Lambert under the probe: albedo * E(n) / pi
    if (DIFFUSE_MODE == 1u) {
        c += object.material.diffuse.rgb * sh_irradiance(sh_coeffs, n) / PI;
    } else if (DIFFUSE_MODE == 2u) {
        c += object.material.diffuse.rgb * textureSampleLevel(irradiance_cube, env_sampler, n, 0.0).rgb / PI;
    }
    return mix(c, env, object.material.params.y);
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
}

@vertex
fn vs_main(vin: Vertex) -> VsOut {
    let w = to_world(vin);
    var out: VsOut;
    out.clip = frame.view_proj * vec4<f32>(w.position, 1.0);
    out.world = w.position;
    out.normal = w.normal;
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
        env = textureSampleGrad(env_cube, env_sampler, r, r_dx, r_dy).rgb;
    }
    return vec4<f32>(shade(in.world, in.normal, env), 1.0);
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
    let env = textureSampleLevel(env_cube, env_sampler, reflect_dir(w.shade_pos, w.normal), 0.0).rgb;
    return shade(w.shade_pos, w.normal, env);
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
