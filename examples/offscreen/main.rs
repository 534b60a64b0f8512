//! Embedding the renderer in another program: the program owns the wgpu instance, adapter,
//! device and queue; ibl renders a scene into the program's own offscreen texture, recorded into
//! the program's own command encoder. The library reads nothing back and waits for nothing; this
//! program then reads its texture back itself and writes it as a PNG.
//!
//!     cargo run --example offscreen --no-default-features -- assets/default.toml out.png
//!
//! Two ways to draw the frame into the program's texture: the post chain's final pass drawing
//! straight into it (`PostChain::final_into`, what this program does), or the final pass into
//! the renderer's display texture and `DisplayPass` from there (one full-screen pass more).
//! `--bench N SCENE WxH` times both, alternating frame by frame, and prints their medians:
//!
//!     cargo run --release --example offscreen --no-default-features -- --bench 40 assets/default.toml 1280x720
//!
//! (`--no-default-features`: the library without the desktop app and the command line, i.e.
//! without winit, egui and clap.)

use std::path::Path;

use ibl::gpu::Gpu;
use ibl::output::DisplayPass;
use ibl::session::{Prepared, Session};

/// The program's texture: what a swap-chain image or an engine's render target would be.
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The program's own device, with the optional features the renderer can use.
fn device() -> Result<(wgpu::Adapter, wgpu::Device, wgpu::Queue), String> {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).map_err(|e| e.to_string())?;
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("host program"),
        required_features: ibl::gpu::wanted_features(&adapter),
        ..Default::default()
    }))
    .map_err(|e| e.to_string())?;
    Ok((adapter, device, queue))
}

/// The program's device, the renderer's session of `scene` on it, and the program's texture
/// (what a swap-chain image or an engine's render target would be) with a view of it.
struct Host {
    device: wgpu::Device,
    queue: wgpu::Queue,
    gpu: Gpu,
    session: Session,
    target: wgpu::Texture,
    view: wgpu::TextureView,
}

impl Host {
    fn new(scene: &Path, size: (u32, u32)) -> Result<Host, String> {
        let (adapter, device, queue) = device()?;
        let gpu = Gpu::from_device(&adapter, device.clone(), queue.clone());
        let prepared = Prepared::load(scene, Some(size)).map_err(|e| format!("{e:#}"))?;
        let session = Session::upload(&gpu, prepared).map_err(|e| format!("{e:#}"))?;
        let target = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("host target"),
            size: wgpu::Extent3d { width: size.0, height: size.1, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let view = target.create_view(&Default::default());
        Ok(Host { device, queue, gpu, session, target, view })
    }
}

/// Render `scene` at `size` into a new texture of the program's and return its RGBA8 bytes:
/// with `fold`, by the final pass drawing into it, else through `DisplayPass`.
fn render(scene: &Path, size: (u32, u32), fold: bool) -> Result<Vec<u8>, String> {
    let Host { device, queue, gpu, mut session, target, view } = Host::new(scene, size)?;

    // one frame into the program's encoder: the renderer's passes, ending in `target`
    let mut encoder = device.create_command_encoder(&Default::default());
    if fold {
        let into = session.post.final_into(&gpu, FORMAT);
        session.encode_frame_into(&queue, 0.0, &mut encoder, Some((&into, &view)));
    } else {
        let display = DisplayPass::new(&gpu, &session, FORMAT);
        session.encode_frame(&queue, 0.0, &mut encoder);
        display.encode(&mut encoder, &view);
    }

    // from here on it is the program's business: read its texture back
    let row = (size.0 * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("host readback"),
        size: row as u64 * size.1 as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        target.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &staging,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(row), rows_per_image: None },
        },
        target.size(),
    );
    queue.submit([encoder.finish()]);
    staging.slice(..).map_async(wgpu::MapMode::Read, |_| {});
    device.poll(wgpu::PollType::Wait { submission_index: None, timeout: None }).map_err(|e| e.to_string())?;
    let padded = staging.slice(..).get_mapped_range().map_err(|e| e.to_string())?.to_vec();
    Ok(padded.chunks_exact(row as usize).flat_map(|r| r[..size.0 as usize * 4].to_vec()).collect())
}

fn write_png(path: &Path, size: (u32, u32), rgba: &[u8]) -> Result<(), String> {
    let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), size.0, size.1);
    encoder.set_color(png::ColorType::Rgba);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(rgba).map_err(|e| e.to_string())
}

/// `--bench`: `frames` frames each way, alternating, wall clock from encode to idle; the medians
/// in ms (final pass into the texture, display texture + `DisplayPass`).
fn bench(scene: &Path, size: (u32, u32), frames: usize) -> Result<(f64, f64), String> {
    let Host { device, queue, gpu, mut session, view, .. } = Host::new(scene, size)?;
    let into = session.post.final_into(&gpu, FORMAT);
    let display = DisplayPass::new(&gpu, &session, FORMAT);
    let mut times = [Vec::new(), Vec::new()];
    for i in 0..2 * (frames + 2) {
        let t = std::time::Instant::now();
        let mut encoder = device.create_command_encoder(&Default::default());
        if i % 2 == 0 {
            session.encode_frame_into(&queue, 0.0, &mut encoder, Some((&into, &view)));
        } else {
            session.encode_frame(&queue, 0.0, &mut encoder);
            display.encode(&mut encoder, &view);
        }
        queue.submit([encoder.finish()]);
        device.poll(wgpu::PollType::Wait { submission_index: None, timeout: None }).map_err(|e| e.to_string())?;
        if i >= 4 {
            times[i % 2].push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Ok((median(&mut times[0]), median(&mut times[1])))
}

fn main() -> std::process::ExitCode {
    // headless: keep Mesa's device-select layer from looking for a display (it complains on
    // stderr when there is none), as the `ibl` binary does
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("--bench") {
        let frames = args.get(1).and_then(|n| n.parse().ok()).unwrap_or(40);
        let scene = args.get(2).map(String::as_str).unwrap_or("assets/default.toml");
        let size =
            args.get(3).and_then(|s| s.split_once('x')).and_then(|(w, h)| Some((w.parse().ok()?, h.parse().ok()?)));
        let size = size.unwrap_or((1280, 720));
        return match bench(Path::new(scene), size, frames) {
            Ok((fold, display)) => {
                println!("{scene} at {}x{}, {frames} frames each, alternating: final pass into the texture {fold:.2} ms, display texture + DisplayPass {display:.2} ms (medians)", size.0, size.1);
                std::process::ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                std::process::ExitCode::from(2)
            }
        };
    }
    let scene = args.first().map(String::as_str).unwrap_or("assets/default.toml");
    let out = args.get(1).map(String::as_str).unwrap_or("offscreen.png");
    let size = (480, 270);
    match render(Path::new(scene), size, true).and_then(|rgba| write_png(Path::new(out), size, &rgba)) {
        Ok(()) => {
            println!("rendered {scene} into the program's {size:?} {FORMAT:?} texture; wrote {out}");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frame drawn into the program's texture, either way, is the frame `ibl render` writes
    /// as frame.png (the same code values, up to the GPU's rounding of the sRGB curve).
    #[test]
    fn the_embedded_frame_is_the_cli_frame() {
        for fold in [true, false] {
            embedded_frame_is_the_cli_frame(fold);
        }
    }

    fn embedded_frame_is_the_cli_frame(fold: bool) {
        let scene = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.toml"));
        let size = (96, 54);
        let embedded = render(scene, size, fold).expect("render into the program's texture");

        let gpu = Gpu::new().expect("a GPU");
        let mut session = Session::upload(&gpu, Prepared::load(scene, Some(size)).unwrap()).unwrap();
        let (frame, _) = session.render(&gpu).unwrap();
        let mut worst = 0;
        for (i, d) in frame.display.iter().enumerate() {
            for c in 0..3 {
                let png = (ibl::output::srgb_encode(d[c]) * 255.0).round() as i32;
                worst = worst.max((png - embedded[i * 4 + c] as i32).abs());
            }
            assert_eq!(embedded[i * 4 + 3], 255);
        }
        assert!(worst <= 1, "the embedded frame (fold {fold}) differs from frame.png by {worst} code values");
        let mean = embedded.iter().map(|&b| b as f64).sum::<f64>() / embedded.len() as f64;
        assert!(mean > 20.0, "the frame is (nearly) black: mean code value {mean}");
    }
}
