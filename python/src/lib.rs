//! `ibl._native`: the renderer in a Python process (docs/python.md). A thin layer over the
//! library, as the CLI is: scenes are parsed by `ibl::scene`, rendered by `ibl::session`, and
//! written by `ibl::output`. Pixels cross as bytes, which `ibl/__init__.py` views as numpy
//! arrays without a copy; frame.json crosses as its JSON text. Errors raise `ibl.Error` with the
//! CLI's one-line message.

use std::path::{Path, PathBuf};

use ibl::gpu::{Gpu, PassTimes};
use ibl::session::{Frame, Prepared, Session};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

create_exception!(ibl, Error, PyException, "A scene, probe, model or GPU error: the CLI's one-line message.");

fn err(e: impl std::fmt::Display) -> PyErr {
    Error::new_err(ibl::error::one_line(&e.to_string()))
}

/// Parse `text` (standing for the file `path`) with `TABLE.KEY=VALUE` overrides: the scene or
/// the CLI's error.
fn parse(text: &str, path: &str, sets: &[String]) -> PyResult<ibl::scene::Scene> {
    ibl::scene::parse_scene_with(text, Path::new(path), sets).map_err(err)
}

/// Check a scene as `ibl check` would parse it; raises `Error`.
#[pyfunction]
#[pyo3(signature = (text, path, sets = Vec::new()))]
fn check_scene(text: &str, path: &str, sets: Vec<String>) -> PyResult<()> {
    parse(text, path, &sets).map(|_| ())
}

/// A scene file's text, read as `ibl render` reads it (the same bounds, the same errors), and
/// checked.
#[pyfunction]
fn read_scene(path: PathBuf) -> PyResult<String> {
    ibl::scene::load_scene(&path).map_err(err)?;
    let bytes = ibl::files::read_regular(&path, ibl::limits::MAX_TEXT_BYTES)
        .map_err(|e| err(format!("{}: {e}", path.display())))?;
    String::from_utf8(bytes).map_err(|_| err(format!("{}: not valid UTF-8", path.display())))
}

/// The scene as the renderer reads it, written back as TOML ("Save scene"'s writer).
#[pyfunction]
#[pyo3(signature = (text, path, sets = Vec::new()))]
fn scene_to_toml(text: &str, path: &str, sets: Vec<String>) -> PyResult<String> {
    Ok(ibl::scene::to_toml(&parse(text, path, &sets)?))
}

/// A JSON object (a scene as nested dicts) as TOML text.
#[pyfunction]
fn json_to_toml(json: &str) -> PyResult<String> {
    let value: toml::Table = serde_json::from_str(json).map_err(|e| err(format!("not a scene table: {e}")))?;
    toml::to_string(&value).map_err(|e| err(format!("cannot write the scene as TOML: {e}")))
}

/// The scene format's JSON schema (`ibl schema`).
#[pyfunction]
fn schema() -> String {
    ibl::scene::schema::to_json()
}

/// What `ibl bake` does for a scene: its occlusion (and, unless the file says otherwise, its
/// local light) baked or found in the cache; the bake report as JSON.
#[pyfunction]
#[pyo3(signature = (text, path, sets = Vec::new()))]
fn bake(py: Python<'_>, text: &str, path: &str, sets: Vec<String>) -> PyResult<String> {
    let file = parse(text, path, &sets)?;
    let mut sets = sets;
    sets.push("render.occlusion=\"baked\"".into());
    if !file.render.explicit.local_light {
        sets.push("render.local_light=true".into());
    }
    let scene = parse(text, path, &sets)?;
    let prepared = py.allow_threads(|| Prepared::from_scene(&scene, None)).map_err(err)?;
    let report = prepared.occlusion.as_ref().ok_or_else(|| err("the scene bakes nothing"))?;
    serde_json::to_string(report).map_err(err)
}

/// One rendered frame: the HDR image, the post chain's display-linear result, frame.png's
/// bytes before encoding and frame.json, kept so that `save` writes what `ibl render` would.
#[pyclass(module = "ibl._native")]
struct NativeFrame {
    frame: Frame,
    json: serde_json::Value,
    stages: Vec<ibl::post::StageImage>,
}

/// RGBA float32 pixels as their bytes in native order (numpy views them without a copy).
fn f32_bytes<'py>(py: Python<'py>, px: &[[f32; 4]]) -> Bound<'py, PyBytes> {
    PyBytes::new(py, bytemuck::cast_slice(px))
}

#[pymethods]
impl NativeFrame {
    #[getter]
    fn width(&self) -> u32 {
        self.frame.width
    }
    #[getter]
    fn height(&self) -> u32 {
        self.frame.height
    }
    /// Linear HDR RGBA, float32, rows top down (frame.exr).
    fn hdr_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        f32_bytes(py, &self.frame.rgba)
    }
    /// The post chain's display-linear RGBA, float32 (post.exr).
    fn post_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        f32_bytes(py, &self.frame.display)
    }
    /// frame.png's RGB bytes before encoding.
    fn display_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &ibl::output::display_rgb8(&self.frame.display))
    }
    /// frame.json's text.
    fn info_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.json).map_err(err)
    }
    /// The `--dump-stages` images: (name, width, height, RGBA float32 bytes).
    fn stages<'py>(&self, py: Python<'py>) -> Vec<(String, u32, u32, Bound<'py, PyBytes>)> {
        self.stages.iter().map(|(n, w, h, px)| (n.clone(), *w, *h, f32_bytes(py, px))).collect()
    }
    /// Write `<stem>.exr`, `<stem>.png`, `<stem>.json` and post.exr into `dir`, as `ibl render`.
    #[pyo3(signature = (dir, stem = "frame"))]
    fn save(&self, py: Python<'_>, dir: PathBuf, stem: &str) -> PyResult<Vec<PathBuf>> {
        let paths = py
            .allow_threads(|| {
                let paths = ibl::output::write_dump_with(&dir, stem, &self.frame, &self.json)?;
                if !self.stages.is_empty() {
                    ibl::output::write_stages(&dir, &self.stages)?;
                }
                Ok::<_, ibl::error::Error>(paths)
            })
            .map_err(err)?;
        Ok(vec![paths.exr, paths.png, paths.json])
    }
}

thread_local! {
    /// One device for the renderers of a thread: made by the first, shared by the rest (a
    /// device costs 20–60 ms on lavapipe; a sweep makes a renderer a point). Never dropped: a
    /// device torn down with the thread's locals at exit aborts in the driver.
    static DEVICE: std::cell::Cell<Option<&'static Gpu>> = const { std::cell::Cell::new(None) };
    /// The last environment a renderer of this thread built (probe → cube, mips, SH, the
    /// dominant light, prefilters): the next renderer of the same probe and settings reuses it.
    /// Never dropped, as the device.
    static ENVIRONMENT: std::mem::ManuallyDrop<std::cell::RefCell<ibl::session::EnvironmentCache>> =
        std::mem::ManuallyDrop::new(std::cell::RefCell::new(Default::default()));
}

fn device() -> PyResult<&'static Gpu> {
    DEVICE.with(|d| {
        if let Some(gpu) = d.get() {
            return Ok(gpu);
        }
        let gpu: &'static Gpu = Box::leak(Box::new(Gpu::new().map_err(err)?));
        d.set(Some(gpu));
        Ok(gpu)
    })
}

/// The renderer's prefilters on a probe the caller decoded (`pytools prefilter`, docs/pytools.md):
/// `pixels` are `width × height` float32 RGB texels, row 0 on top, in the renderer's `layout`
/// (docs/conventions.md); `levels` are `(lobe, parameter, face, samples)` with lobe `mirror`,
/// `ggx` (roughness) or `phong` (shininess). Returns each level's and the irradiance cube's
/// float32 RGBA strip (face after face, +X first).
#[pyfunction]
#[pyo3(signature = (pixels, width, height, layout, rotation_y_deg, intensity, base_size, levels, irradiance_size = None))]
#[allow(clippy::too_many_arguments)]
fn prefilter<'py>(
    py: Python<'py>,
    pixels: &[u8],
    width: u32,
    height: u32,
    layout: &str,
    rotation_y_deg: f32,
    intensity: f32,
    base_size: u32,
    levels: Vec<(String, f32, u32, u32)>,
    irradiance_size: Option<u32>,
) -> PyResult<(Vec<Bound<'py, PyBytes>>, Option<Bound<'py, PyBytes>>)> {
    use ibl::ibl::ladder::{prefilter_ladder, Level, Lobe};
    let n = width as usize * height as usize;
    if pixels.len() != n * 12 {
        return Err(err(format!(
            "prefilter: {} bytes for a {width}×{height} RGB float32 image (expected {})",
            pixels.len(),
            n * 12
        )));
    }
    let layout = ibl::probe::Layout::parse(layout).map_err(err)?;
    let layout = ibl::probe::validate_shape(layout, width, height).map_err(err)?;
    let f = |b: &[u8]| f32::from_ne_bytes([b[0], b[1], b[2], b[3]]);
    let data = pixels.chunks_exact(12).map(|c| [f(&c[0..4]), f(&c[4..8]), f(&c[8..12])]).collect();
    let mut image = ibl::probe::Image { width, height, data };
    // NaN, Inf and negative texels are replaced as a probe file's are (src/probe/sanitize.rs)
    ibl::probe::sanitize(&mut image);
    let levels = levels
        .into_iter()
        .map(|(lobe, p, size, samples)| {
            let lobe = match lobe.as_str() {
                "mirror" => Lobe::Mirror,
                "ggx" => Lobe::Ggx(p),
                "phong" => Lobe::Phong(p),
                other => return Err(err(format!("prefilter: unknown lobe {other:?} (mirror, ggx, phong)"))),
            };
            Ok(Level { lobe, size, samples })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let gpu = device()?;
    let src = ibl::ibl::SourceImage { image: &image, layout, rotation_y_deg, intensity };
    let ladder = py.allow_threads(|| prefilter_ladder(gpu, &src, base_size, &levels, irradiance_size)).map_err(err)?;
    let bytes = |px: &[[f32; 4]]| PyBytes::new(py, bytemuck::cast_slice(px));
    Ok((ladder.levels.iter().map(|l| bytes(l)).collect(), ladder.irradiance.as_deref().map(bytes)))
}

/// A scene on the GPU: the probe's environment, the caches and the pipelines stay alive across
/// `render` calls (the device is the thread's, shared by its renderers).
#[pyclass(module = "ibl._native", unsendable)]
struct NativeRenderer {
    gpu: &'static Gpu,
    session: Session,
    stages: bool,
    /// The decoded probe, for the next load of the same file(s) and layout (`update`).
    probe: Option<KeptProbe>,
}

/// A decoded probe with what it was decoded from: the scene's probe file(s) and layout, and
/// each file's size and modification time (a file rewritten since is decoded again).
type KeptProbe = (ProbeStamp, ibl::probe::LoadedProbe);
type ProbeStamp = (ibl::scene::live::ProbeKey, Vec<(u64, Option<std::time::SystemTime>)>);

fn probe_stamp(scene: &ibl::scene::Scene) -> Option<ProbeStamp> {
    use ibl::scene::ProbeSource;
    let key = ibl::scene::live::probe_key(scene)?;
    let files: Vec<&Path> = match &key.0 {
        ProbeSource::File(p) => vec![p.as_path()],
        ProbeSource::Faces(paths) => paths.iter().map(|p| p.as_path()).collect(),
        ProbeSource::Uniform(_) => Vec::new(),
    };
    let stamps = files
        .iter()
        .map(|f| std::fs::metadata(f).map(|m| (m.len(), m.modified().ok())).unwrap_or((u64::MAX, None)))
        .collect();
    Some((key, stamps))
}

/// Parse and prepare a scene (the CPU half of a load), decoding its probe unless `kept` holds
/// it; with the probe to keep for the next load.
fn prepare(
    text: &str,
    path: &str,
    sets: &[String],
    size: Option<(u32, u32)>,
    kept: Option<&KeptProbe>,
) -> PyResult<(Prepared, Option<KeptProbe>)> {
    let mut scene = parse(text, path, sets)?;
    if let Some((w, h)) = size {
        scene.camera.width = w;
        scene.camera.height = h;
        scene.camera.source.height_set = true;
    }
    let stamp = probe_stamp(&scene);
    let cached = kept.filter(|(k, _)| stamp.as_ref() == Some(k)).map(|(_, probe)| probe.clone());
    let prepared = Prepared::from_scene(&scene, cached).map_err(err)?;
    let keep = stamp.map(|s| (s, prepared.probe.clone()));
    Ok((prepared, keep))
}

/// The GPU half, with the thread's environment cache.
fn upload(gpu: &Gpu, prepared: Prepared, stages: bool) -> PyResult<Session> {
    ENVIRONMENT.with(|cache| Session::upload_cached(gpu, prepared, stages, Some(&mut cache.borrow_mut()))).map_err(err)
}

#[pymethods]
impl NativeRenderer {
    #[new]
    #[pyo3(signature = (text, path, sets = Vec::new(), size = None, stages = false))]
    fn new(
        text: &str,
        path: &str,
        sets: Vec<String>,
        size: Option<(u32, u32)>,
        stages: bool,
    ) -> PyResult<NativeRenderer> {
        if let Some((w, h)) = size {
            let ok = |n: u32| (1..=ibl::limits::MAX_DIMENSION).contains(&n);
            if !ok(w) || !ok(h) {
                return Err(err(format!("size must be 1..={} a side, got {w}x{h}", ibl::limits::MAX_DIMENSION)));
            }
        }
        let gpu = device()?;
        let (prepared, probe) = prepare(text, path, &sets, size, None)?;
        let session = upload(gpu, prepared, stages)?;
        Ok(NativeRenderer { gpu, session, stages, probe })
    }

    /// The adapter, as the CLI's first line prints it.
    fn adapter(&self) -> String {
        let a = &self.gpu.adapter;
        format!("{} (driver {} {}, {}, {})", a.name, a.driver, a.driver_info, a.backend, a.device_type)
    }

    #[getter]
    fn fps(&self) -> f32 {
        self.session.fps
    }
    #[setter]
    fn set_fps(&mut self, fps: f32) -> PyResult<()> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(err(format!("fps must be a positive number, got {fps}")));
        }
        self.session.fps = fps;
        Ok(())
    }

    /// Render frame `frame` of the scene's animation (time frame / fps), or the next one
    /// (`None`: what `ibl render --frames N` renders as frame_NNNN), read straight back.
    #[pyo3(signature = (frame = None))]
    fn render(&mut self, frame: Option<u64>) -> PyResult<NativeFrame> {
        let t = frame.map_or(self.session.time(), |f| f as f32 / self.session.fps);
        let gpu = &self.gpu;
        let session = &mut self.session;
        let (out, times): (Option<Frame>, PassTimes) =
            gpu.checked("frame", || session.render_at(gpu, t, true)).map_err(err)?.map_err(err)?;
        let out = out.ok_or_else(|| err("the frame was not read back"))?;
        let json = ibl::output::frame_json(session, &gpu.adapter, &times, &out);
        let stages = if self.stages { session.post.read_stages(gpu).map_err(err)? } else { Vec::new() };
        Ok(NativeFrame { frame: out, json, stages })
    }

    /// `ibl bench`'s report (JSON) over `frames` frames.
    #[pyo3(signature = (frames = 20, read_back = false))]
    fn bench(&mut self, frames: usize, read_back: bool) -> PyResult<String> {
        if frames == 0 {
            return Err(err("frames must be at least 1"));
        }
        let report = ibl::bench::run(&self.gpu, &mut self.session, frames, false, read_back).map_err(err)?;
        serde_json::to_string(&report).map_err(err)
    }

    /// Take the scene `text` (with its overrides): in place when it differs from the one
    /// rendered only in live values (`Session::apply_live`: "in place"), else loaded anew on
    /// the same device, with the decoded probe, the environment and the compiled pipelines
    /// reused where they still hold ("rebuilt").
    #[pyo3(signature = (text, path, sets = Vec::new(), size = None))]
    fn update(
        &mut self,
        text: &str,
        path: &str,
        sets: Vec<String>,
        size: Option<(u32, u32)>,
    ) -> PyResult<&'static str> {
        let (prepared, keep) = prepare(text, path, &sets, size, self.probe.as_ref())?;
        let Some(prepared) = self.session.apply_live(self.gpu, prepared).map_err(err)? else {
            return Ok("in place");
        };
        let fps = self.session.fps;
        self.session = upload(self.gpu, prepared, self.stages)?;
        self.session.fps = fps;
        self.probe = keep;
        Ok("rebuilt")
    }

    /// The scene as the renderer reads it (its choices applied), as TOML.
    fn resolved_toml(&self) -> String {
        ibl::scene::to_toml(&self.session.scene)
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // headless, as the CLI: keep Mesa's device-select layer from probing for a display
    if std::env::var_os("XDG_RUNTIME_DIR").is_none() && std::env::var_os("NODEVICE_SELECT").is_none() {
        std::env::set_var("NODEVICE_SELECT", "1");
    }
    m.add("Error", m.py().get_type::<Error>())?;
    m.add_function(wrap_pyfunction!(read_scene, m)?)?;
    m.add_function(wrap_pyfunction!(check_scene, m)?)?;
    m.add_function(wrap_pyfunction!(scene_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add_function(wrap_pyfunction!(schema, m)?)?;
    m.add_function(wrap_pyfunction!(bake, m)?)?;
    m.add_function(wrap_pyfunction!(prefilter, m)?)?;
    m.add_class::<NativeFrame>()?;
    m.add_class::<NativeRenderer>()?;
    Ok(())
}
