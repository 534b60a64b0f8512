//! Motion and live cube captures: the `animation` and `capture_*` keys of objects, and
//! `[[capture_points]]` (see `docs/scene-format.md`).
//!
//! Every animation is a rigid motion (a rotation and/or a translation, no scale), so the matrix
//! it yields transforms normals as well as positions.

use std::f32::consts::TAU;

use glam::{Mat4, Vec3};

/// How much of a live cube capture is re-rendered each frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CaptureUpdate {
    /// All six faces, every frame.
    EveryFrame,
    /// This many faces (1 ..= 6) per frame, round-robin over +X, −X, +Y, −Y, +Z, −Z.
    FacesPerFrame(u32),
}

impl CaptureUpdate {
    /// Cube faces re-rendered per frame: 6 for `EveryFrame`.
    pub fn faces_per_frame(&self) -> u32 {
        match *self {
            CaptureUpdate::EveryFrame => 6,
            CaptureUpdate::FacesPerFrame(k) => k,
        }
    }
}

/// A live HDR cube capture. On objects it is used only when the object's material has
/// reflectivity > 0 (the capture is taken at the object's centre, see [`super::Object::pivot`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptureSettings {
    /// Cube face edge in texels: a power of two in 16 ..= 1024; `None` = chosen by the renderer
    /// from the object's size on screen (`render::capture_resolution_for`; 128 for capture
    /// points).
    pub resolution: Option<u32>,
    /// How many faces are re-rendered per frame (`capture_update` / `update`; default every frame).
    pub update: CaptureUpdate,
    /// `false`: a reflective object reflects the static probe instead. Always `true` for
    /// capture points.
    pub enabled: bool,
}

impl Default for CaptureSettings {
    /// The file's defaults: size chosen by the renderer, every frame, enabled.
    fn default() -> Self {
        CaptureSettings { resolution: None, update: CaptureUpdate::EveryFrame, enabled: true }
    }
}

/// Motion over time `t` (seconds). Axes are unit length (the parser normalises them), periods
/// are > 0. Angles grow right-handed: counter-clockwise looking down the axis from its tip, so
/// +X turned by +90° about +Y goes to −Z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Animation {
    /// Revolves the whole object rigidly about the axis line through `center` by
    /// `phase_deg + 360°·t/period_s` (it keeps the same side towards the axis).
    Orbit {
        /// A point on the orbit axis, world space.
        center: Vec3,
        /// Unit axis direction (default +Y).
        axis: Vec3,
        /// Seconds per revolution (> 0).
        period_s: f32,
        /// Angle at t = 0, degrees (default 0).
        phase_deg: f32,
    },
    /// Rotates about the axis line through the object's pivot by `phase_deg + 360°·t/period_s`.
    Spin {
        /// Unit axis direction (default +Y).
        axis: Vec3,
        /// Seconds per revolution (> 0).
        period_s: f32,
        /// Angle at t = 0, degrees (default 0).
        phase_deg: f32,
    },
    /// Moves by `velocity · t`.
    Translate {
        /// World units per second.
        velocity: Vec3,
    },
    /// Moves by `axis · amplitude · sin(phase + 2π·t/period_s)`.
    Bounce {
        /// Unit direction of the motion (default +Y).
        axis: Vec3,
        /// Peak displacement, world units (either sign).
        amplitude: f32,
        /// Seconds per oscillation (> 0).
        period_s: f32,
        /// Phase of the sine at t = 0, degrees (default 0).
        phase_deg: f32,
    },
}

impl Animation {
    /// World-space transform at time t (seconds), given the object's pivot (rest centre).
    /// Applied to the rest (world-space) geometry. Identity at t = 0 when the phase is 0.
    pub fn transform(&self, pivot: Vec3, t: f32) -> Mat4 {
        match *self {
            Animation::Orbit { center, axis, period_s, phase_deg } => {
                rotation_about(center, axis, angle(phase_deg, t, period_s))
            }
            Animation::Spin { axis, period_s, phase_deg } => rotation_about(pivot, axis, angle(phase_deg, t, period_s)),
            Animation::Translate { velocity } => Mat4::from_translation(velocity * t),
            Animation::Bounce { axis, amplitude, period_s, phase_deg } => {
                Mat4::from_translation(axis * (amplitude * angle(phase_deg, t, period_s).sin()))
            }
        }
    }
}

/// `phase + 2π·t/period` in radians, the turn count reduced first so that large `t` keeps
/// its precision.
fn angle(phase_deg: f32, t: f32, period_s: f32) -> f32 {
    phase_deg.to_radians() + TAU * (t / period_s).rem_euclid(1.0)
}

/// Right-handed rotation by `radians` about the line through `point` along the unit `axis`.
fn rotation_about(point: Vec3, axis: Vec3, radians: f32) -> Mat4 {
    Mat4::from_translation(point) * Mat4::from_axis_angle(axis, radians) * Mat4::from_translation(-point)
}

/// A point in space that gets its own live cube capture (e.g. for the renderer to look up
/// reflections of objects that have no capture of their own).
#[derive(Debug, Clone, PartialEq)]
pub struct CapturePoint {
    /// The optional `name` key.
    pub name: Option<String>,
    /// Rest position; see [`super::Scene::capture_point_position`].
    pub position: Vec3,
    /// The `resolution` (`None`: 128) and `update` keys; always enabled.
    pub settings: CaptureSettings,
    /// Never `Spin` from the parser (a point has no orientation).
    pub animation: Option<Animation>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-4
    }

    fn all_kinds(phase_deg: f32) -> [Animation; 4] {
        let axis = Vec3::new(1.0, 2.0, -0.5).normalize();
        [
            Animation::Orbit { center: Vec3::new(1.0, -2.0, 3.0), axis, period_s: 4.0, phase_deg },
            Animation::Spin { axis, period_s: 2.0, phase_deg },
            Animation::Translate { velocity: Vec3::new(1.0, 2.0, 3.0) },
            Animation::Bounce { axis, amplitude: 0.5, period_s: 2.0, phase_deg },
        ]
    }

    #[test]
    fn identity_at_t0_with_phase_0() {
        for a in all_kinds(0.0) {
            let m = a.transform(Vec3::new(4.0, 5.0, 6.0), 0.0);
            assert!(m.abs_diff_eq(Mat4::IDENTITY, 1e-6), "{a:?}: {m}");
        }
        // ... and not otherwise (except translate, which has no phase).
        for a in &all_kinds(90.0)[..2] {
            let m = a.transform(Vec3::new(4.0, 5.0, 6.0), 0.0);
            assert!(!m.abs_diff_eq(Mat4::IDENTITY, 1e-3), "{a:?}: {m}");
        }
    }

    #[test]
    fn orbit_is_right_handed_and_keeps_distance_to_axis() {
        let center = Vec3::new(1.0, 2.0, 3.0);
        let r = 2.5;
        let orbit = Animation::Orbit { center, axis: Vec3::Y, period_s: 4.0, phase_deg: 0.0 };
        let start = center + Vec3::X * r;
        // A quarter period turns +X by +90° about +Y: to −Z.
        let p = orbit.transform(Vec3::ZERO, 1.0).transform_point3(start);
        assert!(close(p, center - Vec3::Z * r), "{p}");
        // Half period: −X; full period: back.
        let p = orbit.transform(Vec3::ZERO, 2.0).transform_point3(start);
        assert!(close(p, center - Vec3::X * r), "{p}");
        let p = orbit.transform(Vec3::ZERO, 4.0).transform_point3(start);
        assert!(close(p, start), "{p}");
        // Phase 90° at t = 0 equals a quarter period; the pivot is irrelevant.
        let phased = Animation::Orbit { center, axis: Vec3::Y, period_s: 4.0, phase_deg: 90.0 };
        let p = phased.transform(Vec3::splat(7.0), 0.0).transform_point3(start);
        assert!(close(p, center - Vec3::Z * r), "{p}");

        // A tilted axis: distance to the axis line and height along it are kept at every t.
        let axis = Vec3::new(1.0, 1.0, 0.0).normalize();
        let tilted = Animation::Orbit { center, axis, period_s: 3.0, phase_deg: 10.0 };
        let q = center + Vec3::new(0.3, -1.0, 2.0);
        let along = |p: Vec3| (p - center).dot(axis);
        let off = |p: Vec3| (p - center - axis * along(p)).length();
        for i in 0..7 {
            let p = tilted.transform(Vec3::ZERO, i as f32 * 0.37).transform_point3(q);
            assert!((off(p) - off(q)).abs() < 1e-4, "{p}");
            assert!((along(p) - along(q)).abs() < 1e-4, "{p}");
        }
    }

    #[test]
    fn spin_keeps_the_pivot_fixed_and_turns_about_it() {
        let pivot = Vec3::new(-1.0, 0.5, 2.0);
        let spin = Animation::Spin { axis: Vec3::Y, period_s: 2.0, phase_deg: 0.0 };
        for t in [0.3, 1.0, 7.7] {
            let m = spin.transform(pivot, t);
            assert!(close(m.transform_point3(pivot), pivot), "t = {t}");
        }
        // Quarter period (0.5 s): the point one unit towards +X from the pivot goes to −Z.
        let p = spin.transform(pivot, 0.5).transform_point3(pivot + Vec3::X);
        assert!(close(p, pivot - Vec3::Z), "{p}");
    }

    #[test]
    fn translate_and_bounce_values() {
        let v = Vec3::new(1.0, -2.0, 0.5);
        let m = Animation::Translate { velocity: v }.transform(Vec3::splat(9.0), 2.0);
        assert!(close(m.transform_point3(Vec3::ONE), Vec3::ONE + 2.0 * v));
        assert!(close(m.transform_vector3(Vec3::X), Vec3::X), "no rotation");

        let bounce = Animation::Bounce { axis: Vec3::Y, amplitude: 0.5, period_s: 2.0, phase_deg: 0.0 };
        let at = |b: Animation, t: f32| b.transform(Vec3::ZERO, t).transform_point3(Vec3::ZERO);
        assert!(close(at(bounce, 0.5), Vec3::Y * 0.5)); // sin(π/2)
        assert!(close(at(bounce, 1.0), Vec3::ZERO)); // sin(π)
        assert!(close(at(bounce, 1.5), -Vec3::Y * 0.5)); // sin(3π/2)
        assert!(close(at(bounce, 0.25), Vec3::Y * 0.5 * (TAU * 0.25 / 2.0).sin()));
        let phased = Animation::Bounce { axis: Vec3::Y, amplitude: 0.5, period_s: 2.0, phase_deg: 90.0 };
        assert!(close(at(phased, 0.0), Vec3::Y * 0.5)); // cos(0)
    }

    #[test]
    fn motions_are_rigid() {
        for a in all_kinds(30.0) {
            let m = a.transform(Vec3::new(0.5, 1.0, -2.0), 1.3);
            let r = glam::Mat3::from_mat4(m);
            assert!((r.transpose() * r).abs_diff_eq(glam::Mat3::IDENTITY, 1e-5), "{a:?}");
            assert!((r.determinant() - 1.0).abs() < 1e-5, "{a:?}");
        }
    }

    #[test]
    fn faces_per_frame() {
        assert_eq!(CaptureUpdate::EveryFrame.faces_per_frame(), 6);
        assert_eq!(CaptureUpdate::FacesPerFrame(2).faces_per_frame(), 2);
        let d = CaptureSettings::default();
        assert_eq!((d.resolution, d.update, d.enabled), (None, CaptureUpdate::EveryFrame, true));
    }
}
