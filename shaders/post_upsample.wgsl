// post_upsample.wgsl — the bloom levels summed coarse to fine (docs/post.md §5):
// U_L = a_L G_L;  U_k = a_k G_k + S(U_{k+1}) at level k's texel centres. The final pass then
// reads one bilinear sample of U_1 per pixel instead of one per level.

struct Up {
    weight: f32,
    has_coarser: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> up: Up;
@group(0) @binding(1) var level_k: texture_2d<f32>;     // G_k
@group(0) @binding(2) var coarser: texture_2d<f32>;     // U_{k+1}
@group(0) @binding(3) var dst: texture_storage_2d<CUBE_FORMAT, write>;
@group(0) @binding(4) var linear_clamp: sampler;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    var u = up.weight * textureLoad(level_k, vec2<i32>(id.xy), 0).rgb;
    if (up.has_coarser != 0u) {
        let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(size);
        u += textureSampleLevel(coarser, linear_clamp, uv, 0.0).rgb;
    }
    textureStore(dst, id.xy, vec4<f32>(u, 1.0));
}
