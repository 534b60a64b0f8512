//! Frame dumps: frame.exr (linear HDR radiance, float), frame.png (exposure + a simple tone
//! curve, sRGB) and frame.json (settings, scene hash, adapter, per-pass times). Every file is
//! written to a temporary name in the same folder and renamed, so a failure never leaves a
//! half-written file behind.

use crate::gpu::{AdapterReport, PassTimes};
use crate::render::Frame;
use crate::session::Session;
use anyhow::{Context, Result};
use serde_json::json;
use std::path::{Path, PathBuf};

/// Write `bytes` to `path` atomically (temp file + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.with_context(|| format!("{}: cannot write", path.display()))
}

/// sRGB opto-electronic transfer function.
pub fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// The provisional display transform until the post chain lands: scale by 2^ev, then
/// x / (1 + x) per channel, then sRGB.
pub fn tone_map_png(frame: &Frame, ev: f32) -> Result<Vec<u8>> {
    let scale = 2f32.powf(ev);
    let mut rgb8 = Vec::with_capacity(frame.rgba.len() * 3);
    for p in &frame.rgba {
        for c in &p[..3] {
            let x = (c * scale).max(0.0);
            let x = if x.is_finite() { x / (1.0 + x) } else { 1.0 };
            rgb8.push((srgb_encode(x) * 255.0 + 0.5) as u8);
        }
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, frame.width, frame.height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let mut w = enc.write_header().context("PNG encoder")?;
        w.write_image_data(&rgb8).context("PNG encoder")?;
    }
    Ok(out)
}

pub struct DumpPaths {
    pub exr: PathBuf,
    pub png: PathBuf,
    pub json: PathBuf,
}

/// Count pixels that are not finite (they must never reach a dump silently).
pub fn non_finite_pixels(frame: &Frame) -> usize {
    frame.rgba.iter().filter(|p| !p.iter().all(|c| c.is_finite())).count()
}

pub fn frame_json(session: &Session, adapter: &AdapterReport, times: &PassTimes, frame: &Frame) -> serde_json::Value {
    let s = &session.scene;
    let cam = &s.camera;
    let pass_map = |t: &PassTimes| t.passes.iter().map(|(k, v)| json!({ "pass": k, "ms": v })).collect::<Vec<_>>();
    json!({
        "ibl_version": env!("CARGO_PKG_VERSION"),
        "scene": s.source_path.display().to_string(),
        "scene_sha256": s.source_hash,
        "settings": {
            "width": cam.width, "height": cam.height, "fov_y_deg": cam.fov_y_deg,
            "camera_position": cam.position.to_array(), "look_at": cam.look_at.to_array(), "up": cam.up.to_array(),
            "diffuse": format!("{:?}", s.render.diffuse), "background": s.render.background,
            "png_ev": s.post.ev, "png_tone_curve": "x/(1+x) per channel, sRGB",
            "objects": s.objects.len(), "lights": s.lights.len(), "materials": s.materials.len(),
        },
        "probe": session.probe,
        "sequence": {
            "frame": session.renderer.frame_index().saturating_sub(1),
            "time_s": session.renderer.frame_index().saturating_sub(1) as f32 / session.fps,
            "fps": session.fps,
        },
        "captures": session.renderer.capture_count(),
        "sequence": { "frame": session.renderer.frame_index().saturating_sub(1), "time_s": session.renderer.frame_index().saturating_sub(1) as f32 / session.fps, "fps": session.fps },
        "captures": session.renderer.capture_count(),
        "adapter": adapter,
        "timing": {
            "source": times.source,
            "frame_passes": pass_map(times),
            "frame_total_ms": times.total_ms(),
            "setup_passes": pass_map(&session.setup_times),
        },
        "frame": { "non_finite_pixels": non_finite_pixels(frame) },
    })
}

/// Write `<stem>.exr`, `<stem>.png` and `<stem>.json` into `dir` ("frame" for a single frame,
/// "frame_0007" for frame 7 of a sequence).
pub fn write_dump(
    dir: &Path,
    stem: &str,
    session: &Session,
    adapter: &AdapterReport,
    times: &PassTimes,
    frame: &Frame,
) -> Result<DumpPaths> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
    let file = |ext: &str| dir.join(format!("{stem}.{ext}"));
    let paths = DumpPaths { exr: file("exr"), png: file("png"), json: file("json") };
    // Encode everything first, then write: an encoder failure leaves no file at all.
    let exr =
        crate::probe::encode_exr_rgb_f32(frame.width, frame.height, &frame.rgb(), crate::probe::ExrCompression::Zip)
            .with_context(|| format!("{}: cannot encode", paths.exr.display()))?;
    let png = tone_map_png(frame, session.scene.post.ev)?;
    let json = serde_json::to_vec_pretty(&frame_json(session, adapter, times, frame))?;
    write_atomic(&paths.exr, &exr)?;
    write_atomic(&paths.png, &png)?;
    write_atomic(&paths.json, &json)?;
    Ok(paths)
}
