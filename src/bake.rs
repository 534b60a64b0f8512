//! Baked ambient occlusion (seed §5.4.2; docs/occlusion.md): the cosine-weighted visibility of
//! the environment at every vertex of every static object, traced against the whole static scene
//! (src/scene/occlusion.rs), cached on disk by a hash of the geometry, and handed to the forward
//! pass as a vertex attribute that scales the diffuse image-based light.
//!
//! Per vertex where the mesh already has vertices where its shading varies (spheres and glTF
//! models, which need no UVs then); on a grid of `occlusion_grid` cells a side for planes, whose
//! two triangles have none under a contact shadow (a 96 × 96 tessellation instead cost 70 ms a
//! frame on llvmpipe). Objects that move are not baked and not in the bake's occluders: a shadow
//! baked at their rest pose would stay behind when they move (they occlude live instead,
//! src/render/occluders.rs).

use crate::error::{Error, Result};
use crate::scene::occlusion::{bake_points, Occluders};
use crate::scene::{plane_axes, Mesh, OcclusionMap, Scene, Shape};
use glam::Vec3;
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::RwLock;
use std::time::Instant;

/// Bumped when the bake's output for the same geometry changes (the cache key includes it).
const BAKE_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"IBLAO001";

/// What frame.json records about a baked occlusion.
#[derive(Debug, Clone, Serialize)]
pub struct BakeReport {
    /// Rays per vertex (k² for k = ⌈√occlusion_samples⌉).
    pub samples: u32,
    /// Vertices baked (of the static objects other than planes).
    pub vertices: usize,
    /// Grid points baked on the static planes ((`occlusion_grid` + 1)² each).
    pub plane_points: usize,
    /// Triangles in the occluders' BVH, and analytic (exact) spheres.
    pub occluder_triangles: usize,
    /// Exact spheres traced analytically.
    pub occluder_spheres: usize,
    /// Objects that move: not baked (visibility 1) and not occluders.
    pub moving_objects: usize,
    /// `"cache"` when read from `file`, `"baked"` when traced now (and written there).
    pub source: &'static str,
    /// The bake's file.
    pub file: PathBuf,
    /// Seconds the trace took (0 when read from the cache).
    pub seconds: f64,
    /// Mean visibility over the baked vertices (1: nothing occluded).
    pub mean_visibility: f32,
}

type Progress = Box<dyn Fn(usize, usize) + Send + Sync>;
static PROGRESS: RwLock<Option<Progress>> = RwLock::new(None);

/// Show a bake's progress: `hook(done, total)` is called from the bake's threads. The library
/// itself prints nothing; the command line sets a progress bar here.
pub fn set_progress(hook: Option<Progress>) {
    *PROGRESS.write().unwrap_or_else(|p| p.into_inner()) = hook;
}

/// The default folder of bakes: `.ibl-cache` beside the scene file.
pub fn cache_dir(scene: &Scene) -> PathBuf {
    scene.source_path.parent().unwrap_or(Path::new("")).join(".ibl-cache")
}

fn is_static(scene: &Scene, m: &Mesh) -> bool {
    scene.objects[m.object].animation.is_none()
}

/// Per mesh, whether it is baked: static, and not lit by a capture of its own (which already
/// sees its occluders).
fn baked_meshes(scene: &Scene, meshes: &[Mesh]) -> Vec<bool> {
    meshes.iter().map(|m| is_static(scene, m) && !scene.lit_by_own_capture(meshes, m.object)).collect()
}

/// A static plane's grid, values still empty.
fn plane_grid(scene: &Scene, m: &Mesh) -> Option<OcclusionMap> {
    let Shape::Plane { center, normal, size, .. } = scene.objects[m.object].shape else { return None };
    let (u, v) = plane_axes(normal.normalize());
    let cells = scene.render.occlusion_grid;
    Some(OcclusionMap { cells, values: Vec::new(), center, u, v, size })
}

/// Where each static vertex is baked: exact spheres on the sphere itself (their mesh only
/// bounds it), planes on their grid, everything else at the vertex.
fn bake_points_of(scene: &Scene, meshes: &[Mesh], baked: &[bool]) -> Vec<(Vec3, Vec3)> {
    let mut points = Vec::new();
    for (m, _) in meshes.iter().zip(baked).filter(|(_, &b)| b) {
        if let Some(grid) = plane_grid(scene, m) {
            let n = grid.u.cross(grid.v);
            for t in 0..=grid.cells {
                points.extend((0..=grid.cells).map(|s| (grid.point(s, t), n)));
            }
            continue;
        }
        for (&p, &n) in m.positions.iter().zip(&m.normals) {
            let n = n.normalize_or_zero();
            points.push(match m.sphere {
                Some((c, r)) => (c + r * n, n),
                None => (p, n),
            });
        }
    }
    points
}

/// The hash of everything the bake depends on: the static meshes, the exact spheres, the
/// sample count and the bake's version.
fn geometry_key(scene: &Scene, meshes: &[Mesh], baked: &[bool], samples: u32) -> String {
    let mut h = Sha256::new();
    h.update(BAKE_VERSION.to_le_bytes());
    h.update(samples.to_le_bytes());
    h.update(scene.render.occlusion_grid.to_le_bytes());
    for (m, &b) in meshes.iter().zip(baked) {
        h.update([is_static(scene, m) as u8, b as u8]);
        for v in m.positions.iter().chain(&m.normals) {
            h.update(bytemuck::cast_slice(&v.to_array()));
        }
        h.update(bytemuck::cast_slice(&m.indices));
        if let Some((c, r)) = m.sphere {
            h.update(bytemuck::cast_slice(&[c.x, c.y, c.z, r]));
        }
    }
    h.finalize().iter().take(12).map(|b| format!("{b:02x}")).collect()
}

fn read_cache(path: &Path, count: usize) -> Option<Vec<f32>> {
    let bytes = std::fs::read(path).ok()?;
    let body = bytes.strip_prefix(MAGIC.as_slice())?;
    let (n, values) = body.split_at_checked(4)?;
    let n = u32::from_le_bytes(n.try_into().ok()?) as usize;
    if n != count || values.len() != 4 * n {
        return None;
    }
    let v: Vec<f32> = values.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    v.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x)).then_some(v)
}

fn write_cache(path: &Path, values: &[f32]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new(""));
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create the bake folder: {e}")))?;
    let mut bytes = MAGIC.to_vec();
    bytes.extend_from_slice(&(values.len() as u32).to_le_bytes());
    bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    crate::output::write_atomic(path, &bytes)
}

/// Bake (or read from `dir`) the occlusion of `meshes` and store it in each static mesh's
/// `occlusion`. A bake that cannot be written is still used; the returned warning says why.
pub fn bake(scene: &Scene, meshes: &mut [Mesh], dir: &Path) -> Result<(BakeReport, Option<String>)> {
    let samples = scene.render.occlusion_samples;
    let k = (samples as f64).sqrt().ceil() as u32;
    let baked = baked_meshes(scene, meshes);
    let points = bake_points_of(scene, meshes, &baked);
    let statics: Vec<&Mesh> = meshes.iter().filter(|m| is_static(scene, m)).collect();
    let mut triangles = Vec::new();
    let mut spheres = Vec::new();
    for m in &statics {
        match m.sphere {
            Some(s) => spheres.push(s),
            None => triangles.extend(m.indices.chunks_exact(3).map(|t| [0, 1, 2].map(|k| m.positions[t[k] as usize]))),
        }
    }
    let moving = {
        let mut objects: Vec<usize> = meshes.iter().filter(|m| !is_static(scene, m)).map(|m| m.object).collect();
        objects.dedup();
        objects.len()
    };
    let file = dir.join(format!("occlusion-{}.bin", geometry_key(scene, meshes, &baked, samples)));
    let mut warning = None;
    let start = Instant::now();
    let (values, source) = match read_cache(&file, points.len()) {
        Some(v) => (v, "cache"),
        None => {
            let occluders = Occluders::new(&triangles, &spheres);
            // the ray origin leaves the surface by a little of the scene's size
            let (lo, hi) = points
                .iter()
                .fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)));
            let offset = 1e-4 * (hi - lo).max_element().max(1e-3);
            let hook = PROGRESS.read().unwrap_or_else(|p| p.into_inner());
            let progress = |done: usize, total: usize| {
                if let Some(h) = hook.as_ref() {
                    h(done, total)
                }
            };
            let v = bake_points(&occluders, &points, samples, offset, &progress);
            if let Err(e) = write_cache(&file, &v) {
                warning = Some(format!("occlusion bake not cached: {e}"));
            }
            (v, "baked")
        }
    };
    let seconds = if source == "baked" { start.elapsed().as_secs_f64() } else { 0.0 };
    let mut at = 0;
    let mut plane_points = 0;
    for (m, baked) in meshes.iter_mut().zip(baked) {
        if !baked {
            continue;
        }
        match plane_grid(scene, m) {
            Some(mut grid) => {
                let count = ((grid.cells + 1) * (grid.cells + 1)) as usize;
                grid.values = values[at..at + count].to_vec();
                m.occlusion_map = Some(grid);
                at += count;
                plane_points += count;
            }
            None => {
                m.occlusion = values[at..at + m.positions.len()].to_vec();
                at += m.positions.len();
            }
        }
    }
    let mean_visibility = if values.is_empty() { 1.0 } else { values.iter().sum::<f32>() / values.len() as f32 };
    let report = BakeReport {
        samples: k * k,
        vertices: points.len() - plane_points,
        plane_points,
        occluder_triangles: triangles.len(),
        occluder_spheres: spheres.len(),
        moving_objects: moving,
        source,
        file,
        seconds,
        mean_visibility,
    };
    Ok((report, warning))
}
