//! White furnace: under a uniform environment of radiance L, a Lambertian sphere of albedo ρ
//! shows ρ·L (SH irradiance E = πL, shaded as ρE/π) and a perfect mirror shows L, everywhere.

mod common;
use common::*;

fn furnace_scene(material: &str) -> String {
    format!(
        r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 128
height = 128
[probe]
color = [0.5, 1.0, 2.0]
[render]
# one sample a pixel: these tests check each pixel's shading, and MSAA averages edge pixels
msaa = 1
# one ray a pixel: every pixel is the sphere or the empty background, as the closed form
sphere_coverage = false
background = false
[[materials]]
{material}
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "m"
"#
    )
}

fn sphere_pixels(frame: &ibl::session::Frame) -> Vec<glam::Vec3> {
    frame.rgba.iter().map(|&p| rgb(p)).filter(|c| c.max_element() > 0.0).collect()
}

#[test]
fn lambertian_sphere_shows_albedo_times_radiance() {
    let gpu = gpu();
    let (_, frame) = render_toml(
        &gpu,
        "furnace-lambert",
        &furnace_scene(
            r#"name = "m"
diffuse = [0.6, 0.3, 0.9]
lighting = "lambert""#,
        ),
    );
    let px = sphere_pixels(&frame);
    assert!(px.len() > 5000, "sphere covers {} pixels", px.len());
    let expected = glam::Vec3::new(0.6 * 0.5, 0.3 * 1.0, 0.9 * 2.0);
    for c in px {
        let rel = ((c - expected) / expected).abs().max_element();
        assert!(rel < 0.005, "pixel {c} vs ρL = {expected}: {:.3}% off", rel * 100.0);
    }
}

#[test]
fn mirror_sphere_shows_the_radiance() {
    let gpu = gpu();
    let (_, frame) = render_toml(
        &gpu,
        "furnace-mirror",
        &furnace_scene(
            r#"name = "m"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0"#,
        ),
    );
    let px = sphere_pixels(&frame);
    assert!(px.len() > 5000);
    let expected = glam::Vec3::new(0.5, 1.0, 2.0);
    for c in px {
        let rel = ((c - expected) / expected).abs().max_element();
        assert!(rel < 0.005, "pixel {c} vs L = {expected}");
    }
}
