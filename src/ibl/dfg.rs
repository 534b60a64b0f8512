//! The split sum's BRDF table (docs/pbr.md, "DFG"): for n·v across and perceptual roughness
//! down, A and B of the specular's directional albedo F0·A + B and C of the Fresnel-weighted
//! diffuse's (1 − F0)(1 − C), made once at start on the GPU (shaders/dfg.wgsl; texel (i, j) at
//! n·v = max(i/(DFG_SIZE − 1), 1e-3), r = j/(DFG_SIZE − 1)). [`dfg`] is its
//! CPU twin, sample for sample; the test holds both to an independent quadrature.

use crate::codes::DFG_SIZE;
use crate::gpu::{shader_module, Gpu};
use glam::Vec3;

/// Samples of each integral per texel (shaders/dfg.wgsl `DFG_SAMPLES`).
pub const DFG_SAMPLES: u32 = 1024;

/// The table on the GPU: RGBA16F, DFG_SIZE², (A, B, C, 1).
#[derive(Clone)]
pub struct DfgTable {
    /// The texture (COPY_SRC: tests read it back).
    pub texture: wgpu::Texture,
    /// Its view, bound to the forward pass.
    pub view: wgpu::TextureView,
}

impl DfgTable {
    /// The device's table: made by the first renderer, kept by the device's cache
    /// (src/gpu/cache.rs) for those that follow; it depends on nothing else.
    pub fn shared(gpu: &Gpu) -> DfgTable {
        crate::gpu::cache::memo(gpu, "dfg table".into(), || DfgTable::new(gpu))
    }

    /// Makes the table: its own submit (no wait; the first frame's submit follows it).
    pub fn new(gpu: &Gpu) -> DfgTable {
        let device = &gpu.device;
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("dfg table"),
            size: wgpu::Extent3d { width: DFG_SIZE, height: DFG_SIZE, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba16Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = texture.create_view(&Default::default());
        let module = shader_module(gpu, "dfg", gpu.cube_format);
        let pipeline = crate::gpu::cache::compute_pipeline(
            gpu,
            &wgpu::ComputePipelineDescriptor {
                label: Some("dfg"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            },
        );
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dfg"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) }],
        });
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_compute_pass(&Default::default());
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(DFG_SIZE.div_ceil(8), DFG_SIZE.div_ceil(8), 1);
        }
        gpu.queue.submit([encoder.finish()]);
        DfgTable { texture, view }
    }
}

fn hammersley(i: u32, n: u32) -> (f32, f32) {
    ((i as f32 + 0.5) / n as f32, i.reverse_bits() as f32 * 2.328_306_4e-10)
}

/// GGX D (common.wgsl `ggx_d`).
pub fn ggx_d(n_dot_h: f32, a: f32) -> f32 {
    let a2 = a * a;
    let d = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0;
    a2 / (std::f32::consts::PI * d * d)
}

/// Height-correlated Smith visibility G/(4 n·l n·v) (common.wgsl `smith_visibility`).
pub fn smith_visibility(n_dot_l: f32, n_dot_v: f32, a: f32) -> f32 {
    let a2 = a * a;
    let gv = n_dot_l * (n_dot_v * n_dot_v * (1.0 - a2) + a2).sqrt();
    let gl = n_dot_v * (n_dot_l * n_dot_l * (1.0 - a2) + a2).sqrt();
    if gv + gl > 0.0 {
        0.5 / (gv + gl)
    } else {
        0.0
    }
}

fn schlick_weight(v_dot_h: f32) -> f32 {
    (1.0 - v_dot_h).clamp(0.0, 1.0).powi(5)
}

/// (A, B, C, λ) at n·v and perceptual roughness r, as shaders/dfg.wgsl estimates them (λ: the
/// lean that points R' at the lobe's centroid, [`centroid_lean`]).
pub fn dfg(n_dot_v: f32, roughness: f32, samples: u32) -> [f32; 4] {
    let a = roughness * roughness;
    let v = Vec3::new((1.0 - n_dot_v * n_dot_v).sqrt(), 0.0, n_dot_v);
    let mut acc = [0.0f64; 3];
    let mut centroid = [0.0f32; 2];
    for i in 0..samples {
        let (x, y) = hammersley(i, samples);
        let cos_t = ((1.0 - y) / (1.0 + (a * a - 1.0) * y)).sqrt();
        let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
        let phi = std::f32::consts::TAU * x;
        let h = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
        let vh = v.dot(h);
        let l = 2.0 * vh * h - v;
        if l.z > 0.0 && vh > 0.0 {
            let g = smith_visibility(l.z, n_dot_v, a) * l.z * 4.0 * vh / h.z;
            let fc = schlick_weight(vh);
            acc[0] += ((1.0 - fc) * g) as f64;
            acc[1] += (fc * g) as f64;
            centroid[0] += g * l.x;
            centroid[1] += g * l.z;
        }
        let s = y.sqrt();
        let lc = Vec3::new(s * phi.cos(), s * phi.sin(), (1.0 - y).sqrt());
        acc[2] += schlick_weight(v.dot((lc + v).normalize())) as f64;
    }
    let [a, b, c] = acc.map(|x| (x / samples as f64) as f32);
    [a, b, c, centroid_lean(centroid, v)]
}

/// λ with n + λ (R − n) along the centroid `c` (its x, z; n = +Z, R = reflect(−v, n)); 1 where
/// R = n (shaders/dfg.wgsl `centroid_lean`).
pub fn centroid_lean(c: [f32; 2], v: Vec3) -> f32 {
    let (rx, rz) = (-v.x, v.z);
    let den = rx * c[1] - c[0] * (rz - 1.0);
    if den.abs() > 1e-8 && rx.abs() > 1e-4 {
        (c[0] / den).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// (A, B, C) straight from their definitions by a midpoint rule over the hemisphere of l in
/// (θ, φ), no importance sampling: the reference the table and the furnace are held to
/// (accurate where the grid resolves the lobe, r ≥ 0.2).
pub fn dfg_by_quadrature(n_dot_v: f64, roughness: f64) -> [f64; 3] {
    use std::f64::consts::PI;
    let a = (roughness * roughness) as f32;
    let v = Vec3::new((1.0 - n_dot_v * n_dot_v).sqrt() as f32, 0.0, n_dot_v as f32);
    let (nt, np) = (800, 400);
    let mut acc = [0.0f64; 3];
    for i in 0..nt {
        let t = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
        for j in 0..np {
            let p = (j as f64 + 0.5) / np as f64 * PI; // symmetric in φ: half, doubled
            let l = Vec3::new((t.sin() * p.cos()) as f32, (t.sin() * p.sin()) as f32, t.cos() as f32);
            let h = (l + v).normalize();
            let fc = schlick_weight(v.dot(h)) as f64;
            let f1 = (ggx_d(h.z, a) * smith_visibility(l.z, n_dot_v as f32, a)) as f64;
            let dw = 2.0 * t.sin() * (PI / 2.0 / nt as f64) * (PI / np as f64);
            let cos = l.z as f64;
            acc[0] += (1.0 - fc) * f1 * cos * dw;
            acc[1] += fc * f1 * cos * dw;
            acc[2] += fc * cos / PI * dw;
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fourth channel leans R to the white metal lobe's centroid: n + λ (R − n) points where
    /// the lobe's mean direction does, by a midpoint quadrature of f₁ (n·l) over l.
    #[test]
    fn the_lean_points_at_the_lobes_centroid() {
        use std::f64::consts::PI;
        for &(nv, r) in &[(0.3f32, 0.25f32), (0.6, 0.25), (0.6, 0.35), (0.9, 0.15)] {
            let a = r * r;
            let v = Vec3::new((1.0 - nv * nv).sqrt(), 0.0, nv);
            let (nt, np) = (900, 900);
            let mut c = glam::DVec3::ZERO;
            for i in 0..nt {
                let t = (i as f64 + 0.5) / nt as f64 * PI / 2.0;
                for j in 0..np {
                    let p = (j as f64 + 0.5) / np as f64 * 2.0 * PI;
                    let l = Vec3::new((t.sin() * p.cos()) as f32, (t.sin() * p.sin()) as f32, t.cos() as f32);
                    let h = (l + v).normalize();
                    let w = (ggx_d(h.z, a) * smith_visibility(l.z, nv, a) * l.z) as f64 * t.sin();
                    c += l.as_dvec3() * w;
                }
            }
            let want = c.as_vec3().normalize();
            let lean = dfg(nv, r, DFG_SAMPLES)[3];
            let rr = Vec3::new(-v.x, 0.0, v.z);
            let got = (Vec3::Z + lean * (rr - Vec3::Z)).normalize();
            let off = got.dot(want).clamp(-1.0, 1.0).acos().to_degrees();
            let lagarde = (1.0 - a) * ((1.0 - a).sqrt() + a);
            let off_lagarde =
                (Vec3::Z + lagarde * (rr - Vec3::Z)).normalize().dot(want).clamp(-1.0, 1.0).acos().to_degrees();
            assert!(off < 0.25, "n·v {nv} r {r}: λ {lean} is {off}° off the centroid (Lagarde's {off_lagarde}°)");
        }
    }

    /// The sampled table agrees with the quadrature where the quadrature resolves the lobe
    /// (r ≥ 0.25; narrower lobes are finer than its grid).
    #[test]
    fn the_twin_matches_a_quadrature_of_the_definitions() {
        for &r in &[0.25f32, 0.5, 0.75, 1.0] {
            for &nv in &[0.1f32, 0.5, 0.9] {
                let s = dfg(nv, r, DFG_SAMPLES);
                let q = dfg_by_quadrature(nv as f64, r as f64);
                for c in 0..3 {
                    assert!(
                        (s[c] as f64 - q[c]).abs() < 0.01,
                        "r {r} n·v {nv} channel {c}: sampled {} quadrature {}",
                        s[c],
                        q[c]
                    );
                }
            }
        }
        // a smooth white metal reflects everything; a rough one loses energy to the missing
        // multiple scattering (Kulla & Conty 2017: about 40 % at α = 1 and grazing)
        let smooth = dfg(0.9, 0.05, DFG_SAMPLES);
        assert!((smooth[0] + smooth[1] - 1.0).abs() < 0.01, "{smooth:?}");
        let rough = dfg(0.1, 1.0, DFG_SAMPLES);
        assert!(rough[0] + rough[1] < 0.8, "{rough:?}");
    }
}
