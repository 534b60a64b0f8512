// resolve.wgsl — many samples to one pixel: the SS × SS supersampled pixels under each output
// pixel, each with SAMPLES MSAA samples, averaged in linear HDR. The plain mean is a box pixel
// filter, what the references compute (docs/antialiasing.md). With WEIGHTED every sample counts
// 1 / (1 + L) and the weight is divided back out (Karis): a sample far brighter than its
// neighbours counts less, so one firefly cannot light its whole pixel — biased (it darkens
// edges against a bright background), so not the default.
//   fs_resolve:    SAMPLES = 1, from `src`
//   fs_resolve_ms: SAMPLES > 1, from `src_ms` (textureLoad of each sample)
//   fs_upsample:   `resolution_scale` < 1: bilinear from the smaller `src` (textureLoad: RGBA32F
//                  need not be filterable), clamped to its edge

override SS: u32 = 1u;
override SAMPLES: u32 = 1u;
override WEIGHTED: bool = false;

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var src_ms: texture_multisampled_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(fullscreen_triangle(i), 0.0, 1.0);
}

fn resolve_weight(c: vec3<f32>) -> f32 {
    if (WEIGHTED) {
        return 1.0 / (1.0 + luminance(c));
    }
    return 1.0;
}

@fragment
fn fs_resolve(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let base = vec2<u32>(pos.xy) * SS;
    var sum = vec3<f32>(0.0);
    var wsum = 0.0;
    for (var y = 0u; y < SS; y++) {
        for (var x = 0u; x < SS; x++) {
            let c = textureLoad(src, base + vec2<u32>(x, y), 0).rgb;
            let w = resolve_weight(c);
            sum += w * c;
            wsum += w;
        }
    }
    return vec4<f32>(sum / wsum, 1.0);
}

@fragment
fn fs_resolve_ms(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let base = vec2<u32>(pos.xy) * SS;
    var sum = vec3<f32>(0.0);
    var wsum = 0.0;
    for (var y = 0u; y < SS; y++) {
        for (var x = 0u; x < SS; x++) {
            for (var s = 0u; s < SAMPLES; s++) {
                let c = textureLoad(src_ms, base + vec2<u32>(x, y), s).rgb;
                let w = resolve_weight(c);
                sum += w * c;
                wsum += w;
            }
        }
    }
    return vec4<f32>(sum / wsum, 1.0);
}

// fs_upsample's target size (set when its pipeline is built)
override OUT_W: f32 = 1.0;
override OUT_H: f32 = 1.0;

@fragment
fn fs_upsample(@builtin(position) pos: vec4<f32>) -> @location(0) vec4<f32> {
    let size = vec2<i32>(textureDimensions(src));
    // the target pixel centre at the same relative position in the source, in texels
    let p = pos.xy / vec2<f32>(OUT_W, OUT_H) * vec2<f32>(size) - 0.5;
    let p0 = vec2<i32>(floor(p));
    let f = p - floor(p);
    let lo = vec2<i32>(0);
    let hi = size - 1;
    let c00 = textureLoad(src, clamp(p0, lo, hi), 0).rgb;
    let c10 = textureLoad(src, clamp(p0 + vec2<i32>(1, 0), lo, hi), 0).rgb;
    let c01 = textureLoad(src, clamp(p0 + vec2<i32>(0, 1), lo, hi), 0).rgb;
    let c11 = textureLoad(src, clamp(p0 + vec2<i32>(1, 1), lo, hi), 0).rgb;
    return vec4<f32>(mix(mix(c00, c10, f.x), mix(c01, c11, f.x), f.y), 1.0);
}
