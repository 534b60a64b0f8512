//! The dominant light of an environment: a small bright source (a sun) that order-2 SH cannot
//! hold. Projected with the rest, its delta rings through the nine coefficients: a sun with 75 %
//! of a probe's power leaves the irradiance on the far side of a diffuse object ~60 % off.
//! Found once per probe on the CPU (the cube level the SH is projected from), it is taken out of
//! the projection (sh_project.wgsl) and shaded as a directional light, exactly.
//!
//! The rule: the brightest texel of that level, and the cone of half-angle
//! [`cone_half_angle`] around it, is a dominant light when the cone holds at least
//! [`MIN_SHARE`] of the probe's power (luminance × solid angle). Taking out a light that did not
//! need it costs nothing in accuracy: its texels are shaded as one direction instead of nine
//! smooth functions of it.

use glam::{Vec2, Vec3};
use serde::Serialize;

use crate::probe::{cube_dir, cube_texel_solid_angle};

/// Share of the probe's power a cone must hold to be taken out of the SH.
pub const MIN_SHARE: f32 = 0.05;
/// Smallest cone half-angle, degrees: a 0.5–1° sun blurred by the cube's resampling and mips.
pub const MIN_HALF_ANGLE_DEG: f32 = 3.0;
/// The cone is at least this many texels of the projected level in radius.
const CONE_TEXELS: f32 = 3.0;

/// A light taken out of the SH.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DominantLight {
    /// Unit direction towards the light (world space, the probe's rotation applied).
    pub direction: [f32; 3],
    /// Share of the probe's power inside the cone.
    pub share: f32,
    /// Half-angle of the cone at the probe's SH level, degrees.
    pub half_angle_deg: f32,
    /// The rule that found it (frame.json).
    pub rule: &'static str,
}

/// The cone a projection at face size `face` takes out: `CONE_TEXELS` texels (a texel at the
/// face centre spans (π/2)/face), at least [`MIN_HALF_ANGLE_DEG`]. Radians.
pub fn cone_half_angle(face: u32) -> f32 {
    (CONE_TEXELS * std::f32::consts::FRAC_PI_2 / face as f32).max(MIN_HALF_ANGLE_DEG.to_radians())
}

/// `sh_project`'s `light` parameter: direction and cos of the half-angle at face size `face`;
/// no light is a cosine above 1 (no texel is inside).
pub fn cone_param(light: Option<&DominantLight>, face: u32) -> [f32; 4] {
    match light {
        Some(l) => [l.direction[0], l.direction[1], l.direction[2], cone_half_angle(face).cos()],
        None => [0.0, 0.0, 1.0, 2.0],
    }
}

fn luminance(c: &[f32; 4]) -> f32 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Find the dominant light in one cube level (`face`² texels a face, faces in order, rows top to
/// bottom, as `Environment::read_cube_level` returns it).
pub fn find(level: &[[f32; 4]], face: u32) -> Option<DominantLight> {
    let n = face as usize;
    if n == 0 || level.len() != 6 * n * n {
        return None;
    }
    let dir = |t: usize| {
        let (f, i, j) = (t / (n * n), t % n, (t / n) % n);
        cube_dir(f as u32, (Vec2::new(i as f32, j as f32) + 0.5) / face as f32).normalize()
    };
    let power = |t: usize| {
        let (i, j) = (t % n, (t / n) % n);
        luminance(&level[t]).max(0.0) * cube_texel_solid_angle(face, i as u32, j as u32) as f32
    };
    // the brightest texel by radiance (ties: the first, so the result is deterministic)
    let peak =
        (0..level.len()).fold(0, |best, t| if luminance(&level[t]) > luminance(&level[best]) { t } else { best });
    let centre = dir(peak);
    let cos_cone = cone_half_angle(face).cos();
    let (mut total, mut inside, mut weighted) = (0.0f64, 0.0f64, Vec3::ZERO);
    for t in 0..level.len() {
        let p = power(t) as f64;
        total += p;
        let d = dir(t);
        if d.dot(centre) > cos_cone {
            inside += p;
            weighted += d * p as f32;
        }
    }
    let share = if total > 0.0 { (inside / total) as f32 } else { 0.0 };
    if !(share >= MIN_SHARE) {
        return None;
    }
    let direction = weighted.try_normalize().unwrap_or(centre);
    Some(DominantLight {
        direction: direction.to_array(),
        share,
        half_angle_deg: cone_half_angle(face).to_degrees(),
        rule: "the cone around the brightest texel holds >= 5 % of the power",
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sky(face: u32, sun: Option<(usize, f32)>) -> Vec<[f32; 4]> {
        let mut v = vec![[0.5, 0.6, 0.8, 1.0]; 6 * (face * face) as usize];
        if let Some((t, radiance)) = sun {
            v[t] = [radiance; 4];
        }
        v
    }

    #[test]
    fn a_sun_is_found_and_a_plain_sky_is_not() {
        let face = 32;
        assert_eq!(find(&sky(face, None), face), None);
        // one texel at the centre of +Y carrying most of the power
        let t = 2 * 32 * 32 + 16 * 32 + 16;
        let l = find(&sky(face, Some((t, 1e5))), face).expect("a dominant light");
        let d = Vec3::from(l.direction);
        assert!(d.dot(Vec3::Y) > 0.999, "{d}");
        assert!(l.share > 0.9 && l.share <= 1.0, "{}", l.share);
        // a texel only somewhat brighter than the sky is not dominant
        assert_eq!(find(&sky(face, Some((t, 5.0))), face), None);
    }

    #[test]
    fn the_cone_is_three_texels_or_three_degrees() {
        assert!((cone_half_angle(1024).to_degrees() - 3.0).abs() < 1e-4);
        assert!((cone_half_angle(64).to_degrees() - 3.0 * 90.0 / 64.0).abs() < 1e-3);
        assert!(cone_param(None, 64)[3] > 1.0);
    }
}
