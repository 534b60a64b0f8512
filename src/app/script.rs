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

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use serde::Deserialize;

use super::view::SceneView;
use crate::scene;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    #[serde(default = "one")]
    pub frames: u32,
    /// Wait (after `frames`) until this file exists: a test's signal that it has finished
    /// driving the window with real input (xdotool).
    pub wait_for_file: Option<PathBuf>,
    pub orbit: Option<[f32; 2]>,
    pub zoom: Option<f32>,
    #[serde(default)]
    pub frame_scene: bool,
    pub play: Option<bool>,
    pub step: Option<u32>,
    pub set: Option<String>,
    pub probe: Option<PathBuf>,
    pub save_dump: Option<PathBuf>,
    pub save_scene: Option<PathBuf>,
    pub screenshot: Option<PathBuf>,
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
}

pub struct Script {
    pub path: PathBuf,
    pub steps: std::collections::VecDeque<Step>,
    /// Frames rendered since the last step ran.
    pub waited: u32,
    /// When the current step started waiting for its file.
    pub waiting_since: Option<std::time::Instant>,
}

/// How long a step waits for its `wait_for_file`.
pub const FILE_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(120);

impl Script {
    pub fn load(path: &Path) -> Result<Script> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
        let file: File = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), crate::gpu::one_line(&e.to_string())))?;
        Ok(Script { path: path.to_path_buf(), steps: file.step.into(), waited: 0, waiting_since: None })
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
    let mut base: toml::Value = toml::from_str(&scene::to_toml(&view.scene)).context("current scene")?;
    let patch: toml::Value = toml::from_str(fragment)
        .map_err(|e| anyhow::anyhow!("{}: set: {}", origin.display(), crate::gpu::one_line(&e.to_string())))?;
    merge(&mut base, patch);
    let text = toml::to_string(&base)?;
    let parsed = scene::parse_scene(&text, &view.scene.source_path)
        .map_err(|e| anyhow::anyhow!("{}: set: {e}", origin.display()))?;
    // glTF-converted materials are in the text as overrides: the parsed scene has the same list
    view.scene = parsed;
    Ok(())
}
