//! TOML scene file → [`Scene`].
//!
//! Two passes over the text:
//! 1. serde into the `Raw*` structs below (`deny_unknown_fields` everywhere) checks keys and
//!    types;
//! 2. [`Checker`] checks values and cross references and builds the public types.
//!
//! Both passes report through a [`Locator`], which holds toml's span-carrying document tree
//! (`DeTable`): a serde error's byte span is mapped to the dotted key path it falls in, and a
//! validation error's key path is mapped back to its line. So every message reads
//! `file:line: key.path: what is wrong`.

use std::collections::HashMap;
use std::fmt::Display;
use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use serde::Deserialize;
use sha2::{Digest, Sha256};
use toml::de::{DeTable, DeValue};

use super::*;

/// Values accepted for `probe.layout`.
const LAYOUTS: &[&str] = &[
    "latlong", "angular", "sphere", "cross", "vcross", "hcross", "strip", "faces",
];

// Keys valid for each object shape / light kind; serde accepts the union of them.
const SPHERE_KEYS: &[&str] = &[
    "shape", "name", "material", "center", "radius", "segments", "rings",
];
const PLANE_KEYS: &[&str] = &[
    "shape",
    "name",
    "material",
    "center",
    "normal",
    "size",
    "subdivisions",
];
const GLTF_KEYS: &[&str] = &[
    "shape",
    "name",
    "material",
    "path",
    "translation",
    "rotation_deg",
    "scale",
    "material_overrides",
];
const POINT_KEYS: &[&str] = &["kind", "position", "color", "intensity", "attenuation"];
const DIRECTIONAL_KEYS: &[&str] = &["kind", "direction", "color", "intensity"];

/// Reads and parses a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    let text = String::from_utf8(bytes).map_err(|_| SceneError::Io {
        path: path.into(),
        message: "not valid UTF-8".into(),
    })?;
    parse_scene(&text, path)
}

/// Parses scene text; `path` names the file in messages and anchors relative paths.
pub fn parse_scene(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let doc = DeTable::parse(text).map_err(|e| syntax_error(path, text, &e))?;
    let loc = Locator {
        path,
        text,
        root: DeValue::Table(doc.into_inner()),
    };
    let raw: RawScene = toml::from_str(text).map_err(|e| loc.serde_error(&e))?;
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let checker = Checker { loc, dir };
    checker.scene(raw, path, text)
}

pub(crate) fn io_error(path: &Path, e: std::io::Error) -> SceneError {
    if e.kind() == std::io::ErrorKind::NotFound {
        SceneError::NotFound { path: path.into() }
    } else {
        SceneError::Io {
            path: path.into(),
            message: e.to_string(),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Raw file structure (pass 1). Optional keys are `Option`s; defaults are applied in pass 2,
// next to the range checks.

type V3 = [f32; 3];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    camera: RawCamera,
    probe: Option<RawProbe>,
    ambient: Option<RawAmbient>,
    #[serde(default)]
    materials: Vec<RawMaterial>,
    #[serde(default)]
    objects: Vec<RawObject>,
    #[serde(default)]
    lights: Vec<RawLight>,
    render: Option<RawRender>,
    post: Option<RawPost>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    position: V3,
    look_at: V3,
    up: Option<V3>,
    fov_y_deg: f32,
    width: u32,
    height: u32,
    near: Option<f32>,
    far: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProbe {
    path: Option<String>,
    faces: Option<Vec<String>>,
    color: Option<V3>,
    layout: Option<String>,
    intensity: Option<f32>,
    rotation_y_deg: Option<f32>,
    cube_size: Option<u32>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawAmbient {
    color: Option<V3>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    name: String,
    ambient: Option<V3>,
    diffuse: Option<V3>,
    specular: Option<V3>,
    shininess: Option<f32>,
    reflectivity: Option<f32>,
    lighting: Option<LightingModel>,
    shading: Option<ShadingMode>,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum ShapeKind {
    Sphere,
    Plane,
    Gltf,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    shape: ShapeKind,
    name: Option<String>,
    center: Option<V3>,
    radius: Option<f32>,
    segments: Option<u32>,
    rings: Option<u32>,
    normal: Option<V3>,
    size: Option<f32>,
    subdivisions: Option<u32>,
    path: Option<String>,
    translation: Option<V3>,
    rotation_deg: Option<V3>,
    scale: Option<RawScale>,
    material: Option<String>,
    material_overrides: Option<HashMap<String, String>>,
}

/// `scale = 2.0` or `scale = [1.0, 2.0, 1.0]`.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawScale {
    Uniform(f32),
    PerAxis(V3),
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum RawLightKind {
    Point,
    Directional,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    kind: RawLightKind,
    position: Option<V3>,
    direction: Option<V3>,
    color: Option<V3>,
    intensity: Option<f32>,
    attenuation: Option<V3>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawRender {
    diffuse: Option<DiffuseMethod>,
    background: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPost {
    ev: Option<f32>,
}

// ---------------------------------------------------------------------------------------------
// Error locations.

fn line_of(text: &str, offset: usize) -> usize {
    let offset = offset.min(text.len());
    text.as_bytes()[..offset]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// A TOML syntax error: toml's message without its multi-line source excerpt.
fn syntax_error(path: &Path, text: &str, e: &toml::de::Error) -> SceneError {
    let offset = e.span().map_or(0, |s| s.start);
    let mut message = e.message().replace('\n', "; ");
    if message == "duplicate key" {
        if let Some(span) = e.span() {
            message = format!("duplicate key '{}'", &text[span]);
        }
    }
    SceneError::At {
        path: path.into(),
        line: line_of(text, offset),
        key: String::new(),
        message,
    }
}

struct Locator<'a> {
    path: &'a Path,
    text: &'a str,
    root: DeValue<'a>,
}

impl Locator<'_> {
    /// An error about `key` (a dotted path such as `objects[1].radius`), reported on the line
    /// of the deepest part of that path present in the file (the table, for a missing key).
    fn error(&self, key: &str, message: impl Display) -> SceneError {
        let span = self.walk(key).1;
        self.at(span.start, key, message)
    }

    fn at(&self, offset: usize, key: &str, message: impl Display) -> SceneError {
        SceneError::At {
            path: self.path.into(),
            line: line_of(self.text, offset),
            key: key.into(),
            message: message.to_string(),
        }
    }

    /// Follows `key` as far as it exists. Returns the value reached, its span and whether the
    /// whole path was found. (Table spans are their `[header]`, root's is empty: line 1.)
    fn walk(&self, key: &str) -> (&DeValue<'_>, Range<usize>, bool) {
        let mut node = &self.root;
        let mut span = 0..0;
        for part in key.split('.').filter(|p| !p.is_empty()) {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
                None => (part, None),
            };
            let Some(v) = node.get(name) else {
                return (node, span, false);
            };
            (node, span) = (v.get_ref(), v.span());
            if let Some(i) = index {
                let Some(v) = node.get(i) else {
                    return (node, span, false);
                };
                (node, span) = (v.get_ref(), v.span());
            }
        }
        (node, span, true)
    }

    /// A serde error from pass 1, rephrased and given its key path.
    fn serde_error(&self, e: &toml::de::Error) -> SceneError {
        // An empty span is the document root's (e.g. a missing top-level table).
        let offset = e.span().filter(|s| !s.is_empty()).map(|s| s.start);
        let key = offset
            .and_then(|o| key_at(&self.root, o, ""))
            .unwrap_or_default();
        self.at(offset.unwrap_or(0), &key, tidy_serde_message(e.message()))
    }
}

/// The dotted path of the innermost value whose span holds `offset`. A *key* holding it
/// yields the path of the table the key is in: that is where an unknown key belongs.
fn key_at(value: &DeValue<'_>, offset: usize, path: &str) -> Option<String> {
    let holds = |span: Range<usize>| span.contains(&offset);
    match value {
        DeValue::Table(table) => {
            for (k, v) in table.iter() {
                let child = if path.is_empty() {
                    k.get_ref().to_string()
                } else {
                    format!("{path}.{}", k.get_ref())
                };
                // Children first: a `[table]`'s span is only its header, so its keys lie outside.
                if let Some(found) = key_at(v.get_ref(), offset, &child) {
                    return Some(found);
                }
                // Key before value: a `[table]` header span holds its own key.
                if holds(k.span()) {
                    return Some(path.to_string());
                }
                if holds(v.span()) {
                    return Some(child);
                }
            }
        }
        DeValue::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let child = format!("{path}[{i}]");
                if let Some(found) = key_at(v.get_ref(), offset, &child) {
                    return Some(found);
                }
                if holds(v.span()) {
                    return Some(child);
                }
            }
        }
        _ => {}
    }
    None
}

/// serde's wording → ours: "unknown field `radus`, expected one of `shape`, `name`" becomes
/// "unknown key 'radus' (expected one of: shape, name)".
fn tidy_serde_message(message: &str) -> String {
    let quoted: Vec<&str> = message.split('`').skip(1).step_by(2).collect();
    let listing = |what: &str| match quoted.as_slice() {
        [] => message.to_string(),
        [bad] => format!("unknown {what} '{bad}'"),
        [bad, expected @ ..] => format!(
            "unknown {what} '{bad}' (expected one of: {})",
            expected.join(", ")
        ),
    };
    if message.starts_with("unknown field") {
        listing("key")
    } else if message.starts_with("unknown variant") {
        listing("value")
    } else if let (true, [name]) = (message.starts_with("missing field"), quoted.as_slice()) {
        format!("missing key '{name}'")
    } else if message.contains("untagged enum RawScale") {
        "expected a number or an array of 3 numbers".to_string()
    } else {
        // Name types as a scene author knows them, not as Rust spells them.
        let mut message = message.replace('`', "'").replace('\n', "; ");
        message = message.replace("expected f32", "expected a number");
        message = message.replace("expected u32", "expected a non-negative integer");
        if let Some(i) = message.find("expected struct ") {
            message.replace_range(i.., "expected a table");
        }
        message
    }
}

// ---------------------------------------------------------------------------------------------
// Pass 2: values.

struct Checker<'a> {
    loc: Locator<'a>,
    /// The scene file's folder; relative paths are joined onto it.
    dir: PathBuf,
}

impl Checker<'_> {
    fn err(&self, key: &str, message: impl Display) -> SceneError {
        self.loc.error(key, message)
    }

    /// `v` if `ok`, else the error "must be {rule}, got {v}".
    fn ensure<T: Display>(&self, key: &str, v: T, ok: bool, rule: &str) -> Result<T, SceneError> {
        if ok {
            Ok(v)
        } else {
            Err(self.err(key, format!("must be {rule}, got {v}")))
        }
    }

    fn finite(&self, key: &str, v: f32) -> Result<f32, SceneError> {
        self.ensure(key, v, v.is_finite(), "finite")
    }

    fn positive(&self, key: &str, v: f32) -> Result<f32, SceneError> {
        self.ensure(key, v, v > 0.0 && v.is_finite(), "> 0")
    }

    fn non_negative(&self, key: &str, v: f32) -> Result<f32, SceneError> {
        self.ensure(key, v, v >= 0.0 && v.is_finite(), ">= 0")
    }

    fn int_in(&self, key: &str, v: u32, lo: u32, hi: u32) -> Result<u32, SceneError> {
        self.ensure(key, v, (lo..=hi).contains(&v), &format!("in {lo}..={hi}"))
    }

    fn vec3(&self, key: &str, v: V3) -> Result<Vec3, SceneError> {
        let v = Vec3::from(v);
        self.ensure(key, v, v.is_finite(), "finite")
    }

    fn colour(&self, key: &str, v: V3) -> Result<Vec3, SceneError> {
        let v = Vec3::from(v);
        self.ensure(
            key,
            v,
            v.is_finite() && v.min_element() >= 0.0,
            "non-negative and finite",
        )
    }

    /// A non-zero direction, normalised.
    fn direction(&self, key: &str, v: V3) -> Result<Vec3, SceneError> {
        let v = self.vec3(key, v)?;
        v.try_normalize()
            .ok_or_else(|| self.err(key, "must be non-zero"))
    }

    fn required<T>(
        &self,
        table: &str,
        name: &str,
        what: &str,
        v: Option<T>,
    ) -> Result<T, SceneError> {
        v.ok_or_else(|| self.err(table, format!("missing key '{name}' (required for {what})")))
    }

    /// serde accepted the union of all shapes' keys; refuse the ones `what` has no use for.
    fn only_keys(&self, table: &str, allowed: &[&str], what: &str) -> Result<(), SceneError> {
        if let (DeValue::Table(t), _, true) = self.loc.walk(table) {
            if let Some(k) = t.keys().find(|k| !allowed.contains(&k.get_ref().as_ref())) {
                let message = format!(
                    "key '{}' does not apply to {what} (expected one of: {})",
                    k.get_ref(),
                    allowed.join(", ")
                );
                return Err(self.loc.at(k.span().start, table, message));
            }
        }
        Ok(())
    }

    fn path(&self, p: &str) -> PathBuf {
        self.dir.join(p)
    }

    fn scene(&self, raw: RawScene, path: &Path, text: &str) -> Result<Scene, SceneError> {
        let camera = self.camera(raw.camera)?;
        let probe = raw.probe.map(|p| self.probe(p)).transpose()?;
        let ambient = match raw.ambient.unwrap_or_default().color {
            Some(c) => self.colour("ambient.color", c)?,
            None => Vec3::ONE,
        };
        let materials = raw
            .materials
            .into_iter()
            .enumerate()
            .map(|(i, m)| self.material(i, m))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let mut by_name = HashMap::new();
        for (i, m) in materials.iter().enumerate() {
            if let Some(first) = by_name.insert(m.name.as_str(), i) {
                let first_line = line_of(
                    self.loc.text,
                    self.loc.walk(&format!("materials[{first}].name")).1.start,
                );
                let message = format!(
                    "duplicate material name '{}' (first defined on line {first_line})",
                    m.name
                );
                return Err(self.err(&format!("materials[{i}].name"), message));
            }
        }
        let objects = raw
            .objects
            .into_iter()
            .enumerate()
            .map(|(i, o)| self.object(i, o, &by_name))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let lights = raw
            .lights
            .into_iter()
            .enumerate()
            .map(|(i, l)| self.light(i, l))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let render = raw.render.unwrap_or_default();
        let render = RenderSettings {
            diffuse: render.diffuse.unwrap_or(DiffuseMethod::Sh),
            background: render.background.unwrap_or(true),
        };
        let ev = match raw.post.unwrap_or_default().ev {
            Some(ev) => self.finite("post.ev", ev)?,
            None => 0.0,
        };
        Ok(Scene {
            source_path: path.to_path_buf(),
            source_hash: format!("{:x}", Sha256::digest(text.as_bytes())),
            camera,
            probe,
            ambient,
            materials,
            objects,
            lights,
            render,
            post: PostSettings { ev },
        })
    }

    fn camera(&self, c: RawCamera) -> Result<Camera, SceneError> {
        let position = self.vec3("camera.position", c.position)?;
        let look_at = self.vec3("camera.look_at", c.look_at)?;
        let up = self.direction("camera.up", c.up.unwrap_or([0.0, 1.0, 0.0]))?;
        let Some(forward) = (look_at - position).try_normalize() else {
            return Err(self.err("camera.look_at", "must differ from camera.position"));
        };
        // look_at_rh needs a basis: up may not be (anti)parallel to the view direction.
        if up.cross(forward).length() < 1e-4 {
            return Err(self.err("camera.up", "must not be parallel to the view direction"));
        }
        let fov = c.fov_y_deg;
        let fov_y_deg = self.ensure(
            "camera.fov_y_deg",
            fov,
            fov > 0.0 && fov < 180.0,
            "in (0, 180)",
        )?;
        let width = self.int_in("camera.width", c.width, 1, 16384)?;
        let height = self.int_in("camera.height", c.height, 1, 16384)?;
        let near = self.positive("camera.near", c.near.unwrap_or(0.05))?;
        let far = c.far.unwrap_or(1000.0);
        let far = self.ensure(
            "camera.far",
            far,
            far > near && far.is_finite(),
            &format!("> near ({near})"),
        )?;
        Ok(Camera {
            position,
            look_at,
            up,
            fov_y_deg,
            width,
            height,
            near,
            far,
        })
    }

    fn probe(&self, p: RawProbe) -> Result<ProbeDesc, SceneError> {
        let given: Vec<&str> = [
            ("path", p.path.is_some()),
            ("faces", p.faces.is_some()),
            ("color", p.color.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, set)| set.then_some(k))
        .collect();
        if given.len() != 1 {
            let message = if given.is_empty() {
                "needs one of path, faces or color".to_string()
            } else {
                format!(
                    "needs exactly one of path, faces or color, got {}",
                    given.join(" and ")
                )
            };
            let key = if given.len() > 1 {
                format!("probe.{}", given[1])
            } else {
                "probe".to_string()
            };
            return Err(self.err(&key, message));
        }
        if let Some(layout) = &p.layout {
            if !LAYOUTS.contains(&layout.as_str()) {
                let message = format!(
                    "unknown value '{layout}' (expected one of: {})",
                    LAYOUTS.join(", ")
                );
                return Err(self.err("probe.layout", message));
            }
        }
        let layout = p.layout.as_deref();
        let (source, layout) = if let Some(path) = &p.path {
            if layout == Some("faces") {
                return Err(self.err(
                    "probe.layout",
                    "'faces' needs faces = [six files] instead of path",
                ));
            }
            (ProbeSource::File(self.path(path)), p.layout.clone())
        } else if let Some(faces) = &p.faces {
            if layout.is_some_and(|l| l != "faces") {
                return Err(self.err(
                    "probe.layout",
                    "must be 'faces' (or absent) with faces = [...]",
                ));
            }
            let Ok(faces) = <[String; 6]>::try_from(faces.clone()) else {
                let message = format!(
                    "must list 6 files (+X, -X, +Y, -Y, +Z, -Z), got {}",
                    faces.len()
                );
                return Err(self.err("probe.faces", message));
            };
            (
                ProbeSource::Faces(faces.map(|f| self.path(&f))),
                Some("faces".to_string()),
            )
        } else {
            if layout.is_some() {
                return Err(self.err("probe.layout", "has no meaning for a uniform color probe"));
            }
            (
                ProbeSource::Uniform(self.colour("probe.color", p.color.unwrap_or_default())?),
                None,
            )
        };
        if let Some(n) = p.cube_size {
            let ok = n.is_power_of_two() && (16..=2048).contains(&n);
            self.ensure("probe.cube_size", n, ok, "a power of two in 16..=2048")?;
        }
        Ok(ProbeDesc {
            source,
            layout,
            intensity: self.non_negative("probe.intensity", p.intensity.unwrap_or(1.0))?,
            rotation_y_deg: self.finite("probe.rotation_y_deg", p.rotation_y_deg.unwrap_or(0.0))?,
            cube_size: p.cube_size,
        })
    }

    fn material(&self, i: usize, m: RawMaterial) -> Result<Material, SceneError> {
        let k = format!("materials[{i}]");
        if m.name.is_empty() {
            return Err(self.err(&format!("{k}.name"), "must not be empty"));
        }
        let colour = |name: &str, v: Option<V3>, default: f32| {
            self.colour(&format!("{k}.{name}"), v.unwrap_or([default; 3]))
        };
        let r = m.reflectivity.unwrap_or(0.0);
        let reflectivity = self.ensure(
            &format!("{k}.reflectivity"),
            r,
            (0.0..=1.0).contains(&r),
            "in [0, 1]",
        )?;
        Ok(Material {
            ambient: colour("ambient", m.ambient, 0.0)?,
            diffuse: colour("diffuse", m.diffuse, 0.8)?,
            specular: colour("specular", m.specular, 0.0)?,
            shininess: self.positive(&format!("{k}.shininess"), m.shininess.unwrap_or(32.0))?,
            reflectivity,
            lighting: m.lighting.unwrap_or(LightingModel::Phong),
            shading: m.shading.unwrap_or(ShadingMode::Phong),
            name: m.name,
        })
    }

    fn material_index(
        &self,
        key: &str,
        name: &str,
        by_name: &HashMap<&str, usize>,
    ) -> Result<usize, SceneError> {
        by_name
            .get(name)
            .copied()
            .ok_or_else(|| self.err(key, format!("no material named '{name}'")))
    }

    fn object(
        &self,
        i: usize,
        o: RawObject,
        by_name: &HashMap<&str, usize>,
    ) -> Result<Object, SceneError> {
        let k = format!("objects[{i}]");
        let key = |name: &str| format!("{k}.{name}");
        let material = match &o.material {
            Some(name) => Some(self.material_index(&key("material"), name, by_name)?),
            None => None,
        };
        let center = || self.vec3(&key("center"), o.center.unwrap_or_default());
        let shape = match o.shape {
            ShapeKind::Sphere => {
                let what = "shape 'sphere'";
                self.only_keys(&k, SPHERE_KEYS, what)?;
                self.required(&k, "material", what, material)?;
                Shape::Sphere {
                    center: center()?,
                    radius: self
                        .positive(&key("radius"), self.required(&k, "radius", what, o.radius)?)?,
                    segments: self.int_in(&key("segments"), o.segments.unwrap_or(64), 3, 4096)?,
                    rings: self.int_in(&key("rings"), o.rings.unwrap_or(32), 2, 4096)?,
                }
            }
            ShapeKind::Plane => {
                let what = "shape 'plane'";
                self.only_keys(&k, PLANE_KEYS, what)?;
                self.required(&k, "material", what, material)?;
                Shape::Plane {
                    center: center()?,
                    normal: self
                        .direction(&key("normal"), self.required(&k, "normal", what, o.normal)?)?,
                    size: self.positive(&key("size"), self.required(&k, "size", what, o.size)?)?,
                    subdivisions: self.int_in(
                        &key("subdivisions"),
                        o.subdivisions.unwrap_or(1),
                        1,
                        4096,
                    )?,
                }
            }
            ShapeKind::Gltf => {
                let what = "shape 'gltf'";
                self.only_keys(&k, GLTF_KEYS, what)?;
                let path = self.path(&self.required(&k, "path", what, o.path.clone())?);
                let mut material_overrides = HashMap::new();
                for (gltf_name, scene_name) in o.material_overrides.iter().flatten() {
                    let index = self.material_index(
                        &key(&format!("material_overrides.{gltf_name}")),
                        scene_name,
                        by_name,
                    )?;
                    material_overrides.insert(gltf_name.clone(), index);
                }
                Shape::Gltf {
                    path,
                    transform: self.gltf_transform(&k, &o)?,
                    material_override: material,
                    material_overrides,
                }
            }
        };
        Ok(Object {
            name: o.name,
            shape,
            material,
        })
    }

    /// `T · Rz · Ry · Rx · S`: scale, then rotate about X, then Y, then Z (world axes), then move.
    fn gltf_transform(&self, k: &str, o: &RawObject) -> Result<Mat4, SceneError> {
        let translation = self.vec3(
            &format!("{k}.translation"),
            o.translation.unwrap_or_default(),
        )?;
        let r = self.vec3(
            &format!("{k}.rotation_deg"),
            o.rotation_deg.unwrap_or_default(),
        )?;
        let scale = match o.scale {
            None => Vec3::ONE,
            Some(RawScale::Uniform(s)) => Vec3::splat(s),
            Some(RawScale::PerAxis(s)) => Vec3::from(s),
        };
        let ok = scale.is_finite() && scale.cmpne(Vec3::ZERO).all();
        let scale = self.ensure(&format!("{k}.scale"), scale, ok, "finite and non-zero")?;
        Ok(Mat4::from_translation(translation)
            * Mat4::from_rotation_z(r.z.to_radians())
            * Mat4::from_rotation_y(r.y.to_radians())
            * Mat4::from_rotation_x(r.x.to_radians())
            * Mat4::from_scale(scale))
    }

    fn light(&self, i: usize, l: RawLight) -> Result<Light, SceneError> {
        let k = format!("lights[{i}]");
        let key = |name: &str| format!("{k}.{name}");
        let (kind, attenuation) = match l.kind {
            RawLightKind::Point => {
                let what = "kind 'point'";
                self.only_keys(&k, POINT_KEYS, what)?;
                let position = self.vec3(
                    &key("position"),
                    self.required(&k, "position", what, l.position)?,
                )?;
                let attenuation = self.colour(
                    &key("attenuation"),
                    l.attenuation.unwrap_or([1.0, 0.0, 0.0]),
                )?;
                if attenuation == Vec3::ZERO {
                    return Err(self.err(&key("attenuation"), "must not be all zero"));
                }
                (LightKind::Point { position }, attenuation)
            }
            RawLightKind::Directional => {
                let what = "kind 'directional'";
                self.only_keys(&k, DIRECTIONAL_KEYS, what)?;
                let direction = self.direction(
                    &key("direction"),
                    self.required(&k, "direction", what, l.direction)?,
                )?;
                (LightKind::Directional { direction }, Vec3::X)
            }
        };
        let color = self.colour(&key("color"), l.color.unwrap_or([1.0; 3]))?;
        let intensity = self.non_negative(&key("intensity"), l.intensity.unwrap_or(1.0))?;
        Ok(Light {
            kind,
            color: color * intensity,
            attenuation,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 256
height = 256
[probe]
path = "probe.hdr"
layout = "latlong"
intensity = 1.0
rotation_y_deg = 0.0
[[materials]]
name = "chalk"
ambient = [0.0, 0.0, 0.0]
diffuse = [0.8, 0.8, 0.8]
specular = [0.0, 0.0, 0.0]
shininess = 32.0
reflectivity = 0.0
lighting = "phong"
shading = "phong"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "chalk"
[[lights]]
kind = "point"
position = [3.0, 3.0, 3.0]
color = [1.0, 1.0, 1.0]
"#;

    const CAMERA: &str = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n";

    fn parse(text: &str) -> Result<Scene, SceneError> {
        parse_scene(text, Path::new("scenes/a.toml"))
    }

    /// Parses `text`, expects an error and checks it is one line naming the file and `line`.
    fn error(text: &str, line: usize) -> String {
        let e = parse(text).expect_err("should fail").to_string();
        assert!(!e.contains('\n'), "not one line: {e:?}");
        assert!(
            e.starts_with(&format!("scenes/a.toml:{line}: ")),
            "wrong file/line: {e}"
        );
        e
    }

    #[test]
    fn example_parses() {
        let s = parse(EXAMPLE).unwrap();
        let c = s.camera;
        assert_eq!(c.position, Vec3::new(0.0, 0.0, 4.0));
        assert_eq!(
            (c.look_at, c.up, c.fov_y_deg, c.width, c.height),
            (Vec3::ZERO, Vec3::Y, 35.0, 256, 256)
        );
        assert_eq!((c.near, c.far), (0.05, 1000.0));
        let p = s.probe.as_ref().unwrap();
        assert_eq!(
            p.source,
            ProbeSource::File(PathBuf::from("scenes/probe.hdr"))
        );
        assert_eq!(
            (
                p.layout.as_deref(),
                p.intensity,
                p.rotation_y_deg,
                p.cube_size
            ),
            (Some("latlong"), 1.0, 0.0, None)
        );
        assert_eq!(s.materials.len(), 1);
        let m = &s.materials[0];
        assert_eq!(
            (m.name.as_str(), m.diffuse, m.specular, m.shininess),
            ("chalk", Vec3::splat(0.8), Vec3::ZERO, 32.0)
        );
        assert_eq!(
            (m.lighting, m.shading, m.reflectivity),
            (LightingModel::Phong, ShadingMode::Phong, 0.0)
        );
        assert_eq!(s.objects.len(), 1);
        assert_eq!(s.objects[0].material, Some(0));
        assert_eq!(
            s.objects[0].shape,
            Shape::Sphere {
                center: Vec3::ZERO,
                radius: 1.0,
                segments: 64,
                rings: 32
            }
        );
        assert_eq!(
            s.lights,
            vec![Light {
                kind: LightKind::Point {
                    position: Vec3::splat(3.0)
                },
                color: Vec3::ONE,
                attenuation: Vec3::X
            }]
        );
        assert_eq!(s.ambient, Vec3::ONE);
        assert_eq!(
            s.render,
            RenderSettings {
                diffuse: DiffuseMethod::Sh,
                background: true
            }
        );
        assert_eq!(s.post.ev, 0.0);
        assert_eq!(s.source_hash.len(), 64);
        assert_eq!(
            s.source_hash,
            format!("{:x}", Sha256::digest(EXAMPLE.as_bytes()))
        );
    }

    #[test]
    fn defaults_and_optional_sections() {
        let text = format!(
            "{CAMERA}[probe]\ncolor = [0.5, 0.5, 0.5]\n[[materials]]\nname = \"m\"\n\
             [[objects]]\nshape = \"plane\"\nnormal = [0, 2, 0]\nsize = 3\nmaterial = \"m\"\n\
             [[objects]]\nshape = \"gltf\"\npath = \"/abs/x.glb\"\nscale = 2\nname = \"g\"\n\
             material_overrides = {{ Red = \"m\" }}\n\
             [[lights]]\nkind = \"directional\"\ndirection = [0, -3, 0]\ncolor = [1, 0.5, 0]\nintensity = 2\n\
             [ambient]\ncolor = [0.1, 0.2, 0.3]\n[render]\ndiffuse = \"none\"\nbackground = false\n[post]\nev = -1.5\n"
        );
        let s = parse(&text).unwrap();
        assert_eq!(s.camera.up, Vec3::Y);
        let p = s.probe.unwrap();
        assert_eq!(
            (p.source, p.layout, p.intensity),
            (ProbeSource::Uniform(Vec3::splat(0.5)), None, 1.0)
        );
        let m = &s.materials[0];
        assert_eq!(
            (
                m.ambient,
                m.diffuse,
                m.specular,
                m.shininess,
                m.reflectivity
            ),
            (Vec3::ZERO, Vec3::splat(0.8), Vec3::ZERO, 32.0, 0.0)
        );
        assert_eq!(
            (m.lighting, m.shading),
            (LightingModel::Phong, ShadingMode::Phong)
        );
        assert_eq!(
            s.objects[0].shape,
            Shape::Plane {
                center: Vec3::ZERO,
                normal: Vec3::Y,
                size: 3.0,
                subdivisions: 1
            }
        );
        let Shape::Gltf {
            path,
            transform,
            material_override,
            material_overrides,
        } = &s.objects[1].shape
        else {
            panic!()
        };
        assert_eq!(path, Path::new("/abs/x.glb"));
        assert_eq!(*transform, Mat4::from_scale(Vec3::splat(2.0)));
        assert_eq!((*material_override, s.objects[1].material), (None, None));
        assert_eq!(material_overrides.get("Red"), Some(&0));
        assert_eq!(s.objects[1].name.as_deref(), Some("g"));
        let l = s.lights[0];
        assert_eq!(
            l.kind,
            LightKind::Directional {
                direction: -Vec3::Y
            }
        );
        assert_eq!(l.color, Vec3::new(2.0, 1.0, 0.0));
        assert_eq!(s.ambient, Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(
            s.render,
            RenderSettings {
                diffuse: DiffuseMethod::None,
                background: false
            }
        );
        assert_eq!(s.post.ev, -1.5);
    }

    #[test]
    fn minimal_scene_has_no_probe() {
        let s = parse(CAMERA).unwrap();
        assert!(
            s.probe.is_none()
                && s.objects.is_empty()
                && s.materials.is_empty()
                && s.lights.is_empty()
        );
    }

    #[test]
    fn faces_probe_and_gltf_transform() {
        let text = format!(
            "{CAMERA}[probe]\nfaces = [\"px.hdr\",\"nx.hdr\",\"py.hdr\",\"ny.hdr\",\"pz.hdr\",\"nz.hdr\"]\ncube_size = 256\n\
             [[objects]]\nshape = \"gltf\"\npath = \"m/x.glb\"\ntranslation = [1, 2, 3]\nrotation_deg = [0, 90, 0]\nscale = [2, 2, 2]\n"
        );
        let s = parse(&text).unwrap();
        let p = s.probe.unwrap();
        let ProbeSource::Faces(faces) = &p.source else {
            panic!("{:?}", p.source)
        };
        assert_eq!(faces[0], PathBuf::from("scenes/px.hdr"));
        assert_eq!(faces[5], PathBuf::from("scenes/nz.hdr"));
        assert_eq!(
            (p.layout.as_deref(), p.cube_size),
            (Some("faces"), Some(256))
        );
        let Shape::Gltf {
            path, transform, ..
        } = &s.objects[0].shape
        else {
            panic!()
        };
        assert_eq!(path, &PathBuf::from("scenes/m/x.glb"));
        // Scale 2, then +90° about Y takes +X to −Z, then translate.
        let p = transform.transform_point3(Vec3::X);
        assert!((p - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-5, "{p}");
    }

    #[test]
    fn unknown_key_names_line_key_and_expected() {
        let text = format!(
            "{EXAMPLE}[[objects]]\nshape = \"sphere\"\nradus = 1.0\nmaterial = \"chalk\"\n"
        );
        let line = text.lines().position(|l| l.starts_with("radus")).unwrap() + 1;
        let e = error(&text, line);
        assert!(
            e.contains(
                "objects[1]: unknown key 'radus' (expected one of: shape, name, center, radius"
            ),
            "{e}"
        );

        let e = error(&format!("{CAMERA}colour = 1\n"), 7);
        assert!(e.contains("camera: unknown key 'colour'"), "{e}");
        let e = error(&format!("{CAMERA}[extra]\n"), 7);
        assert!(e.contains("unknown key 'extra'"), "{e}");
    }

    #[test]
    fn key_that_belongs_to_another_shape() {
        let e = error(
            &EXAMPLE.replace("radius = 1.0\n", "radius = 1.0\nnormal = [0, 1, 0]\n"),
            27,
        );
        assert!(
            e.contains("objects[0]: key 'normal' does not apply to shape 'sphere'"),
            "{e}"
        );
        let e = error(&format!("{EXAMPLE}direction = [0, 1, 0]\n"), 32);
        assert!(
            e.contains("lights[0]: key 'direction' does not apply to kind 'point'"),
            "{e}"
        );
    }

    #[test]
    fn wrong_type() {
        let e = error(&EXAMPLE.replace("radius = 1.0", "radius = \"big\""), 26);
        assert!(
            e.contains("objects[0].radius: invalid type: string \"big\""),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("width = 256", "width = 256.5"), 7);
        assert!(e.contains("camera.width: invalid type: floating point '256.5', expected a non-negative integer"), "{e}");
        let e = error("camera = 3\n", 1);
        assert!(
            e.ends_with("camera: invalid type: integer '3', expected a table"),
            "{e}"
        );
        let e = error(
            &EXAMPLE.replace("position = [0.0, 0.0, 4.0]", "position = [0.0, 4.0]"),
            3,
        );
        assert!(e.contains("camera.position: invalid length 2"), "{e}");
        let e = error(
            &format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = \"x\"\n"),
            10,
        );
        assert!(
            e.contains("objects[0].scale: expected a number or an array of 3 numbers"),
            "{e}"
        );
    }

    #[test]
    fn missing_camera_and_missing_keys() {
        let e = error("[probe]\ncolor = [1, 1, 1]\n", 1);
        assert!(e.contains("missing key 'camera'"), "{e}");
        let e = error("\n[camera]\nposition = [0, 0, 1]\n", 2);
        assert!(e.contains("camera: missing key 'look_at'"), "{e}");
        let e = error(&EXAMPLE.replace("radius = 1.0\n", ""), 23);
        assert!(
            e.contains("objects[0]: missing key 'radius' (required for shape 'sphere')"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("material = \"chalk\"\n", ""), 23);
        assert!(e.contains("objects[0]: missing key 'material'"), "{e}");
        let e = error(
            &EXAMPLE
                .replace("name = \"chalk\"\n", "")
                .replace("material = \"chalk\"\n", ""),
            14,
        );
        assert!(e.contains("materials[0]: missing key 'name'"), "{e}");
    }

    #[test]
    fn out_of_range_values() {
        let e = error(&EXAMPLE.replace("radius = 1.0", "radius = -2"), 26);
        assert!(e.ends_with("objects[0].radius: must be > 0, got -2"), "{e}");
        let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = -3"), 19);
        assert!(
            e.ends_with("materials[0].shininess: must be > 0, got -3"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = 0"), 19);
        assert!(
            e.contains("materials[0].shininess: must be > 0, got 0"),
            "{e}"
        );
        let e = error(
            &EXAMPLE.replace("reflectivity = 0.0", "reflectivity = 1.5"),
            20,
        );
        assert!(
            e.contains("materials[0].reflectivity: must be in [0, 1], got 1.5"),
            "{e}"
        );
        let e = error(
            &EXAMPLE.replace("diffuse = [0.8, 0.8, 0.8]", "diffuse = [0.8, nan, 0.8]"),
            17,
        );
        assert!(
            e.contains("materials[0].diffuse: must be non-negative and finite"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("intensity = 1.0", "intensity = -1.0"), 12);
        assert!(e.contains("probe.intensity: must be >= 0"), "{e}");
        let e = error(
            &format!("{CAMERA}[probe]\ncolor = [1, 1, 1]\ncube_size = 100\n"),
            9,
        );
        assert!(e.contains("probe.cube_size: must be a power of two"), "{e}");
        let e = error(&EXAMPLE.replace("fov_y_deg = 35.0", "fov_y_deg = 180"), 6);
        assert!(e.contains("camera.fov_y_deg"), "{e}");
        let e = error(
            &EXAMPLE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 1.0]"),
            5,
        );
        assert!(e.contains("camera.up: must not be parallel"), "{e}");
        let e = error(
            &format!(
                "{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = [1, 0, 1]\n"
            ),
            10,
        );
        assert!(
            e.contains("objects[0].scale: must be finite and non-zero"),
            "{e}"
        );
    }

    #[test]
    fn dangling_and_duplicate_materials() {
        let e = error(
            &EXAMPLE.replace("material = \"chalk\"", "material = \"chlk\""),
            27,
        );
        assert!(
            e.ends_with("objects[0].material: no material named 'chlk'"),
            "{e}"
        );
        let e = error(&format!("{EXAMPLE}[[materials]]\nname = \"chalk\"\n"), 33);
        assert!(
            e.contains(
                "materials[1].name: duplicate material name 'chalk' (first defined on line 15)"
            ),
            "{e}"
        );
        let text = format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nmaterial_overrides = {{ Red = \"nope\" }}\n");
        let e = error(&text, 10);
        assert!(
            e.contains("objects[0].material_overrides.Red: no material named 'nope'"),
            "{e}"
        );
    }

    #[test]
    fn probe_sources_are_exclusive() {
        let e = error(
            &EXAMPLE.replace(
                "layout = \"latlong\"",
                "faces = [\"a\", \"b\", \"c\", \"d\", \"e\", \"f\"]",
            ),
            11,
        );
        assert!(
            e.contains(
                "probe.faces: needs exactly one of path, faces or color, got path and faces"
            ),
            "{e}"
        );
        let e = error(&format!("{CAMERA}[probe]\nintensity = 2\n"), 7);
        assert!(
            e.contains("probe: needs one of path, faces or color"),
            "{e}"
        );
        let e = error(&format!("{CAMERA}[probe]\nfaces = [\"a\", \"b\"]\n"), 8);
        assert!(e.contains("probe.faces: must list 6 files"), "{e}");
        let e = error(
            &format!("{CAMERA}[probe]\npath = \"a.hdr\"\nlayout = \"faces\"\n"),
            9,
        );
        assert!(e.contains("probe.layout"), "{e}");
    }

    #[test]
    fn bad_enum_values() {
        let e = error(
            &EXAMPLE.replace("lighting = \"phong\"", "lighting = \"phongg\""),
            21,
        );
        assert!(e.contains("materials[0].lighting: unknown value 'phongg' (expected one of: lambert, phong, blinn-phong)"), "{e}");
        let e = error(
            &EXAMPLE.replace("shape = \"sphere\"", "shape = \"cube\""),
            24,
        );
        assert!(e.contains("objects[0].shape: unknown value 'cube'"), "{e}");
        let e = error(
            &EXAMPLE.replace("layout = \"latlong\"", "layout = \"mercator\""),
            11,
        );
        assert!(
            e.contains("probe.layout: unknown value 'mercator' (expected one of: latlong, angular"),
            "{e}"
        );
        let e = error(&format!("{CAMERA}[render]\ndiffuse = \"ibl\"\n"), 8);
        assert!(e.contains("render.diffuse: unknown value 'ibl'"), "{e}");
    }

    #[test]
    fn syntax_errors_are_one_line() {
        let e = error(&format!("{CAMERA}fov = \n"), 7);
        assert!(e.len() < 200, "{e}");
        let e = error(&format!("{CAMERA}[camera]\n"), 7);
        assert!(e.contains("duplicate key 'camera'"), "{e}");
    }

    #[test]
    fn inline_tables_are_located_too() {
        let text = "camera = { position = [0, 0, 4], look_at = [0, 0, 0], fov_y_deg = 35, width = 8, height = 8, zoom = 2 }\n";
        let e = error(text, 1);
        assert!(e.contains("camera: unknown key 'zoom'"), "{e}");
    }

    #[test]
    fn missing_file() {
        let e = load_scene(Path::new("/nonexistent/dir/a.toml")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/dir/a.toml: no such file");
    }
}
