//! Surface textures on the GPU (docs/pbr.md, "Textures"): each image once, RGBA8 with a full mip
//! chain made on the GPU (shaders/texture_mips.wgsl; colour images through sRGB views, so mips
//! average linear light), a sampler per distinct glTF sampler, and a bind group (group 3) per
//! distinct surface: its textures, samplers and [`SurfaceUniform`]. Draws without one share a
//! default of 1 × 1 neutral textures (white; the flat normal).
//!
//! Slots that read alike are packed into one texture, so the forward pass looks up fewer
//! (docs/pbr.md, "Packed slots"): the normal map's x, y with metal-rough's roughness, metallic;
//! emissive with occlusion in its alpha; occlusion read from an ORM image's red.

use std::collections::HashMap;
use std::sync::Arc;

use crate::gpu::{fullscreen_pipeline, shader_module};
use crate::scene::textures::{AlphaMode, SamplerDesc, Slot, SurfaceTextures, TextureImage, TextureSlot, Wrap};
use crate::scene::Mesh;
use wgpu::util::DeviceExt;

/// shaders/forward.wgsl `PACKED_MR`: metal-rough's G, B are the normal texel's B, A (its z is
/// rebuilt from x, y).
pub const PACKED_MR: u32 = 1 << 5;
/// shaders/forward.wgsl `PACKED_OCCLUSION`: occlusion is the emissive texel's A.
pub const PACKED_OCCLUSION: u32 = 1 << 6;
/// shaders/forward.wgsl `OCCLUSION_IN_MR`: occlusion is the metal-rough texel's R (one ORM image).
pub const OCCLUSION_IN_MR: u32 = 1 << 7;

/// Two slots can share a lookup: the same coordinates, transform, sampler and size.
fn read_alike(a: &TextureSlot, b: &TextureSlot) -> bool {
    a.tex_coord == b.tex_coord
        && a.transform == b.transform
        && a.sampler == b.sampler
        && (a.image.width, a.image.height) == (b.image.width, b.image.height)
}

/// How a surface's slots map to lookups: forward.wgsl's `TEXTURES` constant, the slots it
/// looks up as bits of [`Slot`] plus the `PACKED_*` / `OCCLUSION_IN_MR` bits.
pub fn texture_bits(s: &SurfaceTextures) -> u32 {
    let has = |k: Slot| s.slots[k as usize].as_ref();
    let mut bits: u32 = s.slots.iter().enumerate().filter(|(_, t)| t.is_some()).map(|(k, _)| 1u32 << k).sum();
    let alike = |a: Slot, b: Slot| matches!((has(a), has(b)), (Some(a), Some(b)) if read_alike(a, b));
    let mr = 1 << Slot::MetallicRoughness as u32;
    let occ = 1 << Slot::Occlusion as u32;
    if alike(Slot::Normal, Slot::MetallicRoughness) {
        bits = (bits & !mr) | PACKED_MR;
    }
    if alike(Slot::Emissive, Slot::Occlusion) {
        bits = (bits & !occ) | PACKED_OCCLUSION;
    } else if bits & mr != 0
        && alike(Slot::MetallicRoughness, Slot::Occlusion)
        && Arc::ptr_eq(&has(Slot::MetallicRoughness).unwrap().image, &has(Slot::Occlusion).unwrap().image)
    {
        bits = (bits & !occ) | OCCLUSION_IN_MR;
    }
    bits
}

/// One image of channels taken from two: `pick(a, b)` gives a texel's RGBA from theirs.
fn packed(a: &TextureImage, b: &TextureImage, pick: impl Fn(&[u8], &[u8]) -> [u8; 4]) -> TextureImage {
    let rgba = a.rgba.chunks_exact(4).zip(b.rgba.chunks_exact(4)).flat_map(|(x, y)| pick(x, y)).collect();
    TextureImage {
        name: format!("{} + {}", a.name, b.name),
        width: a.width,
        height: a.height,
        rgba,
        decoded: a.decoded,
    }
}

/// The images a surface's bind group holds, by [`Slot`] (`None`: the neutral default), after
/// packing by [`texture_bits`]: the normal slot's image carries metal-rough in B, A, the
/// emissive slot's carries occlusion in A.
fn slot_images(s: &SurfaceTextures, cache: &mut PackCache) -> [Option<Arc<TextureImage>>; 5] {
    let bits = texture_bits(s);
    let image = |k: Slot| s.slots[k as usize].as_ref().map(|t| t.image.clone());
    let mut out: [Option<Arc<TextureImage>>; 5] = Default::default();
    for k in Slot::ALL.into_iter().filter(|&k| bits & (1 << k as u32) != 0) {
        out[k as usize] = match partner(bits, k) {
            None => image(k),
            Some((with, pick)) => {
                let (x, y) = (image(k).unwrap(), image(with).unwrap());
                let key = (Arc::as_ptr(&x), Arc::as_ptr(&y));
                Some(cache.entry(key).or_insert_with(|| Arc::new(packed(&x, &y, pick))).clone())
            }
        };
    }
    out
}

/// The slot whose texels slot `k`'s lookup also carries under `bits`, and how a packed texel
/// is made from the two: normal x, y + roughness, metallic; emission + occlusion.
fn partner(bits: u32, k: Slot) -> Option<(Slot, fn(&[u8], &[u8]) -> [u8; 4])> {
    match k {
        Slot::Normal if bits & PACKED_MR != 0 => Some((Slot::MetallicRoughness, |n, mr| [n[0], n[1], mr[1], mr[2]])),
        Slot::Emissive if bits & PACKED_OCCLUSION != 0 => Some((Slot::Occlusion, |e, o| [e[0], e[1], e[2], o[0]])),
        _ => None,
    }
}

/// Packed images by the two they were made from (shared by every surface that packs alike).
type PackCache = HashMap<(*const TextureImage, *const TextureImage), Arc<TextureImage>>;

/// shaders/forward.wgsl `Surface`: per slot two rows (the transform's, with the texCoord set in
/// the first's w), then (normal scale, occlusion strength, alpha cutoff, base alpha) and
/// (the slots present as bits, alpha mode 0 opaque / 1 mask / 2 blend, unlit, double-sided).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SurfaceUniform {
    pub slots: [[f32; 4]; 10],
    pub params: [f32; 4],
    pub flags: [u32; 4],
}

impl SurfaceUniform {
    pub fn new(s: Option<&SurfaceTextures>) -> SurfaceUniform {
        let default = SurfaceTextures::default();
        let s = s.unwrap_or(&default);
        let mut u = SurfaceUniform { slots: [[0.0; 4]; 10], params: [0.0; 4], flags: [0; 4] };
        let mut present = 0u32;
        for (k, slot) in s.slots.iter().enumerate() {
            if let Some(t) = slot {
                present |= 1 << k;
                let [r0, r1] = t.transform;
                u.slots[2 * k] = [r0[0], r0[1], r0[2], t.tex_coord as f32];
                u.slots[2 * k + 1] = [r1[0], r1[1], r1[2], 0.0];
            }
        }
        let (mode, cutoff) = match s.alpha {
            AlphaMode::Opaque => (0, 0.0),
            AlphaMode::Mask(c) => (1, c),
            AlphaMode::Blend => (2, 0.0),
        };
        u.params = [s.normal_scale, s.occlusion_strength, cutoff, s.base_alpha];
        u.flags = [present, mode, s.unlit as u32, s.double_sided as u32];
        u
    }
}

/// The group-3 layout: the uniform, five textures, five samplers (vertex and fragment stages:
/// Gouraud and flat shading sample in the vertex shader).
pub fn layout(gpu: &crate::gpu::Gpu) -> wgpu::BindGroupLayout {
    let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    let mut entries = vec![wgpu::BindGroupLayoutEntry {
        binding: 0,
        visibility: vf,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<SurfaceUniform>() as u64),
        },
        count: None,
    }];
    for k in 0..5 {
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: 1 + k,
            visibility: vf,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable: true },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        });
        entries.push(wgpu::BindGroupLayoutEntry {
            binding: 6 + k,
            visibility: vf,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        });
    }
    crate::gpu::cache::bind_group_layout(
        gpu,
        &wgpu::BindGroupLayoutDescriptor { label: Some("surface"), entries: &entries },
    )
}

/// One uploaded image: its texture and its linear and sRGB views.
struct GpuImage {
    linear: wgpu::TextureView,
    srgb: wgpu::TextureView,
}

/// Every surface's bind group; per mesh, which one it uses.
pub struct Surfaces {
    binds: Vec<wgpu::BindGroup>,
    /// Per mesh (in `build_meshes` order): its bind group's index (0: the default).
    pub of_mesh: Vec<usize>,
}

/// A mip chain down to 1 × 1.
fn mip_count(w: u32, h: u32) -> u32 {
    32 - w.max(h).leading_zeros()
}

impl Surfaces {
    pub fn new(gpu: &crate::gpu::Gpu, layout: &wgpu::BindGroupLayout, meshes: &[Mesh]) -> Surfaces {
        let (device, queue) = (&gpu.device, &gpu.queue);
        let mips = MipMaker::new(gpu);
        let mut encoder = device.create_command_encoder(&Default::default());
        let mut images: HashMap<*const TextureImage, GpuImage> = HashMap::new();
        // each distinct surface's images after packing (the bind groups below read them)
        let mut cache = PackCache::new();
        let mut packed_of: Vec<(*const SurfaceTextures, [Option<Arc<TextureImage>>; 5])> = Vec::new();
        for s in meshes.iter().filter_map(|m| m.surface.as_ref()) {
            if !packed_of.iter().any(|(k, _)| *k == Arc::as_ptr(s)) {
                packed_of.push((Arc::as_ptr(s), slot_images(s, &mut cache)));
            }
        }
        // which images are read as colour (their mips are made through the sRGB view)
        let mut srgb: HashMap<*const TextureImage, bool> = HashMap::new();
        for (_, slots) in &packed_of {
            for (slot, t) in Slot::ALL.iter().zip(slots) {
                if let Some(t) = t {
                    *srgb.entry(Arc::as_ptr(t)).or_default() |= slot.srgb();
                }
            }
        }
        let upload = |img: &TextureImage, colour: bool, encoder: &mut wgpu::CommandEncoder| {
            let levels = mip_count(img.width, img.height);
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(&img.name),
                size: wgpu::Extent3d { width: img.width, height: img.height, depth_or_array_layers: 1 },
                mip_level_count: levels,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba8Unorm,
                usage: wgpu::TextureUsages::TEXTURE_BINDING
                    | wgpu::TextureUsages::RENDER_ATTACHMENT
                    | wgpu::TextureUsages::COPY_DST,
                view_formats: &[wgpu::TextureFormat::Rgba8UnormSrgb],
            });
            // mip 0 from the image; the rest made by `mips`
            queue.write_texture(
                texture.as_image_copy(),
                &img.rgba,
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(4 * img.width), rows_per_image: None },
                wgpu::Extent3d { width: img.width, height: img.height, depth_or_array_layers: 1 },
            );
            mips.encode(device, encoder, &texture, levels, colour);
            let view = |format| {
                texture.create_view(&wgpu::TextureViewDescriptor { format: Some(format), ..Default::default() })
            };
            GpuImage { linear: view(wgpu::TextureFormat::Rgba8Unorm), srgb: view(wgpu::TextureFormat::Rgba8UnormSrgb) }
        };
        let white = TextureImage { name: "white".into(), width: 1, height: 1, rgba: vec![255; 4], decoded: (1, 1) };
        let flat = TextureImage {
            name: "flat normal".into(),
            width: 1,
            height: 1,
            rgba: vec![128, 128, 255, 255],
            decoded: (1, 1),
        };
        let white = upload(&white, false, &mut encoder);
        let flat = upload(&flat, false, &mut encoder);
        let mut samplers: HashMap<SamplerDesc, wgpu::Sampler> = HashMap::new();
        let mut sampler = |d: SamplerDesc| {
            samplers
                .entry(d)
                .or_insert_with(|| {
                    let address = |w: Wrap| match w {
                        Wrap::Repeat => wgpu::AddressMode::Repeat,
                        Wrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
                        Wrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
                    };
                    let filter =
                        |linear: bool| if linear { wgpu::FilterMode::Linear } else { wgpu::FilterMode::Nearest };
                    device.create_sampler(&wgpu::SamplerDescriptor {
                        label: Some("surface"),
                        address_mode_u: address(d.wrap[0]),
                        address_mode_v: address(d.wrap[1]),
                        mag_filter: filter(d.mag_linear),
                        min_filter: filter(d.min_linear),
                        mipmap_filter: if d.mip_linear {
                            wgpu::MipmapFilterMode::Linear
                        } else {
                            wgpu::MipmapFilterMode::Nearest
                        },
                        lod_max_clamp: if d.mipmaps { 32.0 } else { 0.0 },
                        anisotropy_clamp: 1,
                        ..Default::default()
                    })
                })
                .clone()
        };
        let mut binds = Vec::new();
        let mut by_surface: Vec<(*const SurfaceTextures, usize)> = Vec::new();
        let mut of_mesh = Vec::with_capacity(meshes.len());
        let mut make = |s: Option<&SurfaceTextures>,
                        images: &mut HashMap<*const TextureImage, GpuImage>,
                        encoder: &mut wgpu::CommandEncoder| {
            let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("surface"),
                contents: bytemuck::bytes_of(&SurfaceUniform::new(s)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let mut views: Vec<wgpu::TextureView> = Vec::new();
            let mut samps: Vec<wgpu::Sampler> = Vec::new();
            let packed = s.and_then(|s| packed_of.iter().find(|(k, _)| std::ptr::eq(*k, s))).map(|(_, p)| p);
            for slot in Slot::ALL {
                let t = s.and_then(|s| s.slots[slot as usize].as_ref());
                let image = packed.and_then(|p| p[slot as usize].as_ref());
                let view = match image {
                    Some(image) => {
                        let key = Arc::as_ptr(image);
                        let colour = srgb.get(&key).copied().unwrap_or(false);
                        let gpu = images.entry(key).or_insert_with(|| upload(image, colour, encoder));
                        if slot.srgb() {
                            gpu.srgb.clone()
                        } else {
                            gpu.linear.clone()
                        }
                    }
                    None if slot == Slot::Normal => flat.linear.clone(),
                    None => white.linear.clone(),
                };
                views.push(view);
                samps.push(sampler(t.map(|t| t.sampler).unwrap_or_default()));
            }
            let mut entries = vec![wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() }];
            for k in 0..5 {
                entries.push(wgpu::BindGroupEntry {
                    binding: 1 + k as u32,
                    resource: wgpu::BindingResource::TextureView(&views[k]),
                });
                entries.push(wgpu::BindGroupEntry {
                    binding: 6 + k as u32,
                    resource: wgpu::BindingResource::Sampler(&samps[k]),
                });
            }
            device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some("surface"), layout, entries: &entries })
        };
        binds.push(make(None, &mut images, &mut encoder));
        for m in meshes {
            let index = match &m.surface {
                None => 0,
                Some(s) => {
                    let key = Arc::as_ptr(s);
                    match by_surface.iter().find(|(k, _)| *k == key) {
                        Some(&(_, i)) => i,
                        None => {
                            binds.push(make(Some(s), &mut images, &mut encoder));
                            by_surface.push((key, binds.len() - 1));
                            binds.len() - 1
                        }
                    }
                }
            };
            of_mesh.push(index);
        }
        drop(make);
        queue.submit([encoder.finish()]);
        Surfaces { binds, of_mesh }
    }

    /// Bind group `i` (an index of [`Surfaces::of_mesh`]).
    pub fn bind(&self, i: usize) -> &wgpu::BindGroup {
        &self.binds[i]
    }

    /// Texture bytes the scene's meshes would upload, before any is (the GPU budget's check).
    /// Packed slots count once, as the image they become.
    pub fn bytes_of(meshes: &[Mesh]) -> u64 {
        let mut seen: Vec<(*const TextureImage, *const TextureImage)> = Vec::new();
        let mut bytes = 0;
        for s in meshes.iter().filter_map(|m| m.surface.as_deref()) {
            let bits = texture_bits(s);
            let ptr = |k: Slot| s.slots[k as usize].as_ref().map_or(std::ptr::null(), |t| Arc::as_ptr(&t.image));
            for (k, t) in Slot::ALL.iter().zip(&s.slots) {
                let Some(t) = t.as_ref().filter(|_| bits & (1 << *k as u32) != 0) else { continue };
                let key = (Arc::as_ptr(&t.image), partner(bits, *k).map_or(std::ptr::null(), |(with, _)| ptr(with)));
                if !seen.contains(&key) {
                    seen.push(key);
                    bytes += t.image.width as u64 * t.image.height as u64 * 4 * 4 / 3;
                }
            }
        }
        bytes
    }
}

/// The mip pass: a pipeline per view format and a bilinear sampler.
struct MipMaker {
    linear: wgpu::RenderPipeline,
    srgb: wgpu::RenderPipeline,
    sampler: wgpu::Sampler,
}

impl MipMaker {
    fn new(gpu: &crate::gpu::Gpu) -> MipMaker {
        let device = &gpu.device;
        let module = shader_module(gpu, "texture_mips", wgpu::TextureFormat::Rgba16Float);
        let pipe = |f| fullscreen_pipeline(gpu, "texture_mips", &module, None, "fs_main", &[], f);
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("texture mips"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        MipMaker {
            linear: pipe(wgpu::TextureFormat::Rgba8Unorm),
            srgb: pipe(wgpu::TextureFormat::Rgba8UnormSrgb),
            sampler,
        }
    }

    fn encode(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
        levels: u32,
        srgb: bool,
    ) {
        let (pipeline, format) = if srgb {
            (&self.srgb, wgpu::TextureFormat::Rgba8UnormSrgb)
        } else {
            (&self.linear, wgpu::TextureFormat::Rgba8Unorm)
        };
        let level = |l: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                format: Some(format),
                base_mip_level: l,
                mip_level_count: Some(1),
                ..Default::default()
            })
        };
        for l in 1..levels {
            let (src, dst) = (level(l - 1), level(l));
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("texture mips"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&src) },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                ],
            });
            crate::gpu::draw_fullscreen(encoder, "texture mips", &dst, pipeline, &bind, None);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::textures::IDENTITY_TRANSFORM;

    fn image(name: &str, texel: [u8; 4]) -> Arc<TextureImage> {
        Arc::new(TextureImage {
            name: name.into(),
            width: 2,
            height: 1,
            rgba: [texel, texel].concat(),
            decoded: (2, 1),
        })
    }

    fn slot(image: &Arc<TextureImage>, tex_coord: u32) -> Option<TextureSlot> {
        Some(TextureSlot {
            image: image.clone(),
            tex_coord,
            transform: IDENTITY_TRANSFORM,
            sampler: Default::default(),
        })
    }

    #[test]
    fn slots_that_read_alike_share_a_lookup() {
        let [base, mr, normal, occ, emissive] =
            [[1, 2, 3, 4], [5, 6, 7, 8], [9, 10, 11, 12], [13, 14, 15, 16], [17, 18, 19, 20]].map(|t| image("i", t));
        let all = |set: u32| SurfaceTextures {
            slots: [slot(&base, 0), slot(&mr, set), slot(&normal, 0), slot(&occ, set), slot(&emissive, 0)],
            ..Default::default()
        };
        // five slots, three lookups: base, normal + metal-rough, emissive + occlusion
        assert_eq!(texture_bits(&all(0)), 0b10101 | PACKED_MR | PACKED_OCCLUSION);
        let images = slot_images(&all(0), &mut PackCache::new());
        assert_eq!(images[2].as_ref().unwrap().rgba[..4], [9, 10, 6, 7], "normal x, y; roughness, metallic");
        assert_eq!(images[4].as_ref().unwrap().rgba[..4], [17, 18, 19, 13], "emission; occlusion");
        assert!(images[1].is_none() && images[3].is_none());
        // other coordinates: nothing shares
        assert_eq!(texture_bits(&all(1)), 0b11111);
        // a different size, sampler or transform: nothing shares
        let mut other = all(0);
        other.slots[1] = slot(&Arc::new(TextureImage { width: 1, rgba: vec![0; 4], ..(*mr).clone() }), 0);
        other.slots[3].as_mut().unwrap().sampler.mip_linear = false;
        other.slots[4].as_mut().unwrap().transform[0][2] = 0.5;
        assert_eq!(texture_bits(&other), 0b11111);
        // ORM: occlusion is metal-rough's own image, read once
        let orm = SurfaceTextures { slots: [None, slot(&mr, 0), None, slot(&mr, 0), None], ..Default::default() };
        assert_eq!(texture_bits(&orm), 0b00010 | OCCLUSION_IN_MR);
        // two copies of the same texels are two images: read apart
        let copy = Arc::new((*mr).clone());
        let two = SurfaceTextures { slots: [None, slot(&mr, 0), None, slot(&copy, 0), None], ..Default::default() };
        assert_eq!(texture_bits(&two), 0b01010);
    }
}
