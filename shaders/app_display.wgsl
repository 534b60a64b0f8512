// app_display.wgsl — the desktop app's view of a frame: the post chain's display-linear D
// encoded to sRGB code values in an rgba8unorm texture, the bytes `frame.png` holds (egui then
// draws that texture as the gamma-space image it expects).

@group(0) @binding(0) var display: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(fullscreen_triangle(i), 0.0, 1.0);
}

// sRGB OETF (docs/post.md §9)
fn srgb_encode(x: vec3<f32>) -> vec3<f32> {
    let c = clamp(x, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, 12.92 * c, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(srgb_encode(textureLoad(display, vec2<i32>(position.xy), 0).rgb), 1.0);
}
