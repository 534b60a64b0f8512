//! `pbr` materials (docs/pbr.md): the white furnace with energy compensation, the DFG table the
//! GPU makes against its CPU twin, the scene lights through the BRDF, the dominant light smooth
//! at every roughness, and the glTF metal-roughness spheres. Accuracy against the exact integral
//! under real probes is pytools/tests/test_pbr.py.

mod common;
use common::*;
use glam::Vec3;
use ibl::ibl::dfg::{dfg, dfg_by_quadrature, DfgTable, DFG_SAMPLES};

/// One sphere alone: pixels (colour, n·v at the pixel centre) one pixel in from its silhouette.
fn sphere_pixels(frame: &ibl::session::Frame, scene: &ibl::scene::Scene) -> Vec<(Vec3, f32)> {
    let c = match &scene.objects[0].shape {
        ibl::scene::Shape::Sphere { center, .. } => *center,
        _ => unreachable!(),
    };
    let mut out = Vec::new();
    for y in 0..frame.height {
        for x in 0..frame.width {
            let (o, d) = camera_ray(&scene.camera, x, y);
            // every neighbour's centre ray hits too: a full pixel, off the silhouette
            let inside = [(0.0, 0.0), (1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)].iter().all(|(dx, dy)| {
                let (o2, d2) = camera_ray_at(&scene.camera, x as f32 + 0.5 + dx, y as f32 + 0.5 + dy);
                hit_sphere(o2, d2, c, 1.0).is_some()
            });
            if !inside {
                continue;
            }
            let t = hit_sphere(o, d, c, 1.0).unwrap();
            let n = (o + t * d - c).normalize();
            out.push((rgb(frame.rgba[(y * frame.width + x) as usize]), n.dot(-d.normalize())));
        }
    }
    out
}

/// One pbr sphere at settings fixed by hand (`quality = "manual"`): the frame is compared pixel
/// by pixel with the CPU twin, which `auto`'s supersampling would average.
fn one_sphere(probe: &str, material: &str) -> String {
    format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 64\nheight = 64\n\
         [probe]\n{probe}\n[render]\nquality = \"manual\"\nmsaa = 1\nsphere_coverage = false\nbackground = false\nocclusion = \"none\"\n[post]\nbloom = false\n\
         [[materials]]\nname = \"m\"\nlighting = \"pbr\"\n{material}\n\
         [[objects]]\nshape = \"sphere\"\nradius = 1.0\nmaterial = \"m\"\ncapture = false\n"
    )
}

/// The white furnace (docs/pbr.md, "Energy"): under a uniform sky L a white metal reflects L at
/// every roughness and view angle (the compensation restores what single scattering loses),
/// and a white dielectric what the quadrature of the BRDF gives (its specular compensated the
/// same way), within 1 %.
#[test]
fn the_white_furnace_holds_at_every_roughness() {
    let gpu = gpu();
    let l = 0.75f32;
    let probe = format!("color = [{l:?}, {l:?}, {l:?}]");
    for r in [0.0f32, 0.05, 0.25, 0.5, 0.75, 1.0] {
        for shading in ["phong", "gouraud"] {
            let mat = format!("metallic = 1.0\nroughness = {r:?}\nshading = \"{shading}\"");
            let (session, frame) = render_toml(&gpu, "pbr-furnace-metal", &one_sphere(&probe, &mat));
            let px = sphere_pixels(&frame, &session.scene);
            assert!(px.len() > 1500, "{} pixels", px.len());
            for (c, nv) in &px {
                let off = ((*c - Vec3::splat(l)) / l).abs().max_element();
                assert!(off < 0.01, "white metal r = {r} ({shading}) at n·v {nv:.3}: {c}, {:.2} % off L", 100.0 * off);
            }
            let setup: Vec<&str> = session.setup_times.passes.iter().map(|(p, _)| p.as_str()).collect();
            assert!(setup.contains(&"ggx_prefilter"), "{setup:?}");
        }
    }
    // the dielectric's expected albedo at n·v from the quadrature of the definitions
    let f0 = 0.04f64;
    for r in [0.25f32, 0.5, 1.0] {
        let (session, frame) =
            render_toml(&gpu, "pbr-furnace-dielectric", &one_sphere(&probe, &format!("roughness = {r:?}")));
        let px = sphere_pixels(&frame, &session.scene);
        let mut worst = (0.0f64, 0.0f32);
        let table: Vec<(f32, f64)> = (1..=32)
            .map(|i| {
                let nv = i as f64 / 32.0;
                let [a, b, c] = dfg_by_quadrature(nv, r as f64);
                let comp = 1.0 + f0 * (1.0 / (a + b) - 1.0);
                (nv as f32, (f0 * a + b) * comp + (1.0 - f0) * (1.0 - c))
            })
            .collect();
        for (c, nv) in &px {
            if *nv < 1.0 / 32.0 {
                continue;
            }
            // linear between the quadrature's n·v steps
            let i = table.iter().position(|(x, _)| x >= nv).unwrap_or(table.len() - 1).max(1);
            let ((x0, y0), (x1, y1)) = (table[i - 1], table[i]);
            let want = y0 + (y1 - y0) * ((*nv - x0) / (x1 - x0)) as f64;
            let off = ((c.y as f64 / l as f64) - want).abs() / want;
            if off > worst.0 {
                worst = (off, *nv);
            }
        }
        assert!(worst.0 < 0.01, "white dielectric r = {r}: {:.2} % off at n·v {:.3}", 100.0 * worst.0, worst.1);
    }
}

/// The table the GPU makes is its CPU twin's at the texel centres (n·v = i/(N − 1), floored at
/// 1e-3; r = j/(N − 1)), to RGBA16F's precision and the twin's f32 sums; the twin is the
/// quadrature's (src/ibl/dfg.rs tests).
#[test]
fn the_gpu_dfg_table_is_its_twins() {
    let gpu = gpu();
    let table = DfgTable::new(&gpu);
    let texels = ibl::gpu::read_texture(&gpu, &table.texture, 0).unwrap();
    let n = ibl::codes::DFG_SIZE;
    assert_eq!(texels.len(), (n * n) as usize);
    let mut worst = 0.0f32;
    for j in (0..n).step_by(7).chain([n - 1]) {
        for i in (0..n).step_by(5).chain([n - 1]) {
            let want = dfg((i as f32 / (n - 1) as f32).max(1e-3), j as f32 / (n - 1) as f32, DFG_SAMPLES);
            let got = texels[(j * n + i) as usize];
            for c in 0..4 {
                worst = worst.max((got[c] - want[c]).abs());
            }
        }
    }
    assert!(worst < 2e-3, "the GPU table is {worst} off its twin");
}

/// A point light through the BRDF: the sphere's pixels are what the CPU twin of the BRDF gives
/// for π·colour (with no probe light: a black sky).
#[test]
fn scene_lights_go_through_the_brdf() {
    let gpu = gpu();
    let toml = one_sphere("color = [0.0, 0.0, 0.0]", "base_color = [0.9, 0.5, 0.2]\nmetallic = 0.3\nroughness = 0.4")
        + "[[lights]]\nkind = \"point\"\nposition = [2.0, 2.0, 3.0]\ncolor = [1.0, 1.0, 1.0]\n";
    let (session, frame) = render_toml(&gpu, "pbr-light", &toml);
    let scene = &session.scene;
    let m = &scene.materials[0];
    let mut checked = 0;
    for y in (4..60).step_by(3) {
        for x in (4..60).step_by(3) {
            let (o, d) = camera_ray(&scene.camera, x, y);
            let Some(t) = hit_sphere(o, d, Vec3::ZERO, 1.0) else { continue };
            let p = o + t * d;
            let want = shade_direct(scene, m, p, p.normalize());
            let got = rgb(frame.rgba[(y * frame.width + x) as usize]);
            if want.max_element() < 0.02 {
                continue;
            }
            let off = ((got - want).abs() / want.max(Vec3::splat(0.02))).max_element();
            assert!(off < 0.02, "pixel ({x}, {y}): {got} against {want}");
            checked += 1;
        }
    }
    assert!(checked > 100, "{checked} lit pixels");
}

/// The dominant light through the BRDF widened by its cone: a sun over a dim sky on a rough
/// metal gives a smooth highlight, no hard-edged disc (neighbouring pixels never jump by more
/// than a fifth of the peak; the Phong conversion it replaces jumped from 0 to the peak).
#[test]
fn the_dominant_light_is_smooth_at_every_roughness() {
    let gpu = gpu();
    let dir = temp_dir("pbr-sun");
    let probe = dir.join("sun.exr");
    let (w, h) = (256usize, 128usize);
    let sun = Vec3::new(0.3, 0.8, 0.52).normalize();
    let mut img = vec![[0.0f32; 3]; w * h];
    for j in 0..h {
        for i in 0..w {
            let (u, v) = ((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32);
            let (phi, theta) = (std::f32::consts::TAU * u, std::f32::consts::PI * v);
            let d = Vec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos());
            // a disc 2° in radius, 10⁵ times the sky
            let l = if d.dot(sun) > 2.0f32.to_radians().cos() { 2.0e4 } else { 0.2 };
            img[j * w + i] = [l, l, l];
        }
    }
    ibl::probe::write_exr_rgb_f32(&probe, w as u32, h as u32, &img).unwrap();
    for r in [0.6f32, 0.8, 1.0] {
        let toml =
            one_sphere(&format!("path = \"{}\"", probe.display()), &format!("metallic = 1.0\nroughness = {r:?}"));
        let (session, frame) = render_toml(&gpu, "pbr-sun", &toml);
        assert!(session.scene.render.dominant_light);
        let px = |x: u32, y: u32| luminance(rgb(frame.rgba[(y * frame.width + x) as usize]));
        let inside = |x: u32, y: u32| {
            let (o, d) = camera_ray(&session.scene.camera, x, y);
            hit_sphere(o, d, Vec3::ZERO, 0.97).is_some()
        };
        let mut peak = 0.0f32;
        let mut jump = 0.0f32;
        for y in 1..63 {
            for x in 1..63 {
                if inside(x, y) && inside(x + 1, y) {
                    peak = peak.max(px(x, y));
                    jump = jump.max((px(x + 1, y) - px(x, y)).abs());
                }
            }
        }
        assert!(peak > 1.0, "r = {r}: no highlight ({peak})");
        assert!(jump < 0.2 * peak, "r = {r}: a step of {jump} against a peak of {peak}");
    }
}

/// The Khronos metal-roughness spheres: every material is `pbr`, the roughest gold sphere
/// still shows gold, and no pixel under a uniform sky L is brighter than the BRDF allows: L for
/// the metals, 1.42 L for a white dielectric at grazing (glTF's Fresnel mix does not conserve
/// energy there: the quadrature of docs/pbr.md, "Energy").
#[test]
fn metal_rough_spheres_under_a_uniform_sky() {
    let gpu = gpu();
    let model = asset("models/MetalRoughSpheresNoTextures.glb");
    let toml = format!(
        "[camera]\nposition = [4.5, 4.5, 16.0]\nlook_at = [4.5, 4.5, 0.0]\nfov_y_deg = 40.0\nwidth = 160\nheight = 160\n\
         [probe]\ncolor = [0.8, 0.8, 0.8]\n[render]\nquality = \"manual\"\nmsaa = 1\nbackground = false\nocclusion = \"none\"\n[post]\nbloom = false\n\
         [[objects]]\nshape = \"gltf\"\npath = \"{}\"\nscale = [1500.0, 1500.0, 1500.0]\ncapture = false\n",
        model.display()
    );
    let (session, frame) = render_toml(&gpu, "pbr-metal-rough", &toml);
    assert!(session.scene.materials.iter().skip(1).all(|m| m.pbr()));
    let px: Vec<Vec3> = frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0).collect();
    assert!(px.len() > 5000, "{} pixels", px.len());
    let brightest = px.iter().map(|c| c.max_element()).fold(0.0, f32::max);
    assert!(brightest < 0.8 * 1.43, "a pixel reflects {brightest} under a sky of 0.8");
    assert!(frame.rgba.iter().all(|p| p.iter().all(|x| x.is_finite())));
    let gold = px.iter().filter(|c| c.x > 0.4 && c.z < 0.05).count();
    assert!(gold > 1000, "{gold} gold pixels");
}

/// Without compensation a rough white metal would lose up to E_ss's shortfall: the CPU twin
/// says how much (docs/pbr.md, "Energy", quotes these numbers).
#[test]
fn single_scattering_loses_energy_on_rough_metal() {
    let e = |nv: f32, r: f32| {
        let [a, b, _, _] = dfg(nv, r, DFG_SAMPLES);
        a + b
    };
    assert!(e(1.0 - 1e-3, 0.05) > 0.99);
    // at r = 1 facing the viewer two thirds are lost (the quadrature: 0.33 at n·v = 0.9)
    assert!((0.30..0.36).contains(&e(0.9, 1.0)), "{}", e(0.9, 1.0));
    assert!((0.88..0.92).contains(&e(0.9, 0.5)), "{}", e(0.9, 0.5));
}

/// A `pbr` metal reflects its neighbours through its own live capture, GGX-prefiltered: beside
/// a red ball under a white sky, its side facing the ball turns red; with `capture = false` it
/// shows the sky alone (white, to the furnace's 1 %).
#[test]
fn a_pbr_metal_reflects_its_neighbours() {
    let gpu = gpu();
    let scene = |capture: bool| {
        format!(
            "[camera]\nposition = [0.0, 0.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 96\nheight = 64\n\
             [probe]\ncolor = [1.0, 1.0, 1.0]\n[render]\nquality = \"manual\"\nmsaa = 1\nbackground = false\nocclusion = \"none\"\n[post]\nbloom = false\n\
             [[materials]]\nname = \"metal\"\nlighting = \"pbr\"\nmetallic = 1.0\nroughness = 0.3\n\
             [[materials]]\nname = \"red\"\ndiffuse = [0.9, 0.05, 0.05]\nlighting = \"lambert\"\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [-0.8, 0.0, 0.0]\nradius = 0.7\nmaterial = \"metal\"\ncapture = {capture}\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [0.8, 0.0, 0.0]\nradius = 0.7\nmaterial = \"red\"\n"
        )
    };
    let (session, with) = render_toml(&gpu, "pbr-capture", &scene(true));
    assert_eq!(session.renderer.capture_reports().len(), 1, "the metal has a capture");
    let (_, without) = render_toml(&gpu, "pbr-no-capture", &scene(false));
    // the metal's right edge (facing the red ball), on the pixel row through the centres
    let px = |f: &ibl::session::Frame, x: u32| rgb(f.rgba[(32 * f.width + x) as usize]);
    // columns on the metal: find them from where the frame without the capture is lit
    let metal: Vec<u32> = (0..48).filter(|&x| px(&without, x).max_element() > 0.0).collect();
    assert!(metal.len() > 10, "{metal:?}");
    let edge = *metal.last().unwrap() - 2;
    let (a, b) = (px(&with, edge), px(&without, edge));
    assert!(a.x > 1.5 * a.y, "the capture's metal edge is {a}: no red");
    assert!((b.x - b.y).abs() < 0.02 * b.x, "without the capture the metal is white: {b}");
}

/// The rim (docs/pbr.md, "The rim"): with `rim_samples = N`, a metal sphere's pixels below n·v
/// 0.1 are what `specular_samples = N` renders there, those above 0.3 the split sum's, and the
/// band between blends the two — where the two estimators differ by more than 2 %.
#[test]
fn the_rim_takes_the_sampled_estimator() {
    let gpu = gpu();
    let probe = format!("path = \"{}\"", asset("probes/pisa.hdr").display());
    let mat = "base_color = [0.9, 0.8, 0.5]\nmetallic = 1.0\nroughness = 0.4";
    let render = |name: &str, extra: &str| {
        // (large enough for a ring of pixel centres below n·v 0.1)
        let toml = one_sphere(&probe, mat)
            .replace("width = 64\nheight = 64", "width = 768\nheight = 768")
            .replace("occlusion = \"none\"\n", &format!("occlusion = \"none\"\n{extra}\n"));
        let (session, frame) = render_toml(&gpu, name, &toml);
        sphere_pixels(&frame, &session.scene)
    };
    let split = render("pbr-rim-split", "");
    let sampled = render("pbr-rim-sampled", "specular_samples = 32");
    let rim = render("pbr-rim", "rim_samples = 32");
    assert_eq!((split.len(), sampled.len()), (rim.len(), rim.len()));
    let rel = |a: Vec3, b: Vec3| ((a - b).abs() / b.max(Vec3::splat(1e-6))).max_element();
    let (mut at_rim, mut differ, mut inside, mut band) = (0, 0, 0, 0);
    for ((&(r, nv), &(s, _)), &(q, _)) in rim.iter().zip(&sampled).zip(&split) {
        if nv < 0.1 {
            at_rim += 1;
            assert!(rel(r, s) < 2e-3, "n·v {nv:.3}: {r} against the sampled {s}");
            differ += (rel(q, s) > 0.02) as u32;
        } else if nv > 0.3 {
            inside += 1;
            assert!(rel(r, q) < 1e-4, "n·v {nv:.3}: {r} against the split sum's {q}");
        } else {
            band += 1;
            let lo = q.min(s) - Vec3::splat(1e-4);
            let hi = q.max(s) + Vec3::splat(1e-4);
            assert!(r.cmpge(lo).all() && r.cmple(hi).all(), "n·v {nv:.3}: {r} outside {q} … {s}");
        }
    }
    assert!(at_rim > 30 && inside > 500 && band > 30, "{at_rim} rim, {band} band, {inside} inside pixels");
    assert!(differ * 4 > at_rim, "premise: the estimators differ at the rim ({differ} of {at_rim} pixels by > 2 %)");
}
