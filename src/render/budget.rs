//! GPU memory of the render targets and live captures, estimated from their sizes before any is
//! allocated and checked against [`MAX_TARGET_BYTES`] (docs/reliability.md): 64 capture points
//! at 1024² with 4× MSAA would ask for about 30 GiB, a 16384² camera with 8× MSAA for 20 GiB.
//! The estimate counts the large textures only (within a few per cent of them); buffers,
//! pipelines and the post chain's half-size levels come on top.

use crate::limits::MAX_TARGET_BYTES;
use crate::scene::Scene;

/// Bytes of a cube of face `n` with its full mip chain (4/3 of the top level), `texel` bytes a
/// texel.
fn cube_with_mips(n: u32, texel: u64) -> u64 {
    6 * (n as u64).pow(2) * texel * 4 / 3
}

/// One live capture of face `n`: two cube buffers with mips (written and read in turn), the
/// six-face atlas (colour, depth and the MSAA colour target at `samples`), and with `glossy`
/// the two prefiltered cubes of each buffer.
pub fn capture_bytes(n: u32, samples: u32, texel: u64, glossy: bool) -> u64 {
    let face = 6 * (n as u64).pow(2);
    let s = samples as u64;
    let atlas = face * texel + face * 4 * s + if s > 1 { face * texel * s } else { 0 };
    let glossy = if glossy { 2 * 2 * cube_with_mips(n.min(crate::ibl::GLOSSY_MAX_FACE), texel) } else { 0 };
    2 * cube_with_mips(n, texel) + atlas + glossy
}

/// The camera's targets: the frame (and its readback) at `frame`, the multisampled colour and
/// depth at `target` (supersampled, scaled) with `samples`, and their resolve.
pub fn camera_bytes(frame: (u32, u32), target: (u32, u32), samples: u32) -> u64 {
    let px = |(w, h): (u32, u32)| w as u64 * h as u64;
    let hdr = 16; // Rgba32Float
    2 * px(frame) * hdr + px(target) * (hdr + 4) * samples as u64 + px(target) * hdr
}

fn gib(b: u64) -> String {
    format!("{:.2} GiB", b as f64 / (1u64 << 30) as f64)
}

/// Refuse a scene whose targets, captures and surface textures together would pass
/// [`MAX_TARGET_BYTES`], naming the scene file and the largest parts with their keys.
/// `captures`: (key, face, bytes); `textures`: the surface textures' bytes (each image once,
/// with its mips; images are already halved to `MAX_TEXTURE_EDGE`).
pub fn check(
    scene: &Scene,
    camera: u64,
    samples: u32,
    captures: &[(String, u32, u64)],
    textures: u64,
) -> Result<(), String> {
    let total = camera + textures + captures.iter().map(|c| c.2).sum::<u64>();
    if total <= MAX_TARGET_BYTES {
        return Ok(());
    }
    let mut parts = vec![format!(
        "camera {}x{} with {samples} samples and supersample {}: {}",
        scene.camera.width,
        scene.camera.height,
        scene.render.supersample,
        gib(camera)
    )];
    if textures > 0 {
        parts.push(format!("surface textures: {}", gib(textures)));
    }
    let mut big: Vec<_> = captures.iter().collect();
    big.sort_by_key(|c| std::cmp::Reverse(c.2));
    if !big.is_empty() {
        let shown: Vec<String> = big.iter().take(3).map(|(k, n, b)| format!("{k} {n}²: {}", gib(*b))).collect();
        let more = if big.len() > 3 { format!(", and {} more", big.len() - 3) } else { String::new() };
        parts.push(format!("{} live captures ({}{more})", captures.len(), shown.join(", ")));
    }
    Err(format!(
        "{}: the render targets and live captures need {} of GPU memory ({}), over the limit of {} \
         (docs/reliability.md): lower capture_resolution, render.msaa or render.supersample, set capture = false, \
         or use smaller textures",
        scene.source_path.display(),
        gib(total),
        parts.join("; "),
        gib(MAX_TARGET_BYTES)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_counts_what_a_capture_allocates() {
        // 128² RGBA16F, 4 samples, no glossy: 2 cubes with mips + colour + depth×4 + MSAA colour×4
        let face = 6 * 128 * 128;
        let want = 2 * face * 8 * 4 / 3 + face * 8 + face * 4 * 4 + face * 8 * 4;
        assert_eq!(capture_bytes(128, 4, 8, false), want);
        // glossy adds four cubes of at most 256²
        assert_eq!(capture_bytes(1024, 1, 8, true) - capture_bytes(1024, 1, 8, false), 4 * 6 * 256 * 256 * 8 * 4 / 3);
        // 64 capture points at 1024² with 4x MSAA: far over the limit; the shipped 128² fits easily
        assert!(64 * capture_bytes(1024, 4, 8, false) > 7 * MAX_TARGET_BYTES);
        assert!(capture_bytes(128, 4, 8, true) < MAX_TARGET_BYTES / 100);
    }
}
