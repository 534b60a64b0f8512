// post_blur.wgsl — one direction of the separable Gaussian of a bloom level (docs/post.md §4):
// taps t in [-r, r], r = ceil(3 sigma), weights exp(-t^2 / (2 sigma^2)) normalised, clamp to edge.

struct Blur {
    direction: vec2<i32>,
    radius: i32,          // r = ceil(3 sigma)
    src_level: u32,
    // normalised weights w_|t| for t = 0..r (r <= 48), computed once on the CPU
    weights: array<vec4<f32>, 13>,
}

@group(0) @binding(0) var<uniform> blur: Blur;
@group(0) @binding(1) var src: texture_2d<f32>;
@group(0) @binding(2) var dst: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(dst);
    if (id.x >= size.x || id.y >= size.y) { return; }
    let src_size = vec2<i32>(textureDimensions(src, blur.src_level));
    var sum = vec3<f32>(0.0);
    for (var t = -blur.radius; t <= blur.radius; t++) {
        let a = u32(abs(t));
        let w = blur.weights[a / 4u][a % 4u];
        sum += w * load_clamped(src, vec2<i32>(id.xy) + t * blur.direction, src_size, blur.src_level);
    }
    textureStore(dst, id.xy, vec4<f32>(sum, 1.0));
}
