//! Tangents for normal maps where the file has none: MikkTSpace (the `bevy_mikktspace` crate, a
//! safe Rust port of the reference algorithm that Blender and the glTF sample viewer bake normal maps against), over
//! the texture-coordinate set the normal map reads. Computed per corner; a vertex shared by
//! corners of different tangents keeps the last (the files that need more split their UV seams).

use super::Mesh;
use glam::{Vec2, Vec3, Vec4};

struct Geometry<'a> {
    mesh: &'a Mesh,
    uv: &'a [Vec2],
    tangents: Vec<Vec4>,
}

impl mikktspace::Geometry for Geometry<'_> {
    fn num_faces(&self) -> usize {
        self.mesh.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.positions[self.mesh.indices[3 * face + vert] as usize].to_array()
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.mesh.normals[self.mesh.indices[3 * face + vert] as usize].to_array()
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        self.uv[self.mesh.indices[3 * face + vert] as usize].to_array()
    }
    fn set_tangent(&mut self, tangent: Option<mikktspace::TangentSpace>, face: usize, vert: usize) {
        if let Some(t) = tangent {
            self.tangents[self.mesh.indices[3 * face + vert] as usize] = Vec4::from(t.tangent_encoded());
        }
    }
}

/// Unit tangents (w the bitangent's sign) for every vertex of `mesh`, from its UV set `set`;
/// without that set, or where the algorithm gives up, any unit vector perpendicular to the normal.
pub fn mikktspace(mesh: &Mesh, set: u32) -> Vec<Vec4> {
    let fallback = |n: Vec3| n.any_orthonormal_vector().extend(1.0);
    let uv = &mesh.uvs[set as usize];
    if uv.len() != mesh.positions.len() {
        return mesh.normals.iter().map(|&n| fallback(n)).collect();
    }
    let mut g = Geometry { mesh, uv, tangents: vec![Vec4::ZERO; mesh.positions.len()] };
    let ok = mikktspace::generate_tangents(&mut g).is_ok();
    g.tangents
        .iter()
        .zip(&mesh.normals)
        .map(|(t, &n)| {
            let xyz = t.truncate();
            if ok && xyz.is_finite() && xyz.length_squared() > 1e-12 {
                xyz.normalize().extend(if t.w < 0.0 { -1.0 } else { 1.0 })
            } else {
                fallback(n)
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quad in the xy plane facing +z with u along +x and v along −y (glTF's v runs down the
    /// image): the tangent is +x, and the bitangent n × t · w = +y · w follows the direction
    /// the UVs' v grows in, so w = −1.
    #[test]
    fn a_quad_gets_its_u_direction() {
        let p = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
        ];
        let mut m = Mesh::new(p, vec![Vec3::Z; 4], vec![0, 1, 2, 0, 2, 3], 0, 0);
        m.uvs[0] = vec![Vec2::new(0.0, 1.0), Vec2::new(1.0, 1.0), Vec2::new(1.0, 0.0), Vec2::new(0.0, 0.0)];
        for t in mikktspace(&m, 0) {
            assert!((t.truncate() - Vec3::X).length() < 1e-5, "{t}");
            assert_eq!(t.w, -1.0);
        }
        // without UVs: still unit and perpendicular to the normal
        for t in mikktspace(&m, 1) {
            assert!((t.truncate().length() - 1.0).abs() < 1e-5 && t.truncate().dot(Vec3::Z).abs() < 1e-5);
        }
    }
}
