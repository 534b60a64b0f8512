// irradiance_convolve.wgsl — the irradiance cube on the GPU (src/ibl/irradiance.rs):
//   E(n) = Σ over the texels ω of one level of the radiance cube of L(ω) max(n·ω, 0) dΩ(ω),
// brute force, dΩ exact (common.wgsl texel_solid_angle): every output texel sums every source
// texel, so the map is exact for that level (a box-filtered mip keeps each region's integral;
// what it moves is a small light's position within a texel). Loops with uniform bounds, as
// sh_project: llvmpipe handles them; the sum runs in a fixed order (deterministic).

// src: the one mip level of the radiance cube summed (a single-level view), m × m a face.
// light: the dominant light's cone (sh_project.wgsl; w > 1: none), left out as the SH leaves it
// out: the forward pass adds the light as a directional one (env_irradiance).
struct Params { src_size: u32, _a: u32, _b: u32, _c: u32, light: vec4<f32> }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var src: texture_2d_array<f32>;
@group(0) @binding(2) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;

// One source texel's term: its radiance on `face` times dΩ and the clamped cosine (0 inside
// the light's cone).
fn term(n: vec3<f32>, d: vec3<f32>, face: u32, i: u32, j: u32, omega: f32) -> vec3<f32> {
    let c = select(max(dot(n, d), 0.0), 0.0, dot(d, params.light.xyz) > params.light.w);
    return textureLoad(src, vec2<u32>(i, j), face, 0).rgb * (omega * c);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let n = normalize(cube_dir(id.z, (vec2<f32>(id.xy) + 0.5) / f32(size.x)));
    let m = params.src_size;
    var e = vec3<f32>(0.0);
    // texel (i, j) has the same solid angle and the same |cube_dir| on every face: both are
    // computed once for the six (and no integer division per term, which llvmpipe's vector
    // lanes pay dearly for)
    for (var j = 0u; j < m; j++) {
        for (var i = 0u; i < m; i++) {
            let uv = (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(m);
            let s = 2.0 * uv.x - 1.0;
            let t = 2.0 * uv.y - 1.0;
            let k = inverseSqrt(s * s + t * t + 1.0);
            let omega = texel_solid_angle(i, j, m);
            // cube_dir(face, uv) · k, face by face (common.wgsl)
            e += term(n, vec3<f32>(1.0, -t, -s) * k, 0u, i, j, omega);
            e += term(n, vec3<f32>(-1.0, -t, s) * k, 1u, i, j, omega);
            e += term(n, vec3<f32>(s, 1.0, t) * k, 2u, i, j, omega);
            e += term(n, vec3<f32>(s, -1.0, -t) * k, 3u, i, j, omega);
            e += term(n, vec3<f32>(s, -t, 1.0) * k, 4u, i, j, omega);
            e += term(n, vec3<f32>(-s, -t, -1.0) * k, 5u, i, j, omega);
        }
    }
    textureStore(dst, vec2<u32>(id.xy), id.z, vec4<f32>(e, 1.0));
}
