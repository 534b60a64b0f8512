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

use super::schema::{self, Key, Kind, Need, Table, Value, UPDATE_RULE};
use super::*;
use crate::limits;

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
    let bad = |message: String| SceneError::Io { path: path.into(), message };
    let mut doc: toml::Table = toml::from_str(&text).map_err(|e| syntax_error(path, &text, &e))?;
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
    #[serde(default)]
    capture_points: Vec<RawCapturePoint>,
    animation: Option<RawSceneAnimation>,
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
    prefiltered: Option<String>,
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
    reflection_shininess: Option<f32>,
    reflection_tint: Option<V3>,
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

impl ShapeKind {
    /// The value of `shape` (the schema's selector).
    fn name(self) -> &'static str {
        match self {
            ShapeKind::Sphere => "sphere",
            ShapeKind::Plane => "plane",
            ShapeKind::Gltf => "gltf",
        }
    }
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
    exact: Option<bool>,
    normal: Option<V3>,
    size: Option<f32>,
    subdivisions: Option<u32>,
    path: Option<String>,
    translation: Option<V3>,
    rotation_deg: Option<V3>,
    scale: Option<RawScale>,
    material: Option<String>,
    material_overrides: Option<HashMap<String, String>>,
    capture_resolution: Option<u32>,
    capture_update: Option<RawUpdate>,
    capture: Option<bool>,
    animation: Option<RawAnimation>,
}

/// `update = "every_frame"` or `update = 2`; checked in pass 2.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawUpdate {
    Name(String),
    Faces(i64),
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum AnimationKind {
    Orbit,
    Spin,
    Translate,
    Bounce,
}

impl AnimationKind {
    fn name(self) -> &'static str {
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
struct RawAnimation {
    kind: AnimationKind,
    center: Option<V3>,
    axis: Option<V3>,
    period_s: Option<f32>,
    phase_deg: Option<f32>,
    velocity: Option<V3>,
    amplitude: Option<f32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCapturePoint {
    name: Option<String>,
    position: V3,
    resolution: Option<u32>,
    update: Option<RawUpdate>,
    animation: Option<RawAnimation>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSceneAnimation {
    fps: Option<f32>,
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

impl RawLightKind {
    fn name(self) -> &'static str {
        match self {
            RawLightKind::Point => "point",
            RawLightKind::Directional => "directional",
        }
    }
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
    msaa: Option<u32>,
    supersample: Option<u32>,
    resolve: Option<ResolveFilter>,
    anisotropy: Option<u32>,
    reflection_taps: Option<u32>,
    dominant_light: Option<bool>,
    resolution_scale: Option<f32>,
    quality: Option<Quality>,
    error_budget: Option<f64>,
    occlusion: Option<OcclusionMode>,
    occlusion_samples: Option<u32>,
    occlusion_grid: Option<u32>,
    local_light: Option<bool>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPost {
    exposure: Option<ExposureMode>,
    ev: Option<f32>,
    key: Option<f32>,
    adapt_speed: Option<f32>,
    tonemap: Option<ToneMapper>,
    white_point: Option<f32>,
    bloom: Option<bool>,
    bloom_threshold: Option<f32>,
    bloom_knee: Option<f32>,
    bloom_strength: Option<f32>,
    bloom_levels: Option<u32>,
    bloom_start_level: Option<u32>,
    bloom_radius: Option<f32>,
    bloom_weights: Option<Vec<f32>>,
    bloom_mode: Option<BloomMode>,
    vignette: Option<f32>,
    vignette_image: Option<String>,
}

// ---------------------------------------------------------------------------------------------
// Error locations.

fn line_of(text: &str, offset: usize) -> usize {
    let offset = offset.min(text.len());
    text.as_bytes()[..offset].iter().filter(|&&b| b == b'\n').count() + 1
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
    SceneError::At { path: path.into(), line: line_of(text, offset), key: String::new(), message }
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
        let key = offset.and_then(|o| key_at(&self.root, o, "")).unwrap_or_default();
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
                let child = if path.is_empty() { k.get_ref().to_string() } else { format!("{path}.{}", k.get_ref()) };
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
        [bad, expected @ ..] => format!("unknown {what} '{bad}' (expected one of: {})", expected.join(", ")),
    };
    if message.starts_with("unknown field") {
        listing("key")
    } else if message.starts_with("unknown variant") {
        listing("value")
    } else if let (true, [name]) = (message.starts_with("missing field"), quoted.as_slice()) {
        format!("missing key '{name}'")
    } else if message.contains("untagged enum RawScale") {
        "expected a number or an array of 3 numbers".to_string()
    } else if message.contains("untagged enum RawUpdate") {
        format!("expected {UPDATE_RULE}")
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
                ..Default::default()
            },
            occlusion: self.choice(&at, "occlusion", r.occlusion, OcclusionMode::from_file_name)?,
            occlusion_samples: self.uint(&at, "occlusion_samples", r.occlusion_samples)?,
            occlusion_grid: self.uint(&at, "occlusion_grid", r.occlusion_grid)?,
            local_light: self.boolean(&at, "local_light", r.local_light)?,
        })
    }

    fn scene(&self, raw: RawScene, path: &Path, text: &str) -> Result<Scene, SceneError> {
        let camera = self.camera(raw.camera)?;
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
        if render.diffuse == DiffuseMethod::IrradianceMap && probe.as_ref().is_none_or(|p| p.prefiltered.is_none()) {
            return Err(
                self.err("render.diffuse", "'irradiance-map' needs probe.prefiltered = \"FOLDER\" (pytools prefilter)")
            );
        }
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
        })
    }

    fn camera(&self, c: RawCamera) -> Result<Camera, SceneError> {
        let at = At::new("camera", "camera");
        let position = self.vec3(&at, "position", Some(c.position))?;
        let look_at = self.vec3(&at, "look_at", Some(c.look_at))?;
        let up = self.vec3(&at, "up", c.up)?;
        let Some(forward) = (look_at - position).try_normalize() else {
            return Err(self.err("camera.look_at", "must differ from camera.position"));
        };
        // look_at_rh needs a basis: up may not be (anti)parallel to the view direction.
        if up.cross(forward).length() < 1e-4 {
            return Err(self.err("camera.up", "must not be parallel to the view direction"));
        }
        let fov_y_deg = self.float(&at, "fov_y_deg", Some(c.fov_y_deg))?;
        let width = self.uint(&at, "width", Some(c.width))?;
        let height = self.uint(&at, "height", Some(c.height))?;
        let near = self.float(&at, "near", c.near)?;
        let far = self.float(&at, "far", c.far)?;
        let far = self.ensure("camera.far", far, far > near, &format!("> near ({near})"))?;
        Ok(Camera { position, look_at, up, fov_y_deg, width, height, near, far })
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
        assert!(e.starts_with(&format!("scenes/a.toml:{line}: ")), "wrong file/line: {e}");
        e
    }

    #[test]
    fn example_parses() {
        let s = parse(EXAMPLE).unwrap();
        let c = s.camera;
        assert_eq!(c.position, Vec3::new(0.0, 0.0, 4.0));
        assert_eq!((c.look_at, c.up, c.fov_y_deg, c.width, c.height), (Vec3::ZERO, Vec3::Y, 35.0, 256, 256));
        assert_eq!((c.near, c.far), (0.05, 1000.0));
        let p = s.probe.as_ref().unwrap();
        assert_eq!(p.source, ProbeSource::File(PathBuf::from("scenes/probe.hdr")));
        assert_eq!(
            (p.layout.as_deref(), p.intensity, p.rotation_y_deg, p.cube_size),
            (Some("latlong"), 1.0, 0.0, None)
        );
        assert_eq!(s.materials.len(), 1);
        let m = &s.materials[0];
        assert_eq!(
            (m.name.as_str(), m.diffuse, m.specular, m.shininess),
            ("chalk", Vec3::splat(0.8), Vec3::ZERO, 32.0)
        );
        assert_eq!((m.lighting, m.shading, m.reflectivity), (LightingModel::Phong, ShadingMode::Phong, 0.0));
        assert_eq!(s.objects.len(), 1);
        assert_eq!(s.objects[0].material, Some(0));
        assert_eq!(
            s.objects[0].shape,
            Shape::Sphere { center: Vec3::ZERO, radius: 1.0, segments: 64, rings: 32, exact: true }
        );
        assert_eq!(
            s.lights,
            vec![Light {
                kind: LightKind::Point { position: Vec3::splat(3.0) },
                color: Vec3::ONE,
                attenuation: Vec3::X
            }]
        );
        assert_eq!(s.ambient, Vec3::ONE);
        assert_eq!(s.render, RenderSettings::default());
        assert_eq!(s.post.ev, 0.0);
        assert_eq!(s.source_hash.len(), 64);
        assert_eq!(s.source_hash, format!("{:x}", Sha256::digest(EXAMPLE.as_bytes())));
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
        assert_eq!((p.source, p.layout, p.intensity), (ProbeSource::Uniform(Vec3::splat(0.5)), None, 1.0));
        let m = &s.materials[0];
        assert_eq!(
            (m.ambient, m.diffuse, m.specular, m.shininess, m.reflectivity),
            (Vec3::ZERO, Vec3::splat(0.8), Vec3::ZERO, 32.0, 0.0)
        );
        assert_eq!((m.lighting, m.shading), (LightingModel::Phong, ShadingMode::Phong));
        assert_eq!(
            s.objects[0].shape,
            Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: 3.0, subdivisions: 1 }
        );
        let Shape::Gltf { path, transform, material_override, material_overrides, .. } = &s.objects[1].shape else {
            panic!()
        };
        assert_eq!(path, Path::new("/abs/x.glb"));
        assert_eq!(*transform, Mat4::from_scale(Vec3::splat(2.0)));
        assert_eq!((*material_override, s.objects[1].material), (None, None));
        assert_eq!(material_overrides.get("Red"), Some(&0));
        assert_eq!(s.objects[1].name.as_deref(), Some("g"));
        let l = s.lights[0];
        assert_eq!(l.kind, LightKind::Directional { direction: -Vec3::Y });
        assert_eq!(l.color, Vec3::new(2.0, 1.0, 0.0));
        assert_eq!(s.ambient, Vec3::new(0.1, 0.2, 0.3));
        assert_eq!(s.render, RenderSettings { diffuse: DiffuseMethod::None, background: false, ..Default::default() });
        assert_eq!(s.post.ev, -1.5);
    }

    #[test]
    fn minimal_scene_has_no_probe() {
        let s = parse(CAMERA).unwrap();
        assert!(s.probe.is_none() && s.objects.is_empty() && s.materials.is_empty() && s.lights.is_empty());
    }

    #[test]
    fn faces_probe_and_gltf_transform() {
        let text = format!(
            "{CAMERA}[probe]\nfaces = [\"px.hdr\",\"nx.hdr\",\"py.hdr\",\"ny.hdr\",\"pz.hdr\",\"nz.hdr\"]\ncube_size = 256\n\
             [[objects]]\nshape = \"gltf\"\npath = \"m/x.glb\"\ntranslation = [1, 2, 3]\nrotation_deg = [0, 90, 0]\nscale = [2, 2, 2]\n"
        );
        let s = parse(&text).unwrap();
        let p = s.probe.unwrap();
        let ProbeSource::Faces(faces) = &p.source else { panic!("{:?}", p.source) };
        assert_eq!(faces[0], PathBuf::from("scenes/px.hdr"));
        assert_eq!(faces[5], PathBuf::from("scenes/nz.hdr"));
        assert_eq!((p.layout.as_deref(), p.cube_size), (Some("faces"), Some(256)));
        let Shape::Gltf { path, transform, .. } = &s.objects[0].shape else { panic!() };
        assert_eq!(path, &PathBuf::from("scenes/m/x.glb"));
        // Scale 2, then +90° about Y takes +X to −Z, then translate.
        let p = transform.transform_point3(Vec3::X);
        assert!((p - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-5, "{p}");
    }

    #[test]
    fn unknown_key_names_line_key_and_expected() {
        let text = format!("{EXAMPLE}[[objects]]\nshape = \"sphere\"\nradus = 1.0\nmaterial = \"chalk\"\n");
        let line = text.lines().position(|l| l.starts_with("radus")).unwrap() + 1;
        let e = error(&text, line);
        assert!(e.contains("objects[1]: unknown key 'radus' (expected one of: shape, name, center, radius"), "{e}");

        let e = error(&format!("{CAMERA}colour = 1\n"), 7);
        assert!(e.contains("camera: unknown key 'colour'"), "{e}");
        let e = error(&format!("{CAMERA}[extra]\n"), 7);
        assert!(e.contains("unknown key 'extra'"), "{e}");
    }

    #[test]
    fn key_that_belongs_to_another_shape() {
        let e = error(&EXAMPLE.replace("radius = 1.0\n", "radius = 1.0\nnormal = [0, 1, 0]\n"), 27);
        assert!(e.contains("objects[0]: key 'normal' does not apply to shape 'sphere'"), "{e}");
        let e = error(&format!("{EXAMPLE}direction = [0, 1, 0]\n"), 32);
        assert!(e.contains("lights[0]: key 'direction' does not apply to kind 'point'"), "{e}");
    }

    #[test]
    fn wrong_type() {
        let e = error(&EXAMPLE.replace("radius = 1.0", "radius = \"big\""), 26);
        assert!(e.contains("objects[0].radius: invalid type: string \"big\""), "{e}");
        let e = error(&EXAMPLE.replace("width = 256", "width = 256.5"), 7);
        assert!(
            e.contains("camera.width: invalid type: floating point '256.5', expected a non-negative integer"),
            "{e}"
        );
        let e = error("camera = 3\n", 1);
        assert!(e.ends_with("camera: invalid type: integer '3', expected a table"), "{e}");
        let e = error(&EXAMPLE.replace("position = [0.0, 0.0, 4.0]", "position = [0.0, 4.0]"), 3);
        assert!(e.contains("camera.position: invalid length 2"), "{e}");
        let e = error(&format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = \"x\"\n"), 10);
        assert!(e.contains("objects[0].scale: expected a number or an array of 3 numbers"), "{e}");
    }

    #[test]
    fn missing_camera_and_missing_keys() {
        let e = error("[probe]\ncolor = [1, 1, 1]\n", 1);
        assert!(e.contains("missing key 'camera'"), "{e}");
        let e = error("\n[camera]\nposition = [0, 0, 1]\n", 2);
        assert!(e.contains("camera: missing key 'look_at'"), "{e}");
        let e = error(&EXAMPLE.replace("radius = 1.0\n", ""), 23);
        assert!(e.contains("objects[0]: missing key 'radius' (required for shape 'sphere')"), "{e}");
        let e = error(&EXAMPLE.replace("material = \"chalk\"\n", ""), 23);
        assert!(e.contains("objects[0]: missing key 'material'"), "{e}");
        let e = error(&EXAMPLE.replace("name = \"chalk\"\n", "").replace("material = \"chalk\"\n", ""), 14);
        assert!(e.contains("materials[0]: missing key 'name'"), "{e}");
    }

    #[test]
    fn out_of_range_values() {
        let e = error(&EXAMPLE.replace("radius = 1.0", "radius = -2"), 26);
        assert!(e.ends_with("objects[0].radius: must be > 0, got -2"), "{e}");
        let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = -3"), 19);
        assert!(e.ends_with("materials[0].shininess: must be > 0, got -3"), "{e}");
        let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = 0"), 19);
        assert!(e.contains("materials[0].shininess: must be > 0, got 0"), "{e}");
        let e = error(&EXAMPLE.replace("reflectivity = 0.0", "reflectivity = 1.5"), 20);
        assert!(e.contains("materials[0].reflectivity: must be in [0, 1], got 1.5"), "{e}");
        let e = error(&EXAMPLE.replace("diffuse = [0.8, 0.8, 0.8]", "diffuse = [0.8, nan, 0.8]"), 17);
        assert!(e.contains("materials[0].diffuse: must be non-negative and finite"), "{e}");
        let e = error(&EXAMPLE.replace("intensity = 1.0", "intensity = -1.0"), 12);
        assert!(e.contains("probe.intensity: must be >= 0"), "{e}");
        let e = error(&format!("{CAMERA}[probe]\ncolor = [1, 1, 1]\ncube_size = 100\n"), 9);
        assert!(e.contains("probe.cube_size: must be a power of two"), "{e}");
        let e = error(&EXAMPLE.replace("fov_y_deg = 35.0", "fov_y_deg = 180"), 6);
        assert!(e.contains("camera.fov_y_deg"), "{e}");
        let e = error(&EXAMPLE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 1.0]"), 5);
        assert!(e.contains("camera.up: must not be parallel"), "{e}");
        let e = error(&format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = [1, 0, 1]\n"), 10);
        assert!(e.contains("objects[0].scale: must be finite and non-zero"), "{e}");
    }

    #[test]
    fn dangling_and_duplicate_materials() {
        let e = error(&EXAMPLE.replace("material = \"chalk\"", "material = \"chlk\""), 27);
        assert!(e.ends_with("objects[0].material: no material named 'chlk'"), "{e}");
        let e = error(&format!("{EXAMPLE}[[materials]]\nname = \"chalk\"\n"), 33);
        assert!(e.contains("materials[1].name: duplicate material name 'chalk' (first defined on line 15)"), "{e}");
        let text = format!(
            "{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nmaterial_overrides = {{ Red = \"nope\" }}\n"
        );
        let e = error(&text, 10);
        assert!(e.contains("objects[0].material_overrides.Red: no material named 'nope'"), "{e}");
    }

    #[test]
    fn probe_sources_are_exclusive() {
        let e =
            error(&EXAMPLE.replace("layout = \"latlong\"", "faces = [\"a\", \"b\", \"c\", \"d\", \"e\", \"f\"]"), 11);
        assert!(e.contains("probe.faces: needs exactly one of path, faces or color, got path and faces"), "{e}");
        let e = error(&format!("{CAMERA}[probe]\nintensity = 2\n"), 7);
        assert!(e.contains("probe: needs one of path, faces or color"), "{e}");
        let e = error(&format!("{CAMERA}[probe]\nfaces = [\"a\", \"b\"]\n"), 8);
        assert!(e.contains("probe.faces: must list 6 files"), "{e}");
        let e = error(&format!("{CAMERA}[probe]\npath = \"a.hdr\"\nlayout = \"faces\"\n"), 9);
        assert!(e.contains("probe.layout"), "{e}");
    }

    #[test]
    fn bad_enum_values() {
        let e = error(&EXAMPLE.replace("lighting = \"phong\"", "lighting = \"phongg\""), 21);
        assert!(
            e.contains("materials[0].lighting: unknown value 'phongg' (expected one of: lambert, phong, blinn-phong)"),
            "{e}"
        );
        let e = error(&EXAMPLE.replace("shape = \"sphere\"", "shape = \"cube\""), 24);
        assert!(e.contains("objects[0].shape: unknown value 'cube'"), "{e}");
        let e = error(&EXAMPLE.replace("layout = \"latlong\"", "layout = \"mercator\""), 11);
        assert!(e.contains("probe.layout: unknown value 'mercator' (expected one of: latlong, angular"), "{e}");
        let e = error(&format!("{CAMERA}[render]\ndiffuse = \"ibl\"\n"), 8);
        assert!(e.contains("render.diffuse: unknown value 'ibl'"), "{e}");
    }

    #[test]
    fn set_overrides_keys_and_checks_them_as_the_files_own() {
        let dir = std::env::temp_dir().join(format!("ibl_set_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.toml");
        let text = format!(
            "{CAMERA}[[materials]]\nname = \"m\"\n[[objects]]\nshape = \"sphere\"\nradius = 1.0\nmaterial = \"m\"\n"
        );
        std::fs::write(&path, text).unwrap();
        let sets = |list: &[&str]| load_scene_with(&path, &list.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        let s = sets(&["render.msaa=2", "post.tonemap=aces", "objects[0].exact=false", "camera.width = 16"]).unwrap();
        assert_eq!((s.render.msaa, s.post.tonemap, s.camera.width), (2, ToneMapper::Aces, 16));
        assert!(matches!(s.objects[0].shape, Shape::Sphere { exact: false, .. }));
        // checked like the file's keys: range, unknown key, and the --set syntax itself
        for (set, want) in [
            ("render.msaa=3", "render.msaa"),
            ("render.speed=1", "unknown key 'speed'"),
            ("msaa=1", "expected TABLE.KEY=VALUE"),
            ("render.msaa", "expected TABLE.KEY=VALUE"),
            ("objects[5].exact=false", "no objects[5]"),
            ("camera.width.x=1", "unknown key 'width.x'"),
        ] {
            let e = sets(&[set]).expect_err(set).to_string();
            assert!(e.contains(want) && !e.contains('\n'), "{set}: {e}");
        }
        std::fs::remove_dir_all(&dir).ok();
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
        let text =
            "camera = { position = [0, 0, 4], look_at = [0, 0, 0], fov_y_deg = 35, width = 8, height = 8, zoom = 2 }\n";
        let e = error(text, 1);
        assert!(e.contains("camera: unknown key 'zoom'"), "{e}");
    }

    /// Line number (1-based) of the first line of `text` that starts with `start`.
    fn line_of_text(text: &str, start: &str) -> usize {
        text.lines().position(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no line starting with {start:?}")) + 1
    }

    const DYNAMIC: &str = r#"[camera]
position = [0, 1, 6]
look_at = [0, 0, 0]
fov_y_deg = 40
width = 8
height = 8
[[materials]]
name = "mirror"
reflectivity = 1.0
[[materials]]
name = "glow"
ambient = [4, 4, 4]
[[objects]]
shape = "sphere"
name = "ball"
center = [0, 0, 0]
radius = 1
material = "mirror"
capture_resolution = 256
capture_update = 2
[[objects]]
shape = "sphere"
name = "moon"
center = [2, 0, 0]
radius = 0.2
material = "glow"
animation = { kind = "orbit", center = [0, 0, 0], axis = [0, 2, 0], period_s = 4.0, phase_deg = 45 }
[[objects]]
shape = "plane"
center = [0, -1, 0]
normal = [0, 1, 0]
size = 10
material = "glow"
capture = false
capture_update = "every_frame"
[objects.animation]
kind = "spin"
axis = [0, 0, -3]
period_s = 2.0
[[objects]]
shape = "gltf"
path = "m.glb"
translation = [1, 2, 3]
animation = { kind = "translate", velocity = [1, 0, -1] }
[[objects]]
shape = "sphere"
center = [0, 3, 0]
radius = 0.5
material = "mirror"
animation = { kind = "bounce", amplitude = 0.5, period_s = 2.0 }
[[capture_points]]
name = "room"
position = [0, 1, 0]
resolution = 64
update = 6
[[capture_points]]
position = [1, 0, 0]
[capture_points.animation]
kind = "bounce"
axis = [1, 0, 0]
amplitude = -0.25
period_s = 1
phase_deg = 90
[animation]
fps = 24
"#;

    #[test]
    fn animation_kinds_and_capture_keys() {
        let s = parse(DYNAMIC).unwrap();
        let o = &s.objects;
        assert_eq!(
            o[0].capture,
            CaptureSettings { resolution: Some(256), update: CaptureUpdate::FacesPerFrame(2), enabled: true }
        );
        assert_eq!(o[0].animation, None);
        assert_eq!(o[1].capture, CaptureSettings::default());
        assert_eq!(
            o[1].animation,
            Some(Animation::Orbit { center: Vec3::ZERO, axis: Vec3::Y, period_s: 4.0, phase_deg: 45.0 })
        );
        assert_eq!(
            o[2].capture,
            CaptureSettings { resolution: None, update: CaptureUpdate::EveryFrame, enabled: false }
        );
        assert_eq!(o[2].animation, Some(Animation::Spin { axis: -Vec3::Z, period_s: 2.0, phase_deg: 0.0 }));
        assert_eq!(o[3].animation, Some(Animation::Translate { velocity: Vec3::new(1.0, 0.0, -1.0) }));
        assert_eq!(o[3].pivot(), Vec3::new(1.0, 2.0, 3.0));
        assert_eq!(
            o[4].animation,
            Some(Animation::Bounce { axis: Vec3::Y, amplitude: 0.5, period_s: 2.0, phase_deg: 0.0 })
        );
        let p = &s.capture_points;
        assert_eq!(p.len(), 2);
        assert_eq!(
            p[0],
            CapturePoint {
                name: Some("room".into()),
                position: Vec3::new(0.0, 1.0, 0.0),
                settings: CaptureSettings {
                    resolution: Some(64),
                    update: CaptureUpdate::FacesPerFrame(6),
                    enabled: true
                },
                animation: None
            }
        );
        assert_eq!((p[1].name.as_deref(), p[1].settings), (None, CaptureSettings::default()));
        assert_eq!(
            p[1].animation,
            Some(Animation::Bounce { axis: Vec3::X, amplitude: -0.25, period_s: 1.0, phase_deg: 90.0 })
        );
        assert_eq!(s.fps, 24.0);
        assert!(!s.is_static());
    }

    #[test]
    fn scene_transforms_follow_the_animations() {
        let s = parse(DYNAMIC).unwrap();
        let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-4;
        // Static object: identity at any time.
        for t in [0.0, 0.7, 100.0] {
            assert_eq!(s.object_transform(0, t), Mat4::IDENTITY);
        }
        // The moon starts 45° along its orbit; a further quarter period (1 s) adds 90°.
        let moon = |t: f32| s.object_transform(1, t).transform_point3(Vec3::new(2.0, 0.0, 0.0));
        let c = 2.0 * std::f32::consts::FRAC_1_SQRT_2;
        assert!(close(moon(0.0), Vec3::new(c, 0.0, -c)), "{}", moon(0.0));
        assert!(close(moon(1.0), Vec3::new(-c, 0.0, -c)), "{}", moon(1.0));
        // The spinning plane keeps its centre; the glTF object moves from its translation.
        assert!(close(
            s.object_transform(2, 0.3).transform_point3(Vec3::new(0.0, -1.0, 0.0)),
            Vec3::new(0.0, -1.0, 0.0)
        ));
        let g = s.object_transform(3, 2.0);
        assert!(close(g.transform_point3(s.objects[3].pivot()), Vec3::new(3.0, 2.0, 1.0)));
        // Capture points: static, and bouncing along X starting at the top (phase 90°).
        assert_eq!(s.capture_point_position(0, 5.0), Vec3::new(0.0, 1.0, 0.0));
        assert!(close(s.capture_point_position(1, 0.0), Vec3::new(0.75, 0.0, 0.0)));
        assert!(close(s.capture_point_position(1, 0.25), Vec3::new(1.0, 0.0, 0.0)));
        assert!(close(s.capture_point_position(1, 0.5), Vec3::new(1.25, 0.0, 0.0)));
    }

    #[test]
    fn capture_and_animation_defaults_and_is_static() {
        let s = parse(EXAMPLE).unwrap();
        assert_eq!(s.objects[0].capture, CaptureSettings::default());
        assert_eq!(
            s.objects[0].capture,
            CaptureSettings { resolution: None, update: CaptureUpdate::EveryFrame, enabled: true }
        );
        assert_eq!(s.objects[0].animation, None);
        assert_eq!(s.objects[0].pivot(), Vec3::ZERO);
        assert!(s.capture_points.is_empty());
        assert_eq!(s.fps, 30.0);
        assert!(s.is_static());
        assert_eq!(s.object_transform(0, 1.5), Mat4::IDENTITY);

        // Capture points alone: static unless animated.
        let text = format!("{CAMERA}[[capture_points]]\nposition = [1, 2, 3]\n[animation]\n");
        let s = parse(&text).unwrap();
        assert!(s.is_static() && s.fps == 30.0);
        assert_eq!(s.capture_point_position(0, 3.0), Vec3::new(1.0, 2.0, 3.0));
        let s = parse(&format!(
            "{text}[[capture_points]]\nposition = [0, 0, 0]\n\
             animation = {{ kind = \"translate\", velocity = [0, 1, 0] }}\n"
        ))
        .unwrap();
        assert!(!s.is_static());
        assert_eq!(s.capture_point_position(1, 3.0), Vec3::new(0.0, 3.0, 0.0));
    }

    /// `DYNAMIC` with the first occurrence of `from` replaced by `to`; expects an error on the
    /// line where the replacement starts (or on the first line starting with `line_start`)
    /// and returns it.
    fn dynamic_error(from: &str, to: &str, line_start: Option<&str>) -> String {
        let at = DYNAMIC.find(from).unwrap_or_else(|| panic!("{from:?} not found"));
        let text = DYNAMIC.replacen(from, to, 1);
        let line = match line_start {
            Some(start) => line_of_text(&text, start),
            None => line_of(&text, at),
        };
        error(&text, line)
    }

    #[test]
    fn bad_capture_keys() {
        let e = dynamic_error("capture_update = 2", "capture_update = \"sometimes\"", None);
        assert!(
            e.ends_with("objects[0].capture_update: must be \"every_frame\" or an integer in 1..=6, got 'sometimes'"),
            "{e}"
        );
        let e = dynamic_error("capture_update = 2", "capture_update = 0", None);
        assert!(e.ends_with("objects[0].capture_update: must be \"every_frame\" or an integer in 1..=6, got 0"), "{e}");
        let e = dynamic_error("capture_update = 2", "capture_update = 7", None);
        assert!(e.contains("objects[0].capture_update: must be"), "{e}");
        assert!(e.ends_with("got 7"), "{e}");
        let e = dynamic_error("capture_update = 2", "capture_update = 2.5", None);
        assert!(e.ends_with("objects[0].capture_update: expected \"every_frame\" or an integer in 1..=6"), "{e}");
        let e = dynamic_error("update = 6", "update = -1", None);
        assert!(e.contains("capture_points[0].update: must be"), "{e}");
        let e = dynamic_error("capture_resolution = 256", "capture_resolution = 100", None);
        assert!(e.ends_with("objects[0].capture_resolution: must be a power of two in 16..=1024, got 100"), "{e}");
        let e = dynamic_error("capture_resolution = 256", "capture_resolution = 2048", None);
        assert!(e.contains("objects[0].capture_resolution: must be a power of two"), "{e}");
        let e = dynamic_error("capture_resolution = 256", "capture_resolution = 8", None);
        assert!(e.ends_with("got 8"), "{e}");
        let e = dynamic_error("resolution = 64", "resolution = 0", None);
        assert!(e.contains("capture_points[0].resolution: must be a power of two"), "{e}");
        let e = dynamic_error("capture = false", "capture = 0", None);
        assert!(e.contains("objects[2].capture: invalid type: integer '0'"), "{e}");
        // Capture keys are checked on non-reflective objects too.
        let e = dynamic_error("capture = false", "capture_resolution = 3", None);
        assert!(e.contains("objects[2].capture_resolution"), "{e}");
        // Capture points take no object keys.
        let e = dynamic_error("resolution = 64", "capture = false", None);
        assert!(e.contains("capture_points[0]: unknown key 'capture' (expected one of: name, position, resolution, update, animation)"), "{e}");
        let e = dynamic_error("fps = 24", "fps = 0", None);
        assert!(e.ends_with("animation.fps: must be > 0, got 0"), "{e}");
        let e = dynamic_error("fps = 24", "frames = 10", None);
        assert!(e.contains("animation: unknown key 'frames' (expected one of: fps)"), "{e}");
    }

    #[test]
    fn missing_capture_point_position() {
        let text = format!("{CAMERA}[[capture_points]]\nname = \"a\"\n");
        let e = error(&text, 7);
        assert!(e.ends_with("capture_points[0]: missing key 'position'"), "{e}");
    }

    #[test]
    fn bad_animations() {
        let orbit =
            "animation = { kind = \"orbit\", center = [0, 0, 0], axis = [0, 2, 0], period_s = 4.0, phase_deg = 45 }";
        let bad_orbit = |to: &str| dynamic_error(orbit, to, None);
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 0 }");
        assert!(e.ends_with("objects[1].animation.period_s: must be > 0, got 0"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = -1 }");
        assert!(e.ends_with("objects[1].animation.period_s: must be > 0, got -1"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], axis = [0, 0, 0], period_s = 1 }");
        assert!(e.ends_with("objects[1].animation.axis: must be non-zero"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, nan, 0], period_s = 1 }");
        assert!(e.contains("objects[1].animation.center: must be finite"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, phase_deg = inf }");
        assert!(e.contains("objects[1].animation.phase_deg: must be finite"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", period_s = 1 }");
        assert!(e.ends_with("objects[1].animation: missing key 'center' (required for kind 'orbit')"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0] }");
        assert!(e.contains("objects[1].animation: missing key 'period_s'"), "{e}");
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, speed = 2 }");
        assert!(
            e.contains("objects[1].animation: unknown key 'speed' (expected one of: kind, center, axis, period_s, phase_deg, velocity, amplitude)"),
            "{e}"
        );
        let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, velocity = [1, 0, 0] }");
        assert!(
            e.contains("objects[1].animation: key 'velocity' does not apply to kind 'orbit' (expected one of: kind, center, axis, period_s, phase_deg)"),
            "{e}"
        );
        let e = bad_orbit("animation = { kind = \"wobble\" }");
        assert!(
            e.contains(
                "objects[1].animation.kind: unknown value 'wobble' (expected one of: orbit, spin, translate, bounce)"
            ),
            "{e}"
        );
        let e = bad_orbit("animation = { period_s = 1 }");
        assert!(e.ends_with("objects[1].animation: missing key 'kind'"), "{e}");
        let e = bad_orbit("animation = \"orbit\"");
        assert!(e.contains("objects[1].animation: invalid type: string \"orbit\", expected a table"), "{e}");
        let e = bad_orbit("animation = { kind = \"translate\" }");
        assert!(e.contains("objects[1].animation: missing key 'velocity' (required for kind 'translate')"), "{e}");
        let e = bad_orbit("animation = { kind = \"bounce\", period_s = 1 }");
        assert!(e.contains("objects[1].animation: missing key 'amplitude'"), "{e}");

        // In a [objects.animation] sub-table the line is that of the offending key.
        let e = dynamic_error("period_s = 2.0", "period_s = 0.0", None);
        assert!(e.ends_with("objects[2].animation.period_s: must be > 0, got 0"), "{e}");
        let e = dynamic_error("axis = [0, 0, -3]", "axis = [0, 0, 0]", None);
        assert!(e.ends_with("objects[2].animation.axis: must be non-zero"), "{e}");
        let e = dynamic_error("axis = [0, 0, -3]", "spin_rate = 3", None);
        assert!(e.contains("objects[2].animation: unknown key 'spin_rate' (expected one of: kind"), "{e}");
        let e = dynamic_error("axis = [0, 0, -3]", "amplitude = 3", None);
        assert!(e.contains("objects[2].animation: key 'amplitude' does not apply to kind 'spin'"), "{e}");
        let e = dynamic_error("period_s = 2.0\n", "", Some("[objects.animation]"));
        assert!(e.contains("objects[2].animation: missing key 'period_s' (required for kind 'spin')"), "{e}");

        // A capture point cannot spin, inline or as a sub-table.
        let e = dynamic_error("update = 6", "animation = { kind = \"spin\", period_s = 1 }", None);
        assert!(e.contains("capture_points[0].animation.kind: 'spin' does not apply to a capture point"), "{e}");
        let e = dynamic_error("kind = \"bounce\"\naxis = [1, 0, 0]", "kind = \"spin\"", None);
        assert!(e.contains("capture_points[1].animation.kind: 'spin' does not apply to a capture point"), "{e}");
        let e = dynamic_error("amplitude = -0.25", "amplitude = nan", None);
        assert!(e.contains("capture_points[1].animation.amplitude: must be finite"), "{e}");
    }

    #[test]
    fn documented_dynamic_example_parses() {
        let doc = include_str!("../../docs/scene-format.md");
        let after = &doc[doc.find("## Example: a dynamic scene").unwrap()..];
        let start = after.find("```toml\n").unwrap() + "```toml\n".len();
        let text = &after[start..start + after[start..].find("```").unwrap()];
        let s = parse(text).unwrap();
        assert!(!s.is_static());
        assert_eq!(s.fps, 24.0);
        assert_eq!(s.materials[s.objects[0].material.unwrap()].reflectivity, 1.0);
        assert_eq!(s.objects[0].capture.resolution, Some(256));
        // The moon orbits the mirror ball: a quarter period (1 s) takes it from +X to −Z.
        let moon = s.object_transform(1, 1.0).transform_point3(s.objects[1].pivot());
        assert!((moon - Vec3::new(0.0, 0.0, -2.0)).length() < 1e-4, "{moon}");
        assert_eq!(s.objects[2].animation, None);
        assert_eq!(s.capture_points[0].settings.update, CaptureUpdate::FacesPerFrame(2));
        let top = s.capture_point_position(0, 0.5);
        assert!((top - Vec3::new(0.0, 2.5, 0.0)).length() < 1e-4, "{top}");
    }

    #[test]
    fn missing_file() {
        let e = load_scene(Path::new("/nonexistent/dir/a.toml")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/dir/a.toml: no such file");
    }
}
