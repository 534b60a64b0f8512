// post_blur.wgsl — the separable Gaussian of a bloom level (docs/post.md §4), and the levels'
// coarse-to-fine sum (§5) fused into its vertical pass:
//   horizontal: T_k = B_k blurred along x
//   vertical:   G_k = T_k blurred along y;  U_k = a_k G_k + S(U_{k+1}) at level k's texel centres
//               (U_{k+1} is a black texel for the coarsest level). G_k is stored only for dumps.
// Taps t in [-r, r], r = ceil(3 sigma), weights exp(-t^2 / (2 sigma^2)) normalised, clamp to
// edge. Taps t and t + 1 are read by one bilinear sample between them (offset t + w_{t+1} /
// (w_t + w_{t+1}), weight w_t + w_{t+1}): 1 + 2 ceil(r / 2) samples instead of 2r + 1 loads.

// Fixed when the pipeline is built: on llvmpipe a loop with a uniform bound around a texture
// sample ran 5x slower than the same loop with a constant bound.
override PAIRS: u32 = 3u;           // ceil(r / 2)
override DUMP_LEVELS: bool = false; // also store G_k (stage_bloom_k.exr)

struct Blur {
    direction: vec2<f32>,
    weight: f32,          // a_k, normalised (vertical pass)
    _pad: u32,
    // taps[0].y = w_0; taps[k] = (offset, weight) of pair k = 1..PAIRS, computed on the CPU
    taps: array<vec4<f32>, 25>,
}

@group(0) @binding(0) var<uniform> blur: Blur;
@group(0) @binding(1) var src: texture_2d<f32>;    // one mip, sampled at LOD 0
@group(0) @binding(2) var dst: texture_storage_2d<CUBE_FORMAT, write>;   // T_k, or G_k
@group(0) @binding(3) var linear_clamp: sampler;
@group(0) @binding(4) var coarser: texture_2d<f32>;                        // U_{k+1}
@group(0) @binding(5) var sum: texture_storage_2d<CUBE_FORMAT, write>;   // U_k

fn gaussian(id: vec2<u32>, uv: vec2<f32>) -> vec3<f32> {
    let step = blur.direction / vec2<f32>(textureDimensions(src));
    var total = blur.taps[0].y * textureSampleLevel(src, linear_clamp, uv, 0.0).rgb;
    for (var k = 1u; k <= PAIRS; k++) {
        let tap = blur.taps[k];
        total += tap.y * (textureSampleLevel(src, linear_clamp, uv + tap.x * step, 0.0).rgb
                        + textureSampleLevel(src, linear_clamp, uv - tap.x * step, 0.0).rgb);
    }
    return total;
}

@compute @workgroup_size(8, 8, 1)
fn horizontal(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size);
    textureStore(dst, id.xy, vec4<f32>(gaussian(id.xy, uv), 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn vertical_sum(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(sum);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size);
    let g = gaussian(id.xy, uv);
    if (DUMP_LEVELS) { textureStore(dst, id.xy, vec4<f32>(g, 1.0)); }
    let u = blur.weight * g + textureSampleLevel(coarser, linear_clamp, uv, 0.0).rgb;
    textureStore(sum, id.xy, vec4<f32>(u, 1.0));
}
