//! The radiance cube with a dominant light's cone masked out, and its mips: what the glossy and
//! GGX prefilters convolve when the probe has such a light (shaders/mask_light.wgsl). A sun
//! 10⁵× its sky read through filtered lookups leaves blotches in wide lobes; the forward pass
//! adds the light through each material's own lobe instead (docs/glossy.md, docs/pbr.md).

use super::{CubeMips, EnvCube};
use crate::gpu::shader_module;
use wgpu::util::DeviceExt;

/// A prefilter's compute pipeline (entry `main` of `shader`) and the trilinear sampler its
/// filtered lookups read the source's mips with: the glossy and GGX prefilters share the shape.
pub fn prefilter_pipeline(
    gpu: &crate::gpu::Gpu,
    shader: &'static str,
    format: wgpu::TextureFormat,
) -> (wgpu::ComputePipeline, wgpu::Sampler) {
    let device = &gpu.device;
    let module = shader_module(gpu, shader, format);
    let pipeline = crate::gpu::cache::compute_pipeline(
        gpu,
        &wgpu::ComputePipelineDescriptor {
            label: Some(shader),
            layout: None,
            module: &module,
            entry_point: Some("main"),
            compilation_options: Default::default(),
            cache: None,
        },
    );
    let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(shader),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    (pipeline, sampler)
}

/// The radiance cube with the dominant light's cone masked out, and its mips.
pub struct MaskedSource {
    pub cube: EnvCube,
    mips: CubeMips,
    pipeline: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
}

impl MaskedSource {
    /// `light`: the SH projection's cone (direction, cos of the half-angle); above 1 there is no
    /// light and nothing to mask (`None`: read the source itself).
    pub fn new(gpu: &crate::gpu::Gpu, src: &EnvCube, light: [f32; 4]) -> Option<MaskedSource> {
        let device = &gpu.device;
        if light[3] > 1.0 {
            return None;
        }
        let cube = EnvCube::new(device, src.size, src.format);
        let module = shader_module(gpu, "mask_light", src.format);
        let pipeline = crate::gpu::cache::compute_pipeline(
            gpu,
            &wgpu::ComputePipelineDescriptor {
                label: Some("mask_light"),
                layout: None,
                module: &module,
                entry_point: Some("mask_light"),
                compilation_options: Default::default(),
                cache: None,
            },
        );
        let cone = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("light cone"),
            contents: bytemuck::cast_slice(&light),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("mask_light"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&src.level_views[0]) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&cube.level_views[0]) },
                wgpu::BindGroupEntry { binding: 2, resource: cone.as_entire_binding() },
            ],
        });
        let mips = CubeMips::new(gpu, &cube);
        Some(MaskedSource { cube, mips, pipeline, bind })
    }

    /// Records the mask and the masked cube's mips into `pass`.
    pub fn encode_in(&self, pass: &mut wgpu::ComputePass) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind, &[]);
        pass.dispatch_workgroups(self.cube.size.div_ceil(8), self.cube.size.div_ceil(8), 6);
        self.mips.encode_in(pass, &self.cube);
    }
}
