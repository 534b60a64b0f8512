//! Readback, written once. Textures: a staging buffer with rows padded to wgpu's copy
//! alignment, the copy recorded into the caller's encoder (so a frame needs one submit and one
//! wait), and the rows unpadded on read. Buffers: a staging buffer the caller's encoder copies
//! into ([`Gpu::staging_buffer`]), or a one-off copy ([`Gpu::read_buffer_copy`]). Every texture
//! and buffer the renderer reads back goes through here.

use super::{padded_row_bytes, Gpu};
use crate::error::Result;

/// A staging buffer for one `width` × `height` × `layers` region of `texel_bytes` texels.
pub struct TextureReadback {
    buffer: wgpu::Buffer,
    width: u32,
    height: u32,
    layers: u32,
    texel_bytes: u32,
    row: u32,
}

impl TextureReadback {
    /// A staging buffer for `layers` layers of `width` × `height` texels of `texel_bytes` bytes,
    /// rows padded to wgpu's copy alignment.
    pub fn new(device: &wgpu::Device, label: &str, width: u32, height: u32, layers: u32, texel_bytes: u32) -> Self {
        let row = padded_row_bytes(width, texel_bytes);
        let buffer = staging(device, label, row as u64 * height as u64 * layers as u64);
        TextureReadback { buffer, width, height, layers, texel_bytes, row }
    }

    /// For mip `mip` of `texture` (all its layers).
    pub fn for_mip(device: &wgpu::Device, label: &str, texture: &wgpu::Texture, mip: u32) -> Self {
        let texel = texture.format().block_copy_size(None).unwrap_or(16);
        let (w, h) = ((texture.width() >> mip).max(1), (texture.height() >> mip).max(1));
        TextureReadback::new(device, label, w, h, texture.depth_or_array_layers(), texel)
    }

    /// Record the copy of mip `mip` of `texture` into the staging buffer.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, texture: &wgpu::Texture, mip: u32) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: mip,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(self.row),
                    rows_per_image: Some(self.height),
                },
            },
            wgpu::Extent3d { width: self.width, height: self.height, depth_or_array_layers: self.layers },
        );
    }

    /// The region's bytes, rows top to bottom, layer after layer, without the row padding
    /// (after the copy was submitted; blocks until the GPU is done).
    pub fn read(&self, gpu: &Gpu) -> Result<Vec<u8>> {
        let bytes = gpu.read_buffer(&self.buffer)?;
        let line = (self.width * self.texel_bytes) as usize;
        let mut out = Vec::with_capacity(line * (self.height * self.layers) as usize);
        for r in bytes.chunks_exact(self.row as usize) {
            out.extend_from_slice(&r[..line]);
        }
        Ok(out)
    }

    /// [`read`](Self::read) as RGBA f32 texels (RGBA32F, or RGBA16F widened).
    pub fn read_rgba(&self, gpu: &Gpu) -> Result<Vec<[f32; 4]>> {
        Ok(rgba_f32(&self.read(gpu)?, self.texel_bytes))
    }
}

/// A mappable buffer of `size` bytes that copies land in.
fn staging(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// Buffer readback.
impl Gpu {
    /// A staging buffer of `size` bytes: the caller's encoder copies buffers into it
    /// (`copy_buffer_to_buffer`), and [`Gpu::read_buffer`] reads it after the submit.
    pub fn staging_buffer(&self, label: &str, size: u64) -> wgpu::Buffer {
        staging(&self.device, label, size)
    }

    /// Read the first `size` bytes of `buffer` now (its own submit and wait): stage dumps and
    /// tests. `buffer` needs `COPY_SRC`.
    pub fn read_buffer_copy(&self, label: &str, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
        let staging = self.staging_buffer(label, size);
        let mut encoder = self.device.create_command_encoder(&Default::default());
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([encoder.finish()]);
        self.read_buffer(&staging)
    }
}

/// Unpadded RGBA32F (16-byte) or RGBA16F (8-byte) texels as f32.
pub fn rgba_f32(bytes: &[u8], texel_bytes: u32) -> Vec<[f32; 4]> {
    // pod_collect copies, so the bytes need no alignment
    if texel_bytes == 8 {
        bytemuck::pod_collect_to_vec::<u8, [half::f16; 4]>(bytes).iter().map(|t| t.map(f32::from)).collect()
    } else {
        bytemuck::pod_collect_to_vec::<u8, [f32; 4]>(bytes)
    }
}

/// Read mip `mip` of `texture` now (its own submit and wait): stage dumps and tests.
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture, mip: u32) -> Result<Vec<[f32; 4]>> {
    let rb = TextureReadback::for_mip(&gpu.device, "texture readback", texture, mip);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    rb.encode(&mut encoder, texture, mip);
    gpu.queue.submit([encoder.finish()]);
    rb.read_rgba(gpu)
}
