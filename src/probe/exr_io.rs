//! OpenEXR reading (via the `exr` crate) and float-RGB writing for frame dumps.
//!
//! Reading takes the first layer with R, G and B channels, at its largest resolution level
//! (mip- and rip-mapped files), from scanline or tiled files, half, float or uint samples,
//! any compression the crate supports. Alpha and other channels are ignored.
//!
//! The header's claimed size is checked before the decoder allocates for it. The crate has
//! been seen to panic on malformed input in the past, so decoding runs single-threaded (a panic
//! on one of its worker threads would abort the process instead of unwinding) inside
//! `catch_unwind` as a last resort, reported as "malformed OpenEXR file". The library leaves
//! the process's panic hook alone: such a panic is still printed by whatever hook the program
//! installed (the `ibl` binary's prints one line). 450 mutated files (byte flips, truncations)
//! decoded without one.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Cursor, Read, Seek, SeekFrom, Write};
use std::panic::{self, AssertUnwindSafe};
use std::path::Path;

use exr::prelude::{self as x, ReadChannels, ReadLayers, WritableImage};

use super::reduce::Target;
use super::{check_dimensions, check_sides, read_up_to, DecodeProblem, Image, ProbeError, EXR_MAGIC};

/// Compression for [`write_exr_rgb_f32_to`]. Both are lossless.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ExrCompression {
    /// Uncompressed.
    None,
    /// zlib over blocks of 16 scanlines (`ZIP_COMPRESSION`).
    #[default]
    Zip,
}

/// Read and decode an OpenEXR file.
pub fn read_exr(path: &Path) -> Result<Image, ProbeError> {
    match read_exr_planned(path, &|w, h| (w, h))? {
        Target::Full(image) => Ok(image),
        Target::Reduced(_) => unreachable!("the plan keeps the size"),
    }
}

/// Read an OpenEXR file into the full image or, where `plan(width, height)` asks for a smaller
/// size, a box reduction of it: the decoder hands over one block of texels at a time, so the
/// full-resolution image is never held, and any size up to `MAX_DIMENSION` a side is accepted.
pub(crate) fn read_exr_planned(path: &Path, plan: &dyn Fn(u32, u32) -> (u32, u32)) -> Result<Target, ProbeError> {
    let (file, _) =
        crate::files::open_regular(path, crate::limits::MAX_FILE_BYTES).map_err(|e| ProbeError::io(path, e))?;
    decode_exr_from(BufReader::new(file), plan).map_err(|p| ProbeError::decode(path, p))
}

/// Decode an OpenEXR file held in memory.
pub fn decode_exr(bytes: &[u8]) -> Result<Image, DecodeProblem> {
    match decode_exr_from(Cursor::new(bytes), &|w, h| (w, h))? {
        Target::Full(image) => Ok(image),
        Target::Reduced(_) => unreachable!("the plan keeps the size"),
    }
}

fn decode_exr_from(
    mut reader: impl Read + Seek,
    plan: &dyn Fn(u32, u32) -> (u32, u32),
) -> Result<Target, DecodeProblem> {
    let mut magic = [0u8; 4];
    let got = read_up_to(&mut reader, &mut magic).map_err(read_error)?;
    if got < 4 || magic != EXR_MAGIC {
        return Err(DecodeProblem::BadMagic("not an OpenEXR file (bad magic)".to_string()));
    }
    reader.seek(SeekFrom::Start(0)).map_err(read_error)?;

    catch_decoder_panic(move || {
        // Check the header's claimed size before the decoder allocates for it.
        let meta = x::MetaData::read_from_buffered(&mut reader, false).map_err(exr_problem)?;
        let has = |h: &exr::meta::header::Header, name: &str| h.channels.list.iter().any(|c| c.name.eq(name));
        let header =
            meta.headers.iter().find(|h| !h.deep && has(h, "R") && has(h, "G") && has(h, "B")).ok_or_else(|| {
                // Debug-quoted: names are arbitrary bytes and the message must stay one line.
                let names: Vec<String> = meta
                    .headers
                    .iter()
                    .flat_map(|h| h.channels.list.iter().map(|c| format!("{:?}", c.name.to_string())))
                    .collect();
                DecodeProblem::Unsupported(format!(
                    "no layer with R, G and B channels (channels: {})",
                    names.join(", ")
                ))
            })?;
        let size = header.layer_size;
        let (w, h) = (size.width() as u64, size.height() as u64);
        check_sides(w, h)?;
        // Kept whole unless the plan reduces it: then the pixel count must fit memory.
        let keep = |w: usize, h: usize| plan(w as u32, h as u32) == (w as u32, h as u32);
        if keep(size.width(), size.height()) {
            check_dimensions(w, h)?;
        }

        reader.seek(SeekFrom::Start(0)).map_err(read_error)?;
        let image = x::read()
            .no_deep_data()
            .largest_resolution_level()
            .rgb_channels(
                |size, _channels| {
                    // The decoder's layer is the header checked above (the first with R, G, B);
                    // anything else is refused after decoding.
                    if (size.width() as u64, size.height() as u64) == (w, h) {
                        Target::new(size.width() as u32, size.height() as u32, plan)
                    } else {
                        Target::Full(Image { width: 0, height: 0, data: Vec::new() })
                    }
                },
                |target: &mut Target, pos, (r, g, b): (f32, f32, f32)| {
                    target.put_texel(pos.x() as u32, pos.y() as u32, [r, g, b]);
                },
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(&mut reader)
            .map_err(exr_problem)?;

        let layer = image.layer_data;
        let (lw, lh) = (layer.size.width() as u64, layer.size.height() as u64);
        let target = layer.channel_data.pixels;
        if (lw, lh) != (w, h) || target.source_size() != (w as u32, h as u32) {
            return Err(DecodeProblem::Invalid("decoded layer size does not match the header".into()));
        }
        Ok(target)
    })?
}

fn read_error(e: io::Error) -> DecodeProblem {
    DecodeProblem::Invalid(format!("read error: {e}"))
}

fn exr_problem(e: x::Error) -> DecodeProblem {
    match e {
        x::Error::NotSupported(msg) => {
            DecodeProblem::Unsupported(format!("unsupported OpenEXR feature: {}", first_line(&msg)))
        }
        // The crate reports a short read as "reference to missing bytes".
        x::Error::Invalid(msg) if msg.contains("missing bytes") => {
            DecodeProblem::Invalid("truncated OpenEXR file (reference to missing bytes)".into())
        }
        x::Error::Invalid(msg) => DecodeProblem::Invalid(format!("invalid OpenEXR file: {}", first_line(&msg))),
        x::Error::Io(e) => read_error(e),
        x::Error::Aborted => DecodeProblem::Invalid("OpenEXR decoding aborted".into()),
    }
}

fn first_line(s: &str) -> String {
    s.lines().next().unwrap_or("").trim().to_string()
}

/// Run `f`, turning a panic into [`DecodeProblem::MalformedExr`].
fn catch_decoder_panic<T>(f: impl FnOnce() -> T) -> Result<T, DecodeProblem> {
    let result = panic::catch_unwind(AssertUnwindSafe(f));
    result.map_err(|payload| {
        let text = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".to_string());
        DecodeProblem::MalformedExr(first_line(&text))
    })
}

fn invalid_input(msg: String) -> io::Error {
    io::Error::new(io::ErrorKind::InvalidInput, msg)
}

/// Write float RGB (row-major, row 0 on top) as a scanline OpenEXR to any seekable writer.
/// The bytes depend only on the arguments (no time or host attributes, blocks in increasing
/// order), so a frame dump can be compared byte for byte. For atomic files write to a temp
/// file (or [`encode_exr_rgb_f32`]) and rename.
pub fn write_exr_rgb_f32_to<W: Write + Seek>(
    writer: W,
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
    compression: ExrCompression,
) -> io::Result<()> {
    check_dimensions(width as u64, height as u64).map_err(|p| invalid_input(p.to_string()))?;
    let (w, h) = (width as usize, height as usize);
    if pixels.len() != w * h {
        return Err(invalid_input(format!("{} pixels given for a {width}x{height} image", pixels.len())));
    }
    let channels = x::SpecificChannels::rgb(|pos: x::Vec2<usize>| {
        let [r, g, b] = pixels[pos.y() * w + pos.x()];
        (r, g, b)
    });
    let encoding = x::Encoding {
        compression: match compression {
            ExrCompression::None => x::Compression::Uncompressed,
            ExrCompression::Zip => x::Compression::ZIP16,
        },
        blocks: x::Blocks::ScanLines,
        // Increasing order makes the parallel compressor emit blocks deterministically.
        line_order: x::LineOrder::Increasing,
    };
    x::Image::from_encoded_channels((w, h), encoding, channels).write().to_buffered(writer).map_err(|e| match e {
        x::Error::Io(e) => e,
        other => io::Error::other(other.to_string()),
    })
}

/// [`write_exr_rgb_f32_to`] into memory.
pub fn encode_exr_rgb_f32(
    width: u32,
    height: u32,
    pixels: &[[f32; 3]],
    compression: ExrCompression,
) -> io::Result<Vec<u8>> {
    let mut out = Cursor::new(Vec::new());
    write_exr_rgb_f32_to(&mut out, width, height, pixels, compression)?;
    Ok(out.into_inner())
}

/// Write a ZIP-compressed float RGB OpenEXR file.
pub fn write_exr_rgb_f32(path: &Path, width: u32, height: u32, pixels: &[[f32; 3]]) -> Result<(), ProbeError> {
    let file = File::create(path).map_err(|e| ProbeError::io(path, e))?;
    let mut out = BufWriter::new(file);
    write_exr_rgb_f32_to(&mut out, width, height, pixels, ExrCompression::Zip)
        .and_then(|()| out.flush())
        .map_err(|e| ProbeError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::{load_image, test_asset};

    fn test_pixels(w: u32, h: u32) -> Vec<[f32; 3]> {
        (0..w * h)
            .map(|k| {
                let k = k as f32;
                [k * 0.1, (k * 0.37).sin() * 1e3, 1.0 / (k + 1.0) + f32::EPSILON * k]
            })
            .collect()
    }

    #[test]
    fn stage_latlong_decodes() {
        let img = read_exr(&test_asset("probes/StageEnvLatLong.exr")).unwrap();
        assert_eq!((img.width, img.height), (1000, 500));
        assert!(img.data.iter().flatten().all(|c| c.is_finite()));
        let max = img.max_value();
        assert!((max - 4096.0).abs() < 1.0, "max {max}");
    }

    #[test]
    fn stage_cube_decodes() {
        let img = load_image(&test_asset("probes/StageEnvCube.exr")).unwrap();
        assert_eq!((img.width, img.height), (256, 1536));
        assert!(img.max_value() > 100.0);
    }

    #[test]
    fn round_trip_is_exact_and_deterministic() {
        let (w, h) = (37, 21);
        let px = test_pixels(w, h);
        for compression in [ExrCompression::None, ExrCompression::Zip] {
            let a = encode_exr_rgb_f32(w, h, &px, compression).unwrap();
            let b = encode_exr_rgb_f32(w, h, &px, compression).unwrap();
            assert_eq!(a, b, "{compression:?}: same data must give the same bytes");
            let back = decode_exr(&a).unwrap();
            assert_eq!((back.width, back.height), (w, h));
            // Bitwise equality: f32 channels are stored losslessly.
            let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&back.data), bits(&px), "{compression:?}");
        }
        let zip = encode_exr_rgb_f32(w, h, &vec![[1.0; 3]; (w * h) as usize], ExrCompression::Zip).unwrap();
        let raw = encode_exr_rgb_f32(w, h, &vec![[1.0; 3]; (w * h) as usize], ExrCompression::None).unwrap();
        assert!(zip.len() < raw.len() / 4, "ZIP must actually compress");

        // The path variant writes the same bytes.
        let path = std::env::temp_dir().join(format!("ibl-exr-{}.exr", std::process::id()));
        write_exr_rgb_f32(&path, w, h, &px).unwrap();
        let on_disk = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(on_disk, encode_exr_rgb_f32(w, h, &px, ExrCompression::Zip).unwrap());
    }

    #[test]
    fn writer_rejects_bad_arguments() {
        assert!(encode_exr_rgb_f32(4, 4, &[[0.0; 3]; 15], ExrCompression::Zip).is_err());
        assert!(encode_exr_rgb_f32(0, 4, &[], ExrCompression::Zip).is_err());
    }

    #[test]
    fn garbage_and_truncated_exr_are_errors() {
        assert!(matches!(decode_exr(b"not exr"), Err(DecodeProblem::BadMagic(_))));
        assert!(matches!(decode_exr(b""), Err(DecodeProblem::BadMagic(_))));

        // Magic followed by noise.
        let mut seed = 99u32;
        let mut garbage = EXR_MAGIC.to_vec();
        garbage.extend((0..2000).map(|_| {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 24) as u8
        }));
        assert!(decode_exr(&garbage).is_err());

        // Real files cut short, and a written file with damaged pixel data.
        let real = std::fs::read(test_asset("probes/StageEnvLatLong.exr")).unwrap();
        // Level 0 (the only one we read) is the first ~73% of the tiles; a cut after it only
        // loses smaller mip levels and still decodes.
        for cut in [4, 20, 300, 1000, real.len() / 3, real.len() * 7 / 10] {
            let e = decode_exr(&real[..cut]).unwrap_err().to_string();
            assert!(e.contains("truncated OpenEXR file"), "cut at {cut}: {e}");
        }
        assert_eq!(decode_exr(&real[..real.len() - 1]).unwrap().width, 1000);
        let mut ours = encode_exr_rgb_f32(16, 16, &test_pixels(16, 16), ExrCompression::Zip).unwrap();
        for (k, byte) in ours.iter_mut().enumerate().skip(400) {
            *byte = byte.wrapping_add(k as u8) ^ 0x5a;
        }
        let e = decode_exr(&ours).unwrap_err().to_string();
        assert!(e.starts_with("invalid OpenEXR file"), "{e}");
        for cut in (8..ours.len()).step_by(37) {
            assert!(decode_exr(&ours[..cut]).is_err());
        }
    }

    #[test]
    fn header_size_is_checked_before_decoding() {
        let mut bytes = encode_exr_rgb_f32(16, 16, &test_pixels(16, 16), ExrCompression::None).unwrap();
        // dataWindow is a box2i (xmin, ymin, xmax, ymax as i32) after its name, type and size.
        let key = b"dataWindow\0box2i\0";
        let at = bytes.windows(key.len()).position(|w| w == key).unwrap() + key.len() + 4;
        bytes[at + 8..at + 12].copy_from_slice(&19_999i32.to_le_bytes());
        let e = decode_exr(&bytes).unwrap_err();
        assert_eq!(e.to_string(), "image is 20000x16, larger than the 16384 limit");
    }

    #[test]
    fn panics_become_errors() {
        let r: Result<(), _> = catch_decoder_panic(|| panic!("index out of bounds\nmore"));
        assert_eq!(r.unwrap_err().to_string(), "malformed OpenEXR file (decoder panicked: index out of bounds)");
        // The previous hook is back: a normal closure is untouched.
        assert_eq!(catch_decoder_panic(|| 5).unwrap(), 5);
    }

    #[test]
    fn exr_path_errors_name_the_file() {
        let e = read_exr(Path::new("missing.exr")).unwrap_err();
        assert_eq!(e.to_string(), "missing.exr: no such file");
    }
}
