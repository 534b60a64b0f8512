// display.wgsl — the frame drawn into a render target of the caller's (the desktop app's view,
// an embedding program's texture): the post chain's display-linear D, sRGB-encoded by this
// shader for a plain 8-bit target (the code values frame.png holds; egui draws that texture as
// the gamma-space image it expects), or left linear for an sRGB or float target, which
// encodes or keeps it itself (src/output/display.rs picks ENCODE_SRGB from the format).

@group(0) @binding(0) var display: texture_2d<f32>;

override ENCODE_SRGB: bool = true;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(fullscreen_triangle(i), 0.0, 1.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let d = textureLoad(display, vec2<i32>(position.xy), 0).rgb;
    if ENCODE_SRGB {
        return vec4<f32>(srgb_encode(d), 1.0);
    }
    return vec4<f32>(d, 1.0);
}
