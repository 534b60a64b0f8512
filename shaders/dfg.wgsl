// dfg.wgsl — the split sum's BRDF table (docs/pbr.md, "DFG"), made once at start. Texel (i, j)
// is n·v = max(i/(DFG_SIZE − 1), 1e-3), perceptual roughness r = j/(DFG_SIZE − 1), α = r²
// (texel centres on both ends: r = 1 is looked up at its own texel, not clamped to r < 1 where
// E_ss is 1 % higher; common.wgsl `dfg_uv`):
//   x = A = ∫ (1 − (1 − v·h)⁵) f₁ (n·l) dl,   y = B = ∫ (1 − v·h)⁵ f₁ (n·l) dl
// where f₁ = D·V is the specular lobe without Fresnel, so that the directional albedo of the
// specular is F0·A + B (A + B for white metal: the single-scattering energy E_ss that the
// forward pass compensates), and
//   z = C = 1/π ∫ (1 − v·h)⁵ (n·l) dl      (h = normalize(l + v), l cosine-distributed)
// so that the Fresnel-weighted diffuse (1 − F) base/π has directional albedo (1 − F0)(1 − C)
// base. A, B by GGX importance sampling (estimator V·(n·l)·4(v·h)/(n·h)), C by cosine sampling;
// DFG_SAMPLES of each, and
//   w = λ such that normalize(n + λ (R − n)) is the centroid of the white metal's lobe
//       f₁ (n·l) over l (the same samples, the same weights): the split sum's lookup direction at
//       low roughness (docs/pbr.md, "The lookup direction").
// The CPU twin is src/ibl/dfg.rs `dfg`.

const DFG_SAMPLES: u32 = 1024u;

@group(0) @binding(0) var dst: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8, 1)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= DFG_SIZE || id.y >= DFG_SIZE) { return; }
    let nv = max(f32(id.x) / f32(DFG_SIZE - 1u), 1e-3);
    let r = f32(id.y) / f32(DFG_SIZE - 1u);
    let a = r * r;
    let v = vec3<f32>(sqrt(1.0 - nv * nv), 0.0, nv);
    var acc = vec3<f32>(0.0);
    var centroid = vec2<f32>(0.0);   // Σ g l in the (x, z) plane of n and v
    for (var i = 0u; i < DFG_SAMPLES; i++) {
        let xi = hammersley(i, DFG_SAMPLES);
        let h = ggx_sample(xi, a);
        let vh = dot(v, h);
        let l = 2.0 * vh * h - v;
        if (l.z > 0.0 && vh > 0.0) {
            let g = smith_visibility(l.z, nv, a) * l.z * 4.0 * vh / h.z;
            let fc = schlick_weight(vh);
            acc += vec3<f32>((1.0 - fc) * g, fc * g, 0.0);
            centroid += g * l.xz;
        }
        // cosine-distributed l for the diffuse's Fresnel weight
        let sin_t = sqrt(xi.y);
        let phi = TWO_PI * xi.x;
        let lc = vec3<f32>(sin_t * cos(phi), sin_t * sin(phi), sqrt(1.0 - xi.y));
        acc.z += schlick_weight(dot(v, normalize(lc + v)));
    }
    textureStore(dst, vec2<u32>(id.xy), vec4<f32>(acc / f32(DFG_SAMPLES), centroid_lean(centroid, v)));
}

// λ with n + λ (R − n) along c (n = +Z, R = reflect(−v, n) in the x–z plane); 1 where R = n.
fn centroid_lean(c: vec2<f32>, v: vec3<f32>) -> f32 {
    let rx = -v.x;
    let rz = v.z;
    let den = rx * c.y - c.x * (rz - 1.0);
    return select(1.0, clamp(c.x / den, 0.0, 1.0), abs(den) > 1e-8 && abs(rx) > 1e-4);
}
