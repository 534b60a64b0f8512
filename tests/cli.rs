//! The `ibl` binary: dumps, determinism, and bad input (exit code 2, one line on stderr that
//! names the file, never a panic).

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

fn ibl(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ibl")).args(args).output().expect("run ibl")
}

const SMALL_SCENE: &str = r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 96
height = 64
[probe]
path = "PROBE"
LAYOUT
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "chalk"
"#;

fn scene_with_probe(name: &str, probe: &Path, layout: &str) -> std::path::PathBuf {
    let text = SMALL_SCENE.replace("PROBE", &probe.display().to_string()).replace("LAYOUT", layout);
    write_scene(name, &text)
}

/// Exit code 2 and exactly one stderr line that mentions `needle`, no panic text, no output files.
fn assert_clean_failure(out: &std::process::Output, needle: &str, out_dir: &Path) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "exit code; stderr: {stderr}");
    let lines: Vec<_> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "one line on stderr, got: {stderr:?}");
    assert!(lines[0].starts_with("error: "), "{stderr}");
    assert!(lines[0].contains(needle), "'{needle}' not named in: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for f in ["frame.exr", "frame.png", "frame.json"] {
        assert!(!out_dir.join(f).exists(), "{f} written despite the error");
    }
}

#[test]
fn render_writes_exr_png_json_with_adapter_and_times() {
    let scene = scene_with_probe("cli-ok", &asset("probes/pisa.hdr"), "");
    let out_dir = scene.parent().unwrap().join("out");
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("adapter: "), "adapter is logged: {stdout}");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(out_dir.join("frame.json")).unwrap()).unwrap();
    assert!(json["adapter"]["name"].as_str().is_some_and(|s| !s.is_empty()));
    assert_eq!(json["scene_sha256"].as_str().unwrap().len(), 64);
    assert!(!json["timing"]["frame_passes"].as_array().unwrap().is_empty());
    assert_eq!(json["settings"]["width"], 96);
    let png = std::fs::read(out_dir.join("frame.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let exr = ibl::probe::load_image(&out_dir.join("frame.exr")).unwrap();
    assert_eq!((exr.width, exr.height), (96, 64));
    // no temporary files left behind
    let leftovers: Vec<_> = std::fs::read_dir(&out_dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn same_scene_gives_byte_identical_exr() {
    let scene = write_scene(
        "cli-det",
        &std::fs::read_to_string(asset("default.toml"))
            .unwrap()
            .replace("probes/", &format!("{}/", asset("probes").display()))
            .replace("width = 960", "width = 192")
            .replace("height = 540", "height = 108"),
    );
    let dir = scene.parent().unwrap();
    let a = dir.join("a");
    let b = dir.join("b");
    for d in [&a, &b] {
        let out = ibl(&["render", scene.to_str().unwrap(), "--out", d.to_str().unwrap()]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    let fa = std::fs::read(a.join("frame.exr")).unwrap();
    let fb = std::fs::read(b.join("frame.exr")).unwrap();
    assert!(fa == fb, "frame.exr differs between two renders of the same scene");
    assert_eq!(std::fs::read(a.join("frame.png")).unwrap(), std::fs::read(b.join("frame.png")).unwrap());
    assert!(
        std::fs::read(a.join("post.exr")).unwrap() == std::fs::read(b.join("post.exr")).unwrap(),
        "post.exr differs"
    );
}

#[test]
fn missing_scene_file() {
    let dir = temp_dir("cli-missing");
    let out = ibl(&["render", dir.join("nope.toml").to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "nope.toml", &dir);
}

/// `--width` / `--height` are held to the scene file's camera bounds: a zero, an oversize side
/// or too many pixels is one line naming the flags, for `render` and `bench` alike.
#[test]
fn out_of_range_sizes_are_one_line_errors() {
    let scene = scene_with_probe("cli-size", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap().join("out");
    for (w, h) in [("16", "0"), ("0", "16"), ("16385", "8"), ("16384", "16384")] {
        let s = scene.to_str().unwrap();
        for args in [vec!["render", s, "--out", dir.to_str().unwrap()], vec!["bench", s, "--frames", "1"]] {
            let out = ibl(&[&args[..], &["--width", w, "--height", h]].concat());
            assert_clean_failure(&out, &format!("--width {w} --height {h}"), &dir);
        }
    }
}

/// A usage error (an unknown command or flag, a value that does not parse, a missing argument)
/// is one line with exit 2, as every other error; `--help` still prints the whole help.
#[test]
fn argument_errors_are_one_line() {
    let dir = temp_dir("cli-args");
    for (args, needle) in [
        (vec!["render", "s.toml", "--width", "-1"], "-1"),
        (vec!["render", "s.toml", "--frames", "x"], "'x'"),
        (vec!["bench", "s.toml", "--in-flight", "9"], "9"),
        (vec!["nonsense"], "nonsense"),
        (vec!["render"], "required"),
    ] {
        let out = ibl(&args);
        assert_clean_failure(&out, needle, &dir);
    }
    let help = ibl(&["render", "--help"]);
    assert_eq!(help.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&help.stdout).lines().count() > 5);
}

#[test]
fn missing_probe_file() {
    let scene = scene_with_probe("cli-missing-probe", Path::new("does_not_exist.hdr"), "");
    let dir = scene.parent().unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "does_not_exist.hdr", dir);
}

#[test]
fn truncated_hdr() {
    let dir = temp_dir("cli-trunc");
    let bytes = std::fs::read(asset("probes/pisa.hdr")).unwrap();
    let probe = dir.join("cut.hdr");
    std::fs::write(&probe, &bytes[..bytes.len() / 3]).unwrap();
    let scene = scene_with_probe("cli-trunc-scene", &probe, "");
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "cut.hdr", &dir);
}

#[test]
fn garbage_exr() {
    let dir = temp_dir("cli-garbage");
    let probe = dir.join("garbage.exr");
    let mut bytes = vec![0x76, 0x2f, 0x31, 0x01, 2, 0, 0, 0];
    bytes.extend((0..4000u32).map(|i| (i.wrapping_mul(2654435761) >> 24) as u8));
    std::fs::write(&probe, bytes).unwrap();
    let scene = scene_with_probe("cli-garbage-scene", &probe, "");
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "garbage.exr", &dir);
}

#[test]
fn wrong_layout() {
    let scene = scene_with_probe("cli-layout", &asset("probes/pisa.hdr"), r#"layout = "cross""#);
    let dir = scene.parent().unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "pisa.hdr", dir);
}

#[test]
fn ambiguous_square_probe_without_layout() {
    let scene = scene_with_probe("cli-ambiguous", &asset("probes/rnl_probe.hdr"), "");
    let dir = scene.parent().unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "rnl_probe.hdr", dir);
}

#[test]
fn bad_toml_names_file_and_line() {
    for (name, text, needle) in [
        ("syntax", "[camera\nposition = [0,0,4]\n", "scene.toml:1"),
        (
            "unknown-key",
            &SMALL_SCENE
                .replace("radius = 1.0", "radius = 1.0\nradus = 2.0")
                .replace("PROBE", "x.hdr")
                .replace("LAYOUT", ""),
            "radus",
        ),
        (
            "wrong-type",
            &SMALL_SCENE.replace("radius = 1.0", "radius = \"big\"").replace("PROBE", "x.hdr").replace("LAYOUT", ""),
            "radius",
        ),
        (
            "dangling",
            &SMALL_SCENE
                .replace("material = \"chalk\"", "material = \"chlak\"")
                .replace("PROBE", "x.hdr")
                .replace("LAYOUT", ""),
            "chlak",
        ),
    ] {
        let scene = write_scene(&format!("cli-toml-{name}"), text);
        let dir = scene.parent().unwrap();
        let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
        assert_clean_failure(&out, "scene.toml", dir);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{name}: '{needle}' missing from {stderr}");
    }
}

#[test]
fn no_adapter_is_exit_code_2() {
    let scene = scene_with_probe("cli-noadapter", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ibl"))
        .args(["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()])
        .env("VK_ICD_FILENAMES", "/nonexistent/icd.json")
        .env("VK_DRIVER_FILES", "/nonexistent/icd.json")
        .output()
        .unwrap();
    assert_clean_failure(&out, "no GPU adapter", dir);
}

#[test]
fn sequence_first_frame_equals_single_frame_render() {
    let text = std::fs::read_to_string(shared_or_asset_dynamic()).unwrap();
    let scene = write_scene("cli-seq", &text);
    let dir = scene.parent().unwrap();
    let single = dir.join("single");
    let seq = dir.join("seq");
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", single.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = ibl(&["render", scene.to_str().unwrap(), "--frames", "3", "--fps", "10", "--out", seq.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for i in 0..3 {
        for ext in ["exr", "png", "json"] {
            assert!(seq.join(format!("frame_{i:04}.{ext}")).exists());
        }
    }
    assert!(std::fs::read(single.join("frame.exr")).unwrap() == std::fs::read(seq.join("frame_0000.exr")).unwrap());
    // the scene moves: later frames differ
    assert!(std::fs::read(seq.join("frame_0000.exr")).unwrap() != std::fs::read(seq.join("frame_0002.exr")).unwrap());
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(seq.join("frame_0002.json")).unwrap()).unwrap();
    assert_eq!(json["sequence"]["frame"], 2);
    assert!((json["sequence"]["time_s"].as_f64().unwrap() - 0.2).abs() < 1e-6);
}

/// A small moving scene: a mirror ball with a capture and an orbiting diffuse ball.
fn shared_or_asset_dynamic() -> std::path::PathBuf {
    let dir = temp_dir("cli-dyn-src");
    let path = dir.join("dynamic.toml");
    std::fs::write(
        &path,
        r#"
[camera]
position = [0.0, 0.5, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = 96
height = 64
[probe]
color = [0.3, 0.4, 0.5]
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "red"
diffuse = [0.9, 0.1, 0.1]
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 0.7
material = "mirror"
capture_resolution = 32
[[objects]]
shape = "sphere"
center = [1.3, 0.0, 0.0]
radius = 0.3
material = "red"
animation = { kind = "orbit", center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period_s = 1.0 }
"#,
    )
    .unwrap();
    path
}

#[test]
fn missing_prefiltered_folder_names_the_file() {
    let scene = scene_with_probe("cli-prefiltered", &asset("probes/pisa.hdr"), "prefiltered = \"no_such_folder\"");
    let dir = scene.parent().unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "no_such_folder/sh.json", dir);
}

#[test]
fn broken_vignette_image_names_the_file() {
    let dir = temp_dir("cli-vignette");
    std::fs::write(dir.join("mask.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let text = SMALL_SCENE.replace("PROBE", &asset("probes/pisa.hdr").display().to_string()).replace("LAYOUT", "")
        + "[post]\nvignette_image = \"mask.png\"\n";
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "mask.png", &dir);
}

#[test]
fn absurd_image_size_is_a_clean_error() {
    let text = SMALL_SCENE.replace("width = 96", "width = 16000").replace("height = 64", "height = 16000");
    let scene = scene_with_probe_text("cli-absurd", &text);
    let dir = scene.parent().unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_clean_failure(&out, "16000x16000", dir);
}

fn scene_with_probe_text(name: &str, text: &str) -> std::path::PathBuf {
    write_scene(name, &text.replace("PROBE", &asset("probes/pisa.hdr").display().to_string()).replace("LAYOUT", ""))
}

#[test]
fn bench_reports_phases_overrides_and_frames_in_flight() {
    let scene = scene_with_probe("cli-bench", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap();
    let json = |name: &str| dir.join(name);
    // waiting for each frame: per-pass times, the CPU phases and the unaccounted rest
    let out = ibl(&[
        "bench",
        scene.to_str().unwrap(),
        "--frames",
        "3",
        "--set",
        "render.msaa=1",
        "--json",
        json("wait.json").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(json("wait.json")).unwrap()).unwrap();
    assert_eq!(r["sets"][0], "render.msaa=1");
    assert_eq!(r["in_flight"], 1);
    for phase in ["encode", "submit", "wait", "timestamps"] {
        assert!(r["phases"][phase]["median"].as_f64().is_some_and(|v| v >= 0.0), "{phase}: {r}");
    }
    let frame = r["frame_ms"]["median"].as_f64().unwrap();
    assert!(r["phases"]["wait"]["median"].as_f64().unwrap() <= frame, "{r}");
    // the process's CPU time a frame: llvmpipe rasterises on this process's threads, so a
    // frame costs some (it may exceed the wall clock with several threads)
    assert!(r["cpu_ms"]["median"].as_f64().is_some_and(|c| c > 0.0), "{r}");
    // two frames in flight: throughput and latency, no per-pass table
    let out = ibl(&[
        "bench",
        scene.to_str().unwrap(),
        "--frames",
        "4",
        "--in-flight",
        "2",
        "--json",
        json("flight.json").to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(json("flight.json")).unwrap()).unwrap();
    assert_eq!(r["in_flight"], 2);
    assert!(r["fps"].as_f64().is_some_and(|f| f > 0.0), "{r}");
    assert!(r["latency_ms"]["median"].as_f64().is_some_and(|l| l > 0.0), "{r}");
    // a bad override is the file's own error: one line naming the key
    let out = ibl(&["bench", scene.to_str().unwrap(), "--frames", "1", "--set", "render.msaa=3"]);
    assert_clean_failure(&out, "render.msaa", dir);
}

/// `ibl check` names each model's materials (what `material_overrides` keys can name) in a
/// comment after the scene, which stays a TOML file that reads back.
#[test]
fn check_lists_each_models_materials() {
    let dir = temp_dir("cli-check-materials");
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        format!(
            "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 8\nheight = 8\n\
             [[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
            asset("models/Box.glb").display()
        ),
    )
    .unwrap();
    let out = ibl(&["check", scene.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("# objects[0] (") && text.contains("Box.glb): materials: \"Red\""), "{text}");
    ibl::scene::parse_scene(&text, &scene).expect("the output is still a scene file");
    // and what `camera.gltf` can name, where the model has cameras
    std::fs::write(
        &scene,
        format!(
            "[camera]\ngltf = \"#1\"\n[[objects]]\nshape = \"gltf\"\npath = \"{}\"\n",
            asset("models/Cameras/Cameras.gltf").display()
        ),
    )
    .unwrap();
    let out = ibl(&["check", scene.to_str().unwrap()]);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("Cameras.gltf): materials: none; cameras (camera.gltf): #0, #1"), "{text}");
    assert!(text.contains("gltf = \"#1\""), "the camera is written as the file names it: {text}");
}

/// Names in `dir` (hidden ones too).
fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|r| r.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Every frame set in `dir` is whole (exr, post exr, png, json), and no temporary file or lock
/// is left.
fn assert_whole_sets(dir: &Path) -> usize {
    let names = names_in(dir);
    assert!(!names.iter().any(|n| n.contains(".tmp") || n == ".ibl.lock"), "left behind: {names:?}");
    let stems: Vec<&str> = names.iter().filter_map(|n| n.strip_suffix(".json")).collect();
    for s in &stems {
        for f in [format!("{s}.exr"), format!("{s}.png"), format!("{}.exr", s.replacen("frame", "post", 1))] {
            assert!(names.contains(&f), "{f} missing beside {s}.json: {names:?}");
        }
    }
    assert_eq!(names.iter().filter(|n| n.ends_with(".png")).count(), stems.len(), "{names:?}");
    stems.len()
}

/// Under a file-size limit (`ulimit -f`) the write fails as a write error — one line, exit 2 —
/// instead of SIGXFSZ killing the process with no word and its temporary file left.
#[test]
fn a_file_size_limit_is_a_write_error() {
    let scene = scene_with_probe("cli-fsize", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap().join("out");
    std::fs::create_dir_all(&dir).unwrap();
    let out = Command::new("sh")
        .args(["-c", "ulimit -f 8; exec \"$0\" \"$@\"", env!("CARGO_BIN_EXE_ibl"), "render"])
        .args([scene.to_str().unwrap(), "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert_clean_failure(&out, "cannot write", &dir);
    assert!(String::from_utf8_lossy(&out.stderr).contains("too large"), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(assert_whole_sets(&dir), 0);
}

/// SIGTERM (or SIGINT) while a sequence is being written ends the run with one line and exit
/// 128 + 15, its temporary files and lock removed and every set it published whole.
#[test]
fn a_signal_removes_the_temporary_files() {
    let scene = scene_with_probe("cli-signal", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap().join("out");
    for signal in ["-TERM", "-INT"] {
        let _ = std::fs::remove_dir_all(&dir);
        let child = Command::new(env!("CARGO_BIN_EXE_ibl"))
            .args(["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--frames", "400"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let start = std::time::Instant::now();
        while !dir.join("frame_0002.json").exists() && start.elapsed().as_secs() < 120 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        Command::new("kill").args([signal, &child.id().to_string()]).status().unwrap();
        let out = child.wait_with_output().unwrap();
        let code = if signal == "-TERM" { 143 } else { 130 };
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{stderr}");
        assert!(stderr.lines().any(|l| l.contains("interrupted by signal")), "{stderr}");
        let sets = assert_whole_sets(&dir);
        assert!((3..400).contains(&sets), "{sets} sets");
    }
}

/// A render that fails part-way publishes nothing of its frame set: with `frame.png` taken by
/// a folder no frame.exr, post.exr or frame.json appears either.
#[test]
fn a_frame_set_is_published_whole_or_not_at_all() {
    let scene = scene_with_probe("cli-partial", &asset("probes/pisa.hdr"), "");
    let dir = scene.parent().unwrap().join("out");
    std::fs::create_dir_all(dir.join("frame.png")).unwrap();
    let out = ibl(&["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("frame.png") && stderr.contains("a folder is in its place"), "{stderr}");
    assert_eq!(names_in(&dir), vec!["frame.png".to_string()], "nothing else was written");
}

/// Two renders of different scenes into one folder at once never mix their sets: every set is
/// one scene's, byte for byte what that scene renders alone (one writer at a time, through the
/// folder's lock).
#[test]
fn concurrent_renders_into_one_folder_never_mix_their_sets() {
    let a = scene_with_probe("cli-mix-a", &asset("probes/pisa.hdr"), "");
    let b_text = std::fs::read_to_string(&a).unwrap().replace("radius = 1.0", "radius = 0.6");
    let b = write_scene("cli-mix-b", &b_text);
    let frames = "12";
    let render = |scene: &Path, dir: &Path| {
        Command::new(env!("CARGO_BIN_EXE_ibl"))
            .args(["render", scene.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--frames", frames])
            .output()
            .unwrap()
    };
    let (da, db) = (a.parent().unwrap().join("alone"), b.parent().unwrap().join("alone"));
    assert!(render(&a, &da).status.success() && render(&b, &db).status.success());
    let both = a.parent().unwrap().join("both");
    let (ta, tb) = {
        let (a2, both2, b2, both3) = (a.clone(), both.clone(), b.clone(), both.clone());
        (std::thread::spawn(move || render(&a2, &both2)), std::thread::spawn(move || render(&b2, &both3)))
    };
    for t in [ta, tb] {
        let out = t.join().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    }
    assert_eq!(assert_whole_sets(&both), 12);
    for k in 0..12 {
        let json: serde_json::Value =
            serde_json::from_slice(&std::fs::read(both.join(format!("frame_{k:04}.json"))).unwrap()).unwrap();
        let from = if json["scene"].as_str().unwrap().contains("cli-mix-a") { &da } else { &db };
        for f in [format!("frame_{k:04}.exr"), format!("frame_{k:04}.png"), format!("post_{k:04}.exr")] {
            assert!(
                std::fs::read(both.join(&f)).unwrap() == std::fs::read(from.join(&f)).unwrap(),
                "{f} is not {}'s",
                from.display()
            );
        }
    }
}
