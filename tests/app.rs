//! The desktop app under Xvfb (`xvfb-run`, Debian package `xvfb`) with lavapipe, driven by
//! `--script`: the window shows the rendered scene (its 3D region equals frame.png of the same
//! state) and the panel; "Save scene" then `ibl render` reproduces the app's frame; a probe that
//! fails to load is reported and the previous one kept. Frames are compared as sRGB code values.

mod common;
use common::*;

use std::path::{Path, PathBuf};
use std::process::Command;

fn ibl() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ibl"))
}

fn read_png(path: &Path) -> (u32, u32, Vec<u8>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    ));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(info.color_type, png::ColorType::Rgb, "{}", path.display());
    buf.truncate(info.buffer_size());
    (info.width, info.height, buf)
}

/// `ibl app SCENE --script SCRIPT --window WINDOW` in a virtual X server.
fn xvfb_app(scene: &Path, script: &Path, window: &str) -> std::process::Output {
    assert!(
        Command::new("xvfb-run").arg("--help").output().is_ok(),
        "xvfb-run not found: install Debian's xvfb (scripts/setup.sh does)"
    );
    Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", env!("CARGO_BIN_EXE_ibl"), "app"])
        .arg(scene)
        .arg("--script")
        .arg(script)
        .args(["--window", window])
        .output()
        .expect("run xvfb-run")
}

/// Run the app on `scene` with `script` (written to `dir`); panics with its output on failure.
fn run_app(scene: &Path, script: &str, dir: &Path) {
    let script_path = dir.join("script.toml");
    std::fs::write(&script_path, script).unwrap();
    let out = xvfb_app(scene, &script_path, "900x520");
    assert!(
        out.status.success(),
        "app failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

struct Shot {
    w: u32,
    px: Vec<u8>,
    view: [u32; 4],
    info: serde_json::Value,
}

fn shot(path: &Path) -> Shot {
    let (w, _, px) = read_png(path);
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path.with_extension("json")).unwrap()).unwrap();
    let v: Vec<u32> = info["view"].as_array().unwrap().iter().map(|x| x.as_u64().unwrap() as u32).collect();
    Shot { w, px, view: [v[0], v[1], v[2], v[3]], info }
}

impl Shot {
    fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = ((y * self.w + x) * 3) as usize;
        [self.px[i], self.px[i + 1], self.px[i + 2]]
    }
}

/// Max and mean absolute code-value difference between the screenshot's 3D view and `frame`.
fn view_vs_frame(s: &Shot, frame: &Path) -> (u8, f64) {
    let (fw, fh, f) = read_png(frame);
    let [x0, y0, vw, vh] = s.view;
    assert_eq!((vw, vh), (fw, fh), "the view is as large as the saved frame");
    let (mut max, mut sum) = (0u8, 0u64);
    for y in 0..fh {
        for x in 0..fw {
            let a = s.at(x0 + x, y0 + y);
            let i = ((y * fw + x) * 3) as usize;
            for c in 0..3 {
                let d = a[c].abs_diff(f[i + c]);
                max = max.max(d);
                sum += d as u64;
            }
        }
    }
    (max, sum as f64 / (fw * fh * 3) as f64)
}

fn same_png(a: &Path, b: &Path) -> u8 {
    let (aw, ah, pa) = read_png(a);
    let (bw, bh, pb) = read_png(b);
    assert_eq!((aw, ah), (bw, bh));
    pa.iter().zip(&pb).map(|(x, y)| x.abs_diff(*y)).max().unwrap_or(0)
}

fn out_dir(name: &str) -> PathBuf {
    let d = temp_dir(name);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn window_shows_the_scene_and_the_panel_and_saved_scene_reproduces_it() {
    let dir = out_dir("app-window");
    let d = dir.display();
    let script = format!(
        r#"
[[step]]
frames = 2
orbit = [80.0, -20.0]
zoom = 60.0
set = '''
[post]
tonemap = "aces"
ev = 0.5
'''
[[step]]
frames = 2
save_scene = "{d}/scene.toml"
save_dump = "{d}/dump"
screenshot = "{d}/window.png"
quit = true
"#
    );
    run_app(&asset("default.toml"), &script, &dir);
    let s = shot(&dir.join("window.png"));
    assert!(s.info["error"].is_null(), "{}", s.info);

    // the 3D region is the rendered frame (and not blank)
    let (max, mean) = view_vs_frame(&s, &dir.join("dump/frame.png"));
    assert!(max <= 2 && mean < 0.05, "view vs frame.png: max {max}, mean {mean}");
    let [x0, y0, vw, vh] = s.view;
    let lum: Vec<f64> = (0..vh)
        .step_by(4)
        .flat_map(|y| (0..vw).step_by(4).map(move |x| (x, y)))
        .map(|(x, y)| s.at(x0 + x, y0 + y).iter().map(|&c| c as f64).sum::<f64>())
        .collect();
    let m = lum.iter().sum::<f64>() / lum.len() as f64;
    let sd = (lum.iter().map(|l| (l - m).powi(2)).sum::<f64>() / lum.len() as f64).sqrt();
    assert!(m > 30.0 && sd > 10.0, "the view looks blank: mean {m}, sd {sd}");

    // the panel is drawn left of the view: many distinct colours (text, widgets), not one fill
    assert!(x0 >= 200, "no room for a panel: view starts at x = {x0}");
    let mut colours = std::collections::HashSet::new();
    for y in (0..vh).step_by(2) {
        for x in (0..x0).step_by(2) {
            colours.insert(s.at(x, y));
        }
    }
    assert!(colours.len() > 40, "the panel has only {} colours", colours.len());

    // the edits reached the saved state, and `ibl render` of it reproduces the app's frame
    let saved = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    assert!(saved.contains("tonemap = \"aces\""), "{saved}");
    let scene = ibl::scene::load_scene(&dir.join("scene.toml")).unwrap();
    let default = ibl::scene::load_scene(&asset("default.toml")).unwrap();
    assert!((scene.camera.position - default.camera.position).length() > 0.1, "the orbit did not move the camera");
    assert_eq!((scene.camera.width, scene.camera.height), (vw, vh));
    let rendered = dir.join("rendered");
    let out = ibl().arg("render").arg(dir.join("scene.toml")).arg("--out").arg(&rendered).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(same_png(&rendered.join("frame.png"), &dir.join("dump/frame.png")), 0);
    let (max, _) = view_vs_frame(&s, &rendered.join("frame.png"));
    assert!(max <= 2, "window vs ibl render of the saved scene: max {max}");
}

#[test]
fn a_probe_that_fails_to_load_is_reported_and_the_previous_one_kept() {
    let dir = out_dir("app-bad-probe");
    let d = dir.display();
    let script = format!(
        r#"
[[step]]
frames = 1
probe = "{d}/no-such-probe.hdr"
[[step]]
frames = 1
save_scene = "{d}/scene.toml"
save_dump = "{d}/dump"
screenshot = "{d}/window.png"
quit = true
"#
    );
    run_app(&asset("default.toml"), &script, &dir);
    let s = shot(&dir.join("window.png"));
    let error = s.info["error"].as_str().unwrap_or_default().to_string();
    assert!(error.contains("no-such-probe.hdr"), "the panel should name the file: {}", s.info);
    let saved = ibl::scene::load_scene(&dir.join("scene.toml")).unwrap();
    let Some(ibl::scene::ProbeSource::File(p)) = saved.probe.map(|p| p.source) else { panic!("no probe") };
    assert!(p.ends_with("st_fagans_interior_1k.hdr"), "{}", p.display());
    let (max, _) = view_vs_frame(&s, &dir.join("dump/frame.png"));
    assert!(max <= 2);
}

#[test]
fn bad_script_and_bad_scene_are_one_line_errors() {
    let dir = out_dir("app-bad-input");
    let script = dir.join("bad.toml");
    std::fs::write(&script, "[[step]]\nframs = 2\n").unwrap();
    for (args, needle) in [
        (
            vec![
                "app".to_string(),
                asset("default.toml").display().to_string(),
                "--script".into(),
                script.display().to_string(),
            ],
            "bad.toml",
        ),
        (vec!["app".to_string(), dir.join("missing.toml").display().to_string()], "missing.toml"),
        (
            vec!["app".to_string(), asset("default.toml").display().to_string(), "--window".into(), "0x9".into()],
            "--window",
        ),
    ] {
        let out = ibl().args(&args).env_remove("DISPLAY").output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && err.trim().lines().count() == 1, "{args:?}: {err}");
    }
}

#[test]
fn a_script_save_that_fails_ends_the_app_with_a_one_line_error() {
    let dir = out_dir("app-bad-save");
    let blocker = dir.join("file");
    std::fs::write(&blocker, "not a folder").unwrap();
    let script = dir.join("script.toml");
    std::fs::write(&script, format!("[[step]]\nsave_dump = \"{}/dump\"\nquit = true\n", blocker.display())).unwrap();
    let out = xvfb_app(&asset("default.toml"), &script, "640x400");
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err.lines().find(|l| l.starts_with("error:")).unwrap_or_default().to_string();
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(line.contains("file/dump"), "{err}");
}

/// Real input: xdotool drags over the view, scrolls and resizes the window while the app runs.
#[test]
fn real_input_orbits_zooms_and_resizes() {
    let dir = out_dir("app-input");
    let d = dir.display();
    let script = format!(
        r#"
[[step]]
frames = 3
save_scene = "{d}/a.toml"
screenshot = "{d}/a.png"
[[step]]
frames = 2
wait_for_file = "{d}/go"
[[step]]
frames = 3
save_scene = "{d}/b.toml"
save_dump = "{d}/bdump"
screenshot = "{d}/b.png"
quit = true
"#
    );
    std::fs::write(dir.join("script.toml"), script).unwrap();
    assert!(
        Command::new("xdotool").arg("version").output().is_ok(),
        "xdotool not found (scripts/setup.sh installs it)"
    );
    // (600, 260) lies in the view of a 900x520 window (the panel is 340 px wide)
    let driver = r#"
set -u
"$IBL" app "$SCENE" --script "$DIR/script.toml" --window 900x520 &
app=$!
for i in $(seq 1200); do [ -f "$DIR/a.json" ] && break; sleep 0.1; done
[ -f "$DIR/a.json" ] || { echo "no first screenshot"; kill $app; exit 1; }
win=$(xdotool search --name '^ibl' | head -n 1)
xdotool mousemove --window "$win" 600 260; sleep 0.5
xdotool mousedown 1; sleep 0.3
for k in 1 2 3 4 5 6 7 8 9 10; do xdotool mousemove_relative -- 15 0; sleep 0.15; done
xdotool mouseup 1; sleep 0.5
for k in 1 2 3 4 5; do xdotool click 4; sleep 0.2; done
sleep 1
xdotool windowsize "$win" 800 480
sleep 2
touch "$DIR/go"
wait $app
"#;
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24", "bash", "-c", driver])
        .env("IBL", env!("CARGO_BIN_EXE_ibl"))
        .env("SCENE", asset("default.toml"))
        .env("DIR", &dir)
        .output()
        .expect("run xvfb-run");
    assert!(
        out.status.success(),
        "driver failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let a = shot(&dir.join("a.png"));
    let b = shot(&dir.join("b.png"));
    let [x, y, w, h] = a.view;
    assert!((x..x + w).contains(&600) && (y..y + h).contains(&260), "the pointer was not over the view: {:?}", a.view);
    // the resize reached the window, and the view was rebuilt at its new size
    assert_eq!(b.info["window"], serde_json::json!([800, 480]), "{}", b.info);
    let sa = ibl::scene::load_scene(&dir.join("a.toml")).unwrap();
    let sb = ibl::scene::load_scene(&dir.join("b.toml")).unwrap();
    assert_eq!((sb.camera.width, sb.camera.height), (b.view[2], b.view[3]));
    assert!(b.view[2] < w, "the view did not shrink with the window: {:?} -> {:?}", a.view, b.view);
    // the drag turned the camera about its target, the scroll brought it closer
    let (da, db) = (sa.camera.position - sa.camera.look_at, sb.camera.position - sb.camera.look_at);
    let turned = da.normalize().dot(db.normalize()).clamp(-1.0, 1.0).acos();
    assert!(turned > 0.3, "the drag turned the camera by {turned} rad only");
    assert!(db.length() < 0.95 * da.length(), "the scroll did not zoom in: {} -> {}", da.length(), db.length());
    let (max, _) = view_vs_frame(&b, &dir.join("bdump/frame.png"));
    assert!(max <= 2, "after the resize the view differs from frame.png by {max}");
}

/// The panel's quality controls as a script sets them: `auto` with a 5 % budget rebuilds the
/// session, which chooses settings; the dump records the choice and the saved scene keeps only
/// the budget (the choice is the renderer's).
#[test]
fn quality_auto_from_the_app_is_chosen_recorded_and_saved_as_a_budget() {
    let dir = out_dir("app-quality");
    let d = dir.display();
    let script = format!(
        r#"
[[step]]
frames = 1
set = '''
[render]
quality = "auto"
error_budget = 0.05
'''
[[step]]
frames = 1
save_scene = "{d}/scene.toml"
save_dump = "{d}/dump"
quit = true
"#
    );
    run_app(&asset("default.toml"), &script, &dir);
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("dump/frame.json")).unwrap()).unwrap();
    let q = &j["quality"];
    assert_eq!(q["mode"], "auto", "{q}");
    assert!((q["error_budget"].as_f64().unwrap() - 0.05).abs() < 1e-9, "{q}");
    assert_eq!(j["settings"]["msaa"], q["chosen"]["msaa"]);
    let saved = std::fs::read_to_string(dir.join("scene.toml")).unwrap();
    assert!(saved.contains("quality = \"auto\"") && !saved.contains("msaa ="), "{saved}");
}
