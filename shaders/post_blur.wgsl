// post_blur.wgsl — one direction of the separable Gaussian of a bloom level (docs/post.md §4):
// taps t in [-r, r], r = ceil(3 sigma), weights exp(-t^2 / (2 sigma^2)) normalised, clamp to edge.
// Taps t and t + 1 are read by one bilinear sample between them (offset t + w_{t+1} / (w_t +
// w_{t+1}), weight w_t + w_{t+1}): 1 + 2 ceil(r / 2) samples instead of 2r + 1 loads.

// ceil(r / 2), fixed when the pipeline is built: on llvmpipe a loop with a uniform bound around
// a texture sample ran 5x slower than the same loop with a constant bound.
override PAIRS: u32 = 3u;

struct Blur {
    direction: vec2<f32>,
    _pad0: u32,
    _pad1: u32,
    // taps[0].y = w_0; taps[k] = (offset, weight) of pair k = 1..PAIRS, computed on the CPU
    taps: array<vec4<f32>, 25>,
}

@group(0) @binding(0) var<uniform> blur: Blur;
@group(0) @binding(1) var src: texture_2d<f32>;    // one mip, sampled at LOD 0
@group(0) @binding(2) var dst: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(3) var linear_clamp: sampler;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let texel = 1.0 / vec2<f32>(textureDimensions(src));
    let uv = (vec2<f32>(id.xy) + 0.5) * texel;
    let step = blur.direction * texel;
    var sum = blur.taps[0].y * textureSampleLevel(src, linear_clamp, uv, 0.0).rgb;
    for (var k = 1u; k <= PAIRS; k++) {
        let tap = blur.taps[k];
        sum += tap.y * (textureSampleLevel(src, linear_clamp, uv + tap.x * step, 0.0).rgb
                      + textureSampleLevel(src, linear_clamp, uv - tap.x * step, 0.0).rgb);
    }
    textureStore(dst, id.xy, vec4<f32>(sum, 1.0));
}
