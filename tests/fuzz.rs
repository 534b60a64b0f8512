//! A seeded mutation fuzzer over every parser the renderer has (docs/reliability.md): the
//! shipped assets are the seed corpus; each case is a seed input mutated (bytes flipped, set to
//! extreme values, inserted, deleted, truncated, headers' numbers edited, text numbers made huge
//! or negative) and handed to the decoder directly, no GPU. A case passes when the decoder
//! returns, Ok or Err, within the time limit; a panic fails the test and prints the case's seed
//! and parser to replay it. `IBL_FUZZ_CASES` (default 300 per parser, the CI run) and
//! `IBL_FUZZ_SEED` (default 1) set the run; `IBL_FUZZ_ONLY=hdr,…` picks parsers.

mod common;
use common::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const EXTREMES: [u32; 6] = [0, 1, 0x7fff_ffff, 0x8000_0000, 0xffff_ffff, 0x0001_0000];

/// One mutation of `bytes` (1–3 edits, each of one kind).
fn mutate(rng: &mut Rng, seed: &[u8], text: bool) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..1 + rng.below(3) {
        let n = b.len().max(1);
        match rng.below(if text { 9 } else { 7 }) {
            0 => {
                let i = rng.below(n);
                if let Some(x) = b.get_mut(i) {
                    *x ^= 1 << rng.below(8);
                }
            }
            1 => {
                let i = rng.below(n);
                if let Some(x) = b.get_mut(i) {
                    *x = rng.next() as u8;
                }
            }
            2 => b.truncate(rng.below(n)),
            3 => {
                let (i, k) = (rng.below(n), 1 + rng.below(16));
                let junk: Vec<u8> = (0..k).map(|_| rng.next() as u8).collect();
                b.splice(i.min(b.len())..i.min(b.len()), junk);
            }
            4 => {
                let (i, k) = (rng.below(n), 1 + rng.below(64));
                let end = (i + k).min(b.len());
                b.drain(i.min(end)..end);
            }
            5 | 6 => {
                // a 32-bit field (a header length, a count, an offset) set to an extreme value
                let i = rng.below(n.min(256)) & !3;
                let v = EXTREMES[rng.below(EXTREMES.len())].to_le_bytes();
                for (k, x) in v.iter().enumerate() {
                    if let Some(y) = b.get_mut(i + k) {
                        *y = *x;
                    }
                }
            }
            7 => {
                // a number in the text made huge, negative or fractional
                let digits: Vec<usize> = (0..b.len()).filter(|&i| b[i].is_ascii_digit()).collect();
                if !digits.is_empty() {
                    let i = digits[rng.below(digits.len())];
                    let repl: &[u8] =
                        [&b"99999999999999999999"[..], b"-1", b"0", b"1e30", b"4096", b"nan", b"0.5"][rng.below(7)];
                    b.splice(i..i + 1, repl.iter().copied());
                }
            }
            _ => {
                // a line deleted or duplicated
                let lines: Vec<usize> = (0..b.len()).filter(|&i| b[i] == b'\n').collect();
                if lines.len() > 2 {
                    let k = rng.below(lines.len() - 1);
                    let (s, e) = (lines[k] + 1, lines[k + 1] + 1);
                    let line = b[s..e].to_vec();
                    if rng.below(2) == 0 {
                        b.drain(s..e);
                    } else {
                        b.splice(e..e, line);
                    }
                }
            }
        }
    }
    b
}

fn setting(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Run `cases` mutations of the seeds through `decode`; panics are collected and reported.
/// `decode` returns whether the input was accepted; a run where (almost) nothing is accepted
/// would not reach past the first check, so at least 2 % must be.
fn fuzz(parser: &str, seeds: &[Vec<u8>], text: bool, decode: impl Fn(&[u8], u64) -> bool + std::panic::RefUnwindSafe) {
    if let Ok(only) = std::env::var("IBL_FUZZ_ONLY") {
        if !only.split(',').any(|p| p == parser) {
            return;
        }
    }
    let cases = setting("IBL_FUZZ_CASES", 300);
    let base = setting("IBL_FUZZ_SEED", 1);
    let limit = Duration::from_secs(setting("IBL_FUZZ_CASE_SECONDS", 20));
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {})); // the failures are reported below, one line each
    let mut failures = Vec::new();
    let mut accepted = 0u64;
    let started = Instant::now();
    for case in 0..cases {
        let seed = base.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (case + 1).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        let mut rng = Rng(seed | 1);
        let pick = rng.below(seeds.len());
        let input = mutate(&mut rng, &seeds[pick], text);
        let t = Instant::now();
        let result = std::panic::catch_unwind(|| decode(&input, case));
        if result.as_ref().is_ok_and(|&ok| ok) {
            accepted += 1;
        }
        if let Err(p) = result {
            let msg = p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned());
            failures.push(format!("{parser} case {case} (IBL_FUZZ_SEED={base}): panic: {}", msg.unwrap_or_default()));
        } else if t.elapsed() > limit {
            failures.push(format!("{parser} case {case} (IBL_FUZZ_SEED={base}): took {:?}", t.elapsed()));
        }
    }
    std::panic::set_hook(hook);
    let secs = started.elapsed().as_secs_f64();
    eprintln!("fuzz {parser}: {cases} cases in {secs:.1} s, {accepted} accepted, {} failures", failures.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(accepted * 50 >= cases, "{parser}: only {accepted} of {cases} mutations accepted: the seeds do not parse?");
}

fn read(p: PathBuf) -> Vec<u8> {
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn fuzz_hdr() {
    let seeds = vec![read(asset("probes/pisa.hdr")), read(asset("probes/grace.hdr"))];
    fuzz("hdr", &seeds, false, |b, _| ibl::probe::decode_hdr(b).is_ok());
}

#[test]
fn fuzz_exr() {
    let seeds = vec![read(asset("probes/StageEnvLatLong.exr")), read(asset("references/occlusion/path-traced.exr"))];
    fuzz("exr", &seeds, false, |b, _| ibl::probe::decode_exr(b).is_ok());
}

#[test]
fn fuzz_scene_toml() {
    let seeds: Vec<Vec<u8>> =
        ["default.toml", "dynamic.toml", "glossy.toml", "occlusion.toml", "shading.toml", "pbr.toml"]
            .iter()
            .map(|f| read(asset(f)))
            .collect();
    let path = asset("fuzz-scene.toml"); // relative paths resolve into assets/; never written
    fuzz("scene", &seeds, true, |b, _| {
        let Ok(text) = std::str::from_utf8(b) else { return false };
        let Ok(mut scene) = ibl::scene::parse_scene(text, &path) else { return false };
        // the meshes too, glTF imports included (the parser's limits bound them)
        ibl::scene::build_meshes(&mut scene).is_ok()
    });
}

fn import(dir: &Path, ext: &str, bytes: &[u8], case: u64) -> bool {
    let model = dir.join(format!("m{}.{ext}", case % 4));
    std::fs::write(&model, bytes).unwrap();
    let text = format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 8\nheight = 8\n\
         [probe]\ncolor = [1.0, 1.0, 1.0]\n[[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
        model.display()
    );
    let mut scene = ibl::scene::parse_scene(&text, &dir.join("s.toml")).expect("the wrapper scene parses");
    ibl::scene::build_meshes(&mut scene).is_ok()
}

#[test]
fn fuzz_glb() {
    // (TextureCoordinateTest: embedded PNGs, textures and samplers for the mutations to hit)
    let seeds = vec![
        read(asset("models/Box.glb")),
        read(asset("models/IridescenceSuzanne.glb")),
        read(asset("models/TextureCoordinateTest.glb")),
    ];
    let dir = temp_dir("fuzz-glb");
    fuzz("glb", &seeds, false, |b, case| import(&dir, "glb", b, case));
}

#[test]
fn fuzz_gltf_json() {
    // the JSON chunk of the shipped models as .gltf text (their buffers are in the GLB: the
    // mutations exercise the document checks, the buffers load from a .bin beside it)
    let dir = temp_dir("fuzz-gltf");
    let mut seeds = Vec::new();
    for (k, f) in ["models/Box.glb", "models/IridescenceSuzanne.glb"].iter().enumerate() {
        let glb = read(asset(f));
        let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
        let json = std::str::from_utf8(&glb[20..20 + json_len]).unwrap().trim_end();
        let bin_at = 20 + json_len;
        let bin_len = u32::from_le_bytes(glb[bin_at..bin_at + 4].try_into().unwrap()) as usize;
        std::fs::write(dir.join(format!("b{k}.bin")), &glb[bin_at + 8..bin_at + 8 + bin_len]).unwrap();
        // the GLB's buffer 0 has no uri; point it at the .bin
        let json = json.replacen("\"buffers\":[{", &format!("\"buffers\":[{{\"uri\":\"b{k}.bin\","), 1);
        seeds.push(json.into_bytes());
    }
    assert!(seeds.iter().all(|s| s.windows(6).any(|w| w == b"\"uri\":")), "the seeds name their buffers");
    fuzz("gltf", &seeds, true, |b, case| import(&dir, "gltf", b, case));
}

/// CRC-32 (ISO 3309, PNG's), bitwise.
fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

/// A mutated PNG with its chunks' CRCs made right again, so that the decoder looks past them.
fn fix_png_crcs(mut b: Vec<u8>) -> Vec<u8> {
    let mut at = 8;
    while at + 12 <= b.len() {
        let len = u32::from_be_bytes(b[at..at + 4].try_into().unwrap()) as usize;
        let Some(end) = (at + 8).checked_add(len).filter(|&e| e + 4 <= b.len()) else { break };
        let crc = crc32(&b[at + 4..end]);
        b[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
    b
}

#[test]
fn fuzz_png_vignette() {
    // a 16 x 12 grey ramp, written by the png crate
    let mut seed = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut seed, 16, 12);
        enc.set_color(png::ColorType::Grayscale);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().unwrap();
        w.write_image_data(&(0..16 * 12).map(|i| i as u8).collect::<Vec<_>>()).unwrap();
    }
    let dir = temp_dir("fuzz-png");
    fuzz("png", &[seed], false, |b, case| {
        let p = dir.join(format!("v{}.png", case % 4));
        std::fs::write(&p, fix_png_crcs(b.to_vec())).unwrap();
        ibl::post::load_vignette_map(&p, 16, 16).is_ok()
    });
}

#[test]
fn fuzz_prefiltered_sh_json() {
    let dir = temp_dir("fuzz-prefiltered");
    let seeds = vec![br#"{"order": 2, "coefficients": [[1,1,1],[0.1,0.2,0.3],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0],[0,0,0]]}"#.to_vec()];
    // an irradiance strip beside it, so that a valid sh.json goes on to the next file
    let strip = ibl::probe::Image::from_fn(4, 24, |_, _| [1.0, 1.0, 1.0]);
    ibl::probe::write_exr_rgb_f32(&dir.join("irradiance.exr"), 4, 24, &strip.data).unwrap();
    fuzz("sh.json", &seeds, true, |b, _| {
        std::fs::write(dir.join("sh.json"), b).unwrap();
        ibl::probe::setup::load_prefiltered(&dir, 1.0, 0.0).is_ok()
    });
}

#[test]
fn fuzz_app_script() {
    // the app's script files (`ibl app --script`): the shipped tour and the doc's example; each
    // step's `set` fragment is merged into the default scene and checked as a scene file
    let doc = "[[step]]\nframes = 2\norbit = [60.0, 0.0]\nzoom = 120.0\nframe_scene = false\nset = '''\n[post]\n\
               tonemap = \"aces\"\nev = 0.5\n'''\n[[step]]\nprobe = \"assets/probes/rooitou_park_1k.hdr\"\n\
               save_scene = \"out/app/scene.toml\"\nquit = true\n";
    let seeds = vec![read(asset("scripts/tour.toml")), doc.as_bytes().to_vec()];
    let base = ibl::scene::load_scene(&asset("default.toml")).expect("the default scene parses");
    let path = asset("scripts/fuzz-script.toml"); // never written
    fuzz("app_script", &seeds, true, |b, _| {
        let Ok(text) = std::str::from_utf8(b) else { return false };
        let Ok(script) = ibl::app::script::Script::parse(text, &path) else { return false };
        script
            .all
            .iter()
            .filter_map(|s| s.set.as_deref())
            .all(|fragment| ibl::app::script::merged_scene(&base, fragment, &path).is_ok())
    });
}
