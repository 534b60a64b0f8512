//! Pass 1: the file's raw structure, as serde reads it. Every table `deny_unknown_fields`;
//! optional keys are `Option`s, their defaults applied in pass 2 next to the range checks.

use serde::Deserialize;

use crate::scene::*;

pub(super) type V3 = [f32; 3];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    pub(super) camera: Option<RawCamera>,
    pub(super) probe: Option<RawProbe>,
    pub(super) ambient: Option<RawAmbient>,
    #[serde(default)]
    pub(super) materials: Vec<RawMaterial>,
    #[serde(default)]
    pub(super) objects: Vec<RawObject>,
    #[serde(default)]
    pub(super) lights: Vec<RawLight>,
    pub(super) render: Option<RawRender>,
    pub(super) post: Option<RawPost>,
    #[serde(default)]
    pub(super) capture_points: Vec<RawCapturePoint>,
    pub(super) animation: Option<RawSceneAnimation>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub(super) gltf: Option<String>,
    pub(super) position: Option<V3>,
    pub(super) look_at: Option<V3>,
    pub(super) up: Option<V3>,
    pub(super) fov_y_deg: Option<f32>,
    pub(super) width: Option<u32>,
    pub(super) height: Option<u32>,
    pub(super) near: Option<f32>,
    pub(super) far: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawProbe {
    pub(super) path: Option<String>,
    pub(super) faces: Option<Vec<String>>,
    pub(super) color: Option<V3>,
    pub(super) layout: Option<String>,
    pub(super) intensity: Option<f32>,
    pub(super) rotation_y_deg: Option<f32>,
    pub(super) cube_size: Option<u32>,
    pub(super) prefiltered: Option<String>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAmbient {
    pub(super) color: Option<V3>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) name: String,
    pub(super) ambient: Option<V3>,
    pub(super) diffuse: Option<V3>,
    pub(super) specular: Option<V3>,
    pub(super) shininess: Option<f32>,
    pub(super) reflectivity: Option<f32>,
    pub(super) reflection_shininess: Option<f32>,
    pub(super) reflection_tint: Option<V3>,
    pub(super) lighting: Option<LightingModel>,
    pub(super) shading: Option<ShadingMode>,
    pub(super) base_color: Option<V3>,
    pub(super) metallic: Option<f32>,
    pub(super) roughness: Option<f32>,
    pub(super) ior: Option<f32>,
    pub(super) emissive: Option<V3>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum ShapeKind {
    Sphere,
    Plane,
    Gltf,
}

impl ShapeKind {
    /// The value of `shape` (the schema's selector).
    pub(super) fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Plane => "plane",
            ShapeKind::Gltf => "gltf",
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    pub(super) shape: ShapeKind,
    pub(super) name: Option<String>,
    pub(super) center: Option<V3>,
    pub(super) radius: Option<f32>,
    pub(super) segments: Option<u32>,
    pub(super) rings: Option<u32>,
    pub(super) exact: Option<bool>,
    pub(super) normal: Option<V3>,
    pub(super) size: Option<f32>,
    pub(super) subdivisions: Option<u32>,
    pub(super) path: Option<String>,
    pub(super) translation: Option<V3>,
    pub(super) rotation_deg: Option<V3>,
    pub(super) scale: Option<RawScale>,
    pub(super) material: Option<String>,
    pub(super) material_overrides: Option<HashMap<String, String>>,
    pub(super) capture_resolution: Option<u32>,
    pub(super) capture_update: Option<RawUpdate>,
    pub(super) capture: Option<bool>,
    pub(super) animation: Option<RawAnimation>,
}

/// `update = "every_frame"` or `update = 2`; checked in pass 2.
#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum RawUpdate {
    Name(String),
    Faces(i64),
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum AnimationKind {
    Orbit,
    Spin,
    Translate,
    Bounce,
}

impl AnimationKind {
    pub(super) fn name(self) -> &'static str {
        match self {
            AnimationKind::Orbit => "orbit",
            AnimationKind::Spin => "spin",
            AnimationKind::Translate => "translate",
            AnimationKind::Bounce => "bounce",
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawAnimation {
    pub(super) kind: AnimationKind,
    pub(super) center: Option<V3>,
    pub(super) axis: Option<V3>,
    pub(super) period_s: Option<f32>,
    pub(super) phase_deg: Option<f32>,
    pub(super) velocity: Option<V3>,
    pub(super) amplitude: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCapturePoint {
    pub(super) name: Option<String>,
    pub(super) position: V3,
    pub(super) resolution: Option<u32>,
    pub(super) update: Option<RawUpdate>,
    pub(super) animation: Option<RawAnimation>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSceneAnimation {
    pub(super) fps: Option<f32>,
}

/// `scale = 2.0` or `scale = [1.0, 2.0, 1.0]`.
#[derive(Deserialize)]
#[serde(untagged)]
pub(super) enum RawScale {
    Uniform(f32),
    PerAxis(V3),
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
pub(super) enum RawLightKind {
    Point,
    Directional,
}

impl RawLightKind {
    pub(super) fn name(self) -> &'static str {
        match self {
            RawLightKind::Point => "point",
            RawLightKind::Directional => "directional",
        }
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLight {
    pub(super) kind: RawLightKind,
    pub(super) position: Option<V3>,
    pub(super) direction: Option<V3>,
    pub(super) color: Option<V3>,
    pub(super) intensity: Option<f32>,
    pub(super) attenuation: Option<V3>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawRender {
    pub(super) diffuse: Option<DiffuseMethod>,
    pub(super) background: Option<bool>,
    pub(super) msaa: Option<u32>,
    pub(super) supersample: Option<u32>,
    pub(super) resolve: Option<ResolveFilter>,
    pub(super) anisotropy: Option<u32>,
    pub(super) reflection_taps: Option<u32>,
    pub(super) specular_samples: Option<u32>,
    pub(super) rim_samples: Option<u32>,
    pub(super) parallax_steps: Option<u32>,
    pub(super) sphere_coverage: Option<bool>,
    pub(super) edge_aa: Option<bool>,
    pub(super) mesh_coverage: Option<bool>,
    pub(super) dominant_light: Option<bool>,
    pub(super) resolution_scale: Option<f32>,
    pub(super) quality: Option<Quality>,
    pub(super) error_budget: Option<f64>,
    pub(super) occlusion: Option<OcclusionMode>,
    pub(super) occlusion_samples: Option<u32>,
    pub(super) occlusion_grid: Option<u32>,
    pub(super) local_light: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPost {
    pub(super) exposure: Option<ExposureMode>,
    pub(super) ev: Option<f32>,
    pub(super) key: Option<f32>,
    pub(super) adapt_speed: Option<f32>,
    pub(super) tonemap: Option<ToneMapper>,
    pub(super) white_point: Option<f32>,
    pub(super) bloom: Option<bool>,
    pub(super) bloom_threshold: Option<f32>,
    pub(super) bloom_knee: Option<f32>,
    pub(super) bloom_strength: Option<f32>,
    pub(super) bloom_levels: Option<u32>,
    pub(super) bloom_start_level: Option<u32>,
    pub(super) bloom_radius: Option<f32>,
    pub(super) bloom_weights: Option<Vec<f32>>,
    pub(super) bloom_mode: Option<BloomMode>,
    pub(super) vignette: Option<f32>,
    pub(super) vignette_image: Option<String>,
}
