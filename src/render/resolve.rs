//! The resolve pass (shaders/resolve.wgsl): k × k supersampled pixels, each with m MSAA samples,
//! averaged into one pixel of the output in linear HDR. Used for the camera view when it is
//! supersampled or weighted, and for capture atlases; a plain MSAA box resolve of the camera
//! uses the hardware resolve instead (a render pass's `resolve_target`).

use crate::gpu::{draw_fullscreen, fullscreen_pipeline, shader_module, PassTimer};
use crate::scene::ResolveFilter;

pub struct Resolve {
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
}

impl Resolve {
    /// `source`: the target rendered into, `samples` MSAA samples a pixel and `supersample`
    /// pixels a side per output pixel; output pixels are written in `format`.
    pub fn new(
        gpu: &crate::gpu::Gpu,
        source: &wgpu::TextureView,
        samples: u32,
        supersample: u32,
        filter: ResolveFilter,
        format: wgpu::TextureFormat,
    ) -> Resolve {
        let constants = [
            ("SS", supersample as f64),
            ("SAMPLES", samples as f64),
            ("WEIGHTED", (filter == ResolveFilter::LuminanceWeighted) as u32 as f64),
        ];
        let multisampled = samples > 1;
        let entry = if multisampled { "fs_resolve_ms" } else { "fs_resolve" };
        Resolve::build(gpu, source, multisampled, entry, &constants, format)
    }

    fn build(
        gpu: &crate::gpu::Gpu,
        source: &wgpu::TextureView,
        multisampled: bool,
        entry: &str,
        constants: &[(&str, f64)],
        format: wgpu::TextureFormat,
    ) -> Resolve {
        let device = &gpu.device;
        let binding = if multisampled { 1 } else { 0 };
        let layout = crate::gpu::cache::bind_group_layout(
            gpu,
            &wgpu::BindGroupLayoutDescriptor {
                label: Some("resolve"),
                entries: &[wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        // textureLoad only: rgba32float need not be filterable
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled,
                    },
                    count: None,
                }],
            },
        );
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("resolve"),
            layout: &layout,
            entries: &[wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(source) }],
        });
        let module = shader_module(gpu, "resolve", format);
        let pipeline_layout = crate::gpu::cache::pipeline_layout(
            gpu,
            &wgpu::PipelineLayoutDescriptor {
                label: Some("resolve"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            },
        );
        let pipeline = fullscreen_pipeline(gpu, "resolve", &module, Some(&pipeline_layout), entry, constants, format);
        Resolve { pipeline, bind }
    }

    /// Bilinear upsampling of `source` (single-sampled) to the target's size: each target pixel
    /// centre maps to the same relative position in the source (`fs_upsample`).
    pub fn upsample(
        gpu: &crate::gpu::Gpu,
        source: &wgpu::TextureView,
        (width, height): (u32, u32),
        format: wgpu::TextureFormat,
    ) -> Resolve {
        let constants = [("OUT_W", width as f64), ("OUT_H", height as f64)];
        Resolve::build(gpu, source, false, "fs_upsample", &constants, format)
    }

    /// Resolve into `target` (the whole of it).
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        timer: &mut PassTimer,
        label: &'static str,
    ) {
        draw_fullscreen(encoder, label, target, &self.pipeline, &self.bind, timer.render_pass(label));
    }
}
