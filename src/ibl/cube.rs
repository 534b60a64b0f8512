//! The HDR cube map: six layers, a full mip chain, in the format the device chose
//! (`Gpu::cube_format`: RGBA32F where it is filterable, else RGBA16F).

/// A cube texture (six layers +X, −X, +Y, −Y, +Z, −Z, full mip chain) with the views the
/// passes use.
pub struct EnvCube {
    /// The texture: `size` × `size` × 6 layers, `mip_count` mips.
    pub texture: wgpu::Texture,
    /// All mips, as a cube (for sampling).
    pub cube_view: wgpu::TextureView,
    /// One 2D-array view per mip (for compute reads and storage writes).
    pub level_views: Vec<wgpu::TextureView>,
    /// Edge of mip 0 in texels.
    pub size: u32,
    /// Number of mips (down to 1 × 1 unless made `with_mips`).
    pub mip_count: u32,
    /// Texel format (RGBA32Float or RGBA16Float).
    pub format: wgpu::TextureFormat,
}

impl EnvCube {
    /// An uninitialised cube of edge `size` texels with a full mip chain.
    pub fn new(device: &wgpu::Device, size: u32, format: wgpu::TextureFormat) -> EnvCube {
        EnvCube::with_mips(device, size, 32 - size.leading_zeros(), format)
    }

    /// An uninitialised cube of edge `size` with its first `mip_count` mips.
    pub fn with_mips(device: &wgpu::Device, size: u32, mip_count: u32, format: wgpu::TextureFormat) -> EnvCube {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("environment cube"),
            size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 6 },
            mip_level_count: mip_count,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let cube_view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("environment cube view"),
            dimension: Some(wgpu::TextureViewDimension::Cube),
            ..Default::default()
        });
        let level_views = (0..mip_count)
            .map(|level| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("environment cube level"),
                    dimension: Some(wgpu::TextureViewDimension::D2Array),
                    base_mip_level: level,
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        EnvCube { texture, cube_view, level_views, size, mip_count, format }
    }

    /// The mean solid angle of a mip-0 texel, 4π / 6N² (what a prefilter's filtered lookups
    /// compare a sample's solid angle with).
    pub fn mean_texel_solid_angle(&self) -> f32 {
        4.0 * std::f32::consts::PI / (6.0 * (self.size * self.size) as f32)
    }

    /// Edge of mip `level` in texels (at least 1).
    pub fn level_size(&self, level: u32) -> u32 {
        (self.size >> level).max(1)
    }
}
