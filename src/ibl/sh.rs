//! SH projection of the cube's radiance on the GPU (shaders/sh_project.wgsl). The 9 coefficients
//! (and the dominant light taken out of them, `dominant.rs`) stay on the GPU, in a uniform buffer
//! the forward pass reads: no CPU readback in the frame.

use super::dominant::{cone_param, DominantLight};
use super::EnvCube;
use crate::gpu::{shader_module, PassTimer};
use wgpu::util::DeviceExt;

/// Invocations of the partial pass; each sums ~6·128²/256 = 384 texels in registers.
const INVOCATIONS: u32 = 256;
/// Project from the first mip whose face is at most this size: exact solid angles per texel,
/// and SH order 2 needs no finer detail (probes: 128; live captures: 64, see `new`).
pub const PROBE_SH_FACE: u32 = 128;
/// As [`PROBE_SH_FACE`], for live captures.
pub const CAPTURE_SH_FACE: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    face_size: u32,
    level: u32,
    invocations: u32,
    _pad: u32,
    /// The dominant light's cone: direction, cos of the half-angle (> 1: none).
    light: [f32; 4],
}

/// Outputs of the projection: 9 SH coefficients, the light's irradiance, its cone.
const OUTPUTS: u64 = 11;
/// Size of the coefficient buffer, the WGSL `Irradiance` struct the forward pass binds.
pub const IRRADIANCE_BYTES: u64 = OUTPUTS * 16;
/// Partial sums per invocation: 9 SH coefficients and the light.
const PARTIALS: u64 = 10;

/// The SH projection compute passes (partial sums, then a reduce) of one cube; the result
/// stays in [`ShProjection::coeffs`].
pub struct ShProjection {
    partial: wgpu::ComputePipeline,
    reduce: wgpu::ComputePipeline,
    bind: wgpu::BindGroup,
    /// WGSL `Irradiance`: 9 × `vec4<f32>` SH (rgb, unused w) in R&H order, then the dominant
    /// light's irradiance (rgb) and cone (direction, cos half-angle; all zero: none).
    pub coeffs: wgpu::Buffer,
    uniform: wgpu::Buffer,
    params: Params,
}

impl ShProjection {
    /// Project `cube` from its first level of at most `max_face`, taking `light`'s cone out.
    pub fn new(gpu: &crate::gpu::Gpu, cube: &EnvCube, max_face: u32, light: Option<&DominantLight>) -> ShProjection {
        let device = &gpu.device;
        let module = shader_module(gpu, "sh_project", cube.format);
        // Both entry points share one explicit layout so one bind group serves both.
        let bgl = crate::gpu::cache::bind_group_layout(
            gpu,
            &wgpu::BindGroupLayoutDescriptor {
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
            },
        );
        let layout = crate::gpu::cache::pipeline_layout(
            gpu,
            &wgpu::PipelineLayoutDescriptor {
                label: Some("sh_project"),
                bind_group_layouts: &[Some(&bgl)],
                immediate_size: 0,
            },
        );
        let mk = |entry: &str| {
            crate::gpu::cache::compute_pipeline(
                gpu,
                &wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                },
            )
        };
        let partial = mk("partial");
        let reduce = mk("reduce");
        let level = (0..cube.mip_count).find(|&l| cube.level_size(l) <= max_face).unwrap_or(0);
        let face_size = cube.level_size(level);
        let light = cone_param(light, face_size);
        let params = Params { face_size, level: 0, invocations: INVOCATIONS, _pad: 0, light };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("sh params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let partials = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sh partial sums"),
            size: INVOCATIONS as u64 * PARTIALS * 16,
            usage: wgpu::BufferUsages::STORAGE,
            mapped_at_creation: false,
        });
        let coeffs = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sh coefficients"),
            size: IRRADIANCE_BYTES,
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
        ShProjection { partial, reduce, bind, coeffs, uniform, params }
    }

    /// Face size of the level projected.
    pub fn face_size(&self) -> u32 {
        self.params.face_size
    }

    /// The cone taken out (`sh_project`'s `light` parameter: direction, cos of the half-angle;
    /// a cosine above 1: none).
    pub fn light_param(&self) -> [f32; 4] {
        self.params.light
    }

    /// Take `light`'s cone out of the projections encoded from now on (`None`: project all).
    pub fn set_light(&mut self, queue: &wgpu::Queue, light: Option<&DominantLight>) {
        self.params.light = cone_param(light, self.params.face_size);
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&self.params));
    }

    /// Records the projection (pass label `sh_project`).
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer) {
        self.encode_labeled(encoder, timer, "sh_project");
    }

    /// As [`ShProjection::encode`], timed under `label`.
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

/// The nine real SH basis functions at unit direction `d`, in the order sh_project.wgsl projects
/// onto (its CPU twin; docs/conventions.md lists the basis).
pub fn sh_basis(d: glam::Vec3) -> [f32; 9] {
    let (x, y, z) = (d.x, d.y, d.z);
    [
        0.282095,
        0.488603 * y,
        0.488603 * z,
        0.488603 * x,
        1.092548 * x * y,
        1.092548 * y * z,
        0.315392 * (3.0 * z * z - 1.0),
        1.092548 * x * z,
        0.546274 * (x * x - y * y),
    ]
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
        let f = crate::field_offsets!(Params { face_size, level, invocations, _pad, light });
        assert_wgsl_layout("sh_project", "Params", std::mem::size_of::<Params>(), f);
        // what reduce writes (coeffs[0..9], [9], [10]) is what the forward pass reads
        let fields = [("sh", 0), ("light", 9 * 16), ("light_cone", 10 * 16)];
        assert_wgsl_layout("forward", "Irradiance", super::IRRADIANCE_BYTES as usize, &fields);
    }
}
