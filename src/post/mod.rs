//! The compute post chain on the HDR frame (docs/post.md): firewall + reduce + bright pass,
//! bloom levels (reduce, separable Gaussian), exposure (GPU log-average with adaptation), then
//! one pass per pixel for bloom combine, vignette and tone mapping into a display-linear buffer.
//! Everything is built once per frame size; a frame only encodes dispatches. One module a pass,
//! as shaders/ has one WGSL file a pass: `reduce` (post_reduce.wgsl), `bloom`
//! (post_blur.wgsl), `exposure` (post_exposure.wgsl), `tonemap` (post_final.wgsl).

mod bloom;
mod exposure;
mod reduce;
mod tonemap;

pub use tonemap::{encodes_srgb, load_vignette_map, FinalInto};

use crate::error::Result;
use crate::gpu::{shader_module_unchecked, Gpu, PassTimer, TextureReadback};
use crate::scene::PostSettings;
use bloom::BloomPass;
use exposure::{runs_exposure, ExposurePass};
use reduce::ReducePass;
use serde::Serialize;
use tonemap::TonemapPass;
use wgpu::util::DeviceExt;

/// The display-linear result D: a render target of the final pass, read back for PNG/EXR.
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const DISPLAY_TEXEL: u32 = 16;

/// One dumped stage image: name (as in `stage_<name>.exr`), width, height, RGBA texels.
pub type StageImage = (String, u32, u32, Vec<[f32; 4]>);

/// What frame.json records about the post chain of a frame.
#[derive(Debug, Clone, Serialize)]
pub struct PostReport {
    /// The frame's pixels with a NaN or Inf colour component, which the firewall makes black:
    /// counted on the CPU in the read-back frame (frame.json's `frame.non_finite_pixels` also
    /// counts a non-finite alpha).
    pub non_finite_pixels: u32,
    /// `L_avg = exp(mean ln(1e-4 + Y))` over the half-size reduced frame; `None` without automatic
    /// exposure (the pass is skipped).
    pub log_average_luminance: Option<f32>,
    /// `L_adapted` after temporal adaptation (`adapt_speed`); `None` without automatic exposure.
    pub adapted_luminance: Option<f32>,
    /// The factor k the frame was multiplied by: `2^ev` (manual) or `key / L_adapted · 2^ev` (auto).
    pub exposure_scale: f32,
    /// Passes this chain does not run because they would not change the image, and why.
    pub skipped: Vec<&'static str>,
}

/// A chain texture with one mip per level (mip k-1 = level k), with per-mip views.
struct Chain {
    texture: wgpu::Texture,
    mips: Vec<wgpu::TextureView>,
}

impl Chain {
    fn new(device: &wgpu::Device, format: wgpu::TextureFormat, label: &str, w: u32, h: u32, levels: u32) -> Chain {
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let mips = (0..levels)
            .map(|m| {
                texture.create_view(&wgpu::TextureViewDescriptor {
                    base_mip_level: m,
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        Chain { texture, mips }
    }
}

struct Dispatch {
    bind: wgpu::BindGroup,
    size: (u32, u32),
}

impl Dispatch {
    /// Bind and dispatch one 8×8 workgroup per 8×8 texels of `size`.
    fn dispatch(&self, pass: &mut wgpu::ComputePass) {
        pass.set_bind_group(0, &self.bind, &[]);
        pass.dispatch_workgroups(self.size.0.div_ceil(8), self.size.1.div_ceil(8), 1);
    }

    fn dispatch_all(pass: &mut wgpu::ComputePass, list: &[Dispatch]) {
        for d in list {
            d.dispatch(pass);
        }
    }
}

/// What every pass is built from: the settings, the chain textures' format and level sizes, and
/// the bilinear sampler they are read with.
struct Build<'a> {
    gpu: &'a Gpu,
    settings: &'a PostSettings,
    dump: bool,
    // filterable (the chain is read by bilinear samples) and storage-writable
    format: wgpu::TextureFormat,
    linear_clamp: wgpu::Sampler,
    /// Level 1's size (half the frame's).
    w1: u32,
    h1: u32,
    /// The chains' levels: 1 … start + used − 1, capped at the levels R_1 can be halved into.
    levels: u32,
    /// The bloom's finest level k0 and its level count L, both capped to fit in `levels`.
    start: u32,
    used: u32,
}

impl<'a> Build<'a> {
    fn new(gpu: &'a Gpu, settings: &'a PostSettings, width: u32, height: u32, dump: bool) -> Build<'a> {
        let linear_clamp = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("post linear clamp"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let (w1, h1) = ((width / 2).max(1), (height / 2).max(1));
        let max_levels = 32 - w1.max(h1).leading_zeros();
        let start = settings.bloom_start_level.clamp(1, max_levels);
        let used = settings.bloom_levels.min(max_levels - start + 1);
        let levels = start + used - 1;
        Build { gpu, settings, dump, format: gpu.cube_format, linear_clamp, w1, h1, levels, start, used }
    }

    /// The size of level m + 1 (mip m).
    fn level_size(&self, m: u32) -> (u32, u32) {
        ((self.w1 >> m).max(1), (self.h1 >> m).max(1))
    }

    /// A chain of L levels from level 1's size.
    fn chain(&self, label: &str) -> Chain {
        Chain::new(&self.gpu.device, self.format, label, self.w1, self.h1, self.levels)
    }
}

/// The compute post chain for one frame size: every pass, texture and buffer, built once by
/// [`PostChain::new`]; a frame only encodes dispatches.
pub struct PostChain {
    /// The settings in effect: the scene's `[post]`, with `bloom_start_level` and `bloom_levels`
    /// capped at what the frame size allows (and `bloom_weights` truncated to match).
    pub settings: PostSettings,
    width: u32,
    height: u32,
    dump: bool,
    reduce: ReducePass,
    bloom: BloomPass,
    exposure: ExposurePass,
    tonemap: TonemapPass,
    /// Display-linear result D (w×h, DISPLAY_FORMAT).
    pub display: wgpu::Texture,
    display_view: wgpu::TextureView,
    readback_display: TextureReadback,
    /// The exposure buffer (16 bytes).
    readback_small: wgpu::Buffer,
}

fn pipeline(gpu: &crate::gpu::Gpu, format: wgpu::TextureFormat, name: &str, entry: &str) -> wgpu::ComputePipeline {
    pipeline_with(gpu, format, name, entry, &[])
}

/// [`pipeline`] with its WGSL `override` constants set.
fn pipeline_with(
    gpu: &crate::gpu::Gpu,
    format: wgpu::TextureFormat,
    name: &str,
    entry: &str,
    constants: &[(&str, f64)],
) -> wgpu::ComputePipeline {
    let module = shader_module_unchecked(gpu, name, format);
    crate::gpu::cache::compute_pipeline(
        gpu,
        &wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: None,
            module: &module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            cache: None,
        },
    )
}

fn uniform<T: bytemuck::Pod>(device: &wgpu::Device, v: &T) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("post params"),
        contents: bytemuck::bytes_of(v),
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
    })
}

fn storage(device: &wgpu::Device, label: &str, size: u64, extra: wgpu::BufferUsages) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST | extra,
        mapped_at_creation: false,
    })
}

fn entries<'a>(list: &'a [(u32, wgpu::BindingResource<'a>)]) -> Vec<wgpu::BindGroupEntry<'a>> {
    list.iter().map(|(b, r)| wgpu::BindGroupEntry { binding: *b, resource: r.clone() }).collect()
}

impl PostChain {
    /// Whether the chain keeps its stages (`--dump-stages`).
    pub fn dumps(&self) -> bool {
        self.dump
    }

    /// `hdr` is the frame's HDR target (w×h, read with textureLoad). `dump` keeps the full-size
    /// stages for `--dump-stages`.
    pub fn new(
        gpu: &Gpu,
        settings: &PostSettings,
        hdr: &wgpu::TextureView,
        width: u32,
        height: u32,
        dump: bool,
    ) -> Result<PostChain> {
        let b = Build::new(gpu, settings, width, height, dump);
        // firewall, R_1 and the bright pass B_1, then the levels R_k and B_k
        let reduce = ReducePass::new(&b, hdr);
        // the bloom levels k0 … k0 + L − 1, blurred and summed coarse to fine into U_k0
        let bloom = BloomPass::new(&b, &reduce.bright);
        // the log-average luminance of R_1 (or the constant 2^ev)
        let exposure = ExposurePass::new(&b, &reduce.reduce.mips[0]);
        // bloom combine, exposure, vignette and tone map into D
        let tonemap =
            TonemapPass::new(&b, hdr, &bloom.sum.mips[b.start as usize - 1], &exposure.buffer, (width, height))?;
        let display = tonemap::display_target(&gpu.device, width, height);
        let readback_display =
            TextureReadback::new(&gpu.device, "post display readback", width, height, 1, DISPLAY_TEXEL);
        // the settings in effect: k0 and L capped at the levels R_1 can be halved into
        let mut settings = settings.clone();
        settings.bloom_start_level = b.start;
        settings.bloom_levels = b.used;
        settings.bloom_weights.truncate(b.used as usize);
        Ok(PostChain {
            settings,
            width,
            height,
            dump,
            reduce,
            bloom,
            exposure,
            tonemap,
            display_view: display.create_view(&Default::default()),
            display,
            readback_display,
            readback_small: gpu.staging_buffer("post readback", 16),
        })
    }

    /// Record the chain for one frame of a sequence at `fps`.
    pub fn encode(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer, fps: f32) {
        self.encode_into(queue, encoder, timer, fps, None)
    }

    /// The final pass drawing into the caller's targets of `format` ([`FinalInto`]); made
    /// again whenever the chain is.
    pub fn final_into(&self, gpu: &Gpu, format: wgpu::TextureFormat) -> FinalInto {
        self.tonemap.for_format(gpu, format)
    }

    /// [`PostChain::encode`], the final pass drawing into `into`'s view instead of
    /// [`PostChain::display`] (which this frame then does not write).
    pub fn encode_into(
        &self,
        queue: &wgpu::Queue,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut PassTimer,
        fps: f32,
        into: Option<(&FinalInto, &wgpu::TextureView)>,
    ) {
        self.exposure.write_params(queue, &self.settings, fps);
        if self.runs_reduce() {
            self.reduce.encode(encoder, timer, self.dump, self.settings.bloom);
        }
        if self.settings.bloom {
            self.bloom.encode(encoder, timer);
        }
        // without the pass, the final pass reads the constant 2^ev written in `new`
        if self.runs_exposure() {
            self.exposure.encode(encoder, timer);
        }
        self.tonemap.encode(encoder, timer, &self.display_view, into);
    }

    /// The reduce pass (R_1, B_1, the bloom's B_2 and their levels) feeds bloom and automatic exposure;
    /// with neither (and no stage dump) the final pass reads the frame directly.
    fn runs_reduce(&self) -> bool {
        self.dump || self.settings.bloom || self.runs_exposure()
    }

    fn runs_exposure(&self) -> bool {
        runs_exposure(&self.settings, self.dump)
    }

    /// The passes skipped as identities, for frame.json.
    pub fn skipped(&self) -> Vec<&'static str> {
        let mut v = Vec::new();
        if !self.runs_reduce() {
            v.push("post_reduce_bright: bloom is off and exposure is manual");
        } else if !self.settings.bloom && !self.dump {
            v.push("bright pass: bloom is off (only R_1 for automatic exposure)");
        }
        if !self.settings.bloom {
            v.push("post_bloom_blur: bloom is off");
        }
        if !self.runs_exposure() {
            v.push("post_exposure: manual exposure is the constant 2^ev");
        }
        v
    }

    /// The exposure of the last frame (a small readback) and the non-finite pixels of its HDR
    /// frame `hdr`, as read back.
    pub fn report(&self, gpu: &Gpu, hdr: &[[f32; 4]]) -> Result<PostReport> {
        let e = gpu.read_buffer(&self.readback_small)?;
        let f = |b: &[u8], i: usize| f32::from_le_bytes(b[4 * i..4 * i + 4].try_into().unwrap());
        let non_finite = hdr.iter().filter(|p| !p[..3].iter().all(|c| c.is_finite())).count();
        Ok(PostReport {
            non_finite_pixels: non_finite as u32,
            log_average_luminance: self.runs_exposure().then(|| f(&e, 0)),
            adapted_luminance: self.runs_exposure().then(|| f(&e, 1)),
            exposure_scale: f(&e, 2),
            skipped: self.skipped(),
        })
    }

    /// Record the copies that `read_display` and `report` read, in the frame's own encoder (one
    /// submit and one wait per frame; the staging buffers are made once).
    pub fn encode_readback(&self, encoder: &mut wgpu::CommandEncoder) {
        self.readback_display.encode(encoder, &self.display, 0);
        encoder.copy_buffer_to_buffer(&self.exposure.buffer, 0, &self.readback_small, 0, 16);
    }

    /// The display-linear result D, row 0 on top (after `encode_readback` was submitted).
    pub fn read_display(&self, gpu: &Gpu) -> Result<Vec<[f32; 4]>> {
        self.readback_display.read_rgba(gpu)
    }

    /// Every stage image for `--dump-stages`: (name, width, height, rgba).
    pub fn read_stages(&self, gpu: &Gpu) -> Result<Vec<StageImage>> {
        let mut out = Vec::new();
        let full = self.width as u64 * self.height as u64 * 16;
        if self.dump {
            for (name, buf) in ["firewall", "bloom", "exposed"].iter().zip(&self.tonemap.stages) {
                out.push((
                    name.to_string(),
                    self.width,
                    self.height,
                    bytemuck::cast_slice(&gpu.read_buffer_copy("post readback", buf, full)?).to_vec(),
                ));
            }
        }
        out.push(("tonemap".into(), self.width, self.height, self.read_display(gpu)?));
        let (start, used) = (self.settings.bloom_start_level, self.settings.bloom_levels);
        for m in 0..start + used - 1 {
            out.push(read_mip(gpu, &self.reduce.reduce.texture, m, &format!("reduce_{}", m + 1))?);
            if m + 1 >= start {
                out.push(read_mip(gpu, &self.bloom.bloom.texture, m, &format!("bloom_{}", m + 1))?);
            }
        }
        out.push(read_mip(gpu, &self.reduce.bright.texture, 0, "bright")?);
        Ok(out)
    }
}

fn read_mip(gpu: &Gpu, texture: &wgpu::Texture, mip: u32, name: &str) -> Result<StageImage> {
    let (w, h) = ((texture.width() >> mip).max(1), (texture.height() >> mip).max(1));
    Ok((name.to_string(), w, h, crate::gpu::read_texture(gpu, texture, mip)?))
}

#[cfg(test)]
mod layout_tests {
    use super::*;
    use crate::gpu::layout_check::assert_wgsl_layout;
    use std::mem::size_of;

    #[test]
    fn params_match_the_wgsl_layouts() {
        use bloom::BlurParams;
        use exposure::ExposureParams;
        use reduce::LevelParams;
        use tonemap::FinalParams;
        let f = crate::field_offsets!(LevelParams { threshold, knee, _pad });
        assert_wgsl_layout("post_reduce", "Level", size_of::<LevelParams>(), f);
        let f = crate::field_offsets!(BlurParams { direction, weight, _pad, taps });
        assert_wgsl_layout("post_blur", "Blur", size_of::<BlurParams>(), f);
        let f = crate::field_offsets!(ExposureParams { invocations, auto_exposure, ev_scale, key, adapt_alpha, _pad });
        assert_wgsl_layout("post_exposure", "Params", size_of::<ExposureParams>(), f);
        let f = crate::field_offsets!(FinalParams { size, strength, vignette, white_point, _pad });
        assert_wgsl_layout("post_final", "Params", size_of::<FinalParams>(), f);
    }
}
