//! Cameras the file leaves to the renderer (docs/scene-format.md, "The camera"): a glTF
//! model's own perspective and orthographic cameras (the Khronos `Cameras` sample, shipped in
//! assets/models/Cameras), a scene framed without `position`, and a scene far from the
//! origin rendered as at the origin (the floating origin).

mod common;
use common::*;
use glam::Vec3;

const CAMERAS: &str = "models/Cameras/Cameras.gltf";

fn cameras_scene(camera: &str) -> String {
    format!(
        "[camera]\n{camera}\n[probe]\ncolor = [0.0, 0.0, 0.0]\n[ambient]\ncolor = [1.0, 1.0, 1.0]\n\
         [[materials]]\nname = \"flat\"\nlighting = \"lambert\"\nambient = [1.0, 1.0, 1.0]\ndiffuse = [0.0, 0.0, 0.0]\n\
         [[objects]]\nshape = \"gltf\"\npath = {:?}\nmaterial = \"flat\"\n[render]\nmsaa = 1\n",
        asset(CAMERAS).display().to_string()
    )
}

/// Covered pixels (radiance above half) of each row: (first column, last column + 1).
fn rows(frame: &ibl::session::Frame) -> Vec<(u32, u32)> {
    (0..frame.height)
        .filter_map(|y| {
            let row: Vec<u32> =
                (0..frame.width).filter(|&x| frame.rgba[(y * frame.width + x) as usize][0] > 0.5).collect();
            Some((*row.first()?, *row.last()? + 1))
        })
        .collect()
}

#[test]
fn a_gltf_perspective_camera_is_the_view_its_keys_would_give() {
    let gpu = gpu();
    let (session, named) = render_toml(&gpu, "cam-gltf", &cameras_scene("gltf = \"#0\"\nwidth = 96"));
    // the node's place, yfov 0.7 rad, znear/zfar, and aspectRatio 1 → 96 × 96
    let c = &session.scene.camera;
    assert_eq!((c.width, c.height), (96, 96));
    assert!((c.position - Vec3::new(0.5, 0.5, 3.0)).length() < 1e-6, "{:?}", c.position);
    assert!((c.fov_y_deg - 0.7f32.to_degrees()).abs() < 1e-4 && c.near == 0.01 && c.far == 100.0, "{c:?}");
    let keys = format!(
        "position = [0.5, 0.5, 3.0]\nlook_at = [0.5, 0.5, 2.0]\nfov_y_deg = {}\nwidth = 96\nheight = 96\nnear = 0.01\nfar = 100.0",
        0.7f32.to_degrees()
    );
    let (_, by_keys) = render_toml(&gpu, "cam-keys", &cameras_scene(&keys));
    assert_eq!(named.rgba, by_keys.rgba, "the glTF camera and its keys give the same frame");
    // the square, tilted 45° about X, is a trapezoid: its near (bottom) edge wider
    let r = rows(&named);
    let (top, bottom) = (r[0].1 - r[0].0, r[r.len() - 1].1 - r[r.len() - 1].0);
    assert!(bottom > top + 4, "perspective: bottom edge {bottom} px, top {top} px");
}

#[test]
fn a_gltf_orthographic_camera_keeps_parallel_edges_parallel() {
    let gpu = gpu();
    let (session, frame) = render_toml(&gpu, "cam-ortho", &cameras_scene("gltf = \"#1\"\nwidth = 128"));
    assert_eq!(session.scene.camera.ortho_half_height, Some(1.0));
    assert_eq!((frame.width, frame.height), (128, 128), "xmag / ymag = 1");
    let r = rows(&frame);
    assert!(r.len() > 20, "the square is seen: {} rows", r.len());
    // ymag = 1: the view is 2 units high and wide, the unit square 64 px across at every row
    for (y, &(a, b)) in r.iter().enumerate() {
        assert!((b - a).abs_diff(64) <= 1, "row {y}: {a}..{b}");
    }
    // its 45° tilt shows cos 45° of its height: 64 · 0.707 rows
    assert!(r.len().abs_diff(45) <= 2, "{} rows", r.len());
}

#[test]
fn camera_gltf_errors_name_the_key_and_the_cameras() {
    let gpu = gpu();
    let path = write_scene("cam-missing", &cameras_scene("gltf = \"overview\""));
    let e = ibl::session::Session::load(&gpu, &path, None).err().expect("no such camera").to_string();
    assert!(e.contains("camera.gltf: no glTF camera 'overview'") && e.contains("their cameras: #0, #1"), "{e}");
    for (keys, key) in [
        ("gltf = \"#0\"\nposition = [0, 0, 1]", "camera.position: does not go with camera.gltf"),
        ("gltf = \"#0\"\nfov_y_deg = 30", "camera.fov_y_deg: does not go with camera.gltf"),
        ("position = [0, 0, 1]", "missing key 'look_at'"),
    ] {
        let path = write_scene("cam-bad", &cameras_scene(keys));
        let e = ibl::session::Session::load(&gpu, &path, None).err().expect(keys).to_string();
        assert!(e.contains(key), "{keys}: {e}");
    }
}

const SPHERE_SCENE: &str = "[probe]\ncolor = [0.0, 0.0, 0.0]\n[ambient]\ncolor = [1.0, 1.0, 1.0]\n\
    [[materials]]\nname = \"flat\"\nlighting = \"lambert\"\nambient = [1.0, 1.0, 1.0]\ndiffuse = [0.0, 0.0, 0.0]\n\
    [render]\nmsaa = 1\n";

#[test]
fn without_position_the_bounding_sphere_is_framed_and_near_far_fitted() {
    let gpu = gpu();
    let text = format!(
        "[camera]\nwidth = 160\nheight = 90\n{SPHERE_SCENE}[[objects]]\nshape = \"sphere\"\ncenter = [5.0, 1.0, -2.0]\n\
         radius = 2.0\nmaterial = \"flat\"\n"
    );
    let (session, frame) = render_toml(&gpu, "cam-framed", &text);
    let c = &session.scene.camera;
    // seen from +Z at r / sin(20°) (the default fov 40° is the narrower side of 16:9)
    let d = 2.0 / 20f32.to_radians().sin();
    assert!((c.position - Vec3::new(5.0, 1.0, -2.0 + d)).length() < 1e-4, "{:?}", c.position);
    assert!(c.near > 0.99 * (d - 2.0) * 0.98 && c.near < d - 2.0, "near {} fits in front of the sphere", c.near);
    assert!(c.far > d + 2.0 && c.far < 1.02 * (d + 2.0), "far {} just beyond it", c.far);
    // the sphere touches the top and bottom of the frame, and is centred
    let r = rows(&frame);
    assert!(r.len() as u32 >= frame.height - 2, "{} of {} rows", r.len(), frame.height);
    let mid = r[r.len() / 2];
    assert!((mid.0 + mid.1).abs_diff(frame.width) <= 2, "centred: {mid:?}");
    // and a second render gives the same frame (the placement is deterministic)
    let (_, again) = render_toml(&gpu, "cam-framed", &text);
    assert_eq!(frame.rgba, again.rgba);
}

#[test]
fn a_scene_a_million_units_out_renders_as_at_the_origin() {
    let gpu = gpu();
    let scene_at = |x: f32| {
        format!(
            "[camera]\nposition = [{x:.1}, 0.3, 3.0]\nlook_at = [{x:.1}, 0.0, 0.0]\nfov_y_deg = 30\nwidth = 64\nheight = 64\n\
             {SPHERE_SCENE}[[objects]]\nshape = \"sphere\"\ncenter = [{:.4}, 0.0, 0.0]\nradius = 0.5\nmaterial = \"flat\"\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [{:.4}, 0.2, -1.0]\nradius = 0.4\nmaterial = \"flat\"\nexact = false\n",
            x - 0.25, // multiples of 1/16: exact at 10⁶ in f32, so both scenes hold the same shapes
            x + 0.375
        )
    };
    let (_, home) = render_toml(&gpu, "cam-home", &scene_at(0.0));
    let (session, far) = render_toml(&gpu, "cam-far", &scene_at(1.0e6));
    assert_eq!(session.scene.origin, Vec3::new(1.0e6, 0.3, 3.0), "moved to the camera");
    let covered = |f: &ibl::session::Frame| f.rgba.iter().filter(|p| p[0] > 0.5).count();
    let differ = home.rgba.iter().zip(&far.rgba).filter(|(a, b)| (a[0] - b[0]).abs() > 0.5).count();
    // without the floating origin the exact sphere's ray test and the mesh's vertices at 10⁶
    // (1/16 unit apart in f32) break the silhouettes apart
    assert!(covered(&home) > 500, "{}", covered(&home));
    assert!(differ <= 2, "{differ} pixels of {} differ", home.rgba.len());
}
