//! Scene description: the TOML scene file (see `docs/scene-format.md`), its validated in-memory
//! form, and the triangle meshes built from it.
//!
//! Everything here is in world space: right-handed, +Y up (`docs/conventions.md`).

mod animation;
mod framing;
mod gltf_check;
mod gltf_import;
mod gltf_material;
mod gltf_report;
pub mod live;
mod mesh;
mod parse;
pub mod schema;
mod tangents;
pub mod textures;
mod write;

use std::collections::HashMap;
use std::path::PathBuf;

use glam::{Mat4, Vec3};

pub use crate::codes::{DiffuseMethod, LightingModel, ToneMapper};
pub use crate::error::SceneError;
pub use animation::{Animation, CapturePoint, CaptureSettings, CaptureUpdate};
pub use framing::{bounding_spheres, edges_are_analytic, framing_warnings, plane_edges_are_analytic};
pub use gltf_import::{camera_names, material_names};
pub use gltf_report::{gltf_reports, GltfReport, ImageReport};
pub use mesh::{
    build_meshes, build_meshes_reporting, plane_axes, sphere_lod_indices, sphere_lod_strides, sphere_mesh, Mesh,
    OcclusionMap, PlaneSquare,
};
pub use parse::{load_scene, load_scene_with, parse_scene, parse_scene_with};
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
    /// The scene file as passed to [`load_scene`] / [`parse_scene`]; relative paths in it were
    /// resolved against its folder.
    pub source_path: PathBuf,
    /// SHA-256 (lower-case hex) of the scene file's bytes, for provenance in outputs.
    pub source_hash: String,
    /// `[camera]`: the view and the image size.
    pub camera: Camera,
    /// `[probe]`: the environment; `None` when the file has no `[probe]` table.
    pub probe: Option<ProbeDesc>,
    /// `c_amb` in `I_amb = m_amb ⊗ c_amb`.
    pub ambient: Vec3,
    /// `[[materials]]` in file order; [`build_meshes`] appends those converted from glTF files.
    /// [`Object::material`] and [`Mesh::material`] index this.
    pub materials: Vec<Material>,
    /// `[[objects]]` in file order.
    pub objects: Vec<Object>,
    /// `[[lights]]` in file order.
    pub lights: Vec<Light>,
    /// `[render]`: how the frame is rendered (diffuse term, antialiasing, quality).
    pub render: RenderSettings,
    /// `[post]`: the compute post chain (exposure, bloom, tone mapping, vignette).
    pub post: PostSettings,
    /// `[[capture_points]]`: extra live cube captures.
    pub capture_points: Vec<CapturePoint>,
    /// `animation.fps`: default frame rate of an animated render (`--frames N` without `--fps`).
    pub fps: f32,
    /// Where this scene's coordinates start in the file's world: zero as parsed; moved by
    /// [`Scene::move_origin`] when the scene lies far from the file's origin.
    pub origin: Vec3,
}

/// A scene whose reference point (the camera, else its first object) lies this far from the
/// file's origin on some axis is re-expressed about that point before its meshes are built
/// (`Scene::floating_origin`): at 10⁶ an f32 keeps 1/16 of a unit, at 1024 still 10⁻⁴.
pub const FLOATING_ORIGIN_BEYOND: f32 = 1024.0;

impl Scene {
    /// The point to re-express a far-away scene about (docs/scene-format.md, "The camera"): the
    /// camera when the file places it, else the first object's pivot; `None` when it lies within
    /// [`FLOATING_ORIGIN_BEYOND`] of the origin (the scene is kept bit for bit).
    pub fn floating_origin(&self) -> Option<Vec3> {
        let reference = match self.camera.source.kind {
            CameraKind::Table => self.camera.position,
            _ => self.objects.first().map_or(Vec3::ZERO, Object::pivot),
        };
        (reference.abs().max_element() > FLOATING_ORIGIN_BEYOND).then_some(reference)
    }

    /// Re-express every world-space position about `to` (a rigid move: directions, sizes and
    /// what the camera sees do not change). Nearby f32 values subtract exactly, so geometry
    /// near `to` keeps its precision when the meshes are built from the moved scene.
    pub fn move_origin(&mut self, to: Vec3) {
        let c = &mut self.camera;
        (c.position, c.look_at) = (c.position - to, c.look_at - to);
        for o in &mut self.objects {
            match &mut o.shape {
                Shape::Sphere { center, .. } | Shape::Plane { center, .. } => *center -= to,
                Shape::Gltf { transform, placement, .. } => {
                    placement.translation -= to;
                    transform.w_axis -= to.extend(0.0);
                }
            }
            if let Some(Animation::Orbit { center, .. }) = &mut o.animation {
                *center -= to;
            }
        }
        for l in &mut self.lights {
            if let LightKind::Point { position } = &mut l.kind {
                *position -= to;
            }
        }
        for p in &mut self.capture_points {
            p.position -= to;
            if let Some(Animation::Orbit { center, .. }) = &mut p.animation {
                *center -= to;
            }
        }
        self.origin += to;
    }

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

/// The `[camera]` table: a pinhole camera, world space (right-handed, +Y up). Perspective,
/// unless a glTF camera it names is orthographic (`ortho_half_height`).
#[derive(Debug, Clone, PartialEq)]
pub struct Camera {
    /// Eye position, world space.
    pub position: Vec3,
    /// Point the camera looks at, world space; projects to the image centre. Differs from
    /// `position`.
    pub look_at: Vec3,
    /// Up hint, world space (default +Y); not parallel to the view direction, need not be unit length.
    pub up: Vec3,
    /// Vertical field of view in degrees, in (0, 180) (default 40). Unused when orthographic.
    pub fov_y_deg: f32,
    /// Orthographic: half the view's height in world units (glTF's `ymag`); `None` = perspective.
    pub ortho_half_height: Option<f32>,
    /// Image width in pixels, 1 ..= 16384.
    pub width: u32,
    /// Image height in pixels, 1 ..= 16384.
    pub height: u32,
    /// Near clip distance along the view direction, world units (> 0, default 0.05).
    pub near: f32,
    /// Far clip distance, world units (> `near`, finite, default 1000).
    pub far: f32,
    /// Where the view comes from, and which of its keys the file left to the renderer.
    pub source: CameraSource,
}

/// How a `[camera]` is placed: by its keys, by a glTF camera, or framed on the scene. The last
/// two are resolved by [`build_meshes`] (they need the models), which sets `kind` to `Table`
/// and keeps the rest for the record (docs/scene-format.md, "The camera").
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraSource {
    /// Placed by its keys, a glTF camera, or framed.
    pub kind: CameraKind,
    /// The file gave `near`: fitting keeps it.
    pub near_set: bool,
    /// The file gave `far`: fitting keeps it.
    pub far_set: bool,
    /// The file gave `height`: a glTF camera's aspect ratio does not change it.
    pub height_set: bool,
}

/// Where a camera's view comes from ([`CameraSource::kind`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum CameraKind {
    /// `position` and `look_at` given (or already resolved).
    #[default]
    Table,
    /// `camera.gltf = "NAME"`: the camera of that name in one of the scene's glTF models.
    Gltf(String),
    /// Neither: the scene's bounding sphere, seen from +Z, near and far fitted.
    Framed,
}

impl Camera {
    /// World → view matrix (right-handed, the camera looks down its −Z).
    pub fn view(&self) -> Mat4 {
        Mat4::look_at_rh(self.position, self.look_at, self.up)
    }

    /// View → clip matrix with wgpu's depth range 0..1 (glam's `perspective_rh` is 0..1;
    /// `perspective_rh_gl` would be the GL −1..1 one).
    pub fn proj(&self) -> Mat4 {
        match self.ortho_half_height {
            Some(h) => {
                let w = h * self.aspect();
                Mat4::orthographic_rh(-w, w, -h, h, self.near, self.far)
            }
            None => Mat4::perspective_rh(self.fov_y_deg.to_radians(), self.aspect(), self.near, self.far),
        }
    }

    /// Width / height.
    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// Half the view's height in world units at view depth `depth`: how large things look.
    pub fn half_height_at(&self, depth: f32) -> f32 {
        self.ortho_half_height.unwrap_or_else(|| depth * (self.fov_y_deg.to_radians() * 0.5).tan())
    }

    /// Unit view direction.
    pub fn forward(&self) -> Vec3 {
        (self.look_at - self.position).normalize()
    }

    /// Radius in pixels on screen of a sphere of `radius` whose centre is `distance` away.
    pub fn radius_on_screen_px(&self, radius: f32, distance: f32) -> f32 {
        let half_px = self.height as f32 / 2.0;
        match self.ortho_half_height {
            Some(h) => radius / h * half_px,
            None if distance > radius => {
                (radius / distance).asin().tan() / (self.fov_y_deg.to_radians() / 2.0).tan() * half_px
            }
            None => f32::INFINITY, // the camera is inside
        }
    }

    /// The ray through normalised device coordinates `ndc` (x right, y up, −1..1): origin and
    /// unit direction — from the eye when perspective, from the near plane when orthographic.
    pub fn ray(&self, ndc: glam::Vec2) -> (Vec3, Vec3) {
        let inv = (self.proj() * self.view()).inverse();
        let far = inv.project_point3(ndc.extend(1.0));
        let origin = match self.ortho_half_height {
            Some(_) => inv.project_point3(ndc.extend(0.0)),
            None => self.position,
        };
        (origin, (far - origin).normalize())
    }
}

/// Where a probe's radiance comes from: exactly one of the `[probe]` keys `path`, `faces`, `color`.
#[derive(Debug, Clone, PartialEq)]
pub enum ProbeSource {
    /// One image holding the whole environment in some layout.
    File(PathBuf),
    /// Six cube faces in the order +X, −X, +Y, −Y, +Z, −Z.
    Faces([PathBuf; 6]),
    /// A uniform environment of this radiance (white-furnace tests).
    Uniform(Vec3),
}

/// The `[probe]` table: the HDR environment that lights the scene and is drawn behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct ProbeDesc {
    /// The image file(s), or a uniform colour.
    pub source: ProbeSource,
    /// One of `latlong angular sphere cross vcross hcross strip faces`; `None` = detect from the
    /// image shape. Always `Some("faces")` for `ProbeSource::Faces`, `None` for `Uniform`.
    pub layout: Option<String>,
    /// Multiplies the radiance (≥ 0, finite; default 1).
    pub intensity: f32,
    /// Rotation of the environment about +Y in degrees, counter-clockwise seen from above.
    pub rotation_y_deg: f32,
    /// Edge of the cube map the probe is resampled to; `None` = the renderer chooses.
    pub cube_size: Option<u32>,
    /// A static prefiltered probe folder written by `pytools prefilter` (manifest.json, sh.json,
    /// irradiance.exr, …): its SH replace the GPU projection, its irradiance cube serves
    /// `[render] diffuse = "irradiance-map"`.
    pub prefiltered: Option<PathBuf>,
}

/// A material's `shading`: where lighting is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShadingMode {
    /// `flat`: once per face.
    Flat,
    /// `gouraud`: per vertex, interpolated.
    Gouraud,
    /// `phong`: per pixel, from interpolated normals.
    Phong,
}

/// One `[[materials]]` entry (or a material converted from a glTF file). Colours are linear RGB.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Unique, non-empty name that objects refer to.
    pub name: String,
    /// `m_amb` in `I_amb = m_amb ⊗ c_amb` (non-negative; default black).
    pub ambient: Vec3,
    /// Diffuse colour (non-negative; default 0.8 grey).
    pub diffuse: Vec3,
    /// Specular colour (non-negative; default black).
    pub specular: Vec3,
    /// Phong / Blinn-Phong exponent (> 0; default 32).
    pub shininess: f32,
    /// 0 = no environment reflection, 1 = perfect mirror.
    pub reflectivity: f32,
    /// Exponent n of the normalised Phong lobe (n+1)/(2π)·max(R·ω, 0)^n that the reflected
    /// environment is convolved with (docs/glossy.md); `None` = a perfect mirror.
    pub reflection_shininess: Option<f32>,
    /// Colour the reflected environment is multiplied by (linear RGB, default white; a glTF
    /// metal's base colour).
    pub reflection_tint: Vec3,
    /// Reflection model for the lights (default Phong); `pbr` for the lights and the
    /// environment alike, from the five fields below (docs/pbr.md).
    pub lighting: LightingModel,
    /// `pbr`: base colour (linear RGB in [0, 1]; default white, glTF's).
    pub base_color: Vec3,
    /// `pbr`: 0 dielectric, 1 metal (default 0).
    pub metallic: f32,
    /// `pbr`: perceptual roughness r; the GGX width is α = r² (default 0.5).
    pub roughness: f32,
    /// `pbr`: the dielectric's index of refraction: F0 = ((ior − 1)/(ior + 1))², 0.04 at the
    /// default 1.5.
    pub ior: f32,
    /// Emitted radiance added to what the surface reflects (linear RGB, default black).
    pub emissive: Vec3,
    /// Per face, per vertex or per pixel (default Phong = per pixel).
    pub shading: ShadingMode,
}

impl Default for Material {
    /// The schema's defaults (the `[[materials]]` table with only a name).
    fn default() -> Material {
        Material {
            name: String::new(),
            ambient: Vec3::ZERO,
            diffuse: Vec3::splat(0.8),
            specular: Vec3::ZERO,
            shininess: 32.0,
            reflectivity: 0.0,
            reflection_shininess: None,
            reflection_tint: Vec3::ONE,
            lighting: LightingModel::Phong,
            shading: ShadingMode::Phong,
            base_color: Vec3::ONE,
            metallic: 0.0,
            roughness: 0.5,
            ior: 1.5,
            emissive: Vec3::ZERO,
        }
    }
}

impl Material {
    /// A `pbr` material as the nearest Phong-family one, for what reads only those fields (the
    /// local-light bake): Lambert albedo base·(1 − metallic), a glossy reflection of
    /// `metallic` tinted by the base colour through the Phong lobe of GGX width α = r² (n_R =
    /// (2/α² − 2)/4, docs/glossy.md). Other materials are returned as they are.
    pub fn phong_equivalent(&self) -> Material {
        if !self.pbr() {
            return self.clone();
        }
        let alpha = self.roughness * self.roughness;
        Material {
            diffuse: self.base_color * (1.0 - self.metallic),
            reflectivity: self.metallic,
            reflection_shininess: (self.roughness > 0.0).then(|| (0.5 / (alpha * alpha) - 0.5).clamp(0.0, 1.0e6)),
            reflection_tint: self.base_color,
            lighting: LightingModel::Lambert,
            ..self.clone()
        }
    }

    /// Shaded by the metallic-roughness BRDF (docs/pbr.md), not the Phong family.
    pub fn pbr(&self) -> bool {
        self.lighting == LightingModel::Pbr
    }

    /// The dielectric reflectance at normal incidence from the IOR, F0 = ((η − 1)/(η + 1))².
    pub fn dielectric_f0(&self) -> f32 {
        ((self.ior - 1.0) / (self.ior + 1.0)).powi(2)
    }

    /// Reflects the environment through a Phong lobe (`reflection_shininess`), not as a mirror.
    pub fn glossy(&self) -> bool {
        self.reflectivity > 0.0 && self.reflection_shininess.is_some()
    }
}

/// An object's geometry, from its `shape` key. World space.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// `shape = "sphere"`: a UV sphere with +Y through the poles.
    Sphere {
        /// Centre, world space.
        center: Vec3,
        /// Radius, world units (> 0).
        radius: f32,
        /// Divisions around the Y axis, 3 ..= 4096 (default 64).
        segments: u32,
        /// Divisions from pole to pole, 2 ..= 4096 (default 32).
        rings: u32,
        /// Per-pixel ray–sphere intersection on a bounding mesh (exact normal, silhouette and
        /// depth whatever the tessellation); only for Phong shading, where it is the default.
        exact: bool,
    },
    /// `shape = "plane"`: a square, front face on the side `normal` points to.
    Plane {
        /// Centre of the square, world space.
        center: Vec3,
        /// Unit normal (normalised on load).
        normal: Vec3,
        /// Edge length, world units (> 0).
        size: f32,
        /// Quads along each edge, 1 ..= 1024 (default 1).
        subdivisions: u32,
    },
    /// `shape = "gltf"`: a glTF 2.0 model (`.glb` or `.gltf`).
    Gltf {
        /// The model file, resolved against the scene file's folder.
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
    /// Translation, world units (the object's pivot).
    pub translation: Vec3,
    /// Euler angles in degrees about the world X, Y, Z axes, applied in that order.
    pub rotation_deg: Vec3,
    /// Per-axis scale; every component non-zero (a negative one mirrors).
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

/// One `[[objects]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Object {
    /// The optional `name` key; prefixes the names of materials converted from its glTF file.
    pub name: Option<String>,
    /// Geometry at rest, world space.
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

impl Scene {
    /// Whether object `i` takes its diffuse light from a capture of its own (`local_light`): a
    /// sphere or glTF object none of whose meshes (`meshes`) is reflective, with its capture on,
    /// whose light is not baked ([`Scene::local_light_baked`]).
    pub fn lit_by_own_capture(&self, meshes: &[Mesh], i: usize) -> bool {
        let o = &self.objects[i];
        self.render.local_light
            && !self.local_light_baked(i)
            && o.capture.enabled
            && !matches!(o.shape, Shape::Plane { .. })
            && meshes.iter().filter(|m| m.object == i).all(|m| self.materials[m.material].reflectivity <= 0.0)
    }
}

impl Scene {
    /// `local_light` with `occlusion = "baked"`: object `i`, if static, has the light of its
    /// neighbours baked with its occlusion (src/bake/local_light.rs) and takes its diffuse
    /// light from the static probe plus that bake, not from a capture.
    pub fn local_light_baked(&self, i: usize) -> bool {
        self.render.local_light && self.render.occlusion == OcclusionMode::Baked && self.objects[i].animation.is_none()
    }

    /// Object `i` mirrors the environment (one of its meshes' materials has reflectivity > 0)
    /// and has a live capture of its own for that.
    pub fn has_mirror_capture(&self, meshes: &[Mesh], i: usize) -> bool {
        self.objects[i].capture.enabled
            && meshes.iter().any(|m| m.object == i && self.materials[m.material].reflectivity > 0.0)
    }
}

impl Object {
    /// For a glTF object, the first half of the names of the materials its import converts
    /// (`<prefix>/<glTF material>`): its `name`, else the model file's stem.
    pub fn import_prefix(&self) -> Option<String> {
        let Shape::Gltf { path, .. } = &self.shape else { return None };
        Some(self.name.clone().unwrap_or_else(|| path.file_stem().unwrap_or_default().to_string_lossy().into_owned()))
    }

    /// The object's rest centre: a sphere's or plane's `center`, a glTF object's translation.
    /// Spins turn about it; the live capture of a reflective object is taken there.
    pub fn pivot(&self) -> Vec3 {
        match &self.shape {
            Shape::Sphere { center, .. } | Shape::Plane { center, .. } => *center,
            Shape::Gltf { transform, .. } => transform.w_axis.truncate(),
        }
    }
}

/// A light's `kind` and where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LightKind {
    /// `kind = "point"`: light from a point.
    Point {
        /// Position, world space.
        position: Vec3,
    },
    /// `direction` is the unit direction the light travels in (from the light to the scene).
    Directional {
        /// Unit direction of travel, world space.
        direction: Vec3,
    },
}

/// One `[[lights]]` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Point or directional, with its position or direction.
    pub kind: LightKind,
    /// Radiant colour: the file's `color × intensity`.
    pub color: Vec3,
    /// `[constant, linear, quadratic]`: a point light is divided by `c + l·d + q·d²`.
    /// Default `[1, 0, 0]` = no attenuation. Unused for directional lights.
    pub attenuation: Vec3,
}

/// The `[render]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Source of the image-based diffuse irradiance (default SH).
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
    /// The specular of `pbr` materials from the environment: 0 = the split sum (prefiltered
    /// GGX rungs × DFG), N = the BRDF integral itself from N view-dependent GGX samples with
    /// filtered lookups (docs/pbr.md, "Two estimators").
    pub specular_samples: u32,
    /// Under the split sum, the specular of a `pbr` surface's rim (n·v < 0.3) integrated with
    /// this many view-dependent GGX samples instead (0: off; docs/pbr.md, "The rim").
    pub rim_samples: u32,
    /// Steps of the distance-impostor lookup of live captures (0 = looked up from the capture's
    /// centre, as if what it shows were infinitely far; docs/reflections.md).
    pub parallax_steps: u32,
    /// Exact spheres in a single-sample camera pass are anti-aliased by their analytic pixel
    /// coverage (docs/antialiasing.md, "Analytic coverage"); false: one ray a pixel.
    pub sphere_coverage: bool,
    /// A one-sample camera's frame is edge-filtered after the fact (FXAA's search in linear
    /// HDR; docs/antialiasing.md, "Edge filtering after the fact").
    pub edge_aa: bool,
    /// In a one-sample camera pass the silhouettes of opaque meshes are drawn by their analytic
    /// pixel coverage, mixing each edge pixel with its neighbour across the edge
    /// (docs/antialiasing.md, "Silhouettes of meshes").
    pub mesh_coverage: bool,
    /// Take a probe's dominant light (a small bright sun) out of the SH and shade it as a
    /// directional light (src/ibl/dominant.rs, docs/stability.md).
    pub dominant_light: bool,
    /// The camera renders ⌈scale · width⌉ × ⌈scale · height⌉ pixels, upsampled bilinearly to the
    /// frame (dynamic resolution; 1 = full size).
    pub resolution_scale: f32,
    /// `auto` (the default): the knobs the file leaves out are chosen to meet `error_budget` as
    /// cheaply as predicted (src/quality.rs); `manual`: the keys as written.
    pub quality: Quality,
    /// The error `auto` aims for: the larger of the median relative luminance error over the
    /// objects' pixels and over their silhouettes' (src/quality.rs `Model::error`).
    pub error_budget: f64,
    /// Which of the knobs `auto` chooses the file sets itself.
    pub explicit: ExplicitKeys,
    /// Ambient occlusion of the diffuse image-based light (docs/dissertation.md, §5.4.2.1; docs/occlusion.md).
    pub occlusion: OcclusionMode,
    /// Cosine-weighted rays per vertex of a baked occlusion (stratified, k × k with k = ⌈√n⌉).
    pub occlusion_samples: u32,
    /// With `occlusion = "baked"`, planes are tessellated to at least this many cells a side
    /// (per-vertex occlusion: a contact shadow needs vertices under it).
    pub occlusion_grid: u32,
    /// Diffuse light from the local scene: every diffuse sphere and glTF object gets a live cube
    /// capture at its centre (32² faces unless its `capture_resolution` says otherwise) and takes
    /// its diffuse light from that capture's SH, which sees the other objects' light and
    /// occlusion (so it is neither baked nor occluded live; docs/occlusion.md).
    pub local_light: bool,
}

/// `[render] occlusion`: how the diffuse image-based light is occluded by the local scene.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OcclusionMode {
    /// `auto` (the default): chosen at load by what the scene needs (`bake::choose_occlusion`):
    /// `baked` with `local_light` for a static scene whose objects hide a share of each other's
    /// sky, else `none`. Never seen past `Prepared::load`.
    Auto,
    /// `none`: every point sees the whole environment.
    None,
    /// `baked`: per-vertex cosine-weighted visibility of every static object, by Monte-Carlo
    /// ray tracing against the static scene, cached on disk by a hash of the geometry; objects
    /// that move occlude and are occluded live (src/render/occluders.rs).
    Baked,
    /// `live`: no bake; every object is occluded by the others' analytic shapes (spheres and
    /// bounding spheres, planes), per pixel.
    Live,
}

/// `[render] quality`: who picks the cost/accuracy knobs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// `manual`: the keys as written and their defaults.
    Manual,
    /// `auto` (the default): the knobs the file leaves out are chosen to meet `error_budget`
    /// (src/quality.rs, docs/frontier.md).
    Auto,
}

/// The knobs of `quality = "auto"` that a scene file set itself (they win over the choice).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ExplicitKeys {
    /// `[render] msaa` is set.
    pub msaa: bool,
    /// `[render] supersample` is set.
    pub supersample: bool,
    /// `[render] reflection_taps` is set.
    pub reflection_taps: bool,
    /// `[render] resolution_scale` is set.
    pub resolution_scale: bool,
    /// Some sphere sets `exact`.
    pub exact: bool,
    /// `[probe] cube_size` is set.
    pub cube_size: bool,
    /// Some reflective object sets `capture_resolution`.
    pub capture_resolution: bool,
    /// `[render] local_light` is set.
    pub local_light: bool,
    /// `[render] diffuse` is set.
    pub diffuse: bool,
    /// `[render] edge_aa` is set.
    pub edge_aa: bool,
    /// `[render] mesh_coverage` is set.
    pub mesh_coverage: bool,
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
            specular_samples: d.uint("specular_samples"),
            rim_samples: d.uint("rim_samples"),
            parallax_steps: d.uint("parallax_steps"),
            sphere_coverage: d.boolean("sphere_coverage"),
            edge_aa: d.boolean("edge_aa"),
            mesh_coverage: d.boolean("mesh_coverage"),
            dominant_light: d.boolean("dominant_light"),
            resolution_scale: d.float("resolution_scale") as f32,
            quality: d.choice("quality", Quality::from_file_name),
            error_budget: d.float("error_budget"),
            explicit: ExplicitKeys::default(),
            occlusion: d.choice("occlusion", OcclusionMode::from_file_name),
            occlusion_samples: d.uint("occlusion_samples"),
            occlusion_grid: d.uint("occlusion_grid"),
            local_light: d.boolean("local_light"),
        }
    }
}

/// `[render] resolve`: how samples become a pixel.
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
    /// Manual (`ev`) or automatic exposure (default manual).
    pub exposure: ExposureMode,
    /// manual: scale = 2^ev; auto: compensation.
    pub ev: f32,
    /// Reinhard's key value for automatic exposure.
    pub key: f32,
    /// Adaptation speed (1/s) of automatic exposure in sequences; 0 = none.
    pub adapt_speed: f32,
    /// Tone-mapping operator (default Reinhard).
    pub tonemap: ToneMapper,
    /// L_white of reinhard-extended.
    pub white_point: f32,
    /// Bloom on/off (default on).
    pub bloom: bool,
    /// Bright-pass threshold in luminance (scene-referred, ≥ 0; default 1).
    pub bloom_threshold: f32,
    /// Soft-knee width as a fraction of the threshold, 0 ..= 1 (default 0.5).
    pub bloom_knee: f32,
    /// Bloom strength s, 0 ..= 1 (default 0.05).
    pub bloom_strength: f32,
    /// Reduced levels L, 1 ..= 8 (default 5); the post chain caps it at what the frame size allows.
    pub bloom_levels: u32,
    /// The finest level blurred, k0 in 1 ..= 8 (default 2, quarter resolution): the bloom sums
    /// levels k0 … k0 + L − 1 (docs/post.md).
    pub bloom_start_level: u32,
    /// Gaussian σ in each level's own texels, (0, 16] (default 2).
    pub bloom_radius: f32,
    /// Weight a_k of each level (one per level, ≥ 0, not all 0); normalised to sum 1.
    pub bloom_weights: Vec<f32>,
    /// How the bloom is combined with the frame (default add).
    pub bloom_mode: BloomMode,
    /// Vignette strength v in 0 ..= 1: falloff `1 − v·r²`, r = 1 in the corners; 0 = off.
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
            bloom_start_level: d.uint("bloom_start_level"),
            bloom_radius: d.float("bloom_radius") as f32,
            bloom_weights: vec![1.0; bloom_levels as usize],
            bloom_mode: d.choice("bloom_mode", BloomMode::from_file_name),
            vignette: d.float("vignette") as f32,
            vignette_image: None,
        }
    }
}

/// `[post] exposure`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExposureMode {
    /// `manual`: scale = 2^ev.
    Manual,
    /// `auto`: scale = key / L_avg · 2^ev, from the log-average luminance (Reinhard).
    Auto,
}

/// `[post] bloom_mode`: how the bloom B joins the frame F.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BloomMode {
    /// `add`: F + s·B.
    Add,
    /// `energy-conserving`: (1 − s)·F + s·B.
    EnergyConserving,
}

file_names!(LightingModel { Lambert = "lambert", Phong = "phong", BlinnPhong = "blinn-phong", Pbr = "pbr" });
file_names!(ShadingMode { Flat = "flat", Gouraud = "gouraud", Phong = "phong" });
file_names!(DiffuseMethod { Sh = "sh", None = "none", IrradianceMap = "irradiance-map" });
file_names!(Quality { Manual = "manual", Auto = "auto" });
file_names!(OcclusionMode { Auto = "auto", None = "none", Baked = "baked", Live = "live" });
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
            ortho_half_height: None,
            source: CameraSource::default(),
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
        let straight = Camera { look_at: Vec3::new(1.0, 2.0, 0.0), ..cam.clone() };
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
