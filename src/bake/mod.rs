//! Baked ambient occlusion (docs/dissertation.md, §5.4.2.1; docs/occlusion.md): the
//! cosine-weighted visibility of the environment at every vertex of every static object, traced
//! against the whole static scene (its BVH, `bake::occlusion`), cached on disk by a hash of the
//! geometry, and handed to the forward pass as a vertex attribute that scales the diffuse
//! image-based light.
//!
//! Per vertex where the mesh already has vertices where its shading varies (spheres and glTF
//! models, which need no UVs then); on a grid of `occlusion_grid` cells a side for planes, whose
//! two triangles have none under a contact shadow (tessellating them that finely costs too much a
//! frame: docs/occlusion.md, "What is baked"). Objects that move are not baked and not in the
//! bake's occluders: a shadow baked at their rest pose would stay behind when they move (they
//! occlude live instead, src/render/occluders.rs).

use crate::error::{Error, Result};
use crate::limits::MAX_BAKE_RAYS;
pub mod local_light;
pub mod occlusion;

use crate::scene::{plane_axes, DiffuseMethod, Mesh, OcclusionMap, Scene, Shape};
use glam::Vec3;
use local_light::{Baseline, Environment, LocalScene, TriangleSource};
use occlusion::{bake_points, Bvh};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::RwLock;
use std::time::Instant;

/// Bumped when the bake's output for the same geometry changes (the cache key includes it).
const BAKE_VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"IBLAO002";
/// The baked local light's file: (ΔE r, g, b) per point after the same header.
const LIGHT_MAGIC: &[u8; 8] = b"IBLLL002";
/// Passes of the light bake: the first lights what its rays hit by the occlusion alone, each
/// further one by the previous pass's light (one more bounce, and the hits' own occlusion
/// exact instead of the AO approximation).
const LIGHT_PASSES: usize = 3;
/// Bumped when the light bake's output for the same inputs changes (in its cache key).
const LIGHT_VERSION: u32 = 8; // 8: every pass reads the tent-filtered plane grids (scatter)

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
    /// Why a cache file that was there was not used (and was rebuilt), if one was: damaged
    /// (its checksum), the wrong size, a value out of range, not a regular file.
    pub cache_rejected: Option<String>,
    /// The bake's file.
    pub file: PathBuf,
    /// Seconds the trace took (0 when read from the cache).
    pub seconds: f64,
    /// Mean visibility over the baked vertices (1: nothing occluded).
    pub mean_visibility: f32,
    /// `local_light` with the bake: the light of the neighbours baked as well.
    pub local_light: Option<LightBakeReport>,
}

/// What frame.json records about the baked light from the local scene.
#[derive(Debug, Clone, Serialize)]
pub struct LightBakeReport {
    /// Points whose light is baked (all baked points but those of objects with a mirror capture,
    /// whose diffuse light comes from it).
    pub points: usize,
    /// `"cache"` or `"baked"`, as for the occlusion.
    pub source: &'static str,
    /// The bake's file.
    pub file: PathBuf,
    /// Seconds the trace took (0 when read from the cache).
    pub seconds: f64,
    /// Mean luminance of ΔE over the points (negative: the neighbours block more than they send).
    pub mean_delta_luminance: f32,
    /// Why a cache file that was there was not used (and was rebuilt), if one was.
    pub cache_rejected: Option<String>,
}

type Progress = Box<dyn Fn(usize, usize) + Send + Sync>;
static PROGRESS: RwLock<Option<Progress>> = RwLock::new(None);

/// Show a bake's progress: `hook(done, total)` is called from the bake's threads. The library
/// itself prints nothing; the command line sets a progress bar here.
pub fn set_progress(hook: Option<Progress>) {
    *PROGRESS.write().unwrap_or_else(|p| p.into_inner()) = hook;
}

/// Below this share of a receiver's cosine-weighted sky hidden by its nearest neighbour, a
/// bake does not pay off: the frame would change by about that share (`choose_occlusion`).
const AUTO_MIN_HIDDEN: f32 = 0.02;

/// Rays the automatic rule lets a bake trace: half of what an explicit `occlusion = "baked"`
/// may (the default 256 samples with the local light: about 520,000 points). A scene at the
/// 8 M-triangle limit (4 M vertices) would trace 4 billion (docs/reliability.md).
pub const AUTO_MAX_BAKE_RAYS: u64 = MAX_BAKE_RAYS / 2;

/// `occlusion = "auto"`: the mode a scene needs, whether it wants the local light too, and
/// why (frame.json `occlusion_rule`). A static scene pays for a bake once (seconds, cached) and
/// nothing per frame, so it is baked, with the neighbours' light, wherever some object hides at
/// least `AUTO_MIN_HIDDEN` of another's sky (the closed form sin²α = (r/d)² of a bounding sphere
/// of radius r at distance d from the receiver's nearest surface point, or from a plane). A
/// scene where something moves would pay 7–14 ms a frame for live occluders and 5–8 ms for
/// each local-light capture (docs/occlusion.md): it gets none; without diffuse IBL there is
/// nothing to occlude.
pub fn choose_occlusion(scene: &Scene, meshes: &[Mesh]) -> (crate::scene::OcclusionMode, bool, String) {
    use crate::scene::{DiffuseMethod, OcclusionMode};
    if scene.render.diffuse == DiffuseMethod::None {
        return (OcclusionMode::None, false, "auto: no diffuse image-based light to occlude".into());
    }
    let name = |i: usize| scene.objects[i].name.clone().unwrap_or_else(|| format!("objects[{i}]"));
    if let Some(k) = scene.objects.iter().position(|o| o.animation.is_some()) {
        let why = format!("auto: '{}' moves (live occlusion would cost every frame)", name(k));
        return (OcclusionMode::None, false, why);
    }
    // each object's bounding sphere, or its plane
    let bounds: Vec<Option<(Vec3, f32)>> = (0..scene.objects.len())
        .map(|i| {
            let points: Vec<Vec3> =
                meshes.iter().filter(|m| m.object == i).flat_map(|m| m.positions.iter().copied()).collect();
            if points.is_empty() || matches!(scene.objects[i].shape, Shape::Plane { .. }) {
                return None;
            }
            let (lo, hi) =
                points.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
            let c = 0.5 * (lo + hi);
            Some((c, points.iter().map(|p| p.distance(c)).fold(0.0, f32::max)))
        })
        .collect();
    let mut best = (0.0f32, 0, 0);
    for (j, occluder) in bounds.iter().enumerate() {
        let Some((cj, rj)) = *occluder else { continue };
        for (i, receiver) in scene.objects.iter().enumerate() {
            if i == j {
                continue;
            }
            let d = match (&receiver.shape, bounds[i]) {
                (Shape::Plane { center, normal, size, .. }, _) => {
                    let n = normal.normalize_or_zero();
                    let (u, v) = plane_axes(n);
                    let q = cj - *center;
                    // over the square: the point under the sphere sees it; else no contact shadow
                    if q.dot(u).abs() > 0.5 * size + rj || q.dot(v).abs() > 0.5 * size + rj {
                        continue;
                    }
                    q.dot(n).abs()
                }
                (_, Some((ci, ri))) => (ci.distance(cj) - ri).max(0.0),
                (_, None) => continue,
            };
            let hidden = if d <= rj { 1.0 } else { (rj / d).powi(2) };
            if hidden > best.0 {
                best = (hidden, j, i);
            }
        }
    }
    let (hidden, j, i) = best;
    if hidden < AUTO_MIN_HIDDEN {
        let why = format!(
            "auto: no object hides {:.0} % of another's sky (at most {:.1} %)",
            100.0 * AUTO_MIN_HIDDEN,
            100.0 * hidden
        );
        return (OcclusionMode::None, false, why);
    }
    let points = bake_points_of(scene, meshes, &baked_meshes(scene, meshes)).len();
    let samples = bake_samples(scene);
    let rays = bake_rays(points, samples, true);
    if rays > AUTO_MAX_BAKE_RAYS {
        let why = format!(
            "auto: {points} points x {samples} rays x {} passes = {rays} rays to bake, over the automatic \
             bake's {AUTO_MAX_BAKE_RAYS} (minutes to hours); occlusion = \"baked\" bakes up to {MAX_BAKE_RAYS}",
            1 + LIGHT_PASSES
        );
        return (OcclusionMode::None, false, why);
    }
    let (a, b) = (name(j), name(i));
    let why = format!(
        "auto: static, '{a}' hides up to {:.0} % of the sky of '{b}': baked, with the local light",
        100.0 * hidden
    );
    (OcclusionMode::Baked, true, why)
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
    Some(OcclusionMap { cells, values: Vec::new(), center, u, v, size, local_light: Vec::new() })
}

/// How many points a baked mesh has: its plane grid's, or its vertices.
fn point_count(scene: &Scene, m: &Mesh) -> usize {
    plane_grid(scene, m).map_or(m.positions.len(), |g| ((g.cells + 1) * (g.cells + 1)) as usize)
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

/// A cache file's values, or why not: `Err(None)` when there is none, `Err(Some(reason))` when
/// one is there but is not used (rebuilt, and frame.json says why: docs/occlusion.md, "The
/// cache"). Read through the bounded reader at exactly the size the file must have (a link to
/// a device, a pipe, a sparse giant are refused without reading them), its SHA-256 checked,
/// every value finite and within `range`.
fn read_cache(
    path: &Path,
    magic: &[u8; 8],
    count: usize,
    range: std::ops::RangeInclusive<f32>,
) -> std::result::Result<Vec<f32>, Option<String>> {
    if std::fs::symlink_metadata(path).is_err() {
        return Err(None);
    }
    let size = (magic.len() + 4 + 4 * count + 32) as u64;
    let bytes = crate::files::read_regular(path, size).map_err(|e| Some(crate::error::one_line(&e.to_string())))?;
    if !bytes.starts_with(magic) {
        return Err(Some("not this version's bake file".into()));
    }
    if bytes.len() as u64 != size {
        return Err(Some(format!("{} bytes, not the {size} this scene's bake has", bytes.len())));
    }
    let (payload, sum) = bytes.split_at(bytes.len() - 32);
    if Sha256::digest(payload).as_slice() != sum {
        return Err(Some("its checksum does not match its contents (damaged)".into()));
    }
    let body = &payload[magic.len()..];
    let (n, values) = body.split_at(4);
    if u32::from_le_bytes(n.try_into().unwrap()) as usize != count {
        return Err(Some("its point count is not this scene's".into()));
    }
    let v: Vec<f32> = values.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect();
    match v.iter().find(|x| !x.is_finite() || !range.contains(x)) {
        Some(x) => Err(Some(format!("holds {x}, outside {}..={}", range.start(), range.end()))),
        None => Ok(v),
    }
}

fn write_cache(path: &Path, magic: &[u8; 8], values: &[f32]) -> Result<()> {
    let dir = path.parent().unwrap_or(Path::new(""));
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create the bake folder: {e}")))?;
    let mut bytes = magic.to_vec();
    bytes.extend_from_slice(&(values.len() as u32).to_le_bytes());
    bytes.extend(values.iter().flat_map(|v| v.to_le_bytes()));
    let sum = Sha256::digest(&bytes);
    bytes.extend_from_slice(&sum);
    crate::files::write_atomic(path, &bytes)
}

/// The hash of everything the light bake depends on beyond the geometry: the probe, the
/// materials, the lights and the ambient colour.
fn light_key(scene: &Scene, geometry: &str, env_key: &[u8], baseline: Baseline) -> String {
    let mut h = Sha256::new();
    h.update(geometry.as_bytes());
    h.update(env_key);
    h.update(format!("{baseline:?} {LIGHT_PASSES} {LIGHT_VERSION}").as_bytes());
    for m in &scene.materials {
        for v in [m.ambient, m.diffuse] {
            h.update(bytemuck::cast_slice(&v.to_array()));
        }
        h.update(m.reflectivity.to_le_bytes());
        // (hashed only when not white, so that bakes made before the key existed still match)
        if m.reflection_tint != Vec3::ONE {
            h.update(bytemuck::cast_slice(&m.reflection_tint.to_array()));
        }
    }
    for l in &scene.lights {
        h.update(format!("{:?}", l.kind).as_bytes());
        h.update(bytemuck::cast_slice(&[l.color.to_array(), l.attenuation.to_array()]));
    }
    h.update(bytemuck::cast_slice(&scene.ambient.to_array()));
    h.finalize().iter().take(12).map(|b| format!("{b:02x}")).collect()
}

/// The largest probe the light bake reads (f32 RGB): a 1024 × 512 lat-long.
const BAKE_PROBE_BYTES: u64 = 1024 * 512 * 12;

/// The probe as the light bake sees it, and the bytes that identify it for the cache.
pub struct BakeEnvironment {
    probe: crate::probe::EnvProbe,
    rotation_y_deg: f32,
    intensity: f32,
    /// `[render] dominant_light`: the cube face the GPU looks for it on, if it does.
    dominant_light: Option<u32>,
    /// Hash input: the probe's texels, layout, rotation and intensity.
    pub key: Vec<u8>,
}

impl BakeEnvironment {
    /// From the loaded probe, with `[probe]`'s rotation and intensity; box-reduced to at most
    /// `BAKE_PROBE_BYTES` (a diffuse integral needs no more, and an 8k probe then costs the
    /// bake neither a copy of its 100 MiB nor their hash).
    /// `dominant_light`: the face size of the cube level the GPU looks for the dominant light
    /// on, where it does (`[render] dominant_light`, no prefiltered folder).
    pub fn new(
        probe: &crate::probe::LoadedProbe,
        rotation_y_deg: f32,
        intensity: f32,
        dominant_light: Option<u32>,
    ) -> Result<BakeEnvironment> {
        use crate::probe::reduce;
        let (w, h) = reduce::reduced_to_fit(probe.layout, probe.image.width, probe.image.height, BAKE_PROBE_BYTES);
        let image = match (w, h) == (probe.image.width, probe.image.height) {
            true => probe.image.clone(),
            false => reduce::reduce_image(&probe.image, w, h),
        };
        let mut h = Sha256::new();
        h.update(format!("{:?}", probe.layout).as_bytes());
        h.update([image.width, image.height].map(u32::to_le_bytes).concat());
        h.update(bytemuck::cast_slice(&image.data));
        h.update(rotation_y_deg.to_le_bytes());
        h.update(intensity.to_le_bytes());
        h.update(format!("{dominant_light:?}").as_bytes());
        let env = crate::probe::EnvProbe::new(probe.layout, image).map_err(|e| Error::file(&probe.source, e))?;
        Ok(BakeEnvironment { probe: env, rotation_y_deg, intensity, dominant_light, key: h.finalize().to_vec() })
    }

    /// Its radiance, SH and brute-force irradiance (built when a bake needs them, not for a
    /// cached one).
    fn environment(&self) -> Environment {
        let (dominant, face) = (self.dominant_light.is_some(), self.dominant_light.unwrap_or(1));
        Environment::new(self.probe.clone(), self.rotation_y_deg, self.intensity, dominant, face)
    }
}

/// Bake (or read from `dir`) the occlusion of `meshes` and store it in each static mesh's
/// `occlusion`; with `local_light` (`env` given), bake the light of the neighbours as well
/// (src/bake/local_light.rs) into `local_light`, the visibility then left at 1 (ΔE replaces
/// it). A bake that cannot be written is still used; the returned warnings say why.
pub fn bake(
    scene: &Scene,
    meshes: &mut [Mesh],
    dir: &Path,
    env: Option<&BakeEnvironment>,
) -> Result<(BakeReport, Vec<String>)> {
    let samples = scene.render.occlusion_samples;
    let rays_per_point = bake_samples(scene);
    let baked = baked_meshes(scene, meshes);
    let points = bake_points_of(scene, meshes, &baked);
    let rays = bake_rays(points.len(), rays_per_point, env.is_some());
    if rays > MAX_BAKE_RAYS {
        return Err(Error::file(
            &scene.source_path,
            format!(
                "render.occlusion = \"baked\": {} points x {} rays{} = {rays} rays, over the bake's limit of \
                 {MAX_BAKE_RAYS}; lower render.occlusion_samples or the meshes' segments, or set occlusion = \"auto\"",
                points.len(),
                rays_per_point,
                if env.is_some() { format!(" x {} passes (local_light)", 1 + LIGHT_PASSES) } else { String::new() },
            ),
        ));
    }
    // the occluders: every static mesh, triangles in a BVH and exact spheres analytic, each
    // remembered by its mesh for the light bake
    let mut triangles = Vec::new();
    let mut sources = Vec::new();
    let mut spheres = Vec::new();
    let mut sphere_meshes = Vec::new();
    for (mi, m) in meshes.iter().enumerate().filter(|(_, m)| is_static(scene, m)) {
        match m.sphere {
            Some(s) => {
                spheres.push(s);
                sphere_meshes.push(mi);
            }
            None => {
                for t in m.indices.chunks_exact(3) {
                    triangles.push([0, 1, 2].map(|k| m.positions[t[k] as usize]));
                    sources.push(TriangleSource { mesh: mi, corners: [t[0], t[1], t[2]] });
                }
            }
        }
    }
    let moving = {
        let mut objects: Vec<usize> = meshes.iter().filter(|m| !is_static(scene, m)).map(|m| m.object).collect();
        objects.dedup();
        objects.len()
    };
    let geometry = geometry_key(scene, meshes, &baked, samples);
    let file = dir.join(format!("occlusion-{geometry}.bin"));
    let mut warnings = Vec::new();
    // the ray origin leaves the surface by a little of the scene's size
    let (lo, hi) =
        points.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), (p, _)| (lo.min(*p), hi.max(*p)));
    let offset = 1e-4 * (hi - lo).max_element().max(1e-3);
    let mut occluders = None;
    let start = Instant::now();
    let cached = read_cache(&file, MAGIC, points.len(), 0.0..=1.0);
    let cache_rejected = cached.as_ref().err().cloned().flatten();
    if let Some(why) = &cache_rejected {
        warnings.push(format!("occlusion cache {} not used ({why}): baked again", file.display()));
    }
    let (values, source) = match cached {
        Ok(v) => (v, "cache"),
        Err(_) => {
            let occ = occluders.insert(Bvh::new(&triangles, &spheres));
            let v = bake_points(occ, &points, samples, offset, &progress);
            if let Err(e) = write_cache(&file, MAGIC, &v) {
                warnings.push(format!("occlusion bake not cached: {e}"));
            }
            (v, "baked")
        }
    };
    let seconds = if source == "baked" { start.elapsed().as_secs_f64() } else { 0.0 };
    let plane_points = scatter(scene, meshes, &baked, &baked, &values, |m, v| m.occlusion = v, |g, v| g.values = v);
    let mean_visibility = if values.is_empty() { 1.0 } else { values.iter().sum::<f32>() / values.len() as f32 };

    let local_light = match env {
        None => None,
        Some(env) => {
            let baseline = match scene.render.diffuse {
                DiffuseMethod::IrradianceMap => Baseline::Exact,
                _ => Baseline::Sh,
            };
            let file = dir.join(format!("local-light-{}.bin", light_key(scene, &geometry, &env.key, baseline)));
            // objects with a mirror capture take their diffuse light from it: no ΔE on top
            let kept: Vec<bool> =
                meshes.iter().zip(&baked).map(|(m, &b)| b && !scene.has_mirror_capture(meshes, m.object)).collect();
            let count: usize = meshes.iter().zip(&kept).filter(|(_, &k)| k).map(|(m, _)| point_count(scene, m)).sum();
            let start = Instant::now();
            // ΔE may be negative (neighbours block more than they send); no real scene comes
            // near 1e9 (the probe's radiance is held under it by the probe's checks)
            let cached = read_cache(&file, LIGHT_MAGIC, 3 * points.len(), -1e9..=1e9);
            let light_cache_rejected = cached.as_ref().err().cloned().flatten();
            if let Some(why) = &light_cache_rejected {
                warnings.push(format!("local-light cache {} not used ({why}): baked again", file.display()));
            }
            let (delta, source) = match cached {
                Ok(v) => (v.chunks_exact(3).map(|c| Vec3::new(c[0], c[1], c[2])).collect::<Vec<_>>(), "cache"),
                Err(_) => {
                    let occ = match occluders.as_ref() {
                        Some(o) => o,
                        None => occluders.insert(Bvh::new(&triangles, &spheres)),
                    };
                    let environment = env.environment();
                    let ones = vec![1.0f32; values.len()];
                    let mut delta = Vec::new();
                    for pass in 0..LIGHT_PASSES {
                        if pass > 0 {
                            // what the hits see from now on: the light of the previous pass
                            // (E_env + ΔE, so V = 1) where it will be used
                            scatter(
                                scene,
                                meshes,
                                &baked,
                                &kept,
                                &delta,
                                |m, v| m.local_light = v,
                                |g, v| g.local_light = v,
                            );
                            scatter(scene, meshes, &baked, &kept, &ones, |m, v| m.occlusion = v, |g, v| g.values = v);
                        }
                        let lights = LocalScene::new(
                            occ,
                            sources.clone(),
                            &sphere_meshes,
                            meshes,
                            &scene.materials,
                            &scene.lights,
                            scene.ambient,
                            &environment,
                            offset,
                            baseline,
                        );
                        // one bar over the passes
                        let total = LIGHT_PASSES * points.len();
                        let step = |done: usize, _: usize| progress(pass * points.len() + done, total);
                        delta = local_light::bake_points(&lights, &points, samples, &step);
                    }
                    // the points of objects with a mirror capture keep ΔE = 0
                    let mut at = 0;
                    for (m, (&b, &keep)) in meshes.iter().zip(baked.iter().zip(&kept)) {
                        if !b {
                            continue;
                        }
                        let n = point_count(scene, m);
                        if !keep {
                            delta[at..at + n].fill(Vec3::ZERO);
                        }
                        at += n;
                    }
                    let flat: Vec<f32> = delta.iter().flat_map(|v| v.to_array()).collect();
                    if let Err(e) = write_cache(&file, LIGHT_MAGIC, &flat) {
                        warnings.push(format!("local-light bake not cached: {e}"));
                    }
                    (delta, "baked")
                }
            };
            let seconds = if source == "baked" { start.elapsed().as_secs_f64() } else { 0.0 };
            scatter(scene, meshes, &baked, &kept, &delta, |m, v| m.local_light = v, |g, v| g.local_light = v);
            // ΔE holds the occlusion now: the visibility the forward pass multiplies by is 1
            let ones = vec![1.0f32; values.len()];
            scatter(scene, meshes, &baked, &kept, &ones, |m, v| m.occlusion = v, |g, v| g.values = v);
            let delta_kept = &delta;
            let mean = if count == 0 {
                0.0
            } else {
                delta_kept.iter().map(|d| d.dot(Vec3::new(0.2126, 0.7152, 0.0722))).sum::<f32>() / count as f32
            };
            Some(LightBakeReport {
                points: count,
                source,
                file,
                seconds,
                mean_delta_luminance: mean,
                cache_rejected: light_cache_rejected,
            })
        }
    };
    let report = BakeReport {
        samples: rays_per_point,
        vertices: points.len() - plane_points,
        plane_points,
        occluder_triangles: triangles.len(),
        occluder_spheres: spheres.len(),
        moving_objects: moving,
        source,
        cache_rejected,
        file,
        seconds,
        mean_visibility,
        local_light,
    };
    Ok((report, warnings))
}

/// Rays per point: `occlusion_samples` rounded up to a k × k grid.
fn bake_samples(scene: &Scene) -> u32 {
    let k = crate::bake::occlusion::ceil_sqrt(scene.render.occlusion_samples);
    k * k
}

/// Rays a bake of `points` points with `samples` rays each traces: the occlusion's, and with
/// the local light its passes on top.
fn bake_rays(points: usize, samples: u32, local_light: bool) -> u64 {
    let passes = 1 + if local_light { LIGHT_PASSES as u64 } else { 0 };
    points as u64 * samples as u64 * passes
}

/// The command line's progress bar, if it set one.
fn progress(done: usize, total: usize) {
    if let Some(h) = PROGRESS.read().unwrap_or_else(|p| p.into_inner()).as_ref() {
        h(done, total)
    }
}

/// A plane grid's (`cells` + 1)² values filtered by the tent [1 2 1]/4 along each axis (edges
/// clamped). Each grid point's estimate is its own rays' (a binomial's noise: 2.5 % at
/// V = 0.8 with 256 rays), and bilinear interpolation between independent neighbours drew that
/// noise as grid-aligned streaks on the floor; the tent cuts it to 0.375 × at a blur of one
/// cell (`tests/occlusion.rs` `the_floors_bake_is_smooth`).
fn smooth_grid<T>(values: Vec<T>, cells: u32) -> Vec<T>
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>,
{
    let n = cells as usize + 1;
    if values.len() != n * n || n < 3 {
        return values;
    }
    let tent = |v: &[T], at: &dyn Fn(usize, usize) -> usize, i: usize, j: usize, along_i: bool| {
        let (lo, hi) = if along_i {
            (at(i.saturating_sub(1), j), at((i + 1).min(n - 1), j))
        } else {
            (at(i, j.saturating_sub(1)), at(i, (j + 1).min(n - 1)))
        };
        v[lo] * 0.25 + v[at(i, j)] * 0.5 + v[hi] * 0.25
    };
    let at = |i: usize, j: usize| j * n + i;
    let rows: Vec<T> = (0..n * n).map(|k| tent(&values, &at, k % n, k / n, true)).collect();
    (0..n * n).map(|k| tent(&rows, &at, k % n, k / n, false)).collect()
}

/// Hand the per-point `values` (in the order of `bake_points_of`: the points of the meshes
/// `baked` says) to the meshes `write` says: to a plane's grid (made here if it has none yet),
/// filtered by [`smooth_grid`], to the vertices of the rest. Returns the number of plane grid
/// points among the values.
fn scatter<T: Copy + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>>(
    scene: &Scene,
    meshes: &mut [Mesh],
    baked: &[bool],
    write: &[bool],
    values: &[T],
    mut to_mesh: impl FnMut(&mut Mesh, Vec<T>),
    mut to_grid: impl FnMut(&mut OcclusionMap, Vec<T>),
) -> usize {
    let mut at = 0;
    let mut plane_points = 0;
    for (i, m) in meshes.iter_mut().enumerate() {
        if !baked[i] {
            continue;
        }
        match plane_grid(scene, m) {
            Some(grid) => {
                let count = ((grid.cells + 1) * (grid.cells + 1)) as usize;
                if write[i] {
                    let cells = grid.cells;
                    to_grid(m.occlusion_map.get_or_insert(grid), smooth_grid(values[at..at + count].to_vec(), cells));
                }
                at += count;
                plane_points += count;
            }
            None => {
                let count = m.positions.len();
                if write[i] {
                    to_mesh(m, values[at..at + count].to_vec());
                }
                at += count;
            }
        }
    }
    plane_points
}
