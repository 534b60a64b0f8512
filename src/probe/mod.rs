//! Light-probe I/O: decode HDR environment images (Radiance RGBE, OpenEXR), identify their
//! layout, clean up non-finite texels, and look up radiance in a direction on the CPU.
//!
//! Every direction ↔ texel mapping follows `docs/conventions.md`; `layout.rs` is the Rust
//! port of that document (the WGSL and Python ports are tested against it).

pub mod exr_io;
pub mod hdr;
pub mod layout;
pub mod reduce;
pub mod sample;
pub mod sanitize;
pub mod setup;

use std::io::{self, Read};
use std::path::{Path, PathBuf};

pub use exr_io::{decode_exr, encode_exr_rgb_f32, read_exr, write_exr_rgb_f32, write_exr_rgb_f32_to, ExrCompression};
pub use hdr::{decode_hdr, encode_hdr, read_hdr, write_hdr};
use reduce::Target;

pub use layout::{
    angular_dir, angular_uv, cube_dir, cube_face_uv, cube_texel_solid_angle, detect_layout, hcross_dir, hcross_pixel,
    latlong_dir, latlong_uv, sphere_dir, sphere_uv, strip_dir, strip_pixel, validate_shape, vcross_dir, vcross_pixel,
    Layout,
};
pub use sample::EnvProbe;
pub use sanitize::{sanitize, SanitizeReport};

pub use crate::error::{DecodeProblem, ProbeError};
pub use crate::limits::{MAX_DIMENSION, MAX_PIXELS};
/// A decoded image: linear RGB, row-major, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width × height` texels, row by row from the top: texel (i, j) is `data[j·width + i]`.
    pub data: Vec<[f32; 3]>,
}

impl Image {
    /// A black image. Panics on a size that [`check_dimensions`] rejects: callers that take
    /// sizes from files must check them first.
    pub fn new(width: u32, height: u32) -> Image {
        check_dimensions(width as u64, height as u64).unwrap_or_else(|problem| panic!("Image::new: {problem}"));
        Image { width, height, data: vec![[0.0; 3]; width as usize * height as usize] }
    }

    /// An image whose texel (i, j) is `f(i, j)`.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> [f32; 3]) -> Image {
        let mut image = Image::new(width, height);
        for j in 0..height {
            for i in 0..width {
                image.data[(j * width + i) as usize] = f(i, j);
            }
        }
        image
    }

    /// Texel (column i, row j).
    #[inline]
    pub fn texel(&self, i: u32, j: u32) -> [f32; 3] {
        self.data[j as usize * self.width as usize + i as usize]
    }

    /// Largest value of any channel (NaN ignored); 0 for an all-black image.
    pub fn max_value(&self) -> f32 {
        self.data.iter().flatten().fold(0.0f32, |m, &c| if c > m { c } else { m })
    }
}

/// Reject sizes before allocating: a header can claim anything. This is the rule for images
/// kept at full resolution ([`MAX_DIMENSION`] per side, [`MAX_PIXELS`] in all).
pub fn check_dimensions(width: u64, height: u64) -> Result<(), DecodeProblem> {
    let ok = width > 0
        && height > 0
        && width <= MAX_DIMENSION as u64
        && height <= MAX_DIMENSION as u64
        && width * height <= MAX_PIXELS;
    if ok {
        Ok(())
    } else {
        Err(DecodeProblem::BadSize { width, height })
    }
}

/// The per-side part of [`check_dimensions`]: what an image reduced while it is decoded must
/// pass (its memory does not grow with the pixel count).
pub(crate) fn check_sides(width: u64, height: u64) -> Result<(), DecodeProblem> {
    let ok = width > 0 && height > 0 && width <= MAX_DIMENSION as u64 && height <= MAX_DIMENSION as u64;
    if ok {
        Ok(())
    } else {
        Err(DecodeProblem::BadSize { width, height })
    }
}

const EXR_MAGIC: [u8; 4] = [0x76, 0x2f, 0x31, 0x01];

/// Load an RGBE (.hdr) or OpenEXR image. The format is chosen by the magic bytes, not the
/// extension (the extension only words the error for an unknown format).
pub fn load_image(path: &Path) -> Result<Image, ProbeError> {
    match load_image_planned(path, &|w, h| (w, h))? {
        Target::Full(image) => Ok(image),
        Target::Reduced(_) => unreachable!("the plan keeps the size"),
    }
}

/// [`load_image`], decoding into a box reduction to `plan(width, height)` where that is smaller
/// than the file's `width × height` (streamed: the full image is never held), or into the full
/// image (checked against [`MAX_PIXELS`]) where it is the same.
pub(crate) fn load_image_planned(path: &Path, plan: &dyn Fn(u32, u32) -> (u32, u32)) -> Result<Target, ProbeError> {
    if let Some(problem) = crate::files::regular_file_problem(path, crate::limits::MAX_FILE_BYTES) {
        return Err(ProbeError::io(path, io::Error::new(io::ErrorKind::InvalidInput, problem)));
    }
    let mut magic = [0u8; 4];
    let got = {
        let (mut file, _) =
            crate::files::open_regular(path, crate::limits::MAX_FILE_BYTES).map_err(|e| ProbeError::io(path, e))?;
        read_up_to(&mut file, &mut magic).map_err(|e| ProbeError::io(path, e))?
    };
    let magic = &magic[..got];
    if magic.starts_with(b"#?") {
        hdr::read_hdr_planned(path, plan)
    } else if magic == EXR_MAGIC {
        exr_io::read_exr_planned(path, plan)
    } else {
        let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
        let text = match (got, ext.as_str()) {
            (0, _) => "empty file".to_string(),
            (_, "exr") => "not an OpenEXR file (bad magic)".to_string(),
            (_, "hdr" | "pic" | "rgbe") => {
                "not a Radiance HDR file (bad magic, expected #?RADIANCE or #?RGBE)".to_string()
            }
            _ => "unknown image format (neither Radiance HDR nor OpenEXR magic bytes)".to_string(),
        };
        Err(ProbeError::decode(path, DecodeProblem::BadMagic(text)))
    }
}

fn read_up_to(reader: &mut impl Read, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// A probe ready for the renderer: decoded, layout resolved, non-finite texels cleaned, and
/// box-reduced if it is larger than the renderer can use ([`reduce::reduced_size`]).
#[derive(Clone, Debug)]
pub struct LoadedProbe {
    /// The layout, given or detected.
    pub layout: Layout,
    /// For [`Layout::Faces`]: the six faces stacked vertically (+X, −X, +Y, −Y, +Z, −Z) as an
    /// N×6N image in the GPU cube convention.
    pub image: Image,
    /// What [`sanitize()`] replaced (already applied to `image`), counted in the file's samples.
    pub sanitize: SanitizeReport,
    /// The file it came from (for six face files: the +X face).
    pub source: PathBuf,
    /// The file's own width and height where `image` is a box reduction of it (for six faces:
    /// of the N×6N stack); `None` where `image` is the file at full resolution.
    pub reduced_from: Option<(u32, u32)>,
}

/// Load a probe from one file. `layout = None` detects it from the shape (see
/// [`detect_layout`]); an explicit layout is checked against the shape ([`validate_shape`]).
///
/// A probe over [`reduce::SOURCE_BUDGET_BYTES`] (128 MiB as f32 RGB, e.g. 8192×4096) is
/// box-reduced while it is decoded (to [`reduce::reduced_size`], e.g. 4096×2048), so a load
/// holds at most the reduced image, never the full one; [`LoadedProbe::reduced_from`] says so.
pub fn load_probe(path: &Path, layout: Option<Layout>) -> Result<LoadedProbe, ProbeError> {
    load_probe_with(path, layout, &reduce::reduced_size)
}

/// A size plan: the size a probe of this layout and size is decoded at.
type Plan<'a> = &'a dyn Fn(Layout, u32, u32) -> (u32, u32);

/// [`load_probe`] with the reduction rule given (tests reduce small images).
pub(crate) fn load_probe_with(path: &Path, layout: Option<Layout>, plan: Plan) -> Result<LoadedProbe, ProbeError> {
    let shape = |w, h| match layout {
        None => detect_layout(w, h),
        Some(layout) => validate_shape(layout, w, h),
    };
    // A shape the layout rejects is decoded whole (within MAX_PIXELS), so the error stays the
    // layout's, as for any other size.
    let target = load_image_planned(path, &|w, h| shape(w, h).map_or((w, h), |layout| plan(layout, w, h)))?;
    let (w, h) = target.source_size();
    let layout = shape(w, h).map_err(|problem| ProbeError::Layout { path: path.to_path_buf(), problem })?;
    let (image, report, reduced_from) = match target {
        Target::Full(mut image) => {
            let report = sanitize(&mut image);
            (image, report, None)
        }
        Target::Reduced(reducer) => {
            let (image, report) = reducer.finish(None);
            (image, report, Some((w, h)))
        }
    };
    Ok(LoadedProbe { layout, image, sanitize: report, source: path.to_path_buf(), reduced_from })
}

/// Face names in the order of `docs/conventions.md` (face index 0…5).
pub const FACE_NAMES: [&str; 6] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"];

/// Load a cube from six face files in the order +X, −X, +Y, −Y, +Z, −Z, each in the GPU
/// cube convention. All must be square and of one size. Faces whose N×6N stack is over
/// [`reduce::SOURCE_BUDGET_BYTES`] are each box-reduced while decoded, as [`load_probe`] does.
pub fn load_probe_faces(paths: &[PathBuf; 6]) -> Result<LoadedProbe, ProbeError> {
    load_probe_faces_with(paths, &reduce::reduced_size)
}

/// [`load_probe_faces`] with the reduction rule given (applied to the N×6N stack).
pub(crate) fn load_probe_faces_with(paths: &[PathBuf; 6], plan: Plan) -> Result<LoadedProbe, ProbeError> {
    let face_plan = |w: u32, h: u32| {
        if w == h {
            let n = plan(Layout::Faces, w, 6 * w).0;
            (n, n)
        } else {
            (w, h)
        }
    };
    let mut faces: Vec<Target> = Vec::with_capacity(6);
    for (k, path) in paths.iter().enumerate() {
        let face = load_image_planned(path, &face_plan)?;
        let (fw, fh) = face.source_size();
        let layout_err = |problem: String| ProbeError::Layout { path: path.clone(), problem };
        if fw != fh {
            return Err(layout_err(format!("cube face {} must be square, got {fw}x{fh}", FACE_NAMES[k])));
        }
        if let Some(first) = faces.first() {
            let (w0, h0) = first.source_size();
            if fw != w0 {
                return Err(layout_err(format!(
                    "cube face {} is {fw}x{fh} but face +X ({}) is {w0}x{h0}",
                    FACE_NAMES[k],
                    paths[0].display(),
                )));
            }
        }
        faces.push(face);
    }
    let source_n = faces[0].source_size().0;
    // All six are the same size, so all are whole or all reduced.
    let (mut images, report, reduced_from) = if faces.iter().all(|f| matches!(f, Target::Full(_))) {
        let images: Vec<Image> =
            faces.into_iter().map(|f| if let Target::Full(image) = f { image } else { unreachable!() }).collect();
        (images, None, None)
    } else {
        let reducers: Vec<reduce::Reducer> =
            faces.into_iter().map(|f| if let Target::Reduced(r) = f { r } else { unreachable!() }).collect();
        // +Inf becomes the largest finite value of the channel over all six faces, as when the
        // stack is sanitised whole.
        let inf_value: [f32; 3] = std::array::from_fn(|c| {
            reducers.iter().filter_map(|r| r.channel_max()[c]).reduce(f32::max).unwrap_or(sanitize::INF_FALLBACK)
        });
        let mut report = SanitizeReport::default();
        let mut images = Vec::with_capacity(6);
        for r in reducers {
            let (image, face_report) = r.finish(Some(inf_value));
            report.nan += face_report.nan;
            report.pos_inf += face_report.pos_inf;
            report.neg_inf += face_report.neg_inf;
            report.negative += face_report.negative;
            images.push(image);
        }
        (images, Some(report), Some((source_n, 6 * source_n)))
    };
    let n = images[0].width;
    check_dimensions(n as u64, 6 * n as u64).map_err(|p| ProbeError::decode(&paths[0], p))?;
    // Stacking is a plain concatenation: each face is N rows of N texels.
    let mut data = Vec::with_capacity(6 * (n as usize).pow(2));
    for face in &mut images {
        data.append(&mut face.data);
    }
    let mut image = Image { width: n, height: 6 * n, data };
    let report = match report {
        Some(report) => report,
        None => sanitize(&mut image),
    };
    Ok(LoadedProbe { layout: Layout::Faces, image, sanitize: report, source: paths[0].clone(), reduced_from })
}

/// Path of a test asset in the repository's `assets/` (credited in assets/CREDITS.md).
#[cfg(test)]
pub(crate) fn test_asset(rel: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel);
    assert!(path.exists(), "missing test asset {}", path.display());
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_path(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ibl-probe-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn load_image_dispatches_on_magic_not_extension() {
        // An RGBE file named .exr still loads as RGBE.
        let img = Image::from_fn(4, 2, |i, j| [i as f32, j as f32, 1.0]);
        let path = temp_path("really_rgbe.exr");
        write_hdr(&path, &img).unwrap();
        let back = load_image(&path).unwrap();
        assert_eq!((back.width, back.height), (4, 2));
        assert_eq!(back.data, img.data);
    }

    #[test]
    fn errors_are_one_line_starting_with_the_path() {
        let missing = Path::new("p.hdr");
        let e = load_image(missing).unwrap_err();
        assert_eq!(e.to_string(), "p.hdr: no such file");

        let garbage = temp_path("x.exr");
        std::fs::write(&garbage, b"this is not an image at all").unwrap();
        let e = load_image(&garbage).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: not an OpenEXR file (bad magic)", garbage.display()));

        let empty = temp_path("empty.bin");
        std::fs::write(&empty, b"").unwrap();
        let e = load_image(&empty).unwrap_err().to_string();
        assert!(e.ends_with(": empty file"), "{e}");

        let e = ProbeError::decode(Path::new("p.hdr"), DecodeProblem::BadSize { width: 20000, height: 20000 });
        assert_eq!(e.to_string(), "p.hdr: image is 20000x20000, larger than the 16384 limit");
        for e in [e, load_image(&garbage).unwrap_err()] {
            assert!(!e.to_string().contains('\n'));
        }
    }

    #[test]
    fn dimension_limits() {
        assert!(check_dimensions(16384, 8192).is_ok());
        assert!(check_dimensions(0, 10).is_err());
        assert!(check_dimensions(10, 0).is_err());
        assert!(check_dimensions(16385, 1).is_err());
        // 16384² = 2^28 pixels: each side is allowed, the product is not.
        let e = check_dimensions(16384, 16384).unwrap_err().to_string();
        assert!(e.contains("more than the 134217728 limit"), "{e}");
    }

    #[test]
    fn load_probe_detects_and_validates_layout() {
        let p = load_probe(&test_asset("probes/grace.hdr"), None).unwrap();
        assert_eq!(p.layout, Layout::LatLong);
        assert_eq!((p.image.width, p.image.height), (256, 128));
        assert!(p.sanitize.is_clean());

        let e = load_probe(&test_asset("probes/grace.hdr"), Some(Layout::VerticalCross)).unwrap_err().to_string();
        assert!(e.ends_with("layout 'cross' needs a 3:4 or 4:3 image, got 256x128"), "{e}");

        let e = load_probe(&test_asset("probes/rnl_probe.hdr"), None).unwrap_err().to_string();
        assert!(e.contains("square image is ambiguous"), "{e}");
        let p = load_probe(&test_asset("probes/rnl_probe.hdr"), Some(Layout::Angular)).unwrap();
        assert_eq!(p.layout, Layout::Angular);

        let p = load_probe(&test_asset("probes/StageEnvCube.exr"), None).unwrap();
        assert_eq!(p.layout, Layout::Strip);
    }

    #[test]
    fn load_probe_faces_stacks_and_checks_sizes() {
        let paths: [PathBuf; 6] = std::array::from_fn(|k| {
            let face = Image::from_fn(4, 4, |i, j| [k as f32, i as f32, j as f32]);
            let p = temp_path(&format!("face{k}.hdr"));
            write_hdr(&p, &face).unwrap();
            p
        });
        let cube = load_probe_faces(&paths).unwrap();
        assert_eq!(cube.layout, Layout::Faces);
        assert_eq!((cube.image.width, cube.image.height), (4, 24));
        // Face k occupies rows 4k..4k+3, so the first channel reads back k.
        for k in 0..6 {
            assert_eq!(cube.image.texel(1, 4 * k + 2), [k as f32, 1.0, 2.0]);
        }

        let mut bad = paths.clone();
        let odd = temp_path("odd_face.hdr");
        write_hdr(&odd, &Image::new(8, 8)).unwrap();
        bad[3] = odd.clone();
        let e = load_probe_faces(&bad).unwrap_err();
        assert_eq!(e.path(), odd.as_path());
        assert!(e.to_string().contains("cube face -Y is 8x8 but face +X"), "{e}");

        let rect = temp_path("rect_face.hdr");
        write_hdr(&rect, &Image::new(8, 4)).unwrap();
        bad[3] = rect.clone();
        let e = load_probe_faces(&bad).unwrap_err().to_string();
        assert!(e.contains("must be square, got 8x4"), "{e}");
    }

    /// Halve every cell edge (rounding up): the rule tests use on small images.
    fn halve(layout: Layout, w: u32, h: u32) -> (u32, u32) {
        let (cx, cy, n) = reduce::cells(layout, w, h).unwrap();
        (cx * n.div_ceil(2), cy * n.div_ceil(2))
    }

    #[test]
    fn normal_probes_are_not_reduced() {
        for rel in ["probes/grace.hdr", "probes/rooitou_park_1k.hdr"] {
            let p = load_probe(&test_asset(rel), None).unwrap();
            assert_eq!(p.reduced_from, None);
            assert_eq!(p.image, load_image(&test_asset(rel)).unwrap());
        }
    }

    #[test]
    fn streamed_reduction_equals_reducing_the_decoded_image() {
        // RLE scanlines, top to bottom: the streamed sums run in the same order, bit for bit.
        let path = test_asset("probes/grace.hdr");
        let p = load_probe_with(&path, None, &halve).unwrap();
        assert_eq!(p.reduced_from, Some((256, 128)));
        assert_eq!(p.layout, Layout::LatLong);
        assert_eq!(p.image, reduce::reduce_image(&load_image(&path).unwrap(), 128, 64));

        // A bottom-up, right-to-left flat file: same texels, summed in another order.
        let img = Image::from_fn(12, 6, |i, j| [i as f32 + 0.5, j as f32, (i * j) as f32 * 0.25]);
        let path = temp_path("flipped.hdr");
        let mut bytes = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n+Y 6 -X 12\n".to_vec();
        let flat = encode_hdr(&img);
        let pixels = &flat[flat.len() - 12 * 6 * 4..];
        for row in pixels.chunks_exact(12 * 4).rev() {
            for px in row.chunks_exact(4).rev() {
                bytes.extend_from_slice(px);
            }
        }
        std::fs::write(&path, bytes).unwrap();
        assert_eq!(load_image(&path).unwrap(), decode_hdr(&flat).unwrap());
        let p = load_probe_with(&path, None, &halve).unwrap();
        assert_eq!((p.image.width, p.image.height, p.reduced_from), (6, 3, Some((12, 6))));
        let expected = reduce::reduce_image(&decode_hdr(&flat).unwrap(), 6, 3);
        for (a, b) in p.image.data.iter().zip(&expected.data) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-6 * b[c].max(1.0), "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn streamed_exr_reduction_sanitizes_like_the_full_image() {
        let mut img = Image::from_fn(16, 8, |i, j| [i as f32, j as f32 * 0.5, 2.0]);
        img.data[3] = [f32::NAN, f32::INFINITY, -1.0];
        img.data[77] = [100.0, f32::NEG_INFINITY, f32::INFINITY];
        let path = temp_path("odd.exr");
        write_exr_rgb_f32(&path, 16, 8, &img.data).unwrap();
        let whole = load_probe(&path, None).unwrap();
        assert_eq!(whole.reduced_from, None);
        let p = load_probe_with(&path, None, &halve).unwrap();
        assert_eq!(p.reduced_from, Some((16, 8)));
        assert_eq!(p.sanitize, whole.sanitize);
        assert_eq!(p.sanitize.total(), 5);
        let expected = reduce::reduce_image(&whole.image, 8, 4);
        for (a, b) in p.image.data.iter().zip(&expected.data) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() <= 1e-6 * b[c].max(1.0), "{a:?} vs {b:?}");
            }
        }
        // Block (2..4, 0..2): NaN → 0 in red, +Inf → 3.5 (the green maximum) in green, −1 → 0
        // in blue, then the plain average.
        assert_eq!(p.image.texel(1, 0), [(2.0 + 0.0 + 2.0 + 3.0) / 4.0, (0.0 + 3.5 + 0.5 + 0.5) / 4.0, 1.5]);
    }

    #[test]
    fn reduced_faces_are_stacked_and_share_the_inf_replacement() {
        let paths: [PathBuf; 6] = std::array::from_fn(|k| {
            let mut face = Image::from_fn(4, 4, |i, j| [k as f32, i as f32, j as f32]);
            if k == 2 {
                face.data[0] = [f32::INFINITY, 0.0, 0.0];
            }
            let p = temp_path(&format!("big_face{k}.exr"));
            write_exr_rgb_f32(&p, 4, 4, &face.data).unwrap();
            p
        });
        let whole = load_probe_faces(&paths).unwrap();
        assert_eq!(whole.reduced_from, None);
        let cube = load_probe_faces_with(&paths, &halve).unwrap();
        assert_eq!((cube.image.width, cube.image.height, cube.reduced_from), (2, 12, Some((4, 24))));
        assert_eq!(cube.sanitize, whole.sanitize);
        // +Inf in face 2 becomes 5, the red maximum over all six faces (face 5), as when the
        // stack is sanitised whole; then each 2×2 block is averaged.
        assert_eq!(cube.image.texel(0, 4), [(5.0 + 2.0 * 3.0) / 4.0, 0.5, 0.5]);
        for k in 0..6u32 {
            assert_eq!(cube.image.texel(1, 2 * k + 1)[1], 2.5, "face {k}");
        }
        let mut bad = paths.clone();
        let odd = temp_path("big_odd_face.hdr");
        write_hdr(&odd, &Image::new(8, 8)).unwrap();
        bad[3] = odd;
        let e = load_probe_faces_with(&bad, &halve).unwrap_err().to_string();
        assert!(e.contains("cube face -Y is 8x8 but face +X"), "{e}");
    }

    #[test]
    fn a_probe_too_large_for_any_load_is_a_one_line_error() {
        // Over MAX_DIMENSION: refused from the header, before anything is allocated.
        let path = temp_path("huge.hdr");
        std::fs::write(&path, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 10000 +X 20000\n").unwrap();
        let e = load_probe(&path, None).unwrap_err().to_string();
        assert_eq!(e, format!("{}: image is 20000x10000, larger than the 16384 limit", path.display()));
        // 16384² is over MAX_PIXELS for a whole image, but a square probe is reduced while it is
        // decoded: the header passes, and a file with no pixels is a truncation error.
        let path = temp_path("square16k.hdr");
        std::fs::write(&path, b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 16384 +X 16384\n").unwrap();
        let e = load_probe(&path, Some(Layout::Angular)).unwrap_err().to_string();
        assert_eq!(e, format!("{}: truncated at scanline 0 of 16384", path.display()));
        let e = load_image(&path).unwrap_err().to_string();
        assert!(e.ends_with("image is 16384x16384, 268435456 pixels, more than the 134217728 limit"), "{e}");
    }
}
