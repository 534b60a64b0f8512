// post_reduce.wgsl — the reduce chain and the bright pass (docs/post.md §2-3).
//   first:   the HDR frame -> R_1, the Karis average of each 2x2 block of firewalled pixels, and
//            B_1 = soft-knee bright pass of R_1 (each stored only where something reads it)
//   quarter: the HDR frame -> B_2, the bright pass of the Karis average of the four 2x2 blocks
//            each texel covers, their means read by four bilinear samples
//   down:    level k-1 -> level k of a chain: the 13-tap filter as 13 bilinear samples, R_k or B_k
// On llvmpipe a pass over R_1's texels costs what its invocations and stores do: the bloom's
// level 2 straight from the frame (a sixteenth of the frame's invocations, no B_1) is a fifth of
// the dynamic scene's frame cheaper than `first` + `down` (docs/benchmarks.md).

// R_1 is read only by automatic exposure and stage dumps, B_1 only by a bloom from level 1 and
// stage dumps (fixed when the pipeline is built: a store is 2 ms a frame at 1280x720 on llvmpipe).
override STORE_REDUCED: bool = true;
override STORE_BRIGHT: bool = true;

struct Level {
    threshold: f32,
    knee: f32,
    _pad0: f32,
    _pad1: f32,
}

@group(0) @binding(0) var<uniform> level: Level;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(3) var bright: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(5) var linear_clamp: sampler;

// Karis average: a pixel's weight falls with its brightness, so one firefly cannot dominate a
// texel of R_1 (and flicker as it moves).
fn karis_weight(c: vec3<f32>) -> f32 { return 1.0 / (1.0 + luminance(c)); }

// The Karis average of four values, each firewalled first.
fn karis_average(c00: vec3<f32>, c10: vec3<f32>, c01: vec3<f32>, c11: vec3<f32>) -> vec3<f32> {
    let f00 = firewall(c00);
    let f10 = firewall(c10);
    let f01 = firewall(c01);
    let f11 = firewall(c11);
    let w = vec4<f32>(karis_weight(f00), karis_weight(f10), karis_weight(f01), karis_weight(f11));
    return (w.x * f00 + w.y * f10 + w.z * f01 + w.w * f11) / (w.x + w.y + w.z + w.w);
}

// Texel q of R_1: the Karis average of the frame's pixels 2q .. 2q + 1, clamped to the frame (a
// 1-pixel-wide frame has a 1-wide block; an odd last column / row is in no block).
fn karis_block(q: vec2<i32>) -> vec3<f32> {
    let frame = vec2<i32>(textureDimensions(src));
    let p0 = q * 2;
    let p1 = min(p0 + 1, frame - 1);
    return karis_average(textureLoad(src, p0, 0).rgb, textureLoad(src, vec2<i32>(p1.x, p0.y), 0).rgb,
                         textureLoad(src, vec2<i32>(p0.x, p1.y), 0).rgb, textureLoad(src, p1, 0).rgb);
}

// The soft-knee bright pass in luminance (B_1 from R_1).
fn bright_pass(r1: vec3<f32>) -> vec3<f32> {
    let y = luminance(r1);
    let knee = level.knee * level.threshold + 1e-5;
    let soft = clamp(y - level.threshold + knee, 0.0, 2.0 * knee);
    let contribution = max(soft * soft / (4.0 * knee), y - level.threshold) / max(y, 1e-5);
    return r1 * max(contribution, 0.0);
}

// R_1's size: half the frame's, at least 1.
fn level1_size() -> vec2<i32> { return max(vec2<i32>(textureDimensions(src)) / 2, vec2<i32>(1)); }

@compute @workgroup_size(8, 8, 1)
fn first(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = level1_size();
    if (i32(id.x) >= size.x || i32(id.y) >= size.y) { return; }
    let r1 = karis_block(vec2<i32>(id.xy));
    if (STORE_REDUCED) { textureStore(dst, id.xy, vec4<f32>(r1, 1.0)); }
    if (STORE_BRIGHT) { textureStore(bright, id.xy, vec4<f32>(bright_pass(r1), 1.0)); }
}

// B_2 texel (i, j) covers the frame's pixels 4i .. 4i + 3 (and rows alike): the means of its four
// 2x2 blocks, each firewalled (a block with a NaN or Inf pixel adds nothing), their Karis average
// and the bright pass.
fn quarter_texel(m00: vec3<f32>, m10: vec3<f32>, m01: vec3<f32>, m11: vec3<f32>) -> vec4<f32> {
    return vec4<f32>(bright_pass(karis_average(m00, m10, m01, m11)), 1.0);
}

// A block's mean is one bilinear sample at its centre (2a + 1, 2b + 1), clamp to edge.
@compute @workgroup_size(8, 8, 1)
fn quarter(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(bright);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let texel = 1.0 / vec2<f32>(textureDimensions(src));
    let c = vec2<f32>(id.xy) * 4.0;
    let m00 = textureSampleLevel(src, linear_clamp, (c + vec2<f32>(1.0, 1.0)) * texel, 0.0).rgb;
    let m10 = textureSampleLevel(src, linear_clamp, (c + vec2<f32>(3.0, 1.0)) * texel, 0.0).rgb;
    let m01 = textureSampleLevel(src, linear_clamp, (c + vec2<f32>(1.0, 3.0)) * texel, 0.0).rgb;
    let m11 = textureSampleLevel(src, linear_clamp, (c + vec2<f32>(3.0, 3.0)) * texel, 0.0).rgb;
    textureStore(bright, id.xy, quarter_texel(m00, m10, m01, m11));
}

// The same from four loads a block, where the device cannot filter the Rgba32Float frame.
fn block_mean(b: vec2<i32>) -> vec3<f32> {
    let last = vec2<i32>(textureDimensions(src)) - 1;
    let p0 = min(b * 2, last);
    let p1 = min(b * 2 + 1, last);
    return 0.25 * (textureLoad(src, p0, 0).rgb + textureLoad(src, vec2<i32>(p1.x, p0.y), 0).rgb
                 + textureLoad(src, vec2<i32>(p0.x, p1.y), 0).rgb + textureLoad(src, p1, 0).rgb);
}

@compute @workgroup_size(8, 8, 1)
fn quarter_loads(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(bright);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let b = vec2<i32>(id.xy) * 2;
    textureStore(bright, id.xy, quarter_texel(block_mean(b), block_mean(b + vec2<i32>(1, 0)),
                                              block_mean(b + vec2<i32>(0, 1)), block_mean(b + 1)));
}

// The 13 taps of destination texel (i, j) sit at c = (2i + 1, 2j + 1) + (dx, dy) in source
// pixels, on texel corners: each is the mean of a 2x2 box, which one bilinear sample reads.
@compute @workgroup_size(8, 8, 1)
fn down(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let texel = 1.0 / vec2<f32>(textureDimensions(src));
    let c = (vec2<f32>(id.xy) * 2.0 + 1.0) * texel;
    let t = texel;
    let a = textureSampleLevel(src, linear_clamp, c + vec2<f32>(-2.0, -2.0) * t, 0.0).rgb;
    let b = textureSampleLevel(src, linear_clamp, c + vec2<f32>(0.0, -2.0) * t, 0.0).rgb;
    let cc = textureSampleLevel(src, linear_clamp, c + vec2<f32>(2.0, -2.0) * t, 0.0).rgb;
    let d = textureSampleLevel(src, linear_clamp, c + vec2<f32>(-2.0, 0.0) * t, 0.0).rgb;
    let e = textureSampleLevel(src, linear_clamp, c, 0.0).rgb;
    let f = textureSampleLevel(src, linear_clamp, c + vec2<f32>(2.0, 0.0) * t, 0.0).rgb;
    let g = textureSampleLevel(src, linear_clamp, c + vec2<f32>(-2.0, 2.0) * t, 0.0).rgb;
    let h = textureSampleLevel(src, linear_clamp, c + vec2<f32>(0.0, 2.0) * t, 0.0).rgb;
    let i = textureSampleLevel(src, linear_clamp, c + vec2<f32>(2.0, 2.0) * t, 0.0).rgb;
    let j = textureSampleLevel(src, linear_clamp, c + vec2<f32>(-1.0, -1.0) * t, 0.0).rgb;
    let k = textureSampleLevel(src, linear_clamp, c + vec2<f32>(1.0, -1.0) * t, 0.0).rgb;
    let l = textureSampleLevel(src, linear_clamp, c + vec2<f32>(-1.0, 1.0) * t, 0.0).rgb;
    let m = textureSampleLevel(src, linear_clamp, c + vec2<f32>(1.0, 1.0) * t, 0.0).rgb;
    // inner box (weight 0.5) and four corner boxes (0.125 each), each the mean of four taps
    let inner = (j + k + l + m) * 0.25;
    let corners = (a + cc + g + i + 2.0 * (b + d + f + h) + 4.0 * e) * 0.25;   // TL + TR + BL + BR
    textureStore(dst, id.xy, vec4<f32>(0.5 * inner + 0.125 * corners, 1.0));
}
