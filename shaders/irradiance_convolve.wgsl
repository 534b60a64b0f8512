// irradiance_convolve.wgsl — the irradiance cube on the GPU (src/ibl/irradiance.rs):
//   E(n) = Σ over the texels ω of one level of the radiance cube of L(ω) max(n·ω, 0) dΩ(ω),
// brute force, dΩ exact (common.wgsl texel_solid_angle): every output texel sums every source
// texel, so the map is exact for that level (a box-filtered mip keeps each region's integral;
// what it moves is a small light's position within a texel). One flat loop with a uniform
// bound, as sh_project: llvmpipe handles it; the sum runs in a fixed order (deterministic).

// src: the one mip level of the radiance cube summed (a single-level view), m × m a face.
// light: the dominant light's cone (sh_project.wgsl; w > 1: none), left out as the SH leaves it
// out: the forward pass adds the light as a directional one (env_irradiance).
struct Params { src_size: u32, _a: u32, _b: u32, _c: u32, light: vec4<f32> }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var src: texture_2d_array<f32>;
@group(0) @binding(2) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let n = normalize(cube_dir(id.z, (vec2<f32>(id.xy) + 0.5) / f32(size.x)));
    let m = params.src_size;
    let total = 6u * m * m;
    var e = vec3<f32>(0.0);
    for (var t = 0u; t < total; t++) {
        let face = t / (m * m);
        let rem = t % (m * m);
        let i = rem % m;
        let j = rem / m;
        let d = normalize(cube_dir(face, (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(m)));
        let c = select(max(dot(n, d), 0.0), 0.0, dot(d, params.light.xyz) > params.light.w);
        e += textureLoad(src, vec2<u32>(i, j), face, 0).rgb * (texel_solid_angle(i, j, m) * c);
    }
    textureStore(dst, vec2<u32>(id.xy), id.z, vec4<f32>(e, 1.0));
}
