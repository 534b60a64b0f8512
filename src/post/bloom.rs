//! Bloom (shaders/post_blur.wgsl, docs/post.md §4-5): each bright level blurred by a separable
//! Gaussian, horizontal then vertical, the vertical pass summing the levels coarse to fine.

use super::{entries, shader_module_unchecked, uniform, Build, Chain, Dispatch};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct BlurParams {
    pub(super) direction: [f32; 2],
    pub(super) weight: f32,
    pub(super) _pad: u32,
    pub(super) taps: [[f32; 4]; 25],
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

pub(super) struct BloomPass {
    blur_h: wgpu::ComputePipeline,
    blur_v: wgpu::ComputePipeline,
    blur_binds: Vec<Dispatch>,
    sum_binds: Vec<Dispatch>,
    /// G_k, the blurred levels (stored only for stage dumps).
    pub(super) bloom: Chain,
    /// The levels summed coarse to fine (mip k-1 = U_k): the final pass reads U_k0.
    pub(super) sum: Chain,
    // kept for the lifetime of its view
    _black: Chain,
}

impl BloomPass {
    /// Bloom levels of the bright chain `bright`: horizontal blurs, then vertical blurs summed
    /// coarse to fine into `sum`; the coarsest level adds a black texel.
    pub(super) fn new(b: &Build, bright: &Chain) -> BloomPass {
        let device = &b.gpu.device;
        // the tap count is a pipeline constant (see post_blur.wgsl)
        let module = shader_module_unchecked(b.gpu, "post_blur", b.format);
        let (pairs, taps) = gaussian_taps(b.settings.bloom_radius);
        let blur_pipeline = |entry: &str| {
            crate::gpu::cache::compute_pipeline(
                b.gpu,
                &wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: None,
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("PAIRS", pairs as f64), ("DUMP_LEVELS", b.dump as u32 as f64)],
                        ..Default::default()
                    },
                    cache: None,
                },
            )
        };
        let blur_h = blur_pipeline("horizontal");
        let blur_v = blur_pipeline("vertical_sum");
        let tmp = b.chain("post blur tmp");
        let bloom = b.chain("post bloom levels");
        let sum = b.chain("post bloom sum");
        let black = Chain::new(device, b.format, "post black texel", 1, 1, 1);
        // levels k0 … k0 + L − 1 are mips first … levels − 1 of the chains
        let (first, levels) = (b.start as usize - 1, b.levels as usize);
        let weight = |m: usize| b.settings.bloom_weights[m - first];
        let total: f32 = (first..levels).map(weight).sum();
        let blur_params =
            |direction: [f32; 2], weight: f32| uniform(device, &BlurParams { direction, weight, _pad: 0, taps });
        let h_layout = blur_h.get_bind_group_layout(0);
        let blur_binds: Vec<Dispatch> = (first..levels)
            .map(|m| Dispatch {
                bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("post blur horizontal"),
                    layout: &h_layout,
                    entries: &entries(&[
                        (0, blur_params([1.0, 0.0], 0.0).as_entire_binding()),
                        (1, wgpu::BindingResource::TextureView(&bright.mips[m])),
                        (2, wgpu::BindingResource::TextureView(&tmp.mips[m])),
                        (3, wgpu::BindingResource::Sampler(&b.linear_clamp)),
                    ]),
                }),
                size: b.level_size(m as u32),
            })
            .collect();
        let v_layout = blur_v.get_bind_group_layout(0);
        let sum_binds: Vec<Dispatch> = (first..levels)
            .rev()
            .map(|m| {
                let coarser = if m + 1 < levels { &sum.mips[m + 1] } else { &black.mips[0] };
                Dispatch {
                    bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("post blur vertical + sum"),
                        layout: &v_layout,
                        entries: &entries(&[
                            (0, blur_params([0.0, 1.0], weight(m) / total).as_entire_binding()),
                            (1, wgpu::BindingResource::TextureView(&tmp.mips[m])),
                            (2, wgpu::BindingResource::TextureView(&bloom.mips[m])),
                            (3, wgpu::BindingResource::Sampler(&b.linear_clamp)),
                            (4, wgpu::BindingResource::TextureView(coarser)),
                            (5, wgpu::BindingResource::TextureView(&sum.mips[m])),
                        ]),
                    }),
                    size: b.level_size(m as u32),
                }
            })
            .collect();
        BloomPass { blur_h, blur_v, blur_binds, sum_binds, bloom, sum, _black: black }
    }

    pub(super) fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut crate::gpu::PassTimer) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("post_blur"),
            timestamp_writes: timer.compute_pass("post_bloom_blur"),
        });
        pass.set_pipeline(&self.blur_h);
        Dispatch::dispatch_all(&mut pass, &self.blur_binds);
        pass.set_pipeline(&self.blur_v);
        Dispatch::dispatch_all(&mut pass, &self.sum_binds);
    }
}
