//! A `Scene` written back as a scene file (docs/scene-format.md) that `parse_scene` reads to the
//! same `Scene`: what the desktop app's "Save scene" writes, and what `ibl render` reproduces.
//!
//! Numbers are written as the shortest decimal that reads back to the same f32; paths are
//! written absolute (the saved file may live anywhere); every default is written out, so the
//! file records the state even if a default changes later. The keys are the schema's
//! (src/scene/schema.rs, the table the parser is driven by): the writer writes no key the schema
//! does not have, and every key the schema has is written for some scene
//! (`the_writer_covers_the_schema_and_writes_nothing_else`). It is given the user's scene, not
//! the resolved one (`session::Prepared::source`), so `auto`'s choices never reach the file.

use std::path::Path;

use glam::Vec3;
use toml::{Table, Value};

use super::*;

fn num(x: f32) -> Value {
    // f32 -> shortest decimal -> f64: TOML then prints "0.1", not 0.10000000149011612
    Value::Float(x.to_string().parse::<f64>().unwrap_or(x as f64))
}

fn int(x: u32) -> Value {
    Value::Integer(x as i64)
}

fn v3(v: Vec3) -> Value {
    Value::Array(vec![num(v.x), num(v.y), num(v.z)])
}

fn text(s: &str) -> Value {
    Value::String(s.to_string())
}

fn path(p: &Path) -> Value {
    let abs = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    Value::String(abs.to_string_lossy().into_owned())
}

fn table(entries: Vec<(&str, Value)>) -> Value {
    Value::Table(entries.into_iter().map(|(k, v)| (k.to_string(), v)).collect())
}

fn kebab<T: serde::Serialize>(v: &T) -> Value {
    // the enums serialise to their file names (serde rename_all = "kebab-case")
    Value::try_from(v).unwrap_or_else(|_| text("?"))
}

fn capture_update(u: CaptureUpdate) -> Value {
    match u {
        CaptureUpdate::EveryFrame => text("every_frame"),
        CaptureUpdate::FacesPerFrame(k) => int(k),
    }
}

fn animation(a: &Animation) -> Value {
    match *a {
        Animation::Orbit { center, axis, period_s, phase_deg } => table(vec![
            ("kind", text("orbit")),
            ("center", v3(center)),
            ("axis", v3(axis)),
            ("period_s", num(period_s)),
            ("phase_deg", num(phase_deg)),
        ]),
        Animation::Spin { axis, period_s, phase_deg } => table(vec![
            ("kind", text("spin")),
            ("axis", v3(axis)),
            ("period_s", num(period_s)),
            ("phase_deg", num(phase_deg)),
        ]),
        Animation::Translate { velocity } => table(vec![("kind", text("translate")), ("velocity", v3(velocity))]),
        Animation::Bounce { axis, amplitude, period_s, phase_deg } => table(vec![
            ("kind", text("bounce")),
            ("axis", v3(axis)),
            ("amplitude", num(amplitude)),
            ("period_s", num(period_s)),
            ("phase_deg", num(phase_deg)),
        ]),
    }
}

fn lighting(l: LightingModel) -> Value {
    text(match l {
        LightingModel::Lambert => "lambert",
        LightingModel::Phong => "phong",
        LightingModel::BlinnPhong => "blinn-phong",
        LightingModel::Pbr => "pbr",
    })
}

fn shading(s: ShadingMode) -> Value {
    text(match s {
        ShadingMode::Flat => "flat",
        ShadingMode::Gouraud => "gouraud",
        ShadingMode::Phong => "phong",
    })
}

fn diffuse(d: DiffuseMethod) -> Value {
    text(match d {
        DiffuseMethod::Sh => "sh",
        DiffuseMethod::None => "none",
        DiffuseMethod::IrradianceMap => "irradiance-map",
    })
}

/// A converted glTF material's label (`<prefix>/<label>`) that a `material_overrides` key can
/// name: the file's own material name, not `#index`-suffixed, an index or the default material.
fn nameable(label: &str) -> bool {
    !label.contains('#') && label.parse::<u64>().is_err() && label != "default"
}

/// `name` is a material the import of one of the scene's glTF objects converted and no override
/// can name.
fn unnameable_import(scene: &Scene, name: &str) -> bool {
    scene
        .objects
        .iter()
        .filter_map(Object::import_prefix)
        .any(|prefix| name.strip_prefix(&format!("{prefix}/")).is_some_and(|label| !nameable(label)))
}

/// The scene as TOML text.
pub fn to_toml(scene: &Scene) -> String {
    let mut root = Table::new();
    let c = &scene.camera;
    // the keys the file gave: a glTF or framed camera is written as such, not as where it
    // landed (docs/scene-format.md, "The camera")
    let mut cam = match &c.source.kind {
        CameraKind::Table => vec![("position", v3(c.position)), ("look_at", v3(c.look_at)), ("up", v3(c.up))],
        CameraKind::Gltf(name) => vec![("gltf", text(name))],
        CameraKind::Framed => vec![("up", v3(c.up))],
    };
    if !matches!(c.source.kind, CameraKind::Gltf(_)) {
        cam.push(("fov_y_deg", num(c.fov_y_deg)));
    }
    cam.push(("width", int(c.width)));
    let table_camera = matches!(c.source.kind, CameraKind::Table);
    for (key, value, keep) in [
        ("height", int(c.height), table_camera || c.source.height_set),
        ("near", num(c.near), table_camera || c.source.near_set),
        ("far", num(c.far), table_camera || c.source.far_set),
    ] {
        if keep {
            cam.push((key, value));
        }
    }
    root.insert("camera".into(), table(cam));
    if let Some(p) = &scene.probe {
        let mut t = vec![];
        match &p.source {
            ProbeSource::File(f) => t.push(("path", path(f))),
            ProbeSource::Faces(faces) => t.push(("faces", Value::Array(faces.iter().map(|f| path(f)).collect()))),
            ProbeSource::Uniform(color) => t.push(("color", v3(*color))),
        }
        if let (Some(layout), false) = (&p.layout, matches!(p.source, ProbeSource::Uniform(_))) {
            t.push(("layout", text(layout)));
        }
        t.push(("intensity", num(p.intensity)));
        t.push(("rotation_y_deg", num(p.rotation_y_deg)));
        if let Some(n) = p.cube_size {
            t.push(("cube_size", int(n)));
        }
        if let Some(dir) = &p.prefiltered {
            t.push(("prefiltered", path(dir)));
        }
        root.insert("probe".into(), table(t));
    }
    root.insert("ambient".into(), table(vec![("color", v3(scene.ambient))]));

    let name_of = |m: usize| text(&scene.materials[m].name);
    let materials = scene
        .materials
        .iter()
        // a converted glTF material that no override can name (the model's default material,
        // an unnamed or a duplicate-named one) is made again by the import on reading back
        .filter(|m| !unnameable_import(scene, &m.name))
        .map(|m| {
            let mut t = vec![
                ("name", text(&m.name)),
                ("ambient", v3(m.ambient)),
                ("diffuse", v3(m.diffuse)),
                ("specular", v3(m.specular)),
                ("shininess", num(m.shininess)),
                ("reflectivity", num(m.reflectivity)),
            ];
            if let Some(n) = m.reflection_shininess {
                t.push(("reflection_shininess", num(n)));
            }
            t.push(("reflection_tint", v3(m.reflection_tint)));
            t.push(("lighting", lighting(m.lighting)));
            t.push(("shading", shading(m.shading)));
            t.push(("base_color", v3(m.base_color)));
            t.push(("metallic", num(m.metallic)));
            t.push(("roughness", num(m.roughness)));
            t.push(("ior", num(m.ior)));
            t.push(("emissive", v3(m.emissive)));
            table(t)
        })
        .collect();
    root.insert("materials".into(), Value::Array(materials));

    let mut objects = Vec::new();
    for o in &scene.objects {
        let mut t: Vec<(&str, Value)> = vec![];
        match &o.shape {
            Shape::Sphere { center, radius, segments, rings, exact } => {
                t.push(("shape", text("sphere")));
                t.push(("center", v3(*center)));
                t.push(("radius", num(*radius)));
                t.push(("segments", int(*segments)));
                t.push(("rings", int(*rings)));
                if scene.render.explicit.exact || !*exact {
                    t.push(("exact", Value::Boolean(*exact)));
                }
            }
            Shape::Plane { center, normal, size, subdivisions } => {
                t.push(("shape", text("plane")));
                t.push(("center", v3(*center)));
                t.push(("normal", v3(*normal)));
                t.push(("size", num(*size)));
                t.push(("subdivisions", int(*subdivisions)));
            }
            Shape::Gltf { path: file, placement, material_overrides, .. } => {
                t.push(("shape", text("gltf")));
                t.push(("path", path(file)));
                t.push(("translation", v3(placement.translation)));
                t.push(("rotation_deg", v3(placement.rotation_deg)));
                t.push(("scale", v3(placement.scale)));
                // the overrides of the file, plus the materials the import converted (named
                // `<prefix>/<glTF name>`), so that edits to those survive a reload
                let prefix = o.import_prefix().expect("a glTF object");
                let mut overrides: Table = material_overrides.iter().map(|(k, &m)| (k.clone(), name_of(m))).collect();
                for m in &scene.materials {
                    if let Some(label) = m.name.strip_prefix(&format!("{prefix}/")) {
                        if nameable(label) {
                            overrides.entry(label.to_string()).or_insert_with(|| text(&m.name));
                        }
                    }
                }
                if !overrides.is_empty() {
                    t.push(("material_overrides", Value::Table(overrides)));
                }
            }
        }
        if let Some(name) = &o.name {
            t.push(("name", text(name)));
        }
        if let Some(m) = o.material {
            t.push(("material", name_of(m)));
        }
        if let Some(n) = o.capture.resolution {
            t.push(("capture_resolution", int(n)));
        }
        t.push(("capture_update", capture_update(o.capture.update)));
        t.push(("capture", Value::Boolean(o.capture.enabled)));
        if let Some(a) = &o.animation {
            t.push(("animation", animation(a)));
        }
        objects.push(table(t));
    }
    root.insert("objects".into(), Value::Array(objects));

    let lights = scene
        .lights
        .iter()
        .map(|l| {
            let mut t = match l.kind {
                LightKind::Point { position } => vec![("kind", text("point")), ("position", v3(position))],
                LightKind::Directional { direction } => {
                    vec![("kind", text("directional")), ("direction", v3(direction))]
                }
            };
            t.push(("color", v3(l.color)));
            t.push(("intensity", num(1.0)));
            if matches!(l.kind, LightKind::Point { .. }) {
                t.push(("attenuation", v3(l.attenuation)));
            }
            table(t)
        })
        .collect();
    root.insert("lights".into(), Value::Array(lights));

    root.insert(
        "render".into(),
        table({
            let r = &scene.render;
            // a knob `auto` chooses is written when the file set it or it is not its default (an
            // edit): a file that left it out reads back leaving it out, and `auto` chooses it
            // again. The user's scene is written, never a resolved one (session.rs `source`).
            let d = RenderSettings::default();
            let keep = |set: bool, default: bool| set || !default;
            let mut t = Vec::new();
            if keep(r.explicit.diffuse, r.diffuse == d.diffuse) {
                t.push(("diffuse", diffuse(r.diffuse)));
            }
            t.extend([
                ("background", Value::Boolean(r.background)),
                ("quality", kebab(&r.quality)),
                ("error_budget", Value::Float(r.error_budget)),
            ]);
            if keep(r.explicit.msaa, r.msaa == d.msaa) {
                t.push(("msaa", int(r.msaa)));
            }
            if keep(r.explicit.supersample, r.supersample == d.supersample) {
                t.push(("supersample", int(r.supersample)));
            }
            t.push((
                "resolve",
                text(match r.resolve {
                    ResolveFilter::Box => "box",
                    ResolveFilter::LuminanceWeighted => "luminance-weighted",
                }),
            ));
            t.push(("anisotropy", int(r.anisotropy)));
            t.push(("dominant_light", Value::Boolean(r.dominant_light)));
            t.push(("specular_samples", int(r.specular_samples)));
            t.push(("rim_samples", int(r.rim_samples)));
            t.push(("parallax_steps", int(r.parallax_steps)));
            t.push(("sphere_coverage", Value::Boolean(r.sphere_coverage)));
            if keep(r.explicit.mesh_coverage, r.mesh_coverage == d.mesh_coverage) {
                t.push(("mesh_coverage", Value::Boolean(r.mesh_coverage)));
            }
            if keep(r.explicit.edge_aa, r.edge_aa == d.edge_aa) {
                t.push(("edge_aa", Value::Boolean(r.edge_aa)));
            }
            if keep(r.explicit.reflection_taps, r.reflection_taps == d.reflection_taps) {
                t.push(("reflection_taps", int(r.reflection_taps)));
            }
            if keep(r.explicit.resolution_scale, r.resolution_scale == d.resolution_scale) {
                t.push(("resolution_scale", num(r.resolution_scale)));
            }
            t.push(("occlusion", kebab(&r.occlusion)));
            t.push(("occlusion_samples", int(r.occlusion_samples)));
            t.push(("occlusion_grid", int(r.occlusion_grid)));
            // left out where the file left it out: `occlusion = "auto"` chooses it then
            if r.explicit.local_light || r.local_light != d.local_light {
                t.push(("local_light", Value::Boolean(r.local_light)));
            }
            t
        }),
    );
    let p = &scene.post;
    let mut post = vec![
        ("exposure", kebab(&p.exposure)),
        ("ev", num(p.ev)),
        ("key", num(p.key)),
        ("adapt_speed", num(p.adapt_speed)),
        ("tonemap", kebab(&p.tonemap)),
        ("white_point", num(p.white_point)),
        ("bloom", Value::Boolean(p.bloom)),
        ("bloom_threshold", num(p.bloom_threshold)),
        ("bloom_knee", num(p.bloom_knee)),
        ("bloom_strength", num(p.bloom_strength)),
        ("bloom_levels", int(p.bloom_levels)),
        ("bloom_start_level", int(p.bloom_start_level)),
        ("bloom_radius", num(p.bloom_radius)),
        ("bloom_weights", Value::Array(p.bloom_weights.iter().map(|&w| num(w)).collect())),
        ("bloom_mode", kebab(&p.bloom_mode)),
        ("vignette", num(p.vignette)),
    ];
    if let Some(image) = &p.vignette_image {
        post.push(("vignette_image", path(image)));
    }
    root.insert("post".into(), table(post));

    let points = scene
        .capture_points
        .iter()
        .map(|c| {
            let mut t = vec![];
            if let Some(name) = &c.name {
                t.push(("name", text(name)));
            }
            t.push(("position", v3(c.position)));
            if let Some(n) = c.settings.resolution {
                t.push(("resolution", int(n)));
            }
            t.push(("update", capture_update(c.settings.update)));
            if let Some(a) = &c.animation {
                t.push(("animation", animation(a)));
            }
            table(t)
        })
        .collect();
    root.insert("capture_points".into(), Value::Array(points));
    root.insert("animation".into(), table(vec![("fps", num(scene.fps))]));
    let body = toml::to_string(&root).unwrap_or_default();
    format!("# written by ibl (scene state); docs/scene-format.md\n{body}")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scene using every feature of the format.
    const EVERY_FEATURE: &str = r#"
[camera]
position = [0.1, 0.2, 4.3]
look_at = [0.0, 0.3, 0.0]
fov_y_deg = 33.3
width = 17
height = 9
[probe]
faces = ["a.hdr", "b.hdr", "c.hdr", "d.hdr", "e.hdr", "f.hdr"]
intensity = 0.7
rotation_y_deg = 12.5
cube_size = 64
[ambient]
color = [0.1, 0.2, 0.3]
[[materials]]
name = "m"
diffuse = [0.3, 0.6, 0.9]
specular = [0.04, 0.04, 0.04]
shininess = 77.7
reflectivity = 0.35
reflection_shininess = 12.5
reflection_tint = [0.9, 0.5, 0.25]
lighting = "blinn-phong"
shading = "gouraud"
[[objects]]
shape = "sphere"
radius = 0.5
segments = 12
rings = 7
exact = false
material = "m"
[[objects]]
shape = "plane"
normal = [1.0, 2.0, 3.0]
size = 2.5
subdivisions = 3
material = "m"
capture_update = 2
capture_resolution = 32
animation = { kind = "bounce", axis = [0, 0, 1], amplitude = 0.3, period_s = 1.5, phase_deg = 10 }
[[objects]]
shape = "gltf"
path = "models/x.glb"
name = "g"
translation = [1, 2, 3]
rotation_deg = [10, 20, 30]
scale = [1, -2, 3]
material_overrides = { Red = "m" }
animation = { kind = "orbit", center = [0, 1, 0], axis = [1, 1, 0], period_s = 3 }
[[lights]]
kind = "directional"
direction = [0.3, -1.0, 0.2]
color = [1.0, 0.5, 0.25]
intensity = 2.0
[[lights]]
kind = "point"
position = [1, 2, 3]
attenuation = [1, 0.1, 0.01]
[render]
diffuse = "none"
background = false
msaa = 2
supersample = 3
resolve = "luminance-weighted"
anisotropy = 8
reflection_taps = 1
[post]
exposure = "auto"
ev = -0.5
tonemap = "agx"
bloom_levels = 3
bloom_weights = [1, 2, 3]
bloom_mode = "energy-conserving"
vignette_image = "v.png"
[[capture_points]]
name = "c"
position = [0, 1, 0]
update = 3
animation = { kind = "translate", velocity = [0.1, 0, 0] }
[animation]
fps = 24
"#;

    /// The keys [`EVERY_FEATURE`] cannot hold at once (a probe is a file, faces or a colour;
    /// a camera is placed by its keys or by a glTF camera).
    const THE_ALTERNATIVES: &str = r#"
[camera]
gltf = "overview"
near = 0.5
width = 8
height = 8
[probe]
color = [0.5, 0.5, 0.5]
prefiltered = "pre"
[render]
resolution_scale = 0.5
local_light = false
edge_aa = true
mesh_coverage = true
[[capture_points]]
position = [0, 1, 0]
resolution = 64
"#;

    /// Every shipped scene and a scene using every feature read back to the same `Scene`.
    #[test]
    fn written_scenes_parse_back_to_the_same_scene() {
        let root = std::path::absolute(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        let mut texts: Vec<(std::path::PathBuf, String)> = ["default", "shading", "dynamic"]
            .iter()
            .map(|n| {
                let p = root.join("assets").join(format!("{n}.toml"));
                let t = std::fs::read_to_string(&p).unwrap();
                (p, t)
            })
            .collect();
        texts.push((root.join("x.toml"), EVERY_FEATURE.to_string()));
        texts.push((root.join("y.toml"), THE_ALTERNATIVES.to_string()));
        for (path, text) in texts {
            let a = parse_scene(&text, &path).unwrap();
            let written = to_toml(&a);
            let mut b = parse_scene(&written, &path).unwrap_or_else(|e| panic!("{e}\n{written}"));
            b.source_hash = a.source_hash.clone();
            assert_eq!(a, b, "{}:\n{written}", path.display());
        }
    }

    /// The writer speaks the schema (src/scene/schema.rs, the table the parser is driven by):
    /// every key it writes is a key of its table that applies to the object's selector, and
    /// over the shipped scenes and the scene above every key of the schema is written. A key
    /// added to the schema and not to the writer fails here (unless it is one of the few the
    /// writer replaces by an equivalent, listed with why).
    #[test]
    fn the_writer_covers_the_schema_and_writes_nothing_else() {
        use super::schema::{TABLES, TOP_LEVEL};
        // the writer writes the parsed form, not these spellings of it
        const NOT_WRITTEN: &[(&str, &str, &str)] = &[];
        let root = std::path::absolute(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap();
        let mut seen: std::collections::BTreeSet<(String, String)> = Default::default();
        let mut scenes: Vec<std::path::PathBuf> = std::fs::read_dir(root.join("assets"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        scenes.sort();
        let every = root.join("x.toml");
        let spec = |name: &str| TABLES.iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no table {name}"));
        let check = |table: &str, t: &Table, seen: &mut std::collections::BTreeSet<(String, String)>| {
            let spec = spec(table);
            let selector = spec.selector.and_then(|k| t.get(k)).and_then(|v| v.as_str()).map(str::to_string);
            for (k, v) in t {
                let key = spec.key(k).unwrap_or_else(|| panic!("{table}.{k} is written but not in the schema"));
                if let Some(sel) = &selector {
                    assert!(key.applies.is_empty() || key.applies.contains(&sel.as_str()), "{table}.{k} for {sel}");
                }
                seen.insert((table.to_string(), k.clone()));
                if let (Value::Table(inner), true) = (v, k == "animation") {
                    seen.insert(("objects.animation".into(), String::new()));
                    for ik in inner.keys() {
                        seen.insert(("animation".into(), ik.clone()));
                    }
                }
            }
        };
        let texts = scenes.iter().map(|p| (p.clone(), std::fs::read_to_string(p).unwrap()));
        let ours = [(every.clone(), EVERY_FEATURE.to_string()), (every, THE_ALTERNATIVES.to_string())];
        for (path, text) in texts.chain(ours) {
            let a = parse_scene(&text, &path).unwrap();
            let written: Table = toml::from_str(&to_toml(&a)).unwrap();
            for (top, v) in &written {
                let (_, table) = TOP_LEVEL.iter().find(|(f, _)| f == top).unwrap_or_else(|| panic!("top-level {top}"));
                match v {
                    Value::Table(t) => check(table, t, &mut seen),
                    Value::Array(a) => a.iter().filter_map(|t| t.as_table()).for_each(|t| check(table, t, &mut seen)),
                    _ => panic!("{top} is not a table"),
                }
            }
        }
        let mut missing = Vec::new();
        for (_, table) in TOP_LEVEL {
            for k in spec(table).keys {
                let excused = NOT_WRITTEN.iter().any(|(t, n, _)| t == table && *n == k.name);
                if !excused && !seen.contains(&(table.to_string(), k.name.to_string())) {
                    missing.push(format!("{table}.{}", k.name));
                }
            }
        }
        assert!(missing.is_empty(), "schema keys the writer never wrote for any shipped scene: {missing:?}");
    }
}
