//! Scene meshes → GPU vertices. Smooth meshes keep their indices; flat-shaded meshes are split
//! per triangle so each corner carries the face normal and the face centroid (where flat shading
//! evaluates the lighting once per face).

use crate::scene::Mesh;
use glam::Vec3;

#[repr(C)]
#[derive(Clone, Copy, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub shade_pos: [f32; 3],
}

impl GpuVertex {
    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        const ATTRS: [wgpu::VertexAttribute; 3] =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<GpuVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &ATTRS,
        }
    }
}

#[derive(Clone, Copy, Debug)]
pub struct MeshBatch {
    pub first_index: u32,
    pub index_count: u32,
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
            for (i, q) in p.iter().enumerate() {
                vertices.push(GpuVertex {
                    position: q.to_array(),
                    normal: n.to_array(),
                    shade_pos: centroid.to_array(),
                });
                indices.push((3 * k + i) as u32);
            }
        }
    } else {
        for (p, n) in mesh.positions.iter().zip(&mesh.normals) {
            vertices.push(GpuVertex { position: p.to_array(), normal: n.to_array(), shade_pos: p.to_array() });
        }
        indices.extend_from_slice(&mesh.indices);
    }
    MeshBatch { first_index, index_count: indices.len() as u32 - first_index, base_vertex }
}
