//! The scene file's keys, written once: every table, key, type, default and range the parser
//! (`scene::parse`) enforces. The parser reads its defaults and rules from here, and
//! `ibl schema` writes the same table as JSON (`pytools/pytools/scene_schema.json`, checked to
//! be current by `schema_file_is_current`), which pytools' scene reader loads instead of
//! keeping its own copy. docs/scene-format.md describes the format for people.

use serde_json::{json, Map, Value as Json};

use super::{
    BloomMode, DiffuseMethod, ExposureMode, LightingModel, OcclusionMode, Quality, ResolveFilter, ShadingMode,
    ToneMapper,
};
use crate::probe::Layout;

/// An interval of finite numbers; `±inf` ends are unbounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end; `-inf` = unbounded below.
    pub min: f64,
    /// Upper end; `inf` = unbounded above.
    pub max: f64,
    /// The end itself is excluded.
    pub min_open: bool,
    /// The upper end itself is excluded.
    pub max_open: bool,
}

impl Range {
    /// Any finite number.
    pub const ANY: Range = Range { min: f64::NEG_INFINITY, max: f64::INFINITY, min_open: true, max_open: true };
    /// `> 0`.
    pub const POSITIVE: Range = Range { min: 0.0, max: f64::INFINITY, min_open: true, max_open: true };
    /// `>= 0`.
    pub const NON_NEGATIVE: Range = Range { min: 0.0, max: f64::INFINITY, min_open: false, max_open: true };
    /// `[0, 1]`.
    pub const UNIT: Range = Range::closed(0.0, 1.0);

    /// `[min, max]`.
    pub const fn closed(min: f64, max: f64) -> Range {
        Range { min, max, min_open: false, max_open: false }
    }

    /// `(min, max]`.
    pub const fn open_closed(min: f64, max: f64) -> Range {
        Range { min, max, min_open: true, max_open: false }
    }

    /// `(min, max)`.
    pub const fn open(min: f64, max: f64) -> Range {
        Range { min, max, min_open: true, max_open: true }
    }

    /// Whether `v` is finite and inside the range.
    pub fn contains(&self, v: f64) -> bool {
        let above = if self.min_open { v > self.min } else { v >= self.min };
        let below = if self.max_open { v < self.max } else { v <= self.max };
        v.is_finite() && above && below
    }

    /// The rule as messages say it: "finite", "> 0", ">= 0", "in (0, 1]".
    pub fn rule(&self) -> String {
        match (self.min.is_finite(), self.max.is_finite()) {
            (false, false) => "finite".into(),
            (true, false) => format!("{} {}", if self.min_open { ">" } else { ">=" }, self.min),
            (false, true) => format!("{} {}", if self.max_open { "<" } else { "<=" }, self.max),
            (true, true) => format!(
                "in {}{}, {}{}",
                if self.min_open { "(" } else { "[" },
                self.min,
                self.max,
                if self.max_open { ")" } else { "]" }
            ),
        }
    }
}

/// What a key holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A finite number in the range.
    Float(Range),
    /// An integer in `min..=max`.
    Int {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// One of these integers.
    IntOf(&'static [i64]),
    /// A power of two in `min..=max`.
    PowerOfTwo {
        /// Smallest allowed value.
        min: i64,
        /// Largest allowed value.
        max: i64,
    },
    /// `true` or `false`.
    Bool,
    /// A non-empty string.
    Text,
    /// A file or folder, relative to the scene file's folder.
    Path,
    /// Exactly this many paths.
    Paths(usize),
    /// Three finite numbers.
    Vec3,
    /// Three finite numbers ≥ 0.
    Color,
    /// Three finite numbers, not all zero (normalised on reading).
    Direction,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// `"every_frame"` or a number of cube faces per frame in 1..=6.
    Update,
    /// A number or three numbers, finite and non-zero.
    Scale,
    /// A list of finite numbers ≥ 0, not all zero.
    Floats,
    /// glTF material name → scene material name.
    MaterialMap,
    /// A sub-table described by the named [`Table`].
    Table(&'static str),
}

/// A default value (the types of [`Kind`] that have one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A number.
    Float(f64),
    /// An integer.
    Int(i64),
    /// A boolean.
    Bool(bool),
    /// A string (a name of a [`Kind::Choice`] or [`Kind::Update`]).
    Str(&'static str),
    /// Three numbers.
    Vec3([f64; 3]),
}

/// Whether a key may be left out, and what it then means.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Need {
    /// Must be given.
    Required,
    /// Required where the table's selector (`shape`, `kind`) is one of these.
    RequiredFor(&'static [&'static str]),
    /// Left out, it takes this value.
    Default(Value),
    /// Absent means "none" (or "the renderer chooses"); the string says which.
    Optional(&'static str),
    /// A default computed from other keys, said in words.
    Derived(&'static str),
}

/// One key of a [`Table`]: its name, type and range, and whether it may be left out.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// The key as written in the scene file.
    pub name: &'static str,
    /// Its type and range.
    pub kind: Kind,
    /// Required, defaulted or optional.
    pub need: Need,
    /// The values of the table's selector key this key applies to; empty: every one.
    pub applies: &'static [&'static str],
}

/// One TOML table (`[camera]`) or array of tables (`[[objects]]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Table {
    /// Dotted name: `camera`, `objects`, `objects.animation`.
    pub name: &'static str,
    /// `[[name]]`: an array of tables.
    pub array: bool,
    /// The key whose value picks which other keys apply (`shape`, `kind`).
    pub selector: Option<&'static str>,
    /// Every key of the table.
    pub keys: &'static [Key],
}

impl Table {
    /// The key called `name`, if the table has one.
    pub fn key(&self, name: &str) -> Option<&'static Key> {
        self.keys.iter().find(|k| k.name == name)
    }

    /// The keys valid when the selector has value `kind` (every key without a selector).
    pub fn keys_for(&self, kind: Option<&str>) -> Vec<&'static str> {
        self.keys
            .iter()
            .filter(|k| k.applies.is_empty() || kind.is_some_and(|s| k.applies.contains(&s)))
            .map(|k| k.name)
            .collect()
    }
}

const fn key(name: &'static str, kind: Kind, need: Need) -> Key {
    Key { name, kind, need, applies: &[] }
}

const fn only(name: &'static str, kind: Kind, need: Need, applies: &'static [&'static str]) -> Key {
    Key { name, kind, need, applies }
}

use Need::{Default as Def, Optional, Required, RequiredFor};

const fn float(v: f64) -> Need {
    Def(Value::Float(v))
}
const fn int(v: i64) -> Need {
    Def(Value::Int(v))
}
const fn boolean(v: bool) -> Need {
    Def(Value::Bool(v))
}
const fn name(v: &'static str) -> Need {
    Def(Value::Str(v))
}
const fn vec3(v: [f64; 3]) -> Need {
    Def(Value::Vec3(v))
}

/// `capture_update` / `update` in messages.
pub const UPDATE_RULE: &str = "\"every_frame\" or an integer in 1..=6";
/// Edge of a live capture cube.
const CAPTURE_SIZE: Kind = Kind::PowerOfTwo { min: 16, max: 1024 };
const SIZE: Kind = Kind::Int { min: 1, max: 16384 };
const TESSELLATION: i64 = 4096;

/// `camera.height` without the key (and no glTF camera's aspect ratio to follow).
pub const DEFAULT_HEIGHT: u32 = 720;
/// `camera.near` and `camera.far` of a camera placed by its keys, when the file gives none
/// (a framed or glTF camera has them fitted to the scene: docs/scene-format.md, "The camera").
pub const DEFAULT_NEAR: f32 = 0.05;
/// See [`DEFAULT_NEAR`].
pub const DEFAULT_FAR: f32 = 1000.0;

const CAMERA: Table = Table {
    name: "camera",
    array: false,
    selector: None,
    keys: &[
        key("gltf", Kind::Text, Optional("none: position and look_at place the view, or it is framed")),
        key("position", Kind::Vec3, Optional("framed: the scene's bounding sphere seen from +Z (given with look_at)")),
        key("look_at", Kind::Vec3, Optional("framed (given with position)")),
        key("up", Kind::Direction, vec3([0.0, 1.0, 0.0])),
        key("fov_y_deg", Kind::Float(Range::open(0.0, 180.0)), float(40.0)),
        key("width", SIZE, int(1280)),
        key("height", SIZE, Optional("720, or width over a glTF camera's aspect ratio")),
        key("near", Kind::Float(Range::POSITIVE), Optional("0.05; fitted to the scene for a framed or glTF camera")),
        // and > near (checked by the parser)
        key("far", Kind::Float(Range::POSITIVE), Optional("1000; fitted to the scene for a framed or glTF camera")),
    ],
};

/// `probe.path`, `probe.faces` and `probe.color`: exactly one is given.
pub const PROBE_SOURCES: &[&str] = &["path", "faces", "color"];

const PROBE: Table = Table {
    name: "probe",
    array: false,
    selector: None,
    keys: &[
        key("path", Kind::Path, Optional("one of path, faces or color")),
        key("faces", Kind::Paths(6), Optional("one of path, faces or color")),
        key("color", Kind::Color, Optional("one of path, faces or color")),
        key("layout", Kind::Choice(Layout::FILE_NAMES), Optional("detected from the image shape")),
        key("intensity", Kind::Float(Range::NON_NEGATIVE), float(1.0)),
        key("rotation_y_deg", Kind::Float(Range::ANY), float(0.0)),
        key("cube_size", Kind::PowerOfTwo { min: 16, max: 2048 }, Optional("chosen from the probe's size")),
        key("prefiltered", Kind::Path, Optional("none")),
    ],
};

const AMBIENT: Table =
    Table { name: "ambient", array: false, selector: None, keys: &[key("color", Kind::Color, vec3([1.0, 1.0, 1.0]))] };

const MATERIALS: Table = Table {
    name: "materials",
    array: true,
    selector: None,
    keys: &[
        key("name", Kind::Text, Required),
        key("ambient", Kind::Color, vec3([0.0; 3])),
        key("diffuse", Kind::Color, vec3([0.8; 3])),
        key("specular", Kind::Color, vec3([0.0; 3])),
        key("shininess", Kind::Float(Range::POSITIVE), float(32.0)),
        key("reflectivity", Kind::Float(Range::UNIT), float(0.0)),
        key("reflection_shininess", Kind::Float(Range::closed(0.0, 1.0e6)), Optional("a perfect mirror")),
        key("reflection_tint", Kind::Color, vec3([1.0; 3])),
        key("lighting", Kind::Choice(LightingModel::FILE_NAMES), name("phong")),
        key("shading", Kind::Choice(ShadingMode::FILE_NAMES), name("phong")),
        key("base_color", Kind::Color, vec3([1.0; 3])),
        key("metallic", Kind::Float(Range::UNIT), float(0.0)),
        key("roughness", Kind::Float(Range::UNIT), float(0.5)),
        key("ior", Kind::Float(Range::closed(1.0, 5.0)), float(1.5)),
        key("emissive", Kind::Color, vec3([0.0; 3])),
    ],
};

const SPHERE: &[&str] = &["sphere"];
const PLANE: &[&str] = &["plane"];
const GLTF: &[&str] = &["gltf"];

const OBJECTS: Table = Table {
    name: "objects",
    array: true,
    selector: Some("shape"),
    keys: &[
        key("shape", Kind::Choice(&["sphere", "plane", "gltf"]), Required),
        key("name", Kind::Text, Optional("none")),
        key("material", Kind::Text, RequiredFor(&["sphere", "plane"])),
        only("center", Kind::Vec3, vec3([0.0; 3]), &["sphere", "plane"]),
        only("radius", Kind::Float(Range::POSITIVE), Required, SPHERE),
        only("segments", Kind::Int { min: 3, max: TESSELLATION }, int(64), SPHERE),
        only("rings", Kind::Int { min: 2, max: TESSELLATION }, int(32), SPHERE),
        only("exact", Kind::Bool, boolean(true), SPHERE),
        only("normal", Kind::Direction, Required, PLANE),
        only("size", Kind::Float(Range::POSITIVE), Required, PLANE),
        // (2 M triangles at the most: a 4096² plane alone was 33 M, over the scene's limit)
        only("subdivisions", Kind::Int { min: 1, max: 1024 }, int(1), PLANE),
        only("path", Kind::Path, Required, GLTF),
        only("translation", Kind::Vec3, vec3([0.0; 3]), GLTF),
        only("rotation_deg", Kind::Vec3, vec3([0.0; 3]), GLTF),
        only("scale", Kind::Scale, vec3([1.0; 3]), GLTF),
        only("material_overrides", Kind::MaterialMap, Optional("none"), GLTF),
        key("capture_resolution", CAPTURE_SIZE, Optional("chosen from the object's size on screen")),
        key("capture_update", Kind::Update, name("every_frame")),
        key("capture", Kind::Bool, boolean(true)),
        key("animation", Kind::Table("animation"), Optional("static")),
    ],
};

const PERIODIC: &[&str] = &["orbit", "spin", "bounce"];

/// `objects[i].animation` and `capture_points[i].animation`.
const ANIMATION: Table = Table {
    name: "animation",
    array: false,
    selector: Some("kind"),
    keys: &[
        key("kind", Kind::Choice(&["orbit", "spin", "translate", "bounce"]), Required),
        only("center", Kind::Vec3, Required, &["orbit"]),
        only("axis", Kind::Direction, vec3([0.0, 1.0, 0.0]), PERIODIC),
        only("period_s", Kind::Float(Range::POSITIVE), Required, PERIODIC),
        only("phase_deg", Kind::Float(Range::ANY), float(0.0), PERIODIC),
        only("velocity", Kind::Vec3, Required, &["translate"]),
        only("amplitude", Kind::Float(Range::ANY), Required, &["bounce"]),
    ],
};

const LIGHTS: Table = Table {
    name: "lights",
    array: true,
    selector: Some("kind"),
    keys: &[
        key("kind", Kind::Choice(&["point", "directional"]), Required),
        only("position", Kind::Vec3, Required, &["point"]),
        only("direction", Kind::Direction, Required, &["directional"]),
        key("color", Kind::Color, vec3([1.0; 3])),
        key("intensity", Kind::Float(Range::NON_NEGATIVE), float(1.0)),
        // and not all zero (checked by the parser)
        only("attenuation", Kind::Color, vec3([1.0, 0.0, 0.0]), &["point"]),
    ],
};

const RENDER: Table = Table {
    name: "render",
    array: false,
    selector: None,
    keys: &[
        key("diffuse", Kind::Choice(DiffuseMethod::FILE_NAMES), name("sh")),
        key("background", Kind::Bool, boolean(true)),
        key("msaa", Kind::IntOf(&[1, 2, 4, 8]), int(4)),
        key("supersample", Kind::Int { min: 1, max: 8 }, int(1)),
        key("resolve", Kind::Choice(ResolveFilter::FILE_NAMES), name("box")),
        key("anisotropy", Kind::Int { min: 1, max: 16 }, int(1)),
        key("reflection_taps", Kind::IntOf(&[1, 4]), int(4)),
        key("specular_samples", Kind::IntOf(&[0, 16, 32, 64, 128, 256]), int(0)),
        key("rim_samples", Kind::IntOf(&[0, 16, 32, 64]), int(0)),
        key("parallax_steps", Kind::Int { min: 0, max: 32 }, int(4)),
        key("sphere_coverage", Kind::Bool, boolean(true)),
        key("edge_aa", Kind::Bool, boolean(false)),
        key("mesh_coverage", Kind::Bool, boolean(false)),
        key("dominant_light", Kind::Bool, boolean(true)),
        key("resolution_scale", Kind::Float(Range::closed(0.25, 1.0)), float(1.0)),
        key("quality", Kind::Choice(Quality::FILE_NAMES), name("auto")),
        key("error_budget", Kind::Float(Range::open_closed(0.0, 1.0)), float(0.2)),
        key("occlusion", Kind::Choice(OcclusionMode::FILE_NAMES), name("auto")),
        key("occlusion_samples", Kind::Int { min: 16, max: 16384 }, int(256)),
        key("occlusion_grid", Kind::Int { min: 1, max: 512 }, int(96)),
        key("local_light", Kind::Bool, boolean(false)),
    ],
};

const POST: Table = Table {
    name: "post",
    array: false,
    selector: None,
    keys: &[
        key("exposure", Kind::Choice(ExposureMode::FILE_NAMES), name("manual")),
        key("ev", Kind::Float(Range::ANY), float(0.0)),
        key("key", Kind::Float(Range::POSITIVE), float(0.18)),
        key("adapt_speed", Kind::Float(Range::NON_NEGATIVE), float(2.0)),
        key("tonemap", Kind::Choice(ToneMapper::FILE_NAMES), name("reinhard")),
        key("white_point", Kind::Float(Range::POSITIVE), float(4.0)),
        key("bloom", Kind::Bool, boolean(true)),
        key("bloom_threshold", Kind::Float(Range::NON_NEGATIVE), float(1.0)),
        key("bloom_knee", Kind::Float(Range::UNIT), float(0.5)),
        key("bloom_strength", Kind::Float(Range::UNIT), float(0.05)),
        key("bloom_levels", Kind::Int { min: 1, max: 8 }, int(5)),
        key("bloom_start_level", Kind::Int { min: 1, max: 8 }, int(2)),
        key("bloom_radius", Kind::Float(Range::open_closed(0.0, 16.0)), float(2.0)),
        key("bloom_weights", Kind::Floats, Need::Derived("1 for each of the bloom_levels")),
        key("bloom_mode", Kind::Choice(BloomMode::FILE_NAMES), name("add")),
        key("vignette", Kind::Float(Range::UNIT), float(0.3)),
        key("vignette_image", Kind::Path, Optional("none")),
    ],
};

const CAPTURE_POINTS: Table = Table {
    name: "capture_points",
    array: true,
    selector: None,
    keys: &[
        key("name", Kind::Text, Optional("none")),
        key("position", Kind::Vec3, Required),
        key("resolution", CAPTURE_SIZE, Optional("the renderer's default")),
        key("update", Kind::Update, name("every_frame")),
        // a point has no orientation: kind 'spin' is refused
        key("animation", Kind::Table("animation"), Optional("static")),
    ],
};

const SCENE_ANIMATION: Table = Table {
    name: "scene_animation",
    array: false,
    selector: None,
    keys: &[key("fps", Kind::Float(Range::POSITIVE), float(30.0))],
};

/// The top-level tables in file order, then the sub-tables they name. The top-level
/// `[animation]` table is `scene_animation` here (the name `animation` is the sub-table).
pub const TABLES: &[Table] =
    &[CAMERA, PROBE, AMBIENT, MATERIALS, OBJECTS, LIGHTS, RENDER, POST, CAPTURE_POINTS, SCENE_ANIMATION, ANIMATION];

/// Top-level table name in the file → schema table.
pub const TOP_LEVEL: &[(&str, &str)] = &[
    ("camera", "camera"),
    ("probe", "probe"),
    ("ambient", "ambient"),
    ("materials", "materials"),
    ("objects", "objects"),
    ("lights", "lights"),
    ("render", "render"),
    ("post", "post"),
    ("capture_points", "capture_points"),
    ("animation", "scene_animation"),
];

/// The schema table called `name`.
pub fn table(name: &str) -> &'static Table {
    TABLES.iter().find(|t| t.name == name).unwrap_or_else(|| panic!("no schema table '{name}'"))
}

/// The key `name` of table `table` (the parser asks only for keys that exist: a typo is caught by
/// the first test that parses a scene).
pub fn spec(table_name: &str, name: &str) -> &'static Key {
    table(table_name).key(name).unwrap_or_else(|| panic!("no key '{name}' in schema table '{table_name}'"))
}

/// The defaults of one table, for `Default` impls (a key without a default of that type is a
/// bug caught by the first test that builds the settings).
pub struct Defaults(pub &'static str);

impl Defaults {
    fn value(&self, name: &str) -> Value {
        match spec(self.0, name).need {
            Need::Default(v) => v,
            need => panic!("{}.{name} has no default ({need:?})", self.0),
        }
    }

    /// The default of number key `name`; panics if it has none.
    pub fn float(&self, name: &str) -> f64 {
        match self.value(name) {
            Value::Float(x) => x,
            v => panic!("{}.{name}: {v:?} is not a number", self.0),
        }
    }

    /// The default of integer key `name`; panics if it has none.
    pub fn uint(&self, name: &str) -> u32 {
        match self.value(name) {
            Value::Int(x) => x as u32,
            v => panic!("{}.{name}: {v:?} is not an integer", self.0),
        }
    }

    /// The default of bool key `name`; panics if it has none.
    pub fn boolean(&self, name: &str) -> bool {
        match self.value(name) {
            Value::Bool(x) => x,
            v => panic!("{}.{name}: {v:?} is not a bool", self.0),
        }
    }

    /// The default of choice key `name`, converted by `from_name` (a `from_file_name`); panics if
    /// it has none.
    pub fn choice<T>(&self, name: &str, from_name: fn(&str) -> Option<T>) -> T {
        match self.value(name) {
            Value::Str(s) => from_name(s).unwrap_or_else(|| panic!("{}.{name}: no value named '{s}'", self.0)),
            v => panic!("{}.{name}: {v:?} is not a name", self.0),
        }
    }
}

fn value_json(v: &Value) -> Json {
    match *v {
        Value::Float(x) => json!(x),
        Value::Int(x) => json!(x),
        Value::Bool(x) => json!(x),
        Value::Str(x) => json!(x),
        Value::Vec3(x) => json!(x),
    }
}

fn key_json(k: &Key) -> Json {
    let mut m = Map::new();
    let mut put = |name: &str, v: Json| {
        m.insert(name.to_string(), v);
    };
    match k.kind {
        Kind::Float(r) => {
            put("type", json!("float"));
            if r.min.is_finite() {
                put(if r.min_open { "gt" } else { "ge" }, json!(r.min));
            }
            if r.max.is_finite() {
                put(if r.max_open { "lt" } else { "le" }, json!(r.max));
            }
            put("rule", json!(r.rule()));
        }
        Kind::Int { min, max } => {
            put("type", json!("int"));
            put("ge", json!(min));
            put("le", json!(max));
        }
        Kind::IntOf(values) => {
            put("type", json!("int"));
            put("one_of", json!(values));
        }
        Kind::PowerOfTwo { min, max } => {
            put("type", json!("power_of_two"));
            put("ge", json!(min));
            put("le", json!(max));
        }
        Kind::Choice(names) => {
            put("type", json!("choice"));
            put("choices", json!(names));
        }
        Kind::Paths(n) => {
            put("type", json!("paths"));
            put("count", json!(n));
        }
        Kind::Table(t) => {
            put("type", json!("table"));
            put("table", json!(t));
        }
        kind => {
            let name = match kind {
                Kind::Bool => "bool",
                Kind::Text => "string",
                Kind::Path => "path",
                Kind::Vec3 => "vec3",
                Kind::Color => "color",
                Kind::Direction => "direction",
                Kind::Update => "update",
                Kind::Scale => "scale",
                Kind::Floats => "floats",
                _ => "material_map",
            };
            put("type", json!(name));
        }
    }
    match k.need {
        Need::Required => put("required", json!(true)),
        Need::RequiredFor(kinds) => put("required_for", json!(kinds)),
        Need::Default(v) => put("default", value_json(&v)),
        Need::Optional(meaning) => put("absent", json!(meaning)),
        Need::Derived(how) => put("derived", json!(how)),
    }
    if !k.applies.is_empty() {
        put("applies", json!(k.applies));
    }
    Json::Object(m)
}

/// The schema as the JSON document pytools reads (docs/scene-format.md, "The schema file").
pub fn to_json() -> String {
    let mut tables = Map::new();
    for t in TABLES {
        let keys: Map<String, Json> = t.keys.iter().map(|k| (k.name.to_string(), key_json(k))).collect();
        let mut table = Map::new();
        table.insert("array".into(), json!(t.array));
        if let Some(s) = t.selector {
            table.insert("selector".into(), json!(s));
        }
        table.insert("keys".into(), Json::Object(keys));
        tables.insert(t.name.to_string(), Json::Object(table));
    }
    let top: Map<String, Json> = TOP_LEVEL.iter().map(|(file, t)| (file.to_string(), json!(t))).collect();
    let doc = json!({
        "generated_by": "ibl schema (src/scene/schema.rs): do not edit by hand",
        "version": 1,
        "top_level": top,
        "exactly_one_of": { "probe": PROBE_SOURCES },
        "limits": crate::limits::table().into_iter().map(|(k, v)| (k.to_string(), json!(v))).collect::<Map<String, Json>>(),
        "update_rule": UPDATE_RULE,
        "shader_constants": crate::codes::shader_constants().into_iter().map(|(k, v)| (k, json!(v))).collect::<Map<String, Json>>(),
        "layouts": crate::probe::Layout::BY_NAME.iter().map(|(n, l)| (n.to_string(), json!(format!("{l:?}")))).collect::<Map<String, Json>>(),
        "tables": tables,
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    /// pytools reads the committed copy; it must be what this table writes.
    #[test]
    fn schema_file_is_current() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/pytools/pytools/scene_schema.json");
        let committed = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            committed == to_json(),
            "{path} is stale: run `cargo run -- schema --out pytools/pytools/scene_schema.json`"
        );
    }

    #[test]
    fn defaults_satisfy_their_own_rules() {
        for t in TABLES {
            for k in t.keys {
                let Need::Default(v) = k.need else { continue };
                let ok = match (k.kind, v) {
                    (Kind::Float(r), Value::Float(x)) => r.contains(x),
                    (Kind::Int { min, max }, Value::Int(x)) => (min..=max).contains(&x),
                    (Kind::IntOf(set), Value::Int(x)) => set.contains(&x),
                    (Kind::Bool, Value::Bool(_)) => true,
                    (Kind::Choice(names), Value::Str(s)) => names.contains(&s),
                    (Kind::Update, Value::Str(s)) => s == "every_frame",
                    (Kind::Vec3 | Kind::Scale, Value::Vec3(_)) => true,
                    (Kind::Color, Value::Vec3(c)) => c.iter().all(|&x| x >= 0.0),
                    (Kind::Direction, Value::Vec3(d)) => d.iter().any(|&x| x != 0.0),
                    _ => false,
                };
                assert!(ok, "{}.{}: default {v:?} does not fit {:?}", t.name, k.name, k.kind);
            }
            if let Some(s) = t.selector {
                let Kind::Choice(kinds) = t.key(s).expect("selector is a key").kind else { panic!("{s}") };
                for k in t.keys {
                    assert!(k.applies.iter().all(|a| kinds.contains(a)), "{}.{}", t.name, k.name);
                }
            }
        }
    }

    #[test]
    fn ranges_say_their_rule() {
        assert_eq!(Range::POSITIVE.rule(), "> 0");
        assert_eq!(Range::NON_NEGATIVE.rule(), ">= 0");
        assert_eq!(Range::open_closed(0.0, 16.0).rule(), "in (0, 16]");
        assert!(!Range::POSITIVE.contains(0.0) && Range::NON_NEGATIVE.contains(0.0));
        assert!(!Range::ANY.contains(f64::NAN) && !Range::ANY.contains(f64::INFINITY));
    }

    // ---- the parser against the schema: every default, range, choice and required key --------

    use crate::scene::{parse_scene, ExplicitKeys, PostSettings, RenderSettings, Scene};
    use std::path::Path;

    const CAMERA_LINES: &str = "position = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n";

    /// The required keys of `table` (with selector value `kind`) as file lines.
    fn base(table: &str, kind: Option<&str>) -> Vec<(String, String)> {
        let lines: &[(&str, &str)] = match (table, kind) {
            ("camera", _) => &[
                ("position", "[0, 0, 4]"),
                ("look_at", "[0, 0, 0]"),
                ("fov_y_deg", "35"),
                ("width", "8"),
                ("height", "8"),
            ],
            ("probe", _) => &[("path", "\"p.hdr\"")],
            ("materials", _) => &[("name", "\"m\"")],
            ("objects", Some("sphere")) => &[("shape", "\"sphere\""), ("material", "\"m\""), ("radius", "1")],
            ("objects", Some("plane")) => {
                &[("shape", "\"plane\""), ("material", "\"m\""), ("normal", "[0, 1, 0]"), ("size", "2")]
            }
            ("objects", Some("gltf")) => &[("shape", "\"gltf\""), ("path", "\"m.glb\"")],
            ("animation", Some("orbit")) => &[("kind", "\"orbit\""), ("center", "[0, 0, 0]"), ("period_s", "2")],
            ("animation", Some("spin")) => &[("kind", "\"spin\""), ("period_s", "2")],
            ("animation", Some("translate")) => &[("kind", "\"translate\""), ("velocity", "[1, 0, 0]")],
            ("animation", Some("bounce")) => &[("kind", "\"bounce\""), ("amplitude", "1"), ("period_s", "2")],
            ("lights", Some("point")) => &[("kind", "\"point\""), ("position", "[0, 3, 0]")],
            ("lights", Some("directional")) => &[("kind", "\"directional\""), ("direction", "[0, -1, 0]")],
            ("capture_points", _) => &[("position", "[1, 1, 1]")],
            _ => &[],
        };
        lines.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
    }

    /// A whole scene with `lines` as the body of `table`.
    fn document(table: &str, lines: &[(String, String)]) -> String {
        let body: String = lines.iter().map(|(k, v)| format!("{k} = {v}\n")).collect();
        let head = format!("[[materials]]\nname = \"m\"\n");
        match table {
            "camera" => format!("[camera]\n{body}"),
            "materials" => format!("[camera]\n{CAMERA_LINES}[[materials]]\n{body}"),
            "animation" => format!(
                "[camera]\n{CAMERA_LINES}{head}[[objects]]\nshape = \"sphere\"\nmaterial = \"m\"\nradius = 1\n\
                 [objects.animation]\n{body}"
            ),
            "scene_animation" => format!("[camera]\n{CAMERA_LINES}[animation]\n{body}"),
            t if table_of(t).array => format!("[camera]\n{CAMERA_LINES}{head}[[{t}]]\n{body}"),
            t => format!("[camera]\n{CAMERA_LINES}{head}[{t}]\n{body}"),
        }
    }

    fn table_of(name: &str) -> &'static Table {
        table(name)
    }

    fn parse(text: &str) -> Result<Scene, String> {
        parse_scene(text, Path::new("s.toml")).map_err(|e| e.to_string())
    }

    /// The scene without what records how it was written.
    fn content(mut s: Scene) -> String {
        s.source_hash.clear();
        s.render.explicit = ExplicitKeys::default();
        format!("{s:?}")
    }

    fn literal(v: Value) -> String {
        match v {
            Value::Float(x) => format!("{x:?}"),
            Value::Int(x) => x.to_string(),
            Value::Bool(b) => b.to_string(),
            Value::Str(s) => format!("\"{s}\""),
            Value::Vec3(v) => format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]),
        }
    }

    /// A valid value other than the default.
    fn other(kind: Kind, d: Value) -> String {
        match (kind, d) {
            (Kind::Float(r), Value::Float(x)) => {
                let v = [x * 0.5, x + 0.5, x - 0.5].into_iter().find(|&v| v != x && r.contains(v)).expect("a value");
                format!("{v:?}")
            }
            (Kind::Int { min, max }, Value::Int(x)) => if x != min { min } else { max }.to_string(),
            (Kind::IntOf(set), Value::Int(x)) => set.iter().find(|&&v| v != x).expect("a value").to_string(),
            (Kind::Bool, Value::Bool(b)) => (!b).to_string(),
            (Kind::Choice(names), Value::Str(s)) => format!("\"{}\"", names.iter().find(|&&n| n != s).expect("a name")),
            (Kind::Update, _) => "2".into(),
            (Kind::Scale, _) => "2.0".into(),
            (Kind::Direction, _) => "[1.0, 0.0, 0.0]".into(),
            (_, Value::Vec3(_)) => "[0.25, 0.5, 0.75]".into(),
            (k, v) => panic!("no other value for {k:?} {v:?}"),
        }
    }

    /// Every (table, selector value) a key can be tried in.
    fn contexts() -> Vec<(&'static Table, Option<&'static str>)> {
        let mut out = vec![];
        for t in TABLES {
            match t.selector.and_then(|s| t.key(s)).map(|k| k.kind) {
                Some(Kind::Choice(kinds)) => out.extend(kinds.iter().map(|k| (t, Some(*k)))),
                _ => out.push((t, None)),
            }
        }
        out
    }

    /// The keys of a context that are not in its base lines.
    fn extra_keys(t: &'static Table, kind: Option<&str>) -> Vec<&'static Key> {
        let base = base(t.name, kind);
        t.keys.iter().filter(|k| t.keys_for(kind).contains(&k.name) && !base.iter().any(|(b, _)| b == k.name)).collect()
    }

    fn with(t: &Table, kind: Option<&str>, name: &str, value: &str) -> String {
        let mut lines = base(t.name, kind);
        lines.push((name.to_string(), value.to_string()));
        document(t.name, &lines)
    }

    #[test]
    fn every_context_parses_as_written() {
        for (t, kind) in contexts() {
            let text = document(t.name, &base(t.name, kind));
            parse(&text).unwrap_or_else(|e| panic!("{}/{kind:?}: {e}\n{text}", t.name));
        }
    }

    /// Leaving a key out means its default; setting another valid value changes the scene (the
    /// parser reads the key).
    #[test]
    fn the_parser_applies_every_default() {
        let mut checked = 0;
        for (t, kind) in contexts() {
            let absent = content(parse(&document(t.name, &base(t.name, kind))).unwrap());
            for k in extra_keys(t, kind) {
                let Need::Default(d) = k.need else { continue };
                let at = format!("{}.{} ({kind:?})", t.name, k.name);
                let given = parse(&with(t, kind, k.name, &literal(d))).unwrap_or_else(|e| panic!("{at}: {e}"));
                assert_eq!(content(given), absent, "{at}: absent differs from the default {d:?}");
                let changed = parse(&with(t, kind, k.name, &other(k.kind, d))).unwrap_or_else(|e| panic!("{at}: {e}"));
                assert_ne!(content(changed), absent, "{at}: the parser ignores the key");
                checked += 1;
            }
        }
        assert!(checked > 60, "{checked}");
    }

    /// Each range's ends: closed ends accepted, open ends and values beyond refused.
    #[test]
    fn the_parser_enforces_every_range() {
        let mut checked = 0;
        for (t, kind) in contexts() {
            for k in t.keys.iter().filter(|k| t.keys_for(kind).contains(&k.name)) {
                let at = format!("{}.{} ({kind:?})", t.name, k.name);
                let mut cases: Vec<(String, bool)> = vec![];
                match k.kind {
                    Kind::Float(r) => {
                        for (end, open, outward) in [(r.min, r.min_open, -1.0), (r.max, r.max_open, 1.0)] {
                            if end.is_finite() {
                                cases.push((format!("{end:?}"), !open));
                                cases.push((format!("{:?}", end + outward * (end.abs() * 1e-3 + 1e-3)), false));
                            }
                        }
                        cases.push(("nan".into(), false));
                        cases.push(("inf".into(), false));
                    }
                    Kind::Int { min, max } => {
                        cases.extend([(min.to_string(), true), (max.to_string(), true)]);
                        cases.extend([((min - 1).to_string(), false), ((max + 1).to_string(), false)]);
                    }
                    Kind::IntOf(set) => {
                        cases.extend(set.iter().map(|v| (v.to_string(), true)));
                        cases.extend((0..10).filter(|v| !set.contains(v)).map(|v| (v.to_string(), false)));
                    }
                    Kind::PowerOfTwo { min, max } => {
                        cases.extend([(min.to_string(), true), (max.to_string(), true)]);
                        cases.extend(
                            [(min / 2, false), (max * 2, false), (min + 1, false)].map(|(v, ok)| (v.to_string(), ok)),
                        );
                    }
                    Kind::Choice(names) => {
                        cases.extend(names.iter().map(|n| (format!("\"{n}\""), true)));
                        cases.push(("\"bogus\"".into(), false));
                    }
                    Kind::Text => cases.push(("\"\"".into(), false)),
                    _ => continue,
                }
                if t.selector == Some(k.name) {
                    continue; // changing the selector changes the context
                }
                for (value, mut ok) in cases {
                    // rules between keys: layout 'faces' goes with `faces = [...]`, not `path`
                    if t.name == "probe" && value == "\"faces\"" {
                        ok = false;
                    }
                    let text = with(t, kind, k.name, &value);
                    let text = if base(t.name, kind).iter().any(|(b, _)| b == k.name) {
                        let lines: Vec<_> = base(t.name, kind)
                            .into_iter()
                            .map(|(b, v)| if b == k.name { (b, value.clone()) } else { (b, v) })
                            .collect();
                        document(t.name, &lines)
                    } else {
                        text
                    };
                    // an irradiance map needs a prefiltered folder: a rule between keys
                    let text = if value == "\"irradiance-map\"" {
                        text.replace("[render]\n", "[probe]\npath = \"p.hdr\"\nprefiltered = \"pre\"\n[render]\n")
                    } else {
                        text
                    };
                    let r = parse(&text);
                    assert_eq!(r.is_ok(), ok, "{at} = {value}: {r:?}", r = r.as_ref().map(|_| ()));
                    if let Err(e) = r {
                        assert!(e.contains(k.name), "{at} = {value}: the message does not name the key: {e}");
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 150, "{checked}");
    }

    #[test]
    fn the_parser_requires_every_required_key() {
        for (t, kind) in contexts() {
            for k in t.keys {
                let required = match k.need {
                    Need::Required => t.keys_for(kind).contains(&k.name),
                    Need::RequiredFor(kinds) => kind.is_some_and(|s| kinds.contains(&s)),
                    _ => false,
                };
                if !required || t.selector == Some(k.name) {
                    continue;
                }
                let lines: Vec<_> = base(t.name, kind).into_iter().filter(|(b, _)| b != k.name).collect();
                let e = parse(&document(t.name, &lines)).err();
                let at = format!("{}.{} ({kind:?})", t.name, k.name);
                assert!(
                    e.as_ref().is_some_and(|e| e.contains(k.name)),
                    "{at}: missing key accepted or not named: {e:?}"
                );
            }
        }
    }

    /// `RenderSettings::default()` and `PostSettings::default()` are a scene's without the tables.
    #[test]
    fn settings_defaults_are_the_schemas() {
        let s = parse(&format!("[camera]\n{CAMERA_LINES}")).unwrap();
        assert_eq!(s.render, RenderSettings { explicit: ExplicitKeys::default(), ..RenderSettings::default() });
        assert_eq!(s.post, PostSettings::default());
    }
}
