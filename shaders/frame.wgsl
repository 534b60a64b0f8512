// frame.wgsl — the per-frame bind group shared by the background and forward passes
// (prepended after common.wgsl).

struct Frame {
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    eye: vec4<f32>,          // camera position
    ambient: vec4<f32>,      // c_amb of eq. 5-7
    // x: light count, y: diffuse IBL from SH (0/1), z: background on (0/1)
    flags: vec4<u32>,
}

@group(0) @binding(0) var<uniform> frame: Frame;
// Uniforms, not storage buffers: storage reads in the fragment stage cost ~4x more on llvmpipe.
const MAX_LIGHTS: u32 = 16u;
@group(0) @binding(1) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(2) var env_cube: texture_cube<f32>;
@group(0) @binding(3) var env_sampler: sampler;
@group(0) @binding(4) var<uniform> sh_coeffs: array<vec4<f32>, 9>;
