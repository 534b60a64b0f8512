//! Glossy reflections (src/ibl/glossy.rs, docs/glossy.md): the furnace at every lobe width, a
//! mirror that the feature leaves alone, and a live capture prefiltered every frame (the glTF
//! metal-roughness spheres are `pbr` materials now: tests/pbr.rs). Accuracy against brute force over every probe texel
//! is pytools/tests/test_glossy.py.

mod common;
use common::*;
use glam::Vec3;

fn sphere_scene(probe: &str, material: &str, extra: &str) -> String {
    format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 64\nheight = 64\n\
         [probe]\n{probe}\n\
         [render]\nmsaa = 1\nsphere_coverage = false\nbackground = false\n\
         [[materials]]\nname = \"m\"\ndiffuse = [0.0, 0.0, 0.0]\nreflectivity = 1.0\n{material}\n\
         [[objects]]\nshape = \"sphere\"\nradius = 1.0\nmaterial = \"m\"\ncapture = false\n{extra}"
    )
}

fn object_pixels(frame: &ibl::session::Frame) -> Vec<Vec3> {
    frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0).collect()
}

/// Every pixel of the frame's objects within `tol` (relative, per channel) of `want`.
fn assert_all_near(frame: &ibl::session::Frame, want: Vec3, tol: f32, what: &str) {
    let px = object_pixels(frame);
    assert!(px.len() > 1000, "{what}: only {} object pixels", px.len());
    for c in px {
        let rel = ((c - want) / want).abs().max_element();
        assert!(rel < tol, "{what}: pixel {c} is {:.3} % off {want}", 100.0 * rel);
    }
}

#[test]
fn a_uniform_probe_is_reflected_whatever_the_lobe() {
    let gpu = gpu();
    let l = Vec3::new(0.5, 1.0, 2.0);
    // from a lobe wider than the coarsest rung (n = 0: the whole hemisphere about R) through
    // every rung to lobes sharper than rung 0 (blended with the mirror)
    for n in [0.0, 0.3, 8.0, 64.0, 1000.0, 3000.0, 1.0e4, 1.0e6] {
        for shading in ["phong", "gouraud"] {
            let material = format!("reflection_shininess = {n:?}\nshading = \"{shading}\"");
            let (session, frame) =
                render_toml(&gpu, "glossy-furnace", &sphere_scene("color = [0.5, 1.0, 2.0]", &material, ""));
            assert_all_near(&frame, l, 0.005, &format!("n = {n}, {shading}"));
            let setup: Vec<&str> = session.setup_times.passes.iter().map(|(p, _)| p.as_str()).collect();
            assert!(setup.contains(&"glossy_prefilter"), "{setup:?}");
        }
    }
    // and from 1e-4 to 1e4 of radiance (the RGBA16F cube's range, CUBE_MAX)
    for scale in [1.0e-4f32, 1.0e4] {
        let probe = format!("color = [{:?}, {:?}, {:?}]", 0.5 * scale, scale, 2.0 * scale);
        let (_, frame) =
            render_toml(&gpu, "glossy-furnace-scale", &sphere_scene(&probe, "reflection_shininess = 16.0", ""));
        assert_all_near(&frame, l * scale, 0.005, &format!("radiance x {scale}"));
    }
}

#[test]
fn a_mirror_is_untouched_by_the_glossy_path() {
    let gpu = gpu();
    let probe = format!("path = \"{}\"", asset("probes/pisa.hdr").display());
    let (session, plain) = render_toml(&gpu, "glossy-mirror-a", &sphere_scene(&probe, "", ""));
    let (_, tinted) =
        render_toml(&gpu, "glossy-mirror-b", &sphere_scene(&probe, "reflection_tint = [1.0, 1.0, 1.0]", ""));
    assert_eq!(plain.rgba, tinted.rgba, "an explicit white tint changes the mirror");
    // no glossy material: nothing is prefiltered
    assert!(session.setup_times.passes.iter().all(|(p, _)| p != "glossy_prefilter"));
    // the same sphere glossy with a lobe far sharper than rung 0 is all but the mirror (it
    // blends rung 0, 0.9° wide, with weight (n0 + 2)/(n + 2) = 4e-3)
    // (at 256², where a pixel's footprint is a small part of rung 0's lobe)
    let big = |s: String| s.replace("width = 64\nheight = 64", "width = 256\nheight = 256");
    let (_, plain) = render_toml(&gpu, "glossy-mirror-c", &big(sphere_scene(&probe, "", "")));
    let (_, sharp) =
        render_toml(&gpu, "glossy-mirror-d", &big(sphere_scene(&probe, "reflection_shininess = 1.0e6", "")));
    let off: Vec<f32> = plain
        .rgba
        .iter()
        .zip(&sharp.rgba)
        .filter(|(x, _)| rgb(**x).max_element() > 0.0)
        .map(|(&x, &y)| ((rgb(x) - rgb(y)).abs() / rgb(x).max(Vec3::splat(1e-2))).max_element())
        .collect();
    assert!(off.len() > 1000);
    let median = {
        let mut o = off.clone();
        o.sort_by(f32::total_cmp);
        o[o.len() / 2]
    };
    assert!(median < 0.01, "n = 1e6 is {:.2} % off the mirror (median)", 100.0 * median);
}

#[test]
fn a_glossy_object_with_a_live_capture_is_prefiltered_every_frame() {
    // a glossy sphere beside a white Lambertian one under a white sky: its capture sees the
    // neighbour as exactly the sky (albedo 1 · E/π = L), so the furnace holds through the
    // capture's prefilter; and a grey neighbour darkens the side facing it
    let gpu = gpu();
    let scene = |albedo: f32| {
        sphere_scene(
            "color = [1.0, 1.0, 1.0]",
            "reflection_shininess = 32.0",
            &format!(
                "[[materials]]\nname = \"d\"\ndiffuse = [{albedo:?}, {albedo:?}, {albedo:?}]\nlighting = \"lambert\"\n\
                 [[objects]]\nshape = \"sphere\"\ncenter = [2.6, 0.0, 0.0]\nradius = 1.0\nmaterial = \"d\"\n"
            ),
        )
        .replace("capture = false", "capture = true\ncapture_resolution = 64")
        .replace("[render]\n", "[render]\nocclusion = \"none\"\n")
        .replace("position = [0.0, 0.0, 4.0]", "position = [0.0, 0.0, 6.0]")
    };
    let mut session = ibl::session::Session::load(&gpu, &write_scene("glossy-capture", &scene(1.0)), None).unwrap();
    let (frame, times) = session.render(&gpu).unwrap();
    assert!(times.passes.iter().any(|(p, _)| p == "capture_glossy"), "{:?}", times.passes);
    let cam = &session.scene.camera;
    let at = |frame: &ibl::session::Frame, x: f32| {
        let px = ((0.5 + x / (2.0 * 6.0 * (17.5f32).to_radians().tan())) * cam.width as f32) as u32;
        rgb(frame.pixel(px, cam.height / 2))
    };
    for x in [-0.6f32, 0.0, 0.6] {
        let c = at(&frame, x);
        assert!((c - Vec3::ONE).abs().max_element() < 0.02, "white neighbour: {c} at x = {x}");
    }
    // one face a frame (capture_update = 1): only that face is prefiltered again, the others
    // are the other buffer's; after a full round the furnace still holds everywhere
    let one = scene(1.0).replace("capture = true", "capture = true\ncapture_update = 1");
    let mut session = ibl::session::Session::load(&gpu, &write_scene("glossy-capture-rr", &one), None).unwrap();
    for _ in 0..7 {
        session.render(&gpu).unwrap();
    }
    let (frame, _) = session.render(&gpu).unwrap();
    for x in [-0.6f32, 0.0, 0.6] {
        let c = at(&frame, x);
        assert!((c - Vec3::ONE).abs().max_element() < 0.02, "one face a frame: {c} at x = {x}");
    }
    let (_, grey) = render_toml(&gpu, "glossy-capture-grey", &scene(0.25));
    let (left, right) = (luminance(at(&grey, -0.6)), luminance(at(&grey, 0.6)));
    assert!(right < 0.97 * left && left > 0.95, "grey neighbour on the right: {left} | {right}");
    // and one face a frame converges to the same reflection
    let one = scene(0.25).replace("capture = true", "capture = true\ncapture_update = 1");
    let mut session = ibl::session::Session::load(&gpu, &write_scene("glossy-capture-grey-rr", &one), None).unwrap();
    for _ in 0..12 {
        session.render(&gpu).unwrap();
    }
    let (rr, _) = session.render(&gpu).unwrap();
    for x in [-0.6f32, 0.0, 0.6] {
        let (a, b) = (at(&grey, x), at(&rr, x));
        assert!(((a - b) / a).abs().max_element() < 0.01, "one face a frame: {b} against {a} at x = {x}");
    }
    for p in &grey.rgba {
        assert!(p.iter().all(|v| v.is_finite()));
    }
}
