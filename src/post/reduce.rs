//! The reduce pass (shaders/post_reduce.wgsl, docs/post.md §1-3): the firewall and the first
//! reduce R_1 with its bright pass B_1 and the non-finite count in one dispatch, then the levels
//! of both chains, each from the one before.

use super::{entries, pipeline, pipeline_with, storage, uniform, Build, Chain, Dispatch};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct LevelParams {
    pub(super) threshold: f32,
    pub(super) knee: f32,
    pub(super) _pad: [f32; 2],
}

pub(super) struct ReducePass {
    first: wgpu::ComputePipeline,
    down: wgpu::ComputePipeline,
    first_bind: Dispatch,
    reduce_binds: Vec<Dispatch>,
    bright_binds: Vec<Dispatch>,
    /// R_k (mip k-1): R_1 feeds exposure, the rest only stage dumps.
    pub(super) reduce: Chain,
    /// B_k (mip k-1): what bloom blurs.
    pub(super) bright: Chain,
    /// The non-finite pixel count (16 bytes).
    pub(super) counters: wgpu::Buffer,
}

impl ReducePass {
    /// `hdr`: the frame, read with textureLoad.
    pub(super) fn new(b: &Build, hdr: &wgpu::TextureView) -> ReducePass {
        let device = &b.gpu.device;
        // R_1 itself only for automatic exposure and dumps (bloom reads B_1)
        let store_reduced = super::exposure::runs_exposure(b.settings, b.dump);
        let first = pipeline_with(
            b.gpu,
            b.format,
            "post_reduce",
            "first",
            &[
                ("STORE_REDUCED", store_reduced as u32 as f64),
                ("ODD_COLUMN", b.odd.0 as u32 as f64),
                ("ODD_ROW", b.odd.1 as u32 as f64),
            ],
        );
        let down = pipeline(b.gpu, b.format, "post_reduce", "down");
        let reduce = b.chain("post reduce");
        let bright = b.chain("post bright");
        let counters = storage(device, "post counters", 16, wgpu::BufferUsages::empty());
        let first_params = uniform(
            device,
            &LevelParams { threshold: b.settings.bloom_threshold, knee: b.settings.bloom_knee, _pad: [0.0; 2] },
        );
        let first_bind = Dispatch {
            bind: device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("post first"),
                layout: &first.get_bind_group_layout(0),
                entries: &entries(&[
                    (0, first_params.as_entire_binding()),
                    (1, wgpu::BindingResource::TextureView(hdr)),
                    (2, wgpu::BindingResource::TextureView(&reduce.mips[0])),
                    (3, wgpu::BindingResource::TextureView(&bright.mips[0])),
                    (4, counters.as_entire_binding()),
                ]),
            }),
            size: b.level_size(0),
        };
        let reduce_binds = down_binds(b, &down, &reduce);
        let bright_binds = down_binds(b, &down, &bright);
        ReducePass { first, down, first_bind, reduce_binds, bright_binds, reduce, bright, counters }
    }

    /// The first dispatch, then the levels of the chains that are looked at: the reduce chain
    /// only in stage dumps, the bright chain only by bloom.
    pub(super) fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut crate::gpu::PassTimer,
        dump: bool,
        bloom: bool,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("post_reduce"),
            timestamp_writes: timer.compute_pass("post_reduce_bright"),
        });
        pass.set_pipeline(&self.first);
        self.first_bind.dispatch(&mut pass);
        let chains: &[&Vec<Dispatch>] = match (dump, bloom) {
            (true, _) => &[&self.reduce_binds, &self.bright_binds],
            (false, true) => &[&self.bright_binds],
            (false, false) => &[],
        };
        pass.set_pipeline(&self.down);
        for chain in chains {
            Dispatch::dispatch_all(&mut pass, chain);
        }
    }
}

/// `down` for a chain: level m from level m-1 of the same texture.
fn down_binds(b: &Build, down: &wgpu::ComputePipeline, chain: &Chain) -> Vec<Dispatch> {
    let layout = down.get_bind_group_layout(0);
    (1..b.levels)
        .map(|m| {
            // read mip m-1 through its own view: a view of all mips would overlap the
            // mip being written in the same dispatch
            Dispatch {
                bind: b.gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("post down"),
                    layout: &layout,
                    entries: &entries(&[
                        (1, wgpu::BindingResource::TextureView(&chain.mips[m as usize - 1])),
                        (2, wgpu::BindingResource::TextureView(&chain.mips[m as usize])),
                        (5, wgpu::BindingResource::Sampler(&b.linear_clamp)),
                    ]),
                }),
                size: b.level_size(m),
            }
        })
        .collect()
}
