//! Dynamic HDR cube maps (docs/dissertation.md, §5.4.3): reflections of the local scene, live SH
//! irradiance from captures, inter-reflection through the previous frame's captures, and sequences.

mod common;
use common::*;
use glam::Vec3;

const HEADER: &str = r#"
[camera]
position = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 30.0
width = 192
height = 192
[probe]
color = [0.1, 0.1, 0.1]
[render]
diffuse = "none"
"#;

/// A small mirror ball at the origin and a glowing white ball (ambient 5, c_amb 1: a constant
/// radiance of 5 in every direction) up and to the right of it.
fn mirror_and_glow(glow_center: Vec3) -> String {
    format!(
        r#"{HEADER}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "glow"
ambient = [5.0, 5.0, 5.0]
diffuse = [0.0, 0.0, 0.0]
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.5
segments = 128
rings = 64
material = "mirror"
capture_resolution = 256
[[objects]]
shape = "sphere"
center = [{}, {}, {}]
radius = 0.6
material = "glow"
"#,
        glow_center.x, glow_center.y, glow_center.z
    )
}

#[test]
fn mirror_shows_its_neighbour_where_the_reflected_ray_hits_it() {
    let gpu = gpu();
    let glow = Vec3::new(1.6, 0.9, 0.4);
    let (session, frame) = render_toml(&gpu, "dyn-neighbour", &mirror_and_glow(glow));
    let cam = &session.scene.camera;
    let (mut agree, mut checked, mut bright) = (0, 0, 0);
    for y in 0..frame.height {
        for x in 0..frame.width {
            let (o, d) = camera_ray(cam, x, y);
            let Some(t) = hit_sphere(o, d, Vec3::ZERO, 0.5) else { continue };
            let p = o + t * d;
            let n = p.normalize();
            if n.dot(-d) < 0.3 {
                continue;
            }
            let r = d - 2.0 * d.dot(n) * n;
            // distance from the glow ball's centre to the reflected ray, minus its radius:
            // the capture is taken at the mirror's centre (0.5 from p), so skip a band of that
            // parallax around the outline
            let to_c = glow - p;
            let along = to_c.dot(r);
            let miss = (to_c - along * r).length() - 0.6;
            if along <= 0.0 || miss.abs() < 0.25 {
                continue;
            }
            let expect_glow = miss < 0.0;
            let got = rgb(frame.pixel(x, y)).x;
            let sees_glow = got > 2.5; // 5 (glow) vs 0.1 (probe)
            checked += 1;
            bright += expect_glow as usize;
            agree += (sees_glow == expect_glow) as usize;
        }
    }
    assert!(bright > 50, "the neighbour should appear in the reflection ({bright} pixels)");
    assert!(checked - bright > 500);
    assert!(agree as f32 > 0.99 * checked as f32, "{agree} of {checked} mirror pixels agree with ray geometry");
}

#[test]
fn without_capture_the_mirror_shows_only_the_probe() {
    // the control: the same scene with the static probe alone must not show the neighbour
    let gpu = gpu();
    let toml = mirror_and_glow(Vec3::new(1.6, 0.9, 0.4)).replace("capture_resolution = 256", "capture = false");
    let (session, frame) = render_toml(&gpu, "dyn-static", &toml);
    let cam = &session.scene.camera;
    for y in 0..frame.height {
        for x in 0..frame.width {
            let (o, d) = camera_ray(cam, x, y);
            if hit_sphere(o, d, Vec3::ZERO, 0.5).is_some_and(|t| (o + t * d).normalize().dot(-d) > 0.3) {
                let c = rgb(frame.pixel(x, y));
                assert!((c.x - 0.1).abs() < 1e-3, "static probe only: {c}");
            }
        }
    }
}

/// Two facing mirrors: frame f shows one more level of mirror-in-mirror than frame f − 1, so
/// frames change, by less and less, and only inside the mirrors.
#[test]
fn mirrors_see_each_other_through_the_previous_frame() {
    let gpu = gpu();
    let toml = format!(
        r#"{HEADER}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 0.8
ambient = [1.0, 0.5, 0.2]
[[objects]]
shape = "sphere"
center = [-0.7, 0.0, 0.0]
radius = 0.5
material = "mirror"
[[objects]]
shape = "sphere"
center = [0.7, 0.0, 0.0]
radius = 0.5
material = "mirror"
"#
    );
    let scene = write_scene("dyn-bounce", &toml);
    let mut session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    assert_eq!(session.renderer.capture_count(), 2);
    let frames: Vec<_> = (0..4).map(|_| session.render(&gpu).unwrap().0).collect();
    let diff = |a: &ibl::session::Frame, b: &ibl::session::Frame| -> f32 {
        a.rgba.iter().zip(&b.rgba).map(|(p, q)| (rgb(*p) - rgb(*q)).abs().max_element()).sum()
    };
    let d01 = diff(&frames[0], &frames[1]);
    let d12 = diff(&frames[1], &frames[2]);
    let d23 = diff(&frames[2], &frames[3]);
    eprintln!("frame-to-frame change: {d01:.3} {d12:.3} {d23:.3}");
    assert!(d01 > 0.0, "a second bounce must appear in frame 1");
    assert!(d12 < d01 && d23 < d12, "each bounce adds less: {d01} {d12} {d23}");
    // the background and the camera-facing outline far from the other mirror do not change
    let corner = |f: &ibl::session::Frame| rgb(f.pixel(2, 2));
    assert_eq!(corner(&frames[0]), corner(&frames[3]));
}

/// A diffuse ball takes its irradiance from the nearest capture: a bright ball orbiting past it
/// lights it up, frame by frame. With no capture it keeps the static probe's constant lighting.
fn orbit_scene(with_capture: bool) -> String {
    let capture = if with_capture { "[[capture_points]]\nposition = [0.0, 0.0, 0.0]\nresolution = 64\n" } else { "" };
    format!(
        r#"{}
[animation]
fps = 2.0
{capture}
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"
[[materials]]
name = "glow"
ambient = [20.0, 20.0, 20.0]
diffuse = [0.0, 0.0, 0.0]
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.5
material = "chalk"
[[objects]]
shape = "sphere"
center = [1.2, 0.0, 0.0]
radius = 0.3
material = "glow"
animation = {{ kind = "orbit", center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period_s = 2.0 }}
"#,
        HEADER.replace("diffuse = \"none\"", "diffuse = \"sh\"")
    )
}

fn chalk_side_brightness(gpu: &ibl::gpu::Gpu, name: &str, with_capture: bool) -> Vec<(f32, f32)> {
    let scene = write_scene(name, &orbit_scene(with_capture));
    let mut session = ibl::session::Session::load(gpu, &scene, None).unwrap();
    // frames at t = 0, 0.5, 1, 1.5 s (2 fps, period 2 s): the glow ball is at +X, −Z, −X, +Z;
    // sample the chalk ball's left and right sides (normals towards −X and +X)
    (0..4)
        .map(|_| {
            let (f, _) = session.render(gpu).unwrap();
            let y = f.height / 2;
            let (l, r) = (f.width / 2 - 20, f.width / 2 + 20);
            (luminance(rgb(f.pixel(l, y))), luminance(rgb(f.pixel(r, y))))
        })
        .collect()
}

#[test]
fn diffuse_lighting_follows_a_moving_bright_object() {
    let gpu = gpu();
    let lit = chalk_side_brightness(&gpu, "dyn-orbit", true);
    eprintln!("with capture (left, right) per frame: {lit:?}");
    // t = 0: glow at +X, so the right side is brighter; t = 0.5 s (frame 2): glow at −X
    assert!(lit[0].1 > 1.5 * lit[0].0, "glow on the right: {:?}", lit[0]);
    assert!(lit[2].0 > 1.5 * lit[2].1, "glow on the left: {:?}", lit[2]);
    let fixed = chalk_side_brightness(&gpu, "dyn-orbit-static", false);
    // (frame 3 has the glow ball in front of the chalk ball, covering both samples)
    for w in fixed[..3].windows(2) {
        assert!(
            (w[0].0 - w[1].0).abs() < 1e-6 && (w[0].1 - w[1].1).abs() < 1e-6,
            "static probe lighting must not change: {fixed:?}"
        );
    }
}

#[test]
fn static_scene_sequence_repeats_the_same_frame() {
    let gpu = gpu();
    let scene = write_scene("dyn-static-seq", &mirror_and_glow(Vec3::new(1.6, 0.9, 0.4)));
    let mut session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    let first = session.render(&gpu).unwrap().0;
    for _ in 0..2 {
        let next = session.render(&gpu).unwrap().0;
        assert!(first.rgba == next.rgba, "a static scene with one capture renders the same frame");
    }
    // ... without re-rendering the capture after the first frame
    assert_eq!(session.renderer.captures_skipped, 2);
}

/// Moving objects keep every capture live; two static mirrors stop after STATIC_BOUNCES
/// refreshes, and from then on every frame is the same.
#[test]
fn static_captures_stop_moving_ones_do_not() {
    let gpu = gpu();
    let scene = write_scene("dyn-moving", &orbit_scene(true));
    let mut session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    for _ in 0..3 {
        session.render(&gpu).unwrap();
    }
    assert_eq!(session.renderer.captures_skipped, 0, "an orbiting object changes what the capture sees");
    let toml = format!(
        "{HEADER}\n[[materials]]\nname = \"m\"\ndiffuse = [0.0, 0.0, 0.0]\nreflectivity = 0.8\nambient = [1.0, 0.5, 0.2]\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [-0.7, 0.0, 0.0]\nradius = 0.5\nmaterial = \"m\"\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [0.7, 0.0, 0.0]\nradius = 0.5\nmaterial = \"m\"\n"
    );
    let mut session = ibl::session::Session::load(&gpu, &write_scene("dyn-bounce-stop", &toml), None).unwrap();
    let n = ibl::render::STATIC_BOUNCES as usize;
    let frames: Vec<_> = (0..n + 2).map(|_| session.render(&gpu).unwrap().0).collect();
    assert_eq!(session.renderer.captures_skipped, 2);
    assert!(frames[1].rgba != frames[0].rgba, "a refresh adds a bounce");
    assert!(frames[n + 1].rgba == frames[n - 1].rgba);
}

/// Two faces a frame: after the glow changes colour, the mirror shows the old colour in the
/// faces not yet re-rendered (frames 1 and 2 differ from a full capture of the new state) and
/// every face is current after ⌈6/2⌉ = 3 frames (equal to it, bit for bit). The change comes
/// after the priming and the first frame, so the steady state is not already in the capture.
#[test]
fn round_robin_capture_converges_to_the_full_capture() {
    let gpu = gpu();
    let glow = Vec3::new(1.6, 0.9, 0.4);
    let dim = |toml: String| toml.replace("ambient = [5.0, 5.0, 5.0]", "ambient = [1.0, 2.0, 3.0]");
    let full = render_toml(&gpu, "dyn-rr-full", &dim(mirror_and_glow(glow))).1;
    let toml =
        mirror_and_glow(glow).replace("capture_resolution = 256", "capture_resolution = 256\ncapture_update = 2");
    let scene = write_scene("dyn-rr", &toml);
    let mut session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    // the bright glow, settled (and the captures skipped once current); the change comes at
    // frame 5, whose faces are ±Z, then ±X, then ±Y: the glow (mostly +X, some +Y) is current last
    for _ in 0..5 {
        session.render(&gpu).unwrap();
    }
    let glow_material = session.scene.materials.iter().position(|m| m.name == "glow").unwrap();
    session.scene.materials[glow_material].ambient = Vec3::new(1.0, 2.0, 3.0);
    let frames: Vec<_> = (0..3).map(|_| session.render(&gpu).unwrap().0).collect();
    assert!(frames[0].rgba != full.rgba && frames[1].rgba != full.rgba, "faces not yet re-rendered show the old glow");
    assert!(frames[2].rgba == full.rgba, "after 3 frames of 2 faces every face is current");
}
