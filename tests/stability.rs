//! Where methods fail (docs/stability.md): each test puts a technique where it is known to break
//! and asserts the bound the renderer's mitigation reaches.

mod common;
use common::*;
use glam::Vec3;
use std::f32::consts::PI;

/// Direction of texel (i, j)'s centre in a w × h lat-long (docs/conventions.md: u = atan2(d.x,
/// −d.z)/2π, v = acos(d.y)/π, row 0 on top) and its exact solid angle.
fn latlong_texel(i: u32, j: u32, w: u32, h: u32) -> (Vec3, f32) {
    let (t0, t1) = (PI * j as f32 / h as f32, PI * (j + 1) as f32 / h as f32);
    let theta = PI * (j as f32 + 0.5) / h as f32;
    let phi = 2.0 * PI * (i as f32 + 0.5) / w as f32;
    let d = Vec3::new(theta.sin() * phi.sin(), theta.cos(), -theta.sin() * phi.cos());
    (d, 2.0 * PI / w as f32 * (t0.cos() - t1.cos()))
}

/// Write float RGB pixels (row 0 on top) as an OpenEXR probe.
fn write_probe(path: &std::path::Path, w: u32, h: u32, pixels: &[[f32; 3]]) {
    let exr = ibl::probe::encode_exr_rgb_f32(w, h, pixels, ibl::probe::ExrCompression::Zip).unwrap();
    std::fs::write(path, exr).unwrap();
}

/// The `[camera]` table most tests here use: 4 units out on +Z, looking at the origin.
fn front_camera(width: u32, height: u32) -> String {
    format!("[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = {width}\nheight = {height}\n")
}

/// A lat-long probe: a uniform sky of radiance `sky` and a sun disc of `radius_deg` around
/// `sun` carrying `share` of the power. Returns the pixels and the sun's texels (direction,
/// radiance × solid angle), i.e. the probe as the exact irradiance integral sees it.
fn sun_probe(w: u32, h: u32, sky: Vec3, sun: Vec3, radius_deg: f32, share: f32) -> (Vec<[f32; 3]>, Vec<(Vec3, Vec3)>) {
    let cos_r = radius_deg.to_radians().cos();
    let mut disc = vec![];
    let mut sky_power = 0.0;
    for j in 0..h {
        for i in 0..w {
            let (d, omega) = latlong_texel(i, j, w, h);
            if d.dot(sun) > cos_r {
                disc.push((i, j, d, omega));
            } else {
                sky_power += omega;
            }
        }
    }
    // sun radiance so that the disc holds `share` of the (luminance) power
    let y = |c: Vec3| 0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z;
    let disc_omega: f32 = disc.iter().map(|t| t.3).sum();
    let l_sun = share / (1.0 - share) * y(sky) * sky_power / disc_omega;
    let mut pixels = vec![sky.to_array(); (w * h) as usize];
    let mut sun_texels = vec![];
    for &(i, j, d, omega) in &disc {
        pixels[(j * w + i) as usize] = [l_sun; 3];
        sun_texels.push((d, Vec3::splat(l_sun * omega)));
    }
    (pixels, sun_texels)
}

/// The sun of the SH-ringing tests: a uniform sky and a 0.9° sun with 75 % of the power, as
/// `dir/sun.exr` (1024 × 512). Returns the sun's direction, the sky and the probe's pixels and
/// sun texels (`sun_probe`).
fn write_sun_probe(dir: &std::path::Path) -> (Vec3, Vec3, Vec<[f32; 3]>, Vec<(Vec3, Vec3)>) {
    let sun = Vec3::new(1.0, 0.6, 0.4).normalize();
    let sky = Vec3::new(0.3, 0.4, 0.6);
    let (pixels, sun_texels) = sun_probe(SUN_PROBE.0, SUN_PROBE.1, sky, sun, 0.9, 0.75);
    write_probe(&dir.join("sun.exr"), SUN_PROBE.0, SUN_PROBE.1, &pixels);
    (sun, sky, pixels, sun_texels)
}

/// Size of `write_sun_probe`'s lat-long.
const SUN_PROBE: (u32, u32) = (1024, 512);

/// Median relative error against the exact irradiance on the lit and the dark side of a
/// Lambertian sphere at the defaults under `sun.exr` in `dir`, with `[render] dominant_light`.
fn sun_sphere_errors(
    gpu: &ibl::gpu::Gpu,
    dir: &std::path::Path,
    dominant_light: bool,
    sun: Vec3,
    sky: Vec3,
    sun_texels: &[(Vec3, Vec3)],
) -> (f32, f32, Option<ibl::ibl::DominantLight>) {
    let scene = dir.join(format!("scene_{dominant_light}.toml"));
    std::fs::write(
        &scene,
        format!(
            r#"
{camera}[probe]
path = "sun.exr"
[render]
dominant_light = {dominant_light}
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "chalk"
"#,
            camera = front_camera(96, 96)
        ),
    )
    .unwrap();
    let (session, frame) = render(gpu, &scene);
    assert!(frame.rgba.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)), "a negative or non-finite pixel");
    // E(n) = π L_sky (the whole sky; the disc's own sky is < 0.1 % of it) + the sun's texels
    let exact = |n: Vec3| Vec3::splat(PI) * sky + sun_texels.iter().map(|&(d, p)| p * n.dot(d).max(0.0)).sum::<Vec3>();
    let cam = &session.scene.camera;
    let (mut lit, mut dark) = (vec![], vec![]);
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (o, d) = camera_ray(cam, x, y);
            let Some(t) = hit_sphere(o, d, Vec3::ZERO, 1.0) else { continue };
            let n = (o + d * t).normalize();
            if n.dot(-d) < 0.3 {
                continue; // silhouette pixels mix with the background under MSAA
            }
            let expected = 0.8 * exact(n) / PI;
            let err = ((rgb(frame.pixel(x, y)) - expected).abs() / expected).max_element();
            match n.dot(sun) {
                c if c > 0.3 => lit.push(err),
                c if c < -0.3 => dark.push(err),
                _ => {}
            }
        }
    }
    assert!(lit.len() > 300 && dark.len() > 300, "{} lit, {} dark pixels", lit.len(), dark.len());
    let median = |v: &mut Vec<f32>| {
        v.sort_by(f32::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut lit), median(&mut dark), session.probe.dominant_light)
}

/// docs/stability.md, "SH ringing under a small bright sun": order-2 SH under a small bright sun
/// rings; the renderer takes the sun out of the SH as a directional light (src/ibl/dominant.rs). A
/// Lambertian sphere at the defaults: median error against the exact irradiance ≤ 10 % on the dark
/// side, ≤ 3 % on the lit side, no negative or non-finite pixel — and without the mitigation the
/// same scene is far off.
#[test]
fn a_small_bright_sun_does_not_ring_through_the_sh() {
    let gpu = gpu();
    let dir = temp_dir("stability-sun");
    let (sun, sky, _, sun_texels) = write_sun_probe(&dir);

    let (lit_sh, dark_sh, none) = sun_sphere_errors(&gpu, &dir, false, sun, sky, &sun_texels);
    assert!(none.is_none());
    let (lit, dark, light) = sun_sphere_errors(&gpu, &dir, true, sun, sky, &sun_texels);
    let light = light.expect("the sun is found as a dominant light");
    eprintln!(
        "sun share {:.2}: median error SH only: lit {:.2} %, dark {:.2} %; sun taken out: lit {:.2} %, dark {:.2} %",
        light.share,
        lit_sh * 100.0,
        dark_sh * 100.0,
        lit * 100.0,
        dark * 100.0
    );
    assert!(Vec3::from(light.direction).dot(sun) > 0.9995, "{light:?}");
    assert!(dark_sh > 0.3, "the scene no longer shows SH ringing ({:.1} % on the dark side)", dark_sh * 100.0);
    assert!(dark <= 0.10, "dark side {:.1} % off the exact irradiance", dark * 100.0);
    assert!(lit <= 0.03, "lit side {:.1} % off the exact irradiance", lit * 100.0);
}

/// A smooth, asymmetric, coloured environment: every seam would show as a jump against it.
fn smooth_env(d: Vec3) -> Vec3 {
    Vec3::new(1.2 + 0.8 * d.x + 0.3 * d.y * d.z, 1.0 + 0.6 * d.y + 0.2 * d.x * d.x, 0.9 + 0.5 * d.z - 0.2 * d.x * d.y)
}

/// Where a direction lies: near the lat-long wrap (u = 0, towards −Z), near a pole, near a cube
/// face edge, or inside.
#[derive(Clone, Copy, PartialEq, Eq, Debug, Hash)]
enum Region {
    LatLongWrap,
    Pole,
    CubeEdge,
    Inside,
}

fn region(r: Vec3) -> Region {
    let a = r.abs();
    let mut c = [a.x, a.y, a.z];
    c.sort_by(f32::total_cmp);
    if a.y > 5f32.to_radians().cos() {
        Region::Pole
    } else if r.z < 0.0 && r.x.atan2(-r.z).abs() < 3f32.to_radians() {
        Region::LatLongWrap
    } else if c[1] > 0.95 * c[2] {
        Region::CubeEdge
    } else {
        Region::Inside
    }
}

/// Seams (docs/stability.md, "Seams"): a mirror sphere under a smooth lat-long environment, through
/// the probe cube (and its mips) and through a live capture's six faces. Pixels that reflect the
/// lat-long wrap, the poles or a cube face edge are no worse than the others: max error near a seam
/// ≤ 2 × the p99 inside and ≤ 1 %.
#[test]
fn no_seam_survives_in_the_cube_its_mips_or_a_capture() {
    let gpu = gpu();
    let dir = temp_dir("stability-seams");
    let (w, h) = (512u32, 256u32);
    let mut pixels = Vec::with_capacity((w * h) as usize);
    for j in 0..h {
        for i in 0..w {
            pixels.push(smooth_env(latlong_texel(i, j, w, h).0).to_array());
        }
    }
    write_probe(&dir.join("smooth.exr"), w, h, &pixels);
    for capture in [false, true] {
        let scene = dir.join(format!("mirror_{capture}.toml"));
        std::fs::write(
            &scene,
            format!(
                r#"
{camera}[probe]
path = "smooth.exr"
# the filtering under test is the four-tap lookup (a single tap shows the cube's edges at
# 0.5 %, under the 1 % the default budget allows)
[render]
quality = "manual"
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "mirror"
capture = {capture}
# a speck far below, out of the mirror's view: alone, the mirror would get no capture
[[objects]]
shape = "sphere"
center = [0.0, -500.0, 0.0]
radius = 0.01
material = "mirror"
capture = false
"#,
                camera = front_camera(256, 256)
            ),
        )
        .unwrap();
        let (session, frame) = render(&gpu, &scene);
        assert_eq!(session.renderer.capture_count(), capture as usize);
        let cam = &session.scene.camera;
        let mut by_region: std::collections::HashMap<Region, Vec<f32>> = Default::default();
        for y in 0..cam.height {
            for x in 0..cam.width {
                let (o, d) = camera_ray(cam, x, y);
                let Some(t) = hit_sphere(o, d, Vec3::ZERO, 1.0) else { continue };
                let n = o + t * d;
                if n.dot(-d) < 0.4 {
                    continue; // near the silhouette a pixel spans a wide range of reflections
                }
                let r = d - 2.0 * d.dot(n) * n;
                let expected = smooth_env(r);
                let err = ((rgb(frame.pixel(x, y)) - expected).abs() / expected).max_element();
                by_region.entry(region(r)).or_default().push(err);
            }
        }
        let inside = by_region.get_mut(&Region::Inside).expect("inside pixels");
        inside.sort_by(f32::total_cmp);
        let p99 = inside[inside.len() * 99 / 100];
        for (reg, errs) in &by_region {
            let max = errs.iter().copied().fold(0.0, f32::max);
            eprintln!(
                "capture {capture}: {reg:?}: {} pixels, max error {:.3} % (inside p99 {:.3} %)",
                errs.len(),
                max * 100.0,
                p99 * 100.0
            );
            if *reg != Region::Inside {
                assert!(errs.len() >= 5, "{reg:?}: only {} pixels", errs.len());
                assert!(
                    max <= (2.0 * p99).max(0.002) && max <= 0.01,
                    "capture {capture}: a seam at {reg:?}: {:.3} % against {:.3} % inside",
                    max * 100.0,
                    p99 * 100.0
                );
            }
        }
    }
}

/// Numerics (docs/stability.md, "Numerics"): radiance from 1e-6 to 1e6 goes through the cube, its
/// mips and the SH projection in single precision without losing the white-furnace identity (a
/// Lambertian sphere of albedo ρ under a uniform L shows ρL, a mirror shows L: to 0.5 %).
#[test]
fn radiance_from_1e_minus_6_to_1e6_keeps_the_furnace_identity() {
    let gpu = gpu();
    for l in [1e-6f32, 1e-3, 1.0, 1e3, 1e6] {
        for (name, material, expected) in [
            ("chalk", "diffuse = [0.5, 0.5, 0.5]\nlighting = \"lambert\"", 0.5 * l),
            ("mirror", "diffuse = [0.0, 0.0, 0.0]\nreflectivity = 1.0", l),
        ] {
            let (_, frame) = render_toml(
                &gpu,
                "stability-range",
                &format!(
                    r#"
{camera}[probe]
color = [{l:e}, {l:e}, {l:e}]
[render]
msaa = 1
sphere_coverage = false
background = false
[[materials]]
name = "m"
{material}
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
capture = false
"#,
                    camera = front_camera(48, 48)
                ),
            );
            let px: Vec<Vec3> = frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0).collect();
            assert!(px.len() > 500, "{name} at L = {l:e}: {} pixels", px.len());
            let worst =
                px.iter().map(|c| ((*c - Vec3::splat(expected)).abs() / expected).max_element()).fold(0.0, f32::max);
            eprintln!("{name} under L = {l:e}: worst pixel {:.4} % off", worst * 100.0);
            assert!(worst < 0.005, "{name} under L = {l:e}: {:.3} % off ρL", worst * 100.0);
        }
    }
}

/// Numerics (docs/stability.md, "Numerics"): a probe whose two hemispheres differ by 12 orders of
/// magnitude (1e6 above, 1e-6 below) projects onto the SH as the closed form says: L00 = Y00 · 2π
/// (a + b), L1,-1 = 0.488603 · π (a − b), the rest zero (to 1e-4 of L00).
#[test]
fn a_probe_spanning_twelve_orders_of_magnitude_projects_exactly() {
    let gpu = gpu();
    let dir = temp_dir("stability-hemispheres");
    let (w, h) = (256u32, 128u32);
    let (a, b) = (1e6f32, 1e-6f32);
    let pixels: Vec<[f32; 3]> = (0..h).flat_map(|j| (0..w).map(move |_| [if j < h / 2 { a } else { b }; 3])).collect();
    write_probe(&dir.join("halves.exr"), w, h, &pixels);
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n\
         [probe]\npath = \"halves.exr\"\n",
    )
    .unwrap();
    let (session, _) = render(&gpu, &scene);
    assert!(session.probe.dominant_light.is_none(), "a hemisphere is not a small light");
    let sh = session.renderer.environment.read_sh(&gpu).unwrap();
    let l00 = 0.282095 * 2.0 * PI * (a as f64 + b as f64) as f32;
    let l1 = 0.488603 * PI * (a - b);
    let expected = [l00, l1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut worst = 0.0f32;
    for (i, (c, e)) in sh.iter().zip(expected).enumerate() {
        for ch in c {
            let err = (ch - e).abs() / l00;
            worst = worst.max(err);
            // band 2 vanishes too: over either half of a split in y, ∫(3z² − 1) = ∫(x² − y²) = 0
            assert!(err < 1e-4, "L[{i}] = {ch:e}, expected {e:e} ({:.2e} of L00)", err);
        }
    }
    eprintln!("hemispheres 1e6 / 1e-6: worst SH coefficient {worst:.2e} of L00 off the closed form");
}

/// Numerics (docs/stability.md, "Numerics"): shininess at its extremes, a light exactly behind the
/// surface and a grazing view give finite, non-negative pixels, and a light behind lights nothing.
#[test]
fn extreme_materials_lights_and_views_stay_finite() {
    let gpu = gpu();
    for (shininess, model) in [(1e-3f32, "phong"), (1e4, "phong"), (1e-3, "blinn-phong"), (1e4, "blinn-phong")] {
        // the light straight behind the sphere as the camera sees it: the visible half is unlit
        for (light, lit) in [("[0.0, 0.0, -10.0]", false), ("[0.0, 0.0, 10.0]", true)] {
            let (_, frame) = render_toml(
                &gpu,
                "stability-extremes",
                &format!(
                    r#"
{camera}[probe]
color = [0.0, 0.0, 0.0]
[render]
background = false
[[materials]]
name = "m"
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
shininess = {shininess}
lighting = "{model}"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
[[lights]]
kind = "point"
position = {light}
color = [5.0, 5.0, 5.0]
"#,
                    camera = front_camera(48, 48)
                ),
            );
            let at = format!("shininess {shininess:e}, {model}, light at {light}");
            assert!(
                frame.rgba.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)),
                "{at}: a NaN, Inf or negative pixel"
            );
            let max = frame.rgba.iter().map(|&p| rgb(p).max_element()).fold(0.0, f32::max);
            if lit {
                // the brightest a pixel can be: diffuse + specular of a unit-attenuated light
                assert!(max > 0.1 && max <= 5.0 * (0.5 + 0.5) * 1.0001, "{at}: max {max}");
            } else {
                assert_eq!(max, 0.0, "{at}: light leaks through the sphere");
            }
        }
    }
    // a plane seen at 89.9° from its normal
    let (_, frame) = render_toml(
        &gpu,
        "stability-grazing",
        r#"
[camera]
position = [0.0, 0.0035, 2.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 20.0
width = 48
height = 48
[probe]
color = [1.0, 1.0, 1.0]
[[materials]]
name = "m"
diffuse = [0.5, 0.5, 0.5]
specular = [0.5, 0.5, 0.5]
reflectivity = 0.5
[[objects]]
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 10.0
material = "m"
[[lights]]
kind = "directional"
direction = [0.0, -1.0, 0.0]
"#,
    );
    assert!(
        frame.rgba.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)),
        "grazing view: a NaN, Inf or negative pixel"
    );
}

/// The dynamic test scene of docs/stability.md, "Temporal stability": a mirror ball, a diffuse
/// ball, a floor, and a small orange ball orbiting slowly past them.
fn orbit_scene(update: &str, post: &str) -> String {
    format!(
        r#"
[camera]
position = [0.0, 1.4, 5.5]
look_at = [0.0, 0.5, 0.0]
fov_y_deg = 40.0
width = 96
height = 54
[probe]
path = "{probe}"
[animation]
fps = 30.0
[post]
{post}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "chalk"
diffuse = [0.7, 0.7, 0.7]
lighting = "lambert"
[[materials]]
name = "orange"
diffuse = [0.9, 0.35, 0.08]
[[objects]]
shape = "sphere"
center = [-0.6, 0.6, 0.0]
radius = 0.6
material = "mirror"
capture_update = {update}
[[objects]]
shape = "sphere"
center = [0.9, 0.4, 0.0]
radius = 0.4
material = "chalk"
[[objects]]
shape = "sphere"
center = [0.0, 0.25, 1.4]
radius = 0.15
material = "orange"
animation = {{ kind = "orbit", center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period_s = 8.0 }}
[[objects]]
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 8.0
material = "chalk"
"#,
        probe = asset("probes/st_fagans_interior_1k.hdr").display()
    )
}

fn render_sequence(
    gpu: &ibl::gpu::Gpu,
    toml: &str,
    frames: usize,
) -> (ibl::session::Session, Vec<ibl::session::Frame>) {
    let mut session = ibl::session::Session::load(gpu, &write_scene("stability-seq", toml), None).unwrap();
    let seq = (0..frames).map(|_| session.render(gpu).unwrap().0).collect();
    (session, seq)
}

/// Temporal stability (docs/stability.md, "Temporal stability"): as a small ball orbits slowly past
/// a mirror and a diffuse ball, the pixels that nothing moving covers — the probe background — do
/// not change at all, and a round-robin capture (k faces a frame) lags the every-frame capture by a
/// bounded amount.
#[test]
fn a_slow_orbit_changes_only_what_it_reaches_and_round_robin_lags_boundedly() {
    let gpu = gpu();
    let frames = 12;
    let (session, every) = render_sequence(&gpu, &orbit_scene("\"every_frame\"", ""), frames);
    let cam = &session.scene.camera;
    // pure background: no sub-pixel ray of the pixel meets an object (the orbit's whole ring
    // of radius 1.4 ± 0.15 around y included) or the floor
    let background: Vec<usize> = (0..cam.height)
        .flat_map(|y| (0..cam.width).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (0.5, 0.5)].iter().all(|&(dx, dy)| {
                let (o, d) = camera_ray_at(cam, x as f32 + dx, y as f32 + dy);
                let spheres = [(Vec3::new(-0.6, 0.6, 0.0), 0.6), (Vec3::new(0.9, 0.4, 0.0), 0.4)];
                let near_ring = (0..64).any(|k| {
                    let a = k as f32 / 64.0 * 2.0 * PI;
                    hit_sphere(o, d, Vec3::new(1.4 * a.sin(), 0.25, 1.4 * a.cos()), 0.2).is_some()
                });
                let floor = d.y < 0.0 && {
                    let p = o + d * (-o.y / d.y);
                    p.x.abs() <= 4.0 && p.z.abs() <= 4.0
                };
                !floor && !near_ring && spheres.iter().all(|&(c, r)| hit_sphere(o, d, c, r).is_none())
            })
        })
        .map(|(x, y)| (y * cam.width + x) as usize)
        .collect();
    assert!(background.len() > 300, "{} background pixels", background.len());
    for f in 1..frames {
        for &i in &background {
            assert_eq!(every[f].rgba[i], every[0].rgba[i], "frame {f}: background pixel {i} changed");
        }
    }
    // the mirror's pixels, frame to frame (every-frame capture) and round robin against it
    let mirror: Vec<usize> = (0..cam.height)
        .flat_map(|y| (0..cam.width).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            let (o, d) = camera_ray(cam, x, y);
            hit_sphere(o, d, Vec3::new(-0.6, 0.6, 0.0), 0.55).is_some()
        })
        .map(|(x, y)| (y * cam.width + x) as usize)
        .collect();
    let diff = |a: &ibl::session::Frame, b: &ibl::session::Frame| {
        mirror.iter().map(|&i| (luminance(rgb(a.rgba[i])) - luminance(rgb(b.rgba[i]))).abs()).sum::<f32>()
            / mirror.len() as f32
    };
    let motion: Vec<f32> = (1..frames).map(|f| diff(&every[f], &every[f - 1])).collect();
    let per_frame = motion.iter().copied().fold(0.0, f32::max);
    assert!(per_frame > 0.0, "the orbit does not show in the mirror");
    for k in [1u32, 2, 3] {
        let (_, rr) = render_sequence(&gpu, &orbit_scene(&k.to_string(), ""), frames);
        let lag = (6 + k - 1) / k; // frames for every face to be refreshed once
        let worst = (0..frames).map(|f| diff(&rr[f], &every[f])).fold(0.0, f32::max);
        eprintln!(
            "round robin {k} face(s)/frame: worst mirror difference from every-frame updates {worst:.5} \
             (one frame of motion: {per_frame:.5}, bound {lag} frames' worth)"
        );
        assert!(worst <= lag as f32 * per_frame * 1.5 + 1e-6, "{k} faces/frame lags more than {lag} frames");
    }
}

/// Temporal stability (docs/stability.md, "Temporal stability"): automatic exposure is a
/// first-order filter: each frame's adapted luminance lies between the previous one and the frame's
/// own log-average (no overshoot, no oscillation of its own), and it damps the scene's own
/// variation.
#[test]
fn auto_exposure_follows_without_overshoot() {
    let gpu = gpu();
    let (_, seq) = render_sequence(&gpu, &orbit_scene("\"every_frame\"", "exposure = \"auto\"\nadapt_speed = 2.0"), 24);
    let report = |f: &ibl::session::Frame| {
        let p = &f.post;
        (p.log_average_luminance.expect("auto exposure measures"), p.adapted_luminance.expect("and adapts"))
    };
    let (mut swing_avg, mut swing_adapted) = ((f32::MAX, 0.0f32), (f32::MAX, 0.0f32));
    for f in 1..seq.len() {
        let (_, before) = report(&seq[f - 1]);
        let (avg, adapted) = report(&seq[f]);
        let (lo, hi) = (before.min(avg), before.max(avg));
        assert!(
            adapted >= lo * (1.0 - 1e-5) && adapted <= hi * (1.0 + 1e-5),
            "frame {f}: adapted {adapted} outside [{lo}, {hi}]"
        );
        swing_avg = (swing_avg.0.min(avg), swing_avg.1.max(avg));
        swing_adapted = (swing_adapted.0.min(adapted), swing_adapted.1.max(adapted));
    }
    let (ra, rd) = (swing_avg.1 / swing_avg.0, swing_adapted.1 / swing_adapted.0);
    eprintln!("log-average swings by x{ra:.4}, the adapted luminance by x{rd:.4}");
    assert!(rd <= ra, "adaptation amplifies the scene's variation");
}

/// Temporal stability (docs/stability.md, "Temporal stability"): a bright spot smaller than a pixel
/// drifting across pixel boundaries. Its HDR energy pulses with its MSAA coverage; the bloom does
/// not follow, because the first reduce takes the Karis average of each 2×2 block (weights
/// 1/(1+L)): a block with one bright pixel averages to at most ~1/3, under the bright pass's
/// threshold, whatever the pixel's radiance. The price (docs/stability.md): such a spot hardly
/// blooms at all.
#[test]
fn a_sub_pixel_spot_does_not_make_the_bloom_flicker() {
    let gpu = gpu();
    let toml = format!(
        r#"
{camera}[probe]
color = [400.0, 400.0, 400.0]
[render]
background = false
[animation]
fps = 30.0
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.018
material = "mirror"
capture = false
animation = {{ kind = "translate", velocity = [0.1, 0.037, 0.0] }}
"#,
        camera = front_camera(64, 64)
    );
    let prepared = ibl::session::Prepared::load(&write_scene("stability-bloom", &toml), None).unwrap();
    let mut session = ibl::session::Session::upload_with(&gpu, prepared, true).unwrap();
    let (mut hdr, mut bloom) = (vec![], vec![]);
    for _ in 0..24 {
        let (frame, _) = session.render(&gpu).unwrap();
        hdr.push(frame.rgba.iter().map(|&p| luminance(rgb(p)) as f64).sum::<f64>());
        let stages = session.post.read_stages(&gpu).unwrap();
        let stage = |name: &str| &stages.iter().find(|s| s.0 == name).expect("the stage").3;
        // what the bloom added: the frame after the bloom combine minus the firewalled frame
        let added = stage("bloom").iter().zip(stage("firewall")).map(|(&b, &f)| luminance(rgb(b) - rgb(f)) as f64);
        bloom.push(added.sum::<f64>());
    }
    let cv = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt() / m
    };
    let mean_hdr = hdr.iter().sum::<f64>() / hdr.len() as f64;
    let swing = |v: &[f64]| v.iter().copied().fold(f64::MIN, f64::max) - v.iter().copied().fold(f64::MAX, f64::min);
    let (bloom_swing, bloom_max) = (swing(&bloom), bloom.iter().copied().fold(0.0, f64::max));
    eprintln!(
        "sub-pixel spot: HDR energy {mean_hdr:.0}, CV {:.1} % (swing {:.0}); the bloom it adds: at most {bloom_max:.3}, \
         swing {bloom_swing:.3} ({:.1e} of the spot's energy)",
        cv(&hdr) * 100.0,
        swing(&hdr),
        bloom_swing / mean_hdr
    );
    assert!(hdr.iter().all(|&e| e > 0.0), "the spot vanished in a frame");
    assert!(cv(&hdr) > 0.05, "the spot's coverage does not pulse: the test no longer tests anything");
    assert!(bloom_swing < 1e-3 * mean_hdr, "the bloom pulses with the spot: swing {bloom_swing} against {mean_hdr}");
}

/// Small cubes (docs/stability.md §1, "Small cubes"): resampled into a cube coarser than the
/// probe, a 0.9° sun is hit or missed by one bilinear lookup per cube texel; the renderer
/// averages k × k lookups there, so the probe's power survives. L00 (the mean radiance, sun
/// included) at cube sizes 16…512 against the probe's own: within 3 %.
#[test]
fn a_small_cube_keeps_a_small_suns_power() {
    let gpu = gpu();
    let dir = temp_dir("stability-small-cube");
    let (_, _, pixels, _) = write_sun_probe(&dir);
    let (w, h) = SUN_PROBE;
    let mut exact = 0.0f64;
    for j in 0..h {
        for i in 0..w {
            let omega = latlong_texel(i, j, w, h).1 as f64;
            exact += luminance(Vec3::from(pixels[(j * w + i) as usize])) as f64 * omega * 0.282095;
        }
    }
    for cube in [16u32, 32, 64, 128, 256, 512] {
        let scene = dir.join(format!("cube_{cube}.toml"));
        std::fs::write(&scene, format!("{}[probe]\npath = \"sun.exr\"\ncube_size = {cube}\n", front_camera(8, 8)))
            .unwrap();
        let (session, _) = render(&gpu, &scene);
        let sh = session.renderer.environment.read_sh(&gpu).unwrap();
        let l00 = luminance(Vec3::from(sh[0])) as f64;
        let err = (l00 - exact).abs() / exact;
        eprintln!("cube {cube}: L00 {:.3} % off the probe's", err * 100.0);
        assert!(err < 0.03, "cube {cube}: the sun's power is {:.1} % off", err * 100.0);
    }
}

/// Numerics (docs/stability.md, "Numerics"): on an adapter that cannot filter f32 textures the
/// cubes are RGBA16F, whose largest value is 65 504. A probe brighter than that is clamped there,
/// not turned into Inf (which the post chain's firewall would black out): a Lambertian sphere under
/// a uniform 1e5 shows ρ · 65 504. (Lavapipe saturates the conversion on its own, so on this
/// machine the test passes without the clamp too; IEEE round-to-nearest on other drivers gives
/// Inf.)
#[test]
fn a_half_float_cube_clamps_instead_of_overflowing() {
    let gpu = gpu_without_float32_filtering();
    assert_eq!(gpu.cube_format, wgpu::TextureFormat::Rgba16Float);
    let toml = format!(
        "{}[probe]\ncolor = [1e5, 1e5, 1e5]\n[render]\nmsaa = 1\nsphere_coverage = false\nbackground = false\n\
         [[materials]]\nname = \"m\"\ndiffuse = [0.5, 0.5, 0.5]\nlighting = \"lambert\"\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n",
        front_camera(32, 32)
    );
    let (_, frame) = render(&gpu, &write_scene("stability-f16", &toml));
    let px: Vec<Vec3> = frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0).collect();
    assert!(px.len() > 200, "{} sphere pixels: the sphere went black", px.len());
    let expected = 0.5 * 65504.0;
    for c in px {
        assert!(c.is_finite(), "a non-finite pixel {c}");
        assert!(((c - Vec3::splat(expected)).abs() / expected).max_element() < 0.01, "pixel {c}, expected {expected}");
    }
}
