// post_final.wgsl — one pass per frame pixel (docs/post.md §5, 7, 8): bloom combine from the
// summed bloom levels, exposure, vignette, tone mapping. Writes display-linear D into a storage
// buffer (cheaper than a storage texture on llvmpipe); with `dump` also F, C and X.

// Pipeline constants, fixed when the pipeline is built: llvmpipe evaluates every branch of a
// switch under a lane mask, so a runtime tone-mapper choice cost all seven (~12 ms at 720p).
override TONEMAP_OP: u32 = 1u;
override BLOOM: bool = true;
override ENERGY_CONSERVING: bool = false;
override DUMP_STAGES: bool = false;
override VIGNETTE_IMAGE: bool = false;

struct Params {
    size: vec2<u32>,
    levels: u32,
    flags: u32,          // unused (see the pipeline constants above)
    strength: f32,
    vignette: f32,
    white_point: f32,
    tonemap_op: u32,
}

struct Exposure {
    log_average: f32,
    adapted: f32,
    scale: f32,
    frames: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var hdr: texture_2d<f32>;
@group(0) @binding(2) var bloom_sum: texture_2d<f32>;           // U_1 (post_upsample.wgsl)
@group(0) @binding(3) var<storage, read> exposure: Exposure;
@group(0) @binding(4) var<storage, read_write> display: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read_write> stage_firewall: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> stage_bloom: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> stage_exposed: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> vignette_map: array<f32>;   // per pixel, with flag 8

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.size.x || id.y >= params.size.y) { return; }
    let f = firewall(textureLoad(hdr, vec2<i32>(id.xy), 0).rgb);
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(params.size);
    var c = f;
    if (BLOOM) {
        let size_1 = vec2<i32>(textureDimensions(bloom_sum));
        let bl = bilinear_at(bloom_sum, uv * vec2<f32>(size_1), size_1, 0u, false);
        if (ENERGY_CONSERVING) {
            c = (1.0 - params.strength) * f + params.strength * bl;
        } else {
            c = f + params.strength * bl;
        }
    }
    let r = length(uv - 0.5) / sqrt(0.5);
    let i = id.y * params.size.x + id.x;
    var falloff = 1.0 - params.vignette * r * r;
    if (VIGNETTE_IMAGE) { falloff *= vignette_map[i]; }
    let x = exposure.scale * c * falloff;
    let d = tonemap(x, TONEMAP_OP, params.white_point);
    display[i] = vec4<f32>(d, 1.0);
    if (DUMP_STAGES) {
        stage_firewall[i] = vec4<f32>(f, 1.0);
        stage_bloom[i] = vec4<f32>(c, 1.0);
        stage_exposed[i] = vec4<f32>(x, 1.0);
    }
}
