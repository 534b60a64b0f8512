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
    let make = |rng: &mut Rng| {
        let pick = rng.below(seeds.len());
        mutate(rng, &seeds[pick], text)
    };
    run_cases(parser, 20, make, decode);
}

/// Run `cases` inputs made by `make` through `decode` (the engine under [`fuzz`], also for
/// generated inputs: node graphs, special files, argument lists). `min_accept_per_mille`:
/// the share of inputs that must be accepted (0 where every input is meant to be refused).
fn run_cases(
    parser: &str,
    min_accept_per_mille: u64,
    make: impl Fn(&mut Rng) -> Vec<u8>,
    decode: impl Fn(&[u8], u64) -> bool + std::panic::RefUnwindSafe,
) {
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
        let input = make(&mut rng);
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
    assert!(
        accepted * 1000 >= cases * min_accept_per_mille,
        "{parser}: only {accepted} of {cases} inputs accepted: the seeds do not parse?"
    );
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

/// glTF node graphs of every shape (the surface the byte mutations did not reach): random
/// children lists with shared subtrees, repeats, cycles and indices past the array, deep
/// chains, doubling ladders, wide root lists, meshes on random nodes, EXT_mesh_gpu_instancing
/// counts. The import returns Ok or a one-line error in bounded time; never a panic.
#[test]
fn fuzz_gltf_graph() {
    let dir = temp_dir("fuzz-graph");
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    for c in [0.0f32, 0.0, 0.0] {
        bin.extend(c.to_le_bytes()); // one translation for the instancing attribute
    }
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let make = |rng: &mut Rng| {
        let n = match rng.below(4) {
            0 => 1 + rng.below(4),
            1 => 1 + rng.below(64),
            2 => 1 + rng.below(2000),
            _ => 20 + rng.below(50),
        };
        let ladder = rng.below(4) == 0; // each node lists the next k times
        let k = 2 + rng.below(3);
        let mut nodes = Vec::with_capacity(n);
        for i in 0..n {
            let mut children: Vec<usize> = Vec::new();
            if ladder && i + 1 < n {
                children = vec![i + 1; k];
            } else {
                for _ in 0..rng.below(4) {
                    let later = i + 1 < n;
                    children.push(match rng.below(40) {
                        0 => n + rng.below(3),                      // past the array
                        1 => i,                                     // itself
                        2 | 3 => rng.below(i + 1),                  // earlier: maybe a cycle
                        _ if later => i + 1 + rng.below(n - i - 1), // later: a DAG
                        _ => continue,
                    });
                }
            }
            let mesh = rng.below(3) == 0 || (ladder && i + 1 == n);
            let inst = mesh && rng.below(8) == 0;
            let mut fields = Vec::new();
            if !children.is_empty() {
                let c: Vec<String> = children.iter().map(|c| c.to_string()).collect();
                fields.push(format!("\"children\":[{}]", c.join(",")));
            }
            if mesh {
                fields.push("\"mesh\":0".to_string());
            }
            if inst {
                fields.push(format!(
                    "\"extensions\":{{\"EXT_mesh_gpu_instancing\":{{\"attributes\":{{\"TRANSLATION\":{}}}}}}}",
                    1 + rng.below(2)
                ));
            }
            nodes.push(format!("{{{}}}", fields.join(",")));
        }
        let root = |rng: &mut Rng| if rng.below(50) == 0 { n } else { rng.below(n) }.to_string();
        let roots: Vec<String> = match rng.below(8) {
            0 => (0..1 + rng.below(100_000)).map(|_| root(rng)).collect(),
            _ => (0..1 + rng.below(4)).map(|_| root(rng)).collect(),
        };
        format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["EXT_mesh_gpu_instancing"],"scene":0,"scenes":[{{"nodes":[{}]}}],
            "nodes":[{}],"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                         {{"bufferView":1,"componentType":5126,"count":1,"type":"VEC3"}}],
            "bufferViews":[{{"buffer":0,"byteLength":36}},{{"buffer":0,"byteOffset":36,"byteLength":12}}],
            "buffers":[{{"uri":"tri.bin","byteLength":48}}]}}"#,
            roots.join(","),
            nodes.join(",")
        )
        .into_bytes()
    };
    run_cases("gltf_graph", 20, make, |b, case| import(&dir, "gltf", b, case));
}

/// Special files in every input slot (the scene itself, the probe, a glTF model, its buffer,
/// its image, the vignette image): devices, /proc files whose size is a lie, a pipe, a folder,
/// an empty file, links to them, a dangling link and a link loop. Every case is refused with
/// one line that names the file, at once (a pipe never blocks the reader).
#[test]
fn fuzz_special_files() {
    let dir = temp_dir("fuzz-special");
    let fifo = dir.join("pipe");
    let have_fifo = std::process::Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success());
    std::fs::create_dir_all(dir.join("folder")).unwrap();
    std::fs::write(dir.join("empty"), b"").unwrap();
    let _ = std::os::unix::fs::symlink(dir.join("nowhere"), dir.join("dangling"));
    let _ = std::os::unix::fs::symlink(dir.join("loop"), dir.join("loop"));
    let mut targets: Vec<PathBuf> =
        ["/dev/zero", "/dev/urandom", "/dev/null", "/proc/self/pagemap", "/proc/self/status"]
            .iter()
            .map(PathBuf::from)
            .filter(|p| p.exists())
            .collect();
    targets.extend(["folder", "empty", "dangling", "loop"].iter().map(|f| dir.join(f)));
    if have_fifo {
        targets.push(fifo.clone());
    }
    for (k, t) in targets.clone().iter().enumerate() {
        let link = dir.join(format!("link{k}"));
        if std::os::unix::fs::symlink(t, &link).is_ok() {
            targets.push(link);
        }
    }
    let quad = std::fs::read_to_string(asset("models/TwoSidedPlane/TwoSidedPlane.gltf")).ok();
    // its buffer and images beside the edited copies, once
    for f in std::fs::read_dir(asset("models/TwoSidedPlane")).into_iter().flatten().flatten() {
        std::fs::copy(f.path(), dir.join(f.file_name())).unwrap();
    }
    let make = |rng: &mut Rng| format!("{} {}", rng.below(6), rng.below(targets.len())).into_bytes();
    // (the scene slot reads the special file itself as the scene)
    run_cases("special_files", 0, make, |b, case| {
        let text = std::str::from_utf8(b).unwrap();
        let (slot, t) = text.split_once(' ').unwrap();
        let (slot, target) = (slot.parse::<usize>().unwrap(), &targets[t.parse::<usize>().unwrap()]);
        let t = target.display().to_string();
        let scene = |probe: &str, objects: &str, post: &str| {
            format!(
                "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nwidth = 8\nheight = 8\n[probe]\n{probe}\n{post}\n{objects}"
            )
        };
        let gltf_obj = |p: &str| format!("[[objects]]\nshape = \"gltf\"\npath = \"{p}\"\n");
        let white = "color = [1.0, 1.0, 1.0]";
        let path = dir.join(format!("s{}.toml", case % 4));
        let (scene_path, text) = match slot {
            0 => (target.clone(), String::new()),
            1 => (path, scene(&format!("path = \"{t}\""), "", "")),
            2 => (path, scene(white, &gltf_obj(&t), "")),
            3 | 4 => {
                let Some(q) = &quad else { return false };
                // the buffer's or the image's uri pointed at the special file
                let model = dir.join(format!("m{}.gltf", case % 4));
                let name = if slot == 3 { "TwoSidedPlane.bin" } else { "TwoSidedPlane_BaseColor.png" };
                let edited = q.replace(name, &t);
                assert_ne!(&edited, q, "the model names {name}");
                std::fs::write(&model, edited).unwrap();
                (path, scene(white, &gltf_obj(&model.display().to_string()), ""))
            }
            _ => {
                // the vignette image is read when the post chain is built: its reader directly
                let e = ibl::post::load_vignette_map(target, 16, 16).expect_err("a special vignette image");
                let e = e.to_string();
                assert_eq!(e.lines().count(), 1, "{e}");
                assert!(e.contains(&t), "vignette: the error does not name {t}: {e}");
                return false;
            }
        };
        if slot != 0 {
            std::fs::write(&scene_path, &text).unwrap();
        }
        let empty_scene = slot == 0 && std::fs::metadata(target).is_ok_and(|m| m.is_file() && m.len() == 0);
        match ibl::session::Prepared::load(&scene_path, None) {
            Ok(_) if empty_scene => true, // an empty regular file is a valid scene (every key defaulted)
            Ok(_) => panic!("slot {slot}: {t} was accepted"),
            Err(e) => {
                let e = e.to_string();
                assert_eq!(e.lines().count(), 1, "{e}");
                assert!(e.contains(&t), "slot {slot}: the error does not name {t}: {e}");
                false
            }
        }
    });
}

/// The command line (the surface the file fuzzers never reach): random subcommands, flags and
/// values (negative, zero, past the limits, NaN, fractions, empty, flags as values) against a
/// scene that does not exist, so that no case starts the GPU. Each run exits 0 (help, version,
/// `schema`) or 2 with one line on stderr; never a panic (exit 3) or a usage dump.
#[test]
fn fuzz_cli_args() {
    let dir = temp_dir("fuzz-cli");
    let missing = dir.join("missing.toml").display().to_string();
    let out = dir.join("out").display().to_string();
    const COMMANDS: [&str; 7] = ["render", "bench", "bake", "check", "schema", "nonsense", "--version"];
    const FLAGS: [&str; 14] = [
        "--width",
        "--height",
        "--frames",
        "--fps",
        "--set",
        "--out",
        "--json",
        "--capture-resolution",
        "--timestamps",
        "--in-flight",
        "--dump-stages",
        "--read-back",
        "--help",
        "--bogus",
    ];
    const VALUES: [&str; 18] = [
        "-1",
        "0",
        "1",
        "16",
        "16385",
        "4294967296",
        "nan",
        "inf",
        "1/0",
        "",
        "x",
        "1e9",
        "--width",
        "render.msaa=1",
        "render.msaa=\"x\"",
        "=",
        "off",
        "\u{feff}7",
    ];
    let make = |rng: &mut Rng| {
        let mut args: Vec<String> = vec![COMMANDS[rng.below(COMMANDS.len())].to_string()];
        if rng.below(5) > 0 {
            args.push(missing.clone());
        }
        for _ in 0..rng.below(5) {
            let f = FLAGS[rng.below(FLAGS.len())];
            args.push(f.to_string());
            match (f, rng.below(3)) {
                ("--out" | "--json", 0) => args.push(out.clone()),
                _ => args.push(VALUES[rng.below(VALUES.len())].to_string()),
            }
        }
        args.join("\0").into_bytes()
    };
    run_cases("cli_args", 0, make, |b, _| {
        let args: Vec<&str> = std::str::from_utf8(b).unwrap().split('\0').collect();
        let r = std::process::Command::new(env!("CARGO_BIN_EXE_ibl")).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&r.stderr);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        match r.status.code() {
            Some(0) => true,
            Some(2) => {
                assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
                assert!(stderr.starts_with("error: "), "{args:?}: {stderr}");
                false
            }
            other => panic!("{args:?}: exit {other:?}: {stderr}"),
        }
    });
}

/// Bake cache files mutated (bytes flipped, truncated, lengths set to extremes): a mutated
/// file is never used — the bake is traced again and gives the same visibility, bit for bit —
/// and only the untouched file is read back as the cache.
#[test]
fn fuzz_bake_cache() {
    let dir = temp_dir("fuzz-cache");
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [3.0, 0.5, 0.0]\nlook_at = [0.0, 0.0, 0.0]\nwidth = 8\nheight = 8\n[probe]\ncolor = [1.0, 1.0, 1.0]\n\
         [render]\nocclusion = \"baked\"\nocclusion_samples = 16\nocclusion_grid = 4\nlocal_light = false\n\
         [[materials]]\nname = \"white\"\ndiffuse = [1.0, 1.0, 1.0]\nlighting = \"lambert\"\n\
         [[objects]]\nshape = \"plane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nsize = 4.0\nmaterial = \"white\"\n\
         [[objects]]\nshape = \"sphere\"\ncenter = [0.0, 0.6, 0.0]\nradius = 0.5\nexact = false\nsegments = 8\nrings = 4\nmaterial = \"white\"\n",
    )
    .unwrap();
    let first = ibl::session::Prepared::load(&scene, None).unwrap();
    let file = first.occlusion.clone().unwrap().file;
    let good = std::fs::read(&file).unwrap();
    let want: Vec<Vec<f32>> = first.meshes.iter().map(|m| m.occlusion.clone()).collect();
    run_cases(
        "bake_cache",
        0,
        |rng| mutate(rng, &good, false),
        |b, _| {
            std::fs::write(&file, b).unwrap();
            let p = ibl::session::Prepared::load(&scene, None).unwrap();
            let got: Vec<Vec<f32>> = p.meshes.iter().map(|m| m.occlusion.clone()).collect();
            assert!(got == want, "a mutated cache changed the visibility");
            let r = p.occlusion.unwrap();
            assert_eq!(r.source == "cache", b == &good[..], "{:?}", r.cache_rejected);
            r.source == "cache"
        },
    );
}
