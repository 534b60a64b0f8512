//! Local reflections in the right place (docs/reflections.md): a live capture looked up through
//! the distance impostor (shaders/forward.wgsl `parallax_dir`) shows a neighbour where a ray
//! traced from the mirror meets it; looked up from the capture's centre (`parallax_steps = 0`)
//! it shows it smaller and nearer the middle.

mod common;
use common::*;
use glam::Vec3;

/// A mirror sphere and, 0.3 beside it, a red one that shines by its ambient term alone, under a
/// black probe: the mirror's pixels are red exactly where their reflected ray meets the red sphere.
fn scene(steps: u32) -> String {
    format!(
        "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 24\nwidth = 160\nheight = 160\n\
         [probe]\ncolor = [0.0, 0.0, 0.0]\n[ambient]\ncolor = [1.0, 1.0, 1.0]\n\
         [[materials]]\nname = \"mirror\"\ndiffuse = [0.0, 0.0, 0.0]\nreflectivity = 1.0\n\
         [[materials]]\nname = \"red\"\nlighting = \"lambert\"\nambient = [1.0, 0.0, 0.0]\ndiffuse = [0.0, 0.0, 0.0]\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 0.5\nmaterial = \"mirror\"\ncapture_resolution = 256\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [1.2, 0.0, 0.0]\nradius = 0.4\nmaterial = \"red\"\n\
         [render]\nmsaa = 1\nocclusion = \"none\"\nparallax_steps = {steps}\n"
    )
}

/// Over the mirror's pixels (those whose centre ray meets it, a pixel in from its rim) that lie
/// a pixel or more inside or outside the neighbour's reflection as a ray traced on the CPU
/// finds it (the boundary pixel is left out: a one-pixel shift is no parallax): how many the
/// trace says reflect the red sphere, and of those and of the others how many the frame shows
/// right (red, resp. not).
fn agreement(frame: &ibl::session::Frame, cam: &ibl::scene::Camera) -> (usize, usize, usize, usize) {
    let (w, h) = (frame.width as i32, frame.height as i32);
    let expected: Vec<Option<bool>> = (0..h)
        .flat_map(|y| (0..w).map(move |x| (x, y)))
        .map(|(x, y)| {
            let (o, d) = camera_ray(cam, x as u32, y as u32);
            let t = hit_sphere(o, d, Vec3::ZERO, 0.49)?;
            let p = o + t * d;
            let n = p.normalize();
            let r = d - 2.0 * d.dot(n) * n;
            Some(hit_sphere(p + 1e-4 * n, r, Vec3::new(1.2, 0.0, 0.0), 0.4).is_some())
        })
        .collect();
    let at = |x: i32, y: i32| if x < 0 || y < 0 || x >= w || y >= h { None } else { expected[(y * w + x) as usize] };
    let (mut red, mut red_right, mut other, mut other_right) = (0, 0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let Some(e) = at(x, y) else { continue };
            if (-1..=1).any(|dy| (-1..=1).any(|dx| at(x + dx, y + dy) != Some(e))) {
                continue;
            }
            let shown = frame.rgba[(y * w + x) as usize][0] > 0.5;
            if e {
                red += 1;
                red_right += shown as usize;
            } else {
                other += 1;
                other_right += !shown as usize;
            }
        }
    }
    (red, red_right, other, other_right)
}

#[test]
fn a_mirror_shows_its_neighbour_where_a_traced_ray_meets_it() {
    let gpu = gpu();
    let (session, corrected) = render_toml(&gpu, "refl-corrected", &scene(4));
    let (red, red_right, other, other_right) = agreement(&corrected, &session.scene.camera);
    assert!(red > 150 && other > 5000, "the neighbour's reflection: {red} of {} pixels", red + other);
    let (hit, pass) = (red_right as f64 / red as f64, other_right as f64 / other as f64);
    assert!(hit > 0.85 && pass > 0.995, "corrected: {hit:.3} of the neighbour's pixels, {pass:.4} of the others right");
    // from the centre, the neighbour shrinks towards the middle of the mirror
    let (session, centred) = render_toml(&gpu, "refl-centred", &scene(0));
    let (red0, right0, ..) = agreement(&centred, &session.scene.camera);
    let hit0 = right0 as f64 / red0 as f64;
    assert!(hit0 < 0.6, "from the centre: {hit0:.3} of the neighbour's pixels right");
    eprintln!("neighbour pixels right: corrected {hit:.3}, from the centre {hit0:.3}");
}

/// Captures take one sample a texel whatever `render.msaa` says (`CAPTURE_SAMPLES`: a resolve
/// would average the distances in alpha at silhouettes): at 4× MSAA the camera has its four
/// samples, the capture one, and the mirror shows its neighbour where a traced ray meets it as
/// well as at 1× (the bound of the test above).
#[test]
fn captures_take_one_sample_whatever_the_cameras_msaa() {
    let gpu = gpu();
    let (session, frame) = render_toml(&gpu, "refl-msaa4", &scene(4).replace("msaa = 1", "msaa = 4"));
    assert_eq!(session.renderer.antialiasing.msaa, 4);
    let captures = session.renderer.capture_reports();
    assert!(!captures.is_empty() && captures.iter().all(|c| c.msaa == ibl::render::CAPTURE_SAMPLES && c.msaa == 1));
    let (red, red_right, other, other_right) = agreement(&frame, &session.scene.camera);
    let (hit, pass) = (red_right as f64 / red as f64, other_right as f64 / other as f64);
    assert!(
        hit > 0.85 && pass > 0.995,
        "at 4x MSAA: {hit:.3} of the neighbour's pixels, {pass:.4} of the others right"
    );
}

/// A capture only where it sees something local: a mirror alone in its scene would capture
/// only the probe (its own capture leaves it out), so it reads the static probe, and frame.json
/// says why; beside another object it gets its capture.
#[test]
fn a_lone_mirror_gets_no_capture_and_the_frame_says_why() {
    let gpu = gpu();
    let alone = scene(4)
        .replace("[[objects]]\nshape = \"sphere\"\ncenter = [1.2, 0.0, 0.0]\nradius = 0.4\nmaterial = \"red\"\n", "");
    assert_ne!(alone, scene(4), "the neighbour was taken out");
    let (session, _) = render_toml(&gpu, "refl-alone", &alone);
    assert_eq!(session.renderer.capture_count(), 0);
    let skipped = &session.renderer.captures_not_made;
    assert!(skipped.len() == 1 && skipped[0].object == 0 && skipped[0].why.contains("alone"), "{skipped:?}");
    let (session, _) = render_toml(&gpu, "refl-pair", &scene(4));
    assert_eq!((session.renderer.capture_count(), session.renderer.captures_not_made.len()), (1, 0));
}

/// A moving scene re-renders only the capture faces whose view changed: a mirror with a small
/// sphere moving in front of its +X face re-renders that face each frame and keeps the other
/// five (docs/reflections.md, "Re-rendering what changed"); a static scene stops re-rendering.
#[test]
fn only_the_capture_faces_that_see_a_change_are_re_rendered() {
    let gpu = gpu();
    let moving = scene(4).replace(
        "center = [1.2, 0.0, 0.0]\nradius = 0.4\nmaterial = \"red\"\n",
        "center = [3.0, 0.0, 0.0]\nradius = 0.3\nmaterial = \"red\"\nanimation = { kind = \"translate\", velocity = [0.0, 0.0, 0.3] }\n",
    );
    assert_ne!(moving, scene(4));
    let path = write_scene("refl-faces", &moving);
    let mut session = ibl::session::Session::load(&gpu, &path, None).unwrap();
    for _ in 0..4 {
        session.render(&gpu).unwrap();
    }
    // frame 0 renders all six (nothing was rendered from its keys); each later frame the +X face
    let (rendered, kept) = session.renderer.face_counts();
    assert_eq!((rendered, kept), (6 + 3, 3 * 5), "faces rendered, kept");
    // a static scene: its captures settle and are then not re-rendered at all
    let (mut session, _) = render_toml(&gpu, "refl-static", &scene(4));
    let before = session.renderer.face_counts().0;
    for _ in 0..6 {
        session.render(&gpu).unwrap();
    }
    let (after, _) = session.renderer.face_counts();
    assert!(after - before <= 6, "a static scene re-rendered {} faces in 6 frames", after - before);
    assert!(session.renderer.captures_skipped >= 4, "{}", session.renderer.captures_skipped);
}
