//! What one scene may ask for (docs/reliability.md): checked while parsing, before memory is
//! reserved, so that a hostile or mistaken file is refused with a one-line error naming the
//! file, the key and the limit instead of exhausting memory or time.

use std::path::Path;

/// Triangles the whole scene may hold: tessellated spheres and planes plus every instance of
/// every glTF mesh (about 4 GB of vertex and index data at the upper end; the shipped scenes
/// use under 0.2 M).
pub const MAX_SCENE_TRIANGLES: u64 = 8_000_000;
/// `[[objects]]` entries.
pub const MAX_OBJECTS: usize = 4096;
/// `[[capture_points]]` entries (each is a live cube capture rendered every frame).
pub const MAX_CAPTURE_POINTS: usize = 64;
/// Bytes of any one input file (scene, probe, glTF and its buffers, vignette image, script).
pub const MAX_FILE_BYTES: u64 = 2 << 30;
/// Bytes of a text input: a scene file or an app script (the shipped ones are a few KiB; 4096
/// objects take about 1 MiB).
pub const MAX_TEXT_BYTES: u64 = 16 << 20;
/// Bytes of the buffers of one glTF file together.
pub const MAX_GLTF_BUFFER_BYTES: u64 = 1 << 30;
/// Levels of a glTF node hierarchy (deeper is taken for a cycle).
pub const MAX_GLTF_NODE_DEPTH: usize = 64;
/// GPU memory of the render targets (the camera's, with its samples and supersampling) and of
/// the live captures (two cube buffers with mips each, their atlas and MSAA targets, their
/// glossy prefilter), estimated from the sizes before any is allocated
/// ([`crate::render::budget`]). On lavapipe it is system memory.
pub const MAX_TARGET_BYTES: u64 = 4 << 30;
/// Rays one occlusion bake may trace (`occlusion = "baked"`): its points × `occlusion_samples`,
/// and with `local_light` three more passes of as many ([`crate::bake`]).
/// About 4 to 8 minutes on two cores (2–5 M rays/s, docs/reliability.md); the automatic bake
/// stops at half.
pub const MAX_BAKE_RAYS: u64 = 1 << 30;

/// Every limit by the name pytools knows it under (the `limits` block of scene_schema.json):
/// pytools refuses what the renderer refuses.
pub fn table() -> Vec<(&'static str, u64)> {
    vec![
        ("file_bytes", MAX_FILE_BYTES),
        ("text_bytes", MAX_TEXT_BYTES),
        ("image_dimension", crate::probe::MAX_DIMENSION as u64),
        ("image_pixels", crate::probe::MAX_PIXELS),
        ("scene_triangles", MAX_SCENE_TRIANGLES),
        ("objects", MAX_OBJECTS as u64),
        ("capture_points", MAX_CAPTURE_POINTS as u64),
        ("gltf_buffer_bytes", MAX_GLTF_BUFFER_BYTES),
        ("gltf_node_depth", MAX_GLTF_NODE_DEPTH as u64),
        ("target_bytes", MAX_TARGET_BYTES),
        ("bake_rays", MAX_BAKE_RAYS),
    ]
}

/// Why `path` cannot be read as an input file, if it cannot: empty, a directory, not a regular
/// file (a pipe, socket or device: `/dev/zero` would be read forever), or over `cap` bytes. A
/// missing file is not refused here (its reader says "no such file").
pub fn regular_file_problem(path: &Path, cap: u64) -> Option<String> {
    if path.as_os_str().is_empty() {
        return Some("empty path".into());
    }
    let meta = std::fs::metadata(path).ok()?;
    if meta.is_dir() {
        Some("is a directory, not a file".into())
    } else if !meta.is_file() {
        Some("is not a regular file (a pipe, socket or device)".into())
    } else if meta.len() > cap {
        Some(format!("is {} bytes, over the limit of {cap} for one input file", meta.len()))
    } else {
        None
    }
}

/// The contents of the regular file `path` (at most `cap` bytes), or a one-line reason.
pub fn read_regular(path: &Path, cap: u64) -> Result<Vec<u8>, std::io::Error> {
    if let Some(problem) = regular_file_problem(path, cap) {
        return Err(std::io::Error::new(std::io::ErrorKind::InvalidInput, problem));
    }
    std::fs::read(path)
}

/// Triangles of a tessellated sphere (`segments` around, `rings` pole to pole).
pub fn sphere_triangles(segments: u32, rings: u32) -> u64 {
    2 * segments as u64 * rings as u64
}

/// Triangles of a plane of `subdivisions` × `subdivisions` quads.
pub fn plane_triangles(subdivisions: u32) -> u64 {
    2 * subdivisions as u64 * subdivisions as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_directories_empty_paths_and_big_files_are_refused() {
        assert_eq!(regular_file_problem(Path::new(""), 10).as_deref(), Some("empty path"));
        assert!(regular_file_problem(Path::new("."), 10).unwrap().contains("directory"));
        assert!(regular_file_problem(Path::new("/dev/zero"), 10).unwrap().contains("not a regular file"));
        let f = std::env::temp_dir().join(format!("ibl-limits-{}", std::process::id()));
        std::fs::write(&f, [0u8; 64]).unwrap();
        assert!(regular_file_problem(&f, 63).unwrap().contains("over the limit of 63"));
        assert_eq!(regular_file_problem(&f, 64), None);
        assert_eq!(read_regular(&f, 64).unwrap().len(), 64);
        std::fs::remove_file(&f).unwrap();
        assert_eq!(regular_file_problem(Path::new("/no/such/file"), 10), None);
    }
}
