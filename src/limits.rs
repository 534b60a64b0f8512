//! What one scene may ask for (docs/reliability.md): checked while parsing, before memory is
//! reserved, so that a hostile or mistaken file is refused with a one-line error naming the
//! file, the key and the limit instead of exhausting memory or time.

/// Largest width or height we accept from a file header.
pub const MAX_DIMENSION: u32 = 16384;
/// Largest pixel count of an image kept at full resolution (the probe decoders'
/// `load_image`, `decode_hdr`, `decode_exr`): 2^27 = 128 Mi pixels, 1.5 GiB as f32 RGB, which already admits 16384×8192.
/// `load_probe` and `load_probe_faces` box-reduce a probe over
/// `probe::reduce::SOURCE_BUDGET_BYTES` while decoding it, so they need only [`MAX_DIMENSION`] per
/// side (up to 16384² = 2^28 pixels).
pub const MAX_PIXELS: u64 = 1 << 27;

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
/// Mesh instances one glTF file's node graph may make (every node with a mesh, once per path
/// to it from the scene's roots, × its EXT_mesh_gpu_instancing count): each is a mesh the
/// import builds and a draw. A graph that doubles over 22 levels makes 4 M one-triangle
/// instances under the triangle limit, minutes and gigabytes of work; a large real asset has
/// thousands (docs/reliability.md).
pub const MAX_GLTF_INSTANCES: u64 = 1 << 16;
/// GPU memory of the render targets (the camera's, with its samples and supersampling) and of
/// the live captures (two cube buffers with mips each, their atlas and MSAA targets, their
/// glossy prefilter), estimated from the sizes before any is allocated
/// (`render::budget`). On lavapipe it is system memory.
pub const MAX_TARGET_BYTES: u64 = 4 << 30;
/// Rays one occlusion bake may trace (`occlusion = "baked"`): its points × `occlusion_samples`,
/// and with `local_light` three more passes of as many (`bake`).
/// About 4 to 8 minutes on two cores (2–5 M rays/s, docs/reliability.md); the automatic bake
/// stops at half.
pub const MAX_BAKE_RAYS: u64 = 1 << 30;
/// The longest edge a surface texture is uploaded at: larger images are halved (box filter)
/// until they fit, not refused (docs/pbr.md, "Textures"). Decoding is bounded by
/// [`MAX_DIMENSION`] and [`MAX_PIXELS`] like a probe's.
pub const MAX_TEXTURE_EDGE: u32 = 4096;

/// Every limit by the name pytools knows it under (the `limits` block of scene_schema.json):
/// pytools refuses what the renderer refuses.
pub fn table() -> Vec<(&'static str, u64)> {
    vec![
        ("file_bytes", MAX_FILE_BYTES),
        ("text_bytes", MAX_TEXT_BYTES),
        ("image_dimension", MAX_DIMENSION as u64),
        ("image_pixels", MAX_PIXELS),
        ("scene_triangles", MAX_SCENE_TRIANGLES),
        ("objects", MAX_OBJECTS as u64),
        ("capture_points", MAX_CAPTURE_POINTS as u64),
        ("gltf_buffer_bytes", MAX_GLTF_BUFFER_BYTES),
        ("gltf_node_depth", MAX_GLTF_NODE_DEPTH as u64),
        ("gltf_instances", MAX_GLTF_INSTANCES),
        ("target_bytes", MAX_TARGET_BYTES),
        ("bake_rays", MAX_BAKE_RAYS),
        ("texture_edge", MAX_TEXTURE_EDGE as u64),
    ]
}

/// Triangles of a tessellated sphere (`segments` around, `rings` pole to pole).
pub fn sphere_triangles(segments: u32, rings: u32) -> u64 {
    2 * segments as u64 * rings as u64
}

/// Triangles of a plane of `subdivisions` × `subdivisions` quads.
pub fn plane_triangles(subdivisions: u32) -> u64 {
    2 * subdivisions as u64 * subdivisions as u64
}
