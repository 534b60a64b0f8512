//! The irradiance cube on the GPU (shaders/irradiance_convolve.wgsl): `diffuse =
//! "irradiance-map"` without a prefiltered folder. E(n) of every texel of a 32² cube is the
//! brute-force sum over a 32² level of the radiance cube (6 × 32² texels, each with its exact
//! solid angle): 37.7 M terms, under a second on llvmpipe, and E within 0.1 % (median) of the
//! brute-force integral over the whole probe (docs/stability.md, "The irradiance map made at
//! load"; tests/irradiance.rs).

use super::EnvCube;
use crate::gpu::{shader_module, PassTimer};
use wgpu::util::DeviceExt;

/// Face of the irradiance cube (what `pytools prefilter` writes by default, and enough: E(n) is
/// smooth, its bilinear lookups are within 0.1 % of the exact E between texels).
pub const IRRADIANCE_FACE: u32 = 32;
/// Face of the radiance level summed (the cube's own size where it is smaller).
pub const IRRADIANCE_SOURCE_FACE: u32 = 32;

/// The convolution pass and the cube it writes (`into_cube` once recorded).
pub struct IrradianceMap {
    pipeline: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    /// E(n): `IRRADIANCE_FACE`², one mip.
    pub cube: EnvCube,
}

impl IrradianceMap {
    /// The pass from `source`'s level whose face is `IRRADIANCE_SOURCE_FACE` (or its smallest
    /// level above it), into a new cube, leaving out the dominant light's cone `light`
    /// ([`super::ShProjection::light_param`]; w > 1: no light).
    pub fn new(gpu: &crate::gpu::Gpu, source: &EnvCube, light: [f32; 4]) -> IrradianceMap {
        IrradianceMap::with_face(gpu, source, light, IRRADIANCE_FACE)
    }

    /// The same into a cube of face `face` (`pytools prefilter --irradiance-size`).
    pub fn with_face(gpu: &crate::gpu::Gpu, source: &EnvCube, light: [f32; 4], face: u32) -> IrradianceMap {
        let device = &gpu.device;
        let level = (0..source.mip_count).rev().find(|&l| source.level_size(l) >= IRRADIANCE_SOURCE_FACE).unwrap_or(0);
        let src_size = source.level_size(level);
        let cube = EnvCube::with_mips(device, face, 1, source.format);
        let module = shader_module(gpu, "irradiance_convolve", source.format);
        let pipeline = crate::gpu::cache::compute_pipeline(
            gpu,
            &wgpu::ComputePipelineDescriptor {
                label: Some("irradiance_convolve"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            },
        );
        let params = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("irradiance_convolve params"),
            contents: &[bytemuck::cast_slice(&[src_size, 0u32, 0, 0]), bytemuck::cast_slice(&light)].concat(),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("irradiance_convolve"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: params.as_entire_binding() },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&source.level_views[level as usize]),
                },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&cube.level_views[0]) },
            ],
        });
        IrradianceMap { pipeline, bind, cube }
    }

    /// Records the convolution (pass label `irradiance_convolve`); the source's mips must be
    /// recorded before.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer) {
        let label = "irradiance_convolve";
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.compute_pass(label),
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind, &[]);
        let groups = self.cube.size.div_ceil(8);
        pass.dispatch_workgroups(groups, groups, 6);
    }

    /// The cube, once the pass is recorded (the command buffer keeps the pass's resources).
    pub fn into_cube(self) -> EnvCube {
        self.cube
    }
}
