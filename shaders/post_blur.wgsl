// post_blur.wgsl — one direction of the separable Gaussian of a bloom level (docs/post.md §4):
// taps t in [-r, r], r = ceil(3 sigma), weights exp(-t^2 / (2 sigma^2)) normalised, clamp to edge.

struct Blur {
    direction: vec2<i32>,
    sigma: f32,
    src_level: u32,
}

@group(0) @binding(0) var<uniform> blur: Blur;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let r = i32(ceil(3.0 * blur.sigma));
    let src_size = vec2<i32>(textureDimensions(src, blur.src_level));
    var sum = vec3<f32>(0.0);
    var total = 0.0;
    for (var t = -r; t <= r; t++) {
        let w = exp(-f32(t * t) / (2.0 * blur.sigma * blur.sigma));
        sum += w * load_clamped(src, vec2<i32>(id.xy) + t * blur.direction, src_size, blur.src_level);
        total += w;
    }
    textureStore(dst, id.xy, vec4<f32>(sum / total, 1.0));
}
