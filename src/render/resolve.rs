//! The resolve pass (shaders/resolve.wgsl): k × k supersampled pixels, each with m MSAA samples,
//! averaged into one pixel of the output in linear HDR. Used for the camera view when it is
//! supersampled or weighted, and for capture atlases; a plain MSAA box resolve of the camera
//! uses the hardware resolve instead (a render pass's `resolve_target`).

use crate::gpu::{draw_fullscreen, texture_pass, PassTimer};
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
        let binding = if multisampled { 1 } else { 0 };
        let (pipeline, bind) = texture_pass(gpu, "resolve", entry, (binding, source, multisampled), constants, format);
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
