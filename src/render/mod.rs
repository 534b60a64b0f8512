//! The frame: background pass (the distant scene) then the forward pass (the local scene) into
//! an HDR target. `Renderer` owns every persistent GPU resource; a frame only encodes passes.

mod mesh;

pub use mesh::{GpuVertex, MeshBatch};

use crate::gpu::{padded_row_bytes, shader_module, Gpu, PassTimer};
use crate::ibl::Environment;
use crate::scene::{DiffuseMethod, LightKind, LightingModel, Mesh, Scene, ShadingMode};
use anyhow::Result;
use glam::Mat4;
use wgpu::util::DeviceExt;

pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Uniform slots for materials are 256 bytes apart (minUniformBufferOffsetAlignment).
const MATERIAL_STRIDE: u64 = 256;
/// Lights live in a fixed-size uniform array (shaders/frame.wgsl MAX_LIGHTS).
pub const MAX_LIGHTS: usize = 16;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    inv_view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    ambient: [f32; 4],
    flags: [u32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct LightGpu {
    pos_or_dir: [f32; 4],
    color: [f32; 4],
    attenuation: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct MaterialGpu {
    ambient: [f32; 4],
    diffuse: [f32; 4],
    specular: [f32; 4],
    params: [f32; 4],
}

/// A linear HDR frame read back from the GPU (row 0 on top).
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<[f32; 4]>,
}

impl Frame {
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.rgba[(y * self.width + x) as usize]
    }
    pub fn rgb(&self) -> Vec<[f32; 3]> {
        self.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect()
    }
}

struct Draw {
    pipeline: usize,
    material_offset: u32,
    batch: MeshBatch,
}

pub struct Renderer {
    pub width: u32,
    pub height: u32,
    background: wgpu::RenderPipeline,
    forward: [wgpu::RenderPipeline; 3], // indexed by ShadingMode: flat, gouraud, phong
    frame_bind: wgpu::BindGroup,
    material_bind: wgpu::BindGroup,
    frame_uniform: wgpu::Buffer,
    draws: Vec<Draw>,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    hdr: wgpu::Texture,
    hdr_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    readback: wgpu::Buffer,
    pub environment: Environment,
}

fn shading_index(s: ShadingMode) -> usize {
    match s {
        ShadingMode::Flat => 0,
        ShadingMode::Gouraud => 1,
        ShadingMode::Phong => 2,
    }
}

impl Renderer {
    pub fn new(
        gpu: &Gpu,
        scene: &Scene,
        meshes: &[Mesh],
        environment: Environment,
    ) -> Result<Renderer> {
        let device = &gpu.device;
        let (width, height) = (scene.camera.width, scene.camera.height);

        // --- bind group layouts (explicit: the three forward pipelines and the background share them)
        let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let frame_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: vf,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: vf,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: vf,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::Cube,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: vf,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 4,
                    visibility: vf,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let material_bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: vf,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: wgpu::BufferSize::new(
                        std::mem::size_of::<MaterialGpu>() as u64
                    ),
                },
                count: None,
            }],
        });

        // --- per-scene buffers, written once
        let lights: Vec<LightGpu> = scene
            .lights
            .iter()
            .map(|l| {
                let (p, w) = match l.kind {
                    LightKind::Point { position } => (position, 0.0),
                    LightKind::Directional { direction } => (direction.normalize(), 1.0),
                };
                LightGpu {
                    pos_or_dir: [p.x, p.y, p.z, w],
                    color: l.color.extend(1.0).to_array(),
                    attenuation: l.attenuation.extend(0.0).to_array(),
                }
            })
            .collect();
        if lights.len() > MAX_LIGHTS {
            anyhow::bail!(
                "{}: {} lights, more than the {MAX_LIGHTS} the forward pass supports",
                scene.source_path.display(),
                lights.len()
            );
        }
        let mut light_slots = vec![LightGpu::zeroed_light(); MAX_LIGHTS];
        light_slots[..lights.len()].copy_from_slice(&lights);
        let light_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("lights"),
            contents: bytemuck::cast_slice(&light_slots),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut material_bytes = vec![0u8; MATERIAL_STRIDE as usize * scene.materials.len().max(1)];
        for (i, m) in scene.materials.iter().enumerate() {
            let model = match m.lighting {
                LightingModel::Lambert => 0.0,
                LightingModel::Phong => 1.0,
                LightingModel::BlinnPhong => 2.0,
            };
            let g = MaterialGpu {
                ambient: m.ambient.extend(0.0).to_array(),
                diffuse: m.diffuse.extend(0.0).to_array(),
                specular: m.specular.extend(0.0).to_array(),
                params: [m.shininess, m.reflectivity, model, 0.0],
            };
            let at = i * MATERIAL_STRIDE as usize;
            material_bytes[at..at + std::mem::size_of::<MaterialGpu>()]
                .copy_from_slice(bytemuck::bytes_of(&g));
        }
        let material_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("materials"),
            contents: &material_bytes,
            usage: wgpu::BufferUsages::UNIFORM,
        });

        let view = scene.camera.view();
        let proj = scene.camera.proj();
        let view_proj = proj * view;
        let diffuse_ibl = matches!(scene.render.diffuse, DiffuseMethod::Sh);
        let uniform = FrameUniform {
            view_proj: view_proj.to_cols_array_2d(),
            inv_view_proj: view_proj.inverse().to_cols_array_2d(),
            eye: scene.camera.position.extend(1.0).to_array(),
            ambient: scene.ambient.extend(0.0).to_array(),
            flags: [
                lights.len() as u32,
                diffuse_ibl as u32,
                scene.render.background as u32,
                0,
            ],
        };
        let frame_uniform = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("frame uniform"),
            contents: bytemuck::bytes_of(&uniform),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("environment"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let frame_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_bgl,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame_uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: light_buffer.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::TextureView(&environment.cube.cube_view),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: wgpu::BindingResource::Sampler(&sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: environment.sh.coeffs.as_entire_binding(),
                },
            ],
        });
        let material_bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("material"),
            layout: &material_bgl,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &material_buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<MaterialGpu>() as u64),
                }),
            }],
        });

        // --- pipelines, built once
        let background = {
            let module = shader_module(device, "background", environment.cube.format);
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("background"),
                bind_group_layouts: &[Some(&frame_bgl)],
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("background"),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                // Drawn after the local scene at the far plane: only uncovered pixels run the
                // fragment shader.
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(false),
                    depth_compare: Some(wgpu::CompareFunction::LessEqual),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(HDR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let forward_module = shader_module(device, "forward", environment.cube.format);
        let forward_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("forward"),
            bind_group_layouts: &[Some(&frame_bgl), Some(&material_bgl)],
            immediate_size: 0,
        });
        let forward_pipeline = |vs: &str, fs: &str| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(fs),
                layout: Some(&forward_layout),
                vertex: wgpu::VertexState {
                    module: &forward_module,
                    entry_point: Some(vs),
                    compilation_options: Default::default(),
                    buffers: &[Some(GpuVertex::layout())],
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: Some(wgpu::Face::Back),
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Less),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &forward_module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets: &[Some(HDR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let forward = [
            forward_pipeline("vs_flat", "fs_flat"),
            forward_pipeline("vs_gouraud", "fs_gouraud"),
            forward_pipeline("vs_main", "fs_phong"),
        ];

        // --- geometry: one vertex and one index buffer for the whole scene
        let mut all_vertices = Vec::new();
        let mut all_indices = Vec::new();
        let mut draws = Vec::new();
        for m in meshes {
            let mat = &scene.materials[m.material];
            let flat = matches!(mat.shading, ShadingMode::Flat);
            let batch = mesh::append(m, flat, &mut all_vertices, &mut all_indices);
            draws.push(Draw {
                pipeline: shading_index(mat.shading),
                material_offset: (m.material as u64 * MATERIAL_STRIDE) as u32,
                batch,
            });
        }
        if all_vertices.is_empty() {
            all_vertices.push(GpuVertex::default());
            all_indices.extend([0u32, 0, 0]);
        }
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("vertices"),
            contents: bytemuck::cast_slice(&all_vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("indices"),
            contents: bytemuck::cast_slice(&all_indices),
            usage: wgpu::BufferUsages::INDEX,
        });

        // --- targets
        let size = wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        };
        let hdr = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("hdr frame"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: HDR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let hdr_view = hdr.create_view(&Default::default());
        let depth = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        });
        let depth_view = depth.create_view(&Default::default());
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("hdr readback"),
            size: padded_row_bytes(width, 16) as u64 * height as u64,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });

        Ok(Renderer {
            width,
            height,
            background,
            forward,
            frame_bind,
            material_bind,
            frame_uniform,
            draws,
            vertices,
            indices,
            hdr,
            hdr_view,
            depth_view,
            readback,
            environment,
        })
    }

    /// Update the camera (the only per-frame uniform so far).
    pub fn set_camera(&self, queue: &wgpu::Queue, view_proj: Mat4, eye: glam::Vec3) {
        let mut bytes = [0u8; 144];
        bytes[..64].copy_from_slice(bytemuck::cast_slice(&view_proj.to_cols_array()));
        bytes[64..128].copy_from_slice(bytemuck::cast_slice(&view_proj.inverse().to_cols_array()));
        bytes[128..144].copy_from_slice(bytemuck::cast_slice(&eye.extend(1.0).to_array()));
        queue.write_buffer(&self.frame_uniform, 0, &bytes);
    }

    /// Record the frame's passes: the local scene (forward), then the distant scene
    /// (background) behind it, depth-tested at the far plane.
    pub fn encode_frame(&self, encoder: &mut wgpu::CommandEncoder, timer: &mut PassTimer) {
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("forward"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &self.hdr_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: timer.render_pass("forward"),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.frame_bind, &[]);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
            for d in &self.draws {
                pass.set_pipeline(&self.forward[d.pipeline]);
                pass.set_bind_group(1, &self.material_bind, &[d.material_offset]);
                let range = d.batch.first_index..d.batch.first_index + d.batch.index_count;
                pass.draw_indexed(range, d.batch.base_vertex, 0..1);
            }
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("background"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &self.hdr_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: timer.render_pass("background"),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.background);
        pass.set_bind_group(0, &self.frame_bind, &[]);
        pass.draw(0..3, 0..1);
    }

    /// Record the copy of the HDR frame into the readback buffer.
    pub fn encode_readback(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &self.hdr,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &self.readback,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row_bytes(self.width, 16)),
                    rows_per_image: None,
                },
            },
            wgpu::Extent3d {
                width: self.width,
                height: self.height,
                depth_or_array_layers: 1,
            },
        );
    }

    /// Read the frame back after `encode_readback` was submitted.
    pub fn read_frame(&self, gpu: &Gpu) -> Result<Frame> {
        let bytes = gpu.read_buffer(&self.readback)?;
        let row = padded_row_bytes(self.width, 16) as usize;
        let mut rgba = Vec::with_capacity((self.width * self.height) as usize);
        for y in 0..self.height as usize {
            let line: &[[f32; 4]] =
                bytemuck::cast_slice(&bytes[y * row..y * row + self.width as usize * 16]);
            rgba.extend_from_slice(line);
        }
        Ok(Frame {
            width: self.width,
            height: self.height,
            rgba,
        })
    }

    pub fn hdr_view(&self) -> &wgpu::TextureView {
        &self.hdr_view
    }
}

impl LightGpu {
    fn zeroed_light() -> LightGpu {
        bytemuck::Zeroable::zeroed()
    }
}
