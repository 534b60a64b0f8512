//! Replace texel values that would poison filtering, SH projection and importance sampling.

use std::fmt;

use super::Image;

/// How many channel values (samples, not pixels) [`sanitize`] replaced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SanitizeReport {
    /// NaN → 0.
    pub nan: u64,
    /// +Inf → the channel's largest finite value (65504, the f16 maximum, if it has none).
    pub pos_inf: u64,
    /// −Inf → 0.
    pub neg_inf: u64,
    /// Finite negative → 0 (radiance cannot be negative).
    pub negative: u64,
}

impl SanitizeReport {
    /// Nothing was replaced.
    pub fn is_clean(&self) -> bool {
        self.total() == 0
    }

    /// Channel values replaced, all kinds together.
    pub fn total(&self) -> u64 {
        self.nan + self.pos_inf + self.neg_inf + self.negative
    }
}

impl fmt::Display for SanitizeReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_clean() {
            return f.write_str("all samples finite and non-negative");
        }
        write!(
            f,
            "replaced {} samples: {} NaN -> 0, {} +Inf -> channel max, {} -Inf -> 0, {} negative -> 0",
            self.total(),
            self.nan,
            self.pos_inf,
            self.neg_inf,
            self.negative
        )
    }
}

/// Replacement for +Inf in a channel that holds no finite value at all.
pub(crate) const INF_FALLBACK: f32 = 65504.0;

/// Clean `image` in place and report what was replaced.
pub fn sanitize(image: &mut Image) -> SanitizeReport {
    // +Inf is most likely a clipped light: keep it as bright as the brightest finite texel
    // of that channel rather than dropping it.
    let mut channel_max = [None::<f32>; 3];
    for px in &image.data {
        for (c, &v) in px.iter().enumerate() {
            if v.is_finite() {
                let v = v.max(0.0);
                channel_max[c] = Some(channel_max[c].map_or(v, |m| m.max(v)));
            }
        }
    }
    let inf_value = channel_max.map(|m| m.unwrap_or(INF_FALLBACK));

    let mut report = SanitizeReport::default();
    for px in &mut image.data {
        for (c, v) in px.iter_mut().enumerate() {
            if v.is_nan() {
                report.nan += 1;
                *v = 0.0;
            } else if *v == f32::INFINITY {
                report.pos_inf += 1;
                *v = inf_value[c];
            } else if *v == f32::NEG_INFINITY {
                report.neg_inf += 1;
                *v = 0.0;
            } else if *v < 0.0 {
                report.negative += 1;
                *v = 0.0;
            }
        }
    }
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_and_replacements() {
        let mut img = Image {
            width: 3,
            height: 2,
            data: vec![
                [f32::NAN, 1.0, 2.0],
                [f32::INFINITY, f32::INFINITY, -3.0],
                [5.0, 0.5, f32::NEG_INFINITY],
                [-0.25, f32::NAN, 7.0],
                [2.0, 9.0, f32::INFINITY],
                [-0.0, 0.0, 1e30],
            ],
        };
        let report = sanitize(&mut img);
        assert_eq!(report, SanitizeReport { nan: 2, pos_inf: 3, neg_inf: 1, negative: 2 });
        assert!(!report.is_clean());
        assert_eq!(
            img.data,
            vec![
                [0.0, 1.0, 2.0],
                [5.0, 9.0, 0.0],
                [5.0, 0.5, 0.0],
                [0.0, 0.0, 7.0],
                [2.0, 9.0, 1e30],
                [-0.0, 0.0, 1e30],
            ]
        );
        let text = report.to_string();
        assert!(!text.contains('\n'));
        assert_eq!(text, "replaced 8 samples: 2 NaN -> 0, 3 +Inf -> channel max, 1 -Inf -> 0, 2 negative -> 0");
        // A second pass finds nothing.
        assert!(sanitize(&mut img).is_clean());
    }

    #[test]
    fn inf_without_finite_values_uses_f16_max() {
        let mut img = Image { width: 2, height: 1, data: vec![[f32::INFINITY, 1.0, f32::NAN]; 2] };
        let report = sanitize(&mut img);
        assert_eq!(report.pos_inf, 2);
        assert_eq!(img.data, vec![[65504.0, 1.0, 0.0]; 2]);
    }

    #[test]
    fn clean_image_is_untouched() {
        let mut img = Image::from_fn(4, 4, |i, j| [i as f32, j as f32, 0.5]);
        let before = img.clone();
        let report = sanitize(&mut img);
        assert!(report.is_clean());
        assert_eq!(report.to_string(), "all samples finite and non-negative");
        assert_eq!(img, before);
    }
}
