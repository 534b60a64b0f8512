// background.wgsl — the distant scene: the probe mapped onto an infinitely distant enclosing
// surface. A full-screen triangle at the far plane (depth 1), drawn after the local scene with
// depth test <=, so only uncovered pixels look up the cube map along their view ray.

// Capture faces: alpha is the drawn surface's distance, here infinity (forward.wgsl).
override WRITE_DISTANCE: bool = false;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) ndc: vec2<f32>,
}

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VsOut {
    let p = fullscreen_triangle(i);
    var out: VsOut;
    out.clip = vec4<f32>(p, 1.0, 1.0);
    out.ndc = p;
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    let far = frame.inv_view_proj * vec4<f32>(in.ndc, 1.0, 1.0);
    let near = frame.inv_view_proj * vec4<f32>(in.ndc, 0.0, 1.0);
    let dir = normalize(far.xyz / far.w - near.xyz / near.w);
    let radiance = textureSample(env_cube, env_sampler, dir).rgb;
    // alpha: in a capture face, the distance of what is drawn (forward.wgsl `target_alpha`)
    return vec4<f32>(radiance * f32(frame.flags.z), select(1.0, AT_INFINITY, WRITE_DISTANCE));
}
