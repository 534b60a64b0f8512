//! SH projection on the GPU: known functions against their analytic coefficients, and a real
//! probe against a CPU brute-force projection and cosine integral over its texels.

mod common;
use common::*;
use glam::{Vec2, Vec3};
use ibl::probe::{layout, Image};
use std::f64::consts::PI;

fn sh9(d: Vec3) -> [f64; 9] {
    let (x, y, z) = (d.x as f64, d.y as f64, d.z as f64);
    [
        0.282095,
        0.488603 * y,
        0.488603 * z,
        0.488603 * x,
        1.092548 * x * y,
        1.092548 * y * z,
        0.315392 * (3.0 * z * z - 1.0),
        1.092548 * x * z,
        0.546274 * (x * x - y * y),
    ]
}

/// Write a lat-long probe of radiance f(d) as a float EXR and return the GPU's SH of it.
fn gpu_sh_of(name: &str, w: u32, f: impl Fn(Vec3) -> [f32; 3]) -> [[f32; 3]; 9] {
    let img = Image::from_fn(w, w / 2, |i, j| {
        f(layout::latlong_dir(Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / (w / 2) as f32)))
    });
    let dir = temp_dir(name);
    let probe = dir.join("probe.exr");
    ibl::probe::write_exr_rgb_f32(&probe, img.width, img.height, &img.data).unwrap();
    let scene = write_scene(name, &format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 35.0\nwidth = 8\nheight = 8\n[probe]\npath = \"{}\"\ncube_size = 128\n",
        probe.display()
    ));
    let gpu = gpu();
    let session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    session.renderer.environment.read_sh(&gpu).unwrap()
}

#[test]
fn constant_radiance_projects_to_l00_only() {
    let sh = gpu_sh_of("sh-const", 256, |_| [1.0, 2.0, 0.5]);
    let l00 = 0.282095 * 4.0 * PI; // ∫ Y00 dω
    for (c, scale) in [1.0, 2.0, 0.5].iter().enumerate() {
        assert!((sh[0][c] as f64 - l00 * scale).abs() < 1e-3, "L00[{c}] = {} vs {}", sh[0][c], l00 * scale);
        for (k, coeff) in sh.iter().enumerate().skip(1) {
            assert!(coeff[c].abs() < 1e-3, "L[{k}][{c}] = {} should vanish", coeff[c]);
        }
    }
}

#[test]
fn linear_lobe_projects_to_l00_and_l1() {
    // f(d) = 1 + 0.5 x (red), 1 + 0.5 y (green), 1 + 0.5 z (blue): non-negative, band-limited to l = 1.
    let sh = gpu_sh_of("sh-linear", 256, |d| [1.0 + 0.5 * d.x, 1.0 + 0.5 * d.y, 1.0 + 0.5 * d.z]);
    let l00 = 0.282095 * 4.0 * PI;
    let l1 = 0.5 * 0.488603 * 4.0 * PI / 3.0; // ∫ 0.5 x · 0.488603 x dω
                                              // expected[k][channel]: red carries x → L11 (k = 3), green y → L1-1 (k = 1), blue z → L10 (k = 2)
    let mut expected = [[0.0f64; 3]; 9];
    expected[0] = [l00; 3];
    expected[3][0] = l1;
    expected[1][1] = l1;
    expected[2][2] = l1;
    for k in 0..9 {
        for c in 0..3 {
            assert!(
                (sh[k][c] as f64 - expected[k][c]).abs() < 1e-3,
                "L[{k}][{c}] = {} vs {}",
                sh[k][c],
                expected[k][c]
            );
        }
    }
}

#[test]
fn real_probe_sh_and_irradiance_match_cpu_brute_force() {
    let path = asset("probes/pisa.hdr");
    let img = ibl::probe::load_image(&path).unwrap();
    let scene = write_scene("sh-pisa", &format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 35.0\nwidth = 8\nheight = 8\n[probe]\npath = \"{}\"\n",
        path.display()
    ));
    let gpu = gpu();
    let session = ibl::session::Session::load(&gpu, &scene, None).unwrap();
    let sh = session.renderer.environment.read_sh(&gpu).unwrap();

    // CPU: every lat-long texel with its exact solid angle Δφ (cos θ0 − cos θ1).
    let (w, h) = (img.width, img.height);
    let mut texels = Vec::new();
    for j in 0..h {
        let (t0, t1) = (PI * j as f64 / h as f64, PI * (j + 1) as f64 / h as f64);
        let omega = 2.0 * PI / w as f64 * (t0.cos() - t1.cos());
        for i in 0..w {
            let d = layout::latlong_dir(Vec2::new((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32));
            texels.push((d, img.texel(i, j), omega));
        }
    }
    let mut cpu = [[0.0f64; 3]; 9];
    for (d, l, omega) in &texels {
        let y = sh9(*d);
        for k in 0..9 {
            for c in 0..3 {
                cpu[k][c] += l[c] as f64 * y[k] * omega;
            }
        }
    }
    for k in 0..9 {
        for c in 0..3 {
            let err = (sh[k][c] as f64 - cpu[k][c]).abs() / cpu[0][c];
            assert!(err < 0.01, "L[{k}][{c}]: GPU {} vs CPU {} ({:.2}% of L00)", sh[k][c], cpu[k][c], err * 100.0);
        }
    }

    // SH irradiance vs the brute-force cosine integral E(n) = Σ L max(0, n·ω) dω, over 200
    // well-spread normals. Order-2 SH is an approximation (R&H 2001 quote a few % on average):
    // the metric is |E_sh − E| normalised by the mean E over the normals, mean and max.
    let a = [PI, 2.0 * PI / 3.0, 2.0 * PI / 3.0, 2.0 * PI / 3.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0];
    let normals: Vec<Vec3> = (0..200)
        .map(|i| {
            // Fibonacci sphere
            let z = 1.0 - 2.0 * (i as f32 + 0.5) / 200.0;
            let phi = i as f32 * 2.399_963;
            let r = (1.0 - z * z).sqrt();
            Vec3::new(r * phi.cos(), z, r * phi.sin())
        })
        .collect();
    for c in 0..3 {
        let pairs: Vec<(f64, f64)> = normals
            .iter()
            .map(|n| {
                let y = sh9(*n);
                let e_sh: f64 = (0..9).map(|k| a[k] * sh[k][c] as f64 * y[k]).sum();
                let e_cpu_sh: f64 = (0..9).map(|k| a[k] * cpu[k][c] * y[k]).sum();
                let e_bf: f64 = texels.iter().map(|(d, l, o)| l[c] as f64 * (n.dot(*d) as f64).max(0.0) * o).sum();
                // the GPU's SH irradiance equals the CPU's SH irradiance (same truncation)
                assert!(
                    (e_sh - e_cpu_sh).abs() < 0.005 * e_bf.max(1e-3),
                    "n = {n}: GPU SH {e_sh} vs CPU SH {e_cpu_sh}"
                );
                (e_sh, e_bf)
            })
            .collect();
        let mean_e = pairs.iter().map(|p| p.1).sum::<f64>() / pairs.len() as f64;
        let errs: Vec<f64> = pairs.iter().map(|(s, b)| (s - b).abs() / mean_e).collect();
        let mean_err = errs.iter().sum::<f64>() / errs.len() as f64;
        let max_err = errs.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "pisa channel {c}: SH-2 irradiance error / mean E: mean {:.2}%, max {:.2}%",
            mean_err * 100.0,
            max_err * 100.0
        );
        assert!(mean_err < 0.03, "channel {c}: mean error {:.2}% of mean irradiance", mean_err * 100.0);
        assert!(max_err < 0.08, "channel {c}: max error {:.2}% of mean irradiance", max_err * 100.0);
    }
}

/// `Session::upload_cached` reuses the environment only for what would build the same one:
/// another anti-aliasing setting of the same probe shares it and renders as a fresh upload
/// does; another intensity, or a rewritten probe file under the same name, builds its own.
#[test]
fn an_environment_is_reused_only_for_the_same_probe_and_settings() {
    use ibl::session::{EnvironmentCache, Prepared, Session};
    use std::sync::Arc;
    let gpu = gpu();
    let dir = temp_dir("env-cache");
    let probe = dir.join("probe.hdr");
    std::fs::copy(asset("probes/pisa.hdr"), &probe).unwrap();
    let scene = write_scene(
        "env-cache",
        &format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 32\nheight = 32\n\
             [probe]\npath = {:?}\n[[materials]]\nname = \"m\"\ndiffuse = [0.5, 0.5, 0.5]\nreflectivity = 0.5\n\
             [[objects]]\nshape = \"sphere\"\nradius = 1.0\nmaterial = \"m\"\n",
            probe.display().to_string()
        ),
    );
    let upload = |sets: &[&str], cache: Option<&mut EnvironmentCache>| {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let prepared = Prepared::load_with(&scene, None, &sets).unwrap();
        Session::upload_cached(&gpu, prepared, false, cache).unwrap()
    };
    let mut cache = EnvironmentCache::default();
    let first = upload(&["render.msaa=4"], Some(&mut cache));
    let mut shared = upload(&["render.msaa=1"], Some(&mut cache));
    assert!(Arc::ptr_eq(&first.renderer.environment, &shared.renderer.environment));
    let mut fresh = upload(&["render.msaa=1"], None);
    assert!(!Arc::ptr_eq(&fresh.renderer.environment, &shared.renderer.environment));
    let (a, b) = (shared.render(&gpu).unwrap().0, fresh.render(&gpu).unwrap().0);
    assert_eq!(a.rgba, b.rgba, "a shared environment renders as a fresh one");
    let brighter = upload(&["render.msaa=1", "probe.intensity=2.0"], Some(&mut cache));
    assert!(!Arc::ptr_eq(&brighter.renderer.environment, &shared.renderer.environment));
    // the same name, other texels: the file was rewritten between the uploads
    let again = upload(&["render.msaa=1", "probe.intensity=2.0"], Some(&mut cache));
    assert!(Arc::ptr_eq(&again.renderer.environment, &brighter.renderer.environment));
    std::fs::copy(asset("probes/grace.hdr"), &probe).unwrap();
    let rewritten = upload(&["render.msaa=1", "probe.intensity=2.0"], Some(&mut cache));
    assert!(!Arc::ptr_eq(&rewritten.renderer.environment, &again.renderer.environment));
}

/// A device compiles a scene's shader modules and pipelines once (src/gpu/cache.rs): a second
/// upload of the same scene adds nothing to the device's cache and draws the same bits, another
/// sample count adds only its own pipelines, and a second device keeps a cache of its own whose
/// renderer draws as the first device's.
#[test]
fn a_device_compiles_a_scenes_pipelines_once() {
    use ibl::gpu::cache;
    use ibl::session::{Prepared, Session};
    let gpu = gpu();
    // pbr spheres that see each other: the forward, capture, GGX, DFG and post pipelines
    let scene = asset("frontier/pbr_pair.toml");
    let upload = |gpu: &ibl::gpu::Gpu, msaa: u32| {
        let prepared = Prepared::load_with(&scene, Some((48, 32)), &[format!("render.msaa={msaa}")]).unwrap();
        Session::upload(gpu, prepared).unwrap()
    };
    assert_eq!(cache::len(&gpu), 0);
    let first = upload(&gpu, 4).render(&gpu).unwrap().0;
    let n = cache::len(&gpu);
    assert!(n > 20, "the scene's modules, layouts and pipelines are kept: {n}");
    let again = upload(&gpu, 4).render(&gpu).unwrap().0;
    assert_eq!(cache::len(&gpu), n, "the second upload compiled something");
    assert_eq!(first.rgba, again.rgba);
    upload(&gpu, 1).render(&gpu).unwrap();
    let with_one_sample = cache::len(&gpu);
    assert!(with_one_sample > n && with_one_sample < 2 * n, "{n} then {with_one_sample}");
    let other = self::gpu();
    assert_eq!(cache::len(&other), 0);
    let elsewhere = upload(&other, 4).render(&other).unwrap().0;
    assert_eq!(cache::len(&other), n);
    assert_eq!(cache::len(&gpu), with_one_sample);
    assert_eq!(first.rgba, elsewhere.rgba, "cached pipelines draw as a fresh device's");
}
