// post_reduce.wgsl — the reduce chain and the bright pass (docs/post.md §1-3).
//   first: the HDR frame -> R_1, the Karis average of each 2x2 block of firewalled pixels, and
//          B_1 = soft-knee bright pass of R_1; also counts the frame's non-finite pixels
//   down:  level k-1 -> level k of a chain: the 13-tap filter as 13 bilinear samples, R_k or B_k
// The first step reads each frame pixel once (4 loads per texel of R_1): on llvmpipe a texel
// load costs ~3 ns, and the 13-tap filter on the full frame (36 loads per texel) cost 25 ms.

// R_1 is read only by automatic exposure and stage dumps; a bloom alone needs B_1 (fixed when the
// pipeline is built: the store is 2 ms a frame at 1280x720 on llvmpipe).
override STORE_REDUCED: bool = true;
// The frame has an odd width (height): its last column (row) is outside every 2x2 block and the
// edge texels count its non-finite pixels. Fixed with the frame's size, because llvmpipe runs
// a branch's lookups in every lane whether taken or not.
override ODD_COLUMN: bool = true;
override ODD_ROW: bool = true;

struct Level {
    threshold: f32,
    knee: f32,
    _pad0: f32,
    _pad1: f32,
}

struct Counters { non_finite: atomic<u32> }

@group(0) @binding(0) var<uniform> level: Level;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(3) var bright: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(4) var<storage, read_write> counters: Counters;
@group(0) @binding(5) var linear_clamp: sampler;

// Karis average: a pixel's weight falls with its brightness, so one firefly cannot dominate a
// texel of R_1 (and flicker as it moves).
fn karis_weight(c: vec3<f32>) -> f32 { return 1.0 / (1.0 + luminance(c)); }

fn non_finite(c: vec3<f32>) -> u32 { return select(1u, 0u, is_finite3(c)); }

@compute @workgroup_size(8, 8, 1)
fn first(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    // the block's texels, clamped to the frame (a 1-pixel-wide frame has a 1-wide block)
    let frame = vec2<i32>(textureDimensions(src));
    let p0 = vec2<i32>(id.xy) * 2;
    let p1 = min(p0 + 1, frame - 1);
    let t00 = textureLoad(src, p0, 0).rgb;
    let t10 = textureLoad(src, vec2<i32>(p1.x, p0.y), 0).rgb;
    let t01 = textureLoad(src, vec2<i32>(p0.x, p1.y), 0).rgb;
    let t11 = textureLoad(src, p1, 0).rgb;
    let wide = p1 > p0;
    var bad = non_finite(t00) + select(0u, non_finite(t10), wide.x) + select(0u, non_finite(t01), wide.y)
            + select(0u, non_finite(t11), wide.x && wide.y);
    // an odd frame's last column / row is outside every block: the edge texels count it
    let odd = (frame > vec2<i32>(size * 2u)) & wide;
    let last = id.xy == size - 1u;
    if (ODD_COLUMN && odd.x && last.x) {
        bad += non_finite(textureLoad(src, vec2<i32>(p0.x + 2, p0.y), 0).rgb)
             + non_finite(textureLoad(src, vec2<i32>(p0.x + 2, p1.y), 0).rgb);
    }
    if (ODD_ROW && odd.y && last.y) {
        bad += non_finite(textureLoad(src, vec2<i32>(p0.x, p0.y + 2), 0).rgb)
             + non_finite(textureLoad(src, vec2<i32>(p1.x, p0.y + 2), 0).rgb);
        if (ODD_COLUMN && odd.x && last.x) { bad += non_finite(textureLoad(src, p0 + 2, 0).rgb); }
    }
    if (bad > 0u) { atomicAdd(&counters.non_finite, bad); }
    let f00 = firewall(t00);
    let f10 = firewall(t10);
    let f01 = firewall(t01);
    let f11 = firewall(t11);
    let w = vec4<f32>(karis_weight(f00), karis_weight(f10), karis_weight(f01), karis_weight(f11));
    let r1 = (w.x * f00 + w.y * f10 + w.z * f01 + w.w * f11) / (w.x + w.y + w.z + w.w);
    if (STORE_REDUCED) { textureStore(dst, id.xy, vec4<f32>(r1, 1.0)); }
    // soft-knee bright pass in luminance
    let y = luminance(r1);
    let knee = level.knee * level.threshold + 1e-5;
    let soft = clamp(y - level.threshold + knee, 0.0, 2.0 * knee);
    let contribution = max(soft * soft / (4.0 * knee), y - level.threshold) / max(y, 1e-5);
    textureStore(bright, id.xy, vec4<f32>(r1 * max(contribution, 0.0), 1.0));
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
