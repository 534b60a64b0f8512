// sh_project.wgsl — project the cube map's radiance onto 9 SH coefficients, on the GPU.
//   L_lm = sum over texels of L(texel) * Y_lm(d) * dOmega(texel), dOmega exact (docs/conventions.md).
// Pass `partial`: each invocation accumulates a strided subset of texels in registers (barriers
// are expensive on llvmpipe), writing 10 partial sums. Pass `reduce`: one invocation per output,
// adding the partials in a fixed order, so the result is deterministic.
//
// Dominant light (docs/stability.md): texels inside the cone `params.light` (xyz: direction,
// w: cos of the half-angle; w > 1: no light) are not projected; their sum of L dOmega becomes
// the irradiance E_light of a directional light, E(n) = SH(n) + E_light max(n . d, 0), and
// their luminance-weighted mean of 1 - d.dir, the light's angular spread (for glossy lobes,
// forward.wgsl `light_lobe`). Order-2
// SH cannot hold a small bright sun (it rings to ~60 % off on the far side); the light can.
// A live capture projects with the probe's cone: what it sees of the sun (occluders included)
// is what it passes on.

struct Params { face_size: u32, level: u32, invocations: u32, _pad: u32, light: vec4<f32> }

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var cube: texture_2d_array<f32>;
@group(0) @binding(2) var<storage, read_write> partials: array<vec4<f32>>;
// 0..8: SH of the radiance outside the cone; 9: E_light (rgb) and its spread (w); 10: the cone
// (as params.light)
@group(0) @binding(3) var<storage, read_write> coeffs: array<vec4<f32>, 11>;

@compute @workgroup_size(64, 1, 1)
fn partial(@builtin(global_invocation_id) id: vec3<u32>) {
    let n = params.face_size;
    let total = 6u * n * n;
    // Nine named accumulators: a local array indexed in a loop spills to memory on llvmpipe.
    var a0 = vec3<f32>(0.0); var a1 = vec3<f32>(0.0); var a2 = vec3<f32>(0.0);
    var a3 = vec3<f32>(0.0); var a4 = vec3<f32>(0.0); var a5 = vec3<f32>(0.0);
    var a6 = vec3<f32>(0.0); var a7 = vec3<f32>(0.0); var a8 = vec3<f32>(0.0);
    var sun = vec3<f32>(0.0);
    var spread = 0.0;
    for (var t = id.x; t < total; t += params.invocations) {
        let face = t / (n * n);
        let rem = t % (n * n);
        let i = rem % n;
        let j = rem / n;
        let d = normalize(cube_dir(face, (vec2<f32>(f32(i), f32(j)) + 0.5) / f32(n)));
        let l = textureLoad(cube, vec2<u32>(i, j), face, params.level).rgb * texel_solid_angle(i, j, n);
        if dot(d, params.light.xyz) > params.light.w {
            sun += l;
            spread += luminance(l) * (1.0 - dot(d, params.light.xyz));
            continue;
        }
        a0 += l * 0.282095;
        a1 += l * (0.488603 * d.y);
        a2 += l * (0.488603 * d.z);
        a3 += l * (0.488603 * d.x);
        a4 += l * (1.092548 * d.x * d.y);
        a5 += l * (1.092548 * d.y * d.z);
        a6 += l * (0.315392 * (3.0 * d.z * d.z - 1.0));
        a7 += l * (1.092548 * d.x * d.z);
        a8 += l * (0.546274 * (d.x * d.x - d.y * d.y));
    }
    let base = id.x * 10u;
    partials[base + 0u] = vec4<f32>(a0, 0.0);
    partials[base + 1u] = vec4<f32>(a1, 0.0);
    partials[base + 2u] = vec4<f32>(a2, 0.0);
    partials[base + 3u] = vec4<f32>(a3, 0.0);
    partials[base + 4u] = vec4<f32>(a4, 0.0);
    partials[base + 5u] = vec4<f32>(a5, 0.0);
    partials[base + 6u] = vec4<f32>(a6, 0.0);
    partials[base + 7u] = vec4<f32>(a7, 0.0);
    partials[base + 8u] = vec4<f32>(a8, 0.0);
    partials[base + 9u] = vec4<f32>(sun, spread);
}

@compute @workgroup_size(11, 1, 1)
fn reduce(@builtin(local_invocation_id) id: vec3<u32>) {
    if id.x == 10u {
        coeffs[10] = params.light;
        return;
    }
    var sum = vec4<f32>(0.0);
    for (var p = 0u; p < params.invocations; p++) { sum += partials[p * 10u + id.x]; }
    if id.x == 9u {
        coeffs[9] = vec4<f32>(sum.xyz, sum.w / max(luminance(sum.xyz), 1e-30));
        return;
    }
    coeffs[id.x] = vec4<f32>(sum.xyz, 0.0);
}
