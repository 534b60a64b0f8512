//! Radiance RGBE (`.hdr`) reader and writer.
//!
//! Reader: magic `#?RADIANCE` or `#?RGBE`; any other header lines (comments, a repeated
//! magic, `PRIMARIES=`, `GAMMA=`, `SOFTWARE=`, …) are skipped. `EXPOSURE=` is ignored too:
//! it records how pixel values were scaled after capture, and light probes are used in file
//! units (as most readers do, e.g. stb_image). `FORMAT` must be
//! `32-bit_rle_rgbe` (the default when absent). Scanlines may be new-style RLE, flat, or
//! old-style RLE. The resolution line may flip either axis (`±Y H ±X W`); column-major
//! (`±X W ±Y H`) files are rejected.
//!
//! Texel value: `m · 2^(e − 136)` (exponent e, mantissa m), as Walter's rgbe.c, stb_image
//! and FreeImage do. Radiance itself adds 0.5 to m; we do not, so that [0, 1] stays in
//! [0, 1] and black channels stay exactly 0.
//!
//! Files are read streaming, about 1 MiB at a time, and decoded scanline by scanline into the
//! full image or, for a probe too large to keep ([`super::reduce`]), straight into its box
//! reduction, so a 16384×8192 file never occupies memory at full resolution.

use std::io::{self, Read};
use std::path::Path;

use super::reduce::Target;
use super::{check_dimensions, check_sides, DecodeProblem, Image, ProbeError};

/// Read and decode an RGBE file.
pub fn read_hdr(path: &Path) -> Result<Image, ProbeError> {
    match read_hdr_planned(path, &|w, h| (w, h))? {
        Target::Full(image) => Ok(image),
        Target::Reduced(_) => unreachable!("the plan keeps the size"),
    }
}

/// Read an RGBE file streaming (about 1 MiB of the file in memory at a time), into the full
/// image or, where `plan(width, height)` asks for a smaller size, a box reduction of it: then
/// the full-resolution image is never held, and any size up to `MAX_DIMENSION` on each side is
/// accepted.
pub(crate) fn read_hdr_planned(path: &Path, plan: &dyn Fn(u32, u32) -> (u32, u32)) -> Result<Target, ProbeError> {
    let (file, _) =
        crate::files::open_regular(path, crate::limits::MAX_FILE_BYTES).map_err(|e| ProbeError::io(path, e))?;
    let mut src = ReadSource { reader: file, buf: Vec::new(), start: 0, eof: false };
    decode_into(&mut src, plan).map_err(|e| match e {
        HdrError::Io(e) => ProbeError::io(path, e),
        HdrError::Decode(p) => ProbeError::decode(path, p),
    })
}

/// Decode an RGBE file held in memory. Trailing bytes after the last scanline are ignored.
pub fn decode_hdr(bytes: &[u8]) -> Result<Image, DecodeProblem> {
    decode_hdr_counted(bytes).map(|(image, _)| image)
}

/// Pixel storage order given by the resolution line.
struct Orientation {
    width: u32,
    height: u32,
    /// `+Y`: the first scanline is the bottom row.
    bottom_up: bool,
    /// `-X`: each scanline runs right to left.
    right_to_left: bool,
}

/// Decode, also returning how many bytes the header and pixels used (tests check that a
/// real file is consumed exactly).
pub(crate) fn decode_hdr_counted(bytes: &[u8]) -> Result<(Image, usize), DecodeProblem> {
    let mut src = SliceSource { bytes, pos: 0 };
    match decode_into(&mut src, &|w, h| (w, h)) {
        Ok(Target::Full(image)) => Ok((image, src.pos)),
        Ok(Target::Reduced(_)) => unreachable!("the plan keeps the size"),
        Err(HdrError::Decode(p)) => Err(p),
        Err(HdrError::Io(e)) => Err(DecodeProblem::Invalid(format!("read error: {e}"))),
    }
}

enum HdrError {
    Io(io::Error),
    Decode(DecodeProblem),
}

impl From<io::Error> for HdrError {
    fn from(e: io::Error) -> HdrError {
        HdrError::Io(e)
    }
}

impl From<DecodeProblem> for HdrError {
    fn from(p: DecodeProblem) -> HdrError {
        HdrError::Decode(p)
    }
}

/// The bytes of a file, read ahead only as far as the decoder asks.
trait Source {
    /// The unread bytes: at least `want` of them unless the input ends sooner.
    fn peek(&mut self, want: usize) -> io::Result<&[u8]>;
    /// Mark `n` bytes (of those `peek` returned) as read.
    fn consume(&mut self, n: usize);
}

struct SliceSource<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl Source for SliceSource<'_> {
    fn peek(&mut self, _want: usize) -> io::Result<&[u8]> {
        Ok(&self.bytes[self.pos..])
    }
    fn consume(&mut self, n: usize) {
        self.pos += n;
    }
}

/// A window onto a reader: holds the unread bytes of the current request plus up to
/// [`READ_CHUNK`] more.
struct ReadSource<R> {
    reader: R,
    buf: Vec<u8>,
    start: usize,
    eof: bool,
}

const READ_CHUNK: usize = 1 << 20;

impl<R: Read> Source for ReadSource<R> {
    fn peek(&mut self, want: usize) -> io::Result<&[u8]> {
        if self.buf.len() - self.start < want && !self.eof {
            self.buf.drain(..self.start);
            self.start = 0;
            while self.buf.len() < want && !self.eof {
                let len = self.buf.len();
                self.buf.resize(len + READ_CHUNK.max(want - len), 0);
                let got = self.reader.read(&mut self.buf[len..]);
                self.buf.truncate(len + *got.as_ref().unwrap_or(&0));
                match got {
                    Ok(0) => self.eof = true,
                    Ok(_) => {}
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(e) => return Err(e),
                }
            }
        }
        Ok(&self.buf[self.start..])
    }
    fn consume(&mut self, n: usize) {
        self.start += n;
    }
}

/// Longest a valid scanline of `width` pixels can be, in bytes: new-style RLE at worst takes
/// 2 bytes a sample (one-byte dumps), 8·w + 4; flat or old-style RLE at most 4 run markers per
/// literal pixel (the fifth overflows the shift), 20·w + 16. Reading this far ahead is enough
/// to decode any scanline; fewer bytes are available only at the end of the file.
fn max_scanline_bytes(width: usize) -> usize {
    24 * width + 64
}

fn decode_into(src: &mut impl Source, plan: &dyn Fn(u32, u32) -> (u32, u32)) -> Result<Target, HdrError> {
    let orient = parse_header(src)?;
    let (w, h) = (orient.width as usize, orient.height as usize);
    if plan(orient.width, orient.height) == (orient.width, orient.height) {
        // Kept whole: allocation is bounded by check_dimensions; a lying header costs at most that.
        check_dimensions(orient.width as u64, orient.height as u64)?;
    }
    let mut target = Target::new(orient.width, orient.height, plan);

    let mut scanline = vec![[0u8; 4]; w];
    let mut texels = vec![[0.0f32; 3]; w];
    // Old-style runs repeat the previous pixel, which may sit on the previous scanline.
    let mut previous: Option<[u8; 4]> = None;
    for row in 0..h {
        let truncated = DecodeProblem::Truncated { scanline: row as u32, height: h as u32 };
        let rest = src.peek(max_scanline_bytes(w))?;
        let used = if is_new_rle_start(rest, w) {
            read_new_rle(rest, &mut scanline, row).map_err(|e| e.unwrap_or(truncated))?
        } else {
            read_flat_or_old_rle(rest, &mut scanline, &mut previous, row).map_err(|e| e.unwrap_or(truncated))?
        };
        src.consume(used);
        if let Some(last) = scanline.last() {
            previous = Some(*last);
        }

        let dst_row = if orient.bottom_up { h - 1 - row } else { row };
        for (x, rgbe) in scanline.iter().enumerate() {
            let dst_x = if orient.right_to_left { w - 1 - x } else { x };
            texels[dst_x] = rgbe_to_rgb(*rgbe);
        }
        target.put_row(dst_row as u32, &texels);
    }
    Ok(target)
}

#[inline]
fn rgbe_to_rgb([r, g, b, e]: [u8; 4]) -> [f32; 3] {
    if e == 0 {
        return [0.0; 3];
    }
    // 2^(e − 136) built from its f64 bit pattern: exact, and always normal in f64.
    let scale = f64::from_bits((e as u64 + 1023 - 136) << 52);
    [r, g, b].map(|m| (m as f64 * scale) as f32)
}

/// Encode one linear RGB value. RGBE cannot hold negative or non-finite values: those
/// channels are written as 0; values above ~1.7e38 saturate.
#[inline]
fn rgb_to_rgbe(rgb: [f32; 3]) -> [u8; 4] {
    let c = rgb.map(|v| if v.is_finite() && v > 0.0 { v.min(1.7e38) as f64 } else { 0.0 });
    let max = c[0].max(c[1]).max(c[2]);
    if max < 1e-38 {
        return [0; 4];
    }
    // frexp: max = f · 2^e with f in [0.5, 1), read from the f64 exponent bits.
    let e = ((max.to_bits() >> 52) & 0x7ff) as i32 - 1022;
    // Mantissas are c · 2^(8 − e), the largest in [128, 256); rounding may reach 256.
    let scale = f64::from_bits(((1023 + 8 - e) as u64) << 52);
    let m = c.map(|v| (v * scale + 0.5).floor().min(255.0) as u8);
    [m[0], m[1], m[2], (e + 128) as u8]
}

fn parse_header(src: &mut impl Source) -> Result<Orientation, HdrError> {
    let first =
        next_line(src)?.ok_or_else(|| DecodeProblem::BadMagic("not a Radiance HDR file (bad magic)".to_string()))?;
    if first != b"#?RADIANCE" && first != b"#?RGBE" {
        let shown = String::from_utf8_lossy(&first[..first.len().min(40)]).into_owned();
        return Err(DecodeProblem::BadMagic(format!(
            "not a Radiance HDR file (magic {shown:?}, expected #?RADIANCE or #?RGBE)"
        ))
        .into());
    }
    // Header lines up to the empty line; only FORMAT matters to us.
    loop {
        let line = next_line(src)?
            .ok_or_else(|| DecodeProblem::Invalid("truncated header (no empty line before the resolution)".into()))?;
        if line.is_empty() {
            break;
        }
        if let Some(format) = line.strip_prefix(b"FORMAT=") {
            match format.trim_ascii() {
                b"32-bit_rle_rgbe" => {}
                b"32-bit_rle_xyze" => {
                    return Err(DecodeProblem::Unsupported("XYZE not supported".into()).into());
                }
                other => {
                    return Err(DecodeProblem::Unsupported(format!(
                        "pixel format {:?} not supported",
                        String::from_utf8_lossy(other)
                    ))
                    .into());
                }
            }
        }
    }
    let res = next_line(src)?.ok_or_else(|| DecodeProblem::Invalid("truncated header (no resolution line)".into()))?;
    Ok(parse_resolution(&res)?)
}

fn parse_resolution(line: &[u8]) -> Result<Orientation, DecodeProblem> {
    let text = String::from_utf8_lossy(line);
    let bad = || DecodeProblem::Invalid(format!("bad resolution line {:?}", truncate(&text, 60)));
    let tokens: Vec<&str> = text.split_ascii_whitespace().collect();
    let [axis1, n1, axis2, n2] = tokens[..] else {
        return Err(bad());
    };
    // Parse as u64 so that "-Y 99999999999 +X 1" reports the size, not a parse error.
    let n1: u64 = n1.parse().map_err(|_| bad())?;
    let n2: u64 = n2.parse().map_err(|_| bad())?;
    match (axis1, axis2) {
        ("-Y" | "+Y", "+X" | "-X") => {
            // Sides only: the pixel count matters where the image is kept whole (decode_into).
            check_sides(n2, n1)?;
            Ok(Orientation {
                width: n2 as u32,
                height: n1 as u32,
                bottom_up: axis1 == "+Y",
                right_to_left: axis2 == "-X",
            })
        }
        ("+X" | "-X", "+Y" | "-Y") => Err(DecodeProblem::Unsupported(format!(
            "column-major resolution line {:?} not supported (expected -Y H +X W)",
            truncate(&text, 60)
        ))),
        _ => Err(bad()),
    }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

/// Longest header line read, terminator included: refusing absurdly long lines keeps garbage
/// from being scanned.
const MAX_HEADER_LINE: usize = 64 * 1024;

/// Next `\n`-terminated line without the terminator (and without a trailing `\r`). `None` when
/// no terminated line is left, which makes a cut header an error.
fn next_line(src: &mut impl Source) -> io::Result<Option<Vec<u8>>> {
    let rest = src.peek(MAX_HEADER_LINE)?;
    let limit = rest.len().min(MAX_HEADER_LINE);
    let Some(end) = rest[..limit].iter().position(|&b| b == b'\n') else {
        return Ok(None);
    };
    let line = &rest[..end];
    let line = line.strip_suffix(b"\r").unwrap_or(line).to_vec();
    src.consume(end + 1);
    Ok(Some(line))
}

/// New-style RLE scanlines begin with (2, 2, hi, lo) where hi·256 + lo is the width and the
/// high bit of hi is clear. Widths outside 8..=0x7fff are always stored flat.
fn is_new_rle_start(rest: &[u8], width: usize) -> bool {
    (8..=0x7fff).contains(&width) && rest.len() >= 4 && rest[0] == 2 && rest[1] == 2 && rest[2] & 0x80 == 0
}

/// Returns bytes used. `Err(None)` means the data ran out (the caller names the scanline).
fn read_new_rle(rest: &[u8], scanline: &mut [[u8; 4]], row: usize) -> Result<usize, Option<DecodeProblem>> {
    let w = scanline.len();
    let declared = (rest[2] as usize) << 8 | rest[3] as usize;
    if declared != w {
        return Err(Some(DecodeProblem::Invalid(format!(
            "scanline {row}: RLE length {declared} does not match width {w}"
        ))));
    }
    let mut pos = 4;
    // Channels are stored one after another, each as runs and literal dumps.
    for channel in 0..4 {
        let mut x = 0;
        while x < w {
            let &count = rest.get(pos).ok_or(None)?;
            pos += 1;
            if count > 128 {
                let run = (count - 128) as usize;
                let &value = rest.get(pos).ok_or(None)?;
                pos += 1;
                if x + run > w {
                    return Err(Some(bad_run(row)));
                }
                for px in &mut scanline[x..x + run] {
                    px[channel] = value;
                }
                x += run;
            } else {
                let dump = count as usize;
                if dump == 0 || x + dump > w {
                    return Err(Some(bad_run(row)));
                }
                let values = rest.get(pos..pos + dump).ok_or(None)?;
                pos += dump;
                for (px, &value) in scanline[x..x + dump].iter_mut().zip(values) {
                    px[channel] = value;
                }
                x += dump;
            }
        }
    }
    Ok(pos)
}

fn bad_run(row: usize) -> DecodeProblem {
    DecodeProblem::Invalid(format!("scanline {row}: RLE run overruns the scanline"))
}

/// Flat pixels, possibly with old-style runs: (1, 1, 1, n) repeats the previous pixel
/// n << shift times, with shift growing by 8 for each consecutive run marker.
fn read_flat_or_old_rle(
    rest: &[u8],
    scanline: &mut [[u8; 4]],
    previous: &mut Option<[u8; 4]>,
    row: usize,
) -> Result<usize, Option<DecodeProblem>> {
    let w = scanline.len();
    let mut pos = 0;
    let mut x = 0;
    let mut shift = 0u32;
    while x < w {
        let px: [u8; 4] = rest.get(pos..pos + 4).ok_or(None)?.try_into().unwrap();
        pos += 4;
        if px[0] == 1 && px[1] == 1 && px[2] == 1 {
            let repeat = (px[3] as usize).checked_shl(shift).unwrap_or(usize::MAX);
            let prev = match (x, *previous) {
                (0, Some(p)) => p,
                (0, None) => return Err(Some(bad_run(row))),
                _ => scanline[x - 1],
            };
            if shift > 24 || repeat > w - x {
                return Err(Some(bad_run(row)));
            }
            scanline[x..x + repeat].fill(prev);
            x += repeat;
            shift += 8;
        } else {
            scanline[x] = px;
            x += 1;
            shift = 0;
        }
    }
    Ok(pos)
}

/// Encode as flat (uncompressed) RGBE, top row first. Flat output is unambiguous: a
/// normalised pixel's largest mantissa is ≥ 128, so no pixel looks like an RLE marker.
pub fn encode_hdr(image: &Image) -> Vec<u8> {
    let header =
        format!("#?RADIANCE\n# written by ibl\nFORMAT=32-bit_rle_rgbe\n\n-Y {} +X {}\n", image.height, image.width);
    let mut out = Vec::with_capacity(header.len() + image.data.len() * 4);
    out.extend_from_slice(header.as_bytes());
    for &rgb in &image.data {
        out.extend_from_slice(&rgb_to_rgbe(rgb));
    }
    out
}

/// Write flat RGBE. Negative and non-finite channels are written as 0.
pub fn write_hdr(path: &Path, image: &Image) -> Result<(), ProbeError> {
    std::fs::write(path, encode_hdr(image)).map_err(|e| ProbeError::io(path, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::test_asset;

    /// Every `.hdr` in assets/probes: the RLE files as published, the two Debevec probes
    /// decimated 2x into flat RGBE (assets/CREDITS.md).
    const ALL_HDR: [(&str, u32, u32); 7] = [
        ("probes/rooitou_park_1k.hdr", 1024, 512),
        ("probes/st_fagans_interior_1k.hdr", 1024, 512),
        ("probes/grace.hdr", 256, 128),
        ("probes/pisa.hdr", 256, 128),
        ("probes/wells.hdr", 256, 128),
        ("probes/rnl_probe.hdr", 450, 450),
        ("probes/rnl_cross.hdr", 384, 512),
    ];

    fn header(extra: &str, res: &str) -> Vec<u8> {
        format!("#?RADIANCE\n{extra}FORMAT=32-bit_rle_rgbe\n\n{res}\n").into_bytes()
    }

    #[test]
    fn every_shipped_hdr_decodes_completely() {
        // The list above must cover every .hdr in the probes folder.
        let mut found = Vec::new();
        let root = test_asset("probes");
        for f in std::fs::read_dir(&root).unwrap() {
            let p = f.unwrap().path();
            if p.extension().is_some_and(|e| e == "hdr") {
                found.push(p.strip_prefix(root.parent().unwrap()).unwrap().to_owned());
            }
        }
        assert_eq!(found.len(), ALL_HDR.len(), "{found:?}");

        for (rel, w, h) in ALL_HDR {
            let bytes = std::fs::read(test_asset(rel)).unwrap();
            let (img, used) = decode_hdr_counted(&bytes).unwrap_or_else(|e| panic!("{rel}: {e}"));
            assert_eq!((img.width, img.height), (w, h), "{rel}");
            assert_eq!(used, bytes.len(), "{rel}: decode must consume the whole file");
            assert!(img.data.iter().flatten().all(|c| c.is_finite() && *c >= 0.0), "{rel}");
            assert!(img.max_value() > 1.0, "{rel}: an HDR probe has values above 1");
        }
    }

    #[test]
    fn odd_headers_are_tolerated() {
        let rooitou = std::fs::read(test_asset("probes/rooitou_park_1k.hdr")).unwrap();
        let fagans = std::fs::read(test_asset("probes/st_fagans_interior_1k.hdr")).unwrap();
        let head = |b: &[u8]| String::from_utf8_lossy(&b[..200]).into_owned();
        assert!(head(&rooitou).contains("PRIMARIES=0 0 0 0 0 0 0 0"));
        assert_eq!(head(&fagans).lines().nth(1), Some("#?RADIANCE"));
        for bytes in [rooitou, fagans] {
            let img = decode_hdr(&bytes).unwrap();
            assert_eq!((img.width, img.height), (1024, 512));
        }
        // Synthetic: comments, EXPOSURE, GAMMA, a repeated magic, CRLF line ends, #?RGBE.
        let mut b = b"#?RGBE\r\n#?RADIANCE\r\n# comment\r\nEXPOSURE=2.0\r\nGAMMA=2.2\r\nFORMAT=32-bit_rle_rgbe\r\n\r\n-Y 1 +X 2\r\n".to_vec();
        b.extend_from_slice(&[128, 64, 0, 129, 0, 0, 0, 0]);
        let img = decode_hdr(&b).unwrap();
        // EXPOSURE is ignored: 128 · 2^(129 − 136) = 1.
        assert_eq!(img.data, vec![[1.0, 0.5, 0.0], [0.0; 3]]);
    }

    #[test]
    fn flat_round_trip() {
        let img = Image::from_fn(13, 5, |i, j| {
            let k = (j * 13 + i) as f32;
            [k * 0.37, 1.0 / (k + 1.0), (k - 30.0).max(0.0) * 123.0]
        });
        let bytes = encode_hdr(&img);
        let (back, used) = decode_hdr_counted(&bytes).unwrap();
        assert_eq!(used, bytes.len());
        assert_eq!((back.width, back.height), (13, 5));
        for (a, b) in img.data.iter().zip(&back.data) {
            let max = a[0].max(a[1]).max(a[2]);
            for c in 0..3 {
                // Mantissas are rounded: error ≤ half a step of the largest channel's 1/256.
                assert!((a[c] - b[c]).abs() <= max / 256.0 + 1e-30, "{a:?} vs {b:?}");
            }
        }
        // Values representable in RGBE come back exactly, and re-encoding is stable.
        assert_eq!(decode_hdr(&encode_hdr(&back)).unwrap(), back);
        let exact = Image::from_fn(3, 1, |i, _| [[1.0, 0.5, 0.0], [4096.0, 2048.0, 32.0], [0.0; 3]][i as usize]);
        assert_eq!(decode_hdr(&encode_hdr(&exact)).unwrap(), exact);
        // Negative and non-finite cannot be stored.
        let odd = Image::from_fn(3, 1, |i, _| [[-1.0, f32::NAN, 2.0], [f32::INFINITY, 1.0, 1.0], [0.0; 3]][i as usize]);
        let back = decode_hdr(&encode_hdr(&odd)).unwrap();
        assert_eq!(back.data[0], [0.0, 0.0, 2.0]);
        assert_eq!(back.data[1], [0.0, 1.0, 1.0]);
    }

    #[test]
    fn orientation_flips() {
        // Two rows, two columns, distinct pixels a b / c d in file order.
        let px = [[128u8, 0, 0, 129], [0, 128, 0, 129], [0, 0, 128, 129], [128, 128, 128, 129]];
        let file = |res: &str| {
            let mut b = header("", res);
            px.iter().for_each(|p| b.extend_from_slice(p));
            decode_hdr(&b).unwrap().data
        };
        let [a, b, c, d] = px.map(rgbe_to_rgb);
        assert_eq!(file("-Y 2 +X 2"), vec![a, b, c, d]);
        assert_eq!(file("+Y 2 +X 2"), vec![c, d, a, b]);
        assert_eq!(file("-Y 2 -X 2"), vec![b, a, d, c]);
        let mut col_major = header("", "+X 2 -Y 2");
        col_major.extend_from_slice(&[0; 16]);
        let e = decode_hdr(&col_major).unwrap_err().to_string();
        assert!(e.contains("column-major"), "{e}");
    }

    #[test]
    fn old_style_rle() {
        // 10 pixels: red, a run of 4 more (1,1,1,4), green, another run of 4.
        let mut b = header("", "-Y 1 +X 10");
        b.extend_from_slice(&[128, 0, 0, 129, 1, 1, 1, 4, 0, 128, 0, 129, 1, 1, 1, 4]);
        let img = decode_hdr(&b).unwrap();
        let red = [1.0, 0.0, 0.0];
        let green = [0.0, 1.0, 0.0];
        assert_eq!(img.data, [vec![red; 5], vec![green; 5]].concat());
        // A run with no previous pixel, or one that overruns, is an error.
        let mut b = header("", "-Y 1 +X 2");
        b.extend_from_slice(&[1, 1, 1, 2]);
        assert!(decode_hdr(&b).is_err());
        let mut b = header("", "-Y 1 +X 2");
        b.extend_from_slice(&[128, 0, 0, 129, 1, 1, 1, 5]);
        assert!(decode_hdr(&b).is_err());
    }

    #[test]
    fn truncated_files_are_errors() {
        let bytes = std::fs::read(test_asset("probes/grace.hdr")).unwrap();
        let data_start = bytes.windows(10).position(|w| w == b"+X 256\n\x02\x02\x01").unwrap() + 7;
        for cut in [
            0,
            1,
            5,
            20,
            data_start - 1,
            data_start,
            data_start + 3,
            data_start + 500,
            bytes.len() / 2,
            bytes.len() - 1,
        ] {
            let r = decode_hdr(&bytes[..cut]);
            assert!(r.is_err(), "cut at {cut} decoded");
            if cut >= data_start {
                match r.unwrap_err() {
                    DecodeProblem::Truncated { scanline, height: 128 } => {
                        assert!(scanline < 128);
                        if cut == bytes.len() - 1 {
                            assert_eq!(scanline, 127);
                        }
                        if cut <= data_start + 3 {
                            assert_eq!(scanline, 0);
                        }
                    }
                    other => panic!("cut at {cut}: {other}"),
                }
            }
        }
        let msg = DecodeProblem::Truncated { scanline: 17, height: 512 }.to_string();
        assert_eq!(msg, "truncated at scanline 17 of 512");
        // A flat file cut mid-pixel.
        let flat = encode_hdr(&Image::new(4, 4));
        let e = decode_hdr(&flat[..flat.len() - 2]).unwrap_err();
        assert_eq!(e, DecodeProblem::Truncated { scanline: 3, height: 4 });
    }

    #[test]
    fn garbage_and_bad_headers_are_errors() {
        let mut seed = 0x1234_5678_u32;
        let garbage: Vec<u8> = (0..4096)
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 17;
                seed ^= seed << 5;
                seed as u8
            })
            .collect();
        assert!(matches!(decode_hdr(&garbage), Err(DecodeProblem::BadMagic(_))));
        // Valid header, garbage pixels: must fail cleanly (or decode), never panic.
        for start in 0..64 {
            let mut b = header("", "-Y 16 +X 16");
            b.extend_from_slice(&garbage[start * 7..]);
            let _ = decode_hdr(&b);
        }
        let xyze = b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 1 +X 1\n\0\0\0\0".to_vec();
        assert_eq!(decode_hdr(&xyze).unwrap_err().to_string(), "XYZE not supported");
        let huge = header("", "-Y 20000 +X 20000");
        assert_eq!(decode_hdr(&huge).unwrap_err().to_string(), "image is 20000x20000, larger than the 16384 limit");
        let zero = header("", "-Y 0 +X 10");
        assert!(matches!(decode_hdr(&zero), Err(DecodeProblem::BadSize { .. })));
        let no_res = b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n".to_vec();
        assert!(decode_hdr(&no_res).is_err());
        let bad_res = header("", "-Y many +X 10");
        assert!(decode_hdr(&bad_res).unwrap_err().to_string().contains("bad resolution line"));
        // An RLE scanline whose declared length disagrees with the width.
        let mut b = header("", "-Y 1 +X 8");
        b.extend_from_slice(&[2, 2, 0, 9]);
        assert!(decode_hdr(&b).unwrap_err().to_string().contains("does not match width"));
    }

    #[test]
    fn missing_file_error() {
        let e = read_hdr(Path::new("/nonexistent/p.hdr")).unwrap_err();
        assert_eq!(e.to_string(), "/nonexistent/p.hdr: no such file");
    }

    #[test]
    fn rgbe_exponent_extremes() {
        // 128 · 2^−135 = 2^−128 is subnormal in f32 and still exact.
        assert_eq!(rgbe_to_rgb([128, 0, 0, 1]), [2f64.powi(-128) as f32, 0.0, 0.0]);
        assert_eq!(rgbe_to_rgb([255, 255, 255, 255]), [255.0 * 2f32.powi(119); 3]);
        for v in [1e-30f32, 1e-10, 0.75, 1.0, 3.0, 65504.0, 1e30] {
            let back = rgbe_to_rgb(rgb_to_rgbe([v, 0.0, 0.0]))[0];
            assert!((back - v).abs() <= v / 256.0, "{v} -> {back}");
        }
    }
}
