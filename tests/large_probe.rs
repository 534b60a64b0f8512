//! Large probes (docs/stability.md, "Large probes"): an 8192×4096 lat-long is box-reduced while
//! it is decoded (to 4096×2048) and renders like the same probe at 1024×512, on a device with
//! WebGPU's default limits (128 MiB storage bindings, where the full image, 384 MiB, cannot be
//! bound); a probe over a device's own, smaller limit is reduced at upload.

mod common;
use common::*;
use glam::Vec2;
use ibl::gpu::Gpu;
use ibl::probe::{layout, write_hdr, Image};
use ibl::session::{Prepared, Session};
use std::path::Path;

/// A device made the way another program would: the renderer's optional features, and the
/// limits `limits` makes of WebGPU's defaults.
fn host_gpu(limits: impl FnOnce(wgpu::Limits) -> wgpu::Limits) -> Gpu {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).expect("a Vulkan adapter");
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("host program"),
        required_features: ibl::gpu::wanted_features(&adapter),
        required_limits: limits(wgpu::Limits::default()),
        ..Default::default()
    }))
    .expect("device");
    Gpu::from_device(&adapter, device, queue)
}

/// The test probe at 1024×512: a sky gradient (bright at the zenith), 16 tinted azimuth bands
/// and a small sun (radius 4°, smooth edge, about a quarter of the power). Long constant runs,
/// so its 8× enlargement is a small RLE file.
fn base_probe() -> Image {
    let sun = layout::latlong_dir(Vec2::new(0.3, 0.35));
    let radius = 4f32.to_radians();
    Image::from_fn(1024, 512, |i, j| {
        let v = (j as f32 + 0.5) / 512.0;
        let sky = 0.1 + 0.9 * (1.0 - v);
        let band = (i / 64) as f32;
        let tint = 1.0 + 0.5 * (std::f32::consts::TAU * (band + 0.5) / 16.0).cos();
        let d = layout::latlong_dir(Vec2::new((i as f32 + 0.5) / 1024.0, v));
        let t = d.dot(sun).clamp(-1.0, 1.0).acos() / radius;
        let s = if t < 1.0 { 500.0 * (1.0 - t * t).powi(2) } else { 0.0 };
        [sky * tint + s, sky + s, sky * (2.0 - tint) + 0.8 * s]
    })
}

/// New-style RLE of one channel of a scanline.
fn rle_channel(out: &mut Vec<u8>, data: &[u8]) {
    let mut i = 0;
    while i < data.len() {
        let mut run = 1;
        while i + run < data.len() && run < 127 && data[i + run] == data[i] {
            run += 1;
        }
        if run >= 3 {
            out.extend_from_slice(&[128 + run as u8, data[i]]);
            i += run;
            continue;
        }
        let start = i;
        while i < data.len() && i - start < 128 {
            if i + 2 < data.len() && data[i] == data[i + 1] && data[i] == data[i + 2] {
                break;
            }
            i += 1;
        }
        out.push((i - start) as u8);
        out.extend_from_slice(&data[start..i]);
    }
}

/// Write `rgbe` (w × h RGBE pixels, top row first) enlarged `k` times (each pixel a k×k block)
/// as an RLE Radiance file.
fn write_enlarged_rle(path: &Path, rgbe: &[[u8; 4]], w: usize, h: usize, k: usize) {
    let big_w = w * k;
    let mut out = format!("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y {} +X {}\n", h * k, big_w).into_bytes();
    let mut scanline = Vec::new();
    let mut channel = vec![0u8; big_w];
    for row in rgbe.chunks_exact(w) {
        scanline.clear();
        scanline.extend_from_slice(&[2, 2, (big_w >> 8) as u8, big_w as u8]);
        for c in 0..4 {
            for (x, px) in row.iter().enumerate() {
                channel[x * k..(x + 1) * k].fill(px[c]);
            }
            rle_channel(&mut scanline, &channel);
        }
        for _ in 0..k {
            out.extend_from_slice(&scanline);
        }
    }
    std::fs::write(path, out).unwrap();
}

fn scene(dir: &Path, probe: &Path) -> std::path::PathBuf {
    let path = dir.join(format!("{}.toml", probe.file_stem().unwrap().to_str().unwrap()));
    std::fs::write(
        &path,
        format!(
            r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 32
height = 32
[probe]
path = "{}"
cube_size = 256
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "matte"
diffuse = [0.8, 0.8, 0.8]
[[objects]]
shape = "sphere"
center = [-0.6, 0.0, 0.0]
radius = 0.5
material = "mirror"
capture = false
[[objects]]
shape = "sphere"
center = [0.6, 0.0, 0.0]
radius = 0.5
material = "matte"
"#,
            probe.display()
        ),
    )
    .unwrap();
    path
}

/// SH (9 × rgb) and the frame's linear pixels.
fn render_prepared(gpu: &Gpu, prepared: Prepared) -> ([[f32; 3]; 9], Vec<[f32; 4]>) {
    let mut session = Session::upload(gpu, prepared).unwrap_or_else(|e| panic!("{e:#}"));
    let sh = session.renderer.environment.read_sh(gpu).unwrap();
    let (frame, _) = session.render(gpu).unwrap();
    (sh, frame.rgba)
}

fn luminance(p: [f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

/// Largest SH difference as a fraction of L00 (per channel), and the median and largest
/// relative luminance difference of the frames' pixels.
fn compare(a: &([[f32; 3]; 9], Vec<[f32; 4]>), b: &([[f32; 3]; 9], Vec<[f32; 4]>)) -> (f32, f32, f32) {
    let mut sh = 0.0f32;
    for k in 0..9 {
        for c in 0..3 {
            sh = sh.max((a.0[k][c] - b.0[k][c]).abs() / b.0[0][c]);
        }
    }
    let mut rel: Vec<f32> =
        a.1.iter().zip(&b.1).map(|(p, q)| (luminance(*p) - luminance(*q)).abs() / (luminance(*q) + 1e-3)).collect();
    rel.sort_by(|x, y| x.total_cmp(y));
    (sh, rel[rel.len() / 2], rel[rel.len() - 1])
}

#[test]
fn an_8k_latlong_is_reduced_on_load_and_renders_like_its_1k_version() {
    let dir = temp_dir("large-probe");
    let small = dir.join("probe_1k.hdr");
    write_hdr(&small, &base_probe()).unwrap();
    // The RGBE pixels as written (a flat file ends with them), so both files hold exactly the
    // same values.
    let bytes = std::fs::read(&small).unwrap();
    let rgbe: Vec<[u8; 4]> =
        bytes[bytes.len() - 1024 * 512 * 4..].chunks_exact(4).map(|p| p.try_into().unwrap()).collect();
    let large = dir.join("probe_8k.hdr");
    write_enlarged_rle(&large, &rgbe, 1024, 512, 8);

    let base = ibl::probe::load_image(&small).unwrap();
    let prepared_small = Prepared::load(&scene(&dir, &small), None).unwrap();
    let prepared_large = Prepared::load(&scene(&dir, &large), None).unwrap();
    std::fs::remove_file(&large).unwrap();
    assert_eq!(prepared_small.probe.reduced_from, None);
    assert_eq!(prepared_large.probe.reduced_from, Some((8192, 4096)));

    // 8192×4096 → 4096×2048 by 2×2 boxes of equal texels: exactly the 1k probe enlarged 4×.
    let got = &prepared_large.probe.image;
    assert_eq!((got.width, got.height), (4096, 2048));
    let expected = Image::from_fn(4096, 2048, |i, j| base.texel(i / 4, j / 4));
    assert!(got.data == expected.data, "the reduced probe is not the 1k probe enlarged");
    assert!(prepared_large.probe.sanitize.is_clean());

    // 384 MiB cannot be bound on this device; the reduced 96 MiB can.
    let gpu = host_gpu(|l| l);
    assert_eq!(gpu.device.limits().max_storage_buffer_binding_size, 128 << 20);
    let large = render_prepared(&gpu, prepared_large);
    let small = render_prepared(&gpu, prepared_small);
    let (sh, median, max) = compare(&large, &small);
    eprintln!("8k vs 1k: SH {:.5} of L00, pixels median {median:.5} max {max:.5}", sh);
    // Measured on lavapipe: SH 5.8e-4 of L00, pixels median 2.4e-4, max 3.5e-3. Both cubes are
    // 256², sampled from the same values, one at 4× the spacing (so nearly nearest-texel, the
    // other bilinear); the bounds are a few times that.
    assert!(sh < 2e-3, "SH differ by {sh} of L00");
    assert!(median < 1e-3 && max < 0.015, "pixels differ: median {median}, max {max}");
    // The sun is in the SH: without it L00 would be far smaller.
    assert!(large.0[0][0] > 1.2 * sky_only_l00(&base), "no sun in the SH");
}

/// L00 (red) of the probe without its sun: the sky alone.
fn sky_only_l00(base: &Image) -> f32 {
    let (w, h) = (base.width, base.height);
    let mut sum = 0.0f64;
    for j in 0..h {
        let (t0, t1) = (std::f64::consts::PI * j as f64 / h as f64, std::f64::consts::PI * (j + 1) as f64 / h as f64);
        let omega = std::f64::consts::TAU / w as f64 * (t0.cos() - t1.cos());
        for i in 0..w {
            let v = base.texel(i, j)[0].min(5.0); // the sky is below 2.5, the sun above
            sum += v as f64 * omega;
        }
    }
    (sum * 0.282095) as f32
}

#[test]
fn a_probe_over_the_device_binding_limit_is_reduced_at_upload() {
    // A 1024×512 probe is 6 MiB; this device binds at most 4 MiB, so the upload halves it.
    let dir = temp_dir("large-probe-limit");
    let probe = dir.join("probe_1k.hdr");
    write_hdr(&probe, &base_probe()).unwrap();
    let scene = scene(&dir, &probe);
    let small_gpu = host_gpu(|l| wgpu::Limits { max_storage_buffer_binding_size: 4 << 20, ..l });
    let reduced = render_prepared(&small_gpu, Prepared::load(&scene, None).unwrap());
    drop(small_gpu);
    let whole = render_prepared(&host_gpu(|l| l), Prepared::load(&scene, None).unwrap());
    let (sh, median, max) = compare(&reduced, &whole);
    eprintln!("512 vs 1k source: SH {sh:.5} of L00, pixels median {median:.5} max {max:.5}");
    // Measured: SH 5e-5 of L00, pixels median 1.5e-4, max 0.016 (the sun's edge is softer at
    // 512×256). The mean is kept: L00 within 0.1 %.
    for c in 0..3 {
        let l00 = (reduced.0[0][c] - whole.0[0][c]).abs() / whole.0[0][c];
        assert!(l00 < 1e-3, "L00[{c}] differs by {l00}");
    }
    assert!(sh < 5e-4, "SH differ by {sh} of L00");
    assert!(median < 1e-3 && max < 0.06, "pixels differ: median {median}, max {max}");
}
