//! The compute post chain on the HDR frame (docs/post.md): firewall + reduce + bright pass,
//! bloom levels (reduce, separable Gaussian), exposure (GPU log-average with adaptation), then
//! one pass per pixel for bloom combine, vignette and tone mapping into a display-linear buffer.
//! Everything is built once per frame size; a frame only encodes dispatches.

use crate::gpu::{shader_module_unchecked as shader_module, Gpu, PassTimer, TextureReadback};
use crate::scene::{BloomMode, ExposureMode, PostSettings};
use anyhow::Result;
use serde::Serialize;
use wgpu::util::DeviceExt;

const EXPOSURE_INVOCATIONS: u32 = 256;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LevelParams {
    threshold: f32,
    knee: f32,
    _pad: [f32; 2],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct BlurParams {
    direction: [f32; 2],
    weight: f32,
    _pad: u32,
    taps: [[f32; 4]; 25],
}

/// Normalised Gaussian weights w_|t|, t = 0..=r, r = ceil(3σ) (docs/post.md §4), as the bilinear
/// samples post_blur.wgsl reads: taps[0].y = w_0, taps[k] = (offset, weight) for the pair of
/// taps 2k−1 and 2k (w_{r+1} = 0 when r is odd); returns ceil(r/2) pairs.
fn gaussian_taps(sigma: f32) -> (u32, [[f32; 4]; 25]) {
    let r = (3.0 * sigma).ceil() as usize;
    let w: Vec<f64> = (0..=r + 1)
        .map(|t| if t > r { 0.0 } else { (-((t * t) as f64) / (2.0 * (sigma as f64).powi(2))).exp() })
        .collect();
    let total = w[0] + 2.0 * w[1..=r].iter().sum::<f64>();
    let mut taps = [[0f32; 4]; 25];
    taps[0][1] = (w[0] / total) as f32;
    let pairs = r.div_ceil(2);
    for k in 1..=pairs {
        let (a, b) = (w[2 * k - 1], w[2 * k]);
        taps[k] = [((2 * k - 1) as f64 + b / (a + b)) as f32, ((a + b) / total) as f32, 0.0, 0.0];
    }
    (pairs as u32, taps)
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct ExposureParams {
    invocations: u32,
    auto_exposure: u32,
    ev_scale: f32,
    key: f32,
    adapt_alpha: f32,
    _pad: [f32; 3],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FinalParams {
    size: [u32; 2],
    strength: f32,
    vignette: f32,
    white_point: f32,
    _pad: [f32; 3],
}

/// The display-linear result D: a render target of the final pass, read back for PNG/EXR.
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const DISPLAY_TEXEL: u32 = 16;

/// One dumped stage image: name (as in `stage_<name>.exr`), width, height, RGBA texels.
pub type StageImage = (String, u32, u32, Vec<[f32; 4]>);

/// What frame.json records about the post chain of a frame.
#[derive(Debug, Clone, Serialize)]
pub struct PostReport {
    /// Counted by the reduce pass; `None` when the chain skipped it (frame.json's
    /// `frame.non_finite_pixels` always counts them on the CPU).
    pub non_finite_pixels: Option<u32>,
    pub log_average_luminance: Option<f32>,
    pub adapted_luminance: Option<f32>,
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

pub struct PostChain {
    pub settings: PostSettings,
    width: u32,
    height: u32,
    first: wgpu::ComputePipeline,
    down: wgpu::ComputePipeline,
    blur_h: wgpu::ComputePipeline,
    blur_v: wgpu::ComputePipeline,
    exposure_partial: wgpu::ComputePipeline,
    exposure_finish: wgpu::ComputePipeline,
    final_pass: wgpu::RenderPipeline,
    stages_pass: Option<wgpu::ComputePipeline>,
    first_bind: Dispatch,
    reduce_binds: Vec<Dispatch>,
    bright_binds: Vec<Dispatch>,
    blur_binds: Vec<Dispatch>,
    sum_binds: Vec<Dispatch>,
    _black: Chain,
    // kept for the lifetime of its views (bloom levels summed coarse to fine)
    _sum: Chain,
    exposure_bind: wgpu::BindGroup,
    final_bind: wgpu::BindGroup,
    stages_bind: Option<Dispatch>,
    reduce: Chain,
    bright: Chain,
    bloom: Chain,
    counters: wgpu::Buffer,
    exposure: wgpu::Buffer,
    exposure_params: wgpu::Buffer,
    /// Display-linear result D (w×h, DISPLAY_FORMAT), and the dumpable full-size stages F, C, X.
    pub display: wgpu::Texture,
    display_view: wgpu::TextureView,
    stages: [wgpu::Buffer; 3],
    dump: bool,
    readback_display: TextureReadback,
    /// counters (16 bytes) then exposure (16 bytes)
    readback_small: wgpu::Buffer,
}

/// The vignette image as per-pixel factors of a w×h frame: code values / 255 (mean of the colour
/// channels), bilinear at the frame's pixel centres with clamp to edge (docs/post.md §7).
pub fn load_vignette_map(path: &std::path::Path, w: u32, h: u32) -> Result<Vec<f32>> {
    let fail =
        |e: &dyn std::fmt::Display| anyhow::anyhow!("{}: {}", path.display(), crate::gpu::one_line(&e.to_string()));
    let file = std::fs::File::open(path).map_err(|e| fail(&e))?;
    let mut decoder = png::Decoder::new(std::io::BufReader::new(file));
    decoder.set_transformations(png::Transformations::normalize_to_color8());
    let mut reader = decoder.read_info().map_err(|e| fail(&e))?;
    let (mw, mh) = (reader.info().width, reader.info().height);
    if mw == 0 || mh == 0 || (mw as u64) * (mh as u64) > 1 << 26 {
        anyhow::bail!("{}: vignette image is {mw}x{mh}, outside 1..=8192²", path.display());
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

fn pipeline(device: &wgpu::Device, format: wgpu::TextureFormat, name: &str, entry: &str) -> wgpu::ComputePipeline {
    let module = shader_module(device, name, format);
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: None,
        module: &module,
        entry_point: Some(entry),
        compilation_options: Default::default(),
        cache: None,
    })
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
        let device = &gpu.device;
        // filterable (the chain is read by bilinear samples) and storage-writable
        let format = gpu.cube_format;
        let linear_clamp = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("post linear clamp"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        let levels = settings.bloom_levels;
        let (w1, h1) = ((width / 2).max(1), (height / 2).max(1));
        let max_levels = 32 - w1.max(h1).leading_zeros();
        let levels = levels.min(max_levels);
        let first = pipeline(device, format, "post_reduce", "first");
        let down = pipeline(device, format, "post_reduce", "down");
        // the blur's tap count is a pipeline constant (see post_blur.wgsl)
        // the tap count is a pipeline constant (see post_blur.wgsl)
        let blur_module = shader_module(device, "post_blur", format);
        let (pairs, taps) = gaussian_taps(settings.bloom_radius);
        let blur_pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &blur_module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("PAIRS", pairs as f64), ("DUMP_LEVELS", dump as u32 as f64)],
                    ..Default::default()
                },
                cache: None,
            })
        };
        let blur_h = blur_pipeline("horizontal");
        let blur_v = blur_pipeline("vertical_sum");
        // both exposure entry points share one explicit layout (each alone uses a subset)
        let exposure_layout = {
            let buffer = |binding, ty| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None },
                count: None,
            };
            let rw = wgpu::BufferBindingType::Storage { read_only: false };
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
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
            })
        };
        let exposure_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("post exposure"),
            bind_group_layouts: &[Some(&exposure_layout)],
            immediate_size: 0,
        });
        let exposure_module = shader_module(device, "post_exposure", format);
        let exposure_pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&exposure_pipeline_layout),
                module: &exposure_module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let exposure_partial = exposure_pipeline("partial");
        let exposure_finish = exposure_pipeline("finish");
        // the final pass is specialised by pipeline constants (see post_final.wgsl)
        let final_module = shader_module(device, "post_final", format);
        let final_constants = [
            ("TONEMAP_OP", settings.tonemap.gpu_code() as f64),
            ("BLOOM", settings.bloom as u32 as f64),
            ("ENERGY_CONSERVING", (settings.bloom_mode == BloomMode::EnergyConserving) as u32 as f64),
            ("VIGNETTE_IMAGE", settings.vignette_image.is_some() as u32 as f64),
        ];
        let final_options = || wgpu::PipelineCompilationOptions { constants: &final_constants, ..Default::default() };
        let final_pass = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("post_final"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &final_module,
                entry_point: Some("vs_main"),
                compilation_options: final_options(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &final_module,
                entry_point: Some("fs_main"),
                compilation_options: final_options(),
                targets: &[Some(DISPLAY_FORMAT.into())],
            }),
            primitive: Default::default(),
            depth_stencil: None,
            multisample: Default::default(),
            multiview_mask: None,
            cache: None,
        });
        let stages_pass = dump.then(|| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("post_stages"),
                layout: None,
                module: &final_module,
                entry_point: Some("stages"),
                compilation_options: final_options(),
                cache: None,
            })
        });

        let reduce = Chain::new(device, format, "post reduce", w1, h1, levels);
        let bright = Chain::new(device, format, "post bright", w1, h1, levels);
        let tmp = Chain::new(device, format, "post blur tmp", w1, h1, levels);
        let bloom = Chain::new(device, format, "post bloom levels", w1, h1, levels);
        let size_of = |m: u32| ((w1 >> m).max(1), (h1 >> m).max(1));
        let counters = storage(device, "post counters", 16, wgpu::BufferUsages::empty());

        let first_params = uniform(
            device,
            &LevelParams { threshold: settings.bloom_threshold, knee: settings.bloom_knee, _pad: [0.0; 2] },
        );
        let layout = first.get_bind_group_layout(0);
        let first_bind = Dispatch {
            bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("post first"),
                layout: &layout,
                entries: &entries(&[
                    (0, first_params.as_entire_binding()),
                    (1, wgpu::BindingResource::TextureView(hdr)),
                    (2, wgpu::BindingResource::TextureView(&reduce.mips[0])),
                    (3, wgpu::BindingResource::TextureView(&bright.mips[0])),
                    (4, counters.as_entire_binding()),
                ]),
            }),
            size: (w1, h1),
        };
        // `down` for a chain: level m from level m-1 of the same texture
        let down_layout = down.get_bind_group_layout(0);
        let chain_binds = |chain: &Chain| -> Vec<Dispatch> {
            (1..levels)
                .map(|m| {
                    // read mip m-1 through its own view: a view of all mips would overlap the
                    // mip being written in the same dispatch
                    Dispatch {
                        bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                            label: Some("post down"),
                            layout: &down_layout,
                            entries: &entries(&[
                                (1, wgpu::BindingResource::TextureView(&chain.mips[m as usize - 1])),
                                (2, wgpu::BindingResource::TextureView(&chain.mips[m as usize])),
                                (5, wgpu::BindingResource::Sampler(&linear_clamp)),
                            ]),
                        }),
                        size: size_of(m),
                    }
                })
                .collect()
        };
        let reduce_binds = chain_binds(&reduce);
        let bright_binds = chain_binds(&bright);
        // bloom levels: horizontal blurs, then vertical blurs summed coarse to fine into `sum`
        // (mip k-1 = U_k); the coarsest level adds a black texel
        let total: f32 = settings.bloom_weights.iter().take(levels as usize).sum();
        let sum = Chain::new(device, format, "post bloom sum", w1, h1, levels);
        let black = Chain::new(device, format, "post black texel", 1, 1, 1);
        let blur_params =
            |direction: [f32; 2], weight: f32| uniform(device, &BlurParams { direction, weight, _pad: 0, taps });
        let h_layout = blur_h.get_bind_group_layout(0);
        let blur_binds: Vec<Dispatch> = (0..levels as usize)
            .map(|m| Dispatch {
                bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("post blur horizontal"),
                    layout: &h_layout,
                    entries: &entries(&[
                        (0, blur_params([1.0, 0.0], 0.0).as_entire_binding()),
                        (1, wgpu::BindingResource::TextureView(&bright.mips[m])),
                        (2, wgpu::BindingResource::TextureView(&tmp.mips[m])),
                        (3, wgpu::BindingResource::Sampler(&linear_clamp)),
                    ]),
                }),
                size: size_of(m as u32),
            })
            .collect();
        let v_layout = blur_v.get_bind_group_layout(0);
        let sum_binds: Vec<Dispatch> = (0..levels as usize)
            .rev()
            .map(|m| {
                let coarser = if m + 1 < levels as usize { &sum.mips[m + 1] } else { &black.mips[0] };
                Dispatch {
                    bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("post blur vertical + sum"),
                        layout: &v_layout,
                        entries: &entries(&[
                            (0, blur_params([0.0, 1.0], settings.bloom_weights[m] / total).as_entire_binding()),
                            (1, wgpu::BindingResource::TextureView(&tmp.mips[m])),
                            (2, wgpu::BindingResource::TextureView(&bloom.mips[m])),
                            (3, wgpu::BindingResource::Sampler(&linear_clamp)),
                            (4, wgpu::BindingResource::TextureView(coarser)),
                            (5, wgpu::BindingResource::TextureView(&sum.mips[m])),
                        ]),
                    }),
                    size: size_of(m as u32),
                }
            })
            .collect();
        // also bound as a uniform: the final pass reads it per pixel, and storage reads are slow there
        let exposure = storage(device, "post exposure", 16, wgpu::BufferUsages::UNIFORM);
        if !runs_exposure(settings, dump) {
            // manual exposure is the constant 2^ev: written once, no pass
            let e = [0.0f32, 0.0, 2f32.powf(settings.ev), 0.0];
            gpu.queue.write_buffer(&exposure, 0, bytemuck::cast_slice(&e));
        }
        let partials =
            storage(device, "post exposure partials", EXPOSURE_INVOCATIONS as u64 * 4, wgpu::BufferUsages::empty());
        let exposure_params = uniform(device, &ExposureParams::zeroed_params());
        let exposure_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post exposure"),
            layout: &exposure_layout,
            entries: &entries(&[
                (0, exposure_params.as_entire_binding()),
                (1, wgpu::BindingResource::TextureView(&reduce.mips[0])),
                (2, partials.as_entire_binding()),
                (3, exposure.as_entire_binding()),
            ]),
        });

        let pixels = width as u64 * height as u64 * 16;
        let display = device.create_texture(&wgpu::TextureDescriptor {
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
        });
        let display_view = display.create_view(&Default::default());
        let stage_size = if dump { pixels } else { 16 };
        let stages = [0, 1, 2].map(|_| storage(device, "post stage", stage_size, wgpu::BufferUsages::empty()));
        let vignette_map = match &settings.vignette_image {
            Some(path) => load_vignette_map(path, width, height)?,
            None => vec![1.0; 1],
        };
        let map_size = if settings.vignette_image.is_some() { (width, height) } else { (1, 1) };
        let vignette_texture = device.create_texture_with_data(
            &gpu.queue,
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
        let vignette_view = vignette_texture.create_view(&Default::default());
        let final_params = uniform(
            device,
            &FinalParams {
                size: [width, height],
                strength: settings.bloom_strength,
                vignette: settings.vignette,
                white_point: settings.white_point,
                _pad: [0.0; 3],
            },
        );
        let shared = [
            (0, final_params.as_entire_binding()),
            (1, wgpu::BindingResource::TextureView(hdr)),
            (2, wgpu::BindingResource::TextureView(&sum.mips[0])),
            (3, exposure.as_entire_binding()),
            (4, wgpu::BindingResource::TextureView(&vignette_view)),
            (5, wgpu::BindingResource::Sampler(&linear_clamp)),
        ];
        let final_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("post final"),
            layout: &final_pass.get_bind_group_layout(0),
            entries: &entries(&shared),
        });
        let stages_bind = stages_pass.as_ref().map(|pipeline| {
            let mut list = shared.to_vec();
            list.extend((0..3).map(|k| (6 + k as u32, stages[k].as_entire_binding())));
            Dispatch {
                bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("post stages"),
                    layout: &pipeline.get_bind_group_layout(0),
                    entries: &entries(&list),
                }),
                size: (width, height),
            }
        });
        // the settings in effect: L capped at the levels R_1 can be halved into
        let mut settings = settings.clone();
        settings.bloom_levels = levels;
        settings.bloom_weights.truncate(levels as usize);
        Ok(PostChain {
            settings,
            width,
            height,
            first,
            down,
            blur_h,
            blur_v,
            exposure_partial,
            exposure_finish,
            final_pass,
            stages_pass,
            first_bind,
            reduce_binds,
            bright_binds,
            blur_binds,
            sum_binds,
            _black: black,
            _sum: sum,
            exposure_bind,
            final_bind,
            stages_bind,
            reduce,
            bright,
            bloom,
            counters,
            exposure,
            exposure_params,
            display,
            display_view,
            stages,
            dump,
            readback_display: TextureReadback::new(device, "post display readback", width, height, 1, DISPLAY_TEXEL),
            readback_small: readback_buffer(device, 32),
        })
    }

    /// Record the chain for one frame of a sequence at `fps`.
    pub fn encode(&self, queue: &wgpu::Queue, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer, fps: f32) {
        let s = &self.settings;
        let alpha = if s.adapt_speed > 0.0 { 1.0 - (-s.adapt_speed / fps).exp() } else { 1.0 };
        let p = ExposureParams {
            invocations: EXPOSURE_INVOCATIONS,
            auto_exposure: (s.exposure == ExposureMode::Auto) as u32,
            ev_scale: 2f32.powf(s.ev),
            key: s.key,
            adapt_alpha: alpha,
            _pad: [0.0; 3],
        };
        queue.write_buffer(&self.exposure_params, 0, bytemuck::bytes_of(&p));
        encoder.clear_buffer(&self.counters, 0, None);
        let groups = |(w, h): (u32, u32)| (w.div_ceil(8), h.div_ceil(8));
        if self.runs_reduce() {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("post_reduce"),
                timestamp_writes: timer.compute_pass("post_reduce_bright"),
            });
            pass.set_pipeline(&self.first);
            pass.set_bind_group(0, &self.first_bind.bind, &[]);
            let (x, y) = groups(self.first_bind.size);
            pass.dispatch_workgroups(x, y, 1);
            // the rest of the reduce chain is only looked at in stage dumps, the bright chain
            // only by bloom
            let chains: &[&Vec<Dispatch>] = match (self.dump, s.bloom) {
                (true, _) => &[&self.reduce_binds, &self.bright_binds],
                (false, true) => &[&self.bright_binds],
                (false, false) => &[],
            };
            pass.set_pipeline(&self.down);
            for chain in chains {
                for d in chain.iter() {
                    pass.set_bind_group(0, &d.bind, &[]);
                    let (x, y) = groups(d.size);
                    pass.dispatch_workgroups(x, y, 1);
                }
            }
        }
        if s.bloom {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("post_blur"),
                timestamp_writes: timer.compute_pass("post_bloom_blur"),
            });
            pass.set_pipeline(&self.blur_h);
            for d in &self.blur_binds {
                pass.set_bind_group(0, &d.bind, &[]);
                let (x, y) = groups(d.size);
                pass.dispatch_workgroups(x, y, 1);
            }
            pass.set_pipeline(&self.blur_v);
            for d in &self.sum_binds {
                pass.set_bind_group(0, &d.bind, &[]);
                let (x, y) = groups(d.size);
                pass.dispatch_workgroups(x, y, 1);
            }
        }
        // without the pass, the final pass reads the constant 2^ev written in `new`
        if self.runs_exposure() {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("post_exposure"),
                timestamp_writes: timer.compute_pass("post_exposure"),
            });
            pass.set_bind_group(0, &self.exposure_bind, &[]);
            pass.set_pipeline(&self.exposure_partial);
            pass.dispatch_workgroups(EXPOSURE_INVOCATIONS / 64, 1, 1);
            pass.set_pipeline(&self.exposure_finish);
            pass.dispatch_workgroups(1, 1, 1);
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("post_final"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.display_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: timer.render_pass("post_tonemap"),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.final_pass);
            pass.set_bind_group(0, &self.final_bind, &[]);
            pass.draw(0..3, 0..1);
        }
        if let (Some(pipeline), Some(d)) = (&self.stages_pass, &self.stages_bind) {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("post_stages"),
                timestamp_writes: timer.compute_pass("post_stages"),
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &d.bind, &[]);
            let (x, y) = groups(d.size);
            pass.dispatch_workgroups(x, y, 1);
        }
    }

    /// The reduce pass (R_1, and the non-finite count) feeds bloom and automatic exposure;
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

    /// Counters and the exposure of the last frame (a small readback).
    pub fn report(&self, gpu: &Gpu) -> Result<PostReport> {
        let bytes = gpu.read_buffer(&self.readback_small)?;
        let (c, e) = bytes.split_at(16);
        let f = |b: &[u8], i: usize| f32::from_le_bytes(b[4 * i..4 * i + 4].try_into().unwrap());
        let reduced = self.runs_reduce();
        Ok(PostReport {
            non_finite_pixels: reduced.then(|| u32::from_le_bytes(c[0..4].try_into().unwrap())),
            log_average_luminance: self.runs_exposure().then(|| f(e, 0)),
            adapted_luminance: self.runs_exposure().then(|| f(e, 1)),
            exposure_scale: f(e, 2),
            skipped: self.skipped(),
        })
    }

    /// Record the copies that `read_display` and `report` read, in the frame's own encoder (one
    /// submit and one wait per frame; the staging buffers are made once).
    pub fn encode_readback(&self, encoder: &mut wgpu::CommandEncoder) {
        self.readback_display.encode(encoder, &self.display, 0);
        encoder.copy_buffer_to_buffer(&self.counters, 0, &self.readback_small, 0, 16);
        encoder.copy_buffer_to_buffer(&self.exposure, 0, &self.readback_small, 16, 16);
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
            for (name, buf) in ["firewall", "bloom", "exposed"].iter().zip(&self.stages) {
                out.push((
                    name.to_string(),
                    self.width,
                    self.height,
                    bytemuck::cast_slice(&read(gpu, buf, full)?).to_vec(),
                ));
            }
        }
        out.push(("tonemap".into(), self.width, self.height, self.read_display(gpu)?));
        let levels = self.settings.bloom_levels;
        for m in 0..levels {
            out.push(read_mip(gpu, &self.reduce.texture, m, &format!("reduce_{}", m + 1))?);
            out.push(read_mip(gpu, &self.bloom.texture, m, &format!("bloom_{}", m + 1))?);
        }
        out.push(read_mip(gpu, &self.bright.texture, 0, "bright")?);
        Ok(out)
    }
}

/// The exposure pass measures the frame for automatic exposure (and for stage dumps); manual
/// exposure is a constant.
fn runs_exposure(settings: &PostSettings, dump: bool) -> bool {
    dump || settings.exposure == ExposureMode::Auto
}

impl ExposureParams {
    fn zeroed_params() -> ExposureParams {
        bytemuck::Zeroable::zeroed()
    }
}

fn readback_buffer(device: &wgpu::Device, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("post readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// A one-off readback (stage dumps only).
fn read(gpu: &Gpu, buffer: &wgpu::Buffer, size: u64) -> Result<Vec<u8>> {
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("post readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
    gpu.queue.submit([encoder.finish()]);
    gpu.read_buffer(&staging)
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
