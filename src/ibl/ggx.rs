//! The environment prefiltered for the GGX lobe of `pbr` materials (docs/pbr.md, "Prefiltered
//! radiance"): rung k holds perceptual roughness r_k = GGX_ROUGHNESS_STEP · k, convolved with
//! the split sum's n = v = R lobe (shaders/ggx_prefilter.wgsl). Rung 0 is the radiance cube
//! itself; rungs 1 … GGX_SHARP_LEVELS are the mips of the `sharp` cube (each as coarse as its
//! lobe allows, and r = 0.5 still on a face of 16), the rest the layers of
//! the `rough` cube array, all of face GGX_ROUGH_FACE (a wide lobe on a smaller face would be
//! bilinear facets). The forward pass blends the two rungs around a material's r
//! (forward.wgsl `ggx_prefiltered`).

use super::masked::{prefilter_pipeline, MaskedSource};
use super::EnvCube;
use crate::codes::{GGX_ROUGHNESS_STEP, GGX_ROUGH_FACE, GGX_ROUGH_LAYERS, GGX_SHARP_FACE, GGX_SHARP_LEVELS};
use crate::gpu::PassTimer;
use wgpu::util::DeviceExt;

/// The perceptual roughness of rung `k` (0: the radiance cube, a mirror).
pub fn ggx_rung_roughness(k: u32) -> f32 {
    GGX_ROUGHNESS_STEP * k as f32
}

/// Samples per texel of rung `k` (≥ 1): the wider the lobe, the more (the sharp cube's texels
/// fall by 4 a mip, so each rung costs about the same). The rough rungs are 16² faces, a few
/// thousand texels: 1024 samples there cost little, and at 256 their sampling noise showed as
/// blotches across a rough metal sphere (bilinear magnifies each texel's error). Rungs 2 to 4
/// (r = 0.2 to 0.4) had 64 and 128: their filtered samples' blur cost a white metal at r = 0.25
/// 0.3 points against the exact integral (docs/pbr.md, "Accuracy"); the counts now add about
/// 30 % to the prefilter's load.
pub fn ggx_rung_samples(k: u32) -> u32 {
    match k {
        0 => 1,
        1 => 32,
        2 => 128,
        3 | 4 => 256,
        5 => 512,
        _ => 1024,
    }
}

/// Samples per texel of rung `k` of a live capture, prefiltered every refresh: about a quarter
/// of the static probe's (at the full counts five metal captures cost ~0.7 s a frame on
/// llvmpipe, docs/pbr.md "Captures").
pub fn ggx_capture_samples(k: u32) -> u32 {
    match k {
        0 => 1,
        1 => 8,
        2 | 3 => 16,
        4 => 32,
        5 => 128,
        _ => 256,
    }
}

/// shaders/ggx_prefilter.wgsl `Params`.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    roughness: f32,
    samples: u32,
    texel_omega: f32,
    max_lod: f32,
}

/// The GGX rungs and the compute pass that fills them.
pub struct Ggx {
    /// Mip k − 1 holds rung k, k = 1 … GGX_SHARP_LEVELS.
    pub sharp: EnvCube,
    /// Layers 6j … 6j + 5 hold rung GGX_SHARP_LEVELS + 1 + j.
    pub rough: wgpu::Texture,
    /// `rough` as a cube array (what the forward pass samples).
    pub rough_view: wgpu::TextureView,
    masked: Option<MaskedSource>,
    pipeline: wgpu::ComputePipeline,
    /// Per rung 1 …: its bind group and its target's edge.
    rungs: Vec<(wgpu::BindGroup, u32)>,
}

impl Ggx {
    /// Prefiltered from `src` (whose mips must be recorded before [`Ggx::encode`]); `light` the
    /// SH projection's cone, masked out first (`MaskedSource`).
    /// The sharp cube's face is GGX_SHARP_FACE, or the source's when that is smaller (a live
    /// capture: its rung 1 is then as fine as the capture; its last mip still 8 or more).
    /// `capture`: a live capture's, prefiltered every refresh with a quarter of the samples
    /// (at the static probe's counts five metal captures cost ~0.7 s a frame on llvmpipe).
    pub fn new(gpu: &crate::gpu::Gpu, src: &EnvCube, light: [f32; 4], capture: bool) -> Ggx {
        let device = &gpu.device;
        let format = src.format;
        let face = GGX_SHARP_FACE.min(src.size).max(GGX_ROUGH_FACE << (GGX_SHARP_LEVELS - 2));
        let sharp = EnvCube::with_mips(device, face, GGX_SHARP_LEVELS, format);
        let rough = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("ggx rough"),
            size: wgpu::Extent3d {
                width: GGX_ROUGH_FACE,
                height: GGX_ROUGH_FACE,
                depth_or_array_layers: 6 * GGX_ROUGH_LAYERS,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let rough_view = rough.create_view(&wgpu::TextureViewDescriptor {
            label: Some("ggx rough cubes"),
            dimension: Some(wgpu::TextureViewDimension::CubeArray),
            ..Default::default()
        });
        let masked = MaskedSource::new(gpu, src, light);
        let read = masked.as_ref().map_or(src, |m| &m.cube);
        let (pipeline, sampler) = prefilter_pipeline(gpu, "ggx_prefilter", format);
        let layout = pipeline.get_bind_group_layout(0);
        let texel_omega = src.mean_texel_solid_angle();
        let rough_layers: Vec<wgpu::TextureView> = (0..GGX_ROUGH_LAYERS)
            .map(|j| {
                rough.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("ggx rough rung"),
                    dimension: Some(wgpu::TextureViewDimension::D2Array),
                    base_array_layer: 6 * j,
                    array_layer_count: Some(6),
                    ..Default::default()
                })
            })
            .collect();
        let targets = (0..GGX_SHARP_LEVELS)
            .map(|m| (&sharp.level_views[m as usize], sharp.level_size(m)))
            .chain(rough_layers.iter().map(|v| (v, GGX_ROUGH_FACE)));
        let rungs = targets
            .enumerate()
            .map(|(i, (view, edge))| {
                let k = i as u32 + 1;
                let params = Params {
                    roughness: ggx_rung_roughness(k),
                    samples: if capture { ggx_capture_samples(k) } else { ggx_rung_samples(k) },
                    texel_omega,
                    max_lod: (read.mip_count - 1) as f32,
                };
                let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("ggx rung params"),
                    contents: bytemuck::bytes_of(&params),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("ggx rung"),
                    layout: &layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&read.cube_view),
                        },
                        wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
                        wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(view) },
                        wgpu::BindGroupEntry { binding: 3, resource: buffer.as_entire_binding() },
                    ],
                });
                (bind, edge)
            })
            .collect();
        Ggx { sharp, rough, rough_view, masked, pipeline, rungs }
    }

    /// The masked radiance cube (with mips) the rungs are made from; `None`: the source itself.
    pub fn source(&self) -> Option<&wgpu::TextureView> {
        self.masked.as_ref().map(|m| &m.cube.cube_view)
    }

    /// Records the light's mask (if any) and every rung, timed under `label`.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer, label: &'static str) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.compute_pass(label),
        });
        if let Some(m) = &self.masked {
            m.encode_in(&mut pass);
        }
        pass.set_pipeline(&self.pipeline);
        for (bind, edge) in &self.rungs {
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(edge.div_ceil(8), edge.div_ceil(8), 6);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rungs run from a mirror to r = 1 in equal steps, and every rung has a texture.
    #[test]
    fn the_rungs_span_every_roughness() {
        let last = GGX_SHARP_LEVELS + GGX_ROUGH_LAYERS;
        assert_eq!(ggx_rung_roughness(0), 0.0);
        assert!((ggx_rung_roughness(last) - 1.0).abs() < 1e-6);
        // each sharp mip is no smaller than the rough face: a rung is never coarser than the next
        assert!(GGX_SHARP_FACE >> (GGX_SHARP_LEVELS - 1) >= GGX_ROUGH_FACE);
        assert!((1..=last).all(|k| ggx_rung_samples(k) >= ggx_rung_samples(k - 1)));
        assert!((1..=last).all(|k| ggx_capture_samples(k) >= ggx_capture_samples(k - 1)));
        assert!((1..=last).all(|k| ggx_capture_samples(k) <= ggx_rung_samples(k)));
    }
}
