//! Lights and shading modes against a CPU evaluation of eq. 5-8 (tests/common::shade_direct).
//! No probe and no diffuse IBL, so each pixel is exactly ambient + Σ lights.

mod common;
use common::*;
use glam::Vec3;
use std::collections::HashMap;

fn scene(lighting: &str, shading: &str, segments: u32, rings: u32) -> String {
    format!(
        r#"
[camera]
position = [0.5, 0.8, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 160
height = 128
[ambient]
color = [0.2, 0.2, 0.2]
[render]
# one sample a pixel: these tests check each pixel's shading, and MSAA averages edge pixels
msaa = 1
diffuse = "none"
background = false
[[materials]]
name = "m"
ambient = [0.1, 0.2, 0.3]
diffuse = [0.7, 0.5, 0.3]
specular = [0.6, 0.6, 0.6]
shininess = 20.0
lighting = "{lighting}"
shading = "{shading}"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
segments = {segments}
rings = {rings}
material = "m"
[[lights]]
kind = "point"
position = [3.0, 3.0, 3.0]
color = [1.0, 0.9, 0.8]
[[lights]]
kind = "directional"
direction = [1.0, -0.2, -0.5]
color = [0.3, 0.3, 0.5]
"#
    )
}

/// Per-pixel Phong shading matches the CPU model at the analytic sphere hit point (the mesh is
/// finely tessellated, so the interpolated normal is within ~1e-3 rad of the true one).
fn check_per_pixel(lighting: &str) {
    let gpu = gpu();
    let (session, frame) = render_toml(&gpu, &format!("lighting-{lighting}"), &scene(lighting, "phong", 256, 128));
    let s = &session.scene;
    let m = &s.materials[0];
    let mut checked = 0;
    let mut worst = 0.0f32;
    for y in (0..frame.height).step_by(5) {
        for x in (0..frame.width).step_by(5) {
            let (o, d) = camera_ray(&s.camera, x, y);
            let Some(t) = hit_sphere(o, d, Vec3::ZERO, 1.0) else {
                continue;
            };
            let p = o + t * d;
            if p.dot(-d) < 0.3 {
                continue; // keep off the silhouette, where the tessellation decides coverage
            }
            let expected = shade_direct(s, m, p, p);
            let got = rgb(frame.pixel(x, y));
            let err = ((got - expected).abs() / (expected.abs() + Vec3::splat(0.02))).max_element();
            worst = worst.max(err);
            checked += 1;
        }
    }
    assert!(checked > 150, "only {checked} pixels checked");
    assert!(worst < 0.02, "{lighting}: worst relative error {worst}");
}

#[test]
fn phong_pixels_match_eq_5_8() {
    check_per_pixel("phong");
}

#[test]
fn blinn_phong_pixels_match_eq_5_5() {
    check_per_pixel("blinn-phong");
}

/// For every pixel centre, the mesh triangle it sees and the barycentrics there (CPU ray cast).
fn triangle_at_pixels(session: &ibl::session::Session, mesh: &ibl::scene::Mesh) -> Vec<(u32, u32, usize, [f32; 3])> {
    let cam = &session.scene.camera;
    let mut out = Vec::new();
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (o, d) = camera_ray(cam, x, y);
            let mut best: Option<(f32, usize, [f32; 3])> = None;
            for (k, tri) in mesh.indices.chunks_exact(3).enumerate() {
                let v = [0, 1, 2].map(|i| mesh.positions[tri[i] as usize]);
                if let Some((t, b1, b2)) = hit_triangle(o, d, v) {
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, k, [1.0 - b1 - b2, b1, b2]));
                    }
                }
            }
            if let Some((_, k, b)) = best {
                // interior pixels only: the rasteriser and the ray cast may disagree on edges
                if b.iter().all(|&w| w > 0.08) {
                    out.push((x, y, k, b));
                }
            }
        }
    }
    out
}

fn coarse_mesh(session: &ibl::session::Session) -> ibl::scene::Mesh {
    let mut scene = ibl::scene::load_scene(&session.scene.source_path).unwrap();
    ibl::scene::build_meshes(&mut scene).unwrap().remove(0)
}

#[test]
fn flat_shading_is_constant_per_triangle_and_lit_at_the_centroid() {
    let gpu = gpu();
    let (session, frame) = render_toml(&gpu, "flat", &scene("phong", "flat", 10, 6));
    let mesh = coarse_mesh(&session);
    let s = &session.scene;
    let mut per_tri: HashMap<usize, Vec<Vec3>> = HashMap::new();
    for (x, y, k, _) in triangle_at_pixels(&session, &mesh) {
        per_tri.entry(k).or_default().push(rgb(frame.pixel(x, y)));
    }
    let big: Vec<_> = per_tri.iter().filter(|(_, v)| v.len() >= 5).collect();
    assert!(big.len() > 20, "only {} triangles cover enough pixels", big.len());
    for (&k, colors) in big {
        let first = colors[0];
        for c in colors {
            assert!((*c - first).abs().max_element() < 1e-5, "triangle {k}: {c} != {first}");
        }
        let tri = &mesh.indices[3 * k..3 * k + 3];
        let v = [0, 1, 2].map(|i| mesh.positions[tri[i] as usize]);
        let mut n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        if n.dot(v[0]) < 0.0 {
            n = -n;
        }
        let expected = shade_direct(s, &s.materials[0], (v[0] + v[1] + v[2]) / 3.0, n);
        let err = ((first - expected).abs() / (expected + Vec3::splat(0.01))).max_element();
        assert!(err < 0.01, "triangle {k}: {first} vs CPU {expected}");
    }
}

#[test]
fn gouraud_interpolates_vertex_colours() {
    let gpu = gpu();
    let (session, frame) = render_toml(&gpu, "gouraud", &scene("phong", "gouraud", 10, 6));
    let mesh = coarse_mesh(&session);
    let s = &session.scene;
    let m = &s.materials[0];
    let hits = triangle_at_pixels(&session, &mesh);
    assert!(hits.len() > 2000);
    let mut worst = 0.0f32;
    let mut varies = false;
    for (x, y, k, b) in hits {
        let tri = &mesh.indices[3 * k..3 * k + 3];
        let vc = [0, 1, 2].map(|i| shade_direct(s, m, mesh.positions[tri[i] as usize], mesh.normals[tri[i] as usize]));
        let expected = vc[0] * b[0] + vc[1] * b[1] + vc[2] * b[2];
        varies |= (vc[0] - vc[1]).abs().max_element() > 0.01;
        let got = rgb(frame.pixel(x, y));
        worst = worst.max(((got - expected).abs() / (expected + Vec3::splat(0.02))).max_element());
    }
    assert!(varies, "vertex colours should differ across a triangle");
    assert!(worst < 0.01, "worst relative error {worst}");
}
