//! `ibl` command line: render, bench, app. Every failure is one line on stderr and exit code 2.

use anyhow::Result;
use clap::{Parser, Subcommand};
use ibl::gpu::Gpu;
use ibl::session::{Prepared, Session};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "ibl", version, about = "Real-time HDR image-based-lighting renderer")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene and write frame.exr, frame.png and frame.json into a folder.
    Render {
        scene: PathBuf,
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Override the camera's image width.
        #[arg(long)]
        width: Option<u32>,
        /// Override the camera's image height.
        #[arg(long)]
        height: Option<u32>,
        /// Render a sequence of N frames (frame_0000.exr, …) instead of one frame.exr.
        #[arg(long)]
        frames: Option<u32>,
        /// Frames per second of the sequence (default: the scene's [animation] fps).
        #[arg(long)]
        fps: Option<f32>,
        /// Also write every post-chain stage as stage_<name>.exr (docs/post.md).
        #[arg(long)]
        dump_stages: bool,
        /// Override a scene key, checked as the file's own: `--set render.msaa=1` (repeatable).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        sets: Vec<String>,
    },
    /// The desktop app: the renderer in a window with every parameter in an egui panel.
    #[cfg(feature = "app")]
    App {
        /// Scene file (default: assets/default.toml).
        scene: Option<PathBuf>,
        /// Drive the app from a script of steps (docs/app.md), e.g. for tests under Xvfb.
        #[arg(long)]
        script: Option<PathBuf>,
        /// Window size in pixels, WxH.
        #[arg(long, default_value = "1280x720")]
        window: String,
    },
    /// Bake the scene's ambient occlusion (docs/occlusion.md) into `.ibl-cache` beside it, where
    /// renders with `[render] occlusion = "baked"` find it; `--out` also copies the bake there.
    Bake {
        scene: PathBuf,
        /// Also copy the bake into this folder (to ship it: as `.ibl-cache/` beside the scene).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Check a scene file and print it with every default written out (the TOML the app's
    /// "Save scene" writes); exit 2 with the first problem otherwise.
    Check { scene: PathBuf },
    /// Write the scene file's schema (every table, key, type, default and range) as JSON: the
    /// file pytools reads (pytools/pytools/scene_schema.json).
    Schema {
        /// Write to this file instead of stdout.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Render N frames and report the median and spread of per-pass and frame times.
    Bench {
        scene: PathBuf,
        #[arg(long, default_value_t = 100)]
        frames: usize,
        #[arg(long)]
        json: Option<PathBuf>,
        #[arg(long)]
        width: Option<u32>,
        #[arg(long)]
        height: Option<u32>,
        /// Override the face size of every dynamic cube capture (power of two, 16..=1024).
        #[arg(long)]
        capture_resolution: Option<u32>,
        /// Override a scene key, checked as the file's own: `--set render.msaa=1` (repeatable).
        #[arg(long = "set", value_name = "TABLE.KEY=VALUE")]
        sets: Vec<String>,
        /// Record GPU timestamps around every pass (`off`: wall clock only; on llvmpipe each
        /// timestamped pass costs a flush).
        #[arg(long, default_value = "on", value_parser = ["on", "off"])]
        timestamps: String,
        /// Frames in flight: 1 waits for each frame (per-pass times); 2 or more submit ahead
        /// and report frames per second and latency instead.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=8))]
        in_flight: u32,
        /// Read every frame back to the CPU as `ibl render` does (the soak run); with
        /// `--in-flight 1` only.
        #[arg(long)]
        read_back: bool,
    },
}

fn size(scene_w: Option<u32>, scene_h: Option<u32>) -> Result<Option<(u32, u32)>> {
    match (scene_w, scene_h) {
        (None, None) => Ok(None),
        (Some(w), Some(h)) => {
            // the scene file's own camera keys are held to the same bounds (docs/reliability.md)
            let max = ibl::limits::MAX_DIMENSION;
            if !(1..=max).contains(&w) || !(1..=max).contains(&h) {
                anyhow::bail!("--width {w} --height {h}: each side must be 1 to {max} pixels");
            }
            if w as u64 * h as u64 > ibl::limits::MAX_PIXELS {
                anyhow::bail!("--width {w} --height {h}: over {} pixels", ibl::limits::MAX_PIXELS);
            }
            Ok(Some((w, h)))
        }
        _ => anyhow::bail!("--width and --height go together"),
    }
}

fn parse_size(s: &str) -> Option<(u32, u32)> {
    let (w, h) = s.split_once('x')?;
    let (w, h) = (w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?);
    let ok = |v: u32| (64..=16384).contains(&v);
    (ok(w) && ok(h)).then_some((w, h))
}

/// assets/default.toml of the working directory, else of the source tree the binary was built in.
fn default_scene() -> PathBuf {
    let here = PathBuf::from("assets/default.toml");
    if here.is_file() {
        here
    } else {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/default.toml"))
    }
}

/// The load's warnings, one line each on stderr.
/// A progress bar on stderr for long work, `done / total` (hidden when stderr is no terminal).
fn progress_bar(what: &'static str) -> Box<dyn Fn(usize, usize) + Send + Sync> {
    let bar = indicatif::ProgressBar::new(0).with_message(what);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Box::new(move |done, total| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if done >= total {
            bar.finish_and_clear();
        }
    })
}

fn warn(prepared: &Prepared) {
    for w in &prepared.warnings {
        eprintln!("warning: {w}");
    }
}

fn gpu() -> Result<Gpu> {
    let gpu = Gpu::new()?;
    let a = &gpu.adapter;
    println!("adapter: {} (driver {} {}, {}, {})", a.name, a.driver, a.driver_info, a.backend, a.device_type);
    Ok(gpu)
}

fn run(cli: Cli) -> Result<()> {
    // a long occlusion bake (while loading any scene that asks for one) shows its progress
    ibl::bake::set_progress(Some(progress_bar("occlusion bake")));
    match cli.command {
        Command::Render { scene, out, width, height, frames, fps, dump_stages, sets } => {
            if let Some(f) = fps {
                anyhow::ensure!(f.is_finite() && f > 0.0, "--fps must be a positive number, got {f}");
            }
            anyhow::ensure!(frames != Some(0), "--frames must be at least 1");
            let prepared = Prepared::load_with(&scene, size(width, height)?, &sets)?;
            warn(&prepared);
            let gpu = gpu()?;
            let mut session = Session::upload_with(&gpu, prepared, dump_stages)?;
            if let Some(f) = fps {
                session.fps = f;
            }
            let count = frames.unwrap_or(1);
            let bar = (count > 1).then(|| indicatif::ProgressBar::new(count as u64));
            for i in 0..count {
                let (frame, times) = gpu.checked("frame", || session.render(&gpu))??;
                let stem = if frames.is_some() { format!("frame_{i:04}") } else { "frame".to_string() };
                let paths = ibl::output::write_dump(&out, &stem, &session, &gpu.adapter, &times, &frame)?;
                if dump_stages {
                    ibl::output::write_stages(&out, &session.post.read_stages(&gpu)?)?;
                }
                match &bar {
                    Some(b) => b.inc(1),
                    None => println!(
                        "wrote {} ({}x{}), {} and {}",
                        paths.png.display(),
                        frame.width,
                        frame.height,
                        paths.exr.display(),
                        paths.json.display()
                    ),
                }
            }
            if let Some(b) = bar {
                b.finish_and_clear();
                println!(
                    "wrote {count} frames to {}/frame_NNNN.{{exr,png,json}} at {} fps",
                    out.display(),
                    session.fps
                );
            }
        }
        #[cfg(feature = "app")]
        Command::App { scene, script, window } => {
            let scene = scene.unwrap_or_else(default_scene);
            let window = parse_size(&window).ok_or_else(|| {
                anyhow::anyhow!("--window: expected WxH with each side in 64..=16384, got '{window}'")
            })?;
            ibl::app::run(ibl::app::Options { scene, script, window })?;
        }
        Command::Bake { scene, out } => {
            // what a render with occlusion = "baked" bakes; the local light too unless the file
            // says otherwise (as `occlusion = "auto"` would choose for a static scene)
            let file = ibl::scene::load_scene(&scene)?;
            let mut sets = vec!["render.occlusion=\"baked\"".to_string()];
            if !file.render.explicit.local_light {
                sets.push("render.local_light=true".to_string());
            }
            let prepared = Prepared::load_with(&scene, None, &sets)?;
            warn(&prepared);
            let r = prepared.occlusion.as_ref().expect("occlusion = baked bakes");
            let verb = if r.source == "cache" { "found" } else { "baked" };
            println!(
                "{verb} {} vertices + {} plane grid points × {} rays against {} triangles and {} spheres in {:.1} s (mean visibility {:.3}): {}",
                r.vertices,
                r.plane_points,
                r.samples,
                r.occluder_triangles,
                r.occluder_spheres,
                r.seconds,
                r.mean_visibility,
                r.file.display()
            );
            if let Some(l) = &r.local_light {
                let verb = if l.source == "cache" { "found" } else { "baked" };
                println!(
                    "{verb} the local light of {} points in {:.1} s (mean ΔE luminance {:.4}): {}",
                    l.points,
                    l.seconds,
                    l.mean_delta_luminance,
                    l.file.display()
                );
            }
            if let Some(dir) = out {
                std::fs::create_dir_all(&dir).map_err(|e| anyhow::anyhow!("{}: cannot create: {e}", dir.display()))?;
                for file in std::iter::once(&r.file).chain(r.local_light.as_ref().map(|l| &l.file)) {
                    let to = dir.join(file.file_name().expect("a bake file has a name"));
                    std::fs::copy(file, &to).map_err(|e| anyhow::anyhow!("{}: cannot write: {e}", to.display()))?;
                    println!("copied to {}", to.display());
                }
            }
        }
        Command::Check { scene } => {
            let s = ibl::scene::load_scene(&scene)?;
            print!("{}", ibl::scene::to_toml(&s));
            // what each model's material_overrides keys can name (a comment: the TOML stays the scene)
            for (i, o) in s.objects.iter().enumerate() {
                if let ibl::scene::Shape::Gltf { path, .. } = &o.shape {
                    let line = match ibl::scene::material_names(path) {
                        Ok(names) => {
                            let names: Vec<String> = names
                                .iter()
                                .enumerate()
                                .map(|(k, n)| n.as_ref().map_or(format!("#{k} (unnamed)"), |n| format!("{n:?}")))
                                .collect();
                            format!("materials: {}", if names.is_empty() { "none".into() } else { names.join(", ") })
                        }
                        Err(e) => format!("cannot list its materials: {e}"),
                    };
                    let line = match ibl::scene::camera_names(path) {
                        Ok(names) if names.is_empty() => line,
                        Ok(names) => format!("{line}; cameras (camera.gltf): {}", names.join(", ")),
                        Err(_) => line,
                    };
                    println!("# objects[{i}] ({}): {line}", path.display());
                }
            }
        }
        Command::Schema { out: None } => print!("{}", ibl::scene::schema::to_json()),
        Command::Schema { out: Some(path) } => {
            ibl::files::write_atomic(&path, ibl::scene::schema::to_json().as_bytes())?
        }
        Command::Bench {
            scene,
            frames,
            json,
            width,
            height,
            capture_resolution,
            sets,
            timestamps,
            in_flight,
            read_back,
        } => {
            anyhow::ensure!(!(read_back && in_flight > 1), "--read-back needs --in-flight 1");
            let mut prepared = Prepared::load_with(&scene, size(width, height)?, &sets)?;
            warn(&prepared);
            if let Some(r) = capture_resolution {
                anyhow::ensure!(
                    r.is_power_of_two() && (16..=1024).contains(&r),
                    "--capture-resolution must be a power of two in 16..=1024, got {r}"
                );
                prepared.scene.objects.iter_mut().for_each(|o| o.capture.resolution = Some(r));
                prepared.scene.capture_points.iter_mut().for_each(|p| p.settings.resolution = Some(r));
            }
            let gpu = gpu()?;
            let mut session = Session::upload(&gpu, prepared)?;
            session.set_timestamps(&gpu, timestamps == "on");
            let mut report = if in_flight > 1 {
                ibl::bench::run_in_flight(&gpu, &mut session, frames, in_flight as usize)?
            } else {
                ibl::bench::run(&gpu, &mut session, frames, true, read_back)?
            };
            report.sets = sets;
            report.print();
            if let Some(path) = json {
                ibl::files::write_atomic(&path, &serde_json::to_vec_pretty(&report)?)?;
            }
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    ibl::files::install_signal_cleanup();
    // A bug must still end as one line and a non-zero exit, never a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        eprintln!("error: internal error: {}", ibl::error::one_line(&msg));
        std::process::exit(3);
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // --help and --version print as clap writes them; a usage error is one line, exit 2
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            let text = e.render().to_string();
            let first = text.lines().find(|l| !l.trim().is_empty()).unwrap_or("bad arguments");
            let msg = first.trim().trim_start_matches("error:").trim();
            eprintln!("error: {} (ibl --help lists the arguments)", ibl::error::one_line(msg));
            return ExitCode::from(2);
        }
    };
    // Headless: keep Mesa's device-select layer from probing for a display (it prints to stderr
    // when there is none). Set before any thread exists; we choose the adapter ourselves.
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", ibl::error::one_line(&format!("{e:#}")));
            ExitCode::from(2)
        }
    }
}
