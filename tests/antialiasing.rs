//! The accuracy losses of the old defaults, one at a time, against a CPU reference a box pixel
//! filter would give: a mirror sphere under the 256×128 pisa probe, each pixel the mean of 8×8
//! stratified rays (ray–sphere hit, reflect, bilinear lookup in the source probe; the probe itself
//! where a ray misses). Figures are in docs/antialiasing.md ("Tests"); the bounds here are a few
//! times what was measured, so that a regression of any one fix fails.

mod common;
use common::*;
use glam::Vec3;
use ibl::probe::{EnvProbe, Layout};

const SIZE: u32 = 256;
const REF_SS: u32 = 8;

/// The scene a new user writes: a mirror sphere under a probe, no optional keys; `render`,
/// `probe` and `sphere` add lines to those tables.
fn scene(render: &str, probe: &str, sphere: &str) -> String {
    scene_with(render, probe, sphere, "reflectivity = 1.0")
}

/// As [`scene`] with a black sphere (no reflection): its silhouette against the probe is all
/// there is to anti-alias.
fn black_scene(render: &str) -> String {
    scene_with(render, "", "", "")
}

fn scene_with(render: &str, probe: &str, sphere: &str, material: &str) -> String {
    format!(
        r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = {SIZE}
height = {SIZE}
[probe]
path = "{}"
{probe}
[render]
{render}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
{material}
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "mirror"
{sphere}
"#,
        asset("probes/pisa.hdr").display()
    )
}

struct Reference {
    radiance: Vec<Vec3>,
    /// Fraction of each pixel's rays that hit the sphere.
    coverage: Vec<f32>,
}

/// `mirror`: the sphere reflects the probe; else it is black.
fn reference(cam: &ibl::scene::Camera, mirror: bool) -> Reference {
    let env = EnvProbe::new(Layout::LatLong, ibl::probe::load_image(&asset("probes/pisa.hdr")).unwrap()).unwrap();
    let (mut radiance, mut coverage) = (Vec::new(), Vec::new());
    for y in 0..cam.height {
        for x in 0..cam.width {
            let (mut sum, mut hits) = (Vec3::ZERO, 0);
            for j in 0..REF_SS {
                for i in 0..REF_SS {
                    let px = x as f32 + (i as f32 + 0.5) / REF_SS as f32;
                    let py = y as f32 + (j as f32 + 0.5) / REF_SS as f32;
                    let (o, d) = camera_ray_at(cam, px, py);
                    sum += match hit_sphere(o, d, Vec3::ZERO, 1.0) {
                        Some(_) if !mirror => {
                            hits += 1;
                            Vec3::ZERO
                        }
                        Some(t) => {
                            hits += 1;
                            let n = (o + t * d).normalize();
                            env.radiance(d - 2.0 * d.dot(n) * n)
                        }
                        None => env.radiance(d),
                    };
                }
            }
            radiance.push(sum / (REF_SS * REF_SS) as f32);
            coverage.push(hits as f32 / (REF_SS * REF_SS) as f32);
        }
    }
    Reference { radiance, coverage }
}

#[derive(Debug)]
struct Errors {
    /// Median relative luminance error over pixels the sphere covers at all.
    sphere_median: f32,
    sphere_mean: f32,
    /// Mean over the silhouette (partly covered pixels).
    edge_mean: f32,
    background_median: f32,
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn measure(gpu: &ibl::gpu::Gpu, name: &str, toml: &str) -> (Errors, ibl::session::Frame) {
    let (session, frame) = render_toml(gpu, name, toml);
    let mirror = session.scene.materials[0].reflectivity > 0.0;
    let r = reference(&session.scene.camera, mirror);
    let (mut sphere, mut edge, mut background) = (Vec::new(), Vec::new(), Vec::new());
    for (i, p) in frame.rgba.iter().enumerate() {
        let want = luminance(r.radiance[i]);
        // a black pixel's error is relative to the probe (its uncovered part is probe)
        let scale = if mirror { want } else { luminance(r.radiance[i]).max(0.05) };
        let e = (luminance(rgb(*p)) - want).abs() / scale.max(1e-3);
        match r.coverage[i] {
            c if c == 0.0 => background.push(e),
            c => {
                sphere.push(e);
                if c < 1.0 {
                    edge.push(e);
                }
            }
        }
    }
    let errors = Errors {
        sphere_median: median(sphere.clone()),
        sphere_mean: sphere.iter().sum::<f32>() / sphere.len() as f32,
        edge_mean: edge.iter().sum::<f32>() / edge.len() as f32,
        background_median: median(background),
    };
    eprintln!("{name}: {errors:?}");
    (errors, frame)
}

/// No optional keys: MSAA, exact spheres, four reflection taps and the probe-sized cube are on
/// by default. Measured: sphere median 0.42 %, background 0.025 % (issue bounds 1 %, 0.5 %).
#[test]
fn defaults_meet_the_issue_bounds() {
    let gpu = gpu();
    let (e, _) = measure(&gpu, "aa-defaults", &scene("", "", ""));
    assert!(e.sphere_median < 0.008, "{e:?}");
    assert!(e.background_median < 0.001, "{e:?}");
}

/// Four lookups over a mirror pixel's footprint against one trilinear lookup.
#[test]
fn reflection_taps_filter_the_curved_mirror() {
    let gpu = gpu();
    let (one, _) = measure(&gpu, "aa-taps1", &scene("reflection_taps = 1", "", ""));
    let (four, _) = measure(&gpu, "aa-taps4", &scene("reflection_taps = 4", "", ""));
    assert!(four.sphere_median < 0.6 * one.sphere_median, "4 taps {four:?} vs 1 {one:?}");
    assert!(four.sphere_mean < 0.6 * one.sphere_mean, "4 taps {four:?} vs 1 {one:?}");
}

/// The cube face picked from the probe (256 wide: 128²) against the old width/4 rule (64²).
#[test]
fn cube_size_from_the_probe_keeps_the_background() {
    let gpu = gpu();
    let (auto, _) = measure(&gpu, "aa-cube-auto", &scene("", "", ""));
    let (small, _) = measure(&gpu, "aa-cube-64", &scene("", "cube_size = 64", ""));
    assert!(auto.background_median < 0.5 * small.background_median, "auto {auto:?} vs 64² {small:?}");
}

/// MSAA 4 against one sample: the silhouette of a black sphere against the probe. (A mirror
/// sphere's silhouette barely needs it: at grazing angles it reflects what lies just behind it.)
#[test]
fn msaa_antialiases_the_silhouette() {
    let gpu = gpu();
    let (one, _) = measure(&gpu, "aa-msaa1", &black_scene("msaa = 1\nsphere_coverage = false"));
    let (four, _) = measure(&gpu, "aa-msaa4", &black_scene("msaa = 4"));
    assert!(four.edge_mean < 0.5 * one.edge_mean, "msaa 4 {four:?} vs 1 {one:?}");
}

/// Edge filtering after the fact (`edge_aa`; docs/antialiasing.md, "Edge filtering after the
/// fact") on one ray a pixel: the black sphere's silhouette comes closer to the box-filtered
/// reference, the background stays, and the pass is its CPU twin (`ibl::render::edge_aa`) applied
/// to the unfiltered frame.
#[test]
fn edge_filtering_antialiases_one_ray_a_pixel() {
    let gpu = gpu();
    let (ray, unfiltered) = measure(&gpu, "aa-edge-off", &black_scene("msaa = 1\nsphere_coverage = false"));
    let (aa, filtered) = measure(&gpu, "aa-edge-on", &black_scene("msaa = 1\nsphere_coverage = false\nedge_aa = true"));
    assert!(aa.edge_mean < 0.7 * ray.edge_mean, "filtered {aa:?} vs one ray {ray:?}");
    assert!(aa.background_median < ray.background_median * 1.2 + 1e-4, "filtered {aa:?} vs one ray {ray:?}");
    let twin = ibl::render::edge_aa::edge_aa(&unfiltered.rgba, unfiltered.width, unfiltered.height);
    let off = filtered
        .rgba
        .iter()
        .zip(&twin)
        .filter(|(g, c)| (0..3).any(|k| (g[k] - c[k]).abs() > 1e-3 * c[k].abs().max(1e-2)))
        .count();
    assert!(off * 1000 <= twin.len(), "{off} of {} pixels differ from the CPU twin", twin.len());
}

/// The silhouettes of meshes by their analytic coverage (`mesh_coverage`; docs/antialiasing.md,
/// "Silhouettes of meshes") on one sample a pixel: the black sphere drawn as a mesh (128 × 64,
/// its outline within 0.03 px of the circle) comes as close to the box-filtered reference as
/// 4× MSAA, and the background stays.
#[test]
fn mesh_silhouettes_are_drawn_by_their_coverage() {
    let gpu = gpu();
    let mesh = "exact = false\nsegments = 128\nrings = 64";
    let (ray, _) = measure(&gpu, "aa-sil-off", &scene_with("msaa = 1", "", mesh, ""));
    let (session, _) = render_toml(&gpu, "aa-sil-report", &scene_with("msaa = 1\nmesh_coverage = true", "", mesh, ""));
    assert!(session.renderer.antialiasing.mesh_coverage, "frame.json says the silhouettes are drawn by coverage");
    let (cov, _) = measure(&gpu, "aa-sil-on", &scene_with("msaa = 1\nmesh_coverage = true", "", mesh, ""));
    let (four, _) = measure(&gpu, "aa-sil-msaa4", &scene_with("msaa = 4", "", mesh, ""));
    assert!(cov.edge_mean < 0.5 * ray.edge_mean, "coverage {cov:?} vs one ray {ray:?}");
    assert!(cov.edge_mean < four.edge_mean, "coverage {cov:?} vs msaa 4 {four:?}");
    assert!(cov.background_median <= ray.background_median * 1.01 + 1e-4, "coverage {cov:?} vs one ray {ray:?}");
    // with 4× MSAA the key changes nothing
    let (_, a) = render_toml(&gpu, "aa-sil-msaa4-on", &scene_with("msaa = 4\nmesh_coverage = true", "", mesh, ""));
    let (_, b) = render_toml(&gpu, "aa-sil-msaa4-off", &scene_with("msaa = 4", "", mesh, ""));
    assert_eq!(a.rgba, b.rgba);
}

/// A box's creases (edges between two faces that both face the eye, meeting at more than
/// `CREASE_DEG`) are drawn by their coverage too: seen corner-on under one directional light
/// its three faces shade apart, and on the pixels inside its outline that one sample a pixel
/// gets more than 1 % off a 4 × 4-supersampled render, the coverage comes closer than half the
/// one-sample error.
#[test]
fn mesh_creases_are_drawn_by_their_coverage() {
    let gpu = gpu();
    let box_scene = |render: &str| {
        format!(
            r#"
[camera]
position = [2.2, 1.7, 2.9]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 30.0
width = 96
height = 96
[probe]
color = [0.0, 0.0, 0.0]
[render]
quality = "manual"
{render}
[[lights]]
kind = "directional"
direction = [-0.3, -0.55, -0.78]
color = [3.0, 3.0, 3.0]
[[objects]]
shape = "gltf"
path = "{}"
"#,
            asset("models/Box.glb").display()
        )
    };
    let (_, one) = render_toml(&gpu, "aa-crease-off", &box_scene("msaa = 1"));
    let (_, cov) = render_toml(&gpu, "aa-crease-on", &box_scene("msaa = 1\nmesh_coverage = true"));
    let (_, reference) = render_toml(&gpu, "aa-crease-ref", &box_scene("msaa = 1\nsupersample = 4"));
    let w = one.width as usize;
    let lum = |f: &ibl::session::Frame, i: usize| luminance(rgb(f.rgba[i]));
    // inside the outline: the pixel and its 8 neighbours are the box's in every render
    let inside = |i: usize| {
        let (x, y) = (i % w, i / w);
        x > 0 && y > 0 && x + 1 < w && y + 1 < one.height as usize && {
            (0..9).all(|k| {
                let j = (y + k / 3 - 1) * w + (x + k % 3 - 1);
                [&one, &cov, &reference].iter().all(|f| lum(f, j) > 1e-3)
            })
        }
    };
    let (mut before, mut after, mut n) = (0.0, 0.0, 0);
    for i in (0..one.rgba.len()).filter(|&i| inside(i)) {
        let want = lum(&reference, i);
        let e1 = (lum(&one, i) - want).abs() / want;
        if e1 > 0.01 {
            before += e1;
            after += (lum(&cov, i) - want).abs() / want;
            n += 1;
        }
    }
    eprintln!("crease pixels {n}: one sample {:.4}, coverage {:.4}", before / n as f32, after / n as f32);
    assert!(n >= 20, "the creases cross {n} pixels");
    assert!(after < 0.5 * before, "coverage {after} against one sample {before} over {n} pixels");
}

/// One sample a pixel with the sphere's analytic coverage (the default at `msaa = 1`) against
/// one ray a pixel and against 4× MSAA, on the black sphere's silhouette and on the mirror
/// sphere: the coverage does what MSAA does on the edge, and the rest of the sphere is unchanged
/// (docs/antialiasing.md, "Analytic coverage", has the figures).
#[test]
fn analytic_coverage_antialiases_exact_spheres_in_one_sample() {
    let gpu = gpu();
    let (ray, _) = measure(&gpu, "aa-cov-off", &black_scene("msaa = 1\nsphere_coverage = false"));
    let (session, _) = render_toml(&gpu, "aa-cov-report", &black_scene("msaa = 1"));
    assert!(session.renderer.antialiasing.sphere_coverage, "frame.json says the coverage is drawn");
    let (cov, _) = measure(&gpu, "aa-cov-on", &black_scene("msaa = 1"));
    let (four, _) = measure(&gpu, "aa-cov-msaa4", &black_scene("msaa = 4"));
    assert!(cov.edge_mean < 0.3 * ray.edge_mean, "coverage {cov:?} vs one ray {ray:?}");
    assert!(cov.edge_mean < four.edge_mean, "coverage {cov:?} vs msaa 4 {four:?}");
    assert!(cov.background_median <= ray.background_median * 1.01 + 1e-4, "coverage {cov:?} vs one ray {ray:?}");
    let (mirror_cov, _) = measure(&gpu, "aa-cov-mirror", &scene("msaa = 1", "", ""));
    let (mirror_four, _) = measure(&gpu, "aa-cov-mirror4", &scene("msaa = 4", "", ""));
    assert!(
        mirror_cov.sphere_mean < 1.1 * mirror_four.sphere_mean,
        "coverage {mirror_cov:?} vs msaa 4 {mirror_four:?}"
    );
    assert!((mirror_cov.sphere_median - mirror_four.sphere_median).abs() < 0.002, "{mirror_cov:?} vs {mirror_four:?}");
}

/// Supersampling filters the reflection inside the sphere too (MSAA shades once a pixel).
#[test]
fn supersampling_filters_the_reflection() {
    let gpu = gpu();
    let (one, _) = measure(&gpu, "aa-ss1", &scene("", "", ""));
    let (three, _) = measure(&gpu, "aa-ss3", &scene("supersample = 3", "", ""));
    assert!(three.sphere_median < 0.7 * one.sphere_median, "ss 3 {three:?} vs 1 {one:?}");
    assert!(three.edge_mean < 0.5 * one.edge_mean, "ss 3 {three:?} vs 1 {one:?}");
}

/// An exact sphere is the same image whatever its bounding mesh; a mesh sphere is not.
#[test]
fn exact_spheres_do_not_depend_on_tessellation() {
    let gpu = gpu();
    let (coarse, a) = measure(&gpu, "aa-exact-8", &scene("", "", "segments = 8\nrings = 4"));
    let (fine, b) = measure(&gpu, "aa-exact-256", &scene("", "", "segments = 256\nrings = 128"));
    let (mesh, _) = measure(&gpu, "aa-mesh-8", &scene("", "", "segments = 8\nrings = 4\nexact = false"));
    let max_diff = a
        .rgba
        .iter()
        .zip(&b.rgba)
        .map(|(p, q)| (luminance(rgb(*p)) - luminance(rgb(*q))).abs() / luminance(rgb(*q)).max(1e-3))
        .fold(0.0f32, f32::max);
    // only mip selection at the rare pixel whose 2x2 quad straddles a bounding-mesh edge differs
    assert!(max_diff < 0.05, "exact 8x4 vs 256x128 differ by {max_diff}");
    assert!((coarse.sphere_median - fine.sphere_median).abs() < 0.002, "{coarse:?} vs {fine:?}");
    assert!(mesh.sphere_median > 5.0 * coarse.sphere_median, "mesh 8x4 {mesh:?} vs exact {coarse:?}");
}

/// The resolve: a black sphere in front of a uniform probe of 1000. A box resolve gives each
/// silhouette pixel (1 − coverage) · 1000, as the reference; the luminance-weighted resolve
/// pulls such pixels far towards black (its bias, why it is not the default).
#[test]
fn box_resolve_is_unbiased_weighted_resolve_darkens_bright_edges() {
    let gpu = gpu();
    let toml = |resolve: &str| {
        format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = {SIZE}\nheight = {SIZE}\n\
             [probe]\ncolor = [1000.0, 1000.0, 1000.0]\n[render]\nmsaa = 4\nresolve = \"{resolve}\"\n\
             [[materials]]\nname = \"black\"\ndiffuse = [0.0, 0.0, 0.0]\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"black\"\n"
        )
    };
    let (session, boxed) = render_toml(&gpu, "aa-resolve-box", &toml("box"));
    let (_, weighted) = render_toml(&gpu, "aa-resolve-weighted", &toml("luminance-weighted"));
    let cam = &session.scene.camera;
    let (mut n, mut box_err, mut darker) = (0, 0.0f32, 0);
    for y in 0..SIZE {
        for x in 0..SIZE {
            // coverage of the 4 standard sample positions: what MSAA 4 can represent
            let covered = [(0.375, 0.125), (0.875, 0.375), (0.125, 0.625), (0.625, 0.875)]
                .iter()
                .filter(|(sx, sy)| {
                    let (o, d) = camera_ray_at(cam, x as f32 + sx, y as f32 + sy);
                    hit_sphere(o, d, Vec3::ZERO, 1.0).is_some()
                })
                .count();
            if covered == 0 || covered == 4 {
                continue;
            }
            n += 1;
            let want = 1000.0 * (4 - covered) as f32 / 4.0;
            let b = boxed.pixel(x, y)[1];
            let w = weighted.pixel(x, y)[1];
            box_err = box_err.max((b - want).abs() / want);
            if w < 0.05 * want {
                darker += 1;
            }
        }
    }
    assert!(n > 50, "{n} silhouette pixels");
    assert!(box_err < 1e-3, "box resolve off by {box_err}");
    assert!(darker == n, "weighted: {darker} of {n} edge pixels darkened");
}

/// `resolution_scale = 0.5`: the camera renders 128² and the frame is its bilinear upsample —
/// still the frame's size, blurrier than full resolution but not wrong (measured: sphere
/// median 2.4 % against 0.24 % at full size), and MSAA still applies at the smaller size.
#[test]
fn half_resolution_renders_fewer_pixels_and_upsamples() {
    let gpu = gpu();
    let (full, _) = measure(&gpu, "aa-scale1", &scene("", "", ""));
    let (half, frame) = measure(&gpu, "aa-scale05", &scene("resolution_scale = 0.5", "", ""));
    assert_eq!((frame.width, frame.height), (SIZE, SIZE));
    assert!(half.sphere_median > 1.5 * full.sphere_median, "half {half:?} vs full {full:?}");
    assert!(half.sphere_median < 0.05 && half.background_median < 0.02, "{half:?}");
    let (session, _) = render_toml(&gpu, "aa-scale05-ms1", &scene("resolution_scale = 0.5\nmsaa = 1", "", ""));
    assert!(session.renderer.antialiasing.resolve.ends_with("bilinear upsample"));
    let path = write_scene("aa-scale-ss", &scene("resolution_scale = 0.5\nsupersample = 2", "", ""));
    let e = format!("{:#}", ibl::session::Prepared::load(&path, None).err().expect("must fail"));
    assert!(e.contains("render.resolution_scale"), "{e}");
}

/// A covered edge blends with what is behind it, whatever the order of the file's objects: a
/// black sphere in front of a mirror sphere (a white sky, no background), against 4× MSAA at
/// 2 × 2 supersampling. Drawn front first with its edge blended over the empty target, the
/// front sphere's edge would be dark where the mirror lies behind it: farther off than one ray
/// a pixel.
#[test]
fn a_covered_edge_blends_with_the_sphere_behind_it() {
    let gpu = gpu();
    let toml = |render: &str| {
        format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\n\
             width = 96\nheight = 96\n[probe]\ncolor = [1.0, 1.0, 1.0]\n[render]\nbackground = false\n{render}\n\
             [[materials]]\nname = \"black\"\ndiffuse = [0.0, 0.0, 0.0]\n\
             [[materials]]\nname = \"mirror\"\ndiffuse = [0.0, 0.0, 0.0]\nreflectivity = 1.0\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [-0.3, 0.0, 0.6]\nradius = 0.5\nmaterial = \"black\"\n\
             [[objects]]\nshape = \"sphere\"\ncenter = [0.4, 0.0, -1.0]\nradius = 1.0\nmaterial = \"mirror\"\ncapture = false\n"
        )
    };
    let lum = |f: &ibl::session::Frame| f.rgba.iter().map(|p| luminance(rgb(*p))).collect::<Vec<f32>>();
    let (_, reference) = render_toml(&gpu, "aa-order-ref", &toml("msaa = 4\nsupersample = 2"));
    let (_, covered) = render_toml(&gpu, "aa-order-cov", &toml("msaa = 1"));
    let (_, ray) = render_toml(&gpu, "aa-order-ray", &toml("msaa = 1\nsphere_coverage = false"));
    let (want, cov, one) = (lum(&reference), lum(&covered), lum(&ray));
    let err = |got: &[f32]| got.iter().zip(&want).map(|(g, w)| (g - w).abs()).sum::<f32>() / want.len() as f32;
    let (e_cov, e_ray) = (err(&cov), err(&one));
    eprintln!("mean |L - L_ref|: coverage {e_cov:.5}, one ray {e_ray:.5}");
    assert!(e_cov < 0.5 * e_ray, "coverage {e_cov} vs one ray {e_ray}");
}

/// The msaa rule (docs/antialiasing.md, "Analytic coverage"): `msaa` left out is 1 where every
/// edge on screen is an exact sphere's, else 4; a file's own `msaa` stays.
#[test]
fn msaa_is_left_out_where_every_edge_is_an_exact_spheres() {
    let msaa = |name: &str, toml: &str| {
        let path = write_scene(name, toml);
        ibl::session::Prepared::load(&path, None).unwrap_or_else(|e| panic!("{name}: {e:#}")).scene.render.msaa
    };
    assert_eq!(msaa("rule-sphere", &scene("", "", "")), 1, "a mirror sphere alone");
    assert_eq!(msaa("rule-set", &scene("msaa = 4", "", "")), 4, "the file's msaa");
    // (`manual`: under `auto` the rule's 4× MSAA may become one sample with the edge filter)
    let manual = "quality = \"manual\"";
    assert_eq!(msaa("rule-off", &scene(&format!("sphere_coverage = false\n{manual}"), "", "")), 4, "coverage off");
    assert_eq!(msaa("rule-mesh", &scene(manual, "", "exact = false")), 4, "a tessellated sphere");
    // a floor: its far edge in view, or cut by the far plane, is an edge; seen from above, none
    let floor = |camera: &str, size: f32| {
        scene(manual, "", "")
            .replace("position = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]", camera)
            .replace("[[objects]]", &format!(
                "[[objects]]\nshape = \"plane\"\ncenter = [0.0, -1.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nsize = {size:?}\nmaterial = \"mirror\"\n\n[[objects]]"
            ))
    };
    let side = "position = [0.0, 0.5, 4.0]\nlook_at = [0.0, 0.0, 0.0]";
    let above = "position = [0.0, 4.0, 0.01]\nlook_at = [0.0, 0.0, 0.0]";
    assert_eq!(msaa("rule-floor-side", &floor(side, 10.0)), 1, "the floor's far edge is its coverage");
    assert_eq!(msaa("rule-floor-far", &floor(side, 10000.0)), 4, "the floor cut by the far plane");
    assert_eq!(msaa("rule-floor-above", &floor(above, 100.0)), 1, "a floor filling the view");
    let gouraud = floor(side, 10.0).replace("reflectivity = 1.0", "reflectivity = 1.0\nshading = \"gouraud\"");
    assert_eq!(msaa("rule-floor-gouraud", &gouraud), 4, "a Gouraud-shaded floor's edge");
}

/// A plane's border at one sample a pixel with its analytic coverage, against one ray a pixel
/// and 4× MSAA: a black square seen at an angle in front of the probe, the reference the same
/// frame at 4× MSAA and 4 × 4 supersampling (64 samples a pixel). The pixels compared are those
/// where one ray a pixel and the reference differ (the border's).
#[test]
fn a_planes_border_is_drawn_by_its_coverage() {
    let gpu = gpu();
    let toml = |render: &str| {
        format!(
            "[camera]\nposition = [0.3, 1.2, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 128\nheight = 96\n\
             [probe]\npath = \"{}\"\n[render]\n{render}\n\
             [[materials]]\nname = \"black\"\ndiffuse = [0.0, 0.0, 0.0]\n\
             [[objects]]\nshape = \"plane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 0.97, 0.243]\nsize = 2.0\nmaterial = \"black\"\n",
            asset("probes/pisa.hdr").display()
        )
    };
    let lum = |f: &ibl::session::Frame| f.rgba.iter().map(|p| luminance(rgb(*p))).collect::<Vec<f32>>();
    let (_, reference) = render_toml(&gpu, "aa-plane-ref", &toml("msaa = 4\nsupersample = 4"));
    let (session, covered) = render_toml(&gpu, "aa-plane-cov", &toml("msaa = 1"));
    let (_, ray) = render_toml(&gpu, "aa-plane-ray", &toml("msaa = 1\nsphere_coverage = false"));
    let (_, four) = render_toml(&gpu, "aa-plane-msaa4", &toml("msaa = 4"));
    assert_eq!(session.scene.render.msaa, 1);
    let (want, cov, one, four) = (lum(&reference), lum(&covered), lum(&ray), lum(&four));
    let border: Vec<usize> = (0..want.len()).filter(|&i| (one[i] - want[i]).abs() > 0.02 * want[i].max(0.05)).collect();
    assert!(border.len() > 100, "{} border pixels", border.len());
    let err = |got: &[f32]| {
        border.iter().map(|&i| (got[i] - want[i]).abs() / want[i].max(0.05)).sum::<f32>() / border.len() as f32
    };
    let (e_cov, e_ray, e_four) = (err(&cov), err(&one), err(&four));
    eprintln!(
        "border mean relative error: coverage {e_cov:.4}, one ray {e_ray:.4}, 4x MSAA {e_four:.4} ({} px)",
        border.len()
    );
    assert!(e_cov < 0.4 * e_ray, "coverage {e_cov} vs one ray {e_ray}");
    assert!(e_cov < 1.2 * e_four, "coverage {e_cov} vs 4x MSAA {e_four}");
}
