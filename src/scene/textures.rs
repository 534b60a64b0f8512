//! Surface textures (docs/pbr.md, "Textures"): the decoded images a mesh's `pbr` material reads
//! and how it reads them — which texture-coordinate set, KHR_texture_transform, the sampler —
//! with glTF's alpha mode, sidedness and KHR_materials_unlit. They belong to the geometry (a
//! glTF primitive's material as the file has it), so a `material_overrides` entry replaces the
//! factors and keeps the file's textures.

use std::sync::Arc;

/// An 8-bit RGBA image, rows top to bottom, as decoded (base colour and emissive are sRGB-encoded;
/// the forward pass reads them through an sRGB view).
#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    /// What errors and reports call it: the glTF file and the image's index or URI.
    pub name: String,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// width × height × 4 bytes.
    pub rgba: Vec<u8>,
    /// The edge it was decoded at, before it was halved to fit `MAX_TEXTURE_EDGE` (equal to
    /// the size when it fitted).
    pub decoded: (u32, u32),
}

/// Texture-coordinate wrap mode (glTF sampler `wrapS` / `wrapT`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Wrap {
    /// 10497, the default.
    Repeat,
    /// 33071.
    ClampToEdge,
    /// 33648.
    MirroredRepeat,
}

/// How a texture is filtered (glTF sampler; unset filters are linear with linear mips).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct SamplerDesc {
    /// Wrap across u and v.
    pub wrap: [Wrap; 2],
    /// Magnification filter linear (else nearest).
    pub mag_linear: bool,
    /// Minification filter linear (else nearest).
    pub min_linear: bool,
    /// Between mips linear (else nearest); `mipmaps` false reads mip 0 only.
    pub mip_linear: bool,
    /// The minification filter uses mips at all.
    pub mipmaps: bool,
}

impl Default for SamplerDesc {
    fn default() -> SamplerDesc {
        SamplerDesc { wrap: [Wrap::Repeat; 2], mag_linear: true, min_linear: true, mip_linear: true, mipmaps: true }
    }
}

/// One texture a material reads.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureSlot {
    /// The image (shared by every slot and mesh that reads it).
    pub image: Arc<TextureImage>,
    /// TEXCOORD_n it reads (0 or 1; KHR_texture_transform's `texCoord` already applied).
    pub tex_coord: u32,
    /// KHR_texture_transform as the 2 × 3 affine map uv' = M · (u, v, 1): rows of M.
    pub transform: [[f32; 3]; 2],
    /// Its sampler.
    pub sampler: SamplerDesc,
}

/// The identity texture transform.
pub const IDENTITY_TRANSFORM: [[f32; 3]; 2] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// The five textures of a glTF metallic-roughness material, in this order (shaders/forward.wgsl
/// `SLOT_*`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// RGB: base colour (sRGB), A: alpha.
    BaseColor = 0,
    /// G: roughness, B: metallic (linear).
    MetallicRoughness = 1,
    /// Tangent-space normal (linear).
    Normal = 2,
    /// R: occlusion (linear).
    Occlusion = 3,
    /// RGB: emission (sRGB).
    Emissive = 4,
}

impl Slot {
    /// Every slot, in binding order.
    pub const ALL: [Slot; 5] =
        [Slot::BaseColor, Slot::MetallicRoughness, Slot::Normal, Slot::Occlusion, Slot::Emissive];

    /// The image is colour (sRGB-encoded) rather than data.
    pub fn srgb(self) -> bool {
        matches!(self, Slot::BaseColor | Slot::Emissive)
    }

    /// glTF's name for it (frame.json and warnings).
    pub fn name(self) -> &'static str {
        ["baseColorTexture", "metallicRoughnessTexture", "normalTexture", "occlusionTexture", "emissiveTexture"]
            [self as usize]
    }
}

/// glTF `alphaMode`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored (the default).
    Opaque,
    /// Fragments with alpha below the cutoff are discarded.
    Mask(f32),
    /// Blended over what is behind, in a back-to-front pass after the opaque one.
    Blend,
}

/// What a mesh's surface reads beyond its material's factors.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceTextures {
    /// By [`Slot`].
    pub slots: [Option<TextureSlot>; 5],
    /// `normalTexture.scale`.
    pub normal_scale: f32,
    /// `occlusionTexture.strength`.
    pub occlusion_strength: f32,
    /// `alphaMode` (and `alphaCutoff`).
    pub alpha: AlphaMode,
    /// `baseColorFactor`'s alpha.
    pub base_alpha: f32,
    /// `doubleSided`: no culling, the normal flipped on back faces.
    pub double_sided: bool,
    /// KHR_materials_unlit: the base colour is the radiance.
    pub unlit: bool,
}

impl Default for SurfaceTextures {
    fn default() -> SurfaceTextures {
        SurfaceTextures {
            slots: Default::default(),
            normal_scale: 1.0,
            occlusion_strength: 1.0,
            alpha: AlphaMode::Opaque,
            base_alpha: 1.0,
            double_sided: false,
            unlit: false,
        }
    }
}

impl SurfaceTextures {
    /// Some slot has an image.
    pub fn textured(&self) -> bool {
        self.slots.iter().any(Option::is_some)
    }
}

/// Decode a PNG or JPEG (by its content) into RGBA8, bounded like a probe (MAX_DIMENSION,
/// MAX_PIXELS), then halved by 2 × 2 means until its longer edge fits `max_edge`.
pub fn decode_image(bytes: &[u8], name: &str, max_edge: u32) -> Result<TextureImage, String> {
    use image::ImageFormat;
    let format = image::guess_format(bytes).map_err(|_| "not a PNG or JPEG image".to_string())?;
    if !matches!(format, ImageFormat::Png | ImageFormat::Jpeg) {
        return Err(format!("a {format:?} image, which is not decoded (PNG and JPEG are)"));
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(crate::limits::MAX_DIMENSION);
    limits.max_image_height = Some(crate::limits::MAX_DIMENSION);
    limits.max_alloc = Some(crate::limits::MAX_PIXELS * 8);
    reader.limits(limits);
    let decoded =
        reader.decode().map_err(|e| format!("cannot decode the image: {}", e.to_string().replace('\n', "; ")))?;
    let rgba = decoded.to_rgba8();
    let (mut w, mut h) = rgba.dimensions();
    if w == 0 || h == 0 {
        return Err("an empty image".into());
    }
    let size = (w, h);
    let mut data = rgba.into_raw();
    while w.max(h) > max_edge {
        (data, w, h) = halve(&data, w, h);
    }
    Ok(TextureImage { name: name.to_string(), width: w, height: h, rgba: data, decoded: size })
}

/// One 2 × 2 box reduction (an odd edge keeps its last row or column).
fn halve(data: &[u8], w: u32, h: u32) -> (Vec<u8>, u32, u32) {
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = vec![0u8; (nw * nh * 4) as usize];
    for y in 0..nh {
        for x in 0..nw {
            for c in 0..4 {
                let mut sum = 0u32;
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                    sum += data[((sy * w + sx) * 4 + c) as usize] as u32;
                }
                out[((y * nw + x) * 4 + c) as usize] = ((sum + 2) / 4) as u8;
            }
        }
    }
    (out, nw, nh)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(w: u32, h: u32) -> Vec<u8> {
        let img =
            image::RgbaImage::from_fn(w, h, |x, y| image::Rgba([(x * 255 / w.max(1)) as u8, (y % 256) as u8, 7, 255]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    #[test]
    fn images_decode_and_oversize_ones_are_halved_not_refused() {
        let img = decode_image(&png(8, 4), "a.png", 4096).unwrap();
        assert_eq!((img.width, img.height, img.rgba.len()), (8, 4, 128));
        let big = decode_image(&png(300, 100), "b.png", 128).unwrap();
        assert_eq!((big.width, big.height, big.decoded), (75, 25, (300, 100)));
        assert_eq!(big.rgba[2], 7, "a constant channel stays constant through the means");
    }

    #[test]
    fn what_is_not_a_png_or_jpeg_is_named() {
        assert!(decode_image(b"not an image", "x", 64).unwrap_err().contains("not a PNG or JPEG"));
        let mut bad = png(4, 4);
        bad.truncate(bad.len() / 2);
        assert!(decode_image(&bad, "x", 64).unwrap_err().starts_with("cannot decode the image"));
        // KTX2's magic: recognised, not decoded
        let ktx2 = [0xAB, b'K', b'T', b'X', b' ', b'2', b'0', 0xBB, 0x0D, 0x0A, 0x1A, 0x0A];
        assert!(decode_image(&ktx2, "x", 64).is_err());
    }
}
