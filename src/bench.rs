//! `ibl bench`: render N frames, report the median and spread of every pass and of the frame.
//! Timings come from GPU timestamp queries where the adapter has them, plus the wall clock of
//! each frame (submit → GPU idle, no readback).

use crate::error::Result;
use crate::gpu::Gpu;
use crate::session::{FramePhases, Session};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// Summary of a series of timings, milliseconds (nearest-rank percentiles).
#[derive(Debug, Serialize)]
pub struct Stat {
    /// 50th percentile.
    pub median: f64,
    /// 10th percentile.
    pub p10: f64,
    /// 90th percentile.
    pub p90: f64,
    /// Fastest.
    pub min: f64,
    /// Slowest.
    pub max: f64,
}

impl Stat {
    /// The summary of `v` (milliseconds); panics if `v` is empty.
    pub fn of(mut v: Vec<f64>) -> Stat {
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
        Stat { median: q(0.5), p10: q(0.1), p90: q(0.9), min: v[0], max: v[v.len() - 1] }
    }
}

/// What `ibl bench` measures and prints (and writes as JSON).
#[derive(Debug, Serialize)]
pub struct BenchReport {
    /// The scene file's path.
    pub scene: String,
    /// The `--set TABLE.KEY=VALUE` overrides applied to it.
    pub sets: Vec<String>,
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// Frames measured (after two warm-up frames).
    pub frames: usize,
    /// The GPU the frames ran on.
    pub adapter: crate::gpu::AdapterReport,
    /// Where the pass times come from: `"gpu-timestamps"` or `"cpu-wall-clock"`.
    pub timing_source: &'static str,
    /// Wall clock per frame (submit + wait), milliseconds.
    pub frame_ms_median: f64,
    /// Wall clock per frame (submit + wait), milliseconds.
    pub frame_ms: Stat,
    /// GPU time of each pass, milliseconds.
    pub passes: BTreeMap<String, Stat>,
    /// Times of the one-off environment build ([`Session::setup_times`]), milliseconds.
    pub setup_passes: Vec<(String, f64)>,
    /// Live cube captures in the scene, and their face size.
    pub captures: usize,
    /// Face edge in texels of the first live capture; `None` without captures.
    pub capture_resolution: Option<u32>,
    /// Measured frames that reused the captures (a static scene's captures are not re-rendered).
    pub capture_frames_skipped: u64,
    /// Capture faces re-rendered and kept unchanged over the whole run, warm-up included
    /// (docs/reflections.md, "Re-rendering what changed").
    pub capture_faces_rendered: u64,
    /// See `capture_faces_rendered`.
    pub capture_faces_kept: u64,
    /// Frames in flight: 1 waits for each frame before the next (the per-pass table); more
    /// submit ahead and measure throughput and latency instead.
    pub in_flight: usize,
    /// With frames in flight: frames per second over the measured frames (wall clock).
    pub fps: Option<f64>,
    /// With frames in flight: submit → finished of each frame, milliseconds.
    pub latency_ms: Option<Stat>,
    /// Where each frame's wall clock went ([`FramePhases`]), milliseconds.
    pub phases: BTreeMap<&'static str, Stat>,
    /// Wall clock minus the sum of the timestamped passes (the time no pass accounts for).
    pub unaccounted_ms: Option<Stat>,
    /// CPU time of the whole process per measured frame (every thread, user + system: on
    /// llvmpipe the rasteriser's threads are the process's), milliseconds; `None` off Unix.
    /// Steadier than the wall clock on a loaded machine (scripts/peer-bench.sh reports both).
    pub cpu_ms: Option<Stat>,
}

/// CPU time the process has used so far (all threads), milliseconds.
fn process_cpu_ms() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        // SAFETY: getrusage writes the struct it is given and nothing else
        if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } == 0 {
            let ms = |t: libc::timeval| t.tv_sec as f64 * 1e3 + t.tv_usec as f64 * 1e-3;
            return Some(ms(u.ru_utime) + ms(u.ru_stime));
        }
    }
    None
}

/// Two frames before the measured ones (first use of a pipeline compiles shaders in the
/// driver), counting those the session has already rendered: a session that rendered one (the
/// Python module's render, then bench) warms up with one, so its measured frames are the same
/// frames `ibl bench` measures. Returns the capture-skip count the measured frames start from.
fn warm_up(gpu: &Gpu, session: &mut Session) -> Result<u64> {
    while session.renderer.frame_index() < 2 {
        session.render(gpu)?;
    }
    Ok(session.renderer.captures_skipped)
}

impl BenchReport {
    /// What both kinds of run report alike; the per-pass, phase and in-flight fields empty.
    fn common(gpu: &Gpu, session: &Session, frames: usize, skipped_before: u64, frame_ms: Stat) -> BenchReport {
        BenchReport {
            scene: session.scene.source_path.display().to_string(),
            sets: Vec::new(),
            width: session.renderer.width,
            height: session.renderer.height,
            frames,
            adapter: gpu.adapter.clone(),
            timing_source: "cpu-wall-clock",
            frame_ms_median: frame_ms.median,
            frame_ms,
            passes: BTreeMap::new(),
            setup_passes: session.setup_times.passes.clone(),
            captures: session.renderer.capture_count(),
            capture_resolution: session.renderer.capture_resolution(),
            capture_frames_skipped: session.renderer.captures_skipped - skipped_before,
            capture_faces_rendered: session.renderer.face_counts().0,
            capture_faces_kept: session.renderer.face_counts().1,
            phases: BTreeMap::new(),
            unaccounted_ms: None,
            cpu_ms: None,
            in_flight: 1,
            fps: None,
            latency_ms: None,
        }
    }
}

/// Renders two warm-up frames, then `frames` (at least 1) timed ones; `progress` shows a
/// progress bar on the terminal. `read_back` also reads every frame back to the CPU (the HDR
/// frame, the display image and the post report), as `ibl render` does before writing it: the
/// soak run's path (docs/reliability.md); its frame times include the readback.
pub fn run(gpu: &Gpu, session: &mut Session, frames: usize, progress: bool, read_back: bool) -> Result<BenchReport> {
    let frames = frames.max(1);
    let skipped_before = warm_up(gpu, session)?;
    let bar = progress.then(|| indicatif::ProgressBar::new(frames as u64));
    let mut wall = Vec::with_capacity(frames);
    let mut per_pass: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut source = "cpu-wall-clock";
    let mut phases: Vec<FramePhases> = Vec::with_capacity(frames);
    let mut unaccounted = Vec::with_capacity(frames);
    let mut cpu = Vec::with_capacity(frames);
    for _ in 0..frames {
        let start = Instant::now();
        let cpu_start = process_cpu_ms();
        let (times, ph) = if read_back {
            let (frame, times) = session.render(gpu)?;
            std::hint::black_box(frame);
            (times, FramePhases::default())
        } else {
            session.render_phased(gpu)?
        };
        let ms = start.elapsed().as_secs_f64() * 1e3;
        wall.push(ms);
        if let (Some(a), Some(b)) = (cpu_start, process_cpu_ms()) {
            cpu.push(b - a);
        }
        if times.source == "gpu-timestamps" {
            unaccounted.push(ms - times.total_ms());
        }
        phases.push(ph);
        source = times.source;
        for (k, v) in times.passes {
            per_pass.entry(k).or_default().push(v);
        }
        if let Some(b) = &bar {
            b.inc(1);
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let phase = |f: fn(&FramePhases) -> f64| Stat::of(phases.iter().map(f).collect());
    Ok(BenchReport {
        timing_source: source,
        passes: per_pass.into_iter().map(|(k, v)| (k, Stat::of(v))).collect(),
        phases: BTreeMap::from([
            ("encode", phase(|p| p.encode)),
            ("submit", phase(|p| p.submit)),
            ("wait", phase(|p| p.wait)),
            ("timestamps", phase(|p| p.timestamps)),
        ]),
        unaccounted_ms: (!unaccounted.is_empty()).then(|| Stat::of(unaccounted)),
        cpu_ms: (!cpu.is_empty()).then(|| Stat::of(cpu)),
        ..BenchReport::common(gpu, session, frames, skipped_before, Stat::of(wall))
    })
}

/// Frames in flight: two warm-up frames, then `frames` submitted with at most `in_flight`
/// (≥ 2) outstanding. Throughput (frames per second) is the measured frames over the wall
/// clock from the first submit to the last completion; a frame's latency runs from its submit
/// to the moment the GPU reports it done. No timestamps (one resolve buffer serves one frame).
pub fn run_in_flight(gpu: &Gpu, session: &mut Session, frames: usize, in_flight: usize) -> Result<BenchReport> {
    use std::collections::VecDeque;
    use std::sync::{Arc, Mutex};
    let frames = frames.max(1);
    session.set_timestamps(gpu, false);
    let skipped_before = warm_up(gpu, session)?;
    let done: Arc<Mutex<Vec<(usize, Instant)>>> = Arc::default();
    let mut submitted = Vec::with_capacity(frames);
    let mut queue = VecDeque::new();
    let start = Instant::now();
    for i in 0..frames {
        if queue.len() >= in_flight {
            gpu.wait_for(queue.pop_front().expect("non-empty"))?;
        }
        submitted.push(Instant::now());
        queue.push_back(session.submit_frame(gpu));
        let done = done.clone();
        gpu.queue
            .on_submitted_work_done(move || done.lock().unwrap_or_else(|p| p.into_inner()).push((i, Instant::now())));
    }
    gpu.wait()?;
    let total = start.elapsed().as_secs_f64();
    let done = done.lock().unwrap_or_else(|p| p.into_inner()).clone();
    let latency: Vec<f64> = done.iter().map(|(i, t)| t.duration_since(submitted[*i]).as_secs_f64() * 1e3).collect();
    let per_frame = total * 1e3 / frames as f64;
    Ok(BenchReport {
        in_flight,
        fps: Some(frames as f64 / total),
        latency_ms: (!latency.is_empty()).then(|| Stat::of(latency)),
        ..BenchReport::common(gpu, session, frames, skipped_before, Stat::of(vec![per_frame]))
    })
}

impl BenchReport {
    /// Prints the report as a table on stdout.
    pub fn print(&self) {
        println!(
            "scene {} at {}x{}, {} frames on {} ({})",
            self.scene, self.width, self.height, self.frames, self.adapter.name, self.adapter.backend
        );
        println!("{:<16} {:>9} {:>9} {:>9}", "pass", "median", "p10", "p90");
        // without timestamps the only "pass" is the frame itself, printed below
        for (k, s) in self.passes.iter().filter(|_| self.timing_source == "gpu-timestamps") {
            println!("{:<16} {:>7.3}ms {:>7.3}ms {:>7.3}ms", k, s.median, s.p10, s.p90);
        }
        if let Some(u) = &self.unaccounted_ms {
            println!(
                "{:<16} {:>7.3}ms {:>7.3}ms {:>7.3}ms   (wall clock − passes)",
                "unaccounted", u.median, u.p10, u.p90
            );
        }
        if let Some(c) = &self.cpu_ms {
            println!("{:<16} {:>7.3}ms {:>7.3}ms {:>7.3}ms   (all threads)", "process cpu", c.median, c.p10, c.p90);
        }
        let f = &self.frame_ms;
        if let (Some(fps), Some(l)) = (self.fps, &self.latency_ms) {
            println!("{} frames in flight: {:.2} frames/s ({:.3} ms a frame)", self.in_flight, fps, 1e3 / fps);
            println!("{:<16} {:>7.3}ms {:>7.3}ms {:>7.3}ms   (submit → done)", "latency", l.median, l.p10, l.p90);
            return;
        }
        println!(
            "{:<16} {:>7.3}ms {:>7.3}ms {:>7.3}ms   (wall clock, {})",
            "frame", f.median, f.p10, f.p90, self.timing_source
        );
        for (k, s) in &self.phases {
            println!("  cpu {:<12} {:>7.3}ms {:>7.3}ms {:>7.3}ms", k, s.median, s.p10, s.p90);
        }
    }
}
