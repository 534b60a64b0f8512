//! One loaded scene on the GPU: scene file → probe → environment (cube, mips, SH) → renderer.
//! Shared by `ibl render`, `ibl bench`, the desktop app and programs that embed the renderer
//! (examples/offscreen).

use crate::error::{Error, Result};
use crate::gpu::{Gpu, PassTimer, PassTimes};
use crate::ibl::{Environment, Prefiltered, SourceImage};
use crate::post::{PostChain, PostReport};
pub use crate::probe::setup::MAX_AUTO_CUBE;
use crate::probe::setup::{auto_cube_size, load_prefiltered, uniform_probe};
use crate::probe::{self, Image, Layout, LoadedProbe};
use crate::quality;
use crate::render::Renderer;
use crate::scene::{self, ProbeSource, Scene};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// One frame read back from the GPU (row 0 on top): the renderer's HDR image and what the post
/// chain made of it.
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR radiance (frame.exr), before any post-processing.
    pub rgba: Vec<[f32; 4]>,
    /// Display-linear result of the post chain (post.exr; frame.png is its sRGB encoding).
    pub display: Vec<[f32; 4]>,
    /// What the post chain measured (exposure).
    pub post: PostReport,
}

impl Frame {
    /// Linear HDR RGBA of pixel (x, y): column x, row y (row 0 on top).
    pub fn pixel(&self, x: u32, y: u32) -> [f32; 4] {
        self.rgba[(y * self.width + x) as usize]
    }
    /// The HDR frame as RGB, alpha dropped, rows top to bottom.
    pub fn rgb(&self) -> Vec<[f32; 3]> {
        self.rgba.iter().map(|p| [p[0], p[1], p[2]]).collect()
    }
}

/// What the dump records about the probe.
#[derive(Debug, Clone, Serialize)]
pub struct ProbeInfo {
    /// The probe file (for six faces the +X face; `uniform` for a uniform colour or no probe).
    pub source: String,
    /// Its layout, `Debug` form of [`Layout`] (`LatLong`, `Faces`, …).
    pub layout: String,
    /// Width of the decoded image in texels.
    pub width: u32,
    /// Height of the decoded image in texels.
    pub height: u32,
    /// Edge in texels of the cube map the probe was resampled to.
    pub cube_size: u32,
    /// How `cube_size` was chosen (the rule of [`auto_cube_size`], or the scene's key).
    pub cube_size_rule: String,
    /// Radiance multiplier (`probe.intensity`).
    pub intensity: f32,
    /// Rotation about +Y in degrees (`probe.rotation_y_deg`).
    pub rotation_y_deg: f32,
    /// Texels replaced because they were NaN, ±Inf or negative.
    pub replaced_nan: u64,
    /// Channel values that were +Inf.
    pub replaced_pos_inf: u64,
    /// Channel values that were −Inf.
    pub replaced_neg_inf: u64,
    /// Channel values that were finite and negative.
    pub replaced_negative: u64,
    /// The file's own size when it was box-reduced on load to fit the upload budget
    /// (docs/stability.md, "Large probes"); `null` at full resolution.
    pub reduced_from: Option<(u32, u32)>,
    /// The light taken out of the SH and shaded as a directional light (docs/stability.md);
    /// `null` where the probe has none (or a prefiltered folder supplies the SH).
    pub dominant_light: Option<crate::ibl::DominantLight>,
}

/// One scene loaded on the GPU, ready to render frames: [`Prepared::load`] (CPU) then
/// [`Session::upload`] (GPU), or [`Session::load`] for both.
pub struct Session {
    /// The scene as the renderer reads it: the user's, resolved (the choices of
    /// `quality = "auto"` and `occlusion = "auto"` applied).
    pub scene: Scene,
    /// The user's scene as given, never changed by the resolve step: what "Save scene" writes.
    pub source: Scene,
    /// The frame renderer (captures, forward pass, background, resolve).
    pub renderer: Renderer,
    /// The compute post chain (docs/post.md).
    pub post: PostChain,
    /// What frame.json records about the probe.
    pub probe: ProbeInfo,
    /// What `[render] quality` chose or predicts (frame.json `quality`).
    pub quality: quality::Report,
    /// The baked ambient occlusion (`[render] occlusion = "baked"`), for frame.json.
    pub occlusion: Option<crate::bake::BakeReport>,
    /// Why the occlusion mode is what it is (frame.json `occlusion_rule`).
    pub occlusion_rule: String,
    /// What each glTF object's file gave (frame.json `gltf`, src/scene/gltf_report.rs).
    pub gltf: Vec<scene::GltfReport>,
    /// GPU (or CPU) times of the one-off environment build.
    pub setup_times: PassTimes,
    /// Frames per second of a sequence: time of frame f is f / fps.
    pub fps: f32,
    timer: PassTimer,
}

/// The last environment a [`Session::upload_cached`] built, with what it was built from.
#[derive(Default)]
pub struct EnvironmentCache {
    last: Option<(u64, std::sync::Arc<Environment>, PassTimes)>,
}

/// What the static environment is built from, hashed: the probe's texels (not its file name: a
/// rewritten file is another probe), layout and size, cube size, rotation, intensity, the
/// prefiltered folder's SH and irradiance, and the settings that add to it.
fn environment_key(p: &Prepared) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let img = &p.probe.image;
    (img.width, img.height, format!("{:?}", p.probe.layout)).hash(&mut h);
    h.write(bytemuck::cast_slice(&img.data));
    (p.info.cube_size, p.info.rotation_y_deg.to_bits(), p.info.intensity.to_bits()).hash(&mut h);
    match &p.prefiltered {
        Some((sh, irr)) => {
            sh.iter().flatten().map(|c| c.to_bits()).for_each(|b| b.hash(&mut h));
            h.write(bytemuck::cast_slice(&irr.data));
        }
        None => 0u8.hash(&mut h),
    }
    let r = &p.scene.render;
    (r.dominant_light, r.diffuse == scene::DiffuseMethod::IrradianceMap).hash(&mut h);
    (p.scene.materials.iter().any(|m| m.glossy()), p.scene.materials.iter().any(|m| m.pbr())).hash(&mut h);
    h.finish()
}

/// The CPU half of loading: scene parsed and validated, meshes built, probe decoded. Done before
/// any GPU work so that bad input fails fast and never depends on the adapter.
pub struct Prepared {
    /// The scene resolved: the user's, with the choices of `quality = "auto"` and
    /// `occlusion = "auto"` applied. The renderer reads this one.
    pub scene: Scene,
    /// The user's scene as given (immutable input of the resolve step), with the materials its
    /// glTF models bring (named `<object>/<material>`).
    pub source: Scene,
    /// Its meshes ([`scene::build_meshes`]), world space at rest.
    pub meshes: Vec<scene::Mesh>,
    /// The decoded, sanitised probe (for `color`, a small uniform lat-long image; black without
    /// `[probe]`).
    pub probe: LoadedProbe,
    /// What frame.json records about the probe.
    pub info: ProbeInfo,
    /// SH (9 × rgb, intensity applied) and irradiance strip of a prefiltered probe folder.
    pub prefiltered: Option<([[f32; 3]; 9], Image)>,
    /// What `[render] quality` chose (or predicts for the manual settings), for frame.json.
    pub quality: quality::Report,
    /// The baked ambient occlusion, when the scene asks for it (src/bake/mod.rs).
    pub occlusion: Option<crate::bake::BakeReport>,
    /// Why `occlusion` is what it is (`auto`'s choice, or the file's), for frame.json.
    pub occlusion_rule: String,
    /// Problems that did not stop the load (e.g. NaN texels replaced), one line each: the
    /// caller shows them (the library prints nothing).
    pub warnings: Vec<String>,
    /// What each glTF object's file gave (frame.json `gltf`).
    pub gltf: Vec<scene::GltfReport>,
}

impl Prepared {
    /// Load a scene; `size` overrides the camera's width and height.
    pub fn load(scene_path: &Path, size: Option<(u32, u32)>) -> Result<Prepared> {
        Prepared::load_with(scene_path, size, &[])
    }

    /// As [`Prepared::load`], with `TABLE.KEY=VALUE` overrides ([`scene::load_scene_with`]).
    pub fn load_with(scene_path: &Path, size: Option<(u32, u32)>, sets: &[String]) -> Result<Prepared> {
        let mut scene = scene::load_scene_with(scene_path, sets)?;
        if let Some((w, h)) = size {
            scene.camera.width = w;
            scene.camera.height = h;
            scene.camera.source.height_set = true;
        }
        Prepared::from_scene(&scene, None)
    }

    /// Resolve a parsed scene: build its meshes, decode its probe, and settle what the file
    /// leaves to the renderer (cube size, `quality = "auto"`'s knobs, `occlusion = "auto"`, the
    /// bake) into a copy that the renderer reads; `source` itself is not changed. `cached` is the
    /// probe decoded earlier from the same `probe.path` / `faces` and `layout` (the desktop
    /// app), so it is not read again.
    pub fn from_scene(source: &Scene, cached: Option<LoadedProbe>) -> Result<Prepared> {
        let mut scene = source.clone();
        if let Some(origin) = scene.floating_origin() {
            scene.move_origin(origin); // f32 geometry far from 0 (src/scene/mod.rs)
        }
        let scene_path = scene.source_path.clone();
        let scene_path = scene_path.as_path();
        let (mut meshes, import_warnings) = scene::build_meshes_reporting(&mut scene)?;
        let (loaded, intensity, rotation, cube_size) = match &scene.probe {
            None => (uniform_probe(glam::Vec3::ZERO), 1.0, 0.0, Some(16)),
            Some(desc) => {
                let layout = match &desc.layout {
                    Some(name) => {
                        Some(Layout::parse(name).map_err(|e| Error::file(scene_path, format!("probe.layout: {e}")))?)
                    }
                    None => None,
                };
                let loaded = match (&desc.source, cached) {
                    (ProbeSource::Uniform(c), _) => uniform_probe(*c),
                    (_, Some(probe)) => probe,
                    (ProbeSource::File(p), None) => probe::load_probe(p, layout)?,
                    (ProbeSource::Faces(paths), None) => probe::load_probe_faces(paths)?,
                };
                let size = if matches!(desc.source, ProbeSource::Uniform(_)) {
                    Some(desc.cube_size.unwrap_or(16))
                } else {
                    desc.cube_size
                };
                (loaded, desc.intensity, desc.rotation_y_deg, size)
            }
        };
        let cube_fixed = cube_size.is_some();
        let (mut cube_size, mut cube_size_rule) = match cube_size {
            Some(n) if scene.probe.as_ref().is_some_and(|p| p.cube_size.is_some()) => {
                (n, "probe.cube_size".to_string())
            }
            Some(n) => (n, "a uniform probe has no detail to keep".to_string()),
            None => auto_cube_size(loaded.layout, loaded.image.width, loaded.image.height),
        };
        // the rule's size, also where the file sets its own (auto's steps are relative to it)
        let cube_rule = if cube_fixed && scene.probe.as_ref().is_some_and(|p| p.cube_size.is_some()) {
            auto_cube_size(loaded.layout, loaded.image.width, loaded.image.height).0
        } else {
            cube_size
        };
        // the msaa rule: one sample a pixel where every edge on screen is an exact sphere's,
        // drawn by its analytic coverage (docs/antialiasing.md, "Analytic coverage")
        if !scene.render.explicit.msaa && scene::edges_are_analytic(&scene) {
            scene.render.msaa = 1;
        }
        let quality = choose_quality(&mut scene, &mut meshes, &loaded, cube_rule, cube_size, cube_fixed)?;
        if quality.mode == "auto" && !cube_fixed && quality.chosen.cube_step != 0 {
            cube_size = quality::cube_size(cube_rule, quality.chosen.cube_step);
            cube_size_rule += &format!("; quality auto: 2^{} of it = {cube_size}", quality.chosen.cube_step);
        }
        let s = &loaded.sanitize;
        let gltf = scene::gltf_reports(&scene, &meshes, &import_warnings);
        let mut warnings = import_warnings;
        warnings.extend(scene::framing_warnings(&scene, &meshes));
        // after `quality = "auto"`, which may rebuild the sphere meshes
        let occlusion_rule = match scene.render.occlusion {
            scene::OcclusionMode::Auto => {
                let (mode, local_light, why) = crate::bake::choose_occlusion(&scene, &meshes);
                scene.render.occlusion = mode;
                if !scene.render.explicit.local_light {
                    scene.render.local_light = local_light;
                }
                why
            }
            mode => format!("occlusion = \"{}\" (set)", mode.file_name()),
        };
        let occlusion = match scene.render.occlusion {
            scene::OcclusionMode::Baked => {
                // local light is a correction of the diffuse IBL: nothing to correct without one
                let env = match scene.render.local_light && scene.render.diffuse != scene::DiffuseMethod::None {
                    true => {
                        // the GPU looks for the dominant light on its SH level (src/ibl/mod.rs)
                        let finds_light =
                            scene.render.dominant_light && scene.probe.as_ref().is_none_or(|p| p.prefiltered.is_none());
                        let face = finds_light.then_some(cube_size.min(crate::ibl::PROBE_SH_FACE));
                        Some(crate::bake::BakeEnvironment::new(&loaded, rotation, intensity, face)?)
                    }
                    false => None,
                };
                let dir = crate::bake::cache_dir(&scene);
                let (report, bake_warnings) = crate::bake::bake(&scene, &mut meshes, &dir, env.as_ref())?;
                warnings.extend(bake_warnings);
                Some(report)
            }
            scene::OcclusionMode::None | scene::OcclusionMode::Live | scene::OcclusionMode::Auto => None,
        };
        if !s.is_clean() {
            warnings.push(format!("{}: {}", loaded.source.display(), s));
        }
        let info = ProbeInfo {
            source: loaded.source.display().to_string(),
            layout: format!("{:?}", loaded.layout),
            width: loaded.image.width,
            height: loaded.image.height,
            cube_size,
            cube_size_rule,
            intensity,
            rotation_y_deg: rotation,
            replaced_nan: s.nan,
            replaced_pos_inf: s.pos_inf,
            replaced_neg_inf: s.neg_inf,
            replaced_negative: s.negative,
            reduced_from: loaded.reduced_from,
            dominant_light: None,
        };
        let prefiltered = match scene.probe.as_ref().and_then(|p| p.prefiltered.as_ref()) {
            Some(dir) => Some(load_prefiltered(dir, info.intensity, info.rotation_y_deg)?),
            None => None,
        };
        // the materials the glTF import converted belong to the user's scene as much as the
        // file's own: the app edits them, and the writer keeps them as overrides
        let source = Scene { materials: scene.materials.clone(), ..source.clone() };
        Ok(Prepared {
            scene,
            source,
            meshes,
            probe: loaded,
            info,
            prefiltered,
            quality,
            occlusion,
            occlusion_rule,
            warnings,
            gltf,
        })
    }
}

/// `[render] quality`: under `auto`, choose the knobs the file left out (src/quality.rs) and
/// apply them to the scene and its meshes; under `manual`, predict the file's settings.
/// `cube_fixed`: the cube size is not the probe rule's to change (set, or a uniform probe).
fn choose_quality(
    scene: &mut Scene,
    meshes: &mut [scene::Mesh],
    probe: &LoadedProbe,
    cube_rule: u32,
    cube_size: u32,
    cube_fixed: bool,
) -> Result<quality::Report> {
    let model = quality::model();
    let features = quality::features(scene, meshes, probe, cube_rule);
    let manual = quality::manual_settings(scene, &features, cube_size);
    let budget = scene.render.error_budget;
    if scene.render.quality == scene::Quality::Manual {
        return Ok(quality::manual_report(&model, &features, &manual, budget));
    }
    let mut explicit = scene.render.explicit;
    explicit.cube_size |= cube_fixed;
    // only SH is `auto`'s to replace: a method chosen otherwise (the app's diffuse menu) stays
    explicit.diffuse |= scene.render.diffuse != scene::DiffuseMethod::Sh;
    let (s, report) = quality::choose(&model, &features, &manual, explicit, budget);
    scene.render.msaa = s.msaa;
    scene.render.edge_aa = s.edge_aa;
    scene.render.mesh_coverage = s.mesh_coverage;
    scene.render.supersample = s.supersample;
    scene.render.reflection_taps = s.reflection_taps;
    scene.render.resolution_scale = s.resolution_scale;
    if s.irradiance_map {
        scene.render.diffuse = scene::DiffuseMethod::IrradianceMap;
    }
    for i in 0..scene.objects.len() {
        if !explicit.exact {
            if let scene::Shape::Sphere { exact, .. } = &mut scene.objects[i].shape {
                if *exact != s.exact_spheres {
                    *exact = s.exact_spheres;
                    for m in meshes.iter_mut().filter(|m| m.object == i) {
                        *m = scene::sphere_mesh(scene, i, m.material);
                    }
                }
            }
        }
        let mirror = features.objects[i].mirror;
        if let (false, true, Some(rule)) = (explicit.capture_resolution, mirror, features.objects[i].capture_rule) {
            scene.objects[i].capture.resolution = Some(quality::capture_size(rule, s.capture_step));
        }
    }
    Ok(report)
}

impl Session {
    /// Parse, decode and upload in one go.
    pub fn load(gpu: &Gpu, scene_path: &Path, size: Option<(u32, u32)>) -> Result<Session> {
        Session::upload(gpu, Prepared::load(scene_path, size)?)
    }

    /// The GPU half: build the environment (cube, mips, SH), the renderer and the post chain.
    pub fn upload(gpu: &Gpu, prepared: Prepared) -> Result<Session> {
        Session::upload_with(gpu, prepared, false)
    }

    /// As `upload`; `dump_stages` keeps every post stage for `--dump-stages`.
    pub fn upload_with(gpu: &Gpu, prepared: Prepared, dump_stages: bool) -> Result<Session> {
        Session::upload_cached(gpu, prepared, dump_stages, None)
    }

    /// As [`Session::upload_with`], reusing the environment of `cache`'s last upload when this
    /// one's probe and settings would build the same (the probe's texels, cube size, rotation,
    /// intensity, prefiltered folder, dominant light, diffuse method, glossy and `pbr`
    /// prefilters), and leaving this one's there. A sweep of renderer settings over one probe
    /// builds it once (the Python module, docs/python.md).
    pub fn upload_cached(
        gpu: &Gpu,
        prepared: Prepared,
        dump_stages: bool,
        mut cache: Option<&mut EnvironmentCache>,
    ) -> Result<Session> {
        let key = cache.as_ref().map(|_| environment_key(&prepared));
        let Prepared {
            scene,
            source,
            meshes,
            probe: loaded,
            mut info,
            prefiltered,
            quality,
            occlusion,
            occlusion_rule,
            gltf,
            ..
        } = prepared;
        let max = gpu.device.limits().max_texture_dimension_2d;
        let (w, h) = (scene.camera.width, scene.camera.height);
        if w == 0 || h == 0 || w > max || h > max {
            return Err(Error::Unsupported(format!(
                "{}: camera: image size {w}x{h} is outside 1..={max} (this adapter's limit)",
                scene.source_path.display()
            )));
        }
        let mut timer = PassTimer::new(gpu);
        let start = Instant::now();
        let (renderer, setup_times) = gpu.checked("environment and pipeline setup", || -> Result<_> {
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            timer.reset();
            let cached = match (&cache, key) {
                (Some(c), Some(k)) => {
                    c.last.as_ref().filter(|(ck, ..)| *ck == k).map(|(_, e, t)| (e.clone(), t.clone()))
                }
                _ => None,
            };
            let (env, times) = match cached {
                Some(hit) => hit,
                None => {
                    let src = SourceImage {
                        image: &loaded.image,
                        layout: loaded.layout,
                        rotation_y_deg: info.rotation_y_deg,
                        intensity: info.intensity,
                    };
                    let pre = prefiltered.as_ref().map(|(sh, irradiance)| Prefiltered { sh: *sh, irradiance });
                    let mut env = Environment::build(gpu, &src, info.cube_size, pre, &mut timer, &mut encoder);
                    if prefiltered.is_none() && scene.render.dominant_light {
                        // the cube must be on the GPU before its light can be looked for
                        gpu.queue.submit([encoder.finish()]);
                        gpu.wait()?;
                        env.take_out_dominant_light(gpu, &mut timer)?;
                        encoder = gpu.device.create_command_encoder(&Default::default());
                    }
                    if scene.render.diffuse == scene::DiffuseMethod::IrradianceMap && prefiltered.is_none() {
                        env.convolve_irradiance(gpu, &mut timer, &mut encoder);
                    }
                    if scene.materials.iter().any(|m| m.glossy()) {
                        env.prefilter_glossy(gpu, &mut timer, &mut encoder);
                    }
                    if scene.materials.iter().any(|m| m.pbr()) {
                        env.prefilter_ggx(gpu, &mut timer, &mut encoder);
                    }
                    timer.resolve(&mut encoder);
                    gpu.queue.submit([encoder.finish()]);
                    gpu.wait()?;
                    let times = timer.read(gpu, start.elapsed().as_secs_f64() * 1e3)?;
                    (std::sync::Arc::new(env), times)
                }
            };
            if let (Some(c), Some(k)) = (cache.as_deref_mut(), key) {
                c.last = Some((k, env.clone(), times.clone()));
            }
            let dominant = env.dominant;
            let renderer = Renderer::new(gpu, &scene, &meshes, env)?;
            info.dominant_light = dominant;
            Ok((renderer, times))
        })??;
        let fps = scene.fps;
        let post = gpu.checked("post chain setup", || {
            PostChain::new(gpu, &scene.post, renderer.hdr_view(), renderer.width, renderer.height, dump_stages)
        })??;
        Ok(Session {
            scene,
            source,
            renderer,
            post,
            probe: info,
            quality,
            occlusion,
            occlusion_rule,
            gltf,
            setup_times,
            timer,
            fps,
        })
    }

    /// Scene time of the next frame, from its index (never from the wall clock: determinism).
    pub fn time(&self) -> f32 {
        self.renderer.frame_index() as f32 / self.fps
    }

    /// Render the next frame and read it back. Returns the frame and its per-pass times.
    pub fn render(&mut self, gpu: &Gpu) -> Result<(Frame, PassTimes)> {
        let t = self.time();
        let (frame, times) = self.render_at(gpu, t, true)?;
        Ok((frame.expect("read back"), times))
    }

    /// Record the frame at scene time `t` into the caller's encoder: captures, camera view,
    /// resolve and post chain, ending in `self.post.display` (draw it into a texture of yours
    /// with `output::DisplayPass`). Nothing is submitted and nothing waits; the uniform
    /// writes go through `queue` and land with the caller's next submit.
    pub fn encode_frame(&mut self, queue: &wgpu::Queue, t: f32, encoder: &mut wgpu::CommandEncoder) {
        self.encode_frame_into(queue, t, encoder, None)
    }

    /// [`Session::encode_frame`], the post chain's final pass drawing into `into`'s view (a
    /// [`crate::post::FinalInto`] of this session's post chain) instead of `self.post.display`:
    /// one full-screen pass instead of two, for a caller that only shows the frame.
    pub fn encode_frame_into(
        &mut self,
        queue: &wgpu::Queue,
        t: f32,
        encoder: &mut wgpu::CommandEncoder,
        into: Option<(&crate::post::FinalInto, &wgpu::TextureView)>,
    ) {
        self.timer.reset();
        self.renderer.encode_frame(queue, &self.scene, t, encoder, &mut self.timer);
        self.post.encode_into(queue, encoder, &mut self.timer, self.fps, into);
        self.timer.resolve(encoder);
    }

    /// Render the frame at scene time `t` straight into `into`'s view
    /// ([`Session::encode_frame_into`]), with nothing read back; waits for it.
    pub fn render_into(
        &mut self,
        gpu: &Gpu,
        t: f32,
        into: (&crate::post::FinalInto, &wgpu::TextureView),
    ) -> Result<PassTimes> {
        self.submit_timed(gpu, |s, encoder| s.encode_frame_into(&gpu.queue, t, encoder, Some(into)))
    }

    /// Record with `record`, submit, wait, and read the pass times (the frame's wall clock from
    /// before the recording).
    fn submit_timed(
        &mut self,
        gpu: &Gpu,
        record: impl FnOnce(&mut Self, &mut wgpu::CommandEncoder),
    ) -> Result<PassTimes> {
        let start = Instant::now();
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        record(self, &mut encoder);
        gpu.queue.submit([encoder.finish()]);
        gpu.wait()?;
        self.timer.read(gpu, start.elapsed().as_secs_f64() * 1e3)
    }

    /// Render the next frame at scene time `t` (the desktop app keeps its own clock: pause,
    /// step), read back only with `readback`.
    pub fn render_at(&mut self, gpu: &Gpu, t: f32, readback: bool) -> Result<(Option<Frame>, PassTimes)> {
        let times = self.submit_timed(gpu, |s, encoder| {
            s.encode_frame(&gpu.queue, t, encoder);
            if readback {
                s.renderer.encode_readback(encoder);
                s.post.encode_readback(encoder);
            }
        })?;
        if !readback {
            return Ok((None, times));
        }
        let rgba = self.renderer.read_hdr(gpu)?;
        let frame = Frame {
            width: self.renderer.width,
            height: self.renderer.height,
            display: self.post.read_display(gpu)?,
            post: self.post.report(gpu, &rgba)?,
            rgba,
        };
        Ok((Some(frame), times))
    }

    /// Take `prepared` in place when it is this session's scene with other live values only
    /// (src/scene/live.rs: the camera, lights, material factors, `[post]`) and the resolve
    /// step settled it as it settled this one (the same quality choices and cube size, the same
    /// bake files):
    /// the renderer reads those values from the scene every frame, so the renderer and the
    /// environment are kept; the post chain is made again and the frames start over at 0. Then
    /// the session renders what a fresh upload of `prepared` would (`Renderer.update`, pytools/tests/test_module.py). Otherwise
    /// `prepared` comes back, for an upload. Files are not compared: a model or probe rewritten
    /// under the same name since this session's upload is not seen here.
    pub fn apply_live(&mut self, gpu: &Gpu, prepared: Prepared) -> Result<Option<Prepared>> {
        // the reports have no `PartialEq`: compared as the JSON frame.json gets
        fn json<T: Serialize>(v: &T) -> String {
            serde_json::to_string(v).unwrap_or_default()
        }
        let bake_files = |r: &Option<crate::bake::BakeReport>| {
            r.as_ref().map(|r| (r.file.clone(), r.local_light.as_ref().map(|l| l.file.clone())))
        };
        // the probe as loaded (its cube size is the resolve step's), less what the GPU found
        let probe = ProbeInfo { dominant_light: self.probe.dominant_light, ..prepared.info.clone() };
        // (`quality`'s choices are in the resolved scene; its predictions may differ)
        let same = scene::live::structural_key(&prepared.scene) == scene::live::structural_key(&self.scene)
            && json(&probe) == json(&self.probe)
            && bake_files(&prepared.occlusion) == bake_files(&self.occlusion)
            && prepared.occlusion_rule == self.occlusion_rule
            && json(&prepared.gltf) == json(&self.gltf);
        if !same {
            return Ok(Some(prepared));
        }
        if !self.renderer.adopt(gpu, &prepared.scene, &prepared.meshes)? {
            return Ok(Some(prepared));
        }
        // a new post chain: the exposure's adaptation starts over, as for a new session
        self.rebuild_post(gpu, &prepared.scene.post)?;
        self.scene = prepared.scene;
        self.source = prepared.source;
        self.quality = prepared.quality;
        self.occlusion = prepared.occlusion;
        self.gltf = prepared.gltf;
        Ok(None)
    }

    /// Rebuild the post chain for new `[post]` settings (the renderer is kept).
    pub fn rebuild_post(&mut self, gpu: &Gpu, settings: &scene::PostSettings) -> Result<()> {
        let (w, h, dump) = (self.renderer.width, self.renderer.height, self.post.dumps());
        let post =
            gpu.checked("post chain setup", || PostChain::new(gpu, settings, self.renderer.hdr_view(), w, h, dump))??;
        self.post = post;
        self.scene.post = settings.clone();
        self.source.post = settings.clone();
        Ok(())
    }
}

/// Where the CPU's wall clock of one benchmarked frame went, milliseconds: the part of a frame
/// that no GPU timestamp sees (docs/benchmarks.md, "Where the milliseconds go").
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct FramePhases {
    /// Uniform writes and command recording (`encode_frame`), CPU.
    pub encode: f64,
    /// `queue.submit`: wgpu's validation and the driver's submission, CPU.
    pub submit: f64,
    /// From the submit's return until the GPU is idle.
    pub wait: f64,
    /// Mapping and reading the timestamp buffer (zero without timestamps).
    pub timestamps: f64,
}

impl Session {
    /// Record GPU timestamps around every pass (the default where the adapter has them) or
    /// not: on llvmpipe each timestamp pair costs a flush of the pass (docs/benchmarks.md).
    pub fn set_timestamps(&mut self, gpu: &Gpu, on: bool) {
        self.timer = if on { PassTimer::new(gpu) } else { PassTimer::disabled() };
    }

    /// Render one frame without reading it back (benchmarks).
    pub fn render_timed(&mut self, gpu: &Gpu) -> Result<PassTimes> {
        Ok(self.render_phased(gpu)?.0)
    }

    /// Record and submit the next frame without waiting for it (frames in flight: the caller
    /// bounds how many are outstanding with [`Gpu::wait_for`]). Records no timestamps: call
    /// [`Session::set_timestamps`] with `false` first, since one resolve buffer serves one frame.
    pub fn submit_frame(&mut self, gpu: &Gpu) -> wgpu::SubmissionIndex {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let t = self.time();
        self.encode_frame(&gpu.queue, t, &mut encoder);
        gpu.queue.submit([encoder.finish()])
    }

    /// As [`Session::render_timed`], with where the frame's wall clock went.
    pub fn render_phased(&mut self, gpu: &Gpu) -> Result<(PassTimes, FramePhases)> {
        let ms = |a: Instant| a.elapsed().as_secs_f64() * 1e3;
        let start = Instant::now();
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        let t = self.time();
        self.encode_frame(&gpu.queue, t, &mut encoder);
        let commands = encoder.finish();
        let encode = ms(start);
        let s = Instant::now();
        gpu.queue.submit([commands]);
        let submit = ms(s);
        let s = Instant::now();
        gpu.wait()?;
        let wait = ms(s);
        let s = Instant::now();
        let times = self.timer.read(gpu, ms(start))?;
        let timestamps = if self.timer.enabled() { ms(s) } else { 0.0 };
        Ok((times, FramePhases { encode, submit, wait, timestamps }))
    }
}
