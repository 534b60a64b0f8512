//! Frame dumps: frame.exr (linear HDR radiance, float), post.exr and frame.png (the compute post
//! chain's display-linear result, and its sRGB encoding) and frame.json (settings, scene hash, adapter, per-pass times). Every file is
//! written to a temporary name in the same folder and renamed, so a failure never leaves a
//! half-written file behind.

mod display;
pub use display::{encodes_srgb, DisplayPass};

use crate::error::{Error, Result};
use crate::gpu::{AdapterReport, PassTimes};
use crate::scene::CameraKind;
use crate::session::{Frame, Session};
use serde_json::json;
use std::path::{Path, PathBuf};

pub use crate::files::write_atomic;

/// sRGB opto-electronic transfer function.
pub fn srgb_encode(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// frame.png's bytes before encoding: `round(255 · sRGB(D))` per channel, RGB, rows top down.
pub fn display_rgb8(display: &[[f32; 4]]) -> Vec<u8> {
    display.iter().flat_map(|p| [p[0], p[1], p[2]]).map(|c| (srgb_encode(c) * 255.0).round() as u8).collect()
}

/// frame.png: `round(255 · sRGB(D))` of the post chain's display-linear result D.
pub fn encode_png(width: u32, height: u32, display: &[[f32; 4]]) -> Result<Vec<u8>> {
    let rgb8 = display_rgb8(display);
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
        let fail = |e: png::EncodingError| Error::Encode(format!("PNG encoder: {e}"));
        let mut w = enc.write_header().map_err(fail)?;
        w.write_image_data(&rgb8).map_err(fail)?;
    }
    Ok(out)
}

fn encode_exr(width: u32, height: u32, rgba: &[[f32; 4]], path: &Path) -> Result<Vec<u8>> {
    let rgb: Vec<[f32; 3]> = rgba.iter().map(|p| [p[0], p[1], p[2]]).collect();
    crate::probe::encode_exr_rgb_f32(width, height, &rgb, crate::probe::ExrCompression::Zip)
        .map_err(|e| Error::file(path, format!("cannot encode: {e}")))
}

/// The files [`write_dump`] wrote (post.exr lies beside them).
pub struct DumpPaths {
    /// `<stem>.exr`: linear HDR radiance, float RGB.
    pub exr: PathBuf,
    /// `<stem>.png`: 8-bit sRGB encoding of the display-linear result.
    pub png: PathBuf,
    /// `<stem>.json`: settings, scene hash, adapter, per-pass times.
    pub json: PathBuf,
}

/// Count pixels that are not finite (they must never reach a dump silently).
pub fn non_finite_pixels(frame: &Frame) -> usize {
    frame.rgba.iter().filter(|p| !p.iter().all(|c| c.is_finite())).count()
}

/// The frame.json record of `frame`: settings, scene file and hash, probe, sequence time,
/// captures, quality, anti-aliasing, adapter, pass times (`times` and the session's setup) and
/// the post report.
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
            // in the file's world: the render's floating origin added back (src/scene/mod.rs)
            "camera_position": (cam.position + s.origin).to_array(),
            "look_at": (cam.look_at + s.origin).to_array(), "up": cam.up.to_array(),
            "near": cam.near, "far": cam.far, "ortho_half_height": cam.ortho_half_height,
            "camera_source": match &cam.source.kind {
                CameraKind::Table => "table".to_string(),
                CameraKind::Gltf(name) => format!("gltf:{name}"),
                CameraKind::Framed => "framed".to_string(),
            },
            "origin": s.origin.to_array(),
            "diffuse": format!("{:?}", s.render.diffuse), "background": s.render.background,
            "msaa": s.render.msaa, "supersample": s.render.supersample,
            "reflection_taps": s.render.reflection_taps,
            "parallax_steps": s.render.parallax_steps,
            "specular_samples": s.render.specular_samples,
            "resolve": format!("{:?}", s.render.resolve), "anisotropy": s.render.anisotropy,
            "post": session.post.settings,
            "objects": s.objects.len(), "lights": s.lights.len(), "materials": s.materials.len(),
        },
        "probe": session.probe,
        "sequence": {
            "frame": session.renderer.frame_index().saturating_sub(1),
            "time_s": session.renderer.frame_index().saturating_sub(1) as f32 / session.fps,
            "fps": session.fps,
        },
        "captures": session.renderer.capture_reports(),
        "captures_skipped": session.renderer.captures_not_made,
        "occlusion": session.occlusion,
        "occlusion_rule": session.occlusion_rule,
        "gltf": session.gltf,
        "quality": session.quality,
        "antialiasing": session.renderer.antialiasing,
        "adapter": adapter,
        "timing": {
            "source": times.source,
            "frame_passes": pass_map(times),
            "frame_total_ms": times.total_ms(),
            "setup_passes": pass_map(&session.setup_times),
        },
        "frame": { "non_finite_pixels": non_finite_pixels(frame) },
        "post": frame.post,
    })
}

/// Write `stage_<name>.exr` into `dir` for every post stage (`--dump-stages`).
pub fn write_stages(dir: &Path, stages: &[crate::post::StageImage]) -> Result<()> {
    let encoded = stages
        .iter()
        .map(|(name, w, h, px)| {
            let path = dir.join(format!("stage_{name}.exr"));
            encode_exr(*w, *h, px, &path).map(|bytes| (path, bytes))
        })
        .collect::<Result<Vec<_>>>()?;
    for (path, bytes) in encoded {
        write_atomic(&path, &bytes)?;
    }
    Ok(())
}

/// Write `<stem>.exr`, `<stem>.png` and `<stem>.json` into `dir` ("frame" for a single frame,
/// "frame_0007" for frame 7 of a sequence), and the display-linear result as `post.exr`
/// (`post_0007.exr`) beside them; creates `dir`. Everything is encoded before anything is
/// written, and each file is written atomically.
pub fn write_dump(
    dir: &Path,
    stem: &str,
    session: &Session,
    adapter: &AdapterReport,
    times: &PassTimes,
    frame: &Frame,
) -> Result<DumpPaths> {
    write_dump_with(dir, stem, frame, &frame_json(session, adapter, times, frame))
}

/// [`write_dump`] with frame.json's content given (the Python module keeps each frame's, made
/// when it was rendered).
pub fn write_dump_with(dir: &Path, stem: &str, frame: &Frame, json: &serde_json::Value) -> Result<DumpPaths> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, format!("cannot create folder: {e}")))?;
    let file = |ext: &str| dir.join(format!("{stem}.{ext}"));
    let paths = DumpPaths { exr: file("exr"), png: file("png"), json: file("json") };
    // Encode everything first, then write: an encoder failure leaves no file at all.
    let exr = encode_exr(frame.width, frame.height, &frame.rgba, &paths.exr)?;
    // post.exr beside frame.exr; post_0007.exr beside frame_0007.exr
    let post_path = dir.join(format!("{}.exr", stem.replacen("frame", "post", 1)));
    let post = encode_exr(frame.width, frame.height, &frame.display, &post_path)?;
    let png = encode_png(frame.width, frame.height, &frame.display)?;
    let json = serde_json::to_vec_pretty(json).map_err(|e| Error::Encode(format!("frame.json: {e}")))?;
    // the set is published whole (docs/reliability.md, "Outputs"): one writer at a time into
    // the folder, all four files written aside, then renamed
    let _lock = crate::files::lock_dir(dir, std::time::Duration::from_secs(60))?;
    crate::files::publish(&[
        (&paths.exr, &exr[..]),
        (&post_path, &post[..]),
        (&paths.png, &png[..]),
        (&paths.json, &json[..]),
    ])?;
    Ok(paths)
}
