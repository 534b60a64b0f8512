// frame.wgsl — bind groups shared by the background and forward passes (prepended after
// common.wgsl).
//   group 0: the view (camera or one cube-capture face; a dynamic offset picks the slot), lights
//   group 2: the environment a draw sees: a cube map and its SH (the static probe, or a capture)
// All uniforms, not storage buffers: storage reads in the fragment stage cost ~4x more on
// llvmpipe.

struct Frame {
    view_proj: mat4x4<f32>,
    inv_view_proj: mat4x4<f32>,
    eye: vec4<f32>,          // camera (or capture) position, w = 1; orthographic: (back, 0)
    ambient: vec4<f32>,      // c_amb of eq. 5-7
    // x: light count, z: background on (0/1), y and w unused (the diffuse IBL mode is the
    // forward pipelines' DIFFUSE_MODE constant)
    flags: vec4<u32>,
    // the viewport this view is drawn into, in framebuffer pixels: x, y, width, height (a
    // capture face is one viewport of an atlas); turns @builtin(position) back into a ray
    viewport: vec4<f32>,
}

// MAX_LIGHTS: generated from render::MAX_LIGHTS (src/codes.rs)

@group(0) @binding(0) var<uniform> frame: Frame;

// Unit vector from `p` towards the viewer. `eye` is homogeneous: w = 1 holds the eye's
// position, w = 0 an orthographic view's direction back towards the camera (a point at
// infinity), so one expression serves both.
fn to_viewer(p: vec3<f32>) -> vec3<f32> {
    return normalize(frame.eye.xyz - p * frame.eye.w);
}
@group(0) @binding(1) var<uniform> lights: array<Light, MAX_LIGHTS>;
@group(0) @binding(2) var env_sampler: sampler;

// The live occluders (src/render/occluders.rs, docs/occlusion.md): spheres (moving ones first,
// then static ones) and static planes, world space, this frame.
// MAX_OCCLUDER_SPHERES, MAX_OCCLUDER_PLANES: generated from the Rust constants
struct Occluders {
    counts: vec4<u32>,                                     // x moving spheres, y static spheres, z planes
    spheres: array<vec4<f32>, MAX_OCCLUDER_SPHERES>,       // centre, radius
    planes: array<vec4<f32>, MAX_OCCLUDER_PLANE_ROWS>,     // (normal, n·centre), (centre, half size)
}
@group(0) @binding(3) var<uniform> occluders: Occluders;

@group(2) @binding(0) var env_cube: texture_cube<f32>;
@group(2) @binding(1) var<uniform> irradiance_sh: Irradiance;   // SH + dominant light
@group(2) @binding(2) var irradiance_cube: texture_cube<f32>;   // E(n), prefiltered probes
@group(2) @binding(3) var glossy_a: texture_cube<f32>;   // the glossy ladder's even rungs (src/ibl/glossy.rs)
@group(2) @binding(4) var glossy_b: texture_cube<f32>;   // and its odd ones
// `pbr` materials (docs/pbr.md): the GGX rungs (src/ibl/ggx.rs) and the DFG table
@group(2) @binding(5) var ggx_sharp: texture_cube<f32>;
@group(2) @binding(6) var ggx_rough: texture_cube_array<f32>;
@group(2) @binding(7) var dfg_table: texture_2d<f32>;
// the radiance with mips, the dominant light masked out: what `specular_samples` reads
@group(2) @binding(8) var ggx_source: texture_cube<f32>;
// the static probe, in every environment: what a mirror reads where its live capture cannot see
// (forward.wgsl `parallax_dir`)
@group(2) @binding(9) var probe_cube: texture_cube<f32>;
