//! SH projection of the cube's radiance on the GPU (shaders/sh_project.wgsl). The 9 coefficients
//! stay on the GPU, in a uniform buffer the forward pass reads: no CPU readback in the frame.

use super::EnvCube;
use crate::gpu::{shader_module, PassTimer};
use wgpu::util::DeviceExt;

/// Invocations of the partial pass; each sums ~6·128²/256 = 384 texels in registers.
const INVOCATIONS: u32 = 256;
/// Project from the first mip whose face is at most this size: exact solid angles per texel,
/// and SH order 2 needs no finer detail (probes: 128; live captures: 64, see `new`).
pub const PROBE_SH_FACE: u32 = 128;
pub const CAPTURE_SH_FACE: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    face_size: u32,
    level: u32,
    invocations: u32,
    _pad: u32,
}

pub struct ShProjection {
    partial: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    /// 9 × `vec4<f32>` (rgb, unused w) in R&H order.
    pub coeffs: wgpu::Buffer,
}

impl ShProjection {
    pub fn new(device: &wgpu::Device, cube: &EnvCube, max_face: u32) -> ShProjection {
        let module = shader_module(device, "sh_project", cube.format);
        // Both entry points share one explicit layout so one bind group serves both.
        let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sh_project"),
            entries: &[
                bgl_entry(
                    0,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                bgl_entry(
                    1,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                ),
                bgl_entry(
                    2,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
                bgl_entry(
                    3,
                    wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                ),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sh_project"),
            bind_group_layouts: &[Some(&bgl)],
            immediate_size: 0,
        });
        let mk = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        let partial = mk("partial");
        let reduce = mk("reduce");
        let level = (0..cube.mip_count).find(|&l| cube.level_size(l) <= max_face).unwrap_or(0);
        let params = Params { face_size: cube.level_size(level), level: 0, invocations: INVOCATIONS, _pad: 0 };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sh params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let partials = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sh partial sums"),
            size: INVOCATIONS as u64 * 9 * 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let coeffs = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sh coefficients"),
            size: 9 * 16,
            usage: wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::UNIFORM
                | wgpu::BufferUsages::COPY_SRC
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("sh_project"),
            layout: &bgl,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&cube.level_views[level as usize]),
                },
                wgpu::BindGroupEntry { binding: 2, resource: partials.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 3, resource: coeffs.as_entire_binding() },
            ],
        });
        ShProjection { partial, reduce, bind, coeffs }
    }

    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer) {
        self.encode_labeled(encoder, timer, "sh_project");
    }

    pub fn encode_labeled(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer, label: &'static str) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timer.compute_pass(label),
        });
        pass.set_bind_group(0, &self.bind, &[]);
        pass.set_pipeline(&self.partial);
        pass.dispatch_workgroups(INVOCATIONS / 64, 1, 1);
        pass.set_pipeline(&self.reduce);
        pass.dispatch_workgroups(1, 1, 1);
    }
}

fn bgl_entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry { binding, visibility: wgpu::ShaderStages::COMPUTE, ty, count: None }
}

#[cfg(test)]
mod layout_tests {
    use super::Params;
    use crate::gpu::layout_check::assert_wgsl_layout;

    #[test]
    fn params_match_the_wgsl_layout() {
        let f = crate::field_offsets!(Params { face_size, level, invocations, _pad });
        assert_wgsl_layout("sh_project", "Params", std::mem::size_of::<Params>(), f);
    }
}
