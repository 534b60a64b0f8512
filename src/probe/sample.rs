//! CPU reference lookups: radiance in a direction, read straight from the source layout.
//! Renderer tests compare GPU results (cube conversion, prefiltering, SH) against these.

use glam::{DVec2, Vec3};

use super::layout::{
    angular_uv_f64, cube_face_uv_f64, latlong_uv_f64, sphere_uv_f64, strip_locate, unit, validate_shape, Cross, Layout,
};
use super::{Image, LoadedProbe};

/// Texel-centre rectangle a bilinear lookup is clamped to: columns x0..x0+w, rows y0..y0+h.
#[derive(Clone, Copy)]
struct Rect {
    x0: u32,
    y0: u32,
    w: u32,
    h: u32,
}

impl Image {
    /// Bilinear lookup at normalised (u, v), texel centres at ((i + ½)/W, (j + ½)/H).
    /// Wraps horizontally and clamps vertically, as a lat-long map needs.
    pub fn bilinear(&self, u: f32, v: f32) -> Vec3 {
        let (w, h) = (self.width as f64, self.height as f64);
        let x = u as f64 * w - 0.5;
        let y = (v as f64 * h - 0.5).clamp(0.0, h - 1.0);
        let x_floor = x.floor();
        let fx = x - x_floor;
        let i0 = (x_floor as i64).rem_euclid(self.width as i64) as u32;
        let i1 = (i0 + 1) % self.width;
        let j0 = y.floor() as u32;
        let j1 = (j0 + 1).min(self.height - 1);
        self.mix4([i0, i1], [j0, j1], fx, y - j0 as f64)
    }

    /// Bilinear lookup at a texel-centre position (texel (i, j) at (i, j)), with the taps
    /// clamped to `rect` so nothing from a neighbouring cell bleeds in.
    fn bilinear_in(&self, x: f64, y: f64, rect: Rect) -> Vec3 {
        let x = x.clamp(rect.x0 as f64, (rect.x0 + rect.w - 1) as f64);
        let y = y.clamp(rect.y0 as f64, (rect.y0 + rect.h - 1) as f64);
        let (i0, j0) = (x.floor() as u32, y.floor() as u32);
        let i1 = (i0 + 1).min(rect.x0 + rect.w - 1);
        let j1 = (j0 + 1).min(rect.y0 + rect.h - 1);
        self.mix4([i0, i1], [j0, j1], x - i0 as f64, y - j0 as f64)
    }

    fn mix4(&self, i: [u32; 2], j: [u32; 2], fx: f64, fy: f64) -> Vec3 {
        let t = |i, j| Vec3::from_array(self.texel(i, j));
        let (fx, fy) = (fx as f32, fy as f32);
        let top = t(i[0], j[0]).lerp(t(i[1], j[0]), fx);
        let bottom = t(i[0], j[1]).lerp(t(i[1], j[1]), fx);
        top.lerp(bottom, fy)
    }

    /// Bilinear lookup at (u, v) for a disc-shaped map (angular, mirror ball): taps whose
    /// centre lies outside the unit disc get no weight, so the corners (often black, or
    /// carrying credits) never leak into the rim.
    fn bilinear_in_disc(&self, uv: DVec2) -> Vec3 {
        let (w, h) = (self.width as f64, self.height as f64);
        let x = (uv.x * w - 0.5).clamp(0.0, w - 1.0);
        let y = (uv.y * h - 0.5).clamp(0.0, h - 1.0);
        let (i0, j0) = (x.floor() as u32, y.floor() as u32);
        let (fx, fy) = (x - i0 as f64, y - j0 as f64);
        let inside = |i: u32, j: u32| {
            let a = 2.0 * (i as f64 + 0.5) / w - 1.0;
            let b = 1.0 - 2.0 * (j as f64 + 0.5) / h;
            a * a + b * b <= 1.0
        };
        let mut sum = Vec3::ZERO;
        let mut weight = 0.0;
        for (dj, wy) in [(0, 1.0 - fy), (1, fy)] {
            for (di, wx) in [(0, 1.0 - fx), (1, fx)] {
                let (i, j) = ((i0 + di).min(self.width - 1), (j0 + dj).min(self.height - 1));
                let k = wx * wy;
                if k > 0.0 && inside(i, j) {
                    sum += Vec3::from_array(self.texel(i, j)) * k as f32;
                    weight += k;
                }
            }
        }
        if weight > 0.0 {
            sum / weight as f32
        } else {
            // All four taps outside: only possible right at the rim; take the nearest texel.
            let i = (x.round() as u32).min(self.width - 1);
            let j = (y.round() as u32).min(self.height - 1);
            Vec3::from_array(self.texel(i, j))
        }
    }
}

/// A probe image with its layout, answering "what radiance arrives from direction d".
#[derive(Clone, Debug)]
pub struct EnvProbe {
    layout: Layout,
    image: Image,
}

impl EnvProbe {
    /// Wrap an image in a layout (checked against its shape; an explicit cross is resolved
    /// by the shape, as in [`validate_shape`]).
    pub fn new(layout: Layout, image: Image) -> Result<EnvProbe, String> {
        let layout = validate_shape(layout, image.width, image.height)?;
        Ok(EnvProbe { layout, image })
    }

    /// Six GPU-convention faces (+X, −X, +Y, −Y, +Z, −Z), square and of one size.
    pub fn from_faces(faces: &[Image; 6]) -> Result<EnvProbe, String> {
        let n = faces[0].width;
        if let Some(k) = faces.iter().position(|f| f.width != n || f.height != n) {
            return Err(format!(
                "cube face {} is {}x{}, expected {n}x{n}",
                super::FACE_NAMES[k],
                faces[k].width,
                faces[k].height
            ));
        }
        let data = faces.iter().flat_map(|f| f.data.iter().copied()).collect();
        EnvProbe::new(Layout::Faces, Image { width: n, height: 6 * n, data })
    }

    /// The layout of [`EnvProbe::image`].
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// The source image that lookups read.
    pub fn image(&self) -> &Image {
        &self.image
    }

    /// Radiance from direction `d` (need not be unit): a bilinear lookup in the source
    /// layout. Cube layouts filter within the face only (no cross-face blending).
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let d = unit(d);
        let img = &self.image;
        let face_rect = |col: u32, row: u32, n: u32| Rect { x0: col * n, y0: row * n, w: n, h: n };
        match self.layout {
            Layout::LatLong => {
                let uv = latlong_uv_f64(d);
                img.bilinear(uv.x as f32, uv.y as f32)
            }
            Layout::Angular => img.bilinear_in_disc(angular_uv_f64(d)),
            Layout::Sphere => img.bilinear_in_disc(sphere_uv_f64(d)),
            Layout::VerticalCross | Layout::HorizontalCross => {
                let cross = if self.layout == Layout::VerticalCross { Cross::Vertical } else { Cross::Horizontal };
                let n = self.layout.face_size(img.width, img.height).unwrap_or(1);
                let (face, p) = cross.locate(d, n);
                let (row, col) = cross.cell(face);
                // Cross positions are edge-based: texel centres sit at +½.
                img.bilinear_in(p.x - 0.5, p.y - 0.5, face_rect(col, row, n))
            }
            Layout::Strip => {
                let n = img.width;
                let (face, p) = strip_locate(d, n);
                img.bilinear_in(p.x, p.y, face_rect(0, face, n))
            }
            Layout::Faces => {
                let n = img.width;
                let (face, uv) = cube_face_uv_f64(d);
                let (x, y) = (uv.x * n as f64 - 0.5, (face as f64 + uv.y) * n as f64 - 0.5);
                img.bilinear_in(x, y, face_rect(0, face, n))
            }
        }
    }
}

impl TryFrom<LoadedProbe> for EnvProbe {
    type Error = String;
    fn try_from(p: LoadedProbe) -> Result<EnvProbe, String> {
        EnvProbe::new(p.layout, p.image)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::layout::{angular_dir, cube_dir, hcross_dir, latlong_dir, sphere_dir, strip_dir, vcross_dir};
    use crate::probe::{load_probe, test_asset};
    use glam::Vec2;

    /// Well-spread directions on the sphere (Fibonacci lattice).
    fn fibonacci_dirs(n: usize) -> Vec<Vec3> {
        let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
        (0..n)
            .map(|k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
                let r = (1.0 - z * z).sqrt();
                let phi = golden * k as f64;
                Vec3::new((r * phi.cos()) as f32, (r * phi.sin()) as f32, z as f32)
            })
            .collect()
    }

    /// A smooth test signal, so any layout sampled in the right place returns ≈ it.
    fn signal(d: Vec3) -> [f32; 3] {
        [1.5 + d.x, 1.5 + d.y, 1.5 + d.z]
    }

    /// Build a probe of `layout` whose texels hold `signal` of their own direction.
    fn synthetic(layout: Layout, n: u32) -> EnvProbe {
        let px = |d: Option<Vec3>| d.map_or([0.0; 3], signal);
        let img = match layout {
            Layout::LatLong => Image::from_fn(2 * n, n, |i, j| {
                px(Some(latlong_dir(Vec2::new((i as f32 + 0.5) / (2 * n) as f32, (j as f32 + 0.5) / n as f32))))
            }),
            Layout::Angular | Layout::Sphere => Image::from_fn(n, n, |i, j| {
                let uv = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                px(if layout == Layout::Angular { angular_dir(uv) } else { sphere_dir(uv) })
            }),
            Layout::VerticalCross => {
                Image::from_fn(3 * n, 4 * n, |i, j| px(vcross_dir(Vec2::new(i as f32 + 0.5, j as f32 + 0.5), n)))
            }
            Layout::HorizontalCross => {
                Image::from_fn(4 * n, 3 * n, |i, j| px(hcross_dir(Vec2::new(i as f32 + 0.5, j as f32 + 0.5), n)))
            }
            Layout::Strip => Image::from_fn(n, 6 * n, |i, j| px(Some(strip_dir(Vec2::new(i as f32, j as f32), n)))),
            Layout::Faces => Image::from_fn(n, 6 * n, |i, j| {
                let uv = Vec2::new((i as f32 + 0.5) / n as f32, ((j % n) as f32 + 0.5) / n as f32);
                px(Some(cube_dir(j / n, uv)))
            }),
        };
        EnvProbe::new(layout, img).unwrap()
    }

    #[test]
    fn every_layout_returns_the_signal_of_its_direction() {
        let layouts = [
            Layout::LatLong,
            Layout::Angular,
            Layout::Sphere,
            Layout::VerticalCross,
            Layout::HorizontalCross,
            Layout::Strip,
            Layout::Faces,
        ];
        for layout in layouts {
            // Disc maps get 128² so their texels are about as fine as the others'.
            let disc = matches!(layout, Layout::Angular | Layout::Sphere);
            let probe = synthetic(layout, if disc { 128 } else { 64 });
            let mut errors = Vec::new();
            for d in fibonacci_dirs(3000) {
                // The mirror ball spends almost no texels near +Z: skip its far cap.
                if layout == Layout::Sphere && d.z > 0.8 {
                    continue;
                }
                let got = probe.radiance(d);
                errors.push((got - Vec3::from_array(signal(d))).abs().max_element());
            }
            errors.sort_by(f32::total_cmp);
            let (median, worst) = (errors[errors.len() / 2], errors[errors.len() - 1]);
            // Bilinear filtering of a smooth signal is second-order accurate, so the typical
            // error is far below a texel (a half-texel shift would give ~0.01). The worst
            // cases sit where filtering is clamped: cube face edges, the lat-long poles and
            // the angular rim.
            assert!(median < 1e-3, "{layout}: median error {median}");
            assert!(worst < 0.03, "{layout}: worst error {worst}");
        }
        // A wrong layout is caught: a lat-long read as mirrored lat-long is far off.
        let probe = synthetic(Layout::LatLong, 64);
        let err = (probe.radiance(Vec3::X) - Vec3::from_array(signal(Vec3::NEG_X))).length();
        assert!(err > 1.0);
    }

    #[test]
    fn bilinear_wraps_horizontally_and_clamps_vertically() {
        let img = Image::from_fn(4, 2, |i, j| [i as f32, j as f32 * 10.0, 1.0]);
        // u = 0 sits halfway between the last and first column centres.
        assert_eq!(img.bilinear(0.0, 0.25), Vec3::new(1.5, 0.0, 1.0));
        assert_eq!(img.bilinear(1.0, 0.25), Vec3::new(1.5, 0.0, 1.0));
        assert_eq!(img.bilinear(0.125, 0.25), Vec3::new(0.0, 0.0, 1.0));
        // Vertically: clamp beyond the first and last row centres, interpolate between.
        assert_eq!(img.bilinear(0.125, 0.0), Vec3::new(0.0, 0.0, 1.0));
        assert_eq!(img.bilinear(0.125, 1.0), Vec3::new(0.0, 10.0, 1.0));
        assert_eq!(img.bilinear(0.125, 0.5), Vec3::new(0.0, 5.0, 1.0));
        assert_eq!(img.bilinear(-0.875, 0.25), Vec3::new(0.0, 0.0, 1.0));
    }

    #[test]
    fn cube_cells_do_not_bleed() {
        // A cross whose used cells are 1 and unused cells 100: no lookup may see the 100s.
        let n = 8;
        let img = Image::from_fn(3 * n, 4 * n, |i, j| {
            let v = if vcross_dir(Vec2::new(i as f32 + 0.5, j as f32 + 0.5), n).is_some() { 1.0 } else { 100.0 };
            [v; 3]
        });
        let probe = EnvProbe::new(Layout::VerticalCross, img).unwrap();
        for d in fibonacci_dirs(2000) {
            assert!((probe.radiance(d) - Vec3::ONE).abs().max_element() < 1e-5, "{d}");
        }
        // Same for the angular map's corners.
        let n = 32;
        let img = Image::from_fn(n, n, |i, j| {
            let uv = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
            [if angular_dir(uv).is_some() { 1.0 } else { 100.0 }; 3]
        });
        let probe = EnvProbe::new(Layout::Angular, img).unwrap();
        for d in fibonacci_dirs(2000).into_iter().chain([Vec3::Z, Vec3::NEG_Z]) {
            assert!((probe.radiance(d) - Vec3::ONE).abs().max_element() < 1e-5, "{d}");
        }
    }

    #[test]
    fn from_faces_matches_faces_layout() {
        let faces: [Image; 6] = std::array::from_fn(|k| Image::from_fn(4, 4, |_, _| [k as f32; 3]));
        let probe = EnvProbe::from_faces(&faces).unwrap();
        for (k, axis) in [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z].into_iter().enumerate() {
            assert_eq!(probe.radiance(axis), Vec3::splat(k as f32));
        }
        let mut bad = faces.clone();
        bad[4] = Image::new(4, 3);
        assert!(EnvProbe::from_faces(&bad).unwrap_err().contains("+Z is 4x3"));
    }

    // ---- Same-scene pairs (README "Verified conventions") -------------------------------

    fn log_luminance(c: Vec3) -> f64 {
        let l = 0.2126 * c.x as f64 + 0.7152 * c.y as f64 + 0.0722 * c.z as f64;
        l.max(1e-4).ln()
    }

    /// (Pearson correlation, median |Δ log L|) between two probes over many directions,
    /// with `warp` applied to the directions sent to `b`.
    fn agreement(a: &EnvProbe, b: &EnvProbe, warp: impl Fn(Vec3) -> Vec3) -> (f64, f64) {
        let dirs = fibonacci_dirs(4000);
        let la: Vec<f64> = dirs.iter().map(|&d| log_luminance(a.radiance(d))).collect();
        let lb: Vec<f64> = dirs.iter().map(|&d| log_luminance(b.radiance(warp(d)))).collect();
        let n = la.len() as f64;
        let (ma, mb) = (la.iter().sum::<f64>() / n, lb.iter().sum::<f64>() / n);
        let cov: f64 = la.iter().zip(&lb).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = la.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = lb.iter().map(|y| (y - mb).powi(2)).sum();
        let mut diff: Vec<f64> = la.iter().zip(&lb).map(|(x, y)| (x - y).abs()).collect();
        diff.sort_by(f64::total_cmp);
        (cov / (va * vb).sqrt(), diff[diff.len() / 2])
    }

    fn probe(rel: &str, layout: Option<Layout>) -> EnvProbe {
        EnvProbe::try_from(load_probe(&test_asset(rel), layout).unwrap()).unwrap()
    }

    #[test]
    fn stage_strip_matches_stage_latlong() {
        let cube = probe("probes/StageEnvCube.exr", None);
        let latlong = probe("probes/StageEnvLatLong.exr", None);
        assert_eq!((cube.layout(), latlong.layout()), (Layout::Strip, Layout::LatLong));
        let (corr, median) = agreement(&cube, &latlong, |d| d);
        assert!(corr > 0.95 && median < 0.1, "corr {corr}, median {median}");
        // Control: a mirrored lookup must score clearly worse, or the test proves nothing.
        let (corr_m, _) = agreement(&cube, &latlong, |d| Vec3::new(-d.x, d.y, d.z));
        assert!(corr_m < 0.8, "mirrored control scored {corr_m}");
    }

    #[test]
    fn rnl_angular_matches_rnl_cross() {
        let angular = probe("probes/rnl_probe.hdr", Some(Layout::Angular));
        let cross = probe("probes/rnl_cross.hdr", None);
        assert_eq!(cross.layout(), Layout::VerticalCross);
        let (corr, median) = agreement(&angular, &cross, |d| d);
        assert!(corr > 0.95 && median < 0.1, "corr {corr}, median {median}");
        let (corr_m, _) = agreement(&angular, &cross, |d| Vec3::new(-d.x, d.y, d.z));
        assert!(corr_m < 0.8, "mirrored control scored {corr_m}");
    }
}
