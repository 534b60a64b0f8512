//! `ibl app --script FILE`: drive the app without a person, for tests and screenshots. A script
//! is a TOML list of steps; each step waits `frames` rendered frames, then does what it names,
//! through the same calls the panel makes (docs/app.md has the format).
//!
//! ```toml
//! [[step]]
//! frames = 2
//! orbit = [60.0, 0.0]        # a mouse drag of (dx, dy) pixels over the view
//! zoom = 120.0               # a scroll of this many points (positive = closer)
//! frame_scene = false        # a double-click
//! set = '''                  # scene-file keys merged into the current state
//! [post]
//! tonemap = "aces"
//! '''
//! [[step]]
//! wait_for_file = "out/app/go"   # until a test driving the window with xdotool says so
//! probe = "assets/probes/rooitou_park_1k.hdr"
//! save_scene = "out/app/scene.toml"
//! save_dump = "out/app"
//! screenshot = "out/app/window.png"
//! quit = true
//! ```
//!
//! A top-level `repeat_until_file = "PATH"` runs the steps over and over until that file exists,
//! then quits at the end of the pass: the soak run (docs/reliability.md) tours the app so for as
//! long as it likes (assets/scripts/tour.toml).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Deserialize;

use super::view::SceneView;
use crate::scene;

/// One `[[step]]`: wait, then act.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Rendered frames to wait before the step runs.
    #[serde(default = "one")]
    pub frames: u32,
    /// Wait (after `frames`) until this file exists: a test's signal that it has finished
    /// driving the window with real input (xdotool).
    pub wait_for_file: Option<PathBuf>,
    /// A mouse drag of (dx, dy) pixels over the view.
    pub orbit: Option<[f32; 2]>,
    /// A scroll of this many points (positive = closer).
    pub zoom: Option<f32>,
    /// A double-click: frame the whole scene.
    #[serde(default)]
    pub frame_scene: bool,
    /// Play or pause the animation.
    pub play: Option<bool>,
    /// Advance the animation by this many frames.
    pub step: Option<u32>,
    /// Scene-file keys (TOML) merged into the current state, checked as a scene file.
    pub set: Option<String>,
    /// Load this probe.
    pub probe: Option<PathBuf>,
    /// Write a frame dump (EXR, PNG, JSON) into this folder.
    pub save_dump: Option<PathBuf>,
    /// Write the current state as a scene file.
    pub save_scene: Option<PathBuf>,
    /// Write the window as a PNG.
    pub screenshot: Option<PathBuf>,
    /// Quit once this step's frame is shown.
    #[serde(default)]
    pub quit: bool,
}

fn one() -> u32 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    step: Vec<Step>,
    repeat_until_file: Option<PathBuf>,
}

/// A loaded script: its steps still to run, and where it stands.
pub struct Script {
    /// The script file (named in errors).
    pub path: PathBuf,
    /// The steps still to run in this pass.
    pub steps: std::collections::VecDeque<Step>,
    /// Frames rendered since the last step ran.
    pub waited: u32,
    /// When the current step started waiting for its file.
    pub waiting_since: Option<std::time::Instant>,
    /// Every step, to start again from while `repeat_until_file` does not exist.
    pub all: Vec<Step>,
    /// Run the steps again and again until this file exists.
    pub repeat_until_file: Option<PathBuf>,
}

/// How long a step waits for its `wait_for_file`.
pub const FILE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(120);

impl Script {
    /// Read the script file `path` (a regular file under the size limit, UTF-8 TOML).
    pub fn load(path: &Path) -> Result<Script> {
        let bytes = crate::files::read_regular(path, crate::limits::MAX_TEXT_BYTES)
            .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let text = String::from_utf8(bytes).map_err(|_| anyhow::anyhow!("{}: not valid UTF-8", path.display()))?;
        Script::parse(&text, path)
    }

    /// A script from its text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Script> {
        let file: File = toml::from_str(text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), crate::error::one_line(&e.to_string())))?;
        anyhow::ensure!(
            !(file.step.is_empty() && file.repeat_until_file.is_some()),
            "{}: repeat_until_file needs at least one [[step]]",
            path.display()
        );
        Ok(Script {
            path: path.to_path_buf(),
            steps: file.step.clone().into(),
            waited: 0,
            waiting_since: None,
            all: file.step,
            repeat_until_file: file.repeat_until_file,
        })
    }

    /// At the end of a pass through the steps: start again (true) unless `repeat_until_file`
    /// is absent or exists.
    pub fn repeat(&mut self) -> bool {
        match &self.repeat_until_file {
            Some(f) if !f.exists() => {
                self.steps = self.all.clone().into();
                true
            }
            _ => false,
        }
    }
}

/// Merge `patch` into `base`: tables key by key, arrays of tables element by element, anything
/// else replaced.
fn merge(base: &mut toml::Value, patch: toml::Value) {
    match (base, patch) {
        (toml::Value::Table(b), toml::Value::Table(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(existing) => merge(existing, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (toml::Value::Array(b), toml::Value::Array(p))
            if b.iter().chain(p.iter()).all(|v| v.is_table()) && !p.is_empty() =>
        {
            for (i, v) in p.into_iter().enumerate() {
                match b.get_mut(i) {
                    Some(existing) => merge(existing, v),
                    None => b.push(v),
                }
            }
        }
        (b, p) => *b = p,
    }
}

/// The current scene with the keys of `fragment` (scene-file TOML) set, checked by the scene
/// parser like any scene file.
pub fn apply_set(view: &mut SceneView, fragment: &str, origin: &Path) -> Result<()> {
    view.scene = merged_scene(&view.scene, fragment, origin)?;
    Ok(())
}

/// `scene` with the keys of `fragment` set (a script step's `set`), checked by the scene parser;
/// `origin` (the script) names it in errors.
pub fn merged_scene(scene: &scene::Scene, fragment: &str, origin: &Path) -> Result<scene::Scene> {
    let mut base: toml::Value = toml::from_str(&scene::to_toml(scene)).context("current scene")?;
    let patch: toml::Value = toml::from_str(fragment)
        .map_err(|e| anyhow::anyhow!("{}: set: {}", origin.display(), crate::error::one_line(&e.to_string())))?;
    merge(&mut base, patch);
    let text = toml::to_string(&base)?;
    // glTF-converted materials are in the text as overrides: the parsed scene has the same list
    scene::parse_scene(&text, &scene.source_path).map_err(|e| anyhow::anyhow!("{}: set: {e}", origin.display()))
}
