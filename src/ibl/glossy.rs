//! Glossy reflections (docs/glossy.md): the radiance cube convolved with normalised Phong lobes
//! about the reflection direction R,
//!
//!   G_n(R) = ∫ L(ω) (n+1)/(2π) max(R·ω, 0)^n dω,
//!
//! on a ladder of exponents n_j = n_0 / 2^j held by the mips of two cubes: cube A's mip k (face
//! F_k) holds rung 2k, n = (F_k / GLOSSY_FACE_PER_ROOT_N)², a lobe 1/√n about two texels of its
//! level wide; cube B's mip k holds rung 2k + 1, half that n, on the same face. Each level is as
//! coarse as its lobe allows, and the forward pass blends the two rungs around the material's n
//! (common.wgsl `glossy_lookup`). Rungs a factor 2 apart, not the 4 of one mip chain: a blend
//! of two lobes is not the lobe between them, and the further apart they are the further off the
//! blend is (docs/glossy.md, "How", has the figures).
//!
//! Each texel is estimated by importance sampling the lobe (cos θ = ξ^(1/(n+1))) with filtered
//! lookups from the source cube's mips (Colbert & Křivánek 2007, GPU Gems 3 ch. 20): a sample of
//! density p stands for the solid angle Ω_s = 1/(N p) and reads the source mip whose texels are
//! that big (Colbert & Křivánek add a level; that blurs narrow lobes at 16 samples). The weight of a sample
//! is lobe/pdf = 1, so a uniform environment comes out exactly (the furnace). The CPU twin,
//! sample for sample, is pytools/pytools/prefilter.py `prefilter_phong`.
//!
//! A dominant light (a sun: `dominant.rs`) is not prefiltered: the cube is convolved with its
//! cone masked out (the cone the SH projection takes out, whose content the SH buffer carries
//! as E_light and its spread), and the forward pass adds the light's lobe for the material's
//! own n (forward.wgsl `light_lobe`). A sun 10⁵× its sky read through filtered lookups leaves
//! blotches in wide lobes, and blending two rungs misplaces its highlight's energy; the light
//! term has neither (docs/glossy.md, "Accuracy").

use super::masked::{prefilter_pipeline, MaskedSource};
use super::EnvCube;
use crate::gpu::PassTimer;
use wgpu::util::DeviceExt;

pub use crate::codes::GLOSSY_FACE_PER_ROOT_N;

/// The largest face of a glossy cube (n_0 = 4096, a lobe 0.9° wide): sharper lobes than
/// rung 0 are blended with the mirror reflection in the forward pass.
pub const GLOSSY_MAX_FACE: u32 = 256;

/// The Phong exponent of rung `j` of the ladder of glossy cubes whose mip 0 is `top` texels wide:
/// n_j = (top / GLOSSY_FACE_PER_ROOT_N)² / 2^j, held by cube A (j even) at mip j/2 and by cube B
/// (j odd) at mip (j − 1)/2.
pub fn rung_shininess(top: u32, j: u32) -> f32 {
    (top as f32 / GLOSSY_FACE_PER_ROOT_N).powi(2) / 2f32.powi(j as i32)
}

/// The exponent that mip `level` of glossy cube `cube` (0: A, 1: B) holds.
pub fn level_shininess(top: u32, cube: u32, level: u32) -> f32 {
    rung_shininess(top, 2 * level + cube)
}

/// Samples per texel at each level: how many the static probe (once, at load) and a live
/// capture (every frame) spend.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GlossySamples {
    /// Samples per texel at levels 0 and 1 (the levels with most texels).
    pub base: u32,
    /// The cap further down.
    pub max: u32,
}

impl GlossySamples {
    /// The static probe's: pytools `prefilter --samples 16`'s rule.
    pub const STATIC: GlossySamples = GlossySamples { base: 16, max: 1024 };
    /// A live capture's at a 128² face (it is prefiltered every frame it is re-rendered).
    pub const CAPTURE: GlossySamples = GlossySamples { base: 8, max: 256 };

    /// A live capture's of face `face`: CAPTURE's at 128², and (128/face)² times its base on a
    /// smaller face, the same work a level. The top levels of a small face hold wide lobes: with
    /// 8 samples a 16² capture left a glossy sphere at n = 8 5 % off the brute force
    /// (docs/glossy.md, "Captures").
    pub fn for_capture(face: u32) -> GlossySamples {
        let k = (128 / face.max(1)).max(1);
        GlossySamples { base: (Self::CAPTURE.base * k * k).min(Self::CAPTURE.max), ..Self::CAPTURE }
    }

    /// `base` at levels 0 and 1, × 4 per further level (the texel count falls by 4 a level, so
    /// each level costs about the same), capped: pytools `samples_for_level`.
    pub fn at(self, level: u32) -> u32 {
        let k = level.saturating_sub(1).min(15);
        (self.base as u64 * 4u64.pow(k)).min(self.max as u64) as u32
    }
}

/// The prefilter's per-level parameters (shaders/glossy_prefilter.wgsl `Params`).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    shininess: f32,
    samples: u32,
    /// Solid angle of a texel of the source's mip 0 (4π / 6N², the mean).
    texel_omega: f32,
    /// The source's last mip.
    max_lod: f32,
}

/// The two glossy cubes (A, B) and the compute pass that fills them from a radiance cube with
/// mips.
pub struct Glossy {
    /// Mip k of cube c: the source convolved with the lobe of [`level_shininess`]`(size, c, k)`.
    pub cubes: [EnvCube; 2],
    masked: Option<MaskedSource>,
    pipeline: wgpu::ComputePipeline,
    /// One bind group (source, target level, its parameters) per level of A, then of B.
    binds: Vec<wgpu::BindGroup>,
    /// Samples per texel, per level.
    pub samples: Vec<u32>,
    /// Which faces [`Glossy::encode`] prefilters: the first, and (CPU side) how many.
    face_range: wgpu::Buffer,
    face_count: std::cell::Cell<u32>,
}

impl Glossy {
    /// Glossy cubes of face min(source, [`GLOSSY_MAX_FACE`]) reading `src` (whose mips must be
    /// built before [`Glossy::encode`] runs). `light`: the SH projection's cone (direction, cos
    /// of the half-angle; above 1: no light), masked out of what is prefiltered.
    pub fn new(gpu: &crate::gpu::Gpu, src: &EnvCube, samples: GlossySamples, light: [f32; 4]) -> Glossy {
        let device = &gpu.device;
        let size = src.size.min(GLOSSY_MAX_FACE);
        let cubes = [0, 1].map(|_| EnvCube::new(device, size, src.format));
        let masked = MaskedSource::new(gpu, src, light);
        let read = masked.as_ref().map_or(src, |m| &m.cube);
        let (pipeline, sampler) = prefilter_pipeline(gpu, "glossy_prefilter", src.format);
        let layout = pipeline.get_bind_group_layout(0);
        let face_range = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("glossy faces"),
            contents: bytemuck::cast_slice(&[0u32; 4]),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let levels = cubes[0].mip_count;
        let per_level: Vec<u32> = (0..levels).map(|k| samples.at(k)).collect();
        let texel_omega = src.mean_texel_solid_angle();
        let mut binds = Vec::new();
        for (c, cube) in cubes.iter().enumerate() {
            for k in 0..levels {
                let params = Params {
                    shininess: level_shininess(size, c as u32, k),
                    samples: per_level[k as usize],
                    texel_omega,
                    max_lod: (read.mip_count - 1) as f32,
                };
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("glossy level params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                binds.push(device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("glossy level"),
                    layout: &layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&read.cube_view),
                        },
                        wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&cube.level_views[k as usize]),
                        },
                        wgpu::BindGroupEntry { binding: 3, resource: buffer.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 8, resource: face_range.as_entire_binding() },
                    ],
                }));
            }
        }
        Glossy { cubes, masked, pipeline, binds, samples: per_level, face_range, face_count: std::cell::Cell::new(6) }
    }

    /// Prefilter only `faces` from now on: consecutive faces mod 6 (a live capture's faces
    /// re-rendered this frame, `faces_for_frame`), so that the prefilter costs what they do; see
    /// [`Glossy::copy_from`] for the others.
    pub fn set_faces(&self, queue: &wgpu::Queue, faces: &[u32]) {
        let first = faces.first().copied().unwrap_or(0);
        debug_assert!(faces.iter().enumerate().all(|(i, &f)| f == (first + i as u32) % 6), "{faces:?}");
        queue.write_buffer(&self.face_range, 0, bytemuck::cast_slice(&[first, 0, 0, 0]));
        self.face_count.set(faces.len().min(6) as u32);
    }

    /// Copy every level of `other`'s cubes into these (the faces a frame does not prefilter
    /// keep the other capture buffer's, which is newer).
    pub fn copy_from(&self, encoder: &mut wgpu::CommandEncoder, other: &Glossy) {
        for (dst, src) in self.cubes.iter().zip(&other.cubes) {
            for level in 0..dst.mip_count {
                let n = dst.level_size(level);
                encoder.copy_texture_to_texture(
                    wgpu::TexelCopyTextureInfo { mip_level: level, ..src.texture.as_image_copy() },
                    wgpu::TexelCopyTextureInfo { mip_level: level, ..dst.texture.as_image_copy() },
                    wgpu::Extent3d { width: n, height: n, depth_or_array_layers: 6 },
                );
            }
        }
    }

    /// Records the light's mask (if any) and every level of both cubes, timed under `label`.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer, label: &'static str) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.compute_pass(label),
        });
        if let Some(m) = &self.masked {
            m.encode_in(&mut pass);
        }
        pass.set_pipeline(&self.pipeline);
        let levels = self.cubes[0].mip_count as usize;
        for (i, bind) in self.binds.iter().enumerate() {
            let size = self.cubes[0].level_size((i % levels) as u32);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(size.div_ceil(8), size.div_ceil(8), self.face_count.get());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ladder_halves_n_a_rung_and_each_lobe_spans_two_to_three_texels() {
        assert_eq!(level_shininess(256, 0, 0), 4096.0);
        assert_eq!(level_shininess(256, 1, 0), 2048.0);
        assert_eq!(level_shininess(256, 0, 2), 256.0);
        assert_eq!(level_shininess(128, 0, 0), 1024.0);
        assert_eq!(level_shininess(256, 0, 8), 1.0 / 16.0);
        for j in 0..17 {
            assert_eq!(rung_shininess(256, j + 1) * 2.0, rung_shininess(256, j));
        }
        // the lobe's angular width 1/√n against its level's texel (2/F radians at a face centre)
        for k in 0..8 {
            let f = (256 >> k) as f32;
            for (c, want) in [(0, 2.0), (1, 2.0 * 2f32.sqrt())] {
                let sigma_texels = (1.0 / level_shininess(256, c, k).sqrt()) / (2.0 / f);
                assert!((sigma_texels - want).abs() < 1e-4, "cube {c} level {k}: {sigma_texels}");
            }
        }
    }

    #[test]
    fn every_level_costs_about_the_same() {
        let s = GlossySamples::STATIC;
        assert_eq!((0..6).map(|k| s.at(k)).collect::<Vec<_>>(), [16, 16, 64, 256, 1024, 1024]);
        assert_eq!(GlossySamples::CAPTURE.at(9), 256);
    }
}
