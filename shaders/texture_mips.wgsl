// texture_mips.wgsl — one mip of a surface texture from the one above: a full-screen triangle
// whose fragments take the bilinear mean of the 2 × 2 texels under them (the render target is
// half the source, so each pixel centre falls between four). Colour textures go through sRGB
// views, so the mean is taken of linear values (src/render/surfaces.rs).

@group(0) @binding(0) var src: texture_2d<f32>;
@group(0) @binding(1) var src_sampler: sampler;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VsOut {
    let p = fullscreen_triangle(i);
    return VsOut(vec4<f32>(p, 0.0, 1.0), vec2<f32>(0.5 * (p.x + 1.0), 0.5 * (1.0 - p.y)));
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    return textureSampleLevel(src, src_sampler, in.uv, 0.0);
}
