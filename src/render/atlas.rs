//! The planes' baked occlusion and local-light grids, packed into one texture for the forward
//! pass (group 1 of shaders/forward.wgsl), and where a plane's vertex reads its grid.

use crate::scene::Mesh;
use glam::Vec3;

/// The planes' baked grids side by side in one texture (`width` × `height`, texel (ΔE r, g, b,
/// visibility); a single (0, 0, 0, 1) texel without any): (cells + 1) texels a side each, a
/// texel a grid point.
pub struct OcclusionAtlas {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[f32; 4]>,
}

impl OcclusionAtlas {
    pub(super) fn new(meshes: &[Mesh]) -> (OcclusionAtlas, Vec<Option<u32>>) {
        let maps: Vec<_> = meshes.iter().filter_map(|m| m.occlusion_map.as_ref()).collect();
        let side = maps.iter().map(|g| g.cells + 1).max().unwrap_or(1);
        let (width, height) = ((maps.len() as u32 * side).max(1), side);
        let mut texels = vec![[0.0, 0.0, 0.0, 1.0]; (width * height) as usize];
        let mut column = Vec::with_capacity(meshes.len());
        let mut k = 0;
        for m in meshes {
            column.push(m.occlusion_map.as_ref().map(|g| {
                let x0 = k * side;
                k += 1;
                for t in 0..=g.cells {
                    for s in 0..=g.cells {
                        let k = (t * (g.cells + 1) + s) as usize;
                        let light = g.local_light.get(k).copied().unwrap_or(Vec3::ZERO);
                        texels[(t * width + x0 + s) as usize] = [light.x, light.y, light.z, g.values[k]];
                    }
                }
                x0
            }));
        }
        (OcclusionAtlas { width, height, texels }, column)
    }

    /// Where the grid starting at column `x0` is read for world point `p`: grid point (s, t) at
    /// its texel's centre, so bilinear filtering interpolates between grid points as the
    /// triangles of a tessellated plane would.
    pub(super) fn uv(&self, map: &crate::scene::OcclusionMap, x0: u32, p: Vec3) -> [f32; 2] {
        let n = map.cells as f32;
        let s = ((p - map.center).dot(map.u) / map.size + 0.5).clamp(0.0, 1.0);
        let t = ((p - map.center).dot(map.v) / map.size + 0.5).clamp(0.0, 1.0);
        [(x0 as f32 + s * n + 0.5) / self.width as f32, (t * n + 0.5) / self.height as f32]
    }
}
