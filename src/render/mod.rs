//! The frame: dynamic cube captures of the local scene, then the forward pass (the local scene)
//! and the background (the distant scene) into an HDR target. `Renderer` owns every persistent
//! GPU resource, built once; a frame only writes uniforms and encodes passes.

mod atlas;
pub mod budget;
mod capture;
pub mod edge_aa;
mod mesh;
pub mod occluders;
mod pbr;
mod pipelines;
mod resolve;
pub mod silhouette;
mod surfaces;
mod targets;
mod uniforms;

pub use capture::{
    capture_resolution_for, face_view_proj, faces_for_frame, glossy_capture_face, rule_sizes, CAPTURE_SAMPLES,
    CAPTURE_TEXELS_PER_PIXEL,
};
pub use mesh::{GpuVertex, MeshBatch};
pub use uniforms::MAX_LIGHTS;

use crate::error::{Error, Result};
use crate::gpu::{Gpu, PassTimer, TextureReadback};
use crate::ibl::Environment;
use crate::scene::{Mesh, RenderSettings, Scene};
use capture::{Capture, CaptureSet, EnvSource};
use glam::{Mat4, Vec3};
use mesh::{Draw, SceneGeometry};
use pipelines::{Layouts, PassPipelines, Specialisation, DEPTH_FORMAT};
use targets::{CameraResolve, CameraTargets};
use uniforms::{FrameUniform, ObjectUniform, UniformSlots, SLOT};

/// The load op of the colour targets of the camera and the capture faces: their previous
/// content is kept, not cleared, because every sample is written anyway — the background is
/// drawn last over the whole viewport at the far plane (depth test <= against a depth cleared
/// to 1), so what no object covers it covers. A clear costs a full write of the target: 12 ms
/// a frame for the 4× MSAA rgba32float camera target at 1280×720 on llvmpipe
/// (docs/benchmarks.md).
const COVERED: wgpu::LoadOp<wgpu::Color> = wgpu::LoadOp::Load;

/// Format of the camera's HDR targets and of the frame: linear radiance, RGBA32Float.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Near and far planes of the capture cameras.
const CAPTURE_NEAR: f32 = 0.01;
const CAPTURE_FAR: f32 = 1000.0;

/// What frame.json records about anti-aliasing and filtering.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AntialiasingReport {
    /// `[render] msaa` as the scene (or `quality = "auto"`) asked.
    pub msaa_requested: u32,
    /// Samples a pixel actually used (the most the adapter supports, up to the request).
    pub msaa: u32,
    /// k × k camera pixels per output pixel (`[render] supersample`).
    pub supersample: u32,
    /// Fraction of the frame's width and height the camera renders (`[render] resolution_scale`).
    pub resolution_scale: f32,
    /// "none", "hardware box", "shader box" or "shader luminance-weighted" (then a bilinear
    /// upsample when `resolution_scale` < 1).
    pub resolve: &'static str,
    /// Anisotropy clamp of the environment sampler (`[render] anisotropy`).
    pub anisotropy: u32,
    /// Exact (ray-cast) spheres among the draws.
    pub exact_spheres: usize,
    /// The exact spheres' edges are their analytic coverage (one sample a pixel and
    /// `sphere_coverage`; docs/antialiasing.md, "Analytic coverage").
    pub sphere_coverage: bool,
    /// The frame was edge-filtered after its resolve (`[render] edge_aa`; docs/antialiasing.md,
    /// "Edge filtering after the fact").
    pub edge_aa: bool,
    /// The meshes' silhouettes were drawn by their coverage (`[render] mesh_coverage` at one
    /// sample a pixel; docs/antialiasing.md, "Silhouettes of meshes").
    pub mesh_coverage: bool,
}

impl AntialiasingReport {
    fn new(rs: &RenderSettings, samples: u32, resolve: &'static str, exact_spheres: usize) -> AntialiasingReport {
        AntialiasingReport {
            msaa_requested: rs.msaa,
            msaa: samples,
            supersample: rs.supersample,
            resolution_scale: rs.resolution_scale,
            resolve,
            anisotropy: rs.anisotropy,
            exact_spheres,
            sphere_coverage: samples == 1 && rs.sphere_coverage && exact_spheres > 0,
            edge_aa: rs.edge_aa,
            mesh_coverage: false,
        }
    }
}

/// What frame.json records about one live capture.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CaptureReport {
    /// Its owner object or capture point, update policy, face size and the rule that chose it.
    #[serde(flatten)]
    pub plan: capture::CapturePlan,
    /// MSAA samples of the capture's face renders.
    pub msaa: u32,
}

/// Every persistent GPU resource of the frame (pipelines, meshes, uniforms, live captures,
/// targets), built once by [`Renderer::new`]; usually driven through the session, which adds the post chain.
pub struct Renderer {
    /// The meshes' silhouettes by their coverage (`[render] mesh_coverage`).
    silhouette: Option<silhouette::SilhouettePass>,
    /// Frame width in pixels (`camera.width`).
    pub width: u32,
    /// Frame height in pixels (`camera.height`).
    pub height: u32,
    main: PassPipelines,
    capture_pipes: Option<PassPipelines>,
    slots: UniformSlots,
    static_env: wgpu::BindGroup,
    captures: Vec<Capture>,
    env_source: Vec<EnvSource>,
    /// The captures not made, and why (frame.json `captures_skipped`).
    pub captures_not_made: Vec<capture::SkippedCapture>,
    geometry: SceneGeometry,
    /// The frame (what the post chain reads and frame.exr is) and the camera's own targets.
    targets: CameraTargets,
    /// The anti-aliasing actually used (frame.json `antialiasing`).
    pub antialiasing: AntialiasingReport,
    /// The camera target's size: the frame's times `supersample`.
    target_size: (u32, u32),
    readback: TextureReadback,
    /// The static probe: cube, mips and SH (read only once built: renderers of the same probe
    /// and settings may share one: the session layer's `EnvironmentCache`).
    pub environment: std::sync::Arc<Environment>,
    /// Frames encoded so far (scene time, round-robin faces).
    frame_index: u64,
    /// What the captures were last rendered from (object slots, then the capture faces' frame
    /// slots), and how many refreshes in a row saw it: a static scene stops re-rendering them.
    capture_inputs: Vec<u8>,
    capture_settled: u64,
    /// Frames whose live captures were reused instead of re-rendered (a static scene's settle).
    pub captures_skipped: u64,
    /// Which of its two buffers holds each capture's newest content.
    capture_latest: Vec<usize>,
    /// Per capture and face, what the face was last rendered from (`face_key`): a face whose
    /// key is unchanged is kept, not re-rendered.
    face_keys: Vec<[Vec<u8>; 6]>,
    /// Capture faces re-rendered and kept so far (bench and tests: `face_counts`).
    faces_rendered: u64,
    faces_kept: u64,
    /// Each capture's content version (+1 a refresh): a face that shows a mirror changes with it.
    capture_versions: Vec<u64>,
    /// Each object's bounding sphere at rest (centre, radius): what a face's frustum tests.
    object_bounds: Vec<(Vec3, f32)>,
    /// Each object's draws (their uniform slots), for the face keys.
    object_draws: Vec<Vec<usize>>,
    /// Scratch of `encode_frame`, reused: a face's key as built this frame.
    key_scratch: Vec<u8>,
    /// Per-frame scratch (reused, not reallocated): object transforms and capture positions.
    models: Vec<Mat4>,
    uniform_bytes: Vec<u8>,
    object_bytes: Vec<u8>,
    object_positions: Vec<Vec3>,
    capture_positions: Vec<Vec3>,
    /// The live occluders (docs/occlusion.md), moved every frame.
    occluders: occluders::Occluders,
    /// Per draw: it takes the static occluders live (it has no bake of them); it takes no live
    /// occluder at all (lit by its own capture).
    live_static: Vec<(bool, bool)>,
    /// The surfaces' textures and bind groups (group 3).
    surfaces: surfaces::Surfaces,
    /// The draws that may blend (glTF BLEND, and exact spheres and planes: their analytic
    /// coverage), planes first, then farthest from the camera first: those a pass blends are drawn after the opaque ones and
    /// the background (re-sorted every frame as objects move; `PassPipelines::late`).
    blend_order: Vec<usize>,
}

/// Refreshes of a static scene's captures when they see each other: each adds one bounce of
/// mirror-in-mirror, each bounce a smaller image than the last.
pub const STATIC_BOUNCES: u64 = 8;

impl Renderer {
    /// Builds every pipeline, buffer and target for `scene` and its `meshes` (from
    /// [`crate::scene::build_meshes`]), lit by `environment`. Fails when the scene has too many
    /// lights ([`MAX_LIGHTS`]) or a target would exceed the adapter's limits.
    pub fn new(
        gpu: &Gpu,
        scene: &Scene,
        meshes: &[Mesh],
        environment: std::sync::Arc<Environment>,
    ) -> Result<Renderer> {
        let device = &gpu.device;
        let (width, height) = (scene.camera.width, scene.camera.height);
        uniforms::check_lights(scene)?;
        let cube_format = environment.cube.format;
        let rs = &scene.render;
        let diffuse_mode = rs.diffuse.gpu_code();
        let samples = gpu.msaa_samples(rs.msaa, &[HDR_FORMAT, DEPTH_FORMAT, cube_format]);
        let target_size = targets::target_size(device, scene)?;
        // --- geometry: one vertex and one index buffer for the whole scene (rest pose), a draw a mesh
        let mut geometry = SceneGeometry::new(device, scene, meshes);
        let layouts = Layouts::new(gpu);
        let texture_bytes = surfaces::Surfaces::bytes_of(meshes);
        let max = device.limits().max_texture_dimension_2d;
        if geometry.atlas.width > max {
            return Err(Error::Unsupported(format!(
                "{}: render.occlusion_grid = {}: the planes' occlusion grids need a {}-texel atlas, over this \
                 adapter's limit {max} (fewer planes or a coarser grid)",
                scene.source_path.display(),
                scene.render.occlusion_grid,
                geometry.atlas.width
            )));
        }
        let keys: Vec<_> = geometry.draws.iter().map(|d| d.pipeline).collect();
        let occluders = occluders::Occluders::new(scene, meshes);
        let live_occlusion = occluders.any(scene);
        let spec = |samples| Specialisation {
            diffuse_mode,
            samples,
            reflection_taps: rs.reflection_taps,
            specular_samples: rs.specular_samples,
            rim_samples: rs.rim_samples,
            parallax_steps: rs.parallax_steps,
            sphere_coverage: rs.sphere_coverage,
            live_occlusion,
            sphere_depth: gpu.sphere_depth(),
        };
        let main = PassPipelines::new(gpu, &layouts, HDR_FORMAT, cube_format, false, &spec(samples), &keys);
        // the static irradiance cube, or a stand-in that is never sampled
        let irradiance_view = &environment.irradiance.as_ref().unwrap_or(&environment.cube).cube_view;
        let pbr_inputs = pbr::PbrInputs::new(gpu, scene.materials.iter().any(|m| m.pbr()));
        let pbr_views = pbr_inputs.views(&environment);
        // --- captures: one per reflective object (unless opted out), one per capture point
        let light = environment.dominant.as_ref();
        let camera_bytes = budget::camera_bytes((width, height), target_size, samples);
        let captures = CaptureSet::new(
            gpu,
            &layouts,
            scene,
            meshes,
            &geometry.draws,
            cube_format,
            irradiance_view,
            pbr_views,
            light,
            live_occlusion,
            |captures| budget::check(scene, camera_bytes, samples, captures, texture_bytes).map_err(Error::Unsupported),
        )?;
        // --- surface textures (within the budget just checked): each image once, a bind group
        // per surface
        let surfaces = surfaces::Surfaces::new(gpu, &layouts.surface, meshes);
        for (d, &s) in geometry.draws.iter_mut().zip(&surfaces.of_mesh) {
            d.surface = s;
        }
        // --- uniforms: frame slots (camera, then six per capture), lights, one slot per draw
        let slots = UniformSlots::new(
            gpu,
            &layouts.frame,
            &layouts.object,
            scene,
            captures.captures.len(),
            geometry.draws.len(),
            &geometry.atlas,
        );
        let static_env = layouts.env_bind(
            device,
            &environment.cube.cube_view,
            &environment.sh.coeffs,
            irradiance_view,
            environment.glossy_views(),
            pbr_views,
        );
        // --- targets: the frame, and the camera's own target when it has more samples
        let (targets, resolve) = CameraTargets::new(gpu, scene, samples, target_size);
        let mut antialiasing = AntialiasingReport::new(rs, samples, resolve, geometry.exact_spheres());
        let silhouette = targets.silhouette_in.as_ref().map(|(input, _)| {
            silhouette::SilhouettePass::new(gpu, silhouette::mesh_edges(meshes), input, &targets.depth_view, HDR_FORMAT)
        });
        antialiasing.mesh_coverage = silhouette.as_ref().is_some_and(|s| !s.meshes.is_empty());
        let readback = TextureReadback::new(device, "hdr readback", width, height, 1, 16);

        let n_captures = captures.captures.len();
        let live_static = geometry
            .draws
            .iter()
            .map(|d| {
                let own = scene.lit_by_own_capture(meshes, d.object);
                (occluders::receives_static(scene, d.object) && !own, own)
            })
            .collect();
        gpu.queue.write_buffer(&slots.occluder_buffer, 0, bytemuck::bytes_of(&occluders.uniform));
        let object_draws = (0..scene.objects.len())
            .map(|i| geometry.draws.iter().enumerate().filter(|(_, d)| d.object == i).map(|(s, _)| s).collect())
            .collect();
        let mut renderer = Renderer {
            width,
            height,
            main,
            capture_pipes: captures.pipes,
            slots,
            static_env,
            captures: captures.captures,
            env_source: captures.env_source,
            captures_not_made: captures.skipped,
            geometry,
            targets,
            silhouette,
            antialiasing,
            target_size,
            readback,
            environment,
            frame_index: 0,
            capture_inputs: Vec::new(),
            capture_settled: 0,
            captures_skipped: 0,
            // (the capture history: `restart` below starts it)
            capture_latest: Vec::new(),
            face_keys: Vec::new(),
            faces_rendered: 0,
            faces_kept: 0,
            capture_versions: Vec::new(),
            object_bounds: crate::scene::bounding_spheres(scene, meshes),
            object_draws,
            key_scratch: Vec::new(),
            models: Vec::with_capacity(scene.objects.len()),
            object_bytes: Vec::new(),
            object_positions: Vec::with_capacity(scene.objects.len()),
            uniform_bytes: Vec::new(),
            capture_positions: Vec::with_capacity(n_captures),
            occluders,
            live_static,
            surfaces,
            blend_order: Vec::new(),
        };
        renderer.restart(gpu, scene)?;
        Ok(renderer)
    }

    /// Take `scene` in place (`Session::apply_live`): it has this renderer's structure
    /// (src/scene/live.rs) and other live values, which the renderer reads every frame. False
    /// where those values change the captures the scene needs (a camera that sizes them
    /// otherwise, a `pbr` material made metal): it needs a renderer of its own. Else the
    /// captures' records take the new sizing rules and the frames start over at 0.
    pub fn adopt(&mut self, gpu: &Gpu, scene: &Scene, meshes: &[Mesh]) -> Result<bool> {
        uniforms::check_lights(scene)?;
        let (plans, skipped) = capture::plans(scene, meshes);
        let key = |p: &capture::CapturePlan| (p.owner, p.point, p.update, p.resolution);
        let same_plans =
            plans.len() == self.captures.len() && plans.iter().zip(&self.captures).all(|(p, c)| key(p) == key(&c.plan));
        let json = |v: &[capture::SkippedCapture]| serde_json::to_string(v).unwrap_or_default();
        if !same_plans || json(&skipped) != json(&self.captures_not_made) {
            return Ok(false);
        }
        for (c, p) in self.captures.iter_mut().zip(plans) {
            c.plan.rule = p.rule;
        }
        self.restart(gpu, scene)?;
        Ok(true)
    }

    /// Start at frame 0: the captures' history is (re)set and they are primed (a new renderer,
    /// and `adopt`).
    fn restart(&mut self, gpu: &Gpu, scene: &Scene) -> Result<()> {
        let n = self.captures.len();
        self.frame_index = 0;
        self.capture_inputs.clear();
        self.capture_settled = 0;
        self.captures_skipped = 0;
        self.capture_latest = vec![1; n];
        self.face_keys = vec![Default::default(); n];
        (self.faces_rendered, self.faces_kept) = (0, 0);
        self.capture_versions = vec![0; n];
        self.prime_captures(gpu, scene)
    }

    /// Fill every capture's "previous" buffer (read by frame 0) with a full capture at t = 0 in
    /// which all reflective objects show the static probe.
    fn prime_captures(&mut self, gpu: &Gpu, scene: &Scene) -> Result<()> {
        if self.captures.is_empty() {
            return Ok(());
        }
        self.update_uniforms(&gpu.queue, scene, 0.0);
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let mut timer = PassTimer::disabled();
        for k in 0..self.captures.len() {
            self.encode_capture(&mut encoder, &mut timer, k, &[0, 1, 2, 3, 4, 5], 1, None, None);
        }
        gpu.queue.submit([encoder.finish()]);
        gpu.wait()
    }

    /// Object transforms, capture positions and all uniform slots for time `t`.
    fn update_uniforms(&mut self, queue: &wgpu::Queue, scene: &Scene, t: f32) {
        self.models.clear();
        self.models.extend((0..scene.objects.len()).map(|i| scene.object_transform(i, t)));
        if let Some(sil) = &mut self.silhouette {
            sil.update(queue, &scene.camera, &self.models);
        }
        self.object_positions.clear();
        self.object_positions
            .extend(scene.objects.iter().zip(&self.models).map(|(o, m)| m.transform_point3(o.pivot())));
        self.capture_positions.clear();
        for c in &self.captures {
            let p = match (c.plan.owner, c.plan.point) {
                (Some(i), _) => self.object_positions[i],
                (None, Some(k)) => scene.capture_point_position(k, t),
                _ => Vec3::ZERO,
            };
            self.capture_positions.push(p);
        }
        let eye = scene.camera.position;
        let models = &self.models;
        let distance = |i: usize| {
            let d = &self.geometry.draws[i];
            models[d.object].transform_point3(d.centre).distance_squared(eye)
        };
        self.blend_order.clear();
        self.blend_order.extend((0..self.geometry.draws.len()).filter(|&i| {
            let key = self.geometry.draws[i].pipeline;
            key.blend || key.variant.is_sphere() || key.plane
        }));
        // planes first (what stands on them blends over them), then back to front
        let plane = |i: usize| !self.geometry.draws[i].pipeline.plane;
        self.blend_order
            .sort_by(|&a, &b| plane(a).cmp(&plane(b)).then(distance(b).total_cmp(&distance(a))).then(a.cmp(&b)));
        let mut bytes = std::mem::take(&mut self.object_bytes);
        bytes.clear();
        for (d, &live) in self.geometry.draws.iter().zip(&self.live_static) {
            // the capture the camera pass reads for it (a capture pass reading the static probe
            // instead finds AT_INFINITY there: no correction)
            let capture = match self.env_source[d.object] {
                EnvSource::Static => None,
                EnvSource::Own(k) => Some(self.capture_positions[k]),
                EnvSource::Nearest => self.nearest_capture(d.object).map(|k| self.capture_positions[k]),
            }
            .filter(|_| scene.render.parallax_steps > 0);
            let u = ObjectUniform::new(
                self.models[d.object],
                &scene.materials[d.material],
                d.sphere,
                d.plane,
                live,
                capture,
            );
            uniforms::push_slot(&mut bytes, &u);
        }
        self.object_bytes = bytes;
        // static occluders were written once, at creation
        if self.occluders.moves() {
            self.occluders.update(&self.models);
            queue.write_buffer(&self.slots.occluder_buffer, 0, bytemuck::bytes_of(&self.occluders.uniform));
        }
        if !self.object_bytes.is_empty() {
            queue.write_buffer(&self.slots.object_buffer, 0, &self.object_bytes);
        }
        let bytes = &mut self.uniform_bytes;
        bytes.clear();
        uniforms::push_slot(bytes, &FrameUniform::camera(&scene.camera, scene, self.target_size));
        for (&p, c) in self.capture_positions.iter().zip(&self.captures) {
            for f in 0..6 {
                let view_proj = face_view_proj(f, p, CAPTURE_NEAR, CAPTURE_FAR);
                let viewport = capture::Atlas::viewport(f, c.plan.resolution);
                uniforms::push_slot(bytes, &FrameUniform::new(view_proj, p, scene, true, viewport));
            }
        }
        queue.write_buffer(&self.slots.frame_buffer, 0, bytes);
    }

    /// The environment draw `d` sees; `buffer` is the capture buffer to read (None: the static
    /// probe for every draw, used while priming). Inside capture passes diffuse objects keep the
    /// static probe's SH: taking it from captures would feed a capture back into itself, and a
    /// static scene would then change from frame to frame.
    fn env_for(&self, d: &Draw, buffers: Option<&[usize]>, in_capture: bool) -> &wgpu::BindGroup {
        let Some(b) = buffers else { return &self.static_env };
        match self.env_source[d.object] {
            EnvSource::Static => &self.static_env,
            EnvSource::Own(k) => &self.captures[k].buffers[b[k]].env,
            EnvSource::Nearest if in_capture => &self.static_env,
            EnvSource::Nearest => {
                let k = self.nearest_capture(d.object).unwrap_or(0);
                &self.captures[k].buffers[b[k]].env
            }
        }
    }

    /// What face `face` of capture `k` shows this frame, as bytes into `key` — its centre, and
    /// for each object in its frustum the object's uniform slots (transform, material) and, for
    /// one with a capture of its own, that capture's version (`versions`).
    fn face_key(&self, k: usize, face: u32, versions: &[u64], key: &mut Vec<u8>) {
        let eye = self.capture_positions[k];
        key.clear();
        key.extend_from_slice(bytemuck::bytes_of(&eye.to_array()));
        for i in self.face_objects(k, face) {
            key.extend_from_slice(&(i as u64).to_le_bytes());
            if let EnvSource::Own(j) = self.env_source[i] {
                key.extend_from_slice(&versions[j].to_le_bytes());
            }
            for &slot in &self.object_draws[i] {
                let at = slot * SLOT as usize;
                key.extend_from_slice(&self.object_bytes[at..at + SLOT as usize]);
            }
        }
    }

    /// The objects whose bounding sphere reaches into face `face` of capture `k` this frame
    /// (its owner left out: an object does not see itself in its own capture).
    fn face_objects(&self, k: usize, face: u32) -> impl Iterator<Item = usize> + '_ {
        let (eye, owner) = (self.capture_positions[k], self.captures[k].plan.owner);
        // (2 % wider: an exact sphere's bounding mesh stands out of the sphere by its tessellation)
        self.object_bounds.iter().enumerate().filter_map(move |(i, &(c, r))| {
            (Some(i) != owner && capture::in_face(face, eye, self.models[i].transform_point3(c), 1.02 * r)).then_some(i)
        })
    }

    /// Capture faces re-rendered and kept (unchanged) over the frames so far.
    pub fn face_counts(&self) -> (u64, u64) {
        (self.faces_rendered, self.faces_kept)
    }

    /// The live capture nearest object `object` this frame.
    fn nearest_capture(&self, object: usize) -> Option<usize> {
        let p = self.object_positions[object];
        (0..self.capture_positions.len()).min_by(|&a, &b| {
            p.distance_squared(self.capture_positions[a]).total_cmp(&p.distance_squared(self.capture_positions[b]))
        })
    }

    fn draw_scene<'a>(
        &'a self,
        pass: &mut wgpu::RenderPass<'a>,
        pipes: &'a PassPipelines,
        frame_slot: u32,
        skip_object: Option<usize>,
        env_buffers: Option<&[usize]>,
        visible: Option<&[bool]>,
    ) {
        pass.set_bind_group(0, &self.slots.frame_bind, &[frame_slot * SLOT as u32]);
        pass.set_vertex_buffer(0, self.geometry.vertices.slice(..));
        pass.set_index_buffer(self.geometry.indices.slice(..), wgpu::IndexFormat::Uint32);
        let draw = |pass: &mut wgpu::RenderPass<'a>, i: usize, pipeline: &'a wgpu::RenderPipeline| {
            let d = &self.geometry.draws[i];
            if Some(d.object) == skip_object || visible.is_some_and(|v| !v[d.object]) {
                return; // an object does not see itself in its own capture, nor a face what is outside it
            }
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, &self.slots.object_bind, &[i as u32 * SLOT as u32]);
            pass.set_bind_group(2, self.env_for(d, env_buffers, frame_slot > 0), &[]);
            pass.set_bind_group(3, self.surfaces.bind(d.surface), &[]);
            let batch = if frame_slot > 0 { &d.capture_batch } else { &d.batch };
            pass.draw_indexed(batch.first_index..batch.first_index + batch.index_count, batch.base_vertex, 0..1);
        };
        // the opaque draws' depth first where it pays (pipelines::prepassed), then their shading
        for (i, d) in self.geometry.draws.iter().enumerate() {
            if let Some(prepass) = pipes.prepass(d.pipeline) {
                draw(pass, i, prepass);
            }
        }
        for (i, d) in self.geometry.draws.iter().enumerate() {
            if !pipes.late(d.pipeline) {
                draw(pass, i, pipes.forward(d.pipeline));
            } else if let Some(inside) = pipes.interior(d.pipeline) {
                draw(pass, i, inside); // a covered plane's interior (pipelines::interior)
            }
        }
        // the distant scene behind everything opaque (depth test at the far plane)
        pass.set_pipeline(&pipes.background);
        pass.set_bind_group(1, &self.slots.object_bind, &[0]);
        pass.set_bind_group(2, &self.static_env, &[]);
        pass.set_bind_group(3, self.surfaces.bind(0), &[]);
        pass.draw(0..3, 0..1);
        // then what is blended over it, back to front
        for &i in self.blend_order.iter().filter(|&&i| pipes.late(self.geometry.draws[i].pipeline)) {
            draw(pass, i, pipes.forward(self.geometry.draws[i].pipeline));
        }
    }

    /// Render `faces` of capture `k` into buffer `write` (the others copied from its other
    /// buffer), reading the other captures from the buffers `read` names (None: the static
    /// probe) and drawing in each face only the objects `visible` gives for it (None: all),
    /// then rebuild its mips and SH.
    #[allow(clippy::too_many_arguments)]
    fn encode_capture(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut PassTimer,
        k: usize,
        faces: &[u32],
        write: usize,
        read: Option<&[usize]>,
        visible: Option<&[Vec<bool>; 6]>,
    ) {
        let c = &self.captures[k];
        let pipes = self.capture_pipes.as_ref().expect("capture pipelines exist when captures do");
        let target = &c.buffers[write];
        if faces.len() < 6 {
            // faces not re-rendered this frame keep last frame's content
            let size = wgpu::Extent3d { width: c.plan.resolution, height: c.plan.resolution, depth_or_array_layers: 6 };
            encoder.copy_texture_to_texture(
                c.buffers[1 - write].cube.texture.as_image_copy(),
                target.cube.texture.as_image_copy(),
                size,
            );
        }
        // All faces in one render pass, side by side in an atlas (one viewport each): on
        // llvmpipe every render pass costs ~0.6 ms of its own. Then copy them into the cube.
        let n = c.plan.resolution;
        let hardware_resolve = c.atlas.samples_view.is_some() && c.atlas.resolve.is_none();
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("capture faces"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: c.atlas.samples_view.as_ref().unwrap_or(&c.atlas.view),
                    depth_slice: None,
                    resolve_target: hardware_resolve.then_some(&c.atlas.view),
                    ops: wgpu::Operations { load: COVERED, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &c.atlas.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: timer.render_pass("capture_faces"),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            for &face in faces {
                let [x, y, w, h] = capture::Atlas::viewport(face, n);
                pass.set_viewport(x, y, w, h, 0.0, 1.0);
                pass.set_scissor_rect(face * n, 0, n, n);
                let seen = visible.map(|v| v[face as usize].as_slice());
                self.draw_scene(&mut pass, pipes, c.first_slot + face, c.plan.owner, read, seen);
            }
        }
        if let Some(resolve) = &c.atlas.resolve {
            resolve.encode(encoder, &c.atlas.view, timer, "capture_resolve");
        }
        for &face in faces {
            encoder.copy_texture_to_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &c.atlas.color,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: face * n, y: 0, z: 0 },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &target.cube.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 0, z: face },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d { width: n, height: n, depth_or_array_layers: 1 },
            );
        }
        target.mips.encode_labeled(encoder, &target.cube, timer, "capture_mips");
        if let (Some(glossy), Some(newer)) = (&target.glossy, &c.buffers[1 - write].glossy) {
            // only the faces re-rendered are prefiltered again (Glossy::set_faces)
            if faces.len() < 6 {
                glossy.copy_from(encoder, newer);
            }
            glossy.encode(encoder, timer, "capture_glossy");
        }
        if let Some(ggx) = &target.ggx {
            ggx.encode(encoder, timer, "capture_ggx");
        }
        target.sh.encode_labeled(encoder, timer, "capture_sh");
    }

    /// Record frame number `frame_index` at time `t`: captures, then the camera view.
    pub fn encode_frame(
        &mut self,
        queue: &wgpu::Queue,
        scene: &Scene,
        t: f32,
        encoder: &mut wgpu::CommandEncoder,
        timer: &mut PassTimer,
    ) {
        self.update_uniforms(queue, scene, t);
        let f = self.frame_index;
        if self.captures_need_refresh() {
            // every capture reads the others as the last frame left them
            let read = self.capture_latest.clone();
            let versions = self.capture_versions.clone();
            for k in 0..self.captures.len() {
                let (faces, count) = faces_for_frame(self.captures[k].plan.update, f);
                // a face is re-rendered only when what it shows changed (docs/reflections.md,
                // "Re-rendering what changed")
                let mut dirty = Vec::with_capacity(6);
                let mut visible: [Vec<bool>; 6] = Default::default();
                let mut key = std::mem::take(&mut self.key_scratch);
                for &face in &faces[..count] {
                    self.face_key(k, face, &versions, &mut key);
                    let kept = &mut self.face_keys[k][face as usize];
                    if *kept != key {
                        kept.clone_from(&key);
                        let mut seen = vec![false; self.object_bounds.len()];
                        self.face_objects(k, face).for_each(|i| seen[i] = true);
                        visible[face as usize] = seen;
                        dirty.push(face);
                    }
                }
                self.key_scratch = key;
                self.faces_rendered += dirty.len() as u64;
                self.faces_kept += (count - dirty.len()) as u64;
                if dirty.is_empty() {
                    continue;
                }
                let write = 1 - self.capture_latest[k];
                if let Some(glossy) = &self.captures[k].buffers[write].glossy {
                    glossy.set_faces(queue, &dirty);
                }
                self.encode_capture(encoder, timer, k, &dirty, write, Some(&read), Some(&visible));
                self.capture_latest[k] = write;
                self.capture_versions[k] += 1;
            }
        } else if !self.captures.is_empty() {
            self.captures_skipped += 1;
        }
        {
            let t = &self.targets;
            let resolve_target = match &t.resolve {
                CameraResolve::Hardware => Some(t.frame_in()),
                CameraResolve::Upscale { low: Some((low, None)), .. } => Some(low),
                _ => None,
            };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("forward"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: t.color_view.as_ref().unwrap_or(t.frame_in()),
                    depth_slice: None,
                    resolve_target,
                    ops: wgpu::Operations { load: COVERED, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &t.depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        // the silhouette pass depth-tests against it
                        store: if self.silhouette.is_some() { wgpu::StoreOp::Store } else { wgpu::StoreOp::Discard },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: timer.render_pass("forward+background"),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            self.draw_scene(&mut pass, &self.main, 0, None, Some(&self.capture_latest), None);
        }
        match &self.targets.resolve {
            CameraResolve::Shader(resolve) => resolve.encode(encoder, self.targets.frame_in(), timer, "resolve"),
            CameraResolve::Upscale { up, low } => {
                if let Some((low, Some(resolve))) = low {
                    resolve.encode(encoder, low, timer, "resolve");
                }
                up.encode(encoder, self.targets.frame_in(), timer, "upsample");
            }
            _ => {}
        }
        if let Some(sil) = &self.silhouette {
            let (frame, view) = self.targets.silhouette_out();
            sil.encode(encoder, frame, view, timer);
        }
        if let Some(aa) = &self.targets.edge_aa {
            aa.encode(encoder, &self.targets.hdr_view, timer);
        }
        self.frame_index += 1;
    }

    /// Whether this frame must re-render the captures. Nothing a capture sees depends on the
    /// camera, so when the object uniforms and the capture faces' frame uniforms are the bytes
    /// the last refresh used, a refresh would repeat it — once every capture has been rendered
    /// from them enough times for each bounce between captures (one refresh a capture) and each
    /// round-robin face to land. Exact for one capture (its frames are the same bytes either
    /// way); mirrors that see each other stop after [`STATIC_BOUNCES`] bounces.
    fn captures_need_refresh(&mut self) -> bool {
        if self.captures.is_empty() {
            return false;
        }
        let capture_slots = &self.uniform_bytes[(SLOT as usize).min(self.uniform_bytes.len())..];
        let same = self.capture_inputs.len() == self.object_bytes.len() + capture_slots.len()
            && self.capture_inputs[..self.object_bytes.len()] == self.object_bytes[..]
            && self.capture_inputs[self.object_bytes.len()..] == capture_slots[..];
        if !same {
            self.capture_inputs.clear();
            self.capture_inputs.extend_from_slice(&self.object_bytes);
            self.capture_inputs.extend_from_slice(capture_slots);
            self.capture_settled = 0;
        }
        let rounds =
            self.captures.iter().map(|c| 6u64.div_ceil(faces_for_frame(c.plan.update, 0).1 as u64)).max().unwrap_or(1);
        // one capture sees no other capture: one refresh is its final content; between mirrors
        // each refresh adds a bounce, and STATIC_BOUNCES of them are kept
        let bounces = if self.captures.len() == 1 { 1 } else { STATIC_BOUNCES };
        let needed = bounces * rounds;
        if self.capture_settled >= needed {
            return false;
        }
        self.capture_settled += 1;
        true
    }

    /// Face edge in texels of the first live capture; `None` without captures.
    pub fn capture_resolution(&self) -> Option<u32> {
        self.captures.first().map(|c| c.plan.resolution)
    }

    /// Every live capture: its owner, face size and why, samples (frame.json).
    pub fn capture_reports(&self) -> Vec<CaptureReport> {
        self.captures.iter().map(|c| CaptureReport { plan: c.plan.clone(), msaa: c.atlas.samples }).collect()
    }

    /// Number of live cube captures (reflective objects with `capture` on, and capture points).
    pub fn capture_count(&self) -> usize {
        self.captures.len()
    }

    /// Frames encoded so far (the next frame's index).
    pub fn frame_index(&self) -> u64 {
        self.frame_index
    }

    /// Record the copy of the HDR frame into the readback buffer.
    pub fn encode_readback(&self, encoder: &mut wgpu::CommandEncoder) {
        self.readback.encode(encoder, &self.targets.hdr, 0);
    }

    /// The linear HDR frame (`width × height` RGBA, row 0 on top), read back after
    /// `encode_readback` was submitted.
    pub fn read_hdr(&self, gpu: &Gpu) -> Result<Vec<[f32; 4]>> {
        self.readback.read_rgba(gpu)
    }

    /// View of the HDR frame texture ([`HDR_FORMAT`], frame size) that the post chain reads.
    pub fn hdr_view(&self) -> &wgpu::TextureView {
        &self.targets.hdr_view
    }
}
