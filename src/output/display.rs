//! The frame into a render target the caller owns: a full-screen pass that draws the post
//! chain's display-linear result D (`PostChain::display`) into any colour view, recorded into the
//! caller's encoder — no readback, no wait. The desktop app draws its view texture with it; an
//! embedding program draws its own texture or swap-chain image (examples/offscreen).
//!
//! The target's format decides the encoding (shaders/display.wgsl `ENCODE_SRGB`): a plain 8-bit
//! unorm target gets sRGB code values (the bytes frame.png holds), an `*-srgb` target gets D and
//! encodes it on store, a float target gets D.

use crate::gpu::{draw_fullscreen, fullscreen_pipeline, Gpu};
use crate::session::Session;

/// A full-screen pass that draws a session's display-linear result D into a colour view of
/// [`DisplayPass::format`], encoding sRGB in the shader for plain 8-bit unorm targets.
pub struct DisplayPass {
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    /// The colour format the pass draws into.
    pub format: wgpu::TextureFormat,
}

pub use crate::post::encodes_srgb;

impl DisplayPass {
    /// A pass drawing `session`'s frame into targets of `format`.
    pub fn new(gpu: &Gpu, session: &Session, format: wgpu::TextureFormat) -> DisplayPass {
        let module = crate::gpu::shader_module(gpu, "display", gpu.cube_format);
        let constants = [("ENCODE_SRGB", if encodes_srgb(format) { 1.0 } else { 0.0 })];
        let pipeline = fullscreen_pipeline(gpu, "display", &module, None, "fs_main", &constants, format);
        let bind = bind(gpu, &pipeline, session);
        DisplayPass { pipeline, bind, format }
    }

    /// Point the pass at `session`'s frame again (after the session or its post chain was
    /// rebuilt: the display texture is a new one).
    pub fn rebind(&mut self, gpu: &Gpu, session: &Session) {
        self.bind = bind(gpu, &self.pipeline, session);
    }

    /// Record the draw into `target` (a view of a `format` texture the frame's size: one pixel
    /// per frame pixel).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        draw_fullscreen(encoder, "display", target, &self.pipeline, &self.bind, None);
    }
}

fn bind(gpu: &Gpu, pipeline: &wgpu::RenderPipeline, session: &Session) -> wgpu::BindGroup {
    let view = session.post.display.create_view(&Default::default());
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("display"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) }],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_plain_8_bit_targets_are_encoded_by_the_shader() {
        assert!(encodes_srgb(wgpu::TextureFormat::Rgba8Unorm));
        assert!(encodes_srgb(wgpu::TextureFormat::Bgra8Unorm));
        assert!(!encodes_srgb(wgpu::TextureFormat::Rgba8UnormSrgb));
        assert!(!encodes_srgb(wgpu::TextureFormat::Bgra8UnormSrgb));
        assert!(!encodes_srgb(wgpu::TextureFormat::Rgba16Float));
        assert!(!encodes_srgb(wgpu::TextureFormat::Rgba32Float));
    }
}
