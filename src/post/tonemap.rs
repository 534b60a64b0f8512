//! The final pass (shaders/post_final.wgsl, docs/post.md §5, 7, 8): bloom combine, exposure,
//! vignette and tone mapping, one evaluation per pixel into the display-linear target D; with
//! stage dumps also the compute entry that writes the full-size stages F, C and X.

use super::{entries, shader_module_unchecked, storage, uniform, Build, Dispatch, DISPLAY_FORMAT};
use crate::error::{Error, Result};
use crate::scene::BloomMode;
use wgpu::util::DeviceExt;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct FinalParams {
    pub(super) size: [u32; 2],
    pub(super) strength: f32,
    pub(super) vignette: f32,
    pub(super) white_point: f32,
    pub(super) _pad: [f32; 3],
}

/// The vignette image as per-pixel factors of a w×h frame: code values / 255 (mean of the colour
/// channels), bilinear at the frame's pixel centres with clamp to edge (docs/post.md §7).
pub fn load_vignette_map(path: &std::path::Path, w: u32, h: u32) -> Result<Vec<f32>> {
    let fail = |e: &dyn std::fmt::Display| Error::file(path, e);
    if let Some(problem) = crate::files::regular_file_problem(path, crate::limits::MAX_FILE_BYTES) {
        return Err(fail(&problem));
    }
    let (file, _) = crate::files::open_regular(path, crate::limits::MAX_FILE_BYTES).map_err(|e| fail(&e))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().map_err(|e| fail(&e))?;
    let (mw, mh) = (reader.info().width, reader.info().height);
    if mw == 0 || mh == 0 || (mw as u64) * (mh as u64) > 1 << 26 {
        return Err(Error::file(path, format!("vignette image is {mw}x{mh}, outside 1..=8192²")));
    }
    let mut buf = vec![0u8; reader.output_buffer_size().ok_or_else(|| fail(&"image too large"))?];
    let info = reader.next_frame(&mut buf).map_err(|e| fail(&e))?;
    let channels = info.color_type.samples();
    let colour = if channels >= 3 { 3 } else { 1 };
    let m: Vec<f32> = buf[..info.buffer_size()]
        .chunks_exact(channels)
        .map(|px| px[..colour].iter().map(|&c| c as f32).sum::<f32>() / (255.0 * colour as f32))
        .collect();
    let at = |x: i64, y: i64| m[(y.clamp(0, mh as i64 - 1) * mw as i64 + x.clamp(0, mw as i64 - 1)) as usize];
    let mut out = Vec::with_capacity((w * h) as usize);
    for j in 0..h {
        for i in 0..w {
            let px = (i as f32 + 0.5) / w as f32 * mw as f32 - 0.5;
            let py = (j as f32 + 0.5) / h as f32 * mh as f32 - 0.5;
            let (x0, y0) = (px.floor(), py.floor());
            let (fx, fy) = (px - x0, py - y0);
            let (x0, y0) = (x0 as i64, y0 as i64);
            let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
            let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
            out.push(top * (1.0 - fy) + bottom * fy);
        }
    }
    Ok(out)
}

/// The display-linear target D (w×h, DISPLAY_FORMAT) the final pass renders into.
pub(super) fn display_target(device: &wgpu::Device, width: u32, height: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some("post display"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DISPLAY_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

/// The vignette image's factors as an R32Float texture (a 1×1 stand-in without an image).
fn vignette_texture(b: &Build, width: u32, height: u32) -> Result<wgpu::TextureView> {
    let vignette_map = match &b.settings.vignette_image {
        Some(path) => load_vignette_map(path, width, height)?,
        None => vec![1.0; 1],
    };
    let map_size = if b.settings.vignette_image.is_some() { (width, height) } else { (1, 1) };
    let texture = b.gpu.device.create_texture_with_data(
        &b.gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("post vignette image"),
            size: wgpu::Extent3d { width: map_size.0, height: map_size.1, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::R32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        bytemuck::cast_slice(&vignette_map),
    );
    Ok(texture.create_view(&Default::default()))
}

pub(super) struct TonemapPass {
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    stages_pass: Option<(wgpu::ComputePipeline, Dispatch)>,
    /// The dumpable full-size stages F, C, X (16-byte stand-ins without stage dumps).
    pub(super) stages: [wgpu::Buffer; 3],
    /// What another target's pipeline of the same pass needs ([`TonemapPass::for_format`]).
    module: wgpu::ShaderModule,
    constants: [(&'static str, f64); 4],
    resources: FinalResources,
}

/// The final pass's inputs, bound again for each target format (a pipeline's own layout).
struct FinalResources {
    params: wgpu::Buffer,
    hdr: wgpu::TextureView,
    bloom_sum: wgpu::TextureView,
    exposure: wgpu::Buffer,
    vignette: wgpu::TextureView,
    sampler: wgpu::Sampler,
}

impl FinalResources {
    fn shared(&self) -> [(u32, wgpu::BindingResource<'_>); 6] {
        [
            (0, self.params.as_entire_binding()),
            (1, wgpu::BindingResource::TextureView(&self.hdr)),
            (2, wgpu::BindingResource::TextureView(&self.bloom_sum)),
            (3, self.exposure.as_entire_binding()),
            (4, wgpu::BindingResource::TextureView(&self.vignette)),
            (5, wgpu::BindingResource::Sampler(&self.sampler)),
        ]
    }

    fn bind(&self, device: &wgpu::Device, pipeline: &wgpu::RenderPipeline) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post final"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries(&self.shared()),
        })
    }
}

/// The final pass drawn straight into a colour target of the caller's format (the desktop
/// app's view): the pixels `DisplayPass` would draw from the display texture, sRGB-encoded in
/// the shader for a plain 8-bit target ([`encodes_srgb`]), without the display texture's write
/// and read or a display pass (`PostChain::final_into`).
pub struct FinalInto {
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
    /// The colour format it draws into.
    pub format: wgpu::TextureFormat,
}

/// Does a target of `format` need the shader to encode sRGB (an 8-bit format that stores what
/// it is given)? An `*-srgb` target encodes on store, a float target keeps D.
pub fn encodes_srgb(format: wgpu::TextureFormat) -> bool {
    !format.is_srgb() && matches!(format.sample_type(None, None), Some(wgpu::TextureSampleType::Float { .. })) && {
        let bytes = format.block_copy_size(None).unwrap_or(16);
        let channels = format.components() as u32;
        bytes / channels.max(1) == 1
    }
}

fn final_pipeline(
    gpu: &crate::gpu::Gpu,
    module: &wgpu::ShaderModule,
    constants: &[(&str, f64)],
    format: wgpu::TextureFormat,
) -> wgpu::RenderPipeline {
    let options = || wgpu::PipelineCompilationOptions { constants, ..Default::default() };
    crate::gpu::cache::render_pipeline(
        gpu,
        &wgpu::RenderPipelineDescriptor {
            label: Some("post_final"),
            layout: None,
            vertex: wgpu::VertexState {
                module,
                entry_point: Some("vs_main"),
                compilation_options: options(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module,
                entry_point: Some("fs_main"),
                compilation_options: options(),
                targets: &[Some(format.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        },
    )
}

impl TonemapPass {
    /// Reads the frame `hdr`, the bloom sum U_k0 `bloom_sum` and the exposure buffer `exposure`.
    pub(super) fn new(
        b: &Build,
        hdr: &wgpu::TextureView,
        bloom_sum: &wgpu::TextureView,
        exposure: &wgpu::Buffer,
        (width, height): (u32, u32),
    ) -> Result<TonemapPass> {
        let device = &b.gpu.device;
        let settings = b.settings;
        // the final pass is specialised by pipeline constants (see post_final.wgsl)
        let module = shader_module_unchecked(b.gpu, "post_final", b.format);
        let constants = [
            ("TONEMAP_OP", settings.tonemap.gpu_code() as f64),
            ("BLOOM", settings.bloom as u32 as f64),
            ("ENERGY_CONSERVING", (settings.bloom_mode == BloomMode::EnergyConserving) as u32 as f64),
            ("VIGNETTE_IMAGE", settings.vignette_image.is_some() as u32 as f64),
        ];
        let pipeline = final_pipeline(b.gpu, &module, &constants, DISPLAY_FORMAT);
        let stage_size = if b.dump { width as u64 * height as u64 * 16 } else { 16 };
        let stages = [0, 1, 2].map(|_| storage(device, "post stage", stage_size, wgpu::BufferUsages::empty()));
        let vignette_view = vignette_texture(b, width, height)?;
        let params = uniform(
            device,
            &FinalParams {
                size: [width, height],
                strength: settings.bloom_strength,
                vignette: settings.vignette,
                white_point: settings.white_point,
                _pad: [0.0; 3],
            },
        );
        let resources = FinalResources {
            params,
            hdr: hdr.clone(),
            bloom_sum: bloom_sum.clone(),
            exposure: exposure.clone(),
            vignette: vignette_view,
            sampler: b.linear_clamp.clone(),
        };
        let bind = resources.bind(device, &pipeline);
        let options = || wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() };
        let stages_pass = b.dump.then(|| {
            let pipeline = crate::gpu::cache::compute_pipeline(
                b.gpu,
                &wgpu::ComputePipelineDescriptor {
                    label: Some("post_stages"),
                    layout: None,
                    module: &module,
                    entry_point: Some("stages"),
                    compilation_options: options(),
                    cache: None,
                },
            );
            let mut list = resources.shared().to_vec();
            list.extend((0..3).map(|k| (6 + k as u32, stages[k].as_entire_binding())));
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("post stages"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &entries(&list),
            });
            (pipeline, Dispatch { bind, size: (width, height) })
        });
        Ok(TonemapPass { pipeline, bind, stages_pass, stages, module, constants, resources })
    }

    /// The same pass drawing into targets of `format` ([`FinalInto`]).
    pub(super) fn for_format(&self, gpu: &crate::gpu::Gpu, format: wgpu::TextureFormat) -> FinalInto {
        let mut constants = self.constants.to_vec();
        constants.push(("ENCODE_SRGB", encodes_srgb(format) as u32 as f64));
        let pipeline = final_pipeline(gpu, &self.module, &constants, format);
        let bind = self.resources.bind(&gpu.device, &pipeline);
        FinalInto { pipeline, bind, format }
    }

    /// The final pass into `display` (with `into`: into the caller's view instead), then
    /// (stage dumps) the stages.
    pub(super) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut crate::gpu::PassTimer,
        display: &wgpu::TextureView,
        into: Option<(&FinalInto, &wgpu::TextureView)>,
    ) {
        let (pipeline, bind, display) = match into {
            Some((f, view)) => (&f.pipeline, &f.bind, view),
            None => (&self.pipeline, &self.bind, display),
        };
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("post_final"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: display,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: timer.render_pass("post_tonemap"),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind, &[]);
            pass.draw(0..3, 0..1);
        }
        if let Some((pipeline, d)) = &self.stages_pass {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("post_stages"),
                timestamp_writes: timer.compute_pass("post_stages"),
            });
            pass.set_pipeline(pipeline);
            d.dispatch(&mut pass);
        }
    }
}
