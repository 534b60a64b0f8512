//! Scene meshes → GPU vertices and the draw list. Smooth meshes keep their indices; flat-shaded
//! meshes are split per triangle so each corner carries the face normal and the face centroid
//! (where flat shading evaluates the lighting once per face).

use super::atlas::OcclusionAtlas;
use super::pipelines::{ForwardVariant, PipelineKey};
use crate::scene::{LightingModel, Mesh, Scene, ShadingMode};
use glam::Vec3;
use wgpu::util::DeviceExt;

/// One vertex of the shared vertex buffer (three `Float32x3` attributes, locations 0–2, the
/// baked occlusion, `Float32` at location 3, where a plane's occlusion map is read,
/// `Float32x2` at location 4, the baked local light, `Float32x3` at location 5, and what
/// textured surfaces read: both UV sets, the tangent and COLOR_0, locations 6–8).
#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    /// Rest position, world space.
    pub position: [f32; 3],
    /// Unit normal, world space (the face normal for flat shading).
    pub normal: [f32; 3],
    /// Where lighting is evaluated: the position itself, or the face centroid for flat shading.
    pub shade_pos: [f32; 3],
    /// Cosine-weighted visibility of the environment (baked ambient occlusion; 1 = none).
    pub occlusion: f32,
    /// Texture coordinates in the occlusion atlas (a plane's baked grid); negative: none.
    pub occlusion_uv: [f32; 2],
    /// Baked light from the local scene, ΔE added to the irradiance (0 = none).
    pub local_light: [f32; 3],
    /// TEXCOORD_0 (xy) and TEXCOORD_1 (zw); 0 where absent.
    pub uv: [f32; 4],
    /// Unit tangent (xyz, world space) and the bitangent's sign (w); 0 where absent.
    pub tangent: [f32; 4],
    /// COLOR_0 (linear RGBA); white where absent.
    pub color: [f32; 4],
}

impl GpuVertex {
    /// The vertex buffer layout of the forward and capture pipelines.
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        const ATTRS: [wgpu::VertexAttribute; 9] = wgpu::vertex_attr_array![
            0 => Float32x3, 1 => Float32x3, 2 => Float32x3, 3 => Float32, 4 => Float32x2, 5 => Float32x3,
            6 => Float32x4, 7 => Float32x4, 8 => Float32x4
        ];
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &ATTRS,
        }
    }
}

/// One mesh's range in the shared index and vertex buffers (a `draw_indexed` call).
#[derive(Clone, Copy, Debug)]
pub struct MeshBatch {
    /// First index in the index buffer.
    pub first_index: u32,
    /// Number of indices (three per triangle).
    pub index_count: u32,
    /// Added to every index: the mesh's first vertex in the vertex buffer.
    pub base_vertex: i32,
}

pub fn append(mesh: &Mesh, flat: bool, vertices: &mut Vec<GpuVertex>, indices: &mut Vec<u32>) -> MeshBatch {
    let base_vertex = vertices.len() as i32;
    let first_index = indices.len() as u32;
    if flat {
        for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
            let p = [0, 1, 2].map(|i| mesh.positions[tri[i] as usize]);
            let smooth = mesh.normals[tri[0] as usize] + mesh.normals[tri[1] as usize] + mesh.normals[tri[2] as usize];
            let mut n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            if n.dot(smooth) < 0.0 {
                n = -n; // keep the face normal on the side the mesh's normals point to
            }
            if n == Vec3::ZERO {
                n = smooth.normalize_or_zero();
            }
            let centroid = (p[0] + p[1] + p[2]) / 3.0;
            // lit once at the centroid: the mean of the corners' occlusion and local light
            let occlusion = tri.iter().map(|&v| occlusion_of(mesh, v as usize)).sum::<f32>() / 3.0;
            let local_light = (tri.iter().map(|&v| local_light_of(mesh, v as usize)).sum::<Vec3>() / 3.0).to_array();
            for (i, q) in p.iter().enumerate() {
                let (uv, tangent, color) = surface_of(mesh, tri[i] as usize);
                vertices.push(GpuVertex {
                    position: q.to_array(),
                    normal: n.to_array(),
                    shade_pos: centroid.to_array(),
                    occlusion,
                    occlusion_uv: [-1.0, -1.0],
                    local_light,
                    uv,
                    tangent,
                    color,
                });
                indices.push((3 * k + i) as u32);
            }
        }
    } else {
        for (i, (p, n)) in mesh.positions.iter().zip(&mesh.normals).enumerate() {
            let (position, normal, occlusion) = (p.to_array(), n.to_array(), occlusion_of(mesh, i));
            let local_light = local_light_of(mesh, i).to_array();
            let (uv, tangent, color) = surface_of(mesh, i);
            vertices.push(GpuVertex {
                position,
                normal,
                shade_pos: position,
                occlusion,
                occlusion_uv: [-1.0, -1.0],
                local_light,
                uv,
                tangent,
                color,
            });
        }
        indices.extend_from_slice(&mesh.indices);
    }
    MeshBatch { first_index, index_count: indices.len() as u32 - first_index, base_vertex }
}

/// Vertex `i`'s UV sets, tangent and colour (zeros, and white, where the mesh has none).
fn surface_of(mesh: &Mesh, i: usize) -> ([f32; 4], [f32; 4], [f32; 4]) {
    let uv = |s: usize| mesh.uvs[s].get(i).copied().unwrap_or_default();
    let (a, b) = (uv(0), uv(1));
    let tangent = mesh.tangents.get(i).copied().unwrap_or_default().to_array();
    let color = mesh.colors.get(i).copied().unwrap_or(glam::Vec4::ONE).to_array();
    ([a.x, a.y, b.x, b.y], tangent, color)
}

/// Vertex `i`'s baked visibility (1 without a bake).
fn occlusion_of(mesh: &Mesh, i: usize) -> f32 {
    mesh.occlusion.get(i).copied().unwrap_or(1.0)
}

/// Vertex `i`'s baked local light ΔE (0 without a bake).
fn local_light_of(mesh: &Mesh, i: usize) -> Vec3 {
    mesh.local_light.get(i).copied().unwrap_or(Vec3::ZERO)
}

pub struct Draw {
    pub object: usize,
    pub material: usize,
    pub pipeline: PipelineKey,
    pub batch: MeshBatch,
    /// Exact sphere (rest centre, radius) drawn by ray casting on the bounding mesh.
    pub sphere: Option<(Vec3, f32)>,
    /// A plane's square (its border drawn by its analytic coverage at one sample a pixel).
    pub plane: Option<crate::scene::PlaneSquare>,
    /// Its surface's bind group (src/render/surfaces.rs; 0: untextured).
    pub surface: usize,
    /// The mean of its vertices in the rest pose: where blended draws are sorted from.
    pub centre: Vec3,
    /// What capture faces draw: a sphere's coarser tessellation over the same vertices
    /// (`scene::sphere_lod_indices`), else `batch`.
    pub capture_batch: MeshBatch,
}

/// The scene's geometry: one vertex and one index buffer for the whole scene (rest pose), and
/// one draw a mesh.
pub struct SceneGeometry {
    pub draws: Vec<Draw>,
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    /// The planes' baked occlusion grids (docs/occlusion.md).
    pub atlas: OcclusionAtlas,
}

impl SceneGeometry {
    pub fn new(device: &wgpu::Device, scene: &Scene, meshes: &[Mesh]) -> SceneGeometry {
        let mut all_vertices = Vec::new();
        let mut all_indices = Vec::new();
        let mut draws = Vec::new();
        let (atlas, columns) = OcclusionAtlas::new(meshes);
        for (m, column) in meshes.iter().zip(columns) {
            let mat = &scene.materials[m.material];
            let flat = matches!(mat.shading, ShadingMode::Flat);
            let first = all_vertices.len();
            let batch = append(m, flat, &mut all_vertices, &mut all_indices);
            let capture_batch = match scene.objects[m.object].shape {
                crate::scene::Shape::Sphere { segments, rings, .. } if !flat => {
                    let (ks, kr) = crate::scene::sphere_lod_strides(segments, rings);
                    let lod = crate::scene::sphere_lod_indices(segments, rings, ks, kr);
                    let first_index = all_indices.len() as u32;
                    all_indices.extend_from_slice(&lod);
                    MeshBatch { first_index, index_count: lod.len() as u32, base_vertex: batch.base_vertex }
                }
                _ => batch,
            };
            if let (Some(x0), Some(map)) = (column, &m.occlusion_map) {
                for v in &mut all_vertices[first..] {
                    v.occlusion_uv = atlas.uv(map, x0, Vec3::from(v.position));
                }
            }
            // per-pixel shading of a mirror-like material: the pipeline with the cube lookup (the
            // glossy cube's for a glossy one)
            // (a `pbr` material reads its environment itself: shade_pbr)
            let mirror = mat.reflectivity > 0.0 && !mat.pbr();
            let variant = match (mat.shading, m.sphere.is_some(), mirror, mat.glossy()) {
                (ShadingMode::Flat, ..) => ForwardVariant::Flat,
                (ShadingMode::Gouraud, ..) => ForwardVariant::Gouraud,
                (ShadingMode::Phong, true, false, _) => ForwardVariant::Sphere,
                (ShadingMode::Phong, true, true, false) => ForwardVariant::SphereMirror,
                (ShadingMode::Phong, true, true, true) => ForwardVariant::SphereGlossy,
                (ShadingMode::Phong, false, false, _) => ForwardVariant::Phong,
                (ShadingMode::Phong, false, true, false) => ForwardVariant::PhongMirror,
                (ShadingMode::Phong, false, true, true) => ForwardVariant::PhongGlossy,
            };
            // without lights the reflection model is never evaluated: one pipeline serves all
            // (`pbr` shades the environment by the same model)
            let lighting = if scene.lights.is_empty() && !mat.pbr() { LightingModel::Lambert } else { mat.lighting };
            let surface = m.surface.as_deref();
            let pipeline = PipelineKey {
                variant,
                lighting,
                plane: m.plane.is_some() && variant.is_phong(),
                double_sided: surface.is_some_and(|s| s.double_sided),
                blend: surface.is_some_and(|s| s.alpha == crate::scene::textures::AlphaMode::Blend),
                mask: surface.is_some_and(|s| matches!(s.alpha, crate::scene::textures::AlphaMode::Mask(_))),
                textures: surface.map_or(0, crate::render::surfaces::texture_bits),
            };
            let centre = m.positions.iter().sum::<Vec3>() / m.positions.len().max(1) as f32;
            draws.push(Draw {
                object: m.object,
                material: m.material,
                pipeline,
                batch,
                sphere: m.sphere,
                plane: m.plane.filter(|_| variant.is_phong()),
                surface: 0,
                centre,
                capture_batch,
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
        SceneGeometry { draws, vertices, indices, atlas }
    }

    /// Exact (ray-cast) spheres among the draws.
    pub fn exact_spheres(&self) -> usize {
        self.draws.iter().filter(|d| d.sphere.is_some()).count()
    }
}
