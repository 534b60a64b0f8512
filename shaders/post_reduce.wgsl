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

// The 13 taps of destination texel (i, j) sit at c = (2i + 1, 2j + 1) + offsets whose bilinear
// weights are all 1/2: each tap is the mean of a 2x2 texel box, and together they read the 6x6
// block starting at (2i - 2, 2j - 2). Box (x, y) of that block = the tap at offset (x - 2, y - 2).
// Reading the 36 texels once (instead of 13 x 4 bilinear loads) is the same filter, 30% cheaper.
struct Reduced { color: vec3<f32>, non_finite: u32 }

fn reduce13(texel: vec2<u32>, karis: bool) -> Reduced {
    let size = vec2<i32>(textureDimensions(src, level.src_level));
    let base = vec2<i32>(texel) * 2 - 2;
    // the first reduce also counts the frame's non-finite pixels: each destination texel owns
    // block texels (2..3, 2..3), and the last one also column/row 4 when the size is odd
    let last = vec2<u32>(textureDimensions(dst)) - 1u;
    let odd = (size % 2) == vec2<i32>(1);
    let hi = vec2<i32>(select(3, 4, texel.x == last.x && odd.x), select(3, 4, texel.y == last.y && odd.y));
    var bad = 0u;
    // h[y][x] = t(x, y) + t(x + 1, y): horizontal pair sums of the block
    var h: array<array<vec3<f32>, 5>, 6>;
    for (var y = 0; y < 6; y++) {
        var row: array<vec3<f32>, 6>;
        for (var x = 0; x < 6; x++) {
            var t = load_clamped(src, base + vec2<i32>(x, y), size, level.src_level);
            if (karis) {
                // the first reduce reads the raw HDR frame
                if (x >= 2 && y >= 2 && x <= hi.x && y <= hi.y && !is_finite3(t)) { bad++; }
                t = firewall(t);
            }
            row[x] = t;
        }
        for (var x = 0; x < 5; x++) { h[y][x] = row[x] + row[x + 1]; }
    }
    // box(x, y): the mean of texels (x..x+1, y..y+1) of the block
    let e = (h[2][2] + h[3][2]) * 0.25;
    let a = (h[0][0] + h[1][0]) * 0.25;
    let b = (h[0][2] + h[1][2]) * 0.25;
    let cc = (h[0][4] + h[1][4]) * 0.25;
    let d = (h[2][0] + h[3][0]) * 0.25;
    let f = (h[2][4] + h[3][4]) * 0.25;
    let g = (h[4][0] + h[5][0]) * 0.25;
    let hh = (h[4][2] + h[5][2]) * 0.25;
    let i = (h[4][4] + h[5][4]) * 0.25;
    let j = (h[1][1] + h[2][1]) * 0.25;
    let k = (h[1][3] + h[2][3]) * 0.25;
    let m = (h[3][1] + h[4][1]) * 0.25;
    let n = (h[3][3] + h[4][3]) * 0.25;
    let inner = (j + k + m + n) * 0.25;
    let tl = (a + b + d + e) * 0.25;
    let tr = (b + cc + e + f) * 0.25;
    let bl = (d + e + g + hh) * 0.25;
    let br = (e + f + hh + i) * 0.25;
    var w = vec4<f32>(0.125);
    var wi = 0.5;
    if (karis) {
        // Karis average: a box's weight falls with its brightness, so one firefly cannot flicker
        wi = wi / (1.0 + luminance(inner));
        w = w / (1.0 + vec4<f32>(luminance(tl), luminance(tr), luminance(bl), luminance(br)));
    }
    return Reduced((wi * inner + w.x * tl + w.y * tr + w.z * bl + w.w * br) / (wi + w.x + w.y + w.z + w.w), bad);
}

@compute @workgroup_size(8, 8, 1)
fn first(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let reduced = reduce13(id.xy, true);
    if (reduced.non_finite > 0u) { atomicAdd(&counters.non_finite, reduced.non_finite); }
    let r1 = reduced.color;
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
    textureStore(dst, id.xy, vec4<f32>(reduce13(id.xy, false).color, 1.0));
}
