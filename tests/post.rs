//! The post chain's guarantees that do not need numpy: the NaN/Inf firewall, black stays black
//! under automatic exposure, and with bloom and vignette off the display value is
//! tonemap(exposure · frame) (pytools/tests/test_post.py checks every stage against numpy).

mod common;
use common::*;

const BASE: &str = r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = 96
height = 64
"#;

/// A sphere of Inf radiance under bloom: the firewall makes its pixels black before anything
/// reads them, so the display is the one of a black sphere — in its neighbourhood too, where a
/// leaking Inf or NaN would bloom into a white (or black) halo — not merely finite. One sample a
/// pixel, so no silhouette pixel mixes Inf with the probe (those are black, not partial).
#[test]
fn an_inf_pixel_does_not_spread() {
    let gpu = gpu();
    let scene = |ambient: &str| {
        format!(
            "{BASE}[render]\nmsaa = 1\nsphere_coverage = false\n[probe]\npath = \"{}\"\n[ambient]\ncolor = [2.0, 2.0, 2.0]\n[post]\nbloom_threshold = 0.5\nbloom_strength = 0.5\n\
             [[materials]]\nname = \"hot\"\ndiffuse = [0.0, 0.0, 0.0]\nambient = {ambient}\n[[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.2\nmaterial = \"hot\"\n",
            asset("probes/pisa.hdr").display()
        )
    };
    let (_, frame) = render_toml(&gpu, "post-inf", &scene("[3e38, 3e38, 3e38]"));
    assert!(frame.rgba.iter().any(|p| !p[0].is_finite()), "the frame should hold Inf pixels");
    let report = &frame.post;
    assert!(report.non_finite_pixels > 0);
    assert!(report.exposure_scale.is_finite() && report.log_average_luminance.is_none_or(f32::is_finite));
    let (_, black) = render_toml(&gpu, "post-inf-black", &scene("[0.0, 0.0, 0.0]"));
    // pixels that hold Inf are the black sphere's there; everywhere the display is the same
    for (i, (p, q)) in frame.rgba.iter().zip(&black.rgba).enumerate() {
        if p.iter().all(|c| c.is_finite()) {
            assert!((rgb(*p) - rgb(*q)).abs().max_element() < 1e-3, "pixel {i}: {p:?} vs {q:?}");
        }
    }
    let worst = frame
        .display
        .iter()
        .zip(&black.display)
        .map(|(a, b)| (rgb(*a) - rgb(*b)).abs().max_element())
        .fold(0.0, f32::max);
    assert!(worst < 1e-4, "the display differs from a black sphere's by {worst}");
}

#[test]
fn black_frame_with_auto_exposure_stays_black() {
    let gpu = gpu();
    let toml = format!("{BASE}[render]\nbackground = false\n[post]\nexposure = \"auto\"\n");
    let (_, frame) = render_toml(&gpu, "post-black", &toml);
    let report = frame.post;
    assert!(report.exposure_scale.is_finite(), "{report:?}");
    assert!(frame.display.iter().all(|p| p[0] == 0.0 && p[1] == 0.0 && p[2] == 0.0));
}

#[test]
fn without_bloom_and_vignette_display_is_tonemapped_exposure() {
    let gpu = gpu();
    let toml = format!(
        "{BASE}[probe]\npath = \"{}\"\n[post]\nbloom = false\nvignette = 0.0\nev = 1.0\ntonemap = \"reinhard\"\n",
        asset("probes/grace.hdr").display()
    );
    let (_, frame) = render_toml(&gpu, "post-plain", &toml);
    let report = &frame.post;
    assert_eq!(report.exposure_scale, 2.0);
    // bloom off and manual exposure: reduce, bright pass, blur and exposure are identities
    assert!(report.skipped.iter().any(|s| s.starts_with("post_reduce_bright")), "{:?}", report.skipped);
    assert!(report.skipped.iter().any(|s| s.starts_with("post_exposure")), "{:?}", report.skipped);
    assert!(report.non_finite_pixels == 0 && report.log_average_luminance.is_none());
    for (p, d) in frame.rgba.iter().zip(&frame.display) {
        let x = rgb(*p) * 2.0;
        let l = luminance(x);
        let expected = if l > 0.0 { x * (l / (1.0 + l)) / l } else { x };
        let expected = expected.clamp(glam::Vec3::ZERO, glam::Vec3::ONE);
        assert!((rgb(*d) - expected).abs().max_element() < 1e-5, "{x} -> {:?}, expected {expected}", d);
    }
}

/// The passes skipped as identities change nothing: the same frame through the chain that runs
/// every pass (a stage dump runs them all) gives the same display image, bit for bit.
#[test]
fn skipped_identity_passes_change_nothing() {
    let gpu = gpu();
    for post in ["bloom = false\nvignette = 0.2\nev = -0.5\ntonemap = \"aces\"\n", "bloom = true\nev = 0.5\n"] {
        let toml = format!("{BASE}[probe]\npath = \"{}\"\n[post]\n{post}", asset("probes/pisa.hdr").display());
        let path = write_scene("post-skip", &toml);
        let frame_of = |dump: bool| {
            let prepared = ibl::session::Prepared::load(&path, None).unwrap();
            let mut session = ibl::session::Session::upload_with(&gpu, prepared, dump).unwrap();
            session.render(&gpu).unwrap().0
        };
        let (lean, full) = (frame_of(false), frame_of(true));
        let skipped = |f: &ibl::session::Frame| f.post.skipped.len();
        assert!(skipped(&lean) > skipped(&full), "{post}: the lean chain should skip more passes");
        assert_eq!(lean.display, full.display, "{post}");
        assert_eq!(lean.post.exposure_scale, full.post.exposure_scale);
    }
}

/// An odd frame's last column and row lie outside every 2×2 block of the reduce pass: their
/// non-finite pixels are still counted (docs/post.md §1, in the read-back frame, with the reduce
/// pass skipped too) and still firewalled by the final pass (no NaN or Inf reaches the display):
/// an Inf sphere over the bottom-right corner of a 97 × 65 frame.
#[test]
fn an_odd_frames_last_column_and_row_are_counted() {
    let gpu = gpu();
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 97\nheight = 65\n\
         [render]\nmsaa = 1\nsphere_coverage = false\n[probe]\npath = \"{}\"\n[ambient]\ncolor = [2.0, 2.0, 2.0]\n\
         [[materials]]\nname = \"hot\"\ndiffuse = [0.0, 0.0, 0.0]\nambient = [3e38, 3e38, 3e38]\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [1.85, -1.25, 0.0]\nradius = 0.3\nmaterial = \"hot\"\n",
        asset("probes/pisa.hdr").display()
    );
    let (_, frame) = render_toml(&gpu, "post-odd", &toml);
    let (_, lean) = render_toml(&gpu, "post-odd-lean", &format!("{toml}[post]\nbloom = false\n"));
    let bad = |p: &[f32; 4]| !p[..3].iter().all(|c| c.is_finite());
    let (w, h) = (97usize, 65usize);
    assert!((0..h).any(|y| bad(&frame.rgba[y * w + w - 1])), "the last column should hold Inf pixels");
    assert!((0..w).any(|x| bad(&frame.rgba[(h - 1) * w + x])), "the last row should hold Inf pixels");
    let count = frame.rgba.iter().filter(|p| bad(p)).count() as u32;
    assert_eq!(frame.post.non_finite_pixels, count);
    assert!(lean.post.skipped.iter().any(|s| s.starts_with("post_reduce_bright")), "{:?}", lean.post.skipped);
    assert_eq!(lean.post.non_finite_pixels, count, "counted without the reduce pass");
    for f in [&frame, &lean] {
        assert!(f.display.iter().all(|p| p[..3].iter().all(|c| (0.0..=1.0).contains(c))), "a non-finite display pixel");
    }
}

/// The bloom's level 2 (docs/post.md §3) reads the frame's 2×2 block means by bilinear samples
/// where the device filters Rgba32Float, by four loads where it cannot (shaders/post_reduce.wgsl
/// `quarter_loads`): the same bloom either way, up to the Rgba16Float chain the second device
/// falls back to. A bright sphere with a strong bloom, on a 97 × 67 frame (odd edges clamped).
#[test]
fn the_bloom_is_the_same_without_a_filterable_frame() {
    let gpu = gpu();
    let plain = gpu_without_float32_filtering();
    assert!(!plain.device.features().contains(wgpu::Features::FLOAT32_FILTERABLE));
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 97\nheight = 67\n\
         [render]\nmsaa = 1\nsphere_coverage = false\n[probe]\npath = \"{}\"\n\
         [[materials]]\nname = \"hot\"\ndiffuse = [0.0, 0.0, 0.0]\nambient = [6.0, 5.0, 4.0]\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [0.3, -0.2, 0.0]\nradius = 0.35\nmaterial = \"hot\"\n",
        asset("probes/pisa.hdr").display()
    );
    let bloom = format!("{toml}[post]\nbloom_strength = 0.5\nbloom_threshold = 0.8\n");
    let (_, filtered) = render_toml(&gpu, "post-quarter-filtered", &bloom);
    let (_, loaded) = render_toml(&plain, "post-quarter-loads", &bloom);
    let (_, none) = render_toml(&gpu, "post-quarter-none", &format!("{toml}[post]\nbloom = false\n"));
    let worst = |a: &ibl::session::Frame, b: &ibl::session::Frame| {
        a.display.iter().zip(&b.display).map(|(p, q)| (rgb(*p) - rgb(*q)).abs().max_element()).fold(0.0f32, f32::max)
    };
    let (apart, bloom) = (worst(&filtered, &loaded), worst(&filtered, &none));
    eprintln!("display: the two bloom paths {apart:.5} apart at most, the bloom itself {bloom:.4}");
    assert!(bloom > 0.05, "the bloom is too faint to test anything: {bloom}");
    assert!(apart < 0.02 * bloom, "the two paths differ by {apart} against a bloom of {bloom}");
}
