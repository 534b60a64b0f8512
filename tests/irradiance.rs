//! The irradiance map made at load (src/ibl/irradiance.rs, docs/stability.md "The irradiance
//! map made at load"): `diffuse = "irradiance-map"` without a prefiltered folder convolves the
//! probe on the GPU, and its E(n) — plus the dominant light it leaves out, as the SH does — is
//! the brute-force integral over the probe's own texels.

mod common;
use common::*;
use glam::{Vec2, Vec3};
use ibl::probe::layout;

/// E(n) = Σ L(ω) max(n·ω, 0) dΩ over every texel of a lat-long image (exact texel solid angles).
fn brute_force(img: &ibl::probe::Image, n: Vec3) -> [f64; 3] {
    let (w, h) = (img.width, img.height);
    let mut e = [0.0f64; 3];
    for j in 0..h {
        let (t0, t1) = (std::f64::consts::PI * j as f64 / h as f64, std::f64::consts::PI * (j + 1) as f64 / h as f64);
        let d_omega = 2.0 * std::f64::consts::PI / w as f64 * (t0.cos() - t1.cos());
        for i in 0..w {
            let d = layout::latlong_dir(Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32));
            let c = n.dot(d) as f64;
            if c > 0.0 {
                let l = img.data[(j * w + i) as usize];
                for k in 0..3 {
                    e[k] += l[k] as f64 * c * d_omega;
                }
            }
        }
    }
    e
}

fn luminance(c: [f64; 3]) -> f64 {
    0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
}

/// Relative luminance error of the GPU map (+ the dominant light) against the brute force over
/// the probe reduced to 256 × 128 (a box reduction keeps each region's integral), at every
/// fifth texel of the map: (median, max).
fn map_error(name: &str, probe: &str) -> (f64, f64, bool) {
    let scene = write_scene(
        name,
        &format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nwidth = 8\nheight = 8\n[probe]\npath = \"{}\"\n\
             [render]\ndiffuse = \"irradiance-map\"\n",
            asset(probe).display()
        ),
    );
    let gpu = gpu();
    let session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    let env = &session.renderer.environment;
    let map = env.read_irradiance_map(&gpu).unwrap().expect("made at load, without a prefiltered folder");
    let (_, light, cone) = env.read_irradiance(&gpu).unwrap();
    let full = ibl::probe::load_image(&asset(probe)).unwrap();
    let small = ibl::probe::reduce::reduce_image(&full, 256, 128);
    let n = ibl::ibl::IRRADIANCE_FACE;
    assert_eq!(map.len() as u32, 6 * n * n);
    let mut rel = Vec::new();
    for (t, texel) in map.iter().enumerate().step_by(5) {
        let (face, rem) = (t as u32 / (n * n), t as u32 % (n * n));
        let uv = Vec2::new(((rem % n) as f32 + 0.5) / n as f32, ((rem / n) as f32 + 0.5) / n as f32);
        let d = layout::cube_dir(face, uv).normalize();
        let sun = d.dot(Vec3::from(cone)).max(0.0) as f64;
        let got: [f64; 3] = std::array::from_fn(|k| texel[k] as f64 + light[k] as f64 * sun);
        let want = brute_force(&small, d);
        rel.push((luminance(got) - luminance(want)).abs() / luminance(want).max(1e-6));
    }
    rel.sort_by(f64::total_cmp);
    (rel[rel.len() / 2], rel[rel.len() - 1], light.iter().any(|&x| x > 0.0))
}

#[test]
fn the_map_made_at_load_is_the_brute_force_irradiance() {
    // pisa: no dominant light; rooitou: a small, very bright sun taken out and added back
    for (probe, has_sun) in [("probes/pisa.hdr", false), ("probes/rooitou_park_1k.hdr", true)] {
        let (median, max, sun) = map_error(&format!("irr-{}", probe.len()), probe);
        eprintln!("{probe}: median {:.3} %, max {:.3} %", 100.0 * median, 100.0 * max);
        assert_eq!(sun, has_sun, "{probe}: the dominant light");
        assert!(median < 0.005, "{probe}: median {median}");
        assert!(max < 0.03, "{probe}: max {max}");
    }
}
