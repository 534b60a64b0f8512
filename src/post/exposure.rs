//! Exposure (shaders/post_exposure.wgsl, docs/post.md §6): the log-average luminance of R_1 in
//! partial sums, then one invocation that adds them, adapts over time and writes the scale.

use super::{entries, shader_module_unchecked, storage, uniform, Build};
use crate::scene::{ExposureMode, PostSettings};

pub(super) const EXPOSURE_INVOCATIONS: u32 = 256;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct ExposureParams {
    pub(super) invocations: u32,
    pub(super) auto_exposure: u32,
    pub(super) ev_scale: f32,
    pub(super) key: f32,
    pub(super) adapt_alpha: f32,
    pub(super) _pad: [f32; 3],
}

pub(super) struct ExposurePass {
    partial: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    params: wgpu::Buffer,
    /// What the final pass reads (and `report`): log-average and adapted luminance, the scale.
    pub(super) buffer: wgpu::Buffer,
}

/// The exposure pass measures the frame for automatic exposure (and for stage dumps); manual
/// exposure is a constant.
pub(super) fn runs_exposure(settings: &PostSettings, dump: bool) -> bool {
    dump || settings.exposure == ExposureMode::Auto
}

impl ExposurePass {
    /// Measures `r1`, the first reduce level.
    pub(super) fn new(b: &Build, r1: &wgpu::TextureView) -> ExposurePass {
        let device = &b.gpu.device;
        // both exposure entry points share one explicit layout (each alone uses a subset)
        let layout = {
            let buffer = |binding, ty| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
                count: None,
            };
            let rw = wgpu::BufferBindingType::Storage { read_only: false };
            crate::gpu::cache::bind_group_layout(
                b.gpu,
                &wgpu::BindGroupLayoutDescriptor {
                    label: Some("post exposure"),
                    entries: &[
                        buffer(0, wgpu::BufferBindingType::Uniform),
                        wgpu::BindGroupLayoutEntry {
                            binding: 1,
                            visibility: wgpu::ShaderStages::COMPUTE,
                            ty: wgpu::BindingType::Texture {
                                sample_type: wgpu::TextureSampleType::Float { filterable: false },
                                view_dimension: wgpu::TextureViewDimension::D2,
                                multisampled: false,
                            },
                            count: None,
                        },
                        buffer(2, rw),
                        buffer(3, rw),
                    ],
                },
            )
        };
        let pipeline_layout = crate::gpu::cache::pipeline_layout(
            b.gpu,
            &wgpu::PipelineLayoutDescriptor {
                label: Some("post exposure"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            },
        );
        let module = shader_module_unchecked(b.gpu, "post_exposure", b.format);
        let pipeline = |entry: &str| {
            crate::gpu::cache::compute_pipeline(
                b.gpu,
                &wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                },
            )
        };
        // also bound as a uniform: the final pass reads it per pixel, and storage reads are slow there
        let buffer = storage(device, "post exposure", 16, wgpu::BufferUsages::UNIFORM);
        if !runs_exposure(b.settings, b.dump) {
            // manual exposure is the constant 2^ev: written once, no pass
            let e = [0.0f32, 0.0, 2f32.powf(b.settings.ev), 0.0];
            b.gpu.queue.write_buffer(&buffer, 0, bytemuck::cast_slice(&e));
        }
        let partials =
            storage(device, "post exposure partials", EXPOSURE_INVOCATIONS as u64 * 4, wgpu::BufferUsages::empty());
        let params = uniform(device, &<ExposureParams as bytemuck::Zeroable>::zeroed());
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post exposure"),
            layout: &layout,
            entries: &entries(&[
                (0, params.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(r1)),
                (2, partials.as_entire_binding()),
                (3, buffer.as_entire_binding()),
            ]),
        });
        ExposurePass { partial: pipeline("partial"), finish: pipeline("finish"), bind, params, buffer }
    }

    /// This frame's parameters, for one frame of a sequence at `fps`.
    pub(super) fn write_params(&self, queue: &wgpu::Queue, s: &PostSettings, fps: f32) {
        let alpha = if s.adapt_speed > 0.0 { 1.0 - (-s.adapt_speed / fps).exp() } else { 1.0 };
        let p = ExposureParams {
            invocations: EXPOSURE_INVOCATIONS,
            auto_exposure: (s.exposure == ExposureMode::Auto) as u32,
            ev_scale: 2f32.powf(s.ev),
            key: s.key,
            adapt_alpha: alpha,
            _pad: [0.0; 3],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&p));
    }

    pub(super) fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut crate::gpu::PassTimer) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("post_exposure"),
            timestamp_writes: timer.compute_pass("post_exposure"),
        });
        pass.set_bind_group(0, &self.bind, &[]);
        pass.set_pipeline(&self.partial);
        pass.dispatch_workgroups(EXPOSURE_INVOCATIONS / 64, 1, 1);
        pass.set_pipeline(&self.finish);
        pass.dispatch_workgroups(1, 1, 1);
    }
}
