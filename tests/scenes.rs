//! Whole scenes: glTF meshes in a render, and probes with NaN/Inf texels.

mod common;
use common::*;
use glam::Vec3;

#[test]
fn gltf_box_faces_are_lit_by_their_normals() {
    let gpu = gpu();
    let toml = format!(
        r#"
[camera]
position = [2.0, 1.6, 2.4]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 40.0
width = 160
height = 120
[render]
# one sample a pixel: these tests check each pixel's shading, and MSAA averages edge pixels
msaa = 1
diffuse = "none"
background = false
[ambient]
color = [0.0, 0.0, 0.0]
[[materials]]
name = "white"
diffuse = [1.0, 1.0, 1.0]
lighting = "lambert"
shading = "flat"
[[objects]]
shape = "gltf"
path = "{}"
material = "white"
[[lights]]
kind = "directional"
direction = [-0.3, -0.8, -0.5]
color = [1.0, 1.0, 1.0]
"#,
        asset("models/Box.glb").display()
    );
    let (session, frame) = render_toml(&gpu, "gltf-box", &toml);
    let l = -Vec3::new(-0.3, -0.8, -0.5).normalize();
    // the three visible faces of the unit box: +X, +Y, +Z, each lit by max(0, n·l)
    let expected: Vec<f32> = [Vec3::X, Vec3::Y, Vec3::Z].iter().map(|n| n.dot(l).max(0.0)).collect();
    let mut seen = [0usize; 3];
    let mut lit = 0;
    for p in &frame.rgba {
        let c = rgb(*p);
        assert!(c.is_finite());
        if c.max_element() == 0.0 {
            continue;
        }
        lit += 1;
        if let Some(k) = expected.iter().position(|e| (c.x - e).abs() < 2e-3) {
            seen[k] += 1;
        }
    }
    assert!(lit > 1500, "box covers {lit} pixels");
    for (k, n) in seen.iter().enumerate() {
        assert!(
            *n > 200,
            "face {k} (value {}) seen on {n} pixels; camera {:?}",
            expected[k],
            session.scene.camera.position
        );
    }
    assert!(seen.iter().sum::<usize>() as f32 > 0.97 * lit as f32, "pixels off the three face values");
}

/// Suzanne with glTF extensions the importer falls back from: every pixel finite, and the
/// heads where a CPU ray cast of the imported triangles puts them (coverage agrees on ≥ 97 % of
/// the pixels away from silhouettes, and every covered pixel is lit).
#[test]
fn suzanne_with_extensions_renders_where_its_triangles_are() {
    let gpu = gpu();
    let toml = format!(
        "[camera]\nposition = [0.0, 0.5, 9.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 40.0\nwidth = 128\nheight = 64\n[probe]\npath = \"{}\"\n[render]\nbackground = false\nmsaa = 1\n[[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
        asset("probes/pisa.hdr").display(),
        asset("models/IridescenceSuzanne.glb").display()
    );
    let (session, frame) = render_toml(&gpu, "suzanne", &toml);
    assert!(frame.rgba.iter().all(|p| p.iter().all(|c| c.is_finite())));
    let mut scene = session.scene.clone();
    let meshes = ibl::scene::build_meshes(&mut scene).unwrap();
    let cam = &scene.camera;
    let covered = |x: u32, y: u32| {
        let (o, d) = camera_ray(cam, x, y);
        meshes.iter().any(|m| {
            m.indices
                .chunks_exact(3)
                .any(|t| hit_triangle(o, d, [t[0], t[1], t[2]].map(|i| m.positions[i as usize])).is_some())
        })
    };
    let (mut agree, mut total, mut hits) = (0, 0, 0);
    for y in 1..cam.height - 1 {
        for x in 1..cam.width - 1 {
            let c = covered(x, y);
            // silhouettes: a neighbour disagrees
            if covered(x + 1, y) != c || covered(x, y + 1) != c {
                continue;
            }
            let lit = luminance(rgb(frame.pixel(x, y))) > 0.0;
            total += 1;
            hits += c as usize;
            agree += (lit == c) as usize;
        }
    }
    assert!(hits > 500, "the heads cover only {hits} pixels");
    assert!(agree as f32 > 0.97 * total as f32, "coverage agrees on {agree} of {total} pixels");
}

#[test]
fn nan_and_inf_probe_texels_are_replaced_and_reported() {
    let gpu = gpu();
    let (w, h) = (64, 32);
    let mut img = ibl::probe::Image::from_fn(w, h, |_, _| [0.5, 0.5, 0.5]);
    img.data[5] = [f32::NAN, 0.5, 0.5];
    img.data[700] = [f32::INFINITY, 0.5, 0.5];
    img.data[900] = [0.5, -3.0, 0.5];
    let dir = temp_dir("nan-probe");
    let probe = dir.join("bad.exr");
    ibl::probe::write_exr_rgb_f32(&probe, w, h, &img.data).unwrap();
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 35.0\nwidth = 64\nheight = 64\n[probe]\npath = \"{}\"\n[[materials]]\nname = \"m\"\ndiffuse = [0.5, 0.5, 0.5]\nreflectivity = 0.5\n[[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"m\"\n",
        probe.display()
    );
    let (session, frame) = render_toml(&gpu, "nan-scene", &toml);
    assert!(frame.rgba.iter().all(|p| p.iter().all(|c| c.is_finite())), "NaN/Inf reached the frame");
    assert_eq!(session.probe.replaced_nan, 1);
    assert_eq!(session.probe.replaced_pos_inf, 1);
    assert_eq!(session.probe.replaced_negative, 1);
    // the library reports it to its caller (the CLI prints it, the app shows it), naming the file
    let prepared = ibl::session::Prepared::load(&write_scene("nan-scene-warn", &toml), None).unwrap();
    assert_eq!(prepared.warnings.len(), 1, "{:?}", prepared.warnings);
    assert!(prepared.warnings[0].contains("bad.exr"), "{:?}", prepared.warnings);
}

/// A glTF model's converted materials are part of the user's scene (`Prepared::source`): the
/// file written from it reads back to the same resolved scene and meshes, and an edit to a
/// converted material survives the round trip (what the app's "Save scene" relies on).
#[test]
fn a_gltf_scene_written_from_its_source_resolves_the_same() {
    let toml = format!(
        "[camera]\nposition = [0.0, 0.0, 6.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 16\nheight = 16\n\
         [probe]\ncolor = [1.0, 1.0, 1.0]\n[render]\nquality = \"auto\"\n\
         [[objects]]\nname = \"spheres\"\nshape = \"gltf\"\npath = \"{}\"\n",
        asset("models/MetalRoughSpheresNoTextures.glb").display()
    );
    let path = write_scene("gltf-source", &toml);
    let p = ibl::session::Prepared::load(&path, None).unwrap();
    assert!(p.source.materials.len() > 90, "the model's 98 materials: {}", p.source.materials.len());
    assert_eq!(p.source.materials, p.scene.materials);
    let mut edited = p.source.clone();
    edited.materials[3].diffuse = Vec3::new(0.25, 0.5, 0.75);
    let text = ibl::scene::to_toml(&edited);
    let again = ibl::session::Prepared::from_scene(&ibl::scene::parse_scene(&text, &path).unwrap(), None).unwrap();
    assert_eq!(again.scene.render, p.scene.render, "auto chooses the same");
    assert_eq!(again.meshes.len(), p.meshes.len());
    assert_eq!(again.scene.materials.len(), p.scene.materials.len());
    assert_eq!(again.scene.materials[3].diffuse, Vec3::new(0.25, 0.5, 0.75), "the edit is kept");
}

/// An object the camera cannot show is named on a warning line, not rendered away in silence:
/// a 2 cm box inside the near plane, one beyond the far plane, one beside the view, a tilted
/// card the near plane cuts in the middle of the view; a box in view and a floor passing under
/// the camera are not warned about.
#[test]
fn objects_the_camera_cannot_show_are_warned_about() {
    let boxes = [
        ("small", "translation = [0.0, 0.0, 3.97]\nscale = 0.02"),
        ("far", "translation = [0.0, 0.0, -2000.0]\nscale = 10.0"),
        ("beside", "translation = [40.0, 0.0, 0.0]"),
        ("seen", "translation = [0.0, 0.0, 0.0]"),
    ];
    let mut toml = String::from(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 16\nheight = 16\n\
         [probe]\ncolor = [1.0, 1.0, 1.0]\n[[materials]]\nname = \"chalk\"\n\
         [[objects]]\nname = \"floor\"\nshape = \"plane\"\ncenter = [0.0, -1.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nsize = 50.0\nmaterial = \"chalk\"\n\
         [[objects]]\nname = \"cut\"\nshape = \"plane\"\ncenter = [0.0, 0.0, 3.95]\nnormal = [0.0, 1.0, 1.0]\nsize = 1.0\nmaterial = \"chalk\"\n",
    );
    for (name, place) in boxes {
        toml += &format!(
            "[[objects]]\nname = \"{name}\"\nshape = \"gltf\"\npath = \"{}\"\nmaterial = \"chalk\"\n{place}\n",
            asset("models/Box.glb").display()
        );
    }
    let p = ibl::session::Prepared::load(&write_scene("framing", &toml), None).unwrap();
    let about =
        |name: &str| p.warnings.iter().filter(|w| w.contains(&format!("('{name}')"))).cloned().collect::<Vec<_>>();
    assert!(
        about("small").iter().any(|w| w.contains("nearer than the camera's near plane (near = 0.05")),
        "{:?}",
        p.warnings
    );
    assert!(about("far").iter().any(|w| w.contains("beyond the camera's far plane (far = 1000")), "{:?}", p.warnings);
    assert!(about("beside").iter().any(|w| w.contains("outside the camera's view")), "{:?}", p.warnings);
    assert!(about("cut").iter().any(|w| w.contains("cut by the camera's near plane")), "{:?}", p.warnings);
    assert!(about("seen").is_empty() && about("floor").is_empty(), "{:?}", p.warnings);
    assert_eq!(p.warnings.len(), 4, "{:?}", p.warnings);
}
