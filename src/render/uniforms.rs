//! Plain-old-data mirrors of the WGSL uniforms (shaders/frame.wgsl, shaders/forward.wgsl), the
//! slot arithmetic of the dynamic-offset buffers, and those buffers with their bind groups.

use crate::scene::{Camera, LightKind, Material, Scene};
use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

/// Dynamic uniform slots are 512 bytes apart: a multiple of minUniformBufferOffsetAlignment
/// (256) that holds an [`ObjectUniform`] (`uniforms_fit_their_slots`).
pub const SLOT: u64 = 512;
pub use crate::codes::MAX_LIGHTS;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniform {
    pub view_proj: [[f32; 4]; 4],
    pub inv_view_proj: [[f32; 4]; 4],
    pub eye: [f32; 4],
    pub ambient: [f32; 4],
    pub flags: [u32; 4],
    /// x, y, width, height of the viewport in framebuffer pixels.
    pub viewport: [f32; 4],
}

impl FrameUniform {
    /// `background`: draw the probe behind the local scene. Captures always do (they record what
    /// a reflective object sees); the camera follows `[render] background`.
    pub fn new(view_proj: Mat4, eye: Vec3, scene: &Scene, background: bool, viewport: [f32; 4]) -> FrameUniform {
        FrameUniform {
            view_proj: view_proj.to_cols_array_2d(),
            inv_view_proj: view_proj.inverse().to_cols_array_2d(),
            eye: eye.extend(1.0).to_array(),
            ambient: scene.ambient.extend(0.0).to_array(),
            flags: [scene.lights.len() as u32, 0, background as u32, 0],
            viewport,
        }
    }

    /// The camera, drawn into a target of `target` = (width, height) pixels.
    pub fn camera(cam: &Camera, scene: &Scene, target: (u32, u32)) -> FrameUniform {
        let viewport = [0.0, 0.0, target.0 as f32, target.1 as f32];
        let mut u = FrameUniform::new(cam.proj() * cam.view(), cam.position, scene, scene.render.background, viewport);
        if cam.ortho_half_height.is_some() {
            u.eye = (-cam.forward()).extend(0.0).to_array(); // shaders/frame.wgsl `to_viewer`
        }
        u
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct LightGpu {
    pub pos_or_dir: [f32; 4],
    pub color: [f32; 4],
    pub attenuation: [f32; 4],
}

/// The forward pass has room for [`MAX_LIGHTS`] lights.
pub fn check_lights(scene: &Scene) -> crate::error::Result<()> {
    if scene.lights.len() > MAX_LIGHTS {
        return Err(crate::error::Error::Unsupported(format!(
            "{}: {} lights, more than the {MAX_LIGHTS} the forward pass supports",
            scene.source_path.display(),
            scene.lights.len()
        )));
    }
    Ok(())
}

pub fn lights(scene: &Scene) -> Vec<LightGpu> {
    let mut slots = vec![bytemuck::Zeroable::zeroed(); MAX_LIGHTS];
    for (slot, l) in slots.iter_mut().zip(&scene.lights) {
        let (p, w) = match l.kind {
            LightKind::Point { position } => (position, 0.0),
            LightKind::Directional { direction } => (direction.normalize(), 1.0),
        };
        *slot = LightGpu {
            pos_or_dir: [p.x, p.y, p.z, w],
            color: l.color.extend(1.0).to_array(),
            attenuation: l.attenuation.extend(0.0).to_array(),
        };
    }
    slots
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MaterialGpu {
    pub ambient: [f32; 4],
    pub diffuse: [f32; 4],
    pub specular: [f32; 4],
    /// shininess, reflectivity, lighting model, unused
    pub params: [f32; 4],
    /// rgb: reflection tint; w: reflection_shininess n (glossy), or −1 (a mirror)
    pub reflection: [f32; 4],
    /// `pbr` (docs/pbr.md): rgb the base colour, a its alpha (1)
    pub base_color: [f32; 4],
    /// `pbr`: metallic, perceptual roughness, the dielectric F0, unused
    pub pbr: [f32; 4],
    /// rgb: emitted radiance; w unused
    pub emissive: [f32; 4],
}

impl From<&Material> for MaterialGpu {
    fn from(m: &Material) -> MaterialGpu {
        let model = m.lighting.gpu_code() as f32;
        MaterialGpu {
            ambient: m.ambient.extend(0.0).to_array(),
            diffuse: m.diffuse.extend(0.0).to_array(),
            specular: m.specular.extend(0.0).to_array(),
            params: [m.shininess, m.reflectivity, model, 0.0],
            reflection: m.reflection_tint.extend(m.reflection_shininess.unwrap_or(-1.0)).to_array(),
            base_color: m.base_color.extend(1.0).to_array(),
            pbr: [m.metallic, m.roughness, m.dielectric_f0(), 0.0],
            emissive: m.emissive.extend(0.0).to_array(),
        }
    }
}

/// One draw's uniform: its object's transform this frame and its material.
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct ObjectUniform {
    pub model: [[f32; 4]; 4],
    pub normal_model: [[f32; 4]; 4],
    pub material: MaterialGpu,
    /// Exact spheres: rest centre and radius (fs_sphere); zero otherwise.
    pub sphere: [f32; 4],
    /// x: 1 when the object takes the static occluders live (it has no bake of them); y: 1 when
    /// it takes no live occluder at all (its own capture sees them, `local_light`).
    pub occlusion: [f32; 4],
    /// The live capture the draw reads: its centre and w = 1 (shaders/forward.wgsl
    /// `parallax_dir`); w = 0 for the static probe.
    pub capture: [f32; 4],
    /// A plane's square as two rest-space planes: s = dot(xyz, p) + w is −1 … 1 across it along
    /// u, t the same along v (shaders/forward.wgsl `plane_st`); zero for other draws.
    pub plane_u: [f32; 4],
    /// See `plane_u`.
    pub plane_v: [f32; 4],
}

impl ObjectUniform {
    pub fn new(
        model: Mat4,
        material: &Material,
        sphere: Option<(Vec3, f32)>,
        plane: Option<crate::scene::PlaneSquare>,
        (live_static, no_live): (bool, bool),
        capture: Option<Vec3>,
    ) -> ObjectUniform {
        // s = 2 u·(p − c) / size
        let axis =
            |a: Vec3| plane.map_or([0.0; 4], |q| (2.0 / q.size * a).extend(-2.0 / q.size * a.dot(q.center)).to_array());
        ObjectUniform {
            model: model.to_cols_array_2d(),
            normal_model: model.inverse().transpose().to_cols_array_2d(),
            material: material.into(),
            sphere: sphere.map_or([0.0; 4], |(c, r)| c.extend(r).to_array()),
            occlusion: [live_static as u32 as f32, no_live as u32 as f32, 0.0, 0.0],
            capture: capture.map_or([0.0; 4], |c| c.extend(1.0).to_array()),
            plane_u: axis(plane.map_or(Vec3::ZERO, |q| q.u)),
            plane_v: axis(plane.map_or(Vec3::ZERO, |q| q.v)),
        }
    }
}

/// Append one value to a buffer of 256-byte slots (the buffer is reused frame to frame).
pub fn push_slot<T: bytemuck::Pod>(bytes: &mut Vec<u8>, value: &T) {
    let at = bytes.len();
    bytes.resize(at + SLOT as usize, 0);
    let b = bytemuck::bytes_of(value);
    bytes[at..at + b.len()].copy_from_slice(b);
}

/// The dynamic-offset uniform buffers and their bind groups: frame slots (camera, then six per
/// capture) with the lights and the environment sampler, and one object slot per draw.
pub struct UniformSlots {
    pub frame_buffer: wgpu::Buffer,
    pub frame_bind: wgpu::BindGroup,
    pub object_buffer: wgpu::Buffer,
    pub object_bind: wgpu::BindGroup,
    /// The live occluders ([`super::occluders::OccluderUniform`]), written every frame.
    pub occluder_buffer: wgpu::Buffer,
}

impl UniformSlots {
    pub fn new(
        gpu: &crate::gpu::Gpu,
        // the bind group layouts (pipelines.rs `Layouts`) of group 0 and of the objects' group
        frame_layout: &wgpu::BindGroupLayout,
        object_layout: &wgpu::BindGroupLayout,
        scene: &Scene,
        captures: usize,
        draws: usize,
        atlas: &super::atlas::OcclusionAtlas,
    ) -> UniformSlots {
        let device = &gpu.device;
        let occluder_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("occluders"),
            size: std::mem::size_of::<super::occluders::OccluderUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_buffer = slot_buffer(device, "frame slots", 1 + 6 * captures as u64);
        let light_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("lights"),
            contents: bytemuck::cast_slice(&lights(scene)),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("environment"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            anisotropy_clamp: scene.render.anisotropy as u16,
            ..Default::default()
        });
        let frame_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: frame_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: slot_binding::<FrameUniform>(&frame_buffer) },
                wgpu::BindGroupEntry { binding: 1, resource: light_buffer.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&sampler) },
                wgpu::BindGroupEntry { binding: 3, resource: occluder_buffer.as_entire_binding() },
            ],
        });
        let object_buffer = slot_buffer(device, "object slots", draws.max(1) as u64);
        // the planes' occlusion grids and local light: Rgba16Float (filterable everywhere; 1e-3
        // of a visibility), clamped to its range rather than Inf
        let texels: Vec<half::f16> =
            atlas.texels.iter().flatten().map(|&v| half::f16::from_f32(v.clamp(-65504.0, 65504.0))).collect();
        let atlas_texture = device.create_texture_with_data(
            &gpu.queue,
            &wgpu::TextureDescriptor {
                label: Some("occlusion atlas"),
                size: wgpu::Extent3d { width: atlas.width, height: atlas.height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba16Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            },
            wgpu::util::TextureDataOrder::LayerMajor,
            bytemuck::cast_slice(&texels),
        );
        let atlas_view = atlas_texture.create_view(&Default::default());
        let object_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object"),
            layout: object_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: slot_binding::<ObjectUniform>(&object_buffer) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&atlas_view) },
            ],
        });
        UniformSlots { frame_buffer, frame_bind, object_buffer, object_bind, occluder_buffer }
    }
}

/// A uniform buffer of `slots` slots, written every frame.
fn slot_buffer(device: &wgpu::Device, label: &str, slots: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: SLOT * slots,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// One `T` of `buffer`, bound with a dynamic offset that picks the slot.
fn slot_binding<T>(buffer: &wgpu::Buffer) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer,
        offset: 0,
        size: wgpu::BufferSize::new(std::mem::size_of::<T>() as u64),
    })
}

#[cfg(test)]
mod layout_tests {
    use super::*;
    use crate::gpu::layout_check::assert_wgsl_layout;
    use std::mem::size_of;

    #[test]
    fn uniforms_match_the_wgsl_layouts() {
        let f = crate::field_offsets!(FrameUniform { view_proj, inv_view_proj, eye, ambient, flags, viewport });
        assert_wgsl_layout("forward", "Frame", size_of::<FrameUniform>(), f);
        assert_wgsl_layout("background", "Frame", size_of::<FrameUniform>(), f);
        let f = crate::field_offsets!(LightGpu { pos_or_dir, color, attenuation });
        assert_wgsl_layout("forward", "Light", size_of::<LightGpu>(), f);
        let f = crate::field_offsets!(MaterialGpu {
            ambient,
            diffuse,
            specular,
            params,
            reflection,
            base_color,
            pbr,
            emissive
        });
        assert_wgsl_layout("forward", "Material", size_of::<MaterialGpu>(), f);
        let f = crate::field_offsets!(ObjectUniform {
            model,
            normal_model,
            material,
            sphere,
            occlusion,
            capture,
            plane_u,
            plane_v
        });
        assert_wgsl_layout("forward", "Object", size_of::<ObjectUniform>(), f);
    }

    #[test]
    fn uniforms_fit_their_slots() {
        assert!(size_of::<ObjectUniform>() as u64 <= SLOT);
        assert!(size_of::<FrameUniform>() as u64 <= SLOT);
        assert_eq!(SLOT % 256, 0);
    }
}
