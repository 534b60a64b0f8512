//! Triangle meshes for the renderer: tessellated spheres and planes, and imported glTF.
//!
//! All meshes are in world space with counter-clockwise front faces seen from outside
//! (wgpu's default `FrontFace::Ccw`) and unit normals.

use std::f32::consts::{PI, TAU};

use glam::Vec3;

use super::{gltf_import, Scene, SceneError, ShadingMode, Shape};

/// One object's (or glTF primitive's) triangles at rest, world space, counter-clockwise front
/// faces.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    /// Vertex positions, world space.
    pub positions: Vec<Vec3>,
    /// Unit vertex normals, world space, one per position.
    pub normals: Vec<Vec3>,
    /// Triangle list, three indices per triangle.
    pub indices: Vec<u32>,
    /// Index into `Scene::materials`.
    pub material: usize,
    /// Index into `Scene::objects`.
    pub object: usize,
    /// An exact sphere (centre, radius): the triangles only bound it, and the forward pass
    /// intersects each pixel's ray with the sphere itself (shaders/forward.wgsl `fs_sphere`).
    pub sphere: Option<(Vec3, f32)>,
    /// Baked ambient occlusion: the cosine-weighted visibility of each vertex (one per
    /// position, src/bake/mod.rs); empty for an unoccluded mesh.
    pub occlusion: Vec<f32>,
    /// A plane's baked occlusion, as a grid over its square instead of on its vertices (a
    /// tessellation fine enough for a contact shadow cost 70 ms a frame on llvmpipe).
    pub occlusion_map: Option<OcclusionMap>,
    /// Baked light from the local scene (`local_light` with `occlusion = "baked"`): per vertex,
    /// the irradiance the neighbours add minus the environment's irradiance they block
    /// (src/bake/local_light.rs); empty where nothing is baked.
    pub local_light: Vec<Vec3>,
}

/// Baked occlusion over a square of side `size` centred at `center` with in-plane axes `u`, `v`
/// (those of the plane's mesh): `(cells + 1)²` values, row t = 0 … cells (along v), each row
/// s = 0 … cells (along u), value (s, t) at `center + size · ((s / cells − ½) u + (t / cells − ½) v)`.
#[derive(Debug, Clone, PartialEq)]
pub struct OcclusionMap {
    /// Cells a side (`occlusion_grid`).
    pub cells: u32,
    /// Visibility at the grid's points, row-major.
    pub values: Vec<f32>,
    /// The square's centre.
    pub center: Vec3,
    /// In-plane axes (unit).
    pub u: Vec3,
    /// In-plane axes (unit), u × v = the plane's normal.
    pub v: Vec3,
    /// The square's side.
    pub size: f32,
    /// Baked light from the local scene at the grid's points (as [`Mesh::local_light`]);
    /// empty where only the occlusion is baked.
    pub local_light: Vec<Vec3>,
}

impl Mesh {
    /// A mesh of triangles only: no exact sphere behind it, no occlusion baked yet.
    pub fn new(positions: Vec<Vec3>, normals: Vec<Vec3>, indices: Vec<u32>, material: usize, object: usize) -> Mesh {
        Mesh {
            positions,
            normals,
            indices,
            material,
            object,
            sphere: None,
            occlusion: vec![],
            occlusion_map: None,
            local_light: vec![],
        }
    }
}

impl OcclusionMap {
    /// The grid point (s, t) in world space.
    pub fn point(&self, s: u32, t: u32) -> Vec3 {
        let n = self.cells as f32;
        self.center + self.size * ((s as f32 / n - 0.5) * self.u + (t as f32 / n - 0.5) * self.v)
    }

    /// The baked visibility and local light at world point `p` (projected onto the square,
    /// clamped to it), bilinear between the grid points as the forward pass reads them; 1 and
    /// 0 where they are not baked.
    pub fn baked_at(&self, p: Vec3) -> (f32, Vec3) {
        let count = ((self.cells + 1) * (self.cells + 1)) as usize;
        let n = self.cells as f32;
        let s = (((p - self.center).dot(self.u) / self.size + 0.5).clamp(0.0, 1.0) * n).min(n);
        let t = (((p - self.center).dot(self.v) / self.size + 0.5).clamp(0.0, 1.0) * n).min(n);
        let (s0, t0) = ((s as u32).min(self.cells.saturating_sub(1)), (t as u32).min(self.cells.saturating_sub(1)));
        let (fs, ft) = (s - s0 as f32, t - t0 as f32);
        let k = |s: u32, t: u32| ((t * (self.cells + 1)) + s) as usize;
        let weights = [
            (s0, t0, (1.0 - fs) * (1.0 - ft)),
            (s0 + 1, t0, fs * (1.0 - ft)),
            (s0, t0 + 1, (1.0 - fs) * ft),
            (s0 + 1, t0 + 1, fs * ft),
        ];
        let vis = match self.values.len() == count {
            true => weights.iter().map(|&(s, t, w)| w * self.values[k(s, t)]).sum(),
            false => 1.0,
        };
        let light = match self.local_light.len() == count {
            true => weights.iter().map(|&(s, t, w)| w * self.local_light[k(s, t)]).sum(),
            false => Vec3::ZERO,
        };
        (vis, light)
    }
}

/// The in-plane axes (u, v) of a plane with unit `normal`, u × v = normal: counter-clockwise in
/// (u, v) is counter-clockwise seen from the side the normal points to.
pub fn plane_axes(normal: Vec3) -> (Vec3, Vec3) {
    let helper = if normal.y.abs() < 0.99 { Vec3::Y } else { Vec3::Z };
    let u = helper.cross(normal).normalize();
    (u, normal.cross(u))
}

/// Tessellates every object. glTF materials that no override replaces are appended to
/// `scene.materials` (named `<object name or file stem>/<glTF material name>`).
pub fn build_meshes(scene: &mut Scene) -> Result<Vec<Mesh>, SceneError> {
    build_meshes_reporting(scene).map(|(meshes, _)| meshes)
}

/// [`build_meshes`], and one line per glTF file that has something it does not draw.
pub fn build_meshes_reporting(scene: &mut Scene) -> Result<(Vec<Mesh>, Vec<String>), SceneError> {
    let mut warnings = Vec::new();
    let mut meshes: Vec<Mesh> = Vec::new();
    // what the shapes leave of the scene's triangle budget (the parser checked the shapes')
    let shapes: u64 = scene
        .objects
        .iter()
        .map(|o| match o.shape {
            Shape::Sphere { segments, rings, .. } => crate::limits::sphere_triangles(segments, rings),
            Shape::Plane { subdivisions, .. } => crate::limits::plane_triangles(subdivisions),
            _ => 0,
        })
        .sum();
    let mut budget = crate::limits::MAX_SCENE_TRIANGLES.saturating_sub(shapes);
    for (object, o) in scene.objects.iter().enumerate() {
        // The parser guarantees a material for spheres and planes; a hand-built Scene may not.
        let material = || {
            o.material.ok_or_else(|| SceneError::Mesh {
                path: scene.source_path.clone(),
                message: format!("objects[{object}]: has no material"),
            })
        };
        match &o.shape {
            Shape::Sphere { .. } => meshes.push(sphere_mesh(scene, object, material()?)),
            &Shape::Plane { center, normal, size, subdivisions } => {
                let (positions, normals, indices) = plane(center, normal, size, subdivisions);
                meshes.push(Mesh::new(positions, normals, indices, material()?, object));
            }
            Shape::Gltf { path, transform, material_override, material_overrides, .. } => {
                let prefix = o.import_prefix().expect("a glTF object");
                let imported = gltf_import::GltfImport {
                    path,
                    transform: *transform,
                    material_override: *material_override,
                    material_overrides,
                    name_prefix: &prefix,
                    object,
                    max_triangles: budget,
                };
                let (added, warning) = imported.run(&mut scene.materials)?;
                warnings.extend(warning);
                budget = budget.saturating_sub(added.iter().map(|m| m.indices.len() as u64 / 3).sum());
                meshes.extend(added);
            }
        }
    }
    Ok((meshes, warnings))
}

/// The mesh of sphere object `object` with material `material`: its UV mesh, pushed out to
/// bound the sphere when it is drawn exactly (`exact` and Phong shading — flat and Gouraud
/// shading are about the mesh: they keep it).
pub fn sphere_mesh(scene: &Scene, object: usize, material: usize) -> Mesh {
    let Shape::Sphere { center, radius, segments, rings, exact } = scene.objects[object].shape else {
        panic!("objects[{object}] is not a sphere");
    };
    let (mut positions, normals, indices) = sphere(center, radius, segments, rings);
    let exact = exact && scene.materials.get(material).is_some_and(|m| m.shading == ShadingMode::Phong);
    if exact {
        circumscribe(&mut positions, &indices, center, radius);
    }
    Mesh { sphere: exact.then_some((center, radius)), ..Mesh::new(positions, normals, indices, material, object) }
}

/// UV sphere, +Y at the poles. Vertex 0 is the north pole, then `rings − 1` latitude circles of
/// `segments` vertices (the seam vertex is shared, so the mesh is closed), then the south pole.
/// The poles are triangle fans, so no triangle is degenerate:
/// `segments · (2·rings − 2)` triangles in all.
fn sphere(center: Vec3, radius: f32, segments: u32, rings: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let mut normals = vec![Vec3::Y];
    for i in 1..rings {
        let theta = PI * i as f32 / rings as f32;
        for j in 0..segments {
            let phi = TAU * j as f32 / segments as f32;
            normals.push(Vec3::new(theta.sin() * phi.sin(), theta.cos(), theta.sin() * phi.cos()));
        }
    }
    normals.push(-Vec3::Y);
    let positions = normals.iter().map(|&n| center + radius * n).collect();

    // Vertex j (wrapping) of latitude circle i (1 ..= rings − 1).
    let at = |i: u32, j: u32| 1 + (i - 1) * segments + j % segments;
    let south = 1 + (rings - 1) * segments;
    let mut indices = Vec::with_capacity((segments * (2 * rings - 2) * 3) as usize);
    for j in 0..segments {
        // φ grows counter-clockwise seen from +Y, so (pole, j, j + 1) faces outwards.
        indices.extend([0, at(1, j), at(1, j + 1)]);
        for i in 1..rings - 1 {
            let (a0, a1, b0, b1) = (at(i, j), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1));
            indices.extend([a0, b0, b1, a0, b1, a1]);
        }
        indices.extend([south, at(rings - 1, j + 1), at(rings - 1, j)]);
    }
    (positions, normals, indices)
}

/// Push a sphere's vertices out from `center` until no triangle cuts into the sphere of
/// `radius`: every point of a triangle is at least as far from the centre as its plane, so
/// scaling by radius / (nearest plane distance) makes the mesh bound the sphere, and a ray that
/// hits the sphere always crosses the mesh first.
fn circumscribe(positions: &mut [Vec3], indices: &[u32], center: Vec3, radius: f32) {
    let mut nearest = radius;
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|i| positions[t[i] as usize] - center);
        let n = (b - a).cross(c - a);
        if n.length_squared() > 0.0 {
            nearest = nearest.min(n.normalize().dot(a).abs());
        }
    }
    // 0.1 % more for rounding, so the silhouette is never clipped by the mesh
    let scale = 1.001 * radius / nearest.max(1e-3 * radius);
    for p in positions {
        *p = center + (*p - center) * scale;
    }
}

/// Square of edge `size` centred on `center`, perpendicular to the unit `normal`, as an
/// `n × n` grid of quads.
fn plane(center: Vec3, normal: Vec3, size: f32, n: u32) -> (Vec<Vec3>, Vec<Vec3>, Vec<u32>) {
    let (u, v) = plane_axes(normal);
    let mut positions = Vec::with_capacity(((n + 1) * (n + 1)) as usize);
    for row in 0..=n {
        for col in 0..=n {
            let (s, t) = (col as f32 / n as f32 - 0.5, row as f32 / n as f32 - 0.5);
            positions.push(center + size * (s * u + t * v));
        }
    }
    let at = |row: u32, col: u32| row * (n + 1) + col;
    let mut indices = Vec::with_capacity((n * n * 6) as usize);
    for row in 0..n {
        for col in 0..n {
            let (a, b, c, d) = (at(row, col), at(row, col + 1), at(row + 1, col + 1), at(row + 1, col));
            indices.extend([a, b, c, a, c, d]);
        }
    }
    let normals = vec![normal; positions.len()];
    (positions, normals, indices)
}

/// Checks shared by the mesh tests here and in `gltf_import`.
#[cfg(test)]
pub(super) mod checks {
    use super::*;

    pub fn triangles(m: &Mesh) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        m.indices.as_chunks::<3>().0.iter().map(|t| t.map(|i| m.positions[i as usize]))
    }

    /// Unit normals, one per vertex, in-range indices, every triangle non-degenerate and facing
    /// the side its vertex normals point to.
    pub fn well_formed(m: &Mesh) {
        assert_eq!(m.positions.len(), m.normals.len());
        assert_eq!(m.indices.len() % 3, 0);
        assert!(m.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-4));
        for t in m.indices.as_chunks::<3>().0 {
            let [a, b, c] = t.map(|i| m.positions[i as usize]);
            let face = (b - a).cross(c - a);
            assert!(face.length() > 0.0, "degenerate triangle {t:?}");
            let mean_normal: Vec3 = t.iter().map(|&i| m.normals[i as usize]).sum();
            assert!(face.dot(mean_normal) > 0.0, "triangle {t:?} is clockwise seen from its normal");
        }
    }

    pub fn area(m: &Mesh) -> f32 {
        triangles(m).map(|[a, b, c]| 0.5 * (b - a).cross(c - a).length()).sum()
    }
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;
    use std::path::Path;

    use super::checks::*;
    use super::*;

    fn mesh((positions, normals, indices): (Vec<Vec3>, Vec<Vec3>, Vec<u32>)) -> Mesh {
        Mesh {
            positions,
            normals,
            indices,
            material: 0,
            object: 0,
            sphere: None,
            occlusion: vec![],
            occlusion_map: None,
            local_light: vec![],
        }
    }

    /// The bounding mesh of an exact sphere contains the sphere: every triangle's plane is at
    /// least `radius` from the centre (so a ray that hits the sphere crosses the mesh first), and
    /// by no more than needed (the mesh hugs the sphere within its tessellation error).
    #[test]
    fn circumscribed_sphere_mesh_bounds_the_sphere() {
        for (segments, rings) in [(64, 32), (3, 2), (7, 5), (12, 8)] {
            let (center, r) = (Vec3::new(1.0, -2.0, 0.5), 1.5);
            let (mut positions, normals, indices) = sphere(center, r, segments, rings);
            circumscribe(&mut positions, &indices, center, r);
            let m = mesh((positions, normals, indices));
            well_formed(&m);
            let mut nearest = f32::INFINITY;
            for [a, b, c] in triangles(&m) {
                let n = (b - a).cross(c - a).normalize();
                nearest = nearest.min(n.dot(a - center));
            }
            assert!(nearest >= r, "({segments}, {rings}): a triangle plane is {nearest} < {r} from the centre");
            assert!(nearest < r * 1.002, "({segments}, {rings}): bound too loose ({nearest})");
        }
    }

    #[test]
    fn sphere_is_round_outward_ccw_and_closed() {
        for (segments, rings) in [(64, 32), (3, 2), (7, 5)] {
            let center = Vec3::new(1.0, -2.0, 0.5);
            let r = 1.5;
            let m = mesh(sphere(center, r, segments, rings));
            well_formed(&m);
            assert_eq!(m.indices.len() / 3, (segments * (2 * rings - 2)) as usize);
            for (p, n) in m.positions.iter().zip(&m.normals) {
                assert!(((*p - center).length() - r).abs() < 1e-5);
                assert!((*n - (*p - center) / r).length() < 1e-5, "normal not radial");
            }
            // Counter-clockwise seen from outside: the face normal points away from the centre.
            for [a, b, c] in triangles(&m) {
                assert!((b - a).cross(c - a).dot((a + b + c) / 3.0 - center) > 0.0);
            }
            // Closed: every directed edge appears once and its reverse once.
            let mut edges = HashMap::new();
            for t in m.indices.chunks_exact(3) {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    *edges.entry((a, b)).or_insert(0) += 1;
                }
            }
            assert!(edges.iter().all(|(&(a, b), &n)| n == 1 && edges.get(&(b, a)) == Some(&1)));
        }
    }

    #[test]
    fn plane_faces_its_normal_with_the_right_area() {
        for (normal, n) in [(Vec3::Y, 1), (Vec3::new(1.0, 2.0, -0.5).normalize(), 3), (-Vec3::Z, 2)] {
            let center = Vec3::new(0.5, -1.0, 2.0);
            let m = mesh(plane(center, normal, 4.0, n));
            well_formed(&m);
            assert_eq!(m.indices.len() / 3, (2 * n * n) as usize);
            assert!(m.normals.iter().all(|&x| x == normal));
            for [a, b, c] in triangles(&m) {
                let face = (b - a).cross(c - a).normalize();
                assert!(face.dot(normal) > 0.9999);
            }
            assert!((area(&m) - 16.0).abs() < 1e-3);
            for p in &m.positions {
                let d = *p - center;
                assert!(d.dot(normal).abs() < 1e-5, "off the plane");
                assert!(d.length() <= 2.0 * 2f32.sqrt() + 1e-4, "outside the square");
            }
            let corner_distance = m.positions.iter().map(|p| (*p - center).length()).fold(0.0, f32::max);
            assert!((corner_distance - 2.0 * 2f32.sqrt()).abs() < 1e-4);
        }
    }

    #[test]
    fn build_meshes_tags_objects_and_materials() {
        let text = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n\
                    [[materials]]\nname = \"a\"\n[[materials]]\nname = \"b\"\n\
                    [[objects]]\nshape = \"plane\"\nnormal = [0, 1, 0]\nsize = 2\nmaterial = \"b\"\n\
                    [[objects]]\nshape = \"sphere\"\nradius = 1\nsegments = 8\nrings = 4\nmaterial = \"a\"\n";
        let mut scene = crate::scene::parse_scene(text, Path::new("a.toml")).unwrap();
        let meshes = build_meshes(&mut scene).unwrap();
        assert_eq!(meshes.len(), 2);
        assert_eq!((meshes[0].object, meshes[0].material, meshes[0].indices.len()), (0, 1, 6));
        assert_eq!((meshes[1].object, meshes[1].material, meshes[1].indices.len()), (1, 0, 8 * 6 * 3));
        assert_eq!(scene.materials.len(), 2, "no materials appended");
    }
}
