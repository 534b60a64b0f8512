// post_exposure.wgsl — the log-average luminance of R_1 and the exposure scale (docs/post.md §6),
// on the GPU: `partial` sums ln(1e-4 + Y) over strided texels per invocation, `finish` adds the
// partial sums in a fixed order, adapts over time and writes the scale the final pass reads.

struct Params {
    invocations: u32,
    auto_exposure: u32,
    ev_scale: f32,      // 2^ev
    key: f32,
    adapt_alpha: f32,   // 1 - exp(-adapt_speed / fps); 1 = no memory
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var r1: texture_2d<f32>;
@group(0) @binding(2) var<storage, read_write> partials: array<f32>;
@group(0) @binding(3) var<storage, read_write> exposure: Exposure;

@compute @workgroup_size(64, 1, 1)
fn partial(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(r1);
    let total = size.x * size.y;
    var sum = 0.0;
    for (var t = id.x; t < total; t += params.invocations) {
        let c = textureLoad(r1, vec2<u32>(t % size.x, t / size.x), 0).rgb;
        sum += log(1e-4 + luminance(c));
    }
    partials[id.x] = sum;
}

@compute @workgroup_size(1, 1, 1)
fn finish() {
    let size = textureDimensions(r1);
    var sum = 0.0;
    for (var p = 0u; p < params.invocations; p++) { sum += partials[p]; }
    let l_avg = exp(sum / f32(size.x * size.y));
    var adapted = l_avg;
    if (exposure.frames > 0u) {
        adapted = exposure.adapted + (l_avg - exposure.adapted) * params.adapt_alpha;
    }
    exposure.log_average = l_avg;
    exposure.adapted = adapted;
    exposure.scale = select(params.ev_scale, params.key / adapted * params.ev_scale, params.auto_exposure != 0u);
    exposure.frames = exposure.frames + 1u;
}
