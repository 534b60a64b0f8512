// ggx_prefilter.wgsl — one rung of the GGX-prefiltered environment (docs/pbr.md): the source
// radiance cube convolved with the GGX lobe of roughness r about each texel's direction R, with
// the split sum's assumption n = v = R (Karis 2013),
//   P(R) = Σ_i L(l_i) w(l_i) / Σ_i w(l_i),   l_i = reflect(−v, h_i), h_i ~ D(h)(n·h),
// w = n·l (Karis) for sharp lobes, the Smith masking G₁(l) = G(l, v = n) for rough ones (which
// makes the kernel D(h)·G₁ the BRDF's own lobe at n = v), blended between (src/codes.rs
// GGX_SMITH_FROM; docs/pbr.md, "The kernel"),
// L read from the source mip whose texel is the solid angle the sample stands for,
// Ω_s = 1/(N pdf(l_i)) with pdf(l) = D(h)(n·h)/(4 v·h) = D(h)/4 (Colbert & Křivánek 2007, the
// same rule as glossy_prefilter.wgsl). The CPU twin is pytools/pytools/prefilter.py
// `prefilter_ggx`. The source is the radiance with the dominant light's cone masked out (the
// forward pass adds the light through the BRDF itself, forward.wgsl `pbr_light`).

struct Params {
    roughness: f32,
    samples: u32,
    texel_omega: f32,   // mean solid angle of a texel of the source's mip 0
    max_lod: f32,
}

@group(0) @binding(0) var src: texture_cube<f32>;
@group(0) @binding(1) var src_sampler: sampler;
@group(0) @binding(2) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;
@group(0) @binding(3) var<uniform> params: Params;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size);
    let frame = tangent_frame(normalize(cube_dir(id.z, uv)));
    let a = params.roughness * params.roughness;
    let n = params.samples;
    let smith = clamp((params.roughness - GGX_SMITH_FROM) / (GGX_SMITH_FULL - GGX_SMITH_FROM), 0.0, 1.0);
    var sum = vec3<f32>(0.0);
    var weight = 0.0;
    for (var i = 0u; i < n; i++) {
        let h = ggx_sample(hammersley(i, n), a);
        let l = 2.0 * h.z * h - vec3<f32>(0.0, 0.0, 1.0);   // reflect(−v, h) with v = +Z
        if (l.z <= 0.0) { continue; }
        let pdf = ggx_d(h.z, a) * 0.25;
        let omega_s = 1.0 / (f32(n) * max(pdf, 1e-30));
        let lod = clamp(0.5 * log2(omega_s / params.texel_omega) + GLOSSY_LOD_BIAS, 0.0, params.max_lod);
        let g = mix(l.z, smith_visibility(l.z, 1.0, a) * 4.0 * l.z, smith);   // G₁ = 4 V(l, n) n·l
        sum += g * textureSampleLevel(src, src_sampler, frame * l, lod).rgb;
        weight += g;
    }
    textureStore(dst, vec2<u32>(id.xy), id.z, vec4<f32>(min(sum / max(weight, 1e-30), vec3<f32>(CUBE_MAX)), 1.0));
}
