//! Edge filtering after the fact (`[render] edge_aa`, shaders/edge_aa.wgsl; docs/antialiasing.md,
//! "Edge filtering after the fact"): the camera renders one sample a pixel into `input`, and a
//! full-screen pass writes the frame with each edge pixel mixed with its neighbour across the
//! edge by the coverage FXAA's search estimates. [`edge_aa`] is its CPU twin.

use crate::codes::{EDGE_AA_FLOOR, EDGE_AA_STEPS, EDGE_AA_STOPS, EDGE_AA_SUBPIX};
use crate::gpu::{draw_fullscreen, texture_pass, PassTimer};

/// The edge filter of the camera frame: its input and its full-screen pass.
pub struct EdgeAa {
    /// What the camera (or its resolve) renders into; the pass reads it.
    pub input: wgpu::TextureView,
    /// `input`'s texture (the silhouette pass copies into it).
    pub input_texture: wgpu::Texture,
    pipeline: wgpu::RenderPipeline,
    bind: wgpu::BindGroup,
}

impl EdgeAa {
    /// A `width × height` input of `format` and the pass that filters it into a target of the
    /// same format and size.
    pub fn new(gpu: &crate::gpu::Gpu, (width, height): (u32, u32), format: wgpu::TextureFormat) -> EdgeAa {
        let device = &gpu.device;
        let input_texture = super::targets::render_target(
            device,
            "edge_aa input",
            width,
            height,
            format,
            // COPY_DST: the silhouette pass copies its input here first
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_DST,
            1,
        );
        let input = input_texture.create_view(&Default::default());
        let constants = [("LAST_X", (width - 1) as f64), ("LAST_Y", (height - 1) as f64)];
        let (pipeline, bind) = texture_pass(gpu, "edge_aa", "fs_edge_aa", (0, &input, false), &constants, format);
        EdgeAa { input, input_texture, pipeline, bind }
    }

    /// Filter `input` into `target`.
    pub fn encode(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView, timer: &mut PassTimer) {
        draw_fullscreen(encoder, "edge_aa", target, &self.pipeline, &self.bind, timer.render_pass("edge_aa"));
    }
}

/// shaders/edge_aa.wgsl `edge_aa_step`.
fn step(i: u32) -> i32 {
    match i {
        0..=4 => 1,
        5..=7 => 2,
        8..=9 => 4,
        _ => 8,
    }
}

/// The CPU twin of shaders/edge_aa.wgsl: `rgba` is `width × height`, row 0 on top; alpha comes
/// back 1, as the pass writes it.
pub fn edge_aa(rgba: &[[f32; 4]], width: u32, height: u32) -> Vec<[f32; 4]> {
    let (w, h) = (width as i32, height as i32);
    let texel = |x: i32, y: i32| rgba[(y.clamp(0, h - 1) * w + x.clamp(0, w - 1)) as usize];
    // shaders/edge_aa.wgsl `aa_luma`: log2 read off the float's bits
    let luma = |c: [f32; 4]| {
        let l = (0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]).max(0.0) + EDGE_AA_FLOOR;
        l.to_bits() as f32 / 8388608.0 - 127.0
    };
    let l = |x: i32, y: i32| luma(texel(x, y));
    let mut out = Vec::with_capacity(rgba.len());
    for y in 0..h {
        for x in 0..w {
            let c = texel(x, y);
            let keep = [c[0], c[1], c[2], 1.0];
            let (lc, ln, ls, lw, le) = (luma(c), l(x, y - 1), l(x, y + 1), l(x - 1, y), l(x + 1, y));
            let lmax = lc.max(ln).max(ls).max(lw).max(le);
            let lmin = lc.min(ln).min(ls).min(lw).min(le);
            let range = lmax - lmin;
            if range < EDGE_AA_STOPS {
                out.push(keep);
                continue;
            }
            let (lnw, lne, lsw, lse) = (l(x - 1, y - 1), l(x + 1, y - 1), l(x - 1, y + 1), l(x + 1, y + 1));
            let avg = (2.0 * (ln + ls + lw + le) + (lnw + lne + lsw + lse)) / 12.0;
            let t = ((avg - lc).abs() / range).clamp(0.0, 1.0);
            let sub = t * t * (3.0 - 2.0 * t);
            let sub_blend = sub * sub * EDGE_AA_SUBPIX;
            let along_x =
                (lnw - 2.0 * lw + lsw).abs() + 2.0 * (ln - 2.0 * lc + ls).abs() + (lne - 2.0 * le + lse).abs();
            let along_y =
                (lnw - 2.0 * ln + lne).abs() + 2.0 * (lw - 2.0 * lc + le).abs() + (lsw - 2.0 * ls + lse).abs();
            let horizontal = along_x >= along_y;
            let (l1, l2) = if horizontal { (ln, ls) } else { (lw, le) };
            let (g1, g2) = ((l1 - lc).abs(), (l2 - lc).abs());
            let first = g1 >= g2;
            let sign = if first { -1 } else { 1 };
            let across = if horizontal { (0, sign) } else { (sign, 0) };
            let along = if horizontal { (1, 0) } else { (0, 1) };
            let lfar = if first { l1 } else { l2 };
            let threshold = 0.25 * g1.max(g2);
            let ledge = 0.5 * (lc + lfar);
            let end = |d: i32| {
                let (qx, qy) = (x + along.0 * d, y + along.1 * d);
                0.5 * (l(qx, qy) + l(qx + across.0, qy + across.1)) - ledge
            };
            let (mut dn, mut dp, mut en, mut ep) = (0, 0, 0.0f32, 0.0f32);
            let (mut done_n, mut done_p) = (false, false);
            for i in 0..EDGE_AA_STEPS {
                if !done_n {
                    dn += step(i);
                    en = end(-dn);
                    done_n = en.abs() >= threshold;
                }
                if !done_p {
                    dp += step(i);
                    ep = end(dp);
                    done_p = ep.abs() >= threshold;
                }
                if done_n && done_p {
                    break;
                }
            }
            let nearer_n = dn < dp;
            let nearer = dn.min(dp) as f32;
            let length = (dn + dp) as f32;
            let e_end = if nearer_n { en } else { ep };
            let crosses = (e_end < 0.0) != (lc < ledge);
            let edge_blend = if crosses { 0.5 - nearer / length } else { 0.0 };
            let f = texel(x + across.0, y + across.1);
            let finite = |p: [f32; 4]| p[..3].iter().all(|v| v.is_finite());
            let blend = edge_blend.max(sub_blend);
            let wgt = if finite(c) && finite(f) && blend.abs() <= 1.0 { blend } else { 0.0 };
            if wgt == 0.0 {
                out.push(keep);
                continue;
            }
            out.push([c[0] + (f[0] - c[0]) * wgt, c[1] + (f[1] - c[1]) * wgt, c[2] + (f[2] - c[2]) * wgt, 1.0]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A disc of radiance 4 on 0.05, its pixels at one sample (the pixel centre's side of the
    /// circle) and at their exact coverage (a 16 × 16 grid a pixel).
    fn disc(n: u32, exact: bool) -> Vec<[f32; 4]> {
        let (cx, cy, r) = (n as f32 * 0.47, n as f32 * 0.53, n as f32 * 0.31);
        let inside = |x: f32, y: f32| ((x - cx).powi(2) + (y - cy).powi(2)) < r * r;
        let mut v = Vec::new();
        for y in 0..n {
            for x in 0..n {
                let cover = if exact {
                    let k = 16;
                    let mut c = 0;
                    for j in 0..k {
                        for i in 0..k {
                            let (sx, sy) =
                                (x as f32 + (i as f32 + 0.5) / k as f32, y as f32 + (j as f32 + 0.5) / k as f32);
                            c += inside(sx, sy) as u32;
                        }
                    }
                    c as f32 / (k * k) as f32
                } else {
                    inside(x as f32 + 0.5, y as f32 + 0.5) as u32 as f32
                };
                let l = 0.05 + 3.95 * cover;
                v.push([l, l, l, 1.0]);
            }
        }
        v
    }

    /// The filter brings a one-sample disc's silhouette closer to its exact coverage: the mean
    /// absolute error over the pixels the circle crosses falls by more than half.
    #[test]
    fn edge_filtering_approaches_the_coverage() {
        let n = 96;
        let (one, exact) = (disc(n, false), disc(n, true));
        let filtered = edge_aa(&one, n, n);
        let (mut before, mut after, mut count) = (0.0, 0.0, 0);
        for i in 0..one.len() {
            if exact[i][0] > 0.06 && exact[i][0] < 3.99 {
                before += (one[i][0] - exact[i][0]).abs();
                after += (filtered[i][0] - exact[i][0]).abs();
                count += 1;
            }
        }
        assert!(count > 100);
        assert!(after < 0.5 * before, "edge error {after} against {before} unfiltered ({count} pixels)");
        // and a flat image, or one with no step of EDGE_AA_STOPS, comes back as it was
        let flat: Vec<[f32; 4]> = (0..n * n).map(|i| [1.0 + 0.2 * ((i % 7) as f32 / 7.0), 1.0, 1.0, 1.0]).collect();
        assert_eq!(edge_aa(&flat, n, n), flat);
        // a non-finite pixel spreads to no neighbour
        let mut bad = one.clone();
        bad[(n * n / 2 + n / 2) as usize] = [f32::NAN, 0.0, f32::INFINITY, 1.0];
        let out = edge_aa(&bad, n, n);
        let non_finite = out.iter().filter(|p| p[..3].iter().any(|v| !v.is_finite())).count();
        assert_eq!(non_finite, 1);
        // and a frame of one pixel, or one row, is filtered without reading outside it
        assert_eq!(edge_aa(&[[2.0, 2.0, 2.0, 1.0]], 1, 1), vec![[2.0, 2.0, 2.0, 1.0]]);
        assert_eq!(edge_aa(&one[..n as usize], n, 1).len(), n as usize);
    }
}
