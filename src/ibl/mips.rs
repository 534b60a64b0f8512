//! Mip chain of the cube on the GPU (shaders/cube_mips.wgsl), one dispatch per level.

use super::EnvCube;
use crate::gpu::{shader_module, PassTimer};

/// The mip-chain compute pass: each level a 2 × 2 box filter of the level above, per face.
pub struct CubeMips {
    pipeline: wgpu::ComputePipeline,
    /// Bind group for level l+1 from level l; built once per cube.
    binds: Vec<wgpu::BindGroup>,
}

impl CubeMips {
    /// Builds the pipeline and the bind groups of every level of `cube`.
    pub fn new(gpu: &crate::gpu::Gpu, cube: &EnvCube) -> CubeMips {
        let device = &gpu.device;
        let module = shader_module(gpu, "cube_mips", cube.format);
        let pipeline = crate::gpu::cache::compute_pipeline(
            gpu,
            &wgpu::ComputePipelineDescriptor {
                label: Some("cube_mips"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            },
        );
        let layout = pipeline.get_bind_group_layout(0);
        let binds = (1..cube.mip_count as usize)
            .map(|l| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("cube_mips level"),
                    layout: &layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: wgpu::BindingResource::TextureView(&cube.level_views[l - 1]),
                        },
                        wgpu::BindGroupEntry {
                            binding: 1,
                            resource: wgpu::BindingResource::TextureView(&cube.level_views[l]),
                        },
                    ],
                })
            })
            .collect();
        CubeMips { pipeline, binds }
    }

    /// Records mips 1.. of `cube` from mip 0 (pass label `cube_mips`).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, cube: &EnvCube, timer: &mut PassTimer) {
        self.encode_labeled(encoder, cube, timer, "cube_mips");
    }

    /// As [`CubeMips::encode`], timed under `label`.
    pub fn encode_labeled(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        cube: &EnvCube,
        timer: &mut PassTimer,
        label: &'static str,
    ) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.compute_pass(label),
        });
        self.encode_in(&mut pass, cube);
    }

    /// Records the mips into a compute pass already begun (another pass's, untimed of its own).
    pub fn encode_in(&self, pass: &mut wgpu::ComputePass, cube: &EnvCube) {
        pass.set_pipeline(&self.pipeline);
        for (i, bind) in self.binds.iter().enumerate() {
            let size = cube.level_size(i as u32 + 1);
            pass.set_bind_group(0, bind, &[]);
            pass.dispatch_workgroups(size.div_ceil(8), size.div_ceil(8), 6);
        }
    }
}
