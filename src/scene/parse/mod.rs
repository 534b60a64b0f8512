//! TOML scene file → [`Scene`].
//!
//! Two passes over the text:
//! 1. serde into the `Raw*` structs (`raw`) (`deny_unknown_fields` everywhere) checks keys and
//!    types;
//! 2. [`Checker`] checks values and cross references and builds the public types.
//!
//! Both passes report through a [`Locator`] (`locate`), which holds toml's span-carrying document tree
//! (`DeTable`): a serde error's byte span is mapped to the dotted key path it falls in, and a
//! validation error's key path is mapped back to its line. So every message reads
//! `file:line: key.path: what is wrong`.

use std::collections::HashMap;
use std::fmt::Display;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use sha2::{Digest, Sha256};
use toml::de::{DeTable, DeValue};

mod locate;
mod raw;

use super::schema::{self, Key, Kind, Need, Table, Value, UPDATE_RULE};
use super::*;
use crate::limits;
use locate::*;
use raw::*;

/// Reads and parses a scene file.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let bytes = crate::files::read_regular(path, limits::MAX_TEXT_BYTES).map_err(|e| io_error(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| SceneError::Io { path: path.into(), message: "not valid UTF-8".into() })?;
    parse_scene(&text, path)
}

/// Parses scene text; `path` names the file in messages and anchors relative paths.
pub fn parse_scene(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let doc = DeTable::parse(text).map_err(|e| syntax_error(path, text, &e))?;
    let loc = Locator { path, text, root: DeValue::Table(doc.into_inner()) };
    let raw: RawScene = toml::from_str(text).map_err(|e| loc.serde_error(&e))?;
    let dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let checker = Checker { loc, dir };
    checker.scene(raw, path, text)
}

/// Reads a scene file and applies `TABLE.KEY=VALUE` overrides (`render.msaa=1`,
/// `post.bloom=false`; VALUE is TOML, a bare word is taken as a string) before parsing, so
/// they are checked like the file's own keys. For benchmarks and scripts: `ibl bench --set`.
pub fn load_scene_with(path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    if sets.is_empty() {
        return load_scene(path);
    }
    let bytes = crate::files::read_regular(path, limits::MAX_TEXT_BYTES).map_err(|e| io_error(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| SceneError::Io { path: path.into(), message: "not valid UTF-8".into() })?;
    parse_scene_with(&text, path, sets)
}

/// [`parse_scene`] of `text` (read from, or standing for, `path`: relative paths in it are
/// relative to its folder) with the overrides of [`load_scene_with`] applied first.
pub fn parse_scene_with(text: &str, path: &Path, sets: &[String]) -> Result<Scene, SceneError> {
    if sets.is_empty() {
        return parse_scene(text, path);
    }
    let bad = |message: String| SceneError::Io { path: path.into(), message };
    let mut doc: toml::Table = toml::from_str(text).map_err(|e| syntax_error(path, text, &e))?;
    for set in sets {
        let (key, value) = set.split_once('=').ok_or_else(|| bad(format!("--set {set}: expected TABLE.KEY=VALUE")))?;
        let (table, key) = key
            .trim()
            .split_once('.')
            .ok_or_else(|| bad(format!("--set {set}: expected TABLE.KEY=VALUE (e.g. render.msaa=1)")))?;
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.trim().to_string()));
        // `objects[2].exact`: an element of an array of tables
        let entry = match table.strip_suffix(']').and_then(|t| t.split_once('[')) {
            Some((array, index)) => {
                let i: usize = index.parse().map_err(|_| bad(format!("--set {set}: bad index '{index}'")))?;
                doc.get_mut(array)
                    .and_then(|a| a.as_array_mut())
                    .and_then(|a| a.get_mut(i))
                    .ok_or_else(|| bad(format!("--set {set}: the scene has no {array}[{i}]")))?
            }
            None => doc.entry(table.to_string()).or_insert_with(|| toml::Value::Table(Default::default())),
        };
        let toml::Value::Table(t) = entry else {
            return Err(bad(format!("--set {set}: '{table}' is not a table")));
        };
        t.insert(key.to_string(), value);
    }
    let text = toml::to_string(&doc).map_err(|e| bad(format!("--set: {e}")))?;
    parse_scene(&text, path)
}

pub(crate) fn io_error(path: &Path, e: std::io::Error) -> SceneError {
    if e.kind() == std::io::ErrorKind::NotFound {
        SceneError::NotFound { path: path.into() }
    } else {
        SceneError::Io { path: path.into(), message: e.to_string() }
    }
}

// ---------------------------------------------------------------------------------------------
// Pass 2: values.

struct Checker<'a> {
    loc: Locator<'a>,
    /// The scene file's folder; relative paths are joined onto it.
    dir: PathBuf,
}

/// A table being checked: its schema, where it is in the file and, for tables with a selector,
/// the selector's value (which picks the keys that apply).
struct At {
    spec: &'static Table,
    /// Dotted path in the file: `post`, `objects[2]`, `objects[2].animation`.
    path: String,
    /// `sphere` for `shape = "sphere"`.
    kind: Option<&'static str>,
}

impl At {
    fn new(table: &str, path: impl Into<String>) -> At {
        At { spec: schema::table(table), path: path.into(), kind: None }
    }

    fn of_kind(mut self, kind: &'static str) -> At {
        self.kind = Some(kind);
        self
    }

    fn key(&self, name: &str) -> String {
        format!("{}.{name}", self.path)
    }

    fn spec(&self, name: &str) -> &'static Key {
        schema::spec(self.spec.name, name)
    }

    /// "shape 'sphere'" in messages.
    fn what(&self) -> String {
        match (self.spec.selector, self.kind) {
            (Some(selector), Some(kind)) => format!("{selector} '{kind}'"),
            _ => format!("[{}]", self.spec.name),
        }
    }
}

/// The rule of an integer key, as messages say it.
fn int_rule(kind: Kind) -> String {
    match kind {
        Kind::Int { min, max } => format!("in {min}..={max}"),
        Kind::IntOf(values) => {
            let v: Vec<String> = values.iter().map(|v| v.to_string()).collect();
            match v.split_last() {
                Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
                _ => v.join(""),
            }
        }
        Kind::PowerOfTwo { min, max } => format!("a power of two in {min}..={max}"),
        _ => String::new(),
    }
}

fn int_ok(kind: Kind, v: i64) -> bool {
    match kind {
        Kind::Int { min, max } => (min..=max).contains(&v),
        Kind::IntOf(values) => values.contains(&v),
        Kind::PowerOfTwo { min, max } => v > 0 && (v as u64).is_power_of_two() && (min..=max).contains(&v),
        _ => false,
    }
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

    /// The value given, else the schema's default; `None` for an optional key left out; an error
    /// for a required one.
    fn given_or<T>(
        &self,
        at: &At,
        name: &str,
        v: Option<T>,
        default: impl Fn(Value) -> Option<T>,
    ) -> Result<Option<T>, SceneError> {
        if v.is_some() {
            return Ok(v);
        }
        let spec = at.spec(name);
        match spec.need {
            Need::Default(d) => Ok(default(d)),
            Need::Required => Err(self.missing(at, name)),
            Need::RequiredFor(kinds) if at.kind.is_some_and(|k| kinds.contains(&k)) => Err(self.missing(at, name)),
            _ => Ok(None),
        }
    }

    fn missing(&self, at: &At, name: &str) -> SceneError {
        self.err(&at.path, format!("missing key '{name}' (required for {})", at.what()))
    }

    /// A number key: the value or its default, checked against the schema's range.
    fn float(&self, at: &At, name: &str, v: Option<f32>) -> Result<f32, SceneError> {
        self.real(at, name, v, |x| x as f32)?.ok_or_else(|| self.missing(at, name))
    }

    /// [`float`](Self::float) for the keys kept in f64.
    fn float64(&self, at: &At, name: &str, v: Option<f64>) -> Result<f64, SceneError> {
        self.real(at, name, v, |x| x)?.ok_or_else(|| self.missing(at, name))
    }

    fn real<T: Copy + Display + Into<f64>>(
        &self,
        at: &At,
        name: &str,
        v: Option<T>,
        from_default: fn(f64) -> T,
    ) -> Result<Option<T>, SceneError> {
        let Kind::Float(range) = at.spec(name).kind else { unreachable!("{}.{name} is not a number", at.spec.name) };
        let v = self.given_or(at, name, v, |d| match d {
            Value::Float(x) => Some(from_default(x)),
            _ => None,
        })?;
        v.map(|v| self.ensure(&at.key(name), v, range.contains(v.into()), &range.rule())).transpose()
    }

    /// An integer key (a range, a set or powers of two).
    fn uint(&self, at: &At, name: &str, v: Option<u32>) -> Result<u32, SceneError> {
        let v = self.uint_opt(at, name, v)?;
        v.ok_or_else(|| self.missing(at, name))
    }

    fn uint_opt(&self, at: &At, name: &str, v: Option<u32>) -> Result<Option<u32>, SceneError> {
        let kind = at.spec(name).kind;
        let v = self.given_or(at, name, v, |d| match d {
            Value::Int(x) => Some(x as u32),
            _ => None,
        })?;
        v.map(|v| self.ensure(&at.key(name), v, int_ok(kind, v as i64), &int_rule(kind))).transpose()
    }

    fn boolean(&self, at: &At, name: &str, v: Option<bool>) -> Result<bool, SceneError> {
        let v = self.given_or(at, name, v, |d| match d {
            Value::Bool(b) => Some(b),
            _ => None,
        })?;
        v.ok_or_else(|| self.missing(at, name))
    }

    /// A named value (serde already refused unknown names): the value or the schema's default.
    fn choice<T>(&self, at: &At, name: &str, v: Option<T>, from_name: fn(&str) -> Option<T>) -> Result<T, SceneError> {
        let v = self.given_or(at, name, v, |d| match d {
            Value::Str(s) => from_name(s),
            _ => None,
        })?;
        v.ok_or_else(|| self.missing(at, name))
    }

    /// A vector key: `Vec3` finite, `Color` also ≥ 0, `Direction` also non-zero (normalised).
    fn vec3(&self, at: &At, name: &str, v: Option<V3>) -> Result<Vec3, SceneError> {
        let kind = at.spec(name).kind;
        let v = self.given_or(at, name, v, |d| match d {
            Value::Vec3(x) => Some(x.map(|c| c as f32)),
            _ => None,
        })?;
        let v = Vec3::from(v.ok_or_else(|| self.missing(at, name))?);
        let key = at.key(name);
        match kind {
            Kind::Color => self.ensure(&key, v, v.is_finite() && v.min_element() >= 0.0, "non-negative and finite"),
            Kind::Direction => {
                let v = self.ensure(&key, v, v.is_finite(), "finite")?;
                // a vector that is already unit length (to rounding) is kept bit for bit, so
                // that a scene written back by `to_toml` parses to the same directions
                if (v.length_squared() - 1.0).abs() <= 4.0 * f32::EPSILON {
                    return Ok(v);
                }
                v.try_normalize().ok_or_else(|| self.err(&key, "must be non-zero"))
            }
            _ => self.ensure(&key, v, v.is_finite(), "finite"),
        }
    }

    /// A text key (`Kind::Text`): absent, or not empty.
    fn text(&self, at: &At, name: &str, v: Option<String>) -> Result<Option<String>, SceneError> {
        match v {
            Some(t) if t.is_empty() => Err(self.err(&at.key(name), "must not be empty")),
            v => Ok(v),
        }
    }

    /// A key the schema requires here (`path` of a glTF object).
    fn need<T>(&self, at: &At, name: &str, v: Option<T>) -> Result<T, SceneError> {
        self.given_or(at, name, v, |_| None)?.ok_or_else(|| self.missing(at, name))
    }

    /// An error if the schema requires `name` here and it is not `given`.
    fn required_here(&self, at: &At, name: &str, given: bool) -> Result<(), SceneError> {
        self.given_or(at, name, given.then_some(()), |_| None).map(|_| ())
    }

    /// serde accepted the union of all kinds' keys; refuse the ones `at.kind` has no use for.
    fn only_keys(&self, at: &At) -> Result<(), SceneError> {
        let allowed = at.spec.keys_for(at.kind);
        if let (DeValue::Table(t), _, true) = self.loc.walk(&at.path) {
            if let Some(k) = t.keys().find(|k| !allowed.contains(&k.get_ref().as_ref())) {
                let message = format!(
                    "key '{}' does not apply to {} (expected one of: {})",
                    k.get_ref(),
                    at.what(),
                    allowed.join(", ")
                );
                return Err(self.loc.at(k.span().start, &at.path, message));
            }
        }
        Ok(())
    }

    /// A path key's file, relative to the scene's folder: refused here when it is empty, a
    /// directory or not a regular file (a pipe or device would be read forever), or too big
    /// (`limits`); a missing file is reported by its reader.
    fn path(&self, key: &str, p: &str) -> Result<PathBuf, SceneError> {
        let full = self.dir.join(p);
        let problem = if p.is_empty() {
            Some("empty path".to_string())
        } else {
            crate::files::regular_file_problem(&full, limits::MAX_FILE_BYTES)
        };
        match problem {
            Some(problem) => Err(self.err(key, format!("'{p}' {problem}").replace("'' empty path", "empty path"))),
            None => Ok(full),
        }
    }

    /// A path key naming a folder (`probe.prefiltered`).
    fn folder(&self, key: &str, p: &str) -> Result<PathBuf, SceneError> {
        if p.is_empty() {
            return Err(self.err(key, "empty path"));
        }
        Ok(self.dir.join(p))
    }

    fn post(&self, p: RawPost) -> Result<PostSettings, SceneError> {
        let at = At::new("post", "post");
        let bloom_levels = self.uint(&at, "bloom_levels", p.bloom_levels)?;
        let bloom_weights = match p.bloom_weights {
            Some(w) => {
                if w.len() != bloom_levels as usize {
                    let message = format!("must list bloom_levels = {bloom_levels} weights, got {}", w.len());
                    return Err(self.err("post.bloom_weights", message));
                }
                if w.iter().any(|x| !x.is_finite() || *x < 0.0) || w.iter().sum::<f32>() <= 0.0 {
                    return Err(self.err("post.bloom_weights", "must be non-negative, finite and not all zero"));
                }
                w
            }
            None => vec![1.0; bloom_levels as usize],
        };
        Ok(PostSettings {
            exposure: self.choice(&at, "exposure", p.exposure, ExposureMode::from_file_name)?,
            ev: self.float(&at, "ev", p.ev)?,
            key: self.float(&at, "key", p.key)?,
            adapt_speed: self.float(&at, "adapt_speed", p.adapt_speed)?,
            tonemap: self.choice(&at, "tonemap", p.tonemap, ToneMapper::from_file_name)?,
            white_point: self.float(&at, "white_point", p.white_point)?,
            bloom: self.boolean(&at, "bloom", p.bloom)?,
            bloom_threshold: self.float(&at, "bloom_threshold", p.bloom_threshold)?,
            bloom_knee: self.float(&at, "bloom_knee", p.bloom_knee)?,
            bloom_strength: self.float(&at, "bloom_strength", p.bloom_strength)?,
            bloom_levels,
            bloom_start_level: self.uint(&at, "bloom_start_level", p.bloom_start_level)?,
            bloom_radius: self.float(&at, "bloom_radius", p.bloom_radius)?,
            bloom_weights,
            bloom_mode: self.choice(&at, "bloom_mode", p.bloom_mode, BloomMode::from_file_name)?,
            vignette: self.float(&at, "vignette", p.vignette)?,
            vignette_image: p.vignette_image.as_deref().map(|f| self.path("post.vignette_image", f)).transpose()?,
        })
    }

    fn render(&self, r: RawRender) -> Result<RenderSettings, SceneError> {
        let at = At::new("render", "render");
        Ok(RenderSettings {
            diffuse: self.choice(&at, "diffuse", r.diffuse, DiffuseMethod::from_file_name)?,
            background: self.boolean(&at, "background", r.background)?,
            msaa: self.uint(&at, "msaa", r.msaa)?,
            supersample: self.uint(&at, "supersample", r.supersample)?,
            resolve: self.choice(&at, "resolve", r.resolve, ResolveFilter::from_file_name)?,
            anisotropy: self.uint(&at, "anisotropy", r.anisotropy)?,
            reflection_taps: self.uint(&at, "reflection_taps", r.reflection_taps)?,
            specular_samples: self.uint(&at, "specular_samples", r.specular_samples)?,
            rim_samples: self.uint(&at, "rim_samples", r.rim_samples)?,
            parallax_steps: self.uint(&at, "parallax_steps", r.parallax_steps)?,
            sphere_coverage: self.boolean(&at, "sphere_coverage", r.sphere_coverage)?,
            edge_aa: self.boolean(&at, "edge_aa", r.edge_aa)?,
            mesh_coverage: self.boolean(&at, "mesh_coverage", r.mesh_coverage)?,
            dominant_light: self.boolean(&at, "dominant_light", r.dominant_light)?,
            resolution_scale: self.float(&at, "resolution_scale", r.resolution_scale)?,
            quality: self.choice(&at, "quality", r.quality, Quality::from_file_name)?,
            error_budget: self.float64(&at, "error_budget", r.error_budget)?,
            explicit: ExplicitKeys {
                msaa: r.msaa.is_some(),
                supersample: r.supersample.is_some(),
                reflection_taps: r.reflection_taps.is_some(),
                resolution_scale: r.resolution_scale.is_some(),
                local_light: r.local_light.is_some(),
                diffuse: r.diffuse.is_some(),
                edge_aa: r.edge_aa.is_some(),
                mesh_coverage: r.mesh_coverage.is_some(),
                ..Default::default()
            },
            occlusion: self.choice(&at, "occlusion", r.occlusion, OcclusionMode::from_file_name)?,
            occlusion_samples: self.uint(&at, "occlusion_samples", r.occlusion_samples)?,
            occlusion_grid: self.uint(&at, "occlusion_grid", r.occlusion_grid)?,
            local_light: self.boolean(&at, "local_light", r.local_light)?,
        })
    }

    fn scene(&self, raw: RawScene, path: &Path, text: &str) -> Result<Scene, SceneError> {
        let camera = self.camera(raw.camera.unwrap_or_default())?;
        let probe = raw.probe.map(|p| self.probe(p)).transpose()?;
        let ambient = self.vec3(&At::new("ambient", "ambient"), "color", raw.ambient.unwrap_or_default().color)?;
        let materials = raw
            .materials
            .into_iter()
            .enumerate()
            .map(|(i, m)| self.material(i, m))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let mut by_name = HashMap::new();
        for (i, m) in materials.iter().enumerate() {
            if let Some(first) = by_name.insert(m.name.as_str(), i) {
                let first_line = line_of(self.loc.text, self.loc.walk(&format!("materials[{first}].name")).1.start);
                let message = format!("duplicate material name '{}' (first defined on line {first_line})", m.name);
                return Err(self.err(&format!("materials[{i}].name"), message));
            }
        }
        let exact_set = raw.objects.iter().any(|o| o.exact.is_some());
        let capture_set = raw.objects.iter().any(|o| o.capture_resolution.is_some());
        if raw.objects.len() > limits::MAX_OBJECTS {
            let message = format!(
                "{} objects, over the limit of {} (docs/reliability.md)",
                raw.objects.len(),
                limits::MAX_OBJECTS
            );
            return Err(self.err("objects", message));
        }
        if raw.capture_points.len() > limits::MAX_CAPTURE_POINTS {
            let (n, max) = (raw.capture_points.len(), limits::MAX_CAPTURE_POINTS);
            return Err(self
                .err("capture_points", format!("{n} capture points, over the limit of {max} (docs/reliability.md)")));
        }
        let objects = raw
            .objects
            .into_iter()
            .enumerate()
            .map(|(i, o)| self.object(i, o, &by_name))
            .collect::<Result<Vec<_>, SceneError>>()?;
        // the tessellated shapes' triangles, before any is built (glTF files are counted by the
        // importer, against what is left)
        let mut triangles = 0u64;
        for (i, o) in objects.iter().enumerate() {
            triangles += match o.shape {
                Shape::Sphere { segments, rings, .. } => limits::sphere_triangles(segments, rings),
                Shape::Plane { subdivisions, .. } => limits::plane_triangles(subdivisions),
                _ => 0,
            };
            if triangles > limits::MAX_SCENE_TRIANGLES {
                let message = format!(
                    "the scene's shapes reach {triangles} triangles here, over the limit of {} (docs/reliability.md)",
                    limits::MAX_SCENE_TRIANGLES
                );
                return Err(self.err(&format!("objects[{i}]"), message));
            }
        }
        let lights = raw
            .lights
            .into_iter()
            .enumerate()
            .map(|(i, l)| self.light(i, l))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let mut render = self.render(raw.render.unwrap_or_default())?;
        if render.supersample > 1 && render.resolution_scale < 1.0 {
            return Err(self.err("render.resolution_scale", "must be 1 with render.supersample > 1"));
        }
        render.explicit.exact = exact_set;
        render.explicit.capture_resolution = capture_set;
        render.explicit.cube_size = probe.as_ref().is_some_and(|p| p.cube_size.is_some());
        let post = self.post(raw.post.unwrap_or_default())?;
        let capture_points = raw
            .capture_points
            .into_iter()
            .enumerate()
            .map(|(i, p)| self.capture_point(i, p))
            .collect::<Result<Vec<_>, SceneError>>()?;
        let fps = self.float(&At::new("scene_animation", "animation"), "fps", raw.animation.unwrap_or_default().fps)?;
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
            post,
            capture_points,
            fps,
            origin: Vec3::ZERO,
        })
    }

    fn camera(&self, c: RawCamera) -> Result<Camera, SceneError> {
        let at = At::new("camera", "camera");
        let gltf = self.text(&at, "gltf", c.gltf)?;
        let kind = match (&gltf, c.position.is_some(), c.look_at.is_some()) {
            (Some(name), false, false) => CameraKind::Gltf(name.clone()),
            (Some(_), ..) => {
                let key = if c.position.is_some() { "camera.position" } else { "camera.look_at" };
                return Err(self.err(key, "does not go with camera.gltf (the glTF camera places the view)"));
            }
            (None, true, true) => CameraKind::Table,
            (None, false, false) => CameraKind::Framed,
            (None, given, _) => {
                let (key, other) = if given { ("camera", "look_at") } else { ("camera", "position") };
                return Err(self.err(
                    key,
                    format!(
                        "missing key '{other}' (position and look_at go together; without both the scene is framed)"
                    ),
                ));
            }
        };
        if gltf.is_some() {
            for (key, set) in [("up", c.up.is_some()), ("fov_y_deg", c.fov_y_deg.is_some())] {
                if set {
                    return Err(
                        self.err(&format!("camera.{key}"), "does not go with camera.gltf (the glTF camera sets it)")
                    );
                }
            }
        }
        let position = c.position.map(|p| self.vec3(&at, "position", Some(p))).transpose()?.unwrap_or(Vec3::Z);
        let look_at = c.look_at.map(|p| self.vec3(&at, "look_at", Some(p))).transpose()?.unwrap_or(Vec3::ZERO);
        let up = self.vec3(&at, "up", c.up)?;
        let Some(forward) = (look_at - position).try_normalize() else {
            return Err(self.err("camera.look_at", "must differ from camera.position"));
        };
        // look_at_rh needs a basis: up may not be (anti)parallel to the view direction.
        if up.cross(forward).length() < 1e-4 {
            return Err(self.err("camera.up", "must not be parallel to the view direction"));
        }
        let fov_y_deg = self.float(&at, "fov_y_deg", c.fov_y_deg)?;
        let width = self.uint(&at, "width", c.width)?;
        let height = self.uint_opt(&at, "height", c.height)?.unwrap_or(schema::DEFAULT_HEIGHT);
        let near = self.real(&at, "near", c.near, |x| x as f32)?;
        let far = self.real(&at, "far", c.far, |x| x as f32)?;
        // a camera placed by its keys keeps every value; the others are fitted where not given
        let placed = kind == CameraKind::Table;
        let source = CameraSource {
            kind,
            near_set: placed || near.is_some(),
            far_set: placed || far.is_some(),
            height_set: placed || c.height.is_some(),
        };
        let (near, far) = (near.unwrap_or(schema::DEFAULT_NEAR), far.unwrap_or(schema::DEFAULT_FAR));
        let far = self.ensure("camera.far", far, far > near, &format!("> near ({near})"))?;
        Ok(Camera { position, look_at, up, fov_y_deg, ortho_half_height: None, width, height, near, far, source })
    }

    fn probe(&self, p: RawProbe) -> Result<ProbeDesc, SceneError> {
        let at = At::new("probe", "probe");
        let set = [p.path.is_some(), p.faces.is_some(), p.color.is_some()];
        let given: Vec<&str> = schema::PROBE_SOURCES.iter().zip(set).filter_map(|(k, s)| s.then_some(*k)).collect();
        if given.len() != 1 {
            let one_of = match schema::PROBE_SOURCES.split_last() {
                Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
                None => String::new(),
            };
            let message = if given.is_empty() {
                format!("needs one of {one_of}")
            } else {
                format!("needs exactly one of {one_of}, got {}", given.join(" and "))
            };
            let key = if given.len() > 1 { format!("probe.{}", given[1]) } else { "probe".to_string() };
            return Err(self.err(&key, message));
        }
        if let Some(layout) = &p.layout {
            let Kind::Choice(layouts) = at.spec("layout").kind else { unreachable!() };
            if !layouts.contains(&layout.as_str()) {
                let message = format!("unknown value '{layout}' (expected one of: {})", layouts.join(", "));
                return Err(self.err("probe.layout", message));
            }
        }
        let layout = p.layout.as_deref();
        let (source, layout) = if let Some(path) = &p.path {
            if layout == Some("faces") {
                return Err(self.err("probe.layout", "'faces' needs faces = [six files] instead of path"));
            }
            (ProbeSource::File(self.path("probe.path", path)?), p.layout.clone())
        } else if let Some(faces) = &p.faces {
            if layout.is_some_and(|l| l != "faces") {
                return Err(self.err("probe.layout", "must be 'faces' (or absent) with faces = [...]"));
            }
            let Ok(faces) = <[String; 6]>::try_from(faces.clone()) else {
                let message = format!("must list 6 files (+X, -X, +Y, -Y, +Z, -Z), got {}", faces.len());
                return Err(self.err("probe.faces", message));
            };
            let faces = faces.map(|f| self.path("probe.faces", &f));
            let faces: [PathBuf; 6] = faces.into_iter().collect::<Result<Vec<_>, _>>()?.try_into().expect("six faces");
            (ProbeSource::Faces(faces), Some("faces".to_string()))
        } else {
            if layout.is_some() {
                return Err(self.err("probe.layout", "has no meaning for a uniform color probe"));
            }
            (ProbeSource::Uniform(self.vec3(&at, "color", p.color)?), None)
        };
        Ok(ProbeDesc {
            source,
            layout,
            intensity: self.float(&at, "intensity", p.intensity)?,
            rotation_y_deg: self.float(&at, "rotation_y_deg", p.rotation_y_deg)?,
            cube_size: self.uint_opt(&at, "cube_size", p.cube_size)?,
            prefiltered: p.prefiltered.as_deref().map(|d| self.folder("probe.prefiltered", d)).transpose()?,
        })
    }

    fn material(&self, i: usize, m: RawMaterial) -> Result<Material, SceneError> {
        let at = At::new("materials", format!("materials[{i}]"));
        self.text(&at, "name", Some(m.name.clone()))?;
        Ok(Material {
            ambient: self.vec3(&at, "ambient", m.ambient)?,
            diffuse: self.vec3(&at, "diffuse", m.diffuse)?,
            specular: self.vec3(&at, "specular", m.specular)?,
            shininess: self.float(&at, "shininess", m.shininess)?,
            reflectivity: self.float(&at, "reflectivity", m.reflectivity)?,
            reflection_shininess: self.real(&at, "reflection_shininess", m.reflection_shininess, |x| x as f32)?,
            reflection_tint: self.vec3(&at, "reflection_tint", m.reflection_tint)?,
            lighting: self.choice(&at, "lighting", m.lighting, LightingModel::from_file_name)?,
            shading: self.choice(&at, "shading", m.shading, ShadingMode::from_file_name)?,
            base_color: self.vec3(&at, "base_color", m.base_color)?,
            metallic: self.float(&at, "metallic", m.metallic)?,
            roughness: self.float(&at, "roughness", m.roughness)?,
            ior: self.float(&at, "ior", m.ior)?,
            emissive: self.vec3(&at, "emissive", m.emissive)?,
            name: m.name,
        })
    }

    fn material_index(&self, key: &str, name: &str, by_name: &HashMap<&str, usize>) -> Result<usize, SceneError> {
        by_name.get(name).copied().ok_or_else(|| self.err(key, format!("no material named '{name}'")))
    }

    fn object(&self, i: usize, o: RawObject, by_name: &HashMap<&str, usize>) -> Result<Object, SceneError> {
        let at = At::new("objects", format!("objects[{i}]")).of_kind(o.shape.name());
        self.only_keys(&at)?;
        let material = match &o.material {
            Some(name) => Some(self.material_index(&at.key("material"), name, by_name)?),
            None => None,
        };
        self.required_here(&at, "material", material.is_some())?;
        let shape = match o.shape {
            ShapeKind::Sphere => Shape::Sphere {
                center: self.vec3(&at, "center", o.center)?,
                radius: self.float(&at, "radius", o.radius)?,
                segments: self.uint(&at, "segments", o.segments)?,
                rings: self.uint(&at, "rings", o.rings)?,
                exact: self.boolean(&at, "exact", o.exact)?,
            },
            ShapeKind::Plane => Shape::Plane {
                center: self.vec3(&at, "center", o.center)?,
                normal: self.vec3(&at, "normal", o.normal)?,
                size: self.float(&at, "size", o.size)?,
                subdivisions: self.uint(&at, "subdivisions", o.subdivisions)?,
            },
            ShapeKind::Gltf => {
                let path = self.path(&at.key("path"), &self.need(&at, "path", o.path.clone())?)?;
                let mut material_overrides = HashMap::new();
                for (gltf_name, scene_name) in o.material_overrides.iter().flatten() {
                    let key = at.key(&format!("material_overrides.{gltf_name}"));
                    material_overrides.insert(gltf_name.clone(), self.material_index(&key, scene_name, by_name)?);
                }
                let (transform, placement) = self.gltf_transform(&at, &o)?;
                Shape::Gltf { path, transform, placement, material_override: material, material_overrides }
            }
        };
        let capture =
            self.capture(&at, "capture_resolution", o.capture_resolution, "capture_update", o.capture_update.as_ref())?;
        Ok(Object {
            name: self.text(&at, "name", o.name)?,
            shape,
            material,
            capture: CaptureSettings { enabled: self.boolean(&at, "capture", o.capture)?, ..capture },
            animation: o.animation.map(|a| self.animation(&at.key("animation"), a)).transpose()?,
        })
    }

    /// Resolution and update rate of a live capture (enabled).
    fn capture(
        &self,
        at: &At,
        resolution_key: &str,
        resolution: Option<u32>,
        update_key: &str,
        update: Option<&RawUpdate>,
    ) -> Result<CaptureSettings, SceneError> {
        let resolution = self.uint_opt(at, resolution_key, resolution)?;
        let key = at.key(update_key);
        let update = match update {
            None => CaptureUpdate::EveryFrame,
            Some(RawUpdate::Name(name)) if name == "every_frame" => CaptureUpdate::EveryFrame,
            Some(RawUpdate::Name(name)) => return Err(self.err(&key, format!("must be {UPDATE_RULE}, got '{name}'"))),
            Some(&RawUpdate::Faces(k)) => {
                let k = self.ensure(&key, k, (1..=6).contains(&k), UPDATE_RULE)?;
                CaptureUpdate::FacesPerFrame(k as u32)
            }
        };
        Ok(CaptureSettings { resolution, update, enabled: true })
    }

    /// An `animation` table at `path` (`objects[0].animation`).
    fn animation(&self, path: &str, a: RawAnimation) -> Result<Animation, SceneError> {
        let at = At::new("animation", path).of_kind(a.kind.name());
        self.only_keys(&at)?;
        Ok(match a.kind {
            AnimationKind::Orbit => Animation::Orbit {
                center: self.vec3(&at, "center", a.center)?,
                axis: self.vec3(&at, "axis", a.axis)?,
                period_s: self.float(&at, "period_s", a.period_s)?,
                phase_deg: self.float(&at, "phase_deg", a.phase_deg)?,
            },
            AnimationKind::Spin => Animation::Spin {
                axis: self.vec3(&at, "axis", a.axis)?,
                period_s: self.float(&at, "period_s", a.period_s)?,
                phase_deg: self.float(&at, "phase_deg", a.phase_deg)?,
            },
            AnimationKind::Translate => Animation::Translate { velocity: self.vec3(&at, "velocity", a.velocity)? },
            AnimationKind::Bounce => Animation::Bounce {
                axis: self.vec3(&at, "axis", a.axis)?,
                amplitude: self.float(&at, "amplitude", a.amplitude)?,
                period_s: self.float(&at, "period_s", a.period_s)?,
                phase_deg: self.float(&at, "phase_deg", a.phase_deg)?,
            },
        })
    }

    fn capture_point(&self, i: usize, p: RawCapturePoint) -> Result<CapturePoint, SceneError> {
        let at = At::new("capture_points", format!("capture_points[{i}]"));
        let position = self.vec3(&at, "position", Some(p.position))?;
        let settings = self.capture(&at, "resolution", p.resolution, "update", p.update.as_ref())?;
        let animation = match p.animation {
            Some(RawAnimation { kind: AnimationKind::Spin, .. }) => {
                return Err(self.err(
                    &at.key("animation.kind"),
                    "'spin' does not apply to a capture point (a point has no orientation; \
                     use orbit, translate or bounce)",
                ))
            }
            Some(a) => Some(self.animation(&at.key("animation"), a)?),
            None => None,
        };
        Ok(CapturePoint { name: self.text(&at, "name", p.name)?, position, settings, animation })
    }

    /// `T · Rz · Ry · Rx · S`: scale, then rotate about X, then Y, then Z (world axes), then move.
    fn gltf_transform(&self, at: &At, o: &RawObject) -> Result<(Mat4, GltfPlacement), SceneError> {
        let translation = self.vec3(at, "translation", o.translation)?;
        let rotation_deg = self.vec3(at, "rotation_deg", o.rotation_deg)?;
        let scale = match o.scale {
            None => self.vec3(at, "scale", None)?,
            Some(RawScale::Uniform(s)) => Vec3::splat(s),
            Some(RawScale::PerAxis(s)) => Vec3::from(s),
        };
        let ok = scale.is_finite() && scale.cmpne(Vec3::ZERO).all();
        let scale = self.ensure(&at.key("scale"), scale, ok, "finite and non-zero")?;
        let placement = GltfPlacement { translation, rotation_deg, scale };
        Ok((placement.transform(), placement))
    }

    fn light(&self, i: usize, l: RawLight) -> Result<Light, SceneError> {
        let at = At::new("lights", format!("lights[{i}]")).of_kind(l.kind.name());
        self.only_keys(&at)?;
        let (kind, attenuation) = match l.kind {
            RawLightKind::Point => {
                let position = self.vec3(&at, "position", l.position)?;
                let attenuation = self.vec3(&at, "attenuation", l.attenuation)?;
                if attenuation == Vec3::ZERO {
                    return Err(self.err(&at.key("attenuation"), "must not be all zero"));
                }
                (LightKind::Point { position }, attenuation)
            }
            RawLightKind::Directional => {
                (LightKind::Directional { direction: self.vec3(&at, "direction", l.direction)? }, Vec3::X)
            }
        };
        let color = self.vec3(&at, "color", l.color)?;
        let intensity = self.float(&at, "intensity", l.intensity)?;
        Ok(Light { kind, color: color * intensity, attenuation })
    }
}

#[cfg(test)]
mod tests;
