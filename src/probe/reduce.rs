//! Area (box) reduction of probes too large to upload whole (docs/stability.md, "Large probes").
//!
//! Why reduce on the CPU rather than upload in tiles: the cube never shows more detail than its
//! own resolution (at most [`MAX_AUTO_CUBE`](super::setup::MAX_AUTO_CUBE) by itself), and a
//! reduced 2:1 lat-long is 2365 to 4728 texels wide, 2.7 to 1.3 mrad a texel at the equator,
//! around the 2.0 mrad (2/1024) of a 1024 cube's face-centre texel: never more than 1.5× finer
//! than the cube samples (so no separate "no finer than 2× the cube" rule is needed), and the
//! auto cube size stays what the full image gets. Tiling would keep detail no cube can show,
//! and cost a pass per tile and a shader that knows tiles; reducing while the file is decoded
//! also bounds the memory a load takes (the decoded image is the dominant cost, 12 B a texel),
//! which tiles would not.
//!
//! The reduction is a box filter: every reduced texel is the exact area average of the source
//! texels under it, so the mean radiance (and the power of a small sun, however few texels it
//! covers) is preserved up to f32 rounding, exactly for power-of-two factors with values whose
//! sums are exact. Every layout is a grid of square cells (lat-long 2×1, angular and mirror ball
//! 1×1, crosses 3×4 / 4×3, strip and faces 1×6); the cell edge N is reduced to ⌈N/k⌉ for the
//! smallest whole k that fits, so cell boundaries stay on texel boundaries and no texel of a
//! cross face mixes with a neighbouring cell. When k divides N the box is exactly k×k; otherwise
//! the footprint is N/⌈N/k⌉ texels wide and edge texels count by the fraction they overlap.

use std::collections::HashMap;

use super::sanitize::INF_FALLBACK;
use super::setup::auto_cube_size;
use super::{Image, Layout, SanitizeReport};

/// Largest decoded probe, in bytes of f32 RGB, that a load keeps at its own resolution: 128 MiB,
/// WebGPU's default `max_storage_buffer_binding_size`, which every device grants (the probe is
/// uploaded as one storage binding). Larger probes are box-reduced while they are decoded; see
/// [`reduced_size`].
pub const SOURCE_BUDGET_BYTES: u64 = 128 << 20;

/// Bytes of one decoded texel (f32 RGB).
pub const TEXEL_BYTES: u64 = 12;

/// The grid of square cells `layout` lays out in a `width × height` image: (columns, rows, cell
/// edge). `None` where the image does not have the layout's shape.
pub fn cells(layout: Layout, width: u32, height: u32) -> Option<(u32, u32, u32)> {
    let (cx, cy) = match layout {
        Layout::LatLong => (2, 1),
        Layout::Angular | Layout::Sphere => (1, 1),
        Layout::VerticalCross => (3, 4),
        Layout::HorizontalCross => (4, 3),
        Layout::Strip | Layout::Faces => (1, 6),
    };
    let n = width / cx;
    (n > 0 && n * cx == width && height as u64 == cy as u64 * n as u64).then_some((cx, cy, n))
}

fn bytes_of(cx: u32, cy: u32, n: u32) -> u64 {
    cx as u64 * cy as u64 * n as u64 * n as u64 * TEXEL_BYTES
}

/// The size a probe of `layout` and `width × height` is reduced to when it is loaded
/// ([`crate::probe::load_probe`]): unchanged if it fits [`SOURCE_BUDGET_BYTES`] (every 1k, 2k
/// and 4k lat-long does), otherwise each cell edge N becomes ⌈N/k⌉ for the smallest whole k that
/// fits, e.g. 8192×4096 → 4096×2048 (k = 2), 16384×8192 → 4096×2048 (k = 4).
///
/// It never reduces so far that [`auto_cube_size`] would pick a smaller cube than for the full
/// image: a cross with 1024² faces (144 MiB) stays whole, since halving it would drop its cube
/// from 1024 to 512. Such an image still over a device's own limit is reduced further at upload
/// (`ibl::ibl::ProbeToCube`, with [`reduced_to_fit`]). A size that is not the layout's shape is
/// returned unchanged (the layout check reports it).
pub fn reduced_size(layout: Layout, width: u32, height: u32) -> (u32, u32) {
    let Some((cx, cy, n)) = cells(layout, width, height) else {
        return (width, height);
    };
    let full_cube = auto_cube_size(layout, width, height).0;
    let mut k = 1;
    loop {
        let nk = n.div_ceil(k);
        let next = n.div_ceil(k + 1);
        if bytes_of(cx, cy, nk) <= SOURCE_BUDGET_BYTES || auto_cube_size(layout, cx * next, cy * next).0 < full_cube {
            return (cx * nk, cy * nk);
        }
        k += 1;
    }
}

/// The largest reduction of a `layout` image (cell edge ⌈N/k⌉, smallest whole k) that holds at
/// most `max_bytes` as f32 RGB: what the upload falls back to on a device whose storage-binding
/// or buffer limit is below the probe (a device made by another program with its own limits).
/// Unchanged if it already fits. A size that is not the layout's shape is reduced per axis.
pub fn reduced_to_fit(layout: Layout, width: u32, height: u32, max_bytes: u64) -> (u32, u32) {
    let size = |k: u32| match cells(layout, width, height) {
        Some((cx, cy, n)) => (cx * n.div_ceil(k), cy * n.div_ceil(k)),
        None => (width.div_ceil(k), height.div_ceil(k)),
    };
    let smallest = size(width.max(height));
    (1..).map(size).find(|&(w, h)| w as u64 * h as u64 * TEXEL_BYTES <= max_bytes || (w, h) == smallest).unwrap()
}

/// Box-reduce a whole image to `width × height` (each at most the source's). The image is
/// expected sanitised; non-finite and negative samples are cleaned as [`super::sanitize()`]
/// would before averaging.
pub fn reduce_image(image: &Image, width: u32, height: u32) -> Image {
    let mut r = Reducer::new(image.width, image.height, width, height);
    for (y, row) in image.data.chunks_exact(image.width as usize).enumerate() {
        r.put_row(y as u32, row);
    }
    r.finish(None).0
}

/// Where one source texel lands along an axis: weight `w0` into dst index `first` and `w1`
/// into `first + 1` (0 when it lies inside one dst texel).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Tap {
    first: u32,
    w0: f32,
    w1: f32,
}

/// Area weights from `n` source texels to `m ≤ n` reduced ones. In units of 1/m of a source
/// texel, source s spans [s·m, (s+1)·m) and reduced d spans [d·n, (d+1)·n); a texel's weight is
/// its overlap over the reduced texel's length n, so each reduced texel's weights sum to 1 and
/// each source texel's to m/n. Integer arithmetic: the overlaps are exact.
fn taps(n: u32, m: u32) -> Vec<Tap> {
    assert!(0 < m && m <= n, "reduce {n} to {m}");
    let (n64, m64) = (n as u64, m as u64);
    (0..n64)
        .map(|s| {
            let start = s * m64;
            let first = start / n64;
            let boundary = (first + 1) * n64;
            let overlap0 = ((s + 1) * m64).min(boundary) - start;
            Tap {
                first: first as u32,
                w0: (overlap0 as f64 / n64 as f64) as f32,
                w1: ((m64 - overlap0) as f64 / n64 as f64) as f32,
            }
        })
        .collect()
}

/// A box reduction fed row by row (RGBE scanlines, [`Reducer::put_row`]) or texel by texel in
/// any order (OpenEXR blocks and tiles, [`Reducer::put_texel`]), so the full-resolution image is
/// never held. Samples are cleaned as [`super::sanitize()`] would clean the full image first
/// (NaN, −Inf and negatives → 0, +Inf → the channel's largest finite value, known only at the
/// end: +Inf samples are remembered by where they land), and counted at full resolution.
pub struct Reducer {
    src: (u32, u32),
    dst: (u32, u32),
    x_taps: Vec<Tap>,
    y_taps: Vec<Tap>,
    /// Weighted sums of the finite samples, `dst.0 × dst.1` texels.
    acc: Vec<[f32; 3]>,
    /// One row reduced horizontally (scratch).
    row: Vec<[f32; 3]>,
    report: SanitizeReport,
    channel_max: [Option<f32>; 3],
    /// (reduced texel · 3 + channel) → total weight of the +Inf samples that land there.
    inf: HashMap<usize, f32>,
}

impl Reducer {
    /// Reduce a `src_w × src_h` image to `dst_w × dst_h` (each at most the source's, not 0).
    pub fn new(src_w: u32, src_h: u32, dst_w: u32, dst_h: u32) -> Reducer {
        Reducer {
            src: (src_w, src_h),
            dst: (dst_w, dst_h),
            x_taps: taps(src_w, dst_w),
            y_taps: taps(src_h, dst_h),
            acc: vec![[0.0; 3]; dst_w as usize * dst_h as usize],
            row: vec![[0.0; 3]; dst_w as usize],
            report: SanitizeReport::default(),
            channel_max: [None; 3],
            inf: HashMap::new(),
        }
    }

    /// The full-resolution size being reduced.
    pub fn source_size(&self) -> (u32, u32) {
        self.src
    }

    /// The reduced size.
    pub fn size(&self) -> (u32, u32) {
        self.dst
    }

    /// Largest finite (non-negative) value of each channel seen so far; `None` where none was.
    pub fn channel_max(&self) -> [Option<f32>; 3] {
        self.channel_max
    }

    /// The sample cleaned as `sanitize` would, with a bit per channel that was +Inf.
    #[inline]
    fn clean(&mut self, px: [f32; 3]) -> ([f32; 3], u8) {
        let mut out = px;
        let mut inf = 0u8;
        for c in 0..3 {
            let v = px[c];
            if v.is_finite() {
                let m = v.max(0.0);
                self.channel_max[c] = Some(self.channel_max[c].map_or(m, |old| old.max(m)));
                if v < 0.0 {
                    self.report.negative += 1;
                    out[c] = 0.0;
                }
            } else {
                out[c] = 0.0;
                if v.is_nan() {
                    self.report.nan += 1;
                } else if v > 0.0 {
                    self.report.pos_inf += 1;
                    inf |= 1 << c;
                } else {
                    self.report.neg_inf += 1;
                }
            }
        }
        (out, inf)
    }

    fn remember_inf(&mut self, tx: Tap, ty: Tap, mask: u8) {
        let w = self.dst.0 as usize;
        for (dy, wy) in [(ty.first, ty.w0), (ty.first + 1, ty.w1)] {
            for (dx, wx) in [(tx.first, tx.w0), (tx.first + 1, tx.w1)] {
                if wx == 0.0 || wy == 0.0 {
                    continue;
                }
                let texel = dy as usize * w + dx as usize;
                for c in (0..3).filter(|c| mask & (1 << c) != 0) {
                    *self.inf.entry(texel * 3 + c).or_insert(0.0) += wx * wy;
                }
            }
        }
    }

    /// Add source row `y` (0 = top), `src_w` texels.
    pub fn put_row(&mut self, y: u32, texels: &[[f32; 3]]) {
        assert_eq!(texels.len(), self.src.0 as usize, "row length");
        let ty = self.y_taps[y as usize];
        self.row.fill([0.0; 3]);
        for (x, &px) in texels.iter().enumerate() {
            let tx = self.x_taps[x];
            let (v, inf) = self.clean(px);
            if inf != 0 {
                self.remember_inf(tx, ty, inf);
            }
            let d = &mut self.row[tx.first as usize];
            for c in 0..3 {
                d[c] += v[c] * tx.w0;
            }
            if tx.w1 != 0.0 {
                let d = &mut self.row[tx.first as usize + 1];
                for c in 0..3 {
                    d[c] += v[c] * tx.w1;
                }
            }
        }
        let w = self.dst.0 as usize;
        for (dy, wy) in [(ty.first, ty.w0), (ty.first + 1, ty.w1)] {
            if wy == 0.0 {
                continue;
            }
            let dst = &mut self.acc[dy as usize * w..(dy as usize + 1) * w];
            for (a, r) in dst.iter_mut().zip(&self.row) {
                for c in 0..3 {
                    a[c] += r[c] * wy;
                }
            }
        }
    }

    /// Add the source texel at column `x`, row `y` (0 = top). Any order; each texel once.
    pub fn put_texel(&mut self, x: u32, y: u32, px: [f32; 3]) {
        let (tx, ty) = (self.x_taps[x as usize], self.y_taps[y as usize]);
        let (v, inf) = self.clean(px);
        if inf != 0 {
            self.remember_inf(tx, ty, inf);
        }
        let w = self.dst.0 as usize;
        for (dy, wy) in [(ty.first, ty.w0), (ty.first + 1, ty.w1)] {
            for (dx, wx) in [(tx.first, tx.w0), (tx.first + 1, tx.w1)] {
                if wx == 0.0 || wy == 0.0 {
                    continue;
                }
                let a = &mut self.acc[dy as usize * w + dx as usize];
                for c in 0..3 {
                    a[c] += v[c] * wx * wy;
                }
            }
        }
    }

    /// The reduced image and what cleaning replaced (counted in source samples). +Inf samples
    /// become `inf_value` (per channel), or by default this image's [`Reducer::channel_max`]
    /// (65504 for a channel with no finite value), as `sanitize` does.
    pub fn finish(self, inf_value: Option<[f32; 3]>) -> (Image, SanitizeReport) {
        let inf_value = inf_value.unwrap_or(self.channel_max.map(|m| m.unwrap_or(INF_FALLBACK)));
        let mut data = self.acc;
        for (&key, &w) in &self.inf {
            data[key / 3][key % 3] += w * inf_value[key % 3];
        }
        (Image { width: self.dst.0, height: self.dst.1, data }, self.report)
    }
}

/// Where a decoder puts its texels: the full image, or a reduction of it.
pub(crate) enum Target {
    /// Full resolution (the probe fits, or a plain image read).
    Full(Image),
    /// Reduced while decoding.
    Reduced(Reducer),
}

impl Target {
    /// The target for a `width × height` file that `plan` wants at `plan(width, height)`. The
    /// caller has checked the size ([`super::check_dimensions`] where it is kept whole).
    pub(crate) fn new(width: u32, height: u32, plan: &dyn Fn(u32, u32) -> (u32, u32)) -> Target {
        let (w, h) = plan(width, height);
        if (w, h) == (width, height) {
            Target::Full(Image { width, height, data: vec![[0.0; 3]; width as usize * height as usize] })
        } else {
            Target::Reduced(Reducer::new(width, height, w.clamp(1, width), h.clamp(1, height)))
        }
    }

    /// The size of the file being decoded.
    pub(crate) fn source_size(&self) -> (u32, u32) {
        match self {
            Target::Full(image) => (image.width, image.height),
            Target::Reduced(r) => r.source_size(),
        }
    }

    /// Source row `y` (0 = top).
    pub(crate) fn put_row(&mut self, y: u32, texels: &[[f32; 3]]) {
        match self {
            Target::Full(image) => {
                let w = image.width as usize;
                image.data[y as usize * w..(y as usize + 1) * w].copy_from_slice(texels);
            }
            Target::Reduced(r) => r.put_row(y, texels),
        }
    }

    /// Source texel (x, y).
    #[inline]
    pub(crate) fn put_texel(&mut self, x: u32, y: u32, px: [f32; 3]) {
        match self {
            Target::Full(image) => image.data[y as usize * image.width as usize + x as usize] = px,
            Target::Reduced(r) => r.put_texel(x, y, px),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::sanitize;

    fn mean(img: &Image) -> [f64; 3] {
        let mut s = [0.0f64; 3];
        for px in &img.data {
            for c in 0..3 {
                s[c] += px[c] as f64;
            }
        }
        s.map(|v| v / img.data.len() as f64)
    }

    /// Values with few mantissa bits: every sum below is exact in f32.
    fn dyadic(w: u32, h: u32) -> Image {
        Image::from_fn(w, h, |i, j| {
            let k = (i * 7 + j * 13) % 32;
            [k as f32, (k % 5) as f32 * 0.5, if (i, j) == (3, 1) { 4096.0 } else { 0.25 }]
        })
    }

    #[test]
    fn taps_are_area_weights() {
        let t = taps(8, 4);
        assert!(t.iter().all(|t| t.w0 == 0.5 && t.w1 == 0.0));
        assert_eq!(t.iter().map(|t| t.first).collect::<Vec<_>>(), [0, 0, 1, 1, 2, 2, 3, 3]);
        // 5 → 2: each reduced texel covers 2.5 source texels; texel 2 is split half and half.
        let t = taps(5, 2);
        assert_eq!(t[2], Tap { first: 0, w0: 0.2, w1: 0.2 });
        for d in 0..2 {
            let sum: f32 = t
                .iter()
                .map(|t| {
                    if t.first == d {
                        t.w0
                    } else if t.first + 1 == d {
                        t.w1
                    } else {
                        0.0
                    }
                })
                .sum();
            assert!((sum - 1.0).abs() < 1e-6, "{sum}");
        }
        assert!(taps(7, 7).iter().enumerate().all(|(s, t)| t.first == s as u32 && t.w0 == 1.0 && t.w1 == 0.0));
    }

    #[test]
    fn box_reduction_preserves_the_mean_exactly() {
        let img = dyadic(64, 32);
        for k in [2, 4, 8] {
            let r = reduce_image(&img, 64 / k, 32 / k);
            assert_eq!((r.width, r.height), (64 / k, 32 / k));
            assert_eq!(mean(&r), mean(&img), "k = {k}");
            // each reduced texel is the plain average of its k×k block
            let block: f64 =
                (0..k).flat_map(|j| (0..k).map(move |i| (i, j))).map(|(i, j)| img.texel(k + i, k + j)[0] as f64).sum();
            assert_eq!(r.texel(1, 1)[0] as f64, block / (k * k) as f64);
        }
    }

    #[test]
    fn fractional_reduction_preserves_the_mean() {
        let img = dyadic(30, 15);
        let r = reduce_image(&img, 8, 4);
        let (a, b) = (mean(&img), mean(&r));
        for c in 0..3 {
            assert!((a[c] - b[c]).abs() <= 1e-6 * a[c], "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn a_one_texel_sun_keeps_its_power() {
        // 1e6 in one texel of a 4096 × 2048 map: after 2×2 it is 2.5e5 in one texel, and the
        // power (sum × texel area) is the same; by k = 3 it spreads over fractional footprints.
        let mut img = Image::new(48, 24);
        img.data[10 * 48 + 17] = [1e6, 0.0, 0.0];
        let r = reduce_image(&img, 24, 12);
        assert_eq!(r.texel(8, 5), [2.5e5, 0.0, 0.0]);
        for (w, h) in [(24, 12), (16, 8), (10, 5), (7, 3)] {
            let r = reduce_image(&img, w, h);
            let power: f64 = r.data.iter().map(|p| p[0] as f64).sum::<f64>() * (48.0 * 24.0) / (w * h) as f64;
            assert!((power - 1e6).abs() < 1e6 * 1e-6, "{w}x{h}: {power}");
        }
    }

    #[test]
    fn texel_order_does_not_matter_and_sanitizes_like_the_full_image() {
        let mut img = dyadic(12, 6);
        img.data[5] = [f32::NAN, f32::INFINITY, -2.0];
        img.data[40] = [f32::NEG_INFINITY, 1.0, f32::INFINITY];
        let mut clean = img.clone();
        let expected_report = sanitize(&mut clean);
        let expected = reduce_image(&clean, 4, 2);

        let mut by_rows = Reducer::new(12, 6, 4, 2);
        for (y, row) in img.data.chunks_exact(12).enumerate() {
            by_rows.put_row(y as u32, row);
        }
        let mut by_texels = Reducer::new(12, 6, 4, 2);
        for i in (0..72).rev() {
            by_texels.put_texel(i % 12, i / 12, img.data[i as usize]);
        }
        for r in [by_rows, by_texels] {
            let (got, report) = r.finish(None);
            assert_eq!(report, expected_report);
            for (a, b) in got.data.iter().zip(&expected.data) {
                for c in 0..3 {
                    assert!((a[c] - b[c]).abs() <= 1e-6 * b[c].abs().max(1.0), "{a:?} vs {b:?}");
                }
            }
        }
    }

    #[test]
    fn sizes() {
        use Layout::*;
        // Everything up to 4k lat-long is kept whole: 4096 × 2048 is 96 MiB.
        for (w, h) in [(256, 128), (1024, 512), (2048, 1024), (4096, 2048)] {
            assert_eq!(reduced_size(LatLong, w, h), (w, h));
        }
        assert_eq!(reduced_size(LatLong, 8192, 4096), (4096, 2048));
        assert_eq!(reduced_size(LatLong, 16384, 8192), (4096, 2048));
        assert_eq!(reduced_size(LatLong, 6144, 3072), (3072, 1536));
        assert_eq!(reduced_size(LatLong, 12000, 6000), (4000, 2000));
        assert_eq!(reduced_size(Angular, 16384, 16384), (3277, 3277));
        assert_eq!(reduced_size(Strip, 2048, 12288), (1024, 6144));
        // A cross with 1024² faces stays whole (its cube would drop to 512); 2048² faces go to
        // ⌈2048/3⌉ = 683, since 1024² faces do not fit.
        assert_eq!(reduced_size(VerticalCross, 3072, 4096), (3072, 4096));
        assert_eq!(reduced_size(VerticalCross, 6144, 8192), (2049, 2732));
        assert_eq!(reduced_size(HorizontalCross, 8192, 6144), (2732, 2049));
        // Not the layout's shape: left to the layout check.
        assert_eq!(reduced_size(LatLong, 9000, 4000), (9000, 4000));
    }

    #[test]
    fn reduction_keeps_the_shape_the_budget_and_the_auto_cube() {
        use Layout::*;
        for layout in [LatLong, Angular, Sphere, VerticalCross, HorizontalCross, Strip, Faces] {
            for n in [64, 500, 965, 966, 1000, 1024, 1365, 1366, 2048, 2730, 2731, 3000, 4096, 5000, 8192] {
                let (cx, cy) = match layout {
                    LatLong => (2, 1),
                    Angular | Sphere => (1, 1),
                    VerticalCross => (3, 4),
                    HorizontalCross => (4, 3),
                    Strip | Faces => (1, 6),
                };
                let (w, h) = (cx * n, cy * n);
                if w > 16384 || h > 16384 {
                    continue;
                }
                let (rw, rh) = reduced_size(layout, w, h);
                let what = format!("{layout} {w}x{h} -> {rw}x{rh}");
                assert_eq!(crate::probe::validate_shape(layout, rw, rh), Ok(layout), "{what}");
                assert_eq!(auto_cube_size(layout, rw, rh).0, auto_cube_size(layout, w, h).0, "{what}");
                let bytes = rw as u64 * rh as u64 * TEXEL_BYTES;
                // within the budget, or only as far over it as keeping the cube needs (144 MiB)
                assert!(bytes <= SOURCE_BUDGET_BYTES || bytes <= 12 * 1024 * 1024 * TEXEL_BYTES, "{what}");
                if (w as u64 * h as u64 * TEXEL_BYTES) <= SOURCE_BUDGET_BYTES {
                    assert_eq!((rw, rh), (w, h), "{what}");
                }
            }
        }
    }

    #[test]
    fn fit_to_a_device_limit() {
        use Layout::*;
        assert_eq!(reduced_to_fit(LatLong, 1024, 512, 128 << 20), (1024, 512));
        assert_eq!(reduced_to_fit(LatLong, 1024, 512, 4 << 20), (512, 256));
        assert_eq!(reduced_to_fit(VerticalCross, 3072, 4096, 128 << 20), (1536, 2048));
        assert_eq!(reduced_to_fit(Faces, 100, 600, 12 * 6 * 50 * 50), (50, 300));
        assert_eq!(reduced_to_fit(Faces, 100, 600, 12 * 6 * 50 * 50 - 1), (34, 204));
        assert_eq!(reduced_to_fit(LatLong, 9, 5, 12 * 4), (2, 1));
        assert_eq!(reduced_to_fit(LatLong, 9, 5, 1), (1, 1));
    }
}
