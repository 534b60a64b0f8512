//! Direction ↔ texel mappings: the Rust port of `docs/conventions.md`.
//!
//! The WGSL (`shaders/common.wgsl`) and Python (`pytools/layouts.py`) ports implement the same
//! document and are tested against these functions, so any change here must go there too.
//!
//! The public API is f32 (glam `Vec2`/`Vec3`); the maths runs in f64 so that round trips stay
//! well below texel precision. Input directions are normalised first (the document assumes
//! unit vectors); a zero vector is treated as −Z. Where the document writes `acos(y)` we use
//! the equal `atan2(√(x² + z²), y)`, which keeps full precision near the poles.
//!
//! Coordinate spaces used below:
//! - *uv*: normalised image coordinates, pixel (i, j) centred at ((i + ½)/W, (j + ½)/H).
//! - *cross pixel*: continuous pixel coordinates in the whole cross image, pixel (i, j)
//!   covering [i, i + 1) × [j, j + 1) (centre at (i + ½, j + ½)).
//! - *strip pixel*: OpenEXR pixel-centre coordinates, pixel (i, j) centred at (i, j).

use std::f64::consts::PI;
use std::fmt;

use glam::{DVec2, DVec3, Vec2, Vec3};

pub use crate::codes::Layout;

impl Layout {
    /// Parse a layout name: `latlong`, `angular`, `sphere`, `cross`, `vcross`, `hcross`,
    /// `strip`, `faces` (case-insensitive).
    ///
    /// `cross` parses as [`Layout::VerticalCross`]; like any explicit cross it is resolved by
    /// the image shape in [`validate_shape`] (a 3:4 image can only be a vertical cross and a
    /// 4:3 one only a horizontal cross, so nothing is guessed).
    pub fn parse(name: &str) -> Result<Layout, String> {
        let name_lower = name.trim().to_ascii_lowercase();
        match Layout::BY_NAME.iter().find(|(n, _)| *n == name_lower) {
            Some(&(_, layout)) => Ok(layout),
            None => Err(format!("unknown layout {name:?} (expected {})", Layout::FILE_NAMES.join(", "))),
        }
    }

    /// Every name [`Layout::parse`] accepts and the layout it means (`cross` is `vcross`).
    pub const BY_NAME: [(&'static str, Layout); 8] = [
        ("latlong", Layout::LatLong),
        ("angular", Layout::Angular),
        ("sphere", Layout::Sphere),
        ("cross", Layout::VerticalCross),
        ("vcross", Layout::VerticalCross),
        ("hcross", Layout::HorizontalCross),
        ("strip", Layout::Strip),
        ("faces", Layout::Faces),
    ];

    /// The names of [`Layout::BY_NAME`] (the scene schema's `probe.layout` choices).
    pub const FILE_NAMES: &'static [&'static str] = &{
        let mut names = [""; 8];
        let mut i = 0;
        while i < names.len() {
            names[i] = Layout::BY_NAME[i].0;
            i += 1;
        }
        names
    };

    /// The name [`Layout::parse`] accepts.
    pub fn name(self) -> &'static str {
        match self {
            Layout::LatLong => "latlong",
            Layout::Angular => "angular",
            Layout::Sphere => "sphere",
            Layout::VerticalCross => "vcross",
            Layout::HorizontalCross => "hcross",
            Layout::Strip => "strip",
            Layout::Faces => "faces",
        }
    }

    /// Edge length N of one cube face for the cube layouts, for an image of this size.
    pub fn face_size(self, width: u32, height: u32) -> Option<u32> {
        match self {
            Layout::VerticalCross => Some(width / 3),
            Layout::HorizontalCross => Some(height / 3),
            Layout::Strip | Layout::Faces => Some(width),
            _ => None,
        }
        .filter(|_| width > 0 && height > 0)
    }
}

impl fmt::Display for Layout {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Layout {
    type Err = String;
    fn from_str(s: &str) -> Result<Layout, String> {
        Layout::parse(s)
    }
}

impl TryFrom<String> for Layout {
    type Error = String;
    fn try_from(s: String) -> Result<Layout, String> {
        Layout::parse(&s)
    }
}

impl From<Layout> for String {
    fn from(l: Layout) -> String {
        l.name().to_string()
    }
}

fn is_vcross(w: u32, h: u32) -> bool {
    w.is_multiple_of(3) && 4 * (w as u64) == 3 * (h as u64)
}
fn is_hcross(w: u32, h: u32) -> bool {
    h.is_multiple_of(3) && 3 * (w as u64) == 4 * (h as u64)
}
fn is_strip(w: u32, h: u32) -> bool {
    h as u64 == 6 * w as u64
}

/// Layout from the shape alone: 2:1 lat-long, 3:4 vertical cross, 4:3 horizontal cross,
/// 1:6 OpenEXR strip. Square images (angular or mirror ball) must be named explicitly.
pub fn detect_layout(width: u32, height: u32) -> Result<Layout, String> {
    let (w, h) = (width, height);
    if w == 0 || h == 0 {
        Err(format!("image is {w}x{h}, which is empty"))
    } else if w as u64 == 2 * h as u64 {
        Ok(Layout::LatLong)
    } else if is_vcross(w, h) {
        Ok(Layout::VerticalCross)
    } else if is_hcross(w, h) {
        Ok(Layout::HorizontalCross)
    } else if is_strip(w, h) {
        Ok(Layout::Strip)
    } else if w == h {
        Err("square image is ambiguous (angular or sphere): set layout".to_string())
    } else {
        Err(format!(
            "cannot detect the layout of a {w}x{h} image (expected 2:1 latlong, 3:4 or 4:3 \
             cross, 1:6 strip, or a square angular/sphere map with layout set)"
        ))
    }
}

/// Check an explicitly chosen layout against the image shape; returns the layout to use.
/// Either cross layout is accepted for either cross shape and resolved by it.
pub fn validate_shape(layout: Layout, width: u32, height: u32) -> Result<Layout, String> {
    let (w, h) = (width, height);
    let need = |what: &str| Err(format!("layout '{}' needs {what}, got {w}x{h}", shape_name(layout)));
    if w == 0 || h == 0 {
        return need("a non-empty image");
    }
    match layout {
        Layout::LatLong if w as u64 == 2 * h as u64 => Ok(layout),
        Layout::LatLong => need("a 2:1 image"),
        Layout::Angular | Layout::Sphere if w == h => Ok(layout),
        Layout::Angular | Layout::Sphere => need("a square image"),
        Layout::VerticalCross | Layout::HorizontalCross if is_vcross(w, h) => Ok(Layout::VerticalCross),
        Layout::VerticalCross | Layout::HorizontalCross if is_hcross(w, h) => Ok(Layout::HorizontalCross),
        Layout::VerticalCross | Layout::HorizontalCross => need("a 3:4 or 4:3 image"),
        Layout::Strip | Layout::Faces if is_strip(w, h) => Ok(layout),
        Layout::Strip | Layout::Faces => need("a 1:6 image (N x 6N)"),
    }
}

/// Name used in shape errors: the crosses are one user-facing choice.
fn shape_name(layout: Layout) -> &'static str {
    match layout {
        Layout::VerticalCross | Layout::HorizontalCross => "cross",
        other => other.name(),
    }
}

// ---------------------------------------------------------------------------------------
// Helpers

/// Unit f64 direction; a zero or non-finite vector becomes −Z so every function stays finite.
pub(crate) fn unit(d: Vec3) -> DVec3 {
    let d = d.as_dvec3();
    let len = d.length();
    if len > 0.0 && len.is_finite() {
        d / len
    } else {
        DVec3::NEG_Z
    }
}

fn to_vec3(d: DVec3) -> Vec3 {
    d.normalize_or(DVec3::NEG_Z).as_vec3()
}

/// Face of the largest |component|, ties broken x, then y, then z (as GPUs and OpenEXR do).
/// Returns the face index (+X, −X, +Y, −Y, +Z, −Z) and the |component| m.
fn major_axis(d: DVec3) -> (u32, f64) {
    let a = d.abs();
    if a.x >= a.y && a.x >= a.z {
        (if d.x >= 0.0 { 0 } else { 1 }, a.x)
    } else if a.y >= a.z {
        (if d.y >= 0.0 { 2 } else { 3 }, a.y)
    } else {
        (if d.z >= 0.0 { 4 } else { 5 }, a.z)
    }
}

// ---------------------------------------------------------------------------------------
// Lat-long

/// Direction → lat-long uv. u in [0, 1) (u = 0.5 faces +Z, 0.25 faces +X), v = 0 at +Y.
pub fn latlong_uv(d: Vec3) -> Vec2 {
    let uv = latlong_uv_f64(unit(d)).as_vec2();
    // f32 rounding can turn u = 1 − ε into exactly 1; the document wants [0, 1).
    if uv.x >= 1.0 {
        Vec2::new(0.0, uv.y)
    } else {
        uv
    }
}

pub(crate) fn latlong_uv_f64(d: DVec3) -> DVec2 {
    let mut u = d.x.atan2(-d.z) / (2.0 * PI);
    if u < 0.0 {
        u += 1.0;
    }
    if u >= 1.0 {
        u = 0.0;
    }
    let theta = d.x.hypot(d.z).atan2(d.y);
    DVec2::new(u, theta / PI)
}

/// Lat-long uv → direction: φ = 2πu, θ = πv, d = (sin θ sin φ, cos θ, −sin θ cos φ).
pub fn latlong_dir(uv: Vec2) -> Vec3 {
    to_vec3(latlong_dir_f64(uv.as_dvec2()))
}

pub(crate) fn latlong_dir_f64(uv: DVec2) -> DVec3 {
    let (sin_phi, cos_phi) = (2.0 * PI * uv.x).sin_cos();
    let (sin_theta, cos_theta) = (PI * uv.y).sin_cos();
    DVec3::new(sin_theta * sin_phi, cos_theta, -sin_theta * cos_phi)
}

// ---------------------------------------------------------------------------------------
// Angular map

/// Direction → angular-map uv. The centre is −Z, right +X, up +Y; +Z maps to the bottom of
/// the rim, (0.5, 1).
pub fn angular_uv(d: Vec3) -> Vec2 {
    angular_uv_f64(unit(d)).as_vec2()
}

pub(crate) fn angular_uv_f64(d: DVec3) -> DVec2 {
    let s = d.x.hypot(d.y);
    let (a, b) = if s == 0.0 {
        // The 0/0 of the formula: −Z is the centre, +Z (the whole rim) its bottom point.
        if d.z < 0.0 {
            (0.0, 0.0)
        } else {
            (0.0, -1.0)
        }
    } else {
        // r = acos(−z) / (π s), with acos(−z) written as atan2(s, −z) for precision.
        let r = s.atan2(-d.z) / (PI * s);
        (d.x * r, d.y * r)
    };
    DVec2::new((a + 1.0) / 2.0, (1.0 - b) / 2.0)
}

/// Angular-map uv → direction; `None` outside the unit disc.
pub fn angular_dir(uv: Vec2) -> Option<Vec3> {
    angular_dir_f64(uv.as_dvec2()).map(to_vec3)
}

pub(crate) fn angular_dir_f64(uv: DVec2) -> Option<DVec3> {
    let (a, b) = (2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    let rho = a.hypot(b);
    if rho > 1.0 || !rho.is_finite() {
        return None;
    }
    if rho == 0.0 {
        return Some(DVec3::NEG_Z);
    }
    let (sin_t, cos_t) = (PI * rho).sin_cos();
    Some(DVec3::new(a / rho * sin_t, b / rho * sin_t, -cos_t))
}

// ---------------------------------------------------------------------------------------
// Mirror ball

/// Direction → mirror-ball uv (stable form of the formula of docs/dissertation.md, §5.3.1). −Z is
/// the centre; within `1 − z < 1e-6` of +Z the rim point (0.5, 1) is returned.
pub fn sphere_uv(d: Vec3) -> Vec2 {
    sphere_uv_f64(unit(d)).as_vec2()
}

pub(crate) fn sphere_uv_f64(d: DVec3) -> DVec2 {
    // 1 − z without cancellation near +Z: (x² + y²)/(1 + z).
    let one_minus_z = if d.z > 0.0 { (d.x * d.x + d.y * d.y) / (1.0 + d.z) } else { 1.0 - d.z };
    if one_minus_z < 1e-6 {
        return DVec2::new(0.5, 1.0);
    }
    let r = 1.0 / (2.0 * (2.0 * one_minus_z).sqrt());
    DVec2::new(0.5 + r * d.x, 0.5 - r * d.y)
}

/// Mirror-ball uv → direction; `None` outside the ball.
pub fn sphere_dir(uv: Vec2) -> Option<Vec3> {
    sphere_dir_f64(uv.as_dvec2()).map(to_vec3)
}

pub(crate) fn sphere_dir_f64(uv: DVec2) -> Option<DVec3> {
    let (a, b) = (2.0 * uv.x - 1.0, 1.0 - 2.0 * uv.y);
    let rho = a.hypot(b);
    if rho > 1.0 || !rho.is_finite() {
        return None;
    }
    if rho == 0.0 {
        return Some(DVec3::NEG_Z);
    }
    let (sin_t, cos_t) = (2.0 * rho.asin()).sin_cos();
    Some(DVec3::new(a / rho * sin_t, b / rho * sin_t, -cos_t))
}

// ---------------------------------------------------------------------------------------
// GPU cube map

/// Direction → (face index, face uv) in the WebGPU/Vulkan cube convention.
pub fn cube_face_uv(d: Vec3) -> (u32, Vec2) {
    let (face, uv) = cube_face_uv_f64(unit(d));
    (face, uv.as_vec2())
}

pub(crate) fn cube_face_uv_f64(d: DVec3) -> (u32, DVec2) {
    let (face, m) = major_axis(d);
    let p = d / m;
    // Invert the table in docs/conventions.md for (sc, tc).
    let (sc, tc) = match face {
        0 => (-p.z, -p.y),
        1 => (p.z, -p.y),
        2 => (p.x, p.z),
        3 => (p.x, -p.z),
        4 => (p.x, -p.y),
        _ => (-p.x, -p.y),
    };
    (face, DVec2::new((sc + 1.0) / 2.0, (tc + 1.0) / 2.0))
}

/// (face, face uv) → unit direction in the GPU cube convention. Faces above 5 are taken
/// modulo 6.
pub fn cube_dir(face: u32, uv: Vec2) -> Vec3 {
    to_vec3(cube_dir_f64(face, uv.as_dvec2()))
}

pub(crate) fn cube_dir_f64(face: u32, uv: DVec2) -> DVec3 {
    let (sc, tc) = (2.0 * uv.x - 1.0, 2.0 * uv.y - 1.0);
    match face % 6 {
        0 => DVec3::new(1.0, -tc, -sc),
        1 => DVec3::new(-1.0, -tc, sc),
        2 => DVec3::new(sc, 1.0, tc),
        3 => DVec3::new(sc, -1.0, -tc),
        4 => DVec3::new(sc, -tc, 1.0),
        _ => DVec3::new(-sc, -tc, -1.0),
    }
}

/// Exact solid angle of texel (i, j) of a cube face with `face_size`² texels.
pub fn cube_texel_solid_angle(face_size: u32, i: u32, j: u32) -> f64 {
    // A(x, y): solid angle of the face-plane rectangle from (0, 0) to (x, y) at distance 1.
    fn area(x: f64, y: f64) -> f64 {
        (x * y).atan2((x * x + y * y + 1.0).sqrt())
    }
    let n = face_size.max(1) as f64;
    let x0 = 2.0 * i as f64 / n - 1.0;
    let x1 = 2.0 * (i + 1) as f64 / n - 1.0;
    let y0 = 2.0 * j as f64 / n - 1.0;
    let y1 = 2.0 * (j + 1) as f64 / n - 1.0;
    area(x0, y0) - area(x0, y1) - area(x1, y0) + area(x1, y1)
}

// ---------------------------------------------------------------------------------------
// Crosses (s, t run −1 → 1 left → right and bottom → top inside each cell)

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Cross {
    Vertical,
    Horizontal,
}

impl Cross {
    /// (columns, rows) of the cell grid.
    pub(crate) fn grid(self) -> (u32, u32) {
        match self {
            Cross::Vertical => (3, 4),
            Cross::Horizontal => (4, 3),
        }
    }

    /// (row, col) of a face's cell.
    pub(crate) fn cell(self, face: u32) -> (u32, u32) {
        match (self, face) {
            (_, 2) => (0, 1),
            (_, 1) => (1, 0),
            (_, 5) => (1, 1),
            (_, 0) => (1, 2),
            (_, 3) => (2, 1),
            (Cross::Vertical, _) => (3, 1),
            (Cross::Horizontal, _) => (1, 3),
        }
    }

    /// Face stored in cell (row, col), if any.
    fn face_at(self, row: u32, col: u32) -> Option<u32> {
        (0..6).find(|&f| self.cell(f) == (row, col))
    }

    /// (s, t) of a direction on its face (the tables in docs/conventions.md, inverted).
    fn face_st(self, face: u32, p: DVec3) -> (f64, f64) {
        match (self, face) {
            (_, 2) => (p.x, p.z),
            (_, 1) => (-p.z, p.y),
            (_, 5) => (p.x, p.y),
            (_, 0) => (p.z, p.y),
            (_, 3) => (p.x, -p.z),
            (Cross::Vertical, _) => (p.x, -p.y), // +Z, stored rotated 180°
            (Cross::Horizontal, _) => (-p.x, p.y),
        }
    }

    fn face_dir(self, face: u32, s: f64, t: f64) -> DVec3 {
        match (self, face) {
            (_, 2) => DVec3::new(s, 1.0, t),
            (_, 1) => DVec3::new(-1.0, t, -s),
            (_, 5) => DVec3::new(s, t, -1.0),
            (_, 0) => DVec3::new(1.0, t, s),
            (_, 3) => DVec3::new(s, -1.0, -t),
            (Cross::Vertical, _) => DVec3::new(s, -t, 1.0),
            (Cross::Horizontal, _) => DVec3::new(-s, t, 1.0),
        }
    }

    /// Direction → (face, cross pixel position).
    pub(crate) fn locate(self, d: DVec3, n: u32) -> (u32, DVec2) {
        let (face, m) = major_axis(d);
        let (s, t) = self.face_st(face, d / m);
        let (row, col) = self.cell(face);
        let n = n as f64;
        let x = col as f64 * n + (s + 1.0) / 2.0 * n;
        let y = row as f64 * n + (1.0 - t) / 2.0 * n;
        (face, DVec2::new(x, y))
    }

    /// Cross pixel position → direction, `None` in the unused cells and outside the image.
    /// A position on a cell border belongs to whichever neighbouring cell holds a face, so
    /// every point that `locate` returns maps back.
    pub(crate) fn direction(self, p: DVec2, n: u32) -> Option<DVec3> {
        const ON_BORDER: f64 = 1e-4; // pixels
        let (cols, rows) = self.grid();
        let nf = n.max(1) as f64;
        if !(p.x.is_finite() && p.y.is_finite()) {
            return None;
        }
        let (cx, cy) = ((p.x / nf).floor(), (p.y / nf).floor());
        let (fx, fy) = (p.x - cx * nf, p.y - cy * nf);
        let mut candidates = vec![(cy, cx)];
        if fx < ON_BORDER {
            candidates.push((cy, cx - 1.0));
        }
        if fy < ON_BORDER {
            candidates.push((cy - 1.0, cx));
        }
        if fx < ON_BORDER && fy < ON_BORDER {
            candidates.push((cy - 1.0, cx - 1.0));
        }
        for (row, col) in candidates {
            if row < 0.0 || col < 0.0 || row >= rows as f64 || col >= cols as f64 {
                continue;
            }
            if let Some(face) = self.face_at(row as u32, col as u32) {
                let s = (2.0 * (p.x - col * nf) / nf - 1.0).clamp(-1.0, 1.0);
                let t = (1.0 - 2.0 * (p.y - row * nf) / nf).clamp(-1.0, 1.0);
                return Some(self.face_dir(face, s, t));
            }
        }
        None
    }
}

/// Direction → vertical-cross pixel position (continuous, pixel (i, j) centred at
/// (i + ½, j + ½)) in the 3N × 4N image.
pub fn vcross_pixel(d: Vec3, face_size: u32) -> Vec2 {
    Cross::Vertical.locate(unit(d), face_size).1.as_vec2()
}

/// Vertical-cross pixel position → direction; `None` in the unused cells.
pub fn vcross_dir(p: Vec2, face_size: u32) -> Option<Vec3> {
    Cross::Vertical.direction(p.as_dvec2(), face_size).map(to_vec3)
}

/// Direction → horizontal-cross pixel position in the 4N × 3N image (as [`vcross_pixel`]).
pub fn hcross_pixel(d: Vec3, face_size: u32) -> Vec2 {
    Cross::Horizontal.locate(unit(d), face_size).1.as_vec2()
}

/// Horizontal-cross pixel position → direction; `None` in the unused cells.
pub fn hcross_dir(p: Vec2, face_size: u32) -> Option<Vec3> {
    Cross::Horizontal.direction(p.as_dvec2(), face_size).map(to_vec3)
}

// ---------------------------------------------------------------------------------------
// OpenEXR strip (ImfEnvmap.cpp)

/// Direction → (face, strip pixel-centre position).
pub(crate) fn strip_locate(d: DVec3, n: u32) -> (u32, DVec2) {
    let (face, m) = major_axis(d);
    let p = d / m;
    // (a, b) per face, then positions scaled centre-to-centre by M = N − 1.
    let (a, b) = match face {
        0 | 1 => ((p.y + 1.0) / 2.0, (p.z + 1.0) / 2.0),
        2 | 3 => ((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0),
        _ => ((p.x + 1.0) / 2.0, (p.y + 1.0) / 2.0),
    };
    let mm = n.max(1) as f64 - 1.0;
    let (aa, bb) = (a * mm, b * mm);
    let (px, py) = match face {
        0 => (bb, mm - aa),
        1 => (mm - bb, mm - aa),
        2 => (aa, mm - bb),
        3 => (aa, bb),
        4 => (mm - aa, mm - bb),
        _ => (aa, mm - bb),
    };
    (face, DVec2::new(px, face as f64 * n as f64 + py))
}

/// Direction → OpenEXR cube-strip position in pixel-centre coordinates (pixel (i, j) at
/// (i, j)) in the N × 6N image.
pub fn strip_pixel(d: Vec3, face_size: u32) -> Vec2 {
    strip_locate(unit(d), face_size).1.as_vec2()
}

pub(crate) fn strip_dir_f64(p: DVec2, n: u32) -> DVec3 {
    let nf = n.max(1) as f64;
    let mm = nf - 1.0;
    // Face k owns rows kN … kN + N − 1, i.e. centres within half a pixel of them.
    let face = ((p.y + 0.5) / nf).floor().clamp(0.0, 5.0) as u32;
    let (px, py) = (p.x, p.y - face as f64 * nf);
    // Invert the per-face pixel placement to (A, B), then (a, b) in [0, 1].
    let (aa, bb) = match face {
        0 => (mm - py, px),
        1 => (mm - py, mm - px),
        2 => (px, mm - py),
        3 => (px, py),
        4 => (mm - px, mm - py),
        _ => (px, mm - py),
    };
    let (a, b) = if mm > 0.0 { (aa / mm, bb / mm) } else { (0.5, 0.5) };
    let (a, b) = (2.0 * a - 1.0, 2.0 * b - 1.0);
    let sign = if face.is_multiple_of(2) { 1.0 } else { -1.0 };
    match face {
        0 | 1 => DVec3::new(sign, a, b),
        2 | 3 => DVec3::new(a, sign, b),
        _ => DVec3::new(a, b, sign),
    }
}

/// OpenEXR cube-strip pixel-centre position → direction (inverse of [`strip_pixel`]).
/// Rows are assigned to faces by their nearest pixel centre.
pub fn strip_dir(p: Vec2, face_size: u32) -> Vec3 {
    to_vec3(strip_dir_f64(p.as_dvec2(), face_size))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic RNG (SplitMix64), so failures reproduce.
    pub(crate) struct Rng(u64);
    impl Rng {
        pub(crate) fn new(seed: u64) -> Rng {
            Rng(seed)
        }
        pub(crate) fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            (z ^ (z >> 31)) as f64 / u64::MAX as f64
        }
        /// Uniform on the sphere.
        pub(crate) fn dir(&mut self) -> Vec3 {
            let z = 2.0 * self.next_f64() - 1.0;
            let phi = 2.0 * PI * self.next_f64();
            let r = (1.0 - z * z).max(0.0).sqrt();
            DVec3::new(r * phi.cos(), r * phi.sin(), z).as_vec3()
        }
    }

    fn angle(a: Vec3, b: Vec3) -> f64 {
        let (a, b) = (a.as_dvec3().normalize(), b.as_dvec3().normalize());
        a.cross(b).length().atan2(a.dot(b))
    }

    /// The 6 axes, 12 edge midpoints and 8 corners of the cube, normalised.
    fn special_dirs() -> Vec<Vec3> {
        let mut v = Vec::new();
        for x in -1..=1 {
            for y in -1..=1 {
                for z in -1..=1 {
                    if (x, y, z) != (0, 0, 0) {
                        v.push(Vec3::new(x as f32, y as f32, z as f32).normalize());
                    }
                }
            }
        }
        assert_eq!(v.len(), 26);
        v
    }

    /// forward then inverse for every layout; `None` if the inverse rejects the point.
    fn round_trips(d: Vec3) -> Vec<(&'static str, Option<Vec3>)> {
        let n = 64;
        let (face, uv) = cube_face_uv(d);
        vec![
            ("latlong", Some(latlong_dir(latlong_uv(d)))),
            ("angular", angular_dir(angular_uv(d))),
            ("sphere", sphere_dir(sphere_uv(d))),
            ("cube", Some(cube_dir(face, uv))),
            ("vcross", vcross_dir(vcross_pixel(d, n), n)),
            ("hcross", hcross_dir(hcross_pixel(d, n), n)),
            ("strip", Some(strip_dir(strip_pixel(d, n), n))),
        ]
    }

    #[test]
    fn random_round_trips() {
        let mut rng = Rng::new(7);
        let mut worst = [0.0f64; 7];
        for _ in 0..20_000 {
            let d = rng.dir();
            // The mirror ball squeezes the whole +Z hemisphere's edge into the rim: near +Z
            // f32 uv cannot resolve direction to 1e-4 (see the dedicated test below).
            let sphere_ok = d.z < 0.999;
            for (k, (name, back)) in round_trips(d).into_iter().enumerate() {
                if name == "sphere" && !sphere_ok {
                    continue;
                }
                let back = back.unwrap_or_else(|| panic!("{name}: {d} rejected"));
                let err = angle(d, back);
                worst[k] = worst[k].max(err);
                assert!(err < 1e-4, "{name}: {d} -> {back} ({err} rad)");
            }
        }
        // Make sure every layout was really exercised.
        assert!(worst.iter().all(|&w| w > 0.0), "{worst:?}");
    }

    #[test]
    fn special_directions_round_trip() {
        for d in special_dirs() {
            for (name, back) in round_trips(d) {
                let back = back.unwrap_or_else(|| panic!("{name}: {d} rejected"));
                assert!(angle(d, back) < 1e-6, "{name}: {d} -> {back}");
            }
        }
    }

    #[test]
    fn documented_anchor_points() {
        let close = |a: Vec2, b: Vec2| (a - b).length() < 1e-6;
        // Lat-long: centre +Z, u = 0.25 +X, left edge −Z, top +Y.
        assert!(close(latlong_uv(Vec3::Z), Vec2::new(0.5, 0.5)));
        assert!(close(latlong_uv(Vec3::X), Vec2::new(0.25, 0.5)));
        assert!(close(latlong_uv(Vec3::NEG_Z), Vec2::new(0.0, 0.5)));
        assert!(close(latlong_uv(Vec3::NEG_X), Vec2::new(0.75, 0.5)));
        assert_eq!(latlong_uv(Vec3::Y).y, 0.0);
        assert_eq!(latlong_uv(Vec3::NEG_Y).y, 1.0);
        // Just left of −Z wraps to u < 1, never 1.
        let u = latlong_uv(Vec3::new(-1e-9, 0.0, -1.0)).x;
        assert!((0.0..1.0).contains(&u), "{u}");
        // Angular: centre −Z, right +X, up +Y, +Z at the bottom of the rim.
        assert!(close(angular_uv(Vec3::NEG_Z), Vec2::splat(0.5)));
        assert!(close(angular_uv(Vec3::X), Vec2::new(0.75, 0.5)));
        assert!(close(angular_uv(Vec3::Y), Vec2::new(0.5, 0.25)));
        assert!(close(angular_uv(Vec3::Z), Vec2::new(0.5, 1.0)));
        assert_eq!(angular_dir(Vec2::new(0.0, 0.0)), None);
        // Sphere: centre −Z, +X at ρ = sin(45°), +Z at the rim point.
        assert!(close(sphere_uv(Vec3::NEG_Z), Vec2::splat(0.5)));
        let r = std::f32::consts::FRAC_1_SQRT_2 / 2.0;
        assert!(close(sphere_uv(Vec3::X), Vec2::new(0.5 + r, 0.5)));
        assert!(close(sphere_uv(Vec3::Z), Vec2::new(0.5, 1.0)));
        assert_eq!(sphere_dir(Vec2::new(1.0, 1.0)), None);
        // GPU cube: face centres.
        for (f, axis) in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z].into_iter().enumerate() {
            assert_eq!(cube_face_uv(axis), (f as u32, Vec2::splat(0.5)));
            assert!(angle(cube_dir(f as u32, Vec2::splat(0.5)), axis) < 1e-7);
        }
        // +X face: u right → −Z, v down → −Y.
        assert!(angle(cube_dir(0, Vec2::new(1.0, 0.5)), Vec3::new(1.0, 0.0, -1.0)) < 1e-6);
        assert!(angle(cube_dir(0, Vec2::new(0.5, 1.0)), Vec3::new(1.0, -1.0, 0.0)) < 1e-6);
        // Vertical cross (N = 10): −Z at the centre of cell (1, 1), +Z in cell (3, 1),
        // the top of the −Z cell is +Y.
        assert!(close(vcross_pixel(Vec3::NEG_Z, 10), Vec2::new(15.0, 15.0)));
        assert!(close(vcross_pixel(Vec3::Z, 10), Vec2::new(15.0, 35.0)));
        assert!(angle(vcross_dir(Vec2::new(15.0, 10.5), 10).unwrap(), Vec3::new(0.0, 0.9, -1.0)) < 1e-6);
        assert_eq!(vcross_dir(Vec2::new(5.0, 5.0), 10), None);
        assert_eq!(vcross_dir(Vec2::new(25.0, 35.0), 10), None);
        assert_eq!(vcross_dir(Vec2::new(-1.0, 15.0), 10), None);
        assert!(close(hcross_pixel(Vec3::Z, 10), Vec2::new(35.0, 15.0)));
        assert_eq!(hcross_dir(Vec2::new(35.0, 5.0), 10), None);
        // Strip (N = 4, M = 3): +X face centre at the middle of rows 0–3, −Z rows 20–23.
        assert!(close(strip_pixel(Vec3::X, 4), Vec2::new(1.5, 1.5)));
        assert!(close(strip_pixel(Vec3::NEG_Z, 4), Vec2::new(1.5, 21.5)));
        // −Y face (rows 12–15): +X runs right (px = A), +Z runs down (py = B).
        assert!(close(strip_pixel(Vec3::new(0.5, -1.0, 0.0), 4), Vec2::new(2.25, 13.5)));
        assert!(close(strip_pixel(Vec3::new(0.0, -1.0, 0.5), 4), Vec2::new(1.5, 14.25)));
    }

    /// The face tables of docs/conventions.md, copied literally, against the code.
    #[test]
    fn face_tables_match_the_document() {
        type Table = [(u32, u32, fn(f32, f32) -> Vec3); 6];
        let vcross: Table = [
            (0, 1, |s, t| Vec3::new(s, 1.0, t)),
            (1, 0, |s, t| Vec3::new(-1.0, t, -s)),
            (1, 1, |s, t| Vec3::new(s, t, -1.0)),
            (1, 2, |s, t| Vec3::new(1.0, t, s)),
            (2, 1, |s, t| Vec3::new(s, -1.0, -t)),
            (3, 1, |s, t| Vec3::new(s, -t, 1.0)),
        ];
        let hcross: Table = [
            (0, 1, |s, t| Vec3::new(s, 1.0, t)),
            (1, 0, |s, t| Vec3::new(-1.0, t, -s)),
            (1, 1, |s, t| Vec3::new(s, t, -1.0)),
            (1, 2, |s, t| Vec3::new(1.0, t, s)),
            (1, 3, |s, t| Vec3::new(-s, t, 1.0)),
            (2, 1, |s, t| Vec3::new(s, -1.0, -t)),
        ];
        let n = 32;
        let st = [(0.3f32, -0.6f32), (-0.9, 0.1), (0.0, 0.0), (0.7, 0.7)];
        type ToDir = fn(Vec2, u32) -> Option<Vec3>;
        type ToPixel = fn(Vec3, u32) -> Vec2;
        let tables: [(Table, ToDir, ToPixel); 2] =
            [(vcross, vcross_dir, vcross_pixel), (hcross, hcross_dir, hcross_pixel)];
        for (table, to_dir, to_pixel) in tables {
            for (row, col, dir) in table {
                for (s, t) in st {
                    let p = Vec2::new(
                        (col * n) as f32 + (s + 1.0) / 2.0 * n as f32,
                        (row * n) as f32 + (1.0 - t) / 2.0 * n as f32,
                    );
                    let d = dir(s, t).normalize();
                    assert!(angle(to_dir(p, n).unwrap(), d) < 1e-6, "cell ({row}, {col})");
                    assert!((to_pixel(d, n) - p).length() < 1e-4, "cell ({row}, {col})");
                }
            }
        }
        let gpu: [fn(f32, f32) -> Vec3; 6] = [
            |sc, tc| Vec3::new(1.0, -tc, -sc),
            |sc, tc| Vec3::new(-1.0, -tc, sc),
            |sc, tc| Vec3::new(sc, 1.0, tc),
            |sc, tc| Vec3::new(sc, -1.0, -tc),
            |sc, tc| Vec3::new(sc, -tc, 1.0),
            |sc, tc| Vec3::new(-sc, -tc, -1.0),
        ];
        for (face, dir) in gpu.into_iter().enumerate() {
            for (sc, tc) in st {
                let uv = Vec2::new((sc + 1.0) / 2.0, (tc + 1.0) / 2.0);
                let d = dir(sc, tc).normalize();
                assert!(angle(cube_dir(face as u32, uv), d) < 1e-6);
                let (f2, uv2) = cube_face_uv(d);
                assert_eq!(f2, face as u32);
                assert!((uv2 - uv).length() < 1e-6);
            }
        }
    }

    #[test]
    fn cube_dir_edges_and_corners_map_back_to_a_face() {
        let edges = [0.0f32, 1e-7, 0.5, 1.0 - 1e-7, 1.0];
        for face in 0..6 {
            for &u in &edges {
                for &v in &edges {
                    let d = cube_dir(face, Vec2::new(u, v));
                    let (f2, uv2) = cube_face_uv(d);
                    assert!(f2 < 6);
                    assert!((0.0..=1.0).contains(&uv2.x) && (0.0..=1.0).contains(&uv2.y), "{uv2}");
                    assert!(angle(cube_dir(f2, uv2), d) < 1e-6);
                    if u > 0.0 && u < 1.0 && v > 0.0 && v < 1.0 {
                        assert_eq!(f2, face, "interior point left its face");
                    }
                }
            }
        }
    }

    #[test]
    fn cube_solid_angles_sum_to_4pi() {
        for n in [1u32, 7, 64] {
            let mut total = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let w = cube_texel_solid_angle(n, i, j);
                    assert!(w > 0.0);
                    total += w;
                }
            }
            let total = 6.0 * total;
            assert!((total / (4.0 * PI) - 1.0).abs() < 1e-6, "N={n}: {total}");
        }
        // Corner texels subtend less than centre texels.
        assert!(cube_texel_solid_angle(8, 0, 0) < cube_texel_solid_angle(8, 4, 4));
    }

    #[test]
    fn singular_and_degenerate_inputs_are_finite() {
        let mut dirs = special_dirs();
        dirs.extend([
            Vec3::ZERO,
            Vec3::new(1e-30, 0.0, 1.0),
            Vec3::new(0.0, 1e-30, -1.0),
            Vec3::new(1e-8, 0.0, 1.0).normalize(),
            Vec3::new(-0.0, 1.0, -0.0),
            Vec3::new(f32::NAN, 0.0, 0.0),
        ]);
        for d in dirs {
            let all = [
                latlong_uv(d),
                angular_uv(d),
                sphere_uv(d),
                cube_face_uv(d).1,
                vcross_pixel(d, 16),
                hcross_pixel(d, 16),
                strip_pixel(d, 16),
                strip_pixel(d, 1),
            ];
            assert!(all.iter().all(|p| p.is_finite()), "{d}: {all:?}");
            for (name, back) in round_trips(d) {
                if let Some(back) = back {
                    assert!(back.is_finite() && (back.length() - 1.0).abs() < 1e-6, "{name}: {d}");
                }
            }
        }
        for uv in [Vec2::ZERO, Vec2::ONE, Vec2::splat(0.5), Vec2::new(0.5, 0.0), Vec2::new(0.5, 1.0)] {
            assert!(latlong_dir(uv).is_finite());
            for d in [angular_dir(uv), sphere_dir(uv)].into_iter().flatten() {
                assert!(d.is_finite() && (d.length() - 1.0).abs() < 1e-6);
            }
        }
        // N = 1 strip: every face collapses to its single texel centre.
        assert!(angle(strip_dir(strip_pixel(Vec3::NEG_Y, 1), 1), Vec3::NEG_Y) < 1e-6);
    }

    #[test]
    fn layout_names_and_detection() {
        for l in [
            Layout::LatLong,
            Layout::Angular,
            Layout::Sphere,
            Layout::VerticalCross,
            Layout::HorizontalCross,
            Layout::Strip,
            Layout::Faces,
        ] {
            assert_eq!(Layout::parse(l.name()), Ok(l));
        }
        assert_eq!(Layout::parse("cross"), Ok(Layout::VerticalCross));
        assert_eq!(Layout::parse(" LatLong "), Ok(Layout::LatLong));
        assert!(Layout::parse("cubemap").unwrap_err().contains("unknown layout"));

        assert_eq!(detect_layout(1024, 512), Ok(Layout::LatLong));
        assert_eq!(detect_layout(1000, 500), Ok(Layout::LatLong));
        assert_eq!(detect_layout(768, 1024), Ok(Layout::VerticalCross));
        assert_eq!(detect_layout(1024, 768), Ok(Layout::HorizontalCross));
        assert_eq!(detect_layout(256, 1536), Ok(Layout::Strip));
        assert_eq!(
            detect_layout(900, 900),
            Err("square image is ambiguous (angular or sphere): set layout".to_string())
        );
        assert!(detect_layout(640, 480 + 1).unwrap_err().contains("640x481"));
        assert!(detect_layout(0, 0).is_err());

        assert_eq!(validate_shape(Layout::VerticalCross, 1024, 768), Ok(Layout::HorizontalCross));
        assert_eq!(validate_shape(Layout::HorizontalCross, 768, 1024), Ok(Layout::VerticalCross));
        assert_eq!(
            validate_shape(Layout::VerticalCross, 1024, 512),
            Err("layout 'cross' needs a 3:4 or 4:3 image, got 1024x512".to_string())
        );
        assert_eq!(validate_shape(Layout::Sphere, 512, 512), Ok(Layout::Sphere));
        assert!(validate_shape(Layout::Angular, 1024, 512).is_err());
        assert!(validate_shape(Layout::LatLong, 512, 512).is_err());
        assert_eq!(validate_shape(Layout::Faces, 64, 384), Ok(Layout::Faces));
        assert!(validate_shape(Layout::Strip, 64, 64).is_err());
        assert_eq!(Layout::VerticalCross.face_size(768, 1024), Some(256));
        assert_eq!(Layout::LatLong.face_size(1024, 512), None);
    }

    #[test]
    fn layout_serde_uses_names() {
        #[derive(serde::Deserialize)]
        struct Cfg {
            layout: Layout,
        }
        let cfg: Cfg = serde_json::from_str(r#"{"layout": "cross"}"#).unwrap();
        assert_eq!(cfg.layout, Layout::VerticalCross);
        assert!(serde_json::from_str::<Cfg>(r#"{"layout": "nope"}"#).is_err());
        assert_eq!(serde_json::to_string(&Layout::Strip).unwrap(), "\"strip\"");
    }
}
