//! A mirror sphere's pixels against a CPU reflect-and-lookup of the probe (bilinear in the
//! probe's own layout), for a lat-long and an angular probe, including rotation and intensity.

mod common;
use common::*;
use glam::{Quat, Vec3};
use ibl::probe::{EnvProbe, Layout};

/// `bounds`: the largest median and p90 relative luminance errors allowed (a few times what was
/// measured: lat-long 0.04 % / 0.7 %, angular 1.0 % / 4.4 %, the angular map's own resampling).
fn check(name: &str, probe: &std::path::Path, layout: Layout, rotation: f32, intensity: f32, bounds: (f32, f32)) {
    let scene = write_scene(
        name,
        &format!(
            r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 768
height = 768
[probe]
path = "{}"
layout = "{}"
rotation_y_deg = {rotation}
intensity = {intensity}
cube_size = 512
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
segments = 256
rings = 128
material = "mirror"
capture = false  # the static probe's environment mapping (captures are tested in dynamic.rs)
"#,
            probe.display(),
            layout.name()
        ),
    );
    let gpu = gpu();
    let (session, frame) = render(&gpu, &scene);
    let img = ibl::probe::load_image(probe).unwrap();
    let env = EnvProbe::new(layout, img).unwrap();
    let cam = &session.scene.camera;
    let unrotate = Quat::from_rotation_y(-rotation.to_radians());
    let mut rel = Vec::new();
    for y in (0..frame.height).step_by(21) {
        for x in (0..frame.width).step_by(21) {
            let (o, d) = camera_ray(cam, x, y);
            let Some(t) = hit_sphere(o, d, Vec3::ZERO, 1.0) else {
                continue;
            };
            let n = o + t * d;
            if n.dot(-d) < 0.4 {
                continue; // near the silhouette one pixel spans a wide range of reflections
            }
            let r = d - 2.0 * d.dot(n) * n;
            let expected = env.radiance(unrotate * r) * intensity;
            let got = rgb(frame.pixel(x, y));
            rel.push((luminance(got) - luminance(expected)).abs() / (luminance(expected) + 1e-3));
        }
    }
    assert!(rel.len() > 300, "only {} pixels", rel.len());
    rel.sort_by(|a, b| a.total_cmp(b));
    let median = rel[rel.len() / 2];
    let p90 = rel[rel.len() * 9 / 10];
    eprintln!("{name}: {} pixels, median rel. error {median:.4}, p90 {p90:.4}", rel.len());
    // The GPU resamples the probe into a cube and filters with mips (hardware LOD), the CPU
    // looks up the source directly: they agree closely but not bit for bit.
    assert!(median < bounds.0, "{name}: median relative error {median}");
    assert!(p90 < bounds.1, "{name}: p90 relative error {p90}");
}

#[test]
fn mirror_sphere_matches_cpu_lookup_latlong() {
    check("mirror-ll", &asset("probes/pisa.hdr"), Layout::LatLong, 0.0, 1.0, (0.002, 0.02));
}

#[test]
fn mirror_sphere_matches_cpu_lookup_latlong_rotated_and_scaled() {
    check("mirror-ll-rot", &asset("probes/pisa.hdr"), Layout::LatLong, 40.0, 2.5, (0.002, 0.02));
}

#[test]
fn mirror_sphere_matches_cpu_lookup_angular() {
    check("mirror-ang", &asset("probes/rnl_probe.hdr"), Layout::Angular, 0.0, 1.0, (0.025, 0.1));
}
