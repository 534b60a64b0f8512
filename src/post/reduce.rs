//! The reduce pass (shaders/post_reduce.wgsl, docs/post.md §2-3): the firewalled first reduce
//! R_1 with its bright pass B_1 in one dispatch where they are read, the bloom's B_2 straight
//! from the frame in another, then the levels of both chains, each from the one before.

use super::{entries, pipeline, pipeline_with, uniform, Build, Chain, Dispatch};

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct LevelParams {
    pub(super) threshold: f32,
    pub(super) knee: f32,
    pub(super) _pad: [f32; 2],
}

pub(super) struct ReducePass {
    /// R_1 and B_1, per pixel (`first`); run only where R_1 or B_1 is read.
    first: Option<(wgpu::ComputePipeline, Dispatch)>,
    /// B_2 straight from the frame (`quarter`); run with bloom where the chain has a level 2.
    quarter: Option<(wgpu::ComputePipeline, Dispatch)>,
    down: wgpu::ComputePipeline,
    reduce_binds: Vec<Dispatch>,
    /// B_3 … from B_2: the 13-tap `down` of the levels above the quarter's.
    bright_binds: Vec<Dispatch>,
    /// R_k (mip k-1): R_1 feeds exposure, the rest only stage dumps.
    pub(super) reduce: Chain,
    /// B_k (mip k-1): what bloom blurs.
    pub(super) bright: Chain,
}

impl ReducePass {
    /// `hdr`: the frame, read with textureLoad (`first`) and bilinear samples (`quarter`).
    pub(super) fn new(b: &Build, hdr: &wgpu::TextureView) -> ReducePass {
        let device = &b.gpu.device;
        let bloom = b.settings.bloom;
        // R_1 itself only for automatic exposure and dumps, B_1 for a bloom from level 1 and dumps
        let store_reduced = super::exposure::runs_exposure(b.settings, b.dump);
        let store_bright = b.dump || (bloom && b.start == 1);
        let reduce = b.chain("post reduce");
        let bright = b.chain("post bright");
        let params = uniform(
            device,
            &LevelParams { threshold: b.settings.bloom_threshold, knee: b.settings.bloom_knee, _pad: [0.0; 2] },
        );
        let step = |entry: &str, constants: &[(&str, f64)], level: u32, bound: &[(u32, wgpu::BindingResource)]| {
            let pipeline = pipeline_with(b.gpu, b.format, "post_reduce", entry, constants);
            let mut list = vec![(0, params.as_entire_binding()), (1, wgpu::BindingResource::TextureView(hdr))];
            list.extend(bound.iter().cloned());
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(entry),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &entries(&list),
            });
            (pipeline, Dispatch { bind, size: b.level_size(level) })
        };
        let first = (store_reduced || store_bright).then(|| {
            let constants =
                [("STORE_REDUCED", store_reduced as u32 as f64), ("STORE_BRIGHT", store_bright as u32 as f64)];
            // both targets are in the layout whichever the constants store
            let bound = [
                (2, wgpu::BindingResource::TextureView(&reduce.mips[0])),
                (3, wgpu::BindingResource::TextureView(&bright.mips[0])),
            ];
            step("first", &constants, 0, &bound)
        });
        let quarter = (bloom && b.levels >= 2).then(|| {
            let target = (3, wgpu::BindingResource::TextureView(&bright.mips[1]));
            // the frame is Rgba32Float: bilinear samples where the device filters it, else loads
            if b.gpu.device.features().contains(wgpu::Features::FLOAT32_FILTERABLE) {
                step("quarter", &[], 1, &[target, (5, wgpu::BindingResource::Sampler(&b.linear_clamp))])
            } else {
                step("quarter_loads", &[], 1, &[target])
            }
        });
        let down = pipeline(b.gpu, b.format, "post_reduce", "down");
        let reduce_binds = down_binds(b, &down, &reduce, 1);
        let bright_binds = down_binds(b, &down, &bright, 2);
        ReducePass { first, quarter, down, reduce_binds, bright_binds, reduce, bright }
    }

    /// The first dispatch (where R_1 or B_1 is read), the quarter (bloom), then the levels of
    /// the chains that are looked at: the reduce chain only in stage dumps, the bright chain only
    /// by bloom.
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
        for (pipeline, d) in self.first.iter().chain(&self.quarter) {
            pass.set_pipeline(pipeline);
            d.dispatch(&mut pass);
        }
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

/// `down` for a chain: level m + 1 (mip m) from level m, for the mips `from` … up.
fn down_binds(b: &Build, down: &wgpu::ComputePipeline, chain: &Chain, from: u32) -> Vec<Dispatch> {
    let layout = down.get_bind_group_layout(0);
    (from..b.levels)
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
