//! Layout → cube: resample the decoded probe into mip 0 of the cube (shaders/probe_to_cube.wgsl).

use super::EnvCube;
use crate::gpu::{shader_module, Gpu, PassTimer};
use crate::probe::{reduce, Image, Layout};
use wgpu::util::DeviceExt;

/// A decoded probe ready for upload, plus how to orient and scale it.
#[derive(Clone, Copy)]
pub struct SourceImage<'a> {
    /// The decoded probe (linear RGB, row 0 on top).
    pub image: &'a Image,
    /// How the environment is laid out in `image`.
    pub layout: Layout,
    /// Rotation of the environment about +Y in degrees, counter-clockwise seen from above.
    pub rotation_y_deg: f32,
    /// Multiplies the radiance.
    pub intensity: f32,
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    src_layout: u32,
    src_w: u32,
    src_h: u32,
    face_size: u32,
    rot_cos: f32,
    rot_sin: f32,
    intensity: f32,
    /// k: k × k bilinear lookups averaged per cube texel (`resample_supersample`).
    supersample: u32,
}

/// The layout → cube compute pass: resamples a [`SourceImage`] into mip 0 of an [`EnvCube`].
pub struct ProbeToCube {
    pipeline: wgpu::ComputePipeline,
}

impl ProbeToCube {
    /// Builds the pipeline; `cube_format` is the cube's storage format ([`Gpu::cube_format`]).
    pub fn new(gpu: &crate::gpu::Gpu, cube_format: wgpu::TextureFormat) -> ProbeToCube {
        let module = shader_module(gpu, "probe_to_cube", cube_format);
        let pipeline = crate::gpu::cache::compute_pipeline(
            gpu,
            &wgpu::ComputePipelineDescriptor {
                label: Some("probe_to_cube"),
                layout: None,
                module: &module,
                entry_point: Some("main"),
                compilation_options: Default::default(),
                cache: None,
            },
        );
        ProbeToCube { pipeline }
    }

    /// Uploads `src` and records the pass that fills mip 0 of `cube` (every face); the caller
    /// submits.
    ///
    /// The source goes up as one storage binding. A probe over the device's own
    /// `max_storage_buffer_binding_size` or `max_buffer_size` (a device another program made,
    /// with its own limits: [`Gpu::from_device`]) is first box-reduced on the CPU to the largest
    /// size that fits ([`reduce::reduced_to_fit`]): the cube keeps its size, only source detail
    /// finer than the binding can hold is averaged away, with the mean radiance preserved.
    /// [`crate::probe::load_probe`] already keeps probes within the 128 MiB every device allows
    /// (but a 1024² cross, 144 MiB), so this is rare.
    pub fn encode(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        src: &SourceImage,
        cube: &EnvCube,
        timer: &mut PassTimer,
    ) {
        let device = &gpu.device;
        let limits = device.limits();
        let max_bytes = limits.max_storage_buffer_binding_size.min(limits.max_buffer_size);
        let fitted;
        let image = if src.image.data.len() as u64 * reduce::TEXEL_BYTES > max_bytes {
            let (w, h) = reduce::reduced_to_fit(src.layout, src.image.width, src.image.height, max_bytes);
            fitted = reduce::reduce_image(src.image, w, h);
            &fitted
        } else {
            src.image
        };
        let angle = src.rotation_y_deg.to_radians();
        let params = Params {
            src_layout: src.layout.gpu_code(),
            src_w: image.width,
            src_h: image.height,
            face_size: cube.size,
            rot_cos: angle.cos(),
            rot_sin: angle.sin(),
            intensity: src.intensity,
            supersample: crate::probe::setup::resample_supersample(src.layout, image.width, image.height, cube.size),
        };
        let uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe_to_cube params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let texels = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("probe texels"),
            contents: bytemuck::cast_slice(&image.data),
            usage: wgpu::BufferUsages::STORAGE,
        });
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("probe_to_cube"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: texels.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&cube.level_views[0]) },
            ],
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("probe_to_cube"),
            timestamp_writes: timer.compute_pass("probe_to_cube"),
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(cube.size.div_ceil(8), cube.size.div_ceil(8), 6);
    }
}

#[cfg(test)]
mod tests {
    use super::Params;
    use crate::gpu::layout_check::assert_wgsl_layout;

    #[test]
    fn params_match_the_wgsl_layout() {
        let f = crate::field_offsets!(Params {
            src_layout,
            src_w,
            src_h,
            face_size,
            rot_cos,
            rot_sin,
            intensity,
            supersample
        });
        assert_wgsl_layout("probe_to_cube", "Params", std::mem::size_of::<Params>(), f);
    }
}
