// glossy_prefilter.wgsl — one level of the glossy cube: the source radiance cube convolved with
// the normalised Phong lobe of exponent params.shininess about each texel's direction R,
//   G(R) = ∫ L(ω) (n+1)/(2π) max(R·ω, 0)^n dω  ≈  1/N Σ_i L(ω_i, lod_i),
// ω_i drawn from the lobe itself (so every weight is 1: a uniform probe comes out exactly) and
// L read from the source mip whose texel is the solid angle the sample stands for,
// Ω_s = 1/(N pdf(ω_i)) (Colbert & Křivánek 2007, without their extra level). src/ibl/glossy.rs says why;
// the CPU twin is pytools/pytools/prefilter.py `prefilter_phong`.
// The source is the radiance with the dominant light's cone masked out (mask_light.wgsl): the
// light reaches glossy reflections through forward.wgsl `light_lobe` instead.

struct Params {
    shininess: f32,
    samples: u32,
    texel_omega: f32,   // mean solid angle of a texel of the source's mip 0
    max_lod: f32,
}

@group(0) @binding(0) var src: texture_cube<f32>;
@group(0) @binding(1) var src_sampler: sampler;
@group(0) @binding(2) var dst: texture_storage_2d_array<CUBE_FORMAT, write>;
@group(0) @binding(3) var<uniform> params: Params;
// the faces prefiltered, x the first (the dispatch's z counts from it, mod 6): a live capture's
// faces re-rendered this frame; the rest keep what they had (src/ibl/glossy.rs `set_faces`)
@group(0) @binding(8) var<uniform> faces: vec4<u32>;

// A direction of the Phong lobe of exponent s about +Z from a point of the unit square:
// cos θ = (1 - ξ.y)^(1/(s+1)), φ = 2π ξ.x (its density is the lobe itself).
fn phong_lobe_sample(xi: vec2<f32>, s: f32) -> vec3<f32> {
    let cos_t = pow(1.0 - xi.y, 1.0 / (s + 1.0));
    let sin_t = sqrt(max(0.0, 1.0 - cos_t * cos_t));
    let phi = TWO_PI * xi.x;
    return vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), cos_t);
}

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let face = (faces.x + id.z) % 6u;
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size);
    let frame = tangent_frame(normalize(cube_dir(face, uv)));
    let s = params.shininess;
    let n = params.samples;
    var sum = vec3<f32>(0.0);
    for (var i = 0u; i < n; i++) {
        let local = phong_lobe_sample(hammersley(i, n), s);
        let pdf = (s + 1.0) / TWO_PI * pow(local.z, s);
        let omega_s = 1.0 / (f32(n) * max(pdf, 1e-30));
        let lod = clamp(0.5 * log2(omega_s / params.texel_omega) + GLOSSY_LOD_BIAS, 0.0, params.max_lod);
        sum += textureSampleLevel(src, src_sampler, frame * local, lod).rgb;
    }
    textureStore(dst, vec2<u32>(id.xy), face, vec4<f32>(min(sum / f32(n), vec3<f32>(CUBE_MAX)), 1.0));
}
