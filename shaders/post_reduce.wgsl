// post_reduce.wgsl — the reduce chain and the bright pass (docs/post.md §1-3).
//   first: the HDR frame -> R_1 (13 taps, Karis average) and B_1 = soft-knee bright pass of R_1;
//          also counts the frame's non-finite pixels (each invocation owns a 2x2 block)
//   down:  level k-1 -> level k of a chain (13 taps, no Karis): R_k, or B_k for bloom

struct Level {
    karis: u32,
    threshold: f32,
    knee: f32,
    src_level: u32,
}

struct Counters { non_finite: atomic<u32> }

@group(0) @binding(0) var<uniform> level: Level;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;
@group(0) @binding(3) var bright: texture_storage_2d<rgba32float, write>;
@group(0) @binding(4) var<storage, read_write> counters: Counters;

fn reduce13(c: vec2<f32>, karis: bool) -> vec3<f32> {
    let l = level.src_level;
    let size = vec2<i32>(textureDimensions(src, l));
    let fw = karis; // the first reduce reads the raw HDR frame: firewall its texels
    let a = bilinear_at(src, c + vec2<f32>(-2.0, -2.0), size, l, fw);
    let b = bilinear_at(src, c + vec2<f32>(0.0, -2.0), size, l, fw);
    let cc = bilinear_at(src, c + vec2<f32>(2.0, -2.0), size, l, fw);
    let d = bilinear_at(src, c + vec2<f32>(-2.0, 0.0), size, l, fw);
    let e = bilinear_at(src, c, size, l, fw);
    let f = bilinear_at(src, c + vec2<f32>(2.0, 0.0), size, l, fw);
    let g = bilinear_at(src, c + vec2<f32>(-2.0, 2.0), size, l, fw);
    let h = bilinear_at(src, c + vec2<f32>(0.0, 2.0), size, l, fw);
    let i = bilinear_at(src, c + vec2<f32>(2.0, 2.0), size, l, fw);
    let j = bilinear_at(src, c + vec2<f32>(-1.0, -1.0), size, l, fw);
    let k = bilinear_at(src, c + vec2<f32>(1.0, -1.0), size, l, fw);
    let m = bilinear_at(src, c + vec2<f32>(-1.0, 1.0), size, l, fw);
    let n = bilinear_at(src, c + vec2<f32>(1.0, 1.0), size, l, fw);
    let inner = (j + k + m + n) * 0.25;
    let tl = (a + b + d + e) * 0.25;
    let tr = (b + cc + e + f) * 0.25;
    let bl = (d + e + g + h) * 0.25;
    let br = (e + f + h + i) * 0.25;
    var w = vec4<f32>(0.125);
    var wi = 0.5;
    if (karis) {
        // Karis average: a box's weight falls with its brightness, so one firefly cannot flicker
        wi = wi / (1.0 + luminance(inner));
        w = w / (1.0 + vec4<f32>(luminance(tl), luminance(tr), luminance(bl), luminance(br)));
    }
    return (wi * inner + w.x * tl + w.y * tr + w.z * bl + w.w * br) / (wi + w.x + w.y + w.z + w.w);
}

@compute @workgroup_size(8, 8, 1)
fn first(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    // non-finite pixels of the frame: this invocation owns its 2x2 block (and the last
    // row/column when the frame's size is odd)
    let full = vec2<i32>(textureDimensions(src, 0u));
    let x1 = select(2 * i32(id.x) + 1, full.x - 1, id.x == size.x - 1u);
    let y1 = select(2 * i32(id.y) + 1, full.y - 1, id.y == size.y - 1u);
    var bad = 0u;
    for (var y = 2 * i32(id.y); y <= y1; y++) {
        for (var x = 2 * i32(id.x); x <= x1; x++) {
            if (!is_finite3(textureLoad(src, vec2<i32>(x, y), 0).rgb)) { bad++; }
        }
    }
    if (bad > 0u) { atomicAdd(&counters.non_finite, bad); }

    let r1 = reduce13(vec2<f32>(id.xy) * 2.0 + 1.0, true);
    textureStore(dst, id.xy, vec4<f32>(r1, 1.0));
    // soft-knee bright pass in luminance
    let y = luminance(r1);
    let knee = level.knee * level.threshold + 1e-5;
    let soft = clamp(y - level.threshold + knee, 0.0, 2.0 * knee);
    let contribution = max(soft * soft / (4.0 * knee), y - level.threshold) / max(y, 1e-5);
    textureStore(bright, id.xy, vec4<f32>(r1 * max(contribution, 0.0), 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn down(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    textureStore(dst, id.xy, vec4<f32>(reduce13(vec2<f32>(id.xy) * 2.0 + 1.0, false), 1.0));
}
