//! `[render] quality = "auto"`: the cheapest settings predicted to meet an error budget for
//! this scene (docs/frontier.md).
//!
//! Two fitted models, both in `assets/frontier/model.json` (written by `pytools frontier-fit`
//! from a measured speed-against-accuracy frontier, embedded at build time):
//! - **error**: each object's median relative luminance error, from what it is (mirror or
//!   diffuse, its size on screen, whether it reflects other objects, the probe's sun share) and
//!   the settings: e = sqrt(floor² + Σ term²), each knob's term the error it adds on its own;
//!   the scene's error is the pixel-weighted median of its objects' errors (the frontier's
//!   metric: median over the objects' pixels);
//! - **edges**: the median relative error over the silhouette pixels (the frontier's edge term,
//!   docs/frontier.md "Edges"), from how each object's silhouette is drawn (analytic coverage,
//!   4× MSAA or one ray a pixel) and its class, times a factor per knob;
//! - **cost**: frame milliseconds, linear in what each knob multiplies (camera samples, mirror
//!   pixels × taps, live capture texels).
//!
//! The budget is stated in what people see: the larger of the two ([`Model::error`]). Every
//! combination of the knobs the scene did not set itself is predicted, and the cheapest
//! within the budget is chosen; when none is, the knee: the cheapest within [`KNEE_MARGIN`] of the
//! most accurate, and frame.json says so.

use crate::probe::{Layout, LoadedProbe};
use crate::scene::{DiffuseMethod, ExplicitKeys as Explicit, Mesh, Scene, ShadingMode, Shape};
use serde::{Deserialize, Serialize};

/// The fitted model, as `pytools frontier-fit` writes it (docs/frontier.md has the format).
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct Model {
    /// Format version of `model.json`.
    pub version: u32,
    /// Where the coefficients come from (a frontier run).
    pub fitted_from: String,
    /// Error model of mirror objects.
    pub mirror: MirrorModel,
    /// Error model of diffuse objects.
    pub diffuse: DiffuseModel,
    /// Error model of `pbr` (glTF metallic-roughness) objects.
    pub pbr: PbrModel,
    /// Error model of the silhouettes.
    pub edges: EdgeModel,
    /// Frame-time model.
    pub cost: CostModel,
    /// Factor on every prediction: the 90th percentile of measured / predicted over the fit
    /// points (≥ 1), so a budget is met by what the model has seen of its own error.
    pub safety: f64,
}

/// Median relative luminance error of a mirror (reflectivity ≥ 0.5) object. Every term but
/// `floor_local` is a fraction (0.01 = 1 %) per unit of the probe's detail
/// ([`probe_detail`]): a reflection's filtering errors grow with how much a texel differs from
/// its neighbours, relative to itself (measured: 6× from pisa to grace for every knob).
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct MirrorModel {
    /// At the most accurate settings, reflecting the probe only.
    pub floor: f64,
    /// Added when other objects are in the scene (the capture shows them without their
    /// shadows and interreflection).
    pub floor_local: f64,
    /// One reflection tap instead of four.
    pub taps1: f64,
    /// The 64×32 mesh's normals instead of the exact sphere.
    pub mesh: f64,
    /// One sample a pixel instead of four, × (100 px / radius on screen): silhouettes.
    pub msaa1: f64,
    /// Probe cube at 1/2 and 1/4 of the rule's size.
    pub cube_half: f64,
    /// Probe cube at 1/4 of the rule's size.
    pub cube_quarter: f64,
    /// Live capture at 1/2 and 2× the rule's size.
    pub capture_half: f64,
    /// Live capture at 2× the rule's size.
    pub capture_double: f64,
    /// Factor on every term but `floor_local` when other objects are in the scene: the capture
    /// shows their edges, which the reflection's filtering must resolve too.
    pub local_gain: f64,
    /// Factor on every term but `floor_local` at supersample 2.
    pub supersample2: f64,
    /// Rendering at half resolution (`resolution_scale = 0.5`), upsampled.
    pub half_resolution: f64,
}

/// Median relative luminance error of a diffuse object.
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct DiffuseModel {
    /// Error at the most accurate settings (a fraction, 0.01 = 1 %).
    pub floor: f64,
    /// Added per unit of the probe's sun share (order-2 SH cannot hold a small bright sun).
    pub floor_per_sun_share: f64,
    /// Added when other objects are in the scene (no occlusion or interreflection).
    pub floor_local: f64,
    /// Added instead when other objects are in the scene and their light on each other is
    /// baked (`occlusion = "auto"` bakes where objects meet: docs/occlusion.md).
    pub floor_local_baked: f64,
    /// One sample a pixel instead of four, × (100 px / radius on screen): silhouettes.
    pub msaa1: f64,
    /// The sphere mesh's normals instead of the exact sphere.
    pub mesh: f64,
    /// Rendering at half resolution (`resolution_scale = 0.5`), upsampled.
    pub half_resolution: f64,
    /// Factor on the probe's part of the floor (`floor` + `floor_per_sun_share`) with
    /// `diffuse = "irradiance-map"`: the brute-force E(n) made at load instead of order-2 SH.
    #[serde(default = "one")]
    pub irradiance_map: f64,
}

/// Median relative luminance error of a `pbr` object (glTF metallic-roughness, docs/pbr.md):
/// its floor is what the split-sum IBL, the occlusion texture and the textures' filtering leave
/// against the path tracer (self-shadowing and interreflection the real-time path lacks); the
/// knobs as for diffuse objects, plus the probe cube (its metals reflect it).
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct PbrModel {
    /// Error at the most accurate settings (a fraction, 0.01 = 1 %).
    pub floor: f64,
    /// Added when other objects are in the scene.
    pub floor_local: f64,
    /// One sample a pixel instead of four, × (100 px / radius on screen): silhouettes and the
    /// textures' detail.
    pub msaa1: f64,
    /// The sphere mesh's normals instead of the exact sphere.
    pub mesh: f64,
    /// Rendering at half resolution (`resolution_scale = 0.5`), upsampled.
    pub half_resolution: f64,
    /// Probe cube at 1/2 of the rule's size.
    pub cube_half: f64,
    /// Probe cube at 1/4 of the rule's size.
    pub cube_quarter: f64,
    /// Factor on the floor at supersample 2: the path tracer averages the shading of a pixel's
    /// texture detail (normal-mapped, specular), one shading sample a pixel shades its average.
    pub supersample2: f64,
}

/// The edge term of one class of object by how its silhouette is drawn (fractions, 0.01 = 1 %).
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
pub struct EdgeDrawing {
    /// One sample a pixel with the analytic coverage of an exact sphere or a plane.
    pub coverage: f64,
    /// 4× MSAA.
    pub msaa4: f64,
    /// One ray a pixel.
    pub one_ray: f64,
}

/// Median relative luminance error over the silhouette pixels (those the reference's 4 × 4
/// sub-pixel coverage of an object leaves strictly between 0 and 1): per object its class's
/// [`EdgeDrawing`] term times the factors of the settings; the scene's, the pixel-weighted mean
/// of its objects' times `safety`. Fitted by `pytools frontier-fit` (docs/frontier.md, "The
/// edge model").
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct EdgeModel {
    /// Mirror spheres, per unit of the probe's detail ([`probe_detail`]): a mirror's rim
    /// reflects what lies behind it, so its edge is as busy as the probe is.
    pub mirror: EdgeDrawing,
    /// Diffuse objects, and mirrors that are not spheres.
    pub diffuse: EdgeDrawing,
    /// `pbr` objects.
    pub pbr: EdgeDrawing,
    /// Factor for a sphere drawn as its mesh (facets in the silhouette).
    pub mesh: f64,
    /// Factor on a mirror sphere with one reflection tap (its rim is where the reflection is
    /// minified most).
    pub taps1: f64,
    /// Factor at supersample 2.
    pub supersample2: f64,
    /// Factor at half resolution, upsampled.
    pub half_resolution: f64,
    /// Factor on an edge drawn one ray a pixel when the frame is edge-filtered (`edge_aa`).
    #[serde(default = "one")]
    pub edge_aa: f64,
    /// Factor on a mesh's edge drawn one ray a pixel when its silhouette is drawn by its
    /// coverage (`mesh_coverage`).
    #[serde(default = "one")]
    pub mesh_coverage: f64,
    /// The 90th percentile of measured / predicted over the fit points (≥ 1).
    pub safety: f64,
}

/// Frame milliseconds = fixed + Σ coefficient × feature (features in millions).
#[derive(Debug, Clone, Deserialize, Serialize)]
pub struct CostModel {
    /// Milliseconds every frame costs whatever the settings.
    pub fixed_ms: f64,
    /// Per million camera pixels (× supersample²), and extra with 4× MSAA.
    pub ms_per_mpx: f64,
    /// Extra per million camera pixels with 4× MSAA.
    pub ms_per_mpx_msaa4: f64,
    /// Per million mirror pixels (× supersample²) with four reflection taps, and with exact
    /// spheres (per million sphere pixels).
    pub ms_per_mirror_mpx_taps4: f64,
    /// Per million sphere pixels with exact spheres.
    pub ms_per_sphere_mpx_exact: f64,
    /// Per million live-capture texels rendered a frame (6 N² per capture, every frame when
    /// anything moves), and extra with 4× MSAA.
    pub ms_per_capture_mtexel: f64,
    /// Per million frame pixels, for the upsample pass of `resolution_scale` < 1.
    pub ms_per_mpx_upsample: f64,
    /// Per million `pbr` pixels (× supersample²): the microfacet shading and its texture
    /// reads.
    pub ms_per_pbr_mpx: f64,
    /// Per million pixels (× supersample², × log2(capture size / 16) / 2) of mirrors looked up
    /// through their live capture's distance correction (`parallax_steps` > 0: a search of
    /// several lookups a tap, docs/reflections.md), and extra with 4× MSAA.
    pub ms_per_parallax_mpx: f64,
    /// Extra per million distance-corrected mirror pixels with 4× MSAA.
    pub ms_per_parallax_mpx_msaa4: f64,
    /// Per million frame pixels, for the edge filter (`edge_aa`).
    #[serde(default)]
    pub ms_per_mpx_edge_aa: f64,
    /// Per million frame pixels, for the silhouette pass's copy of the frame
    /// (`mesh_coverage`).
    #[serde(default)]
    pub ms_per_mpx_mesh_coverage: f64,
    /// Per thousand triangles of the meshes whose silhouettes it draws (`mesh_coverage`): the
    /// edges found and drawn.
    #[serde(default)]
    pub ms_per_ktri_mesh_coverage: f64,
}

fn one() -> f64 {
    1.0
}

const MODEL_JSON: &str = include_str!("../assets/frontier/model.json");

/// The model embedded from `assets/frontier/model.json`.
pub fn model() -> Model {
    serde_json::from_str(MODEL_JSON).expect("assets/frontier/model.json is checked by a test")
}

/// What the scene is, as far as the models are concerned.
#[derive(Debug, Clone, Serialize)]
pub struct Features {
    /// Frame width in pixels (`camera.width`).
    pub width: u32,
    /// Frame height in pixels (`camera.height`).
    pub height: u32,
    /// Objects: class, estimated pixels on screen, radius on screen.
    pub objects: Vec<ObjectFeatures>,
    /// Fraction of the probe's power (solid-angle-weighted luminance) in texels at or above half
    /// the brightest: near 1 = a small bright sun dominates.
    pub sun_share: f64,
    /// Median over the probe's texels of |L − mean of its 4 neighbours| / L (see
    /// [`probe_detail`]).
    pub probe_detail: f64,
    /// Anything animated: live captures are re-rendered every frame (else once).
    pub moving: bool,
    /// The probe cube size the rule picks.
    pub cube_rule: u32,
    /// `[render] parallax_steps`: 0 looks captures up from their centre (no search).
    pub parallax_steps: u32,
    /// `[render] sphere_coverage`: at one sample a pixel an exact sphere's silhouette is its
    /// analytic coverage, so the `msaa1` terms do not apply to it (docs/antialiasing.md).
    pub sphere_coverage: bool,
    /// The occlusion and the light the objects send each other are baked (`occlusion` baked,
    /// or `auto` choosing it: predicted before the bake, which comes after this choice).
    pub baked: bool,
    /// `[render] local_light` will be on (set, or chosen with `occlusion = "auto"`) and taken
    /// from live captures (nothing baked, or something moves): a diffuse object's irradiance is
    /// then its capture's SH, with the neighbours' light (docs/occlusion.md).
    #[serde(default)]
    pub live_local_light: bool,
}

/// One object as the models see it.
#[derive(Debug, Clone, Serialize)]
pub struct ObjectFeatures {
    /// Triangles of its meshes (what the silhouette pass of `mesh_coverage` works through).
    #[serde(default)]
    pub triangles: f64,
    /// Reflectivity ≥ 0.5 and not `pbr` (the mirror model applies; else the diffuse one).
    pub mirror: bool,
    /// One of its materials is `lighting = "pbr"` (the pbr model applies).
    pub pbr: bool,
    /// Estimated from a 64-column grid of camera rays against the objects.
    pub pixels: f64,
    /// Bounding radius on screen in pixels (the frame height when the camera is inside it).
    pub radius_px: f64,
    /// A sphere shaded per pixel (`exact` applies).
    pub sphere: bool,
    /// A plane whose edges the analytic coverage draws at one sample a pixel
    /// ([`crate::scene::plane_edges_are_analytic`]).
    #[serde(default)]
    pub plane: bool,
    /// The capture size the rule picks (reflective objects with a live capture).
    pub capture_rule: Option<u32>,
}

/// The knobs `auto` chooses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Settings {
    /// Samples a pixel (`[render] msaa`).
    pub msaa: u32,
    /// `[render] supersample`: k × k camera pixels per output pixel.
    pub supersample: u32,
    /// `[render] reflection_taps`: 1 or 4.
    pub reflection_taps: u32,
    /// 1 or 0.5 (the camera's pixels per frame pixel along each axis).
    pub resolution_scale: f32,
    /// Spheres drawn exactly (their `exact` key).
    pub exact_spheres: bool,
    /// log2 of (cube size / the rule's): 0, -1, -2.
    pub cube_step: i32,
    /// log2 of (capture size / the rule's): -1, 0, 1.
    pub capture_step: i32,
    /// `[render] diffuse = "irradiance-map"` (else the file's: SH, or none).
    pub irradiance_map: bool,
    /// `[render] edge_aa`: the one-sample frame's edges filtered after the fact.
    #[serde(default)]
    pub edge_aa: bool,
    /// `[render] mesh_coverage`: at one sample a pixel, the meshes' silhouettes drawn by their
    /// coverage.
    #[serde(default)]
    pub mesh_coverage: bool,
}

impl Settings {
    /// `mesh_coverage` draws the silhouettes: only where the camera renders the frame itself,
    /// one sample a pixel (src/render/targets.rs `silhouettes_apply`).
    pub fn silhouettes_drawn(&self) -> bool {
        self.mesh_coverage && self.msaa == 1 && self.supersample == 1 && self.resolution_scale >= 1.0
    }
}

/// What frame.json records under `quality`.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// `"auto"` or `"manual"`.
    pub mode: &'static str,
    /// `[render] error_budget`: the error aimed for, in [`Model::error`]'s measure.
    pub error_budget: f64,
    /// The budget is predicted to be met.
    pub met: bool,
    /// Why these settings, in words.
    pub reason: String,
    /// Predicted error of `chosen` (a fraction, 0.01 = 1 %): the larger of
    /// `predicted_median` and `predicted_edges`.
    pub predicted_error: f64,
    /// Its predicted median over the objects' pixels ([`Model::scene_error`]).
    pub predicted_median: f64,
    /// Its predicted median over the silhouette pixels ([`Model::edge_error`]).
    pub predicted_edges: f64,
    /// Predicted frame time of `chosen`, milliseconds.
    pub predicted_frame_ms: f64,
    /// The settings used.
    pub chosen: Settings,
    /// Where the budget is unmet: the most accurate candidate's predicted error (`chosen` is
    /// the cheapest within [`KNEE_MARGIN`] of it).
    pub best_error: Option<f64>,
    /// Keys the scene set itself, which `auto` kept.
    pub explicit: Vec<&'static str>,
    /// Number of settings predicted (1 for manual).
    pub candidates: usize,
    /// The scene as the models saw it.
    pub features: Features,
    /// The model's `fitted_from`.
    pub model: String,
}

impl Model {
    /// Predicted median relative luminance error of object `o` under settings `s`.
    pub fn object_error(&self, f: &Features, o: &ObjectFeatures, s: &Settings) -> f64 {
        let local = f.objects.len() > 1;
        let ss = if s.supersample >= 2 { self.mirror.supersample2 } else { 1.0 };
        let silhouette = 100.0 / o.radius_px.max(1.0);
        // one sample a pixel aliases the silhouette, unless the sphere's coverage draws it
        let aliased = s.msaa < 4 && !(o.sphere && s.exact_spheres && f.sphere_coverage);
        if o.pbr {
            let p = &self.pbr;
            let floor = (p.floor + if local { p.floor_local } else { 0.0 })
                * if s.supersample >= 2 { p.supersample2 } else { 1.0 };
            let mut e2 = floor * floor;
            if aliased {
                e2 += (p.msaa1 * silhouette * ss).powi(2);
            }
            if o.sphere && !s.exact_spheres {
                e2 += (p.mesh * ss).powi(2);
            }
            if s.resolution_scale < 1.0 {
                e2 += p.half_resolution.powi(2);
            }
            e2 += match s.cube_step {
                0 => 0.0,
                -1 => p.cube_half,
                _ => p.cube_quarter,
            }
            .powi(2);
            return e2.sqrt();
        }
        if o.mirror {
            let m = &self.mirror;
            let mut terms = vec![m.floor];
            if s.reflection_taps == 1 {
                terms.push(m.taps1);
            }
            if o.sphere && !s.exact_spheres {
                terms.push(m.mesh);
            }
            if aliased {
                terms.push(m.msaa1 * silhouette);
            }
            if s.resolution_scale < 1.0 {
                terms.push(m.half_resolution);
            }
            terms.push(match s.cube_step {
                0 => 0.0,
                -1 => m.cube_half,
                _ => m.cube_quarter,
            });
            if o.capture_rule.is_some() {
                terms.push(match s.capture_step {
                    -1 => m.capture_half,
                    1 => m.capture_double,
                    _ => 0.0,
                });
            }
            let gain = if local { m.local_gain } else { 1.0 };
            let aliasing: f64 = terms.iter().map(|t| t * t).sum::<f64>() * (ss * gain * f.probe_detail).powi(2);
            let l = if local { m.floor_local } else { 0.0 };
            (aliasing + l * l).sqrt()
        } else {
            let d = &self.diffuse;
            let local_floor = match (local, f.baked) {
                (false, _) => 0.0,
                (true, false) => d.floor_local,
                (true, true) => d.floor_local_baked,
            };
            let map = if s.irradiance_map { d.irradiance_map } else { 1.0 };
            let floor = (d.floor + d.floor_per_sun_share * f.sun_share) * map + local_floor;
            let mut e2 = floor * floor;
            if aliased {
                e2 += (d.msaa1 * silhouette * ss).powi(2);
            }
            if o.sphere && !s.exact_spheres {
                e2 += (d.mesh * ss).powi(2);
            }
            if s.resolution_scale < 1.0 {
                e2 += d.half_resolution.powi(2);
            }
            e2.sqrt()
        }
    }

    /// The scene's predicted error (the median over the objects' pixels): the pixel-weighted
    /// mean of its objects' predicted medians — a weighted median would let the largest object
    /// hide a small mirror's error, which the measured median does see — times `safety`.
    pub fn scene_error(&self, f: &Features, s: &Settings) -> f64 {
        self.safety * pixel_weighted_mean(f, |o| self.object_error(f, o, s))
    }

    /// Predicted edge term of object `o` under settings `s`, without `safety`.
    pub fn object_edge_error(&self, f: &Features, o: &ObjectFeatures, s: &Settings) -> f64 {
        let e = &self.edges;
        // a mirror sphere's rim reflects what lies just behind it: its edge is as busy as the
        // probe; a mirror mesh's silhouette is a crease against the background, as a diffuse
        // object's is (measured: the held-out mirror box's 7.0 % against 2.5 % predicted as a
        // mirror)
        let rim = o.mirror && o.sphere;
        let class = if o.pbr {
            &e.pbr
        } else if rim {
            &e.mirror
        } else {
            &e.diffuse
        };
        let analytic = (o.sphere && s.exact_spheres) || o.plane;
        let drawn = if s.msaa >= 4 {
            class.msaa4
        } else if analytic && f.sphere_coverage {
            class.coverage
        } else if s.silhouettes_drawn() {
            class.one_ray * e.mesh_coverage
        } else if s.edge_aa {
            class.one_ray * e.edge_aa
        } else {
            class.one_ray
        };
        let mut x = drawn;
        if rim {
            x *= f.probe_detail;
            if s.reflection_taps == 1 {
                x *= e.taps1;
            }
        }
        if o.sphere && !s.exact_spheres {
            x *= e.mesh;
        }
        if s.supersample >= 2 {
            x *= e.supersample2;
        }
        if s.resolution_scale < 1.0 {
            x *= e.half_resolution;
        }
        x
    }

    /// The scene's predicted edge term: the pixel-weighted mean of its objects', times the edge
    /// model's `safety`.
    pub fn edge_error(&self, f: &Features, s: &Settings) -> f64 {
        self.edges.safety * pixel_weighted_mean(f, |o| self.object_edge_error(f, o, s))
    }

    /// The measure the budget is stated in: the larger of the objects' median
    /// ([`Model::scene_error`]) and the silhouettes' ([`Model::edge_error`]), so that neither a
    /// blurred interior nor jagged edges can buy time unseen.
    pub fn error(&self, f: &Features, s: &Settings) -> f64 {
        self.scene_error(f, s).max(self.edge_error(f, s))
    }

    /// Predicted frame milliseconds.
    pub fn frame_ms(&self, f: &Features, s: &Settings) -> f64 {
        let c = &self.cost;
        let scale = s.resolution_scale as f64;
        let ss2 = (s.supersample * s.supersample) as f64 * scale * scale;
        let msaa4 = if s.msaa >= 4 { 1.0 } else { 0.0 };
        let frame_mpx = (f.width * f.height) as f64 * 1e-6;
        let mpx = frame_mpx * ss2;
        let mirror_mpx: f64 = f.objects.iter().filter(|o| o.mirror).map(|o| o.pixels).sum::<f64>() * 1e-6 * ss2;
        let sphere_mpx: f64 = f.objects.iter().filter(|o| o.sphere).map(|o| o.pixels).sum::<f64>() * 1e-6 * ss2;
        let pbr_mpx: f64 = f.objects.iter().filter(|o| o.pbr).map(|o| o.pixels).sum::<f64>() * 1e-6 * ss2;
        // weighted by log2(N / 16) / 2 for a capture of N²: an assumption (a larger capture's
        // lookups miss the cache more) that this machine's timings neither confirm nor refute
        // (docs/reflections.md, "What it costs")
        let parallax_mpx: f64 = if f.parallax_steps > 0 {
            f.objects
                .iter()
                .filter(|o| o.mirror)
                .filter_map(|o| {
                    Some(o.pixels * (capture_size(o.capture_rule?, s.capture_step) as f64 / 16.0).log2() / 2.0)
                })
                .sum::<f64>()
                * 1e-6
                * ss2
        } else {
            0.0
        };
        let capture_mtexels: f64 = if f.moving {
            f.objects
                .iter()
                .filter_map(|o| Some((o.capture_rule?, if o.mirror { s.capture_step } else { 0 })))
                .map(|(n, step)| 6.0 * (capture_size(n, step) as f64).powi(2) * 1e-6)
                .sum()
        } else {
            0.0
        };
        c.fixed_ms
            + mpx * (c.ms_per_mpx + msaa4 * c.ms_per_mpx_msaa4)
            + if s.reflection_taps == 4 { mirror_mpx * c.ms_per_mirror_mpx_taps4 } else { 0.0 }
            + if s.exact_spheres { sphere_mpx * c.ms_per_sphere_mpx_exact } else { 0.0 }
            // (captures take one sample a texel whatever `msaa` says: render::capture::CAPTURE_SAMPLES)
            + capture_mtexels * c.ms_per_capture_mtexel
            + if scale < 1.0 { frame_mpx * c.ms_per_mpx_upsample } else { 0.0 }
            + pbr_mpx * c.ms_per_pbr_mpx
            + parallax_mpx * (c.ms_per_parallax_mpx + msaa4 * c.ms_per_parallax_mpx_msaa4)
            + if s.edge_aa { frame_mpx * c.ms_per_mpx_edge_aa } else { 0.0 }
            + if s.silhouettes_drawn() {
                frame_mpx * c.ms_per_mpx_mesh_coverage + mesh_ktris(f, s) * c.ms_per_ktri_mesh_coverage
            } else {
                0.0
            }
    }
}

/// Thousands of triangles of the meshes whose silhouettes `mesh_coverage` draws: not exact
/// spheres' nor planes' (src/render/silhouette.rs `mesh_edges`).
fn mesh_ktris(f: &Features, s: &Settings) -> f64 {
    f.objects.iter().filter(|o| !o.plane && !(o.sphere && s.exact_spheres)).map(|o| o.triangles * 1e-3).sum()
}

/// The mean of `per_object` over the scene's objects, each weighted by its pixels on screen
/// (0 for a scene without objects).
fn pixel_weighted_mean(f: &Features, per_object: impl Fn(&ObjectFeatures) -> f64) -> f64 {
    let (mut sum, mut weight) = (0.0, 0.0);
    for o in &f.objects {
        let w = o.pixels.max(1e-9);
        sum += w * per_object(o);
        weight += w;
    }
    if weight > 0.0 {
        sum / weight
    } else {
        0.0
    }
}

/// Capture face size `step` powers of two from the rule's `rule`, in 16..=1024.
pub fn capture_size(rule: u32, step: i32) -> u32 {
    shift(rule, step).clamp(16, 1024)
}

/// Probe cube size `step` powers of two from the rule's, in 16..=2048.
pub fn cube_size(rule: u32, step: i32) -> u32 {
    shift(rule, step).clamp(16, 2048)
}

fn shift(n: u32, step: i32) -> u32 {
    if step >= 0 {
        n << step
    } else {
        n >> (-step)
    }
}

/// The settings the scene file gives (without `auto`), with `cube_size` the probe cube's edge:
/// the steps are the powers of two from the rules' sizes (the first mirror capture's).
pub fn manual_settings(scene: &Scene, f: &Features, cube_size: u32) -> Settings {
    let r = &scene.render;
    let step = |n: u32, rule: u32| (n as f64 / rule as f64).log2().round() as i32;
    let capture_step = scene
        .objects
        .iter()
        .zip(&f.objects)
        .filter(|(_, of)| of.mirror)
        .find_map(|(o, of)| Some(step(o.capture.resolution?, of.capture_rule?)))
        .unwrap_or(0);
    Settings {
        msaa: r.msaa,
        supersample: r.supersample,
        reflection_taps: r.reflection_taps,
        resolution_scale: r.resolution_scale,
        exact_spheres: scene.objects.iter().all(|o| !matches!(o.shape, Shape::Sphere { exact: false, .. })),
        cube_step: step(cube_size, f.cube_rule),
        capture_step,
        irradiance_map: r.diffuse == DiffuseMethod::IrradianceMap,
        edge_aa: r.edge_aa,
        mesh_coverage: r.mesh_coverage,
    }
}

/// Every setting `auto` may choose for the scene: each knob's choices (its own value where the
/// file sets it, or where no object is affected), all combinations.
///
/// What people see at the silhouettes is not traded for time unseen (docs/frontier.md, "Edges"):
/// `auto` keeps full resolution, exact spheres where their analytic coverage draws the edges,
/// and the file's (or the msaa rule's) samples a pixel — except that 4× MSAA may become one
/// sample with the edge filter (`edge_aa`) or the meshes' silhouette coverage
/// (`mesh_coverage`), which the edge model weighs. Measured on the suite, the median
/// error over the silhouette pixels rose by 0.8–15.0 points with one ray a pixel instead of 4×
/// MSAA on the mesh scenes, 0.1–7.8 with 4× MSAA instead of the coverage, 0.9–10.8 with mesh
/// spheres instead of covered exact ones, 0.5–20.3 at half resolution; the objects' median,
/// which the model predicts, moved by 0.1 point or less with the first two.
pub fn candidates(f: &Features, fixed: &Settings, explicit: Explicit) -> Vec<Settings> {
    let pick = |set: bool, own: u32, all: &[u32]| if set { vec![own] } else { all.to_vec() };
    let msaa = fixed.msaa;
    let resolution_scale = fixed.resolution_scale;
    let ss = pick(explicit.supersample, fixed.supersample, &[1, 2]);
    let taps = pick(explicit.reflection_taps, fixed.reflection_taps, &[1, 4]);
    let any_sphere = f.objects.iter().any(|o| o.sphere);
    // at one sample a pixel an exact sphere's edge is its coverage, a mesh sphere's one ray
    let covered = msaa == 1 && fixed.exact_spheres;
    let exact: Vec<bool> =
        if explicit.exact || !any_sphere || covered { vec![fixed.exact_spheres] } else { vec![true, false] };
    // from the rule's size down: a tie in cost and error (a diffuse scene: no model term sees
    // the cube) keeps the larger cube, whose background the silhouettes blend in (the edge
    // model has no cube term; docs/frontier.md, "The budget in what people see")
    let cube: Vec<i32> = if explicit.cube_size { vec![fixed.cube_step] } else { vec![0, -1, -2] };
    // (the mirrors' captures: the error model has no term for the size of a diffuse object's
    // local-light capture, so that keeps the rule's)
    let any_capture = f.objects.iter().any(|o| o.mirror && o.capture_rule.is_some());
    let capture: Vec<i32> =
        if explicit.capture_resolution || !any_capture { vec![fixed.capture_step] } else { vec![-1, 0, 1] };
    // the irradiance map where a diffuse object reads it and the file did not choose; not where
    // local light comes from live captures, whose SH hold the neighbours' light (the map would
    // replace them; the bake corrects the map as it does SH)
    let any_diffuse = f.objects.iter().any(|o| !o.mirror && !o.pbr);
    let map: Vec<bool> = if explicit.diffuse || !any_diffuse || f.live_local_light {
        vec![fixed.irradiance_map]
    } else {
        vec![false, true]
    };
    // samples a pixel and how the one-sample frame's edges are drawn: where the file (or the
    // msaa rule) asks for 4× MSAA without setting it, one sample with the edge filter or with the
    // meshes' silhouette coverage is the alternative (never a bare ray a pixel) — the edge model
    // weighs them (docs/antialiasing.md, "Edge filtering after the fact", "Silhouettes of
    // meshes"); at one sample each is a choice of its own. A key the file sets stays.
    let mut aa: Vec<(u32, bool, bool)> = Vec::new();
    let by_rule = msaa >= 4 && !explicit.msaa;
    if msaa >= 4 {
        aa.push((msaa, fixed.edge_aa, fixed.mesh_coverage));
    }
    if msaa == 1 || by_rule {
        let edge = if explicit.edge_aa { vec![fixed.edge_aa] } else { vec![false, true] };
        let mesh = if explicit.mesh_coverage { vec![fixed.mesh_coverage] } else { vec![false, true] };
        for &e in &edge {
            for &m in &mesh {
                let both = e && m && !(explicit.edge_aa && explicit.mesh_coverage);
                let bare = !e && !m && by_rule;
                if !both && !bare {
                    aa.push((1, e, m));
                }
            }
        }
    }
    if aa.is_empty() {
        aa.push((msaa, fixed.edge_aa, fixed.mesh_coverage));
    }
    let mut all = Vec::new();
    // (supersampling with a reduced resolution: the parser refuses both)
    for &supersample in ss.iter().filter(|&&k| k == 1 || resolution_scale >= 1.0) {
        for &reflection_taps in &taps {
            for &exact_spheres in &exact {
                for &cube_step in &cube {
                    for &capture_step in &capture {
                        for (&irradiance_map, &(msaa, edge_aa, mesh_coverage)) in
                            map.iter().flat_map(|m| std::iter::repeat(m).zip(aa.iter()))
                        {
                            // the silhouettes are drawn on the camera's own pixels only: with
                            // supersampling the key would do nothing
                            if mesh_coverage && supersample > 1 && !explicit.mesh_coverage {
                                continue;
                            }
                            all.push(Settings {
                                msaa,
                                edge_aa,
                                mesh_coverage,
                                supersample,
                                reflection_taps,
                                resolution_scale,
                                exact_spheres,
                                cube_step,
                                capture_step,
                                irradiance_map,
                            });
                        }
                    }
                }
            }
        }
    }
    all
}

/// Every [`candidates`] setting, predicted; the cheapest within `budget`, else the most
/// accurate.
pub fn choose(model: &Model, f: &Features, fixed: &Settings, explicit: Explicit, budget: f64) -> (Settings, Report) {
    let all: Vec<(Settings, f64, f64)> =
        candidates(f, fixed, explicit).into_iter().map(|s| (s, model.error(f, &s), model.frame_ms(f, &s))).collect();
    // cheapest within the budget; ties (to a microsecond) go to the one with less work at load
    // (the irradiance map is a convolution when the probe loads, the SH are made anyway), then
    // to the more accurate
    let key = |a: &(Settings, f64, f64)| ((a.2 * 1e3).round() as i64, a.0.irradiance_map, a.1);
    let within = all.iter().filter(|c| c.1 <= budget).min_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
    let (best, met, reason, best_error) = match within {
        Some(c) => {
            (c, true, format!("the cheapest of {} candidate settings predicted within the budget", all.len()), None)
        }
        None => {
            // an unreachable budget is not paid for in full: the knee, the cheapest setting
            // within KNEE_MARGIN of the most accurate one's error
            let most =
                all.iter().min_by(|a, b| (a.1, a.2).partial_cmp(&(b.1, b.2)).unwrap()).expect("at least one candidate");
            let knee = all
                .iter()
                .filter(|c| c.1 <= most.1 * (1.0 + KNEE_MARGIN))
                .min_by(|a, b| key(a).partial_cmp(&key(b)).unwrap())
                .unwrap_or(most);
            (
                knee,
                false,
                format!(
                    "no candidate of {} is predicted within the budget (the best is {:.2} %): the cheapest within {:.0} % of it is used ({:.2} %, {:.1} ms against {:.1} ms)",
                    all.len(),
                    100.0 * most.1,
                    100.0 * KNEE_MARGIN,
                    100.0 * knee.1,
                    knee.2,
                    most.2
                ),
                Some(most.1),
            )
        }
    };
    let mut keys = Vec::new();
    for (set, name) in [
        (explicit.msaa, "render.msaa"),
        (explicit.supersample, "render.supersample"),
        (explicit.reflection_taps, "render.reflection_taps"),
        (explicit.resolution_scale, "render.resolution_scale"),
        (explicit.exact, "objects.exact"),
        (explicit.cube_size, "probe.cube_size"),
        (explicit.capture_resolution, "objects.capture_resolution"),
        (explicit.diffuse, "render.diffuse"),
        (explicit.edge_aa, "render.edge_aa"),
        (explicit.mesh_coverage, "render.mesh_coverage"),
    ] {
        if set {
            keys.push(name);
        }
    }
    let report = Report {
        mode: "auto",
        error_budget: budget,
        met,
        reason,
        predicted_error: best.1,
        predicted_median: model.scene_error(f, &best.0),
        predicted_edges: model.edge_error(f, &best.0),
        predicted_frame_ms: best.2,
        chosen: best.0,
        best_error,
        explicit: keys,
        candidates: all.len(),
        features: f.clone(),
        model: model.fitted_from.clone(),
    };
    (best.0, report)
}

/// How far above the most accurate candidate's predicted error an unmet budget's choice may
/// be (relative): the knee of the front, where the last tenths of a point cost the most.
pub const KNEE_MARGIN: f64 = 0.10;

/// The prediction for settings fixed by hand (`quality = "manual"`).
pub fn manual_report(model: &Model, f: &Features, s: &Settings, budget: f64) -> Report {
    let e = model.error(f, s);
    Report {
        mode: "manual",
        error_budget: budget,
        met: e <= budget,
        reason: "the scene file's settings (quality = \"manual\"); the prediction is for them".into(),
        predicted_error: e,
        predicted_median: model.scene_error(f, s),
        predicted_edges: model.edge_error(f, s),
        predicted_frame_ms: model.frame_ms(f, s),
        chosen: *s,
        best_error: None,
        explicit: Vec::new(),
        candidates: 1,
        features: f.clone(),
        model: model.fitted_from.clone(),
    }
}

/// Fraction of the probe's power in texels at or above half the brightest texel's luminance.
/// Texels are weighted by their solid angle for lat-long probes (cos latitude) and equally for
/// the other layouts (an approximation: their texels cover nearly equal solid angles).
pub fn sun_share(probe: &LoadedProbe) -> f64 {
    let img = &probe.image;
    let lum = |c: [f32; 3]| (0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]).max(0.0) as f64;
    let weight = |j: u32| match probe.layout {
        Layout::LatLong => (((j as f64 + 0.5) / img.height as f64 - 0.5) * std::f64::consts::PI).cos(),
        _ => 1.0,
    };
    let max = img.data.iter().map(|&c| lum(c)).fold(0.0, f64::max);
    if max <= 0.0 {
        return 0.0;
    }
    let (mut total, mut sun) = (0.0, 0.0);
    for (k, &c) in img.data.iter().enumerate() {
        let l = lum(c);
        let p = l * weight(k as u32 / img.width);
        total += p;
        if l >= 0.5 * max {
            sun += p;
        }
    }
    if total > 0.0 {
        sun / total
    } else {
        0.0
    }
}

/// How much the probe's texels differ from their neighbours, relative to themselves: the median
/// over texels of |L − mean of the 4 neighbours| / L, on a lat-long probe box-filtered to at most
/// 256 texels wide (a fixed analysis scale; other layouts as stored, texels outside the image's
/// used area — L = 0 — left out). A relative error metric sees a bright texel blurred into a
/// dark neighbour: high-dynamic-range probes with small bright features score high.
pub fn probe_detail(probe: &LoadedProbe) -> f64 {
    let img = &probe.image;
    let lum = |c: [f32; 3]| (0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]).max(0.0) as f64;
    let f = if probe.layout == Layout::LatLong { (img.width / 256).max(1) } else { 1 };
    let (w, h) = (img.width / f, img.height / f);
    if w < 3 || h < 3 {
        return 0.0;
    }
    let mut l = vec![0.0f64; (w * h) as usize];
    for j in 0..h * f {
        for i in 0..w * f {
            l[((j / f) * w + i / f) as usize] += lum(img.data[(j * img.width + i) as usize]);
        }
    }
    let at = |i: u32, j: u32| l[(j * w + i) as usize];
    let mut rel = Vec::with_capacity(l.len());
    for j in 1..h - 1 {
        for i in 0..w {
            let c = at(i, j);
            if c <= 0.0 {
                continue;
            }
            let (il, ir) = ((i + w - 1) % w, (i + 1) % w); // lat-long wraps; others: edge texels wrap too (few)
            let nb = (at(il, j) + at(ir, j) + at(i, j - 1) + at(i, j + 1)) / 4.0;
            rel.push((c - nb).abs() / c);
        }
    }
    if rel.is_empty() {
        return 0.0;
    }
    rel.sort_by(|a, b| a.total_cmp(b));
    rel[rel.len() / 2]
}

/// Pixels each object covers, estimated with a grid of camera rays (64 columns) against the
/// objects' triangles, nearest hit wins. The triangles go into one BVH: a brute-force loop took
/// hours for a scene at the triangle limit (8 M triangles × 4096 rays).
fn object_pixels(scene: &Scene, meshes: &[Mesh]) -> Vec<f64> {
    let cam = &scene.camera;
    let cols = 64u32.min(cam.width);
    let rows = ((cols as f32 / cam.aspect()).round() as u32).clamp(1, cam.height);
    let mut triangles = Vec::new();
    let mut owner = Vec::new();
    for m in meshes {
        for t in m.indices.chunks_exact(3) {
            triangles.push([t[0], t[1], t[2]].map(|i| m.positions[i as usize]));
            owner.push(m.object);
        }
    }
    let bvh = crate::bake::occlusion::Bvh::new(&triangles, &[]);
    let mut hits = vec![0.0f64; scene.objects.len()];
    for y in 0..rows {
        for x in 0..cols {
            let ndc =
                glam::Vec2::new((x as f32 + 0.5) / cols as f32 * 2.0 - 1.0, 1.0 - (y as f32 + 0.5) / rows as f32 * 2.0);
            let (origin, d) = cam.ray(ndc);
            if let Some(hit) = bvh.closest(origin, d, 1e-4, f32::INFINITY) {
                if let crate::bake::occlusion::Prim::Triangle(i) = hit.prim {
                    hits[owner[i as usize]] += 1.0;
                }
            }
        }
    }
    let per_ray = (cam.width * cam.height) as f64 / (cols * rows) as f64;
    hits.iter().map(|h| h * per_ray).collect()
}

/// The scene's features for the models. `cube_rule` is the probe rule's cube size.
pub fn features(scene: &Scene, meshes: &[Mesh], probe: &LoadedProbe, cube_rule: u32) -> Features {
    let pixels = object_pixels(scene, meshes);
    let rules = crate::render::rule_sizes(scene, meshes);
    let cam = &scene.camera;
    let objects = scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let mine: Vec<&Mesh> = meshes.iter().filter(|m| m.object == i).collect();
            let pivot = o.pivot();
            let radius = mine.iter().flat_map(|m| m.positions.iter()).map(|p| p.distance(pivot)).fold(0.0f32, f32::max);
            let distance = pivot.distance(cam.position);
            let r_px = cam.radius_on_screen_px(radius, distance);
            let radius_px = if r_px.is_finite() { r_px as f64 } else { cam.height as f64 };
            let reflectivity = mine.iter().map(|m| scene.materials[m.material].reflectivity).fold(0.0f32, f32::max);
            let pbr = mine.iter().any(|m| scene.materials[m.material].lighting == crate::scene::LightingModel::Pbr);
            let sphere = matches!(o.shape, Shape::Sphere { .. })
                && o.material.is_some_and(|m| scene.materials[m].shading == ShadingMode::Phong);
            // the face the renderer's rules give its capture (none where it gets none: alone in
            // the scene, say), glossy lobes' sizing included (src/render/capture.rs `plan`)
            let capture_rule = rules[i];
            ObjectFeatures {
                triangles: mine.iter().map(|m| m.indices.len() as f64 / 3.0).sum(),
                mirror: reflectivity >= 0.5 && !pbr,
                pbr,
                pixels: pixels[i],
                radius_px,
                sphere,
                plane: crate::scene::plane_edges_are_analytic(scene, i),
                capture_rule,
            }
        })
        .collect();
    let (occlusion, local_light) = match scene.render.occlusion {
        crate::scene::OcclusionMode::Auto => {
            let (mode, light, _) = crate::bake::choose_occlusion(scene, meshes);
            (mode, if scene.render.explicit.local_light { scene.render.local_light } else { light })
        }
        mode => (mode, scene.render.local_light),
    };
    Features {
        width: cam.width,
        height: cam.height,
        objects,
        sun_share: sun_share(probe),
        probe_detail: probe_detail(probe),
        moving: !scene.is_static(),
        cube_rule,
        parallax_steps: scene.render.parallax_steps,
        sphere_coverage: scene.render.sphere_coverage,
        baked: occlusion == crate::scene::OcclusionMode::Baked,
        live_local_light: local_light && (occlusion != crate::scene::OcclusionMode::Baked || !scene.is_static()),
    }
}
