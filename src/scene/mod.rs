//! Scene description: the TOML scene file (see `docs/scene-format.md`), its validated in-memory
//! form, and the triangle meshes built from it.
//!
//! Everything here is in world space: right-handed, +Y up (`docs/conventions.md`).

mod animation;
mod gltf_import;
mod mesh;
mod parse;
pub mod schema;
mod write;

use std::collections::HashMap;
use std::path::PathBuf;

use glam::{Mat4, Vec3};

pub use animation::{Animation, CapturePoint, CaptureSettings, CaptureUpdate};
pub use mesh::{build_meshes, sphere_mesh, Mesh};
pub use parse::{load_scene, parse_scene};
pub use write::to_toml;

/// `impl $ty { FILE_NAMES, file_name, from_file_name }` and serde by those names, from one table
/// of variant = name in the scene file. The scene schema (`schema.rs`) lists the names from
/// here; `file_name` matches exhaustively, so a new variant without a name does not compile.
macro_rules! file_names {
    ($ty:ident { $($variant:ident = $name:literal),* $(,)? }) => {
        impl $ty {
            /// Every value's name in a scene file.
            pub const FILE_NAMES: &'static [&'static str] = &[$($name),*];
            /// This value's name in a scene file.
            pub fn file_name(self) -> &'static str {
                match self {
                    $($ty::$variant => $name),*
                }
            }
            /// The value named `name` in a scene file.
            pub fn from_file_name(name: &str) -> Option<$ty> {
                match name {
                    $($name => Some($ty::$variant),)*
                    _ => None,
                }
            }
        }
        impl<'de> serde::Deserialize<'de> for $ty {
            fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<$ty, D::Error> {
                let name = <String as serde::Deserialize>::deserialize(d)?;
                $ty::from_file_name(&name)
                    .ok_or_else(|| serde::de::Error::unknown_variant(&name, $ty::FILE_NAMES))
            }
        }
        impl serde::Serialize for $ty {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.file_name())
            }
        }
    };
}

/// A fully validated scene. Paths are already resolved against the scene file's folder.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub source_path: PathBuf,
    /// SHA-256 (lower-case hex) of the scene file's bytes, for provenance in outputs.
    pub source_hash: String,
    pub camera: Camera,
    pub probe: Option<ProbeDesc>,
    /// `c_amb` in `I_amb = m_amb ⊗ c_amb`.
    pub ambient: Vec3,
    pub materials: Vec<Material>,
    pub objects: Vec<Object>,
    pub lights: Vec<Light>,
    pub render: RenderSettings,
    pub post: PostSettings,
    /// `[[capture_points]]`: extra live cube captures.
    pub capture_points: Vec<CapturePoint>,
    /// `animation.fps`: default frame rate of an animated render (`--frames N` without `--fps`).
    pub fps: f32,
}

impl Scene {
    /// Transform of object i at time t: animation applied to its rest (world-space) geometry;
    /// identity when static.
    pub fn object_transform(&self, i: usize, t: f32) -> Mat4 {
        let o = &self.objects[i];
        o.animation.map_or(Mat4::IDENTITY, |a| a.transform(o.pivot(), t))
    }

    /// Position of capture point k at time t.
    pub fn capture_point_position(&self, k: usize, t: f32) -> Vec3 {
        let p = &self.capture_points[k];
        p.animation.map_or(p.position, |a| a.transform(p.position, t).transform_point3(p.position))
    }

    /// True when nothing in the scene moves: no object and no capture point has an animation.
    pub fn is_static(&self) -> bool {
        self.objects.iter().all(|o| o.animation.is_none()) && self.capture_points.iter().all(|p| p.animation.is_none())
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    pub position: Vec3,
    pub look_at: Vec3,
    pub up: Vec3,
    pub fov_y_deg: f32,
    pub width: u32,
    pub height: u32,
    pub near: f32,
    pub far: f32,
}

impl Camera {
    /// World → view matrix (right-handed, the camera looks down its −Z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.look_at, self.up)
    }

    /// View → clip matrix with wgpu's depth range 0..1 (glam's `perspective_rh` is 0..1;
    /// `perspective_rh_gl` would be the GL −1..1 one).
    pub fn proj(&self) -> Mat4 {
        Mat4::perspective_rh(self.fov_y_deg.to_radians(), self.aspect(), self.near, self.far)
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }
}

#[derive(Debug, Clone, PartialEq)]
pub enum ProbeSource {
    /// One image holding the whole environment in some layout.
    File(PathBuf),
    /// Six cube faces in the order +X, −X, +Y, −Y, +Z, −Z.
    Faces([PathBuf; 6]),
    /// A uniform environment of this radiance (white-furnace tests).
    Uniform(Vec3),
}

#[derive(Debug, Clone, PartialEq)]
pub struct ProbeDesc {
    pub source: ProbeSource,
    /// One of `latlong angular sphere cross vcross hcross strip faces`; `None` = detect from the
    /// image shape. Always `Some("faces")` for `ProbeSource::Faces`, `None` for `Uniform`.
    pub layout: Option<String>,
    pub intensity: f32,
    pub rotation_y_deg: f32,
    /// Edge of the cube map the probe is resampled to; `None` = the renderer chooses.
    pub cube_size: Option<u32>,
    /// A static prefiltered probe folder written by `pytools prefilter` (manifest.json, sh.json,
    /// irradiance.exr, …): its SH replace the GPU projection, its irradiance cube serves
    /// `[render] diffuse = "irradiance-map"`.
    pub prefiltered: Option<PathBuf>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LightingModel {
    Lambert,
    Phong,
    BlinnPhong,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShadingMode {
    Flat,
    Gouraud,
    Phong,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    pub name: String,
    pub ambient: Vec3,
    pub diffuse: Vec3,
    pub specular: Vec3,
    pub shininess: f32,
    /// 0 = no environment reflection, 1 = perfect mirror.
    pub reflectivity: f32,
    pub lighting: LightingModel,
    pub shading: ShadingMode,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    Sphere {
        center: Vec3,
        radius: f32,
        segments: u32,
        rings: u32,
        /// Per-pixel ray–sphere intersection on a bounding mesh (exact normal, silhouette and
        /// depth whatever the tessellation); only for Phong shading, where it is the default.
        exact: bool,
    },
    /// `normal` is unit length.
    Plane { center: Vec3, normal: Vec3, size: f32, subdivisions: u32 },
    Gltf {
        path: PathBuf,
        /// Object → world: `T · Rz · Ry · Rx · S` (scale first, then rotate about X, Y, Z).
        transform: Mat4,
        /// The file's keys that `transform` is made of (written back by `to_toml`).
        placement: GltfPlacement,
        /// Material used for every primitive, if set.
        material_override: Option<usize>,
        /// glTF material name → scene material index.
        material_overrides: HashMap<String, usize>,
    },
}

/// A glTF object's `translation`, `rotation_deg` and `scale`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GltfPlacement {
    pub translation: Vec3,
    pub rotation_deg: Vec3,
    pub scale: Vec3,
}

impl GltfPlacement {
    /// `T · Rz · Ry · Rx · S`: scale, then rotate about X, then Y, then Z (world axes), then move.
    pub fn transform(&self) -> Mat4 {
        let r = self.rotation_deg;
        Mat4::from_translation(self.translation)
            * Mat4::from_rotation_z(r.z.to_radians())
            * Mat4::from_rotation_y(r.y.to_radians())
            * Mat4::from_rotation_x(r.x.to_radians())
            * Mat4::from_scale(self.scale)
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    pub name: Option<String>,
    pub shape: Shape,
    /// Index into `Scene::materials`. Always set for spheres and planes; for glTF the same as
    /// `material_override`.
    pub material: Option<usize>,
    /// Live cube capture at [`Object::pivot`]; used only when the object's material has
    /// reflectivity > 0, ignored otherwise.
    pub capture: CaptureSettings,
    /// Motion of the rest geometry (see [`Scene::object_transform`]); `None` = static.
    pub animation: Option<Animation>,
}

impl Object {
    /// The object's rest centre: a sphere's or plane's `center`, a glTF object's translation.
    /// Spins turn about it; the live capture of a reflective object is taken there.
    pub fn pivot(&self) -> Vec3 {
        match &self.shape {
            Shape::Sphere { center, .. } | Shape::Plane { center, .. } => *center,
            Shape::Gltf { transform, .. } => transform.w_axis.truncate(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    Point {
        position: Vec3,
    },
    /// `direction` is the unit direction the light travels in (from the light to the scene).
    Directional {
        direction: Vec3,
    },
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// Radiant colour: the file's `color × intensity`.
    pub color: Vec3,
    /// `[constant, linear, quadratic]`: a point light is divided by `c + l·d + q·d²`.
    /// Default `[1, 0, 0]` = no attenuation. Unused for directional lights.
    pub attenuation: Vec3,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffuseMethod {
    /// Irradiance from the probe's order-2 spherical harmonics.
    Sh,
    /// No image-based diffuse term.
    None,
    /// Irradiance looked up by the normal in a brute-force convolved irradiance cube
    /// (`probe.prefiltered`).
    IrradianceMap,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    pub diffuse: DiffuseMethod,
    /// Draw the environment behind the objects.
    pub background: bool,
    /// Samples per pixel (1, 2, 4 or 8) of the camera and capture targets. The renderer lowers
    /// it to the most the adapter supports for the HDR format and records both in frame.json.
    pub msaa: u32,
    /// k: the camera view is rendered with k × k pixels per output pixel and box-filtered down
    /// on the GPU (stills and references).
    pub supersample: u32,
    /// How MSAA samples and supersampled pixels are averaged into a pixel.
    pub resolve: ResolveFilter,
    /// Anisotropy clamp of the environment sampler (1 = trilinear).
    pub anisotropy: u32,
    /// Cube lookups a mirror pixel averages over its footprint (1 or 4).
    pub reflection_taps: u32,
    /// The camera renders ⌈scale · width⌉ × ⌈scale · height⌉ pixels, upsampled bilinearly to the
    /// frame (dynamic resolution; 1 = full size).
    pub resolution_scale: f32,
    /// `manual`: the keys as written; `auto`: the knobs the file leaves out are chosen to meet
    /// `error_budget` as cheaply as predicted (src/quality.rs).
    pub quality: Quality,
    /// Median relative luminance error over the objects' pixels that `auto` aims for.
    pub error_budget: f64,
    /// Which of the knobs `auto` chooses the file sets itself.
    pub explicit: ExplicitKeys,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    Manual,
    Auto,
}

/// The knobs of `quality = "auto"` that a scene file set itself (they win over the choice).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExplicitKeys {
    pub msaa: bool,
    pub supersample: bool,
    pub reflection_taps: bool,
    pub resolution_scale: bool,
    /// Some sphere sets `exact`.
    pub exact: bool,
    pub cube_size: bool,
    /// Some reflective object sets `capture_resolution`.
    pub capture_resolution: bool,
}

impl Default for RenderSettings {
    /// The file's defaults (the scene schema, docs/scene-format.md).
    fn default() -> RenderSettings {
        use schema::Defaults;
        let d = Defaults("render");
        RenderSettings {
            diffuse: d.choice("diffuse", DiffuseMethod::from_file_name),
            background: d.boolean("background"),
            msaa: d.uint("msaa"),
            supersample: d.uint("supersample"),
            resolve: d.choice("resolve", ResolveFilter::from_file_name),
            anisotropy: d.uint("anisotropy"),
            reflection_taps: d.uint("reflection_taps"),
            resolution_scale: d.float("resolution_scale") as f32,
            quality: d.choice("quality", Quality::from_file_name),
            error_budget: d.float("error_budget"),
            explicit: ExplicitKeys::default(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ResolveFilter {
    /// The plain mean of the samples: what a box pixel filter (and the references) computes.
    Box,
    /// Samples weighted by 1 / (1 + L) and the weight divided back out (Karis): a sample far
    /// brighter than its neighbours counts less, so one firefly does not light the whole pixel.
    /// Biased: darkens edges against bright backgrounds.
    LuminanceWeighted,
}

/// The `[post]` table: every parameter of the compute post chain (docs/post.md).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PostSettings {
    pub exposure: ExposureMode,
    /// manual: scale = 2^ev; auto: compensation.
    pub ev: f32,
    /// Reinhard's key value for automatic exposure.
    pub key: f32,
    /// Adaptation speed (1/s) of automatic exposure in sequences; 0 = none.
    pub adapt_speed: f32,
    pub tonemap: ToneMapper,
    /// L_white of reinhard-extended.
    pub white_point: f32,
    pub bloom: bool,
    pub bloom_threshold: f32,
    pub bloom_knee: f32,
    pub bloom_strength: f32,
    pub bloom_levels: u32,
    pub bloom_radius: f32,
    pub bloom_weights: Vec<f32>,
    pub bloom_mode: BloomMode,
    pub vignette: f32,
    /// An 8-bit PNG multiplied into the vignette falloff (its code values / 255, the mean of
    /// its colour channels), resampled bilinearly to the frame.
    pub vignette_image: Option<PathBuf>,
}

impl Default for PostSettings {
    /// The file's defaults (the scene schema, docs/scene-format.md).
    fn default() -> PostSettings {
        use schema::Defaults;
        let d = Defaults("post");
        let bloom_levels = d.uint("bloom_levels");
        PostSettings {
            exposure: d.choice("exposure", ExposureMode::from_file_name),
            ev: d.float("ev") as f32,
            key: d.float("key") as f32,
            adapt_speed: d.float("adapt_speed") as f32,
            tonemap: d.choice("tonemap", ToneMapper::from_file_name),
            white_point: d.float("white_point") as f32,
            bloom: d.boolean("bloom"),
            bloom_threshold: d.float("bloom_threshold") as f32,
            bloom_knee: d.float("bloom_knee") as f32,
            bloom_strength: d.float("bloom_strength") as f32,
            bloom_levels,
            bloom_radius: d.float("bloom_radius") as f32,
            bloom_weights: vec![1.0; bloom_levels as usize],
            bloom_mode: d.choice("bloom_mode", BloomMode::from_file_name),
            vignette: d.float("vignette") as f32,
            vignette_image: None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExposureMode {
    Manual,
    Auto,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToneMapper {
    Linear,
    Reinhard,
    ReinhardExtended,
    Hable,
    Aces,
    PbrNeutral,
    Agx,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BloomMode {
    Add,
    EnergyConserving,
}

file_names!(LightingModel { Lambert = "lambert", Phong = "phong", BlinnPhong = "blinn-phong" });
file_names!(ShadingMode { Flat = "flat", Gouraud = "gouraud", Phong = "phong" });
file_names!(DiffuseMethod { Sh = "sh", None = "none", IrradianceMap = "irradiance-map" });
file_names!(Quality { Manual = "manual", Auto = "auto" });
file_names!(ResolveFilter { Box = "box", LuminanceWeighted = "luminance-weighted" });
file_names!(ExposureMode { Manual = "manual", Auto = "auto" });
file_names!(ToneMapper {
    Linear = "linear",
    Reinhard = "reinhard",
    ReinhardExtended = "reinhard-extended",
    Hable = "hable",
    Aces = "aces",
    PbrNeutral = "pbr-neutral",
    Agx = "agx",
});
file_names!(BloomMode { Add = "add", EnergyConserving = "energy-conserving" });

/// Every error is one line that names the file (and for scene files the line and key).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}: no such file", .path.display())]
    NotFound { path: PathBuf },
    /// Any other failure to read a file (permissions, not UTF-8, ...).
    #[error("{}: {message}", .path.display())]
    Io { path: PathBuf, message: String },
    /// A syntax or value error in the scene file. `key` is the dotted path of the offending
    /// key or table (`objects[1].radius`), empty for syntax errors and the top level.
    #[error("{}:{line}: {}{message}", .path.display(), key_prefix(.key))]
    At { path: PathBuf, line: usize, key: String, message: String },
    /// A mesh file (glTF) that cannot be used.
    #[error("{}: {message}", .path.display())]
    Mesh { path: PathBuf, message: String },
}

fn key_prefix(key: &str) -> String {
    if key.is_empty() {
        String::new()
    } else {
        format!("{key}: ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            position: Vec3::new(1.0, 2.0, 5.0),
            look_at: Vec3::new(0.5, 0.0, -1.0),
            up: Vec3::Y,
            fov_y_deg: 40.0,
            width: 320,
            height: 200,
            near: 0.05,
            far: 1000.0,
        }
    }

    #[test]
    fn look_at_projects_to_ndc_centre_and_up_is_positive_y() {
        let cam = camera();
        let clip = cam.proj() * cam.view();
        let centre = clip.project_point3(cam.look_at);
        assert!(centre.x.abs() < 1e-5 && centre.y.abs() < 1e-5, "{centre}");
        assert!(centre.z > 0.0 && centre.z < 1.0, "depth in wgpu's 0..1: {}", centre.z);

        let above = clip.project_point3(cam.look_at + Vec3::Y * 0.5);
        assert!(above.y > 0.0, "{above}");
        assert!(above.x.abs() < 0.2, "{above}");
        // +X is to the right when looking down −Z.
        let straight = Camera { look_at: Vec3::new(1.0, 2.0, 0.0), ..cam };
        let clip = straight.proj() * straight.view();
        assert!(clip.project_point3(Vec3::new(1.5, 2.0, 0.0)).x > 0.0);
    }

    #[test]
    fn near_and_far_map_to_depth_0_and_1() {
        let cam = Camera { look_at: Vec3::new(1.0, 2.0, 0.0), ..camera() };
        let clip = cam.proj() * cam.view();
        let near = clip.project_point3(cam.position - Vec3::Z * cam.near);
        let far = clip.project_point3(cam.position - Vec3::Z * cam.far);
        assert!(near.z.abs() < 1e-4, "{near}");
        assert!((far.z - 1.0).abs() < 1e-4, "{far}");
        assert!((cam.aspect() - 1.6).abs() < 1e-6);
    }
}
