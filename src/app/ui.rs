//! The egui panel: every scene parameter, the frame-time graph, save buttons. Widgets clamp to
//! the ranges the scene format allows (docs/scene-format.md), so no edit can make an invalid
//! scene; what still fails (a probe file) is reported by `SceneView::sync`.

use std::collections::VecDeque;
use std::path::PathBuf;

use egui::{Color32, ComboBox, DragValue, Ui};
use glam::Vec3;

use super::view::SceneView;
use crate::render::MAX_LIGHTS;
use crate::scene::{
    BloomMode, CaptureUpdate, DiffuseMethod, ExposureMode, Light, LightKind, LightingModel, OcclusionMode, ProbeSource,
    Quality, ShadingMode, Shape, ToneMapper,
};

/// What the panel asks the app to do after this frame.
#[derive(Default)]
pub struct Requests {
    pub save_dump: Option<PathBuf>,
    pub save_scene: Option<PathBuf>,
    pub screenshot: Option<PathBuf>,
    /// A script asked: a failed save ends the app instead of showing in the panel.
    pub fatal: bool,
}

pub struct UiState {
    pub object: usize,
    pub light: usize,
    pub probe_path: String,
    pub dump_dir: String,
    pub scene_file: String,
    pub status: String,
    /// The last frames' per-pass GPU times (ms) and wall-clock frame times.
    pub history: VecDeque<(Vec<(String, f64)>, f64)>,
    pub adapter: String,
    /// Probe files offered by the picker.
    pub probes: Vec<PathBuf>,
}

impl UiState {
    pub fn new(adapter: String, scene_dir: &std::path::Path) -> UiState {
        let mut probes = Vec::new();
        for dir in [scene_dir.join("probes"), PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/probes"))] {
            if let Ok(entries) = std::fs::read_dir(&dir) {
                let mut found: Vec<PathBuf> = entries
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "hdr" || x == "exr"))
                    .collect();
                found.sort();
                for p in found {
                    let canonical = p.canonicalize().unwrap_or(p);
                    if !probes.contains(&canonical) {
                        probes.push(canonical);
                    }
                }
            }
        }
        UiState {
            object: 0,
            light: 0,
            probe_path: String::new(),
            dump_dir: "out/app".into(),
            scene_file: "out/app/scene.toml".into(),
            status: String::new(),
            history: VecDeque::new(),
            adapter,
            probes,
        }
    }

    pub fn push_times(&mut self, passes: Vec<(String, f64)>, wall_ms: f64) {
        self.history.push_back((passes, wall_ms));
        while self.history.len() > 120 {
            self.history.pop_front();
        }
    }
}

fn vec3_edit(ui: &mut Ui, label: &str, v: &mut Vec3, speed: f64, range: std::ops::RangeInclusive<f32>) {
    ui.horizontal(|ui| {
        ui.label(label);
        for c in [&mut v.x, &mut v.y, &mut v.z] {
            ui.add(DragValue::new(c).speed(speed).range(range.clone()).max_decimals(3));
        }
    });
}

fn slider(ui: &mut Ui, label: &str, v: &mut f32, range: std::ops::RangeInclusive<f32>) {
    ui.add(egui::Slider::new(v, range).text(label));
}

fn combo<T: PartialEq + Copy>(ui: &mut Ui, label: &str, value: &mut T, options: &[(T, &str)]) {
    let current = options.iter().find(|(v, _)| v == value).map_or("?", |(_, n)| *n);
    ComboBox::from_label(label).selected_text(current).show_ui(ui, |ui| {
        for (v, name) in options {
            ui.selectable_value(value, *v, *name);
        }
    });
}

/// The side panel. `view` is edited in place; `SceneView::sync` applies it after the frame.
pub fn panel(ui: &mut Ui, view: &mut SceneView, state: &mut UiState, requests: &mut Requests) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading("ibl");
        if let Some(e) = &view.error {
            ui.colored_label(Color32::from_rgb(255, 110, 90), format!("error: {e}"));
        }
        for w in &view.warnings {
            ui.colored_label(Color32::from_rgb(240, 190, 80), format!("warning: {w}"));
        }
        if !state.status.is_empty() {
            ui.label(&state.status);
        }
        egui::CollapsingHeader::new("Frame time").default_open(true).show(ui, |ui| frame_times(ui, state));
        egui::CollapsingHeader::new("Probe").default_open(true).show(ui, |ui| probe(ui, view, state));
        egui::CollapsingHeader::new("Objects and materials").default_open(true).show(ui, |ui| objects(ui, view, state));
        egui::CollapsingHeader::new("Lights").show(ui, |ui| lights(ui, view, state));
        egui::CollapsingHeader::new("Quality").default_open(true).show(ui, |ui| quality(ui, view));
        egui::CollapsingHeader::new("Diffuse and captures").show(ui, |ui| diffuse(ui, view, state));
        egui::CollapsingHeader::new("Post").default_open(true).show(ui, |ui| post(ui, view));
        egui::CollapsingHeader::new("Camera and animation").show(ui, |ui| camera(ui, view));
        ui.separator();
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut state.dump_dir).desired_width(200.0));
            if ui.button("Save dump").clicked() {
                requests.save_dump = Some(PathBuf::from(&state.dump_dir));
            }
        });
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut state.scene_file).desired_width(200.0));
            if ui.button("Save scene").clicked() {
                requests.save_scene = Some(PathBuf::from(&state.scene_file));
            }
        });
        if ui.button("Save window screenshot").clicked() {
            requests.screenshot = Some(PathBuf::from(&state.dump_dir).join("window.png"));
        }
    });
}

fn frame_times(ui: &mut Ui, state: &UiState) {
    ui.label(format!("adapter: {}", state.adapter));
    let Some((last, _)) = state.history.back() else {
        ui.label("no frame yet");
        return;
    };
    let mut walls: Vec<f64> = state.history.iter().map(|h| h.1).collect();
    walls.sort_by(f64::total_cmp);
    let median = walls[walls.len() / 2];
    ui.label(format!(
        "{:.1} fps (median frame {:.1} ms over {} frames)",
        1000.0 / median.max(1e-3),
        median,
        walls.len()
    ));
    // one line per pass: the live graph of its GPU time
    let colours = [
        Color32::from_rgb(230, 120, 70),
        Color32::from_rgb(90, 170, 230),
        Color32::from_rgb(120, 210, 120),
        Color32::from_rgb(220, 200, 80),
        Color32::from_rgb(200, 120, 220),
        Color32::from_rgb(240, 240, 240),
        Color32::from_rgb(120, 220, 210),
        Color32::from_rgb(250, 150, 180),
    ];
    let names: Vec<&String> = last.iter().map(|(n, _)| n).collect();
    let max = state.history.iter().flat_map(|(p, _)| p.iter().map(|x| x.1)).fold(1.0f64, f64::max);
    let (rect, _) = ui.allocate_exact_size(egui::vec2(ui.available_width(), 90.0), egui::Sense::hover());
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 2.0, Color32::from_gray(20));
    let n = state.history.len().max(2);
    for (k, name) in names.iter().enumerate() {
        let points: Vec<egui::Pos2> = state
            .history
            .iter()
            .enumerate()
            .map(|(i, (p, _))| {
                let ms = p.iter().find(|x| &&x.0 == name).map_or(0.0, |x| x.1);
                egui::pos2(
                    rect.left() + rect.width() * i as f32 / (n - 1) as f32,
                    rect.bottom() - rect.height() * (ms / max) as f32,
                )
            })
            .collect();
        painter.add(egui::Shape::line(points, egui::Stroke::new(1.5, colours[k % colours.len()])));
    }
    ui.label(format!("scale: 0 .. {max:.1} ms"));
    for (k, (name, ms)) in last.iter().enumerate() {
        ui.colored_label(colours[k % colours.len()], format!("{name}: {ms:.2} ms"));
    }
}

fn probe(ui: &mut Ui, view: &mut SceneView, state: &mut UiState) {
    let current = match view.scene.probe.as_ref().map(|p| &p.source) {
        Some(ProbeSource::File(p)) => p.file_name().map_or("?".into(), |n| n.to_string_lossy().into_owned()),
        Some(ProbeSource::Faces(_)) => "six faces".into(),
        Some(ProbeSource::Uniform(_)) => "uniform colour".into(),
        None => "none".into(),
    };
    let mut pick = None;
    ComboBox::from_label("probe").selected_text(current).show_ui(ui, |ui| {
        for p in &state.probes {
            let name = p.file_name().map_or("?".into(), |n| n.to_string_lossy().into_owned());
            if ui.selectable_label(false, name).clicked() {
                pick = Some(p.clone());
            }
        }
    });
    ui.horizontal(|ui| {
        ui.add(egui::TextEdit::singleline(&mut state.probe_path).desired_width(200.0).hint_text("path to .hdr / .exr"));
        if ui.button("Open file…").clicked() && !state.probe_path.trim().is_empty() {
            pick = Some(PathBuf::from(state.probe_path.trim()));
        }
    });
    if let Some(p) = pick {
        view.set_probe(p);
    }
    if let Some(p) = view.scene.probe.as_mut() {
        ui.add(egui::Slider::new(&mut p.rotation_y_deg, -180.0..=180.0).text("rotation (deg)"));
        ui.add(egui::Slider::new(&mut p.intensity, 0.0..=8.0).logarithmic(true).text("intensity"));
    }
    ui.checkbox(&mut view.scene.render.background, "background");
}

fn object_name(view: &SceneView, i: usize) -> String {
    let o = &view.scene.objects[i];
    let shape = match o.shape {
        Shape::Sphere { .. } => "sphere",
        Shape::Plane { .. } => "plane",
        Shape::Gltf { .. } => "glTF",
    };
    match &o.name {
        Some(n) => format!("{i}: {n} ({shape})"),
        None => format!("{i}: {shape}"),
    }
}

fn objects(ui: &mut Ui, view: &mut SceneView, state: &mut UiState) {
    if view.scene.objects.is_empty() {
        ui.label("no objects");
        return;
    }
    state.object = state.object.min(view.scene.objects.len() - 1);
    ComboBox::from_label("object").selected_text(object_name(view, state.object)).show_ui(ui, |ui| {
        for i in 0..view.scene.objects.len() {
            let name = object_name(view, i);
            ui.selectable_value(&mut state.object, i, name);
        }
    });
    let Some(m) = view.scene.objects[state.object].material else {
        ui.label("(its materials come from the glTF file: pick one below)");
        material_picker(ui, view);
        return;
    };
    let shared = view.scene.objects.iter().filter(|o| o.material == Some(m)).count();
    let mat = &mut view.scene.materials[m];
    ui.label(format!(
        "material '{}'{}",
        mat.name,
        if shared > 1 { format!(" (shared by {shared} objects)") } else { String::new() }
    ));
    material_fields(ui, mat);
}

fn material_picker(ui: &mut Ui, view: &mut SceneView) {
    let id = ui.make_persistent_id("material picker");
    let mut k: usize = ui.data_mut(|d| *d.get_temp_mut_or(id, 0usize));
    k = k.min(view.scene.materials.len().saturating_sub(1));
    if view.scene.materials.is_empty() {
        return;
    }
    ComboBox::from_label("material").selected_text(view.scene.materials[k].name.clone()).show_ui(ui, |ui| {
        for (i, m) in view.scene.materials.iter().enumerate() {
            ui.selectable_value(&mut k, i, m.name.clone());
        }
    });
    ui.data_mut(|d| d.insert_temp(id, k));
    material_fields(ui, &mut view.scene.materials[k]);
}

fn material_fields(ui: &mut Ui, mat: &mut crate::scene::Material) {
    if mat.pbr() {
        // glTF's metallic-roughness factors (docs/pbr.md); a glTF model's textures stay
        vec3_edit(ui, "base colour", &mut mat.base_color, 0.01, 0.0..=1.0);
        slider(ui, "metallic", &mut mat.metallic, 0.0..=1.0);
        slider(ui, "roughness", &mut mat.roughness, 0.0..=1.0);
        slider(ui, "ior", &mut mat.ior, 1.0..=5.0);
        vec3_edit(ui, "emissive", &mut mat.emissive, 0.01, 0.0..=1000.0);
        vec3_edit(ui, "ambient", &mut mat.ambient, 0.01, 0.0..=100.0);
        lighting_and_shading(ui, mat);
        return;
    }
    vec3_edit(ui, "ambient", &mut mat.ambient, 0.01, 0.0..=100.0);
    vec3_edit(ui, "diffuse", &mut mat.diffuse, 0.01, 0.0..=100.0);
    vec3_edit(ui, "specular", &mut mat.specular, 0.01, 0.0..=100.0);
    ui.add(egui::Slider::new(&mut mat.shininess, 1.0..=10000.0).logarithmic(true).text("shininess"));
    slider(ui, "reflectivity", &mut mat.reflectivity, 0.0..=1.0);
    // glossy reflection (docs/glossy.md): off is a perfect mirror
    let mut glossy = mat.reflection_shininess.is_some();
    ui.horizontal(|ui| {
        ui.checkbox(&mut glossy, "glossy");
        let mut n = mat.reflection_shininess.unwrap_or(64.0);
        ui.add_enabled(
            glossy,
            egui::Slider::new(&mut n, 0.0..=100000.0).logarithmic(true).text("reflection shininess"),
        );
        mat.reflection_shininess = glossy.then_some(n);
    });
    vec3_edit(ui, "reflection tint", &mut mat.reflection_tint, 0.01, 0.0..=1.0);
    lighting_and_shading(ui, mat);
}

fn lighting_and_shading(ui: &mut Ui, mat: &mut crate::scene::Material) {
    combo(
        ui,
        "lighting",
        &mut mat.lighting,
        &[
            (LightingModel::Lambert, "Lambert"),
            (LightingModel::Phong, "Phong"),
            (LightingModel::BlinnPhong, "Blinn-Phong"),
            (LightingModel::Pbr, "PBR (glTF)"),
        ],
    );
    combo(
        ui,
        "shading",
        &mut mat.shading,
        &[(ShadingMode::Flat, "flat"), (ShadingMode::Gouraud, "Gouraud"), (ShadingMode::Phong, "Phong")],
    );
}

fn lights(ui: &mut Ui, view: &mut SceneView, state: &mut UiState) {
    ui.label(format!("{} of at most {MAX_LIGHTS}", view.scene.lights.len()));
    ui.horizontal(|ui| {
        if view.scene.lights.len() < MAX_LIGHTS && ui.button("Add point").clicked() {
            view.scene.lights.push(Light {
                kind: LightKind::Point { position: Vec3::new(2.0, 3.0, 2.0) },
                color: Vec3::splat(5.0),
                attenuation: Vec3::new(1.0, 0.0, 0.0),
            });
            state.light = view.scene.lights.len() - 1;
        }
        if view.scene.lights.len() < MAX_LIGHTS && ui.button("Add directional").clicked() {
            view.scene.lights.push(Light {
                kind: LightKind::Directional { direction: Vec3::new(-0.4, -1.0, -0.3).normalize() },
                color: Vec3::splat(1.0),
                attenuation: Vec3::new(1.0, 0.0, 0.0),
            });
            state.light = view.scene.lights.len() - 1;
        }
        if !view.scene.lights.is_empty() && ui.button("Remove").clicked() {
            let k = state.light.min(view.scene.lights.len() - 1);
            view.scene.lights.remove(k);
        }
    });
    if view.scene.lights.is_empty() {
        return;
    }
    state.light = state.light.min(view.scene.lights.len() - 1);
    ComboBox::from_label("light").selected_text(format!("{}", state.light)).show_ui(ui, |ui| {
        for i in 0..view.scene.lights.len() {
            ui.selectable_value(&mut state.light, i, format!("{i}"));
        }
    });
    let l = &mut view.scene.lights[state.light];
    match &mut l.kind {
        LightKind::Point { position } => {
            vec3_edit(ui, "position", position, 0.05, -1e4..=1e4);
            vec3_edit(ui, "attenuation", &mut l.attenuation, 0.01, 0.0..=100.0);
            if l.attenuation == Vec3::ZERO {
                l.attenuation.x = 1.0;
            }
        }
        LightKind::Directional { direction } => {
            let mut d = *direction;
            vec3_edit(ui, "direction", &mut d, 0.02, -1.0..=1.0);
            if let Some(n) = d.try_normalize() {
                *direction = n;
            }
        }
    }
    vec3_edit(ui, "colour", &mut l.color, 0.05, 0.0..=1e4);
}

fn diffuse(ui: &mut Ui, view: &mut SceneView, state: &mut UiState) {
    let prefiltered = view.scene.probe.as_ref().is_some_and(|p| p.prefiltered.is_some());
    let map = if prefiltered { "irradiance map (prefiltered)" } else { "irradiance map (made at load)" };
    let options = vec![
        (DiffuseMethod::Sh, "spherical harmonics"),
        (DiffuseMethod::IrradianceMap, map),
        (DiffuseMethod::None, "none"),
    ];
    combo(ui, "diffuse", &mut view.scene.render.diffuse, &options);
    // a change rebuilds the session, which bakes (or finds the bake in .ibl-cache)
    let r = &mut view.scene.render;
    combo(
        ui,
        "occlusion",
        &mut r.occlusion,
        &[
            (OcclusionMode::Auto, "auto (by what the scene needs)"),
            (OcclusionMode::None, "none"),
            (OcclusionMode::Baked, "baked (static objects)"),
            (OcclusionMode::Live, "live (analytic, no bake)"),
        ],
    );
    ui.checkbox(&mut r.local_light, "local light (the neighbours' light: baked, or a capture per diffuse object)");
    if r.occlusion == OcclusionMode::Baked {
        combo(
            ui,
            "rays a vertex",
            &mut r.occlusion_samples,
            &[(64, "64"), (256, "256"), (1024, "1024"), (4096, "4096")],
        );
        if let Some(b) = &view.session.occlusion {
            ui.label(format!(
                "{} vertices, mean visibility {:.2} ({})",
                b.vertices,
                b.mean_visibility,
                if b.source == "cache" { "cached".to_string() } else { format!("baked in {:.1} s", b.seconds) }
            ));
        }
    }
    if view.scene.objects.is_empty() {
        return;
    }
    let i = state.object.min(view.scene.objects.len() - 1);
    ui.label(format!("capture of object {}", object_name(view, i)));
    let o = &mut view.scene.objects[i];
    ui.checkbox(&mut o.capture.enabled, "live cube capture (when reflective)");
    combo(
        ui,
        "face size",
        &mut o.capture.resolution,
        &[
            (None, "auto (size on screen)"),
            (Some(16), "16²"),
            (Some(32), "32²"),
            (Some(64), "64²"),
            (Some(128), "128²"),
            (Some(256), "256²"),
            (Some(512), "512²"),
            (Some(1024), "1024²"),
        ],
    );
    combo(
        ui,
        "update",
        &mut o.capture.update,
        &[
            (CaptureUpdate::EveryFrame, "every frame"),
            (CaptureUpdate::FacesPerFrame(1), "1 face / frame"),
            (CaptureUpdate::FacesPerFrame(2), "2 faces / frame"),
            (CaptureUpdate::FacesPerFrame(3), "3 faces / frame"),
        ],
    );
}

/// `[render] quality` and `error_budget` (a change rebuilds the session, which chooses again),
/// and what the renderer chose and predicts (docs/frontier.md).
fn quality(ui: &mut Ui, view: &mut SceneView) {
    let r = &mut view.scene.render;
    combo(
        ui,
        "quality",
        &mut r.quality,
        &[(Quality::Auto, "auto (meet a budget)"), (Quality::Manual, "manual (the keys as set)")],
    );
    let mut percent = r.error_budget * 100.0;
    let changed = ui
        .add(egui::Slider::new(&mut percent, 0.1..=50.0).logarithmic(true).suffix(" %").text("error budget"))
        .changed();
    if changed {
        r.error_budget = (percent / 100.0).clamp(1e-4, 1.0);
    }
    let q = &view.session.quality;
    let c = &q.chosen;
    let meets = if q.met { "within" } else { "over" };
    ui.label(format!(
        "predicted error {:.2} % ({meets} the {:.2} % budget; objects {:.2} %, silhouettes {:.2} %), {:.1} ms",
        100.0 * q.predicted_error,
        100.0 * q.error_budget,
        100.0 * q.predicted_median,
        100.0 * q.predicted_edges,
        q.predicted_frame_ms
    ));
    ui.label(format!(
        "{}: msaa {}{}{}, supersample {}, {} reflection tap{}, {} spheres, cube {}², captures {}, diffuse {}",
        q.mode,
        c.msaa,
        if c.edge_aa { " + edge filter" } else { "" },
        if c.mesh_coverage { " + silhouette coverage" } else { "" },
        c.supersample,
        c.reflection_taps,
        if c.reflection_taps == 1 { "" } else { "s" },
        if c.exact_spheres { "exact" } else { "mesh" },
        view.session.probe.cube_size,
        match c.capture_step {
            -1 => "rule / 2",
            1 => "rule × 2",
            _ => "by the rule",
        },
        if c.irradiance_map { "irradiance map" } else { "as set" }
    ));
    ui.label(egui::RichText::new(&q.reason).small());
    if !q.explicit.is_empty() {
        ui.label(egui::RichText::new(format!("kept as set: {}", q.explicit.join(", "))).small());
    }
}

fn post(ui: &mut Ui, view: &mut SceneView) {
    let p = &mut view.scene.post;
    combo(ui, "exposure", &mut p.exposure, &[(ExposureMode::Manual, "manual"), (ExposureMode::Auto, "auto")]);
    slider(ui, "EV", &mut p.ev, -10.0..=10.0);
    if p.exposure == ExposureMode::Auto {
        ui.add(egui::Slider::new(&mut p.key, 0.01..=1.0).text("key"));
        slider(ui, "adapt speed (1/s)", &mut p.adapt_speed, 0.0..=20.0);
    }
    combo(
        ui,
        "tone map",
        &mut p.tonemap,
        &[
            (ToneMapper::Linear, "linear"),
            (ToneMapper::Reinhard, "Reinhard"),
            (ToneMapper::ReinhardExtended, "Reinhard extended"),
            (ToneMapper::Hable, "Hable filmic"),
            (ToneMapper::Aces, "ACES fitted"),
            (ToneMapper::PbrNeutral, "Khronos PBR Neutral"),
            (ToneMapper::Agx, "AgX"),
        ],
    );
    if p.tonemap == ToneMapper::ReinhardExtended {
        ui.add(egui::Slider::new(&mut p.white_point, 0.1..=64.0).logarithmic(true).text("white point"));
    }
    ui.checkbox(&mut p.bloom, "bloom");
    if p.bloom {
        ui.add(egui::Slider::new(&mut p.bloom_threshold, 0.0..=16.0).text("threshold"));
        slider(ui, "knee", &mut p.bloom_knee, 0.0..=1.0);
        slider(ui, "strength", &mut p.bloom_strength, 0.0..=1.0);
        ui.add(egui::Slider::new(&mut p.bloom_radius, 0.5..=16.0).text("radius σ (texels)"));
        ui.add(egui::Slider::new(&mut p.bloom_start_level, 1..=8).text("finest level (1 = half size)"));
        let mut levels = p.bloom_levels;
        ui.add(egui::Slider::new(&mut levels, 1..=8).text("levels"));
        if levels != p.bloom_levels {
            p.bloom_levels = levels;
            p.bloom_weights.resize(levels as usize, 1.0);
        }
        ui.horizontal_wrapped(|ui| {
            ui.label("weights");
            for w in p.bloom_weights.iter_mut() {
                ui.add(DragValue::new(w).speed(0.02).range(0.0..=100.0).max_decimals(2));
            }
        });
        if p.bloom_weights.iter().all(|&w| w == 0.0) {
            p.bloom_weights[0] = 1.0;
        }
        combo(
            ui,
            "mode",
            &mut p.bloom_mode,
            &[(BloomMode::Add, "add"), (BloomMode::EnergyConserving, "energy-conserving")],
        );
    }
    slider(ui, "vignette", &mut p.vignette, 0.0..=1.0);
}

fn camera(ui: &mut Ui, view: &mut SceneView) {
    ui.label("drag: orbit · scroll: zoom · double-click: frame the scene");
    let c = &mut view.scene.camera;
    vec3_edit(ui, "position", &mut c.position, 0.05, -1e4..=1e4);
    vec3_edit(ui, "look at", &mut c.look_at, 0.05, -1e4..=1e4);
    ui.add(egui::Slider::new(&mut c.fov_y_deg, 5.0..=120.0).text("fov y (deg)"));
    if (c.position - c.look_at).length() < 1e-3 {
        c.position = c.look_at + Vec3::Z;
    }
    ui.separator();
    ui.label(format!("frame {} · t = {:.3} s · {} fps", view.frame, view.time(), view.session.fps));
    ui.horizontal(|ui| {
        let label = if view.playing { "Pause" } else { "Play" };
        if ui.button(label).clicked() {
            view.playing = !view.playing;
        }
        if ui.button("Step").clicked() {
            view.playing = false;
            view.frame += 1;
        }
        if ui.button("Rewind").clicked() {
            view.frame = 0;
        }
    });
}
