//! Silhouettes of meshes by their analytic coverage (`[render] mesh_coverage`,
//! shaders/silhouette.wgsl; docs/antialiasing.md, "Silhouettes of meshes"): geometric
//! post-process anti-aliasing (Persson 2011, "GPAA").
//!
//! At load each opaque mesh's edges are found with the faces on either side. Each frame the
//! edges between a face turned towards the camera and one turned away (or with no face beyond,
//! a boundary) are the silhouette. The camera renders one sample a pixel into `input`; the frame
//! is that image, and then each silhouette edge is drawn as a thin quad that depth-tests against
//! the camera's depth. A pixel it covers knows its centre's signed distance to the edge, so the
//! fraction of its box the front face covers, and mixes its own colour with its neighbour's
//! across the edge by that fraction. [`box_coverage`] is the coverage's CPU twin.

use glam::{Mat4, Vec2, Vec3};
use std::collections::HashMap;

use crate::gpu::PassTimer;

/// One edge of a mesh at rest: its ends and, for each face beside it, the face's normal
/// (unnormalised, by its winding) and its third vertex.
#[derive(Clone, Copy, Debug)]
struct Edge {
    a: Vec3,
    b: Vec3,
    faces: [(Vec3, Vec3); 2],
    /// A boundary edge has one face.
    boundary: bool,
    /// Its two faces meet at more than [`CREASE_DEG`]: where both face the eye, the edge is a
    /// crease whose two sides shade apart.
    crease: bool,
    /// Every edge of its connected part of the mesh has two faces: a closed surface, whose
    /// silhouette edges that fold towards the eye are hidden (see `silhouette`).
    closed: bool,
}

/// The angle between two faces' normals from which their edge is a crease that the pass draws
/// where both face the eye.
pub const CREASE_DEG: f32 = 40.0;

/// The edges of one draw.
pub struct MeshEdges {
    /// The object whose transform moves the mesh.
    pub object: usize,
    edges: Vec<Edge>,
    /// Both sides of every face are drawn: only the boundary is a silhouette.
    double_sided: bool,
}

/// A silhouette edge as the pass draws it, world space: the edge a–b and the third vertex c of
/// the face towards the camera (which side of the edge is the mesh).
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct EdgeInstance {
    /// One end (w = 1).
    pub a: [f32; 4],
    /// The other end.
    pub b: [f32; 4],
    /// The front face's third vertex.
    pub c: [f32; 4],
}

impl MeshEdges {
    /// The edges of a triangle list over `positions`, vertices welded by position (a file
    /// splits them at UV and normal seams, which are not edges of the surface). An edge shared
    /// by more than two faces, and a degenerate face, are left out.
    pub fn new(object: usize, positions: &[Vec3], indices: &[u32], double_sided: bool) -> MeshEdges {
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let id: Vec<u32> = positions
            .iter()
            .map(|p| {
                let n = weld.len() as u32;
                *weld.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert(n)
            })
            .collect();
        // (lower id, higher id) → (the faces' normal and third vertex, how many faces)
        let mut by_edge: HashMap<(u32, u32), (Vec3, Vec3, [(Vec3, Vec3); 2], u32)> = HashMap::new();
        for t in indices.chunks_exact(3) {
            let v = [t[0] as usize, t[1] as usize, t[2] as usize];
            if v.iter().any(|&i| i >= positions.len()) {
                continue;
            }
            let p = [positions[v[0]], positions[v[1]], positions[v[2]]];
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            if !(n.length_squared() > 0.0) || id[v[0]] == id[v[1]] || id[v[1]] == id[v[2]] || id[v[0]] == id[v[2]] {
                continue;
            }
            for k in 0..3 {
                let (i, j, o) = (v[k], v[(k + 1) % 3], v[(k + 2) % 3]);
                let key = (id[i].min(id[j]), id[i].max(id[j]));
                let e = by_edge.entry(key).or_insert((positions[i], positions[j], [(Vec3::ZERO, Vec3::ZERO); 2], 0));
                if e.3 < 2 {
                    e.2[e.3 as usize] = (n, positions[o]);
                }
                e.3 += 1;
            }
        }
        // the mesh's connected parts (union-find over the welded vertices); a part is open if
        // any of its edges has one face or more than two
        let mut parent: Vec<u32> = (0..weld.len() as u32).collect();
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                parent[i as usize] = parent[parent[i as usize] as usize];
                i = parent[i as usize];
            }
            i
        }
        for &(i, j) in by_edge.keys() {
            let (ri, rj) = (root(&mut parent, i), root(&mut parent, j));
            parent[ri.max(rj) as usize] = ri.min(rj);
        }
        let mut open = vec![false; weld.len()];
        for (&(i, _), e) in &by_edge {
            if e.3 != 2 {
                let r = root(&mut parent, i);
                open[r as usize] = true;
            }
        }
        let mut edges: Vec<(&(u32, u32), Edge)> = by_edge
            .iter()
            .filter(|(_, e)| e.3 <= 2)
            .map(|(k, &(a, b, faces, count))| {
                let crease =
                    count == 2 && faces[0].0.normalize().dot(faces[1].0.normalize()) < CREASE_DEG.to_radians().cos();
                let closed = !open[root(&mut parent, k.0) as usize];
                (k, Edge { a, b, faces, boundary: count == 1, crease, closed })
            })
            .collect();
        // the hash map's order is not the same every run: the draw order of overlapping quads is
        edges.sort_by_key(|(k, _)| **k);
        MeshEdges { object, edges: edges.into_iter().map(|(_, e)| e).collect(), double_sided }
    }

    /// How many edges the mesh has (an upper bound on its silhouette's).
    pub fn len(&self) -> usize {
        self.edges.len()
    }

    /// Whether the mesh has no edge.
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    /// Append the silhouette seen from `eye` (a point; for an orthographic camera, the
    /// direction towards the viewer with `ortho`) of the mesh moved by `model`.
    pub fn silhouette(&self, model: Mat4, eye: Vec3, ortho: bool, out: &mut Vec<EdgeInstance>) {
        // in the rest pose, where the winding gives the outward normals (a mirroring transform
        // turns the world's winding over, not which side of a face the eye is on)
        let inverse = model.inverse();
        let (eye_rest, towards) = if ortho {
            (Vec3::ZERO, inverse.transform_vector3(eye))
        } else {
            (inverse.transform_point3(eye), Vec3::ZERO)
        };
        let facing = |n: Vec3, p: Vec3| n.dot(if ortho { towards } else { eye_rest - p }) > 0.0;
        let world = |p: Vec3| {
            let w = model.transform_point3(p);
            [w.x, w.y, w.z, 1.0]
        };
        for e in &self.edges {
            let f0 = facing(e.faces[0].0, e.a);
            let front = if e.boundary {
                // an open surface's border is a silhouette from either side
                Some(e.faces[0].1)
            } else if self.double_sided {
                None
            } else {
                let f1 = facing(e.faces[1].0, e.a);
                // (front face, back face)
                let pair = match (f0, f1) {
                    (true, false) => Some((e.faces[0], e.faces[1])),
                    (false, true) => Some((e.faces[1], e.faces[0])),
                    // a crease seen from the front: face 0's side is the "inside", and its
                    // own third vertex stands for the far one (in its plane: never culled)
                    (true, true) if e.crease => Some((e.faces[0], e.faces[0])),
                    _ => None,
                };
                // On a closed surface a fold whose back face rises in front of the front face's
                // plane is hidden by the surface itself (the back face is culled, and what the
                // ray crossed to reach it faces the eye): only the convex folds can be seen.
                // That holds for each closed part of a mesh whatever its other parts are. (The
                // pass would find them hidden too; culling them here saves their quads.)
                pair.filter(|((n, _), (_, far))| !e.closed || n.dot(*far - e.a) <= 0.0).map(|(f, _)| f.1)
            };
            if let Some(c) = front {
                out.push(EdgeInstance { a: world(e.a), b: world(e.b), c: world(c) });
            }
        }
    }
}

/// The fraction of a unit box pixel on the inner side of a straight edge whose unit normal
/// (pointing inside) is `n`, the pixel's centre at signed distance `s` inside it: ½ + s/a in
/// the middle, quadratic where the edge crosses a corner (a ≥ b the normal's larger and smaller
/// component). shaders/silhouette.wgsl `box_coverage`.
pub fn box_coverage(s: f32, n: Vec2) -> f32 {
    let (a, b) = (n.x.abs().max(n.y.abs()), n.x.abs().min(n.y.abs()));
    let (h0, h1) = (0.5 * (a - b), 0.5 * (a + b));
    if s <= -h1 {
        0.0
    } else if s >= h1 {
        1.0
    } else if s < -h0 {
        (s + h1) * (s + h1) / (2.0 * a * b)
    } else if s > h0 {
        1.0 - (h1 - s) * (h1 - s) / (2.0 * a * b)
    } else {
        0.5 + s / a
    }
}

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct SilhouetteUniform {
    view_proj: [[f32; 4]; 4],
    /// The frame's width and height in pixels, then [`DEPTH_TOLERANCE`].
    size: [f32; 4],
    /// near, far, 1 for an orthographic camera.
    depth: [f32; 4],
}

/// The silhouette pass of the camera: the meshes' edges, the instance buffer of this frame's
/// silhouette, and the pipeline that draws it over a copy of `input`.
pub struct SilhouettePass {
    /// What the camera renders into (src/render/targets.rs `silhouette_in`); the pass reads it.
    input: wgpu::Texture,
    /// The edges of the meshes it draws the silhouettes of.
    pub meshes: Vec<MeshEdges>,
    instances: wgpu::Buffer,
    capacity: usize,
    count: u32,
    scratch: Vec<EdgeInstance>,
    /// What the last silhouette was found for (the uniform's bytes and the meshes' transforms):
    /// a still frame finds and uploads it once.
    seen: (SilhouetteUniform, Vec<Mat4>),
    uniform: wgpu::Buffer,
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
}

/// The most silhouette edges a frame draws (48 MiB of instances); past it the rest are drawn as
/// one sample draws them. A silhouette is a small part of a mesh's edges (DamagedHelmet's: 4 042
/// of 24 076), so only a mesh of millions of triangles reaches it.
const MAX_EDGES: usize = 1 << 20;

/// How much nearer than the edge, as a fraction of its distance, the pixel outside it may be and
/// the edge still count as seen: the depth buffer's own rounding.
const DEPTH_TOLERANCE: f32 = 1e-3;

impl SilhouettePass {
    /// `meshes`: the opaque meshes' edges; `input` the camera's one-sample frame, of `format`.
    pub fn new(
        gpu: &crate::gpu::Gpu,
        meshes: Vec<MeshEdges>,
        input: &wgpu::Texture,
        depth: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> SilhouettePass {
        let device = &gpu.device;
        let input_view = input.create_view(&Default::default());
        let capacity = meshes.iter().map(MeshEdges::len).sum::<usize>().clamp(1, MAX_EDGES);
        let instances = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("silhouette edges"),
            size: (capacity * std::mem::size_of::<EdgeInstance>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("silhouette uniform"),
            size: std::mem::size_of::<SilhouetteUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let module = crate::gpu::shader_module(gpu, "silhouette", format);
        let attributes = wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4, 2 => Float32x4];
        let pipeline = crate::gpu::cache::render_pipeline(
            gpu,
            &wgpu::RenderPipelineDescriptor {
                label: Some("silhouette"),
                layout: None,
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_edge"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<EdgeInstance>() as u64,
                        step_mode: wgpu::VertexStepMode::Instance,
                        attributes: &attributes,
                    })],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_edge"),
                    compilation_options: Default::default(),
                    targets: &[Some(format.into())],
                }),
                multiview_mask: None,
                cache: None,
            },
        );
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("silhouette"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&input_view) },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(depth) },
            ],
        });
        SilhouettePass {
            input: input.clone(),
            meshes,
            instances,
            capacity,
            count: 0,
            scratch: Vec::new(),
            seen: (bytemuck::Zeroable::zeroed(), Vec::new()),
            uniform,
            pipeline,
            bind,
        }
    }

    /// This frame's silhouette, seen by `camera`, the meshes moved by `models` (one per object).
    pub fn update(&mut self, queue: &wgpu::Queue, camera: &crate::scene::Camera, models: &[Mat4]) {
        let ortho = camera.ortho_half_height.is_some();
        let eye = if ortho { -camera.forward() } else { camera.position };
        let u = SilhouetteUniform {
            view_proj: (camera.proj() * camera.view()).to_cols_array_2d(),
            size: [camera.width as f32, camera.height as f32, DEPTH_TOLERANCE, 0.0],
            depth: [camera.near, camera.far, ortho as u32 as f32, 0.0],
        };
        let moved = self.meshes.iter().any(|m| self.seen.1.get(m.object) != Some(&models[m.object]));
        if !moved && bytemuck::bytes_of(&self.seen.0) == bytemuck::bytes_of(&u) {
            return;
        }
        self.seen = (u, models.to_vec());
        self.scratch.clear();
        for m in &self.meshes {
            m.silhouette(models[m.object], eye, ortho, &mut self.scratch);
        }
        self.scratch.truncate(self.capacity);
        self.count = self.scratch.len() as u32;
        if !self.scratch.is_empty() {
            queue.write_buffer(&self.instances, 0, bytemuck::cast_slice(&self.scratch));
        }
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
    }

    /// The frame is `input`, then the silhouette's quads mix its edge pixels.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        frame: &wgpu::Texture,
        frame_view: &wgpu::TextureView,
        timer: &mut PassTimer,
    ) {
        encoder.copy_texture_to_texture(self.input.as_image_copy(), frame.as_image_copy(), frame.size());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("silhouette"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: frame_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: timer.render_pass("silhouette"),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if self.count > 0 {
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &self.bind, &[]);
            pass.set_vertex_buffer(0, self.instances.slice(..));
            pass.draw(0..6, 0..self.count);
        }
    }
}

/// The opaque meshes the pass draws the silhouettes of: not exact spheres or planes (they have
/// their own coverage), not blended or alpha-masked surfaces (their edge is in a texture).
pub fn mesh_edges(meshes: &[crate::scene::Mesh]) -> Vec<MeshEdges> {
    use crate::scene::textures::AlphaMode;
    meshes
        .iter()
        .filter(|m| m.sphere.is_none() && m.plane.is_none())
        .filter(|m| m.surface.as_deref().is_none_or(|s| s.alpha == AlphaMode::Opaque))
        .map(|m| {
            let double_sided = m.surface.as_deref().is_some_and(|s| s.double_sided);
            MeshEdges::new(m.object, &m.positions, &m.indices, double_sided)
        })
        .filter(|e| !e.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube's 12 faces (two triangles each, split vertices as a file has them).
    fn cube() -> (Vec<Vec3>, Vec<u32>) {
        let mut p = Vec::new();
        let mut i = Vec::new();
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let n = Vec3::from_array(std::array::from_fn(|k| if k == axis { sign } else { 0.0 }));
                let u = Vec3::from_array(std::array::from_fn(|k| if k == (axis + 1) % 3 { 1.0 } else { 0.0 }));
                let v = n.cross(u);
                let base = p.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    p.push(n + a * u + b * v);
                }
                i.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        (p, i)
    }

    /// A closed cube has 18 edges (12 and the 6 diagonals) and no boundary; seen along an axis
    /// its silhouette is the 4 edges of the square facing the eye, along a diagonal the 6 of a
    /// hexagon and the 3 creases between the faces it sees (the faces' diagonals are flat:
    /// no crease); an open square's silhouette is its border from either side.
    #[test]
    fn the_silhouette_is_where_a_front_face_meets_a_back_face() {
        let (p, i) = cube();
        let edges = MeshEdges::new(0, &p, &i, false);
        assert_eq!(edges.len(), 18);
        assert!(edges.edges.iter().all(|e| !e.boundary));
        let count = |eye: Vec3, model: Mat4| {
            let mut out = Vec::new();
            edges.silhouette(model, eye, false, &mut out);
            out
        };
        assert!(edges.edges.iter().all(|e| e.closed));
        let front = count(Vec3::new(0.0, 0.0, 10.0), Mat4::IDENTITY);
        // from afar along z the faces ±x, ±y are edge-on: the eye at finite distance sees them as
        // turned away, so the outline is the front square's
        assert_eq!(front.len(), 4, "{front:?}");
        assert_eq!(count(Vec3::splat(10.0), Mat4::IDENTITY).len(), 6 + 3);
        assert_eq!(edges.edges.iter().filter(|e| e.crease).count(), 12);
        // moved and mirrored, the same (the test is made in the rest pose)
        let moved = Mat4::from_translation(Vec3::new(5.0, 0.0, 0.0)) * Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        assert_eq!(count(Vec3::new(5.0, 0.0, 10.0) + Vec3::splat(10.0), moved).len(), 6 + 3);
        // the third vertex is on the mesh's side of the edge
        for e in count(Vec3::splat(10.0), Mat4::IDENTITY) {
            let c = Vec3::from_slice(&e.c[..3]);
            assert!(c.length() > 1.0, "{e:?}");
        }
        let square = (vec![Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0), Vec3::Y], vec![0u32, 1, 2, 0, 2, 3]);
        let open = MeshEdges::new(0, &square.0, &square.1, false);
        for z in [5.0, -5.0] {
            let mut out = Vec::new();
            open.silhouette(Mat4::IDENTITY, Vec3::new(0.3, 0.4, z), false, &mut out);
            assert_eq!(out.len(), 4, "from z = {z}");
        }
    }

    /// A closed surface's folds towards the eye are hidden and left out: a cube whose front face
    /// is dented to its centre, seen from the side, has its rim on the silhouette and the dent's
    /// inner folds not.
    fn dented_cube() -> (Vec<Vec3>, Vec<u32>) {
        let (mut p, mut i) = cube();
        // the +z face (the sixth quad) becomes four triangles to a centre pushed in
        let front: Vec<u32> = i.drain(30..36).collect();
        let corners = [front[0], front[1], front[2], front[5]];
        let centre = p.len() as u32;
        p.push(Vec3::new(0.0, 0.0, 0.5));
        for k in 0..4 {
            i.extend([corners[k], corners[(k + 1) % 4], centre]);
        }
        (p, i)
    }

    #[test]
    fn a_closed_surfaces_folds_towards_the_eye_are_left_out() {
        let (p, i) = dented_cube();
        let mut edges = MeshEdges::new(0, &p, &i, false);
        assert!(edges.edges.iter().all(|e| e.closed));
        let eye = Vec3::new(10.0, 0.0, 1.5);
        let mut culled = Vec::new();
        edges.silhouette(Mat4::IDENTITY, eye, false, &mut culled);
        edges.edges.iter_mut().for_each(|e| e.closed = false);
        let mut all = Vec::new();
        edges.silhouette(Mat4::IDENTITY, eye, false, &mut all);
        assert_eq!(all.len(), culled.len() + 2, "{all:?} vs {culled:?}");
        // what is left out are the dent's own folds (both ends inside the front square)
        let inner = |e: &EdgeInstance| e.a[2] < 0.99 || e.b[2] < 0.99;
        assert_eq!(all.iter().filter(|e| inner(e)).count() - culled.iter().filter(|e| inner(e)).count(), 2);
    }

    /// Closedness is each connected part's: an open sheet in the same mesh (a glTF node's
    /// parts are one draw) leaves the closed part's folds culled, and its own edges not.
    #[test]
    fn each_closed_part_of_a_mesh_culls_its_own_folds() {
        let (mut p, mut i) = dented_cube();
        let alone = {
            let mut out = Vec::new();
            MeshEdges::new(0, &p, &i, false).silhouette(Mat4::IDENTITY, Vec3::new(10.0, 0.0, 1.5), false, &mut out);
            out.len()
        };
        // an open triangle beside the cube, facing the eye
        let base = p.len() as u32;
        p.extend([Vec3::new(0.0, 3.0, 0.0), Vec3::new(0.0, 4.0, 0.0), Vec3::new(0.0, 3.5, 1.0)]);
        i.extend([base, base + 1, base + 2]);
        let edges = MeshEdges::new(0, &p, &i, false);
        assert_eq!(edges.edges.iter().filter(|e| !e.closed).count(), 3, "the triangle's edges are open");
        assert_eq!(edges.edges.iter().filter(|e| e.closed).count(), edges.len() - 3);
        let mut out = Vec::new();
        edges.silhouette(Mat4::IDENTITY, Vec3::new(10.0, 0.0, 1.5), false, &mut out);
        assert_eq!(out.len(), alone + 3, "the cube's culled folds stay culled; the triangle's border is drawn");
    }

    /// The coverage is the box's area on the inner side, against a 256² grid of sub-pixels.
    #[test]
    fn box_coverage_is_the_pixels_area_inside_the_edge() {
        for angle in [0.0f32, 0.3, 0.7, std::f32::consts::FRAC_PI_4, 1.2, 2.5] {
            let n = Vec2::new(angle.cos(), angle.sin());
            for k in -8..=8 {
                let s = k as f32 * 0.1;
                let m = 256;
                let mut inside = 0;
                for j in 0..m {
                    for i in 0..m {
                        let d = Vec2::new((i as f32 + 0.5) / m as f32 - 0.5, (j as f32 + 0.5) / m as f32 - 0.5);
                        inside += (n.dot(d) > -s) as u32;
                    }
                }
                let want = inside as f32 / (m * m) as f32;
                let got = box_coverage(s, n);
                assert!((got - want).abs() < 0.01, "angle {angle} s {s}: {got} vs {want}");
            }
        }
    }
}
