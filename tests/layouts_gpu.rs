//! The WGSL layout→cube conversion against the Rust conventions (src/probe/layout.rs): for every
//! layout, a synthetic probe painted with a known smooth function of direction through the Rust
//! inverse mapping must come back from the GPU cube as that function. A mirrored or rotated
//! face in either implementation fails this. Then the two real same-scene probe pairs.

mod common;
use common::*;
use glam::{Vec2, Vec3};
use ibl::probe::{layout, Image};

/// Three different smooth functions of direction, one per channel, so swapped axes show.
fn paint(d: Vec3) -> [f32; 3] {
    [1.0 + 0.6 * d.x + 0.1 * d.y, 1.0 + 0.5 * d.y - 0.1 * d.z, 1.0 - 0.5 * d.z + 0.2 * d.x]
}

fn centre(i: u32, j: u32, w: u32, h: u32) -> Vec2 {
    Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32)
}

/// Convert `files` on the GPU (cube of 32²) and return the worst relative error against paint()
/// over the cube texels whose direction passes `keep`.
fn worst_error(name: &str, probe_toml: &str, keep: impl Fn(Vec3) -> bool) -> f32 {
    let scene = write_scene(name, &format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 35.0\nwidth = 8\nheight = 8\n[probe]\n{probe_toml}\ncube_size = 32\n"
    ));
    let gpu = gpu();
    let session = ibl::session::Session::load(&gpu, &scene, None).unwrap_or_else(|e| panic!("{e:#}"));
    let texels = session.renderer.environment.read_cube_level(&gpu, 0).unwrap();
    let n = 32;
    let mut worst = 0.0f32;
    for face in 0..6u32 {
        for j in 0..n {
            for i in 0..n {
                let d = layout::cube_dir(face, centre(i, j, n, n)).normalize();
                let got = texels[((face * n + j) * n + i) as usize];
                // finite everywhere, singular directions (angular and sphere-map rims) included
                assert!(got.iter().all(|c| c.is_finite()), "{name}: face {face} texel ({i}, {j}) is {got:?}");
                if !keep(d) {
                    continue;
                }
                let want = paint(d);
                for c in 0..3 {
                    worst = worst.max((got[c] - want[c]).abs() / want[c]);
                }
            }
        }
    }
    worst
}

fn save(name: &str, img: &Image) -> std::path::PathBuf {
    let path = temp_dir(name).join(format!("{name}.exr"));
    ibl::probe::write_exr_rgb_f32(&path, img.width, img.height, &img.data).unwrap();
    path
}

fn or_black(d: Option<Vec3>) -> [f32; 3] {
    d.map(|d| paint(d.normalize())).unwrap_or([0.0; 3])
}

#[test]
fn latlong_converts_exactly() {
    let (w, h) = (256, 128);
    let img = Image::from_fn(w, h, |i, j| paint(layout::latlong_dir(centre(i, j, w, h))));
    let p = save("ll", &img);
    let e = worst_error("ll", &format!("path = \"{}\"\nlayout = \"latlong\"", p.display()), |_| true);
    assert!(e < 0.01, "lat-long: worst relative error {e}");
}

#[test]
fn angular_converts_exactly_away_from_the_rim() {
    let n = 256;
    let img = Image::from_fn(n, n, |i, j| {
        let uv = centre(i, j, n, n);
        or_black(layout::angular_dir(uv))
    });
    let p = save("ang", &img);
    // +Z is the rim (the whole circle): bilinear taps there reach outside the disc.
    let e = worst_error("ang", &format!("path = \"{}\"\nlayout = \"angular\"", p.display()), |d| d.z < 0.9);
    assert!(e < 0.02, "angular: worst relative error {e}");
}

#[test]
fn sphere_map_converts_exactly_away_from_the_rim() {
    let n = 256;
    let img = Image::from_fn(n, n, |i, j| or_black(layout::sphere_dir(centre(i, j, n, n))));
    let p = save("sph", &img);
    // the sphere map squeezes the back hemisphere into a thin ring: check up to 120° from −Z
    let e = worst_error("sph", &format!("path = \"{}\"\nlayout = \"sphere\"", p.display()), |d| d.z < 0.5);
    assert!(e < 0.02, "sphere map: worst relative error {e}");
}

#[test]
fn crosses_convert_exactly() {
    let f = 64;
    let v =
        Image::from_fn(3 * f, 4 * f, |i, j| or_black(layout::vcross_dir(Vec2::new(i as f32 + 0.5, j as f32 + 0.5), f)));
    let p = save("vcross", &v);
    let e = worst_error("vcross", &format!("path = \"{}\"\nlayout = \"vcross\"", p.display()), |_| true);
    assert!(e < 0.02, "vertical cross: worst relative error {e}");
    let h =
        Image::from_fn(4 * f, 3 * f, |i, j| or_black(layout::hcross_dir(Vec2::new(i as f32 + 0.5, j as f32 + 0.5), f)));
    let p = save("hcross", &h);
    let e = worst_error("hcross", &format!("path = \"{}\"\nlayout = \"hcross\"", p.display()), |_| true);
    assert!(e < 0.02, "horizontal cross: worst relative error {e}");
}

#[test]
fn openexr_strip_converts_exactly() {
    let f = 64;
    let img = Image::from_fn(f, 6 * f, |i, j| paint(layout::strip_dir(Vec2::new(i as f32, j as f32), f).normalize()));
    let p = save("strip", &img);
    let e = worst_error("strip", &format!("path = \"{}\"\nlayout = \"strip\"", p.display()), |_| true);
    assert!(e < 0.02, "strip: worst relative error {e}");
}

#[test]
fn six_face_files_convert_exactly() {
    let f = 64;
    let dir = temp_dir("faces");
    let mut names = Vec::new();
    for (face, tag) in ["px", "nx", "py", "ny", "pz", "nz"].iter().enumerate() {
        let img = Image::from_fn(f, f, |i, j| paint(layout::cube_dir(face as u32, centre(i, j, f, f)).normalize()));
        let p = dir.join(format!("{tag}.exr"));
        ibl::probe::write_exr_rgb_f32(&p, f, f, &img.data).unwrap();
        names.push(format!("\"{}\"", p.display()));
    }
    let e = worst_error("faces", &format!("faces = [{}]\nlayout = \"faces\"", names.join(", ")), |_| true);
    assert!(e < 0.02, "six faces: worst relative error {e}");
}

/// Log-luminance correlation of two GPU cubes (level with 32² faces).
fn cube_log_lum(probe_toml: &str, name: &str) -> Vec<f32> {
    let scene = write_scene(name, &format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 35.0\nwidth = 8\nheight = 8\n[probe]\n{probe_toml}\ncube_size = 128\n"
    ));
    let gpu = gpu();
    let session = ibl::session::Session::load(&gpu, &scene, None).unwrap_or_else(|e| panic!("{e:#}"));
    let texels = session.renderer.environment.read_cube_level(&gpu, 2).unwrap();
    texels.iter().map(|p| (luminance(rgb(*p)) + 1e-4).ln()).collect()
}

fn correlation(a: &[f32], b: &[f32]) -> f32 {
    let n = a.len() as f32;
    let (ma, mb) = (a.iter().sum::<f32>() / n, b.iter().sum::<f32>() / n);
    let cov: f32 = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb)).sum();
    let va: f32 = a.iter().map(|x| (x - ma).powi(2)).sum();
    let vb: f32 = b.iter().map(|y| (y - mb).powi(2)).sum();
    cov / (va * vb).sqrt()
}

#[test]
fn stage_cube_strip_agrees_with_stage_latlong() {
    let a = cube_log_lum(&format!("path = \"{}\"", asset("probes/StageEnvCube.exr").display()), "stage-cube");
    let b = cube_log_lum(&format!("path = \"{}\"", asset("probes/StageEnvLatLong.exr").display()), "stage-ll");
    let r = correlation(&a, &b);
    assert!(r > 0.95, "StageEnvCube vs StageEnvLatLong: log-luminance correlation {r}");
    // control: the same comparison against a rotated lat-long must be clearly worse
    let c = cube_log_lum(
        &format!("path = \"{}\"\nrotation_y_deg = 90.0", asset("probes/StageEnvLatLong.exr").display()),
        "stage-ll-rot",
    );
    assert!(correlation(&a, &c) < r - 0.2, "control should disagree");
}

#[test]
fn rnl_angular_agrees_with_rnl_cross() {
    let a = cube_log_lum(
        &format!("path = \"{}\"\nlayout = \"angular\"", asset("probes/rnl_probe.hdr").display()),
        "rnl-ang",
    );
    let b = cube_log_lum(&format!("path = \"{}\"", asset("probes/rnl_cross.hdr").display()), "rnl-cross");
    let r = correlation(&a, &b);
    assert!(r > 0.95, "rnl_probe vs rnl_cross: log-luminance correlation {r}");
}
