// post_final.wgsl — one evaluation per frame pixel (docs/post.md §5, 7, 8): bloom combine from
// the summed bloom levels, exposure, vignette, tone mapping. `fs_main` is a full-screen fragment
// pass writing display-linear D into a render target (on llvmpipe a fragment pass writes the
// frame faster than a compute pass writes a storage buffer); `stages` is the compute pass that
// writes F, C and X for `--dump-stages`, from the same `post_pixel`.

// Pipeline constants, fixed when the pipeline is built: llvmpipe evaluates every branch of a
// switch under a lane mask, so a runtime tone-mapper choice cost all seven (~12 ms at 720p).
override TONEMAP_OP: u32 = 1u;
override BLOOM: bool = true;
override ENERGY_CONSERVING: bool = false;
override VIGNETTE_IMAGE: bool = false;
// Drawn straight into a plain 8-bit target (the desktop app's view, src/post/tonemap.rs
// `FinalInto`): the code values display.wgsl would write from D.
override ENCODE_SRGB: bool = false;

struct Params {
    size: vec2<u32>,
    strength: f32,
    vignette: f32,
    white_point: f32,
    _pad0: f32,
    _pad1: f32,
    _pad2: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var hdr: texture_2d<f32>;
@group(0) @binding(2) var bloom_sum: texture_2d<f32>;           // U_k0 (post_blur.wgsl, vertical_sum)
// written by post_exposure.wgsl, read here as a uniform: a storage read per pixel cost 3.4 ms
@group(0) @binding(3) var<uniform> exposure: Exposure;
@group(0) @binding(4) var vignette_map: texture_2d<f32>;        // M per pixel (r), VIGNETTE_IMAGE
@group(0) @binding(5) var linear_clamp: sampler;

struct PostPixel {
    f: vec3<f32>,   // firewalled frame
    c: vec3<f32>,   // with bloom
    x: vec3<f32>,   // exposed and vignetted
    d: vec3<f32>,   // tone mapped, display-linear
}

fn post_pixel(id: vec2<u32>) -> PostPixel {
    var p: PostPixel;
    p.f = firewall(textureLoad(hdr, vec2<i32>(id), 0).rgb);
    let uv = (vec2<f32>(id) + 0.5) / vec2<f32>(params.size);
    p.c = p.f;
    if (BLOOM) {
        let bl = textureSampleLevel(bloom_sum, linear_clamp, uv, 0.0).rgb;
        if (ENERGY_CONSERVING) {
            p.c = (1.0 - params.strength) * p.f + params.strength * bl;
        } else {
            p.c = p.f + params.strength * bl;
        }
    }
    // r^2 = |uv - 1/2|^2 / (1/2)
    let from_centre = uv - 0.5;
    var falloff = 1.0 - params.vignette * 2.0 * dot(from_centre, from_centre);
    if (VIGNETTE_IMAGE) { falloff *= textureLoad(vignette_map, vec2<i32>(id), 0).r; }
    p.x = exposure.scale * p.c * falloff;
    p.d = tonemap(p.x, TONEMAP_OP, params.white_point);
    return p;
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(fullscreen_triangle(i), 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let d = post_pixel(vec2<u32>(position.xy)).d;
    if (ENCODE_SRGB) {
        return vec4<f32>(srgb_encode(d), 1.0);
    }
    return vec4<f32>(d, 1.0);
}

@group(0) @binding(6) var<storage, read_write> stage_firewall: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> stage_bloom: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read_write> stage_exposed: array<vec4<f32>>;

@compute @workgroup_size(8, 8, 1)
fn stages(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= params.size.x || id.y >= params.size.y) { return; }
    let p = post_pixel(id.xy);
    let i = id.y * params.size.x + id.x;
    stage_firewall[i] = vec4<f32>(p.f, 1.0);
    stage_bloom[i] = vec4<f32>(p.c, 1.0);
    stage_exposed[i] = vec4<f32>(p.x, 1.0);
}
