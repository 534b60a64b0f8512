//! Probe set-up before any GPU work: the cube size a probe gets, a uniform (furnace) probe, and
//! a static prefiltered folder written by `pytools prefilter`.

use super::{load_probe, Image, Layout, LoadedProbe};
use crate::error::{Error, Result};
use std::path::Path;

/// Largest cube face the renderer picks by itself: an RGBA32F cube of 1024² with its mips is
/// 134 MB; a larger one must be asked for with `probe.cube_size`.
pub const MAX_AUTO_CUBE: u32 = 1024;

/// Cube face size for a probe when the scene sets none, and why. A cube texel at a face centre
/// spans 2/N radians (the widest texel of the cube); the face is the smallest power of two whose
/// centre texel is no wider than the probe's finest texel, so the cube never loses detail:
/// - lat-long W×H: a texel is 2π/W wide at the equator → N ≥ W/π;
/// - angular: the radius (W/2 texels) spans π → 2π/W a texel at the centre → N ≥ W/π;
/// - mirror ball: θ = 2·asin(r), so 2 · 2/W a texel at the centre → N ≥ W/2;
/// - crosses, strip, faces: the probe's own face size.
///
/// Capped at [`MAX_AUTO_CUBE`] (memory; every adapter allows 8192²).
pub fn auto_cube_size(layout: Layout, w: u32, h: u32) -> (u32, String) {
    let (need, why) = face_texels_needed(layout, w, h);
    let pow2 = (need.ceil().max(1.0) as u32).next_power_of_two();
    let cap = MAX_AUTO_CUBE;
    let n = pow2.clamp(16, cap);
    let mut why = format!("{why} = {need:.1} -> next power of two {pow2}");
    if n != pow2 {
        why += &format!(", clamped to {n} (16..={cap})");
    }
    (n, why)
}

/// The cube face size whose texels are as fine as the probe's finest (one cube texel per source
/// texel where the source is sharpest), and how it was found.
fn face_texels_needed(layout: Layout, w: u32, h: u32) -> (f64, String) {
    match layout {
        Layout::LatLong => (w as f64 / std::f64::consts::PI, format!("latlong: width/pi = {w}/pi")),
        Layout::Angular => (w as f64 / std::f64::consts::PI, format!("angular: width/pi = {w}/pi")),
        Layout::Sphere => (w as f64 / 2.0, format!("mirror ball: width/2 = {w}/2")),
        _ => {
            let n = layout.face_size(w, h).unwrap_or(w);
            (n as f64, format!("{}: the probe's face size", layout.name()))
        }
    }
}

/// Sub-samples a side per cube texel when the probe is resampled into a `face`² cube: 1 where the
/// cube is at least as fine as the probe (the automatic size), more where a cube texel covers
/// several probe texels (a smaller `cube_size`, or a probe over the automatic cap). Averaging
/// k × k lookups keeps the power of features smaller than a cube texel — a small sun — which one
/// bilinear lookup would hit or miss (docs/stability.md, "Small cubes"). At most 8.
pub fn resample_supersample(layout: Layout, w: u32, h: u32, face: u32) -> u32 {
    let (need, _) = face_texels_needed(layout, w, h);
    ((need / face.max(1) as f64).ceil() as u32).clamp(1, 8)
}

/// A uniform environment of radiance `color` (no file): white-furnace scenes.
pub fn uniform_probe(color: glam::Vec3) -> LoadedProbe {
    let (w, h) = (16, 8);
    LoadedProbe {
        layout: Layout::LatLong,
        image: Image { width: w, height: h, data: vec![color.to_array(); (w * h) as usize] },
        sanitize: Default::default(),
        source: "uniform".into(),
        reduced_from: None,
    }
}

/// Read a `pytools prefilter` folder: sh.json (order ≥ 2; the first 9 coefficients) and
/// irradiance.exr (a GPU-convention N×6N strip of E(n)). Format: docs/pytools.md.
pub fn load_prefiltered(dir: &Path, intensity: f32, rotation: f32) -> Result<([[f32; 3]; 9], Image)> {
    #[derive(serde::Deserialize)]
    struct ShJson {
        order: u32,
        coefficients: Vec<[f32; 3]>,
    }
    let sh_path = dir.join("sh.json");
    let bytes = crate::files::read_regular(&sh_path, 1 << 20).map_err(|e| Error::file(&sh_path, e))?;
    let text = String::from_utf8(bytes).map_err(|e| Error::file(&sh_path, e))?;
    let sh: ShJson = serde_json::from_str(&text).map_err(|e| Error::file(&sh_path, e))?;
    if sh.order < 2 || sh.coefficients.len() < 9 || sh.coefficients.iter().flatten().any(|c| !c.is_finite()) {
        return Err(Error::file(&sh_path, "needs order >= 2 with 9 finite [r, g, b] coefficients"));
    }
    if rotation != 0.0 {
        return Err(Error::file(dir, "a prefiltered probe cannot be rotated (probe.rotation_y_deg must be 0)"));
    }
    let coeffs = std::array::from_fn(|i| sh.coefficients[i].map(|c| c * intensity));
    let irr = load_probe(&dir.join("irradiance.exr"), Some(Layout::Faces))?;
    Ok((coeffs, irr.image))
}
