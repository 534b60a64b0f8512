//! The scene side of the desktop app: the edited scene, the GPU session that renders it, and the
//! rule that decides what a change costs. Uniform-only edits (material colours, lights, camera,
//! ambient, background) are live every frame; `[post]` edits rebuild the post chain; anything
//! else (shading, reflectivity on/off, diffuse method, captures, probe, size) rebuilds the
//! session from the scene written by `scene::to_toml`, the same text "Save scene" writes, so the
//! app's frame is what `ibl render` makes of the saved file.

use std::path::{Path, PathBuf};

use crate::scene::live::{copy_live_values, probe_key, structural_key, ProbeKey};

use anyhow::Result;
use glam::{Quat, Vec3};

use crate::gpu::{Gpu, PassTimes};
use crate::post::FinalInto;
use crate::probe::LoadedProbe;
use crate::scene::{self, ProbeSource, Scene};
use crate::session::{Prepared, Session};

/// The app's own rgba8 copy of the frame: sRGB code values, drawn by the post chain's final
/// pass itself (`post::FinalInto`: no display texture and no display pass in between).
pub const VIEW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

pub struct SceneView {
    /// What the user edits: the user's scene (the session's `source` once applied, which
    /// "Save scene" writes), never the resolved one the renderer reads.
    pub scene: Scene,
    pub session: Session,
    /// Frame number of the animation clock: the scene time is `frame / fps`.
    pub frame: u64,
    pub playing: bool,
    /// The last error of a change that could not be applied (the previous state was kept).
    pub error: Option<String>,
    /// What the last load warned about (e.g. NaN texels replaced in the probe).
    pub warnings: Vec<String>,
    /// Bounding sphere of the rest geometry (double-click frames it).
    pub bounds: (Vec3, f32),
    probe_cache: Option<(ProbeKey, LoadedProbe)>,
    view_texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    /// The post chain's final pass into `view` (made again with the post chain).
    final_into: FinalInto,
}

fn bounds_of(meshes: &[scene::Mesh]) -> (Vec3, f32) {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for p in meshes.iter().flat_map(|m| m.positions.iter()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (Vec3::ZERO, 1.0);
    }
    ((lo + hi) * 0.5, ((hi - lo) * 0.5).length().max(1e-3))
}

impl SceneView {
    pub fn load(gpu: &Gpu, path: &Path, size: (u32, u32)) -> Result<SceneView> {
        let mut scene = scene::load_scene(path)?;
        (scene.camera.width, scene.camera.height) = size;
        scene.camera.source.height_set = true;
        let prepared = Prepared::from_scene(&scene, None)?;
        let warnings = prepared.warnings.clone();
        let bounds = bounds_of(&prepared.meshes);
        let probe = prepared.probe.clone();
        let session = Session::upload(gpu, prepared)?;
        let mut scene = session.source.clone();
        if scene.camera.source.kind != scene::CameraKind::Table {
            // the app moves the camera: a glTF or framed one becomes the keys of where it landed
            let (placed, origin) = (&session.scene.camera, session.scene.origin);
            scene.camera = scene::Camera {
                position: placed.position + origin,
                look_at: placed.look_at + origin,
                source: scene::CameraSource::default(),
                ..placed.clone()
            };
        }
        let probe_cache = probe_key(&scene).map(|k| (k, probe));
        let (view_texture, view) = view_texture(gpu, size);
        let final_into = session.post.final_into(gpu, VIEW_FORMAT);
        Ok(SceneView {
            scene,
            session,
            frame: 0,
            playing: false,
            error: None,
            warnings,
            bounds,
            probe_cache,
            view_texture,
            view,
            final_into,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        (self.session.scene.camera.width, self.session.scene.camera.height)
    }

    pub fn time(&self) -> f32 {
        self.frame as f32 / self.session.fps
    }

    /// Apply what changed in `self.scene` since the last frame. A change that fails (a probe
    /// that does not load, say) leaves the previous state and sets `error`. Returns true when
    /// the view texture was replaced (the UI must re-register it).
    pub fn sync(&mut self, gpu: &Gpu) -> bool {
        let applied = &self.session.source;
        if self.scene == *applied {
            return false; // the usual frame: nothing edited, nothing cloned
        }
        if structural_key(&self.scene) != structural_key(applied) {
            match self.rebuild(gpu, self.scene.clone()) {
                Ok(()) => {
                    self.error = None;
                    return true;
                }
                Err(e) => {
                    self.error = Some(crate::error::one_line(&format!("{e:#}")));
                    self.scene = self.session.source.clone();
                    return false;
                }
            }
        }
        if self.scene.post != applied.post {
            let post = self.scene.post.clone();
            match self.session.rebuild_post(gpu, &post) {
                Ok(()) => {
                    self.error = None;
                    self.final_into = self.session.post.final_into(gpu, VIEW_FORMAT);
                }
                Err(e) => {
                    self.error = Some(crate::error::one_line(&format!("{e:#}")));
                    self.scene.post = self.session.source.post.clone();
                }
            }
        }
        // live values: the renderer reads them from the session's resolved scene every frame
        copy_live_values(&self.scene, &mut self.session.scene);
        self.session.source = self.scene.clone();
        false
    }

    /// A new session for `scene`, through its scene-file text (what "Save scene" writes).
    fn rebuild(&mut self, gpu: &Gpu, scene: Scene) -> Result<()> {
        let text = scene::to_toml(&scene);
        let parsed = scene::parse_scene(&text, &scene.source_path)?;
        let cached = match (&self.probe_cache, probe_key(&parsed)) {
            (Some((key, probe)), Some(want)) if *key == want => Some(probe.clone()),
            _ => None,
        };
        let prepared = Prepared::from_scene(&parsed, cached)?;
        let warnings = prepared.warnings.clone();
        let bounds = bounds_of(&prepared.meshes);
        let probe = prepared.probe.clone();
        let fps = self.session.fps;
        let mut session = Session::upload(gpu, prepared)?;
        session.fps = fps;
        self.probe_cache = probe_key(&session.scene).map(|k| (k, probe));
        if session.renderer.width != self.session.renderer.width
            || session.renderer.height != self.session.renderer.height
        {
            (self.view_texture, self.view) = view_texture(gpu, (session.renderer.width, session.renderer.height));
        }
        self.scene = session.source.clone();
        self.session = session;
        self.warnings = warnings;
        self.bounds = bounds;
        self.final_into = self.session.post.final_into(gpu, VIEW_FORMAT);
        Ok(())
    }

    /// Load another probe file (the picker, "open file"); on failure the old one stays.
    pub fn set_probe(&mut self, path: PathBuf) {
        let mut desc = self.scene.probe.clone().unwrap_or(scene::ProbeDesc {
            source: ProbeSource::File(path.clone()),
            layout: None,
            intensity: 1.0,
            rotation_y_deg: 0.0,
            cube_size: None,
            prefiltered: None,
        });
        desc.source = ProbeSource::File(path);
        desc.layout = None;
        desc.cube_size = None;
        // a prefiltered folder belongs to the probe it was made from (an irradiance map is then
        // made at load from the new probe)
        desc.prefiltered = None;
        self.scene.probe = Some(desc);
    }

    /// Render one frame at the animation clock into the view texture; advances the clock
    /// when playing.
    pub fn render(&mut self, gpu: &Gpu) -> Result<PassTimes> {
        let times = self.session.render_into(gpu, self.time(), (&self.final_into, &self.view))?;
        if self.playing {
            self.frame += 1;
        }
        Ok(times)
    }

    /// "Save dump": the files `ibl render` writes (frame.exr, frame.png, frame.json), of the
    /// current state at the current time.
    pub fn save_dump(&mut self, gpu: &Gpu, dir: &Path) -> Result<PathBuf> {
        let (frame, times) = self.session.render_at(gpu, self.time(), true)?;
        let frame = frame.ok_or_else(|| anyhow::anyhow!("no frame read back"))?;
        let paths = crate::output::write_dump(dir, "frame", &self.session, &gpu.adapter, &times, &frame)?;
        Ok(paths.png)
    }

    /// "Save scene": the applied state as a scene file.
    pub fn save_scene(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("{}: cannot create folder: {e}", dir.display()))?;
        }
        Ok(crate::files::write_atomic(path, scene::to_toml(&self.session.source).as_bytes())?)
    }

    /// Orbit the camera about its target: `dx` turns about the up axis, `dy` tilts (radians).
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        let c = &mut self.scene.camera;
        let up = c.up.normalize_or(Vec3::Y);
        let offset = c.position - c.look_at;
        let yawed = Quat::from_axis_angle(up, -dx) * offset;
        let right = yawed.cross(up).normalize_or(Vec3::X);
        let tilted = Quat::from_axis_angle(right, -dy) * yawed;
        // stop short of the poles, where the view would flip over
        let keep = if tilted.normalize().dot(up).abs() < 0.995 { tilted } else { yawed };
        c.position = c.look_at + keep;
    }

    /// Move the camera towards (factor < 1) or away from its target.
    pub fn zoom(&mut self, factor: f32) {
        let c = &mut self.scene.camera;
        let offset = (c.position - c.look_at) * factor.clamp(0.2, 5.0);
        if offset.length() > c.near * 2.0 && offset.length() < c.far * 0.5 {
            c.position = c.look_at + offset;
        }
    }

    /// Aim at the scene's bounding sphere and back off until it fills the view.
    pub fn frame_scene(&mut self) {
        let (centre, radius) = self.bounds;
        let c = &mut self.scene.camera;
        let dir = (c.position - c.look_at).normalize_or(Vec3::Z);
        // the smaller of the vertical and horizontal half-angles of view
        let vertical = c.fov_y_deg.to_radians() * 0.5;
        let half = vertical.min((vertical.tan() * c.aspect()).atan());
        let distance = (radius / half.sin()).max(c.near * 4.0) * 1.05;
        c.look_at = centre;
        c.position = centre + dir * distance;
    }
}

fn view_texture(gpu: &Gpu, (w, h): (u32, u32)) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("app view"),
        size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: VIEW_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}
