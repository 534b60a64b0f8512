//! Dynamic HDR cube maps of the local scene (docs/dissertation.md, §5.4.3). A capture renders the
//! local scene plus the background from a point (a reflective object's centre, or a
//! `[[capture_points]]` entry) into the six faces of a cube, builds its mips and projects it to SH,
//! all on the GPU.
//!
//! Captures are double-buffered: while frame f writes buffer f % 2, every capture pass reads the
//! other buffer, so reflective objects see each other as they were in the previous frame. A
//! first full capture at load (with every reflective object showing the static probe) fills the
//! "previous" buffer for frame 0, so frame f shows f + 2 levels of mirror-in-mirror.

use super::mesh::Draw;
use super::pipelines::{Layouts, PassPipelines, PbrViews, Specialisation, DEPTH_FORMAT};
use super::targets::render_target;
use crate::gpu::Gpu;
use crate::ibl::{CubeMips, DominantLight, EnvCube, Ggx, Glossy, GlossySamples, ShProjection};
use crate::probe::layout::cube_dir;
use crate::scene::{CaptureUpdate, Mesh, ResolveFilter, Scene};
use glam::{Mat4, Vec2, Vec3, Vec4};

pub struct CaptureBuffer {
    pub cube: EnvCube,
    pub mips: CubeMips,
    pub sh: ShProjection,
    /// The cube prefiltered for glossy reflections, when the owner has a glossy material.
    pub glossy: Option<Glossy>,
    /// Its GGX rungs, when the owner has a `pbr` metal (all six faces, every refresh).
    pub ggx: Option<Ggx>,
    /// This buffer as an environment (cube + SH) for the forward pass.
    pub env: wgpu::BindGroup,
}

pub struct Capture {
    /// Whose capture it is, its update policy and face size.
    pub plan: CapturePlan,
    pub buffers: [CaptureBuffer; 2],
    pub atlas: Atlas,
    /// First frame-uniform slot of this capture's six faces.
    pub first_slot: u32,
}

/// Capture face texels per pixel of the mirror's radius on screen (see
/// [`capture_resolution_for`]); measured in docs/antialiasing.md.
pub const CAPTURE_TEXELS_PER_PIXEL: f32 = 1.0;

/// Capture face size for an object of bounding radius `radius` whose centre is `distance`
/// from the camera, and why. At the centre of a mirror sphere's image the normal turns
/// 1/r_px radians a pixel (r_px: its radius on screen in pixels) and the reflected ray twice
/// that, 2/r_px; a cube texel at a face centre spans 2/N. So N = r_px gives one texel a pixel
/// where the reflection is most magnified (elsewhere it is minified and the mips filter it);
/// rounding [`CAPTURE_TEXELS_PER_PIXEL`] × r_px up to a power of two (in 32..=512) gives one
/// to two. Measured against Mitsuba (docs/antialiasing.md): coarser is worse, finer buys
/// nothing.
pub fn capture_resolution_for(camera: &crate::scene::Camera, radius: f32, distance: f32) -> (u32, String) {
    let r_px = camera.radius_on_screen_px(radius, distance); // infinite inside: as fine as allowed
    let need = CAPTURE_TEXELS_PER_PIXEL * r_px;
    let n = (need.min(4096.0).ceil().max(1.0) as u32).next_power_of_two().clamp(32, 512);
    (n, format!("{CAPTURE_TEXELS_PER_PIXEL} x radius on screen = {need:.1} px -> {n} (32..=512)"))
}

/// Samples a capture texel takes: one, whatever `render.msaa` says. A capture's alpha holds
/// each texel's distance (docs/reflections.md), which a multisample resolve averages with
/// `AT_INFINITY` at silhouettes; on the reflections experiment 4 samples were no more
/// accurate than 1 (the pair's mirror: median 0.43 against 0.42 %, p90 10.6 against 10.1 %)
/// and took twice the capture faces' time (docs/benchmarks.md, the mirror ring).
pub const CAPTURE_SAMPLES: u32 = 1;

/// One live capture the scene needs, before any GPU resource (and what frame.json records of
/// it, with its MSAA samples): its owner or capture point, update policy, face size and why.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CapturePlan {
    /// The reflective object this capture belongs to (excluded from its own capture).
    #[serde(rename = "object")]
    pub owner: Option<usize>,
    /// Index into `Scene::capture_points` for free-standing captures.
    #[serde(rename = "capture_point")]
    pub point: Option<usize>,
    #[serde(skip)]
    pub update: CaptureUpdate,
    /// Face edge in texels, and how it was chosen.
    pub resolution: u32,
    #[serde(rename = "resolution_rule")]
    pub rule: String,
}

/// The face a glossy object's capture needs: its sharpest lobe's width 1/√n two texels wide
/// (rung 0 of its glossy cubes, src/ibl/glossy.rs), GLOSSY_FACE_PER_ROOT_N · √n rounded up to a
/// power of two, at least 16.
pub fn glossy_capture_face(sharpest: f32) -> u32 {
    let need = crate::ibl::GLOSSY_FACE_PER_ROOT_N * sharpest.max(0.0).sqrt();
    (need.min(4096.0).ceil().max(1.0) as u32).next_power_of_two().max(16)
}

/// A capture the scene would have had and does not, and why (frame.json `captures_skipped`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct SkippedCapture {
    /// The object it would have belonged to.
    pub object: usize,
    /// Why it is not made.
    pub why: String,
}

/// The materials of object `i`'s meshes that reflect their neighbours: mirror-like ones and
/// `pbr` metals (docs/pbr.md, "Captures").
fn reflecting<'a>(scene: &'a Scene, meshes: &'a [Mesh], i: usize) -> impl Iterator<Item = &'a crate::scene::Material> {
    meshes
        .iter()
        .filter(move |m| m.object == i)
        .map(|m| &scene.materials[m.material])
        .filter(|m| m.reflectivity > 0.0 || (m.pbr() && m.metallic > 0.0))
}

/// The captures the scene's meshes need ([`plan`]): those of the reflecting objects, sized no
/// finer than their sharpest glossy lobe needs.
pub fn plans(scene: &Scene, meshes: &[Mesh]) -> (Vec<CapturePlan>, Vec<SkippedCapture>) {
    plan(
        scene,
        meshes,
        |i| reflecting(scene, meshes, i).next().is_some() || scene.lit_by_own_capture(meshes, i),
        |i| {
            let n: Option<Vec<f32>> = reflecting(scene, meshes, i).map(|m| m.reflection_shininess).collect();
            n.filter(|n| !n.is_empty()).map(|n| n.into_iter().fold(0.0, f32::max))
        },
    )
}

/// Each object's capture face as the rules size it, whatever its `capture_resolution` says
/// (`None`: no capture: not reflective, `capture = false`, or alone in its scene): what
/// `quality = "auto"` steps from (src/quality.rs).
pub fn rule_sizes(scene: &Scene, meshes: &[Mesh]) -> Vec<Option<u32>> {
    let mut ruled = scene.clone();
    for o in &mut ruled.objects {
        o.capture.resolution = None;
    }
    let (plans, _) = plans(&ruled, meshes);
    (0..scene.objects.len()).map(|i| plans.iter().find(|p| p.owner == Some(i)).map(|p| p.resolution)).collect()
}

/// The captures a scene needs: one per object that `reflective(i)` says mirrors something and
/// whose `capture` is on (sized from its bounding radius on screen unless set, and no finer
/// than its sharpest lobe needs where `glossy(i)` gives one: every reflective material of the
/// object is glossy), then one per capture point (128² unless set). An object alone in its
/// scene gets none: its own capture leaves it out, so it would show the probe it reads anyway
/// (second result).
pub fn plan(
    scene: &Scene,
    meshes: &[Mesh],
    reflective: impl Fn(usize) -> bool,
    glossy: impl Fn(usize) -> Option<f32>,
) -> (Vec<CapturePlan>, Vec<SkippedCapture>) {
    let mut plans = Vec::new();
    let mut skipped = Vec::new();
    for (i, obj) in scene.objects.iter().enumerate() {
        if !(reflective(i) && obj.capture.enabled) {
            continue;
        }
        if scene.objects.len() == 1 {
            let why = "alone in the scene: its capture (which leaves it out) would show only the probe, \
                       so it reads the static probe"
                .to_string();
            skipped.push(SkippedCapture { object: i, why });
            continue;
        }
        let (resolution, rule) = match obj.capture.resolution {
            Some(n) => (n, "capture_resolution".to_string()),
            // a diffuse object's capture feeds only its SH irradiance: a low-frequency function
            None if scene.lit_by_own_capture(meshes, i) => (32, "local_light: irradiance capture".to_string()),
            None => {
                let pivot = obj.pivot();
                let radius = meshes
                    .iter()
                    .filter(|m| m.object == i)
                    .flat_map(|m| m.positions.iter())
                    .map(|p| p.distance(pivot))
                    .fold(0.0f32, f32::max);
                let (n, rule) = capture_resolution_for(&scene.camera, radius, pivot.distance(scene.camera.position));
                match glossy(i) {
                    Some(sharpest) if glossy_capture_face(sharpest) < n => {
                        let g = glossy_capture_face(sharpest);
                        (g, format!("{rule}; glossy, sharpest n = {sharpest}: 4 sqrt(n) -> {g}"))
                    }
                    _ => (n, rule),
                }
            }
        };
        plans.push(CapturePlan { owner: Some(i), point: None, update: obj.capture.update, resolution, rule });
    }
    for (k, p) in scene.capture_points.iter().enumerate() {
        let (resolution, rule) = match p.settings.resolution {
            Some(n) => (n, "resolution".to_string()),
            None => (128, "capture point default".to_string()),
        };
        plans.push(CapturePlan { owner: None, point: Some(k), update: p.settings.update, resolution, rule });
    }
    (plans, skipped)
}

/// Which environment (cube + SH) a draw sees.
#[derive(Clone, Copy)]
pub enum EnvSource {
    Static,
    /// The object's own capture (reflective objects).
    Own(usize),
    /// The capture nearest to the object this frame (diffuse objects), if any.
    Nearest,
}

/// The scene's live captures, the pipelines that render them, and the environment each object
/// sees.
pub struct CaptureSet {
    pub captures: Vec<Capture>,
    pub pipes: Option<PassPipelines>,
    /// Per object.
    pub env_source: Vec<EnvSource>,
    /// The captures not made, and why.
    pub skipped: Vec<SkippedCapture>,
}

impl CaptureSet {
    /// One capture per reflective object (unless opted out), one per capture point, in
    /// `cube_format`; `irradiance_view` is the static irradiance cube (or a stand-in); `light`,
    /// the probe's dominant light, is taken out of every capture's SH as out of the probe's.
    /// `afford` sees each planned capture's key, face and bytes ([`super::budget`]) before any
    /// is allocated, and may refuse them.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        gpu: &Gpu,
        layouts: &Layouts,
        scene: &Scene,
        meshes: &[Mesh],
        draws: &[Draw],
        cube_format: wgpu::TextureFormat,
        irradiance_view: &wgpu::TextureView,
        pbr: PbrViews,
        light: Option<&DominantLight>,
        live_occlusion: bool,
        afford: impl FnOnce(&[(String, u32, u64)]) -> Result<(), crate::error::Error>,
    ) -> Result<CaptureSet, crate::error::Error> {
        let rs = &scene.render;
        let reflecting = |i: usize| reflecting(scene, meshes, i);
        let (plans, skipped) = plans(scene, meshes);
        // the owners whose reflection is glossy: their captures are prefiltered too
        let glossy = |i: usize| reflecting(i).any(|m| m.glossy());
        // the owners with a `pbr` metal: their captures are GGX-prefiltered
        let ggx = |i: usize| reflecting(i).any(|m| m.pbr());
        let mut own = vec![None; scene.objects.len()];
        for (k, p) in plans.iter().enumerate() {
            if let Some(i) = p.owner {
                own[i] = Some(k);
            }
        }
        let capture_samples = CAPTURE_SAMPLES;
        let can_resolve = gpu.can_resolve(cube_format);
        let texel = cube_format.block_copy_size(None).unwrap_or(8) as u64;
        let costs: Vec<(String, u32, u64)> = plans
            .iter()
            .map(|p| {
                let key = match (p.owner, p.point) {
                    (Some(i), _) => format!("objects[{i}]"),
                    (None, Some(k)) => format!("capture_points[{k}]"),
                    (None, None) => "capture".to_string(),
                };
                // (a GGX-prefiltered capture counted as a glossy one: an upper bound)
                let prefiltered = p.owner.is_some_and(|i| glossy(i) || ggx(i));
                let bytes = super::budget::capture_bytes(p.resolution, capture_samples, texel, prefiltered);
                (key, p.resolution, bytes)
            })
            .collect();
        afford(&costs)?;
        let captures: Vec<Capture> = plans
            .into_iter()
            .enumerate()
            .map(|(k, plan)| {
                let glossy = plan.owner.is_some_and(glossy);
                let ggx = plan.owner.is_some_and(ggx);
                Capture::new(
                    gpu,
                    layouts,
                    plan,
                    k,
                    cube_format,
                    (irradiance_view, pbr),
                    capture_samples,
                    can_resolve,
                    light,
                    (glossy, ggx),
                )
            })
            .collect();
        let env_source = (0..scene.objects.len())
            .map(|i| match own[i] {
                Some(k) => EnvSource::Own(k),
                None if captures.is_empty() => EnvSource::Static,
                // the bake carries the neighbours' light: the probe's SH plus ΔE
                None if scene.local_light_baked(i) => EnvSource::Static,
                None => EnvSource::Nearest,
            })
            .collect();
        let pipes = (!captures.is_empty()).then(|| {
            let spec = Specialisation {
                diffuse_mode: rs.diffuse.gpu_code(),
                samples: capture_samples,
                reflection_taps: rs.reflection_taps,
                specular_samples: rs.specular_samples,
                rim_samples: rs.rim_samples,
                parallax_steps: rs.parallax_steps,
                sphere_coverage: rs.sphere_coverage,
                live_occlusion,
                sphere_depth: gpu.sphere_depth(),
            };
            let keys: Vec<_> = draws.iter().map(|d| d.pipeline).collect();
            PassPipelines::new(gpu, layouts, cube_format, cube_format, true, &spec, &keys)
        });
        Ok(CaptureSet { captures, pipes, env_source, skipped })
    }
}

impl Capture {
    /// Capture `k` of `plan`: two cube buffers (written and read in turn) and its atlas.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        gpu: &Gpu,
        layouts: &Layouts,
        plan: CapturePlan,
        k: usize,
        cube_format: wgpu::TextureFormat,
        (irradiance_view, pbr): (&wgpu::TextureView, PbrViews),
        samples: u32,
        can_resolve: bool,
        light: Option<&DominantLight>,
        (glossy, ggx): (bool, bool),
    ) -> Capture {
        let n = plan.resolution;
        Capture {
            plan,
            buffers: [0, 1].map(|_| {
                CaptureBuffer::new(gpu, layouts, n, cube_format, (irradiance_view, pbr), light, (glossy, ggx))
            }),
            atlas: Atlas::new(gpu, n, cube_format, samples, can_resolve),
            first_slot: 1 + 6 * k as u32,
        }
    }
}

/// Faces to re-render in frame `f` (the first `count` entries): all six, or k of them
/// round-robin.
pub fn faces_for_frame(update: CaptureUpdate, f: u64) -> ([u32; 6], usize) {
    let k = match update {
        CaptureUpdate::EveryFrame => 6,
        CaptureUpdate::FacesPerFrame(k) => k.clamp(1, 6) as u64,
    };
    (std::array::from_fn(|i| ((f * k + i as u64) % 6) as u32), k as usize)
}

/// Does the sphere (c, r) reach into cube face `face`'s 90° frustum from `eye`? The face sees
/// the directions whose largest component is its axis: inside its four 45° side planes.
pub fn in_face(face: u32, eye: Vec3, c: Vec3, r: f32) -> bool {
    let q = c - eye;
    if q.length() <= r {
        return true; // the centre is inside the object: every face sees it
    }
    // the face's axis and its unit tangents (the unnormalised cube directions: ±1 components)
    let at = |s: f64, t: f64| crate::probe::layout::cube_dir_f64(face, glam::DVec2::new(s, t)).as_vec3();
    let axis = at(0.5, 0.5);
    let (u, v) = (at(1.0, 0.5) - axis, at(0.5, 1.0) - axis);
    let r2 = r * std::f32::consts::SQRT_2; // the side planes' normals (axis ± u) are √2 long
    q.dot(axis + u) >= -r2 && q.dot(axis - u) >= -r2 && q.dot(axis + v) >= -r2 && q.dot(axis - v) >= -r2
}

/// View-projection of cube face `face` seen from `eye`, in the GPU cube convention: NDC x follows
/// the face's u, NDC y its −v. That basis is left-handed in our right-handed world (cube maps are
/// mirrored), so capture pipelines cull with clockwise front faces.
pub fn face_view_proj(face: u32, eye: Vec3, near: f32, far: f32) -> Mat4 {
    // points on the face plane at distance 1 (cube_dir returns unit vectors)
    let fwd = cube_dir(face, Vec2::splat(0.5));
    let on_plane = |uv: Vec2| {
        let d = cube_dir(face, uv);
        d / d.dot(fwd)
    };
    let right = on_plane(Vec2::new(1.0, 0.5)) - fwd;
    let down = on_plane(Vec2::new(0.5, 1.0)) - fwd;
    let (x, y, z) = (right, -down, -fwd);
    let view = Mat4::from_cols(
        Vec4::new(x.x, y.x, z.x, 0.0),
        Vec4::new(x.y, y.y, z.y, 0.0),
        Vec4::new(x.z, y.z, z.z, 0.0),
        Vec4::new(-x.dot(eye), -y.dot(eye), -z.dot(eye), 1.0),
    );
    Mat4::perspective_rh(std::f32::consts::FRAC_PI_2, 1.0, near, far) * view
}

impl CaptureBuffer {
    pub fn new(
        gpu: &Gpu,
        layouts: &Layouts,
        size: u32,
        format: wgpu::TextureFormat,
        (irradiance, pbr): (&wgpu::TextureView, PbrViews),
        light: Option<&DominantLight>,
        (glossy, ggx): (bool, bool),
    ) -> CaptureBuffer {
        let device = &gpu.device;
        let cube = EnvCube::new(device, size, format);
        let mips = CubeMips::new(gpu, &cube);
        let sh = ShProjection::new(gpu, &cube, crate::ibl::CAPTURE_SH_FACE, light);
        let glossy = glossy.then(|| Glossy::new(gpu, &cube, GlossySamples::for_capture(cube.size), sh.light_param()));
        let glossy_views = match &glossy {
            Some(g) => [&g.cubes[0].cube_view, &g.cubes[1].cube_view],
            None => [&cube.cube_view; 2],
        };
        // a `pbr` owner reads its own capture's GGX rungs; inside captures and elsewhere `pbr`
        // materials read the static probe's (docs/pbr.md, "Captures")
        let ggx = ggx.then(|| Ggx::new(gpu, &cube, sh.light_param(), true));
        let pbr = match &ggx {
            Some(g) => PbrViews {
                sharp: &g.sharp.cube_view,
                rough: &g.rough_view,
                source: g.source().unwrap_or(&cube.cube_view),
                ..pbr
            },
            None => pbr,
        };
        let env = layouts.env_bind(device, &cube.cube_view, &sh.coeffs, irradiance, glossy_views, pbr);
        CaptureBuffer { cube, mips, sh, glossy, ggx, env }
    }
}

/// Where a capture's faces are rendered: six N×N viewports side by side (face f at x = f·N),
/// colour and depth; with MSAA a multisampled colour target resolved into `color`.
pub struct Atlas {
    /// One sample a texel: what is copied into the cube.
    pub color: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub depth: wgpu::TextureView,
    pub samples: u32,
    /// MSAA: the multisampled target the faces are drawn into, resolved into `view` by the
    /// render pass itself (`resolve` None) or by shaders/resolve.wgsl.
    pub samples_view: Option<wgpu::TextureView>,
    pub resolve: Option<super::resolve::Resolve>,
}

impl Atlas {
    pub fn new(gpu: &Gpu, n: u32, format: wgpu::TextureFormat, samples: u32, hardware_resolve: bool) -> Atlas {
        let device = &gpu.device;
        let color = render_target(
            device,
            "capture atlas",
            6 * n,
            n,
            format,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            1,
        );
        let depth = render_target(
            device,
            "capture depth",
            6 * n,
            n,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
            samples,
        );
        let (samples_view, resolve) = if samples > 1 {
            let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
            let view = render_target(device, "capture samples", 6 * n, n, format, usage, samples)
                .create_view(&Default::default());
            let resolve = (!hardware_resolve)
                .then(|| super::resolve::Resolve::new(gpu, &view, samples, 1, ResolveFilter::Box, format));
            (Some(view), resolve)
        } else {
            (None, None)
        };
        Atlas {
            view: color.create_view(&Default::default()),
            depth: depth.create_view(&Default::default()),
            color,
            samples,
            samples_view,
            resolve,
        }
    }

    /// Face `face`'s viewport (x, y, width, height) in an atlas of N = `n`.
    pub fn viewport(face: u32, n: u32) -> [f32; 4] {
        [(face * n) as f32, 0.0, n as f32, n as f32]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The centre of each face's image looks along the face axis, and NDC (x, y) maps to the
    /// face uv the GPU samples: x = 2u − 1, y = 1 − 2v.
    #[test]
    fn face_cameras_match_the_cube_convention() {
        let eye = Vec3::new(0.3, -1.0, 2.0);
        for face in 0..6 {
            let vp = face_view_proj(face, eye, 0.1, 100.0);
            for (u, v) in [(0.5, 0.5), (0.1, 0.2), (0.9, 0.7), (0.25, 0.95)] {
                let d = cube_dir(face, Vec2::new(u, v)).normalize();
                let clip = vp * (eye + 3.0 * d).extend(1.0);
                let ndc = clip.truncate() / clip.w;
                assert!((ndc.x - (2.0 * u - 1.0)).abs() < 1e-4, "face {face} u {u}: ndc.x {}", ndc.x);
                assert!((ndc.y - (1.0 - 2.0 * v)).abs() < 1e-4, "face {face} v {v}: ndc.y {}", ndc.y);
                assert!(ndc.z > 0.0 && ndc.z < 1.0);
            }
        }
    }

    #[test]
    fn a_glossy_capture_is_as_fine_as_its_sharpest_lobe() {
        // rung 0 of a face F holds n = (F/4)²: the face whose rung 0 is at least n
        assert_eq!(glossy_capture_face(1024.0), 128);
        assert_eq!(glossy_capture_face(128.0), 64);
        assert_eq!(glossy_capture_face(4.0), 16);
        assert_eq!(glossy_capture_face(0.0), 16);
        for n in [20.0f32, 300.0, 5000.0] {
            let f = glossy_capture_face(n);
            assert!(crate::ibl::rung_shininess(f, 0) >= n && crate::ibl::rung_shininess(f / 2, 0) < n, "{n}: {f}");
        }
    }

    #[test]
    fn a_face_sees_what_lies_in_its_frustum() {
        let eye = Vec3::new(1.0, 2.0, 3.0);
        // +X is face 0, −X face 1, +Y face 2
        assert!(in_face(0, eye, eye + Vec3::new(5.0, 1.0, -1.0), 0.5));
        assert!(!in_face(1, eye, eye + Vec3::new(5.0, 1.0, -1.0), 0.5));
        assert!(!in_face(2, eye, eye + Vec3::new(5.0, 1.0, -1.0), 0.5));
        // near the 45° edge between +X and +Y, a large sphere reaches into both
        assert!(
            in_face(0, eye, eye + Vec3::new(4.0, 4.2, 0.0), 1.0)
                && in_face(2, eye, eye + Vec3::new(4.0, 4.2, 0.0), 1.0)
        );
        // a sphere around the eye is in every face
        assert!((0..6).all(|f| in_face(f, eye, eye + Vec3::X * 0.1, 1.0)));
    }

    #[test]
    fn round_robin_covers_every_face() {
        for k in 1..=6u32 {
            let mut seen = [0; 6];
            for f in 0..6 {
                let (faces, count) = faces_for_frame(CaptureUpdate::FacesPerFrame(k), f);
                for &face in &faces[..count] {
                    seen[face as usize] += 1;
                }
            }
            assert_eq!(seen, [k; 6], "k = {k}");
        }
        let (all, count) = faces_for_frame(CaptureUpdate::EveryFrame, 7);
        let mut all = all[..count].to_vec();
        all.sort();
        assert_eq!(all, vec![0, 1, 2, 3, 4, 5]);
    }
}
