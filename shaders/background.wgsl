// background.wgsl — the distant scene: the probe mapped onto an infinitely distant enclosing
// surface. A full-screen triangle at the far plane (depth 1), drawn after the local scene with
// depth test <=, so only uncovered pixels look up the cube map along their view ray.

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
    return vec4<f32>(radiance * f32(frame.flags.z), 1.0);
}
