//! `ibl app`: the renderer in a winit window with an egui panel (egui-wgpu on the renderer's own
//! device). Plumbing only: the scene side is `view.rs`, the panel `ui.rs`, the test driver
//! `script.rs`.
//!
//! Per redraw: egui builds the panel (edits land in `SceneView::scene`), `SceneView::sync`
//! applies them (uniforms, post chain or a rebuild), the scene renders into the view texture,
//! and egui draws the panel and that texture into the window's surface.

pub mod script;
mod ui;
mod view;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, ControlFlow, EventLoop};
use winit::window::{Window, WindowId};

use crate::gpu::Gpu;
use script::Script;
use ui::{Requests, UiState};
use view::SceneView;

/// Width of the side panel in points.
const PANEL_WIDTH: f32 = 340.0;

/// How `ibl app` was started.
pub struct Options {
    /// The scene file opened first.
    pub scene: PathBuf,
    /// Steps to run instead of waiting for a user (docs/app.md), e.g. under Xvfb in tests.
    pub script: Option<PathBuf>,
    /// Inner size of the window in physical pixels.
    pub window: (u32, u32),
}

/// Open the window and run until it is closed (or the script quits). Errors that stop the app
/// (no display, no adapter, a scene that does not load) come back as one-line errors.
pub fn run(options: Options) -> Result<()> {
    let script = options.script.as_deref().map(Script::load).transpose()?;
    // fail on a bad scene before opening anything
    crate::scene::load_scene(&options.scene)?;
    let event_loop = EventLoop::new().map_err(|e| {
        anyhow::anyhow!("cannot open a window: {} (is DISPLAY set? `xvfb-run ibl app` works headless)", e)
    })?;
    event_loop.set_control_flow(ControlFlow::Poll);
    let mut app = App { options, script, running: None, result: Ok(()) };
    event_loop.run_app(&mut app).map_err(|e| anyhow::anyhow!("event loop: {e}"))?;
    app.result
}

struct App {
    options: Options,
    script: Option<Script>,
    running: Option<Running>,
    result: Result<()>,
}

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    gpu: Gpu,
    egui_ctx: egui::Context,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
    view_id: egui::TextureId,
    view: SceneView,
    ui: UiState,
    /// The view size the panel asked for, and since when (rebuild once it holds still).
    wanted: ((u32, u32), Instant),
    /// Where the 3D view was drawn last frame, in physical pixels (for screenshots).
    view_rect: [u32; 4],
    minimised: bool,
    /// The script's last step asked to quit once this frame is shown.
    quit_requested: bool,
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match Running::new(event_loop, &self.options) {
            Ok(r) => self.running = Some(r),
            Err(e) => {
                self.result = Err(e);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(r) = self.running.as_mut() else { return };
        let _ = r.egui_state.on_window_event(&r.window, &event);
        match event {
            WindowEvent::CloseRequested | WindowEvent::Destroyed => event_loop.exit(),
            WindowEvent::Resized(size) => {
                r.minimised = size.width == 0 || size.height == 0;
                if !r.minimised {
                    r.config.width = size.width;
                    r.config.height = size.height;
                    r.surface.configure(&r.gpu.device, &r.config);
                }
                r.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = r.redraw(self.script.as_mut()) {
                    self.result = Err(e);
                    event_loop.exit();
                } else if r.quit_requested {
                    event_loop.exit();
                }
            }
            _ => {}
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(r) = &self.running {
            if r.minimised {
                std::thread::sleep(Duration::from_millis(50));
            }
            r.window.request_redraw();
        }
    }
}

impl Running {
    fn new(event_loop: &ActiveEventLoop, options: &Options) -> Result<Running> {
        let (w, h) = options.window;
        let attributes = Window::default_attributes()
            .with_title(format!("ibl — {}", options.scene.display()))
            .with_inner_size(winit::dpi::PhysicalSize::new(w, h));
        let window = Arc::new(event_loop.create_window(attributes).context("cannot create the window")?);
        let display = Box::new(event_loop.owned_display_handle());
        let (gpu, surface) =
            Gpu::with_surface(wgpu::InstanceDescriptor::new_with_display_handle(display), |instance| {
                Ok(Some(
                    instance.create_surface(window.clone()).map_err(|e| {
                        crate::error::Error::Gpu(format!("cannot create a surface for the window: {e}"))
                    })?,
                ))
            })?;
        let surface = surface.expect("made above");
        let caps = surface.get_capabilities(&gpu.wgpu_adapter);
        // a non-sRGB surface: egui draws in gamma space, and the view texture already holds the
        // sRGB code values of frame.png
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| matches!(f, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm))
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| anyhow::anyhow!("the window's surface offers no format"))?;
        let mut usage = wgpu::TextureUsages::RENDER_ATTACHMENT;
        if caps.usages.contains(wgpu::TextureUsages::COPY_SRC) {
            usage |= wgpu::TextureUsages::COPY_SRC; // screenshots read the surface itself
        }
        let size = window.inner_size();
        let config = wgpu::SurfaceConfiguration {
            usage,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![],
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);

        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx.clone(),
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let mut egui_renderer = egui_wgpu::Renderer::new(
            &gpu.device,
            format,
            egui_wgpu::RendererOptions { dithering: false, ..Default::default() },
        );
        let ppp = window.scale_factor() as f32;
        let start = initial_view_size(size.width, size.height, ppp);
        let view = gpu.checked("scene load", || SceneView::load(&gpu, &options.scene, start))??;
        let view_id = egui_renderer.register_native_texture(&gpu.device, &view.view, wgpu::FilterMode::Nearest);
        let scene_dir = options.scene.parent().unwrap_or(Path::new(".")).to_path_buf();
        let ui = UiState::new(gpu.adapter.name.clone(), &scene_dir);
        Ok(Running {
            window,
            surface,
            config,
            gpu,
            egui_ctx,
            egui_state,
            egui_renderer,
            view_id,
            view,
            ui,
            wanted: (start, Instant::now()),
            view_rect: [0; 4],
            minimised: false,
            quit_requested: false,
        })
    }
}

fn initial_view_size(w: u32, h: u32, ppp: f32) -> (u32, u32) {
    let panel = (PANEL_WIDTH * ppp).ceil() as u32;
    (w.saturating_sub(panel).max(16), h.max(16))
}

impl Running {
    /// One frame: script step, panel, apply edits, render the scene, draw the window.
    fn redraw(&mut self, mut script: Option<&mut Script>) -> Result<()> {
        if self.minimised {
            return Ok(());
        }
        let mut requests = Requests::default();
        let settled = self.view.size() == self.wanted.0;
        if let (Some(s), true) = (script.as_deref_mut(), settled) {
            self.script_step(s, &mut requests)?;
        }

        // the panel and the view's input; edits land in self.view.scene
        let raw = self.egui_state.take_egui_input(&self.window);
        let mut view_rect = egui::Rect::NOTHING;
        let view_size = self.view.size();
        let view_id = self.view_id;
        let full = self.egui_ctx.run_ui(raw, |ui| {
            egui::Panel::left("controls")
                .exact_size(PANEL_WIDTH)
                .resizable(false)
                .show(ui, |ui| ui::panel(ui, &mut self.view, &mut self.ui, &mut requests));
            egui::CentralPanel::default().frame(egui::Frame::NONE.fill(egui::Color32::BLACK)).show(ui, |ui| {
                let rect = ui.available_rect_before_wrap();
                let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
                if response.dragged() {
                    let d = response.drag_delta();
                    self.view.orbit(d.x * ORBIT_PER_PIXEL, d.y * ORBIT_PER_PIXEL);
                }
                if response.hovered() {
                    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                    if scroll != 0.0 {
                        self.view.zoom(zoom_factor(scroll));
                    }
                }
                if response.double_clicked() {
                    self.view.frame_scene();
                }
                let ppp = ui.ctx().pixels_per_point();
                let size = egui::vec2(view_size.0 as f32 / ppp, view_size.1 as f32 / ppp);
                let uv = egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0));
                ui.painter().image(view_id, egui::Rect::from_min_size(rect.min, size), uv, egui::Color32::WHITE);
                view_rect = rect;
            });
        });
        let ppp = full.pixels_per_point;

        // the view follows the central panel's size once it holds still (a rebuild each time)
        let wanted =
            ((view_rect.width() * ppp).floor().max(16.0) as u32, (view_rect.height() * ppp).floor().max(16.0) as u32);
        if view_rect.is_positive() {
            if wanted != self.wanted.0 {
                self.wanted = (wanted, Instant::now());
            } else if wanted != self.view.size() && self.wanted.1.elapsed() > Duration::from_millis(250) {
                (self.view.scene.camera.width, self.view.scene.camera.height) = wanted;
            }
            self.view_rect = [
                (view_rect.min.x * ppp).round() as u32,
                (view_rect.min.y * ppp).round() as u32,
                self.view.size().0,
                self.view.size().1,
            ];
        }

        let mut full = full;
        if let Err(e) = self.apply_and_render(script, &requests) {
            full.textures_delta.clear(); // nothing will be drawn
            return Err(e);
        }

        // draw the panel and the view into the window
        self.egui_state.handle_platform_output(&self.window, full.platform_output);
        let jobs = self.egui_ctx.tessellate(full.shapes, ppp);
        let mut textures = full.textures_delta;
        for (id, deltas) in textures.set.drain() {
            for delta in deltas.iter() {
                self.egui_renderer.update_texture(&self.gpu.device, &self.gpu.queue, id, delta);
            }
        }
        // freed after this frame is drawn (or now, when there is no frame to draw)
        let freed: Vec<egui::TextureId> = textures.free.drain().collect();
        let free_all = |renderer: &mut egui_wgpu::Renderer| freed.iter().for_each(|id| renderer.free_texture(id));
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                free_all(&mut self.egui_renderer);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.gpu.device, &self.config);
                free_all(&mut self.egui_renderer);
                return Ok(());
            }
            wgpu::CurrentSurfaceTexture::Validation => anyhow::bail!("the window surface failed validation"),
        };
        let screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [self.config.width, self.config.height],
            pixels_per_point: ppp,
        };
        let mut encoder = self.gpu.device.create_command_encoder(&Default::default());
        let commands =
            self.egui_renderer.update_buffers(&self.gpu.device, &self.gpu.queue, &mut encoder, &jobs, &screen);
        let target = frame.texture.create_view(&Default::default());
        {
            let mut pass = encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("egui"),
                    color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                        view: &target,
                        depth_slice: None,
                        resolve_target: None,
                        ops: wgpu::Operations {
                            load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.05, g: 0.05, b: 0.05, a: 1.0 }),
                            store: wgpu::StoreOp::Store,
                        },
                    })],
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime();
            self.egui_renderer.render(&mut pass, &jobs, &screen);
        }
        let shot = match &requests.screenshot {
            Some(path) => match self.encode_screenshot(&mut encoder, &frame.texture) {
                Ok(copy) => Some((path.clone(), copy)),
                Err(e) => self.failed(&requests, e)?,
            },
            None => None,
        };
        self.gpu.queue.submit(commands.into_iter().chain([encoder.finish()]));
        if let Some((path, readback)) = shot {
            match self.write_screenshot(&path, &readback) {
                Ok(()) => self.ui.status = format!("wrote {}", path.display()),
                Err(e) => self.failed::<()>(&requests, e).map(|_| ())?,
            }
        }
        self.window.pre_present_notify();
        self.gpu.queue.present(frame);
        free_all(&mut self.egui_renderer);
        Ok(())
    }

    /// After the panel: apply its edits, render the scene, do the saves it asked for.
    fn apply_and_render(&mut self, script: Option<&mut Script>, requests: &Requests) -> Result<()> {
        if self.view.sync(&self.gpu) {
            self.egui_renderer.update_egui_texture_from_wgpu_texture(
                &self.gpu.device,
                &self.view.view,
                wgpu::FilterMode::Nearest,
                self.view_id,
            );
        }
        let start = Instant::now();
        let times = self.gpu.checked("frame", || self.view.render(&self.gpu))??;
        self.ui.push_times(times.passes.clone(), start.elapsed().as_secs_f64() * 1e3);
        if let Some(s) = script {
            if self.view.size() == self.wanted.0 {
                s.waited += 1;
            }
        }
        self.handle_saves(requests)
    }

    fn script_step(&mut self, s: &mut Script, requests: &mut Requests) -> Result<()> {
        if s.steps.is_empty() && s.repeat_until_file.is_some() && !s.repeat() {
            self.quit_requested = true; // its file exists: the end of the last pass
            return Ok(());
        }
        let Some(next) = s.steps.front() else { return Ok(()) };
        if s.waited < next.frames {
            return Ok(());
        }
        if let Some(file) = &next.wait_for_file {
            if !file.exists() {
                let since = *s.waiting_since.get_or_insert_with(Instant::now);
                anyhow::ensure!(
                    since.elapsed() < script::FILE_TIMEOUT,
                    "{}: waited {} s for {}",
                    s.path.display(),
                    script::FILE_TIMEOUT.as_secs(),
                    file.display()
                );
                return Ok(());
            }
        }
        let step = s.steps.pop_front().expect("checked above");
        (s.waited, s.waiting_since) = (0, None);
        if let Some([dx, dy]) = step.orbit {
            self.view.orbit(dx * ORBIT_PER_PIXEL, dy * ORBIT_PER_PIXEL);
        }
        if let Some(z) = step.zoom {
            self.view.zoom(zoom_factor(z));
        }
        if step.frame_scene {
            self.view.frame_scene();
        }
        if let Some(p) = step.play {
            self.view.playing = p;
        }
        if let Some(n) = step.step {
            self.view.frame += n as u64;
        }
        if let Some(fragment) = &step.set {
            script::apply_set(&mut self.view, fragment, &s.path)?;
        }
        if let Some(p) = step.probe {
            self.view.set_probe(p);
        }
        requests.save_dump = step.save_dump;
        requests.save_scene = step.save_scene;
        requests.screenshot = step.screenshot;
        requests.fatal = true;
        self.quit_requested = step.quit;
        Ok(())
    }

    /// A save that failed: the end of a script, or a line in the panel.
    fn failed<T>(&mut self, requests: &Requests, e: anyhow::Error) -> Result<Option<T>> {
        let line = crate::error::one_line(&format!("{e:#}"));
        if requests.fatal {
            anyhow::bail!(line);
        }
        self.view.error = Some(line);
        Ok(None)
    }

    /// "Save dump" and "Save scene": failures are shown in the panel (fatal for a script).
    fn handle_saves(&mut self, requests: &Requests) -> Result<()> {
        let mut failed = None;
        if let Some(dir) = &requests.save_dump {
            match self.gpu.checked("dump", || self.view.save_dump(&self.gpu, dir)) {
                Ok(Ok(png)) => self.ui.status = format!("wrote {}", png.display()),
                Ok(Err(e)) => failed = Some(crate::error::one_line(&format!("{e:#}"))),
                Err(e) => failed = Some(crate::error::one_line(&e.to_string())),
            }
        }
        if let Some(path) = &requests.save_scene {
            match self.view.save_scene(path) {
                Ok(()) => self.ui.status = format!("wrote {}", path.display()),
                Err(e) => failed = Some(crate::error::one_line(&format!("{e:#}"))),
            }
        }
        match failed {
            Some(e) if requests.fatal => Err(anyhow::anyhow!(e)),
            Some(e) => {
                self.view.error = Some(e);
                Ok(())
            }
            None => Ok(()),
        }
    }

    fn encode_screenshot(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> Result<crate::gpu::TextureReadback> {
        anyhow::ensure!(
            self.config.usage.contains(wgpu::TextureUsages::COPY_SRC),
            "screenshot: this window's surface cannot be read back (no COPY_SRC)"
        );
        let rb = crate::gpu::TextureReadback::new(
            &self.gpu.device,
            "screenshot",
            self.config.width,
            self.config.height,
            1,
            4,
        );
        rb.encode(encoder, texture, 0);
        Ok(rb)
    }

    /// The window's pixels as PNG, and beside it `<name>.json`: where the 3D view is, the
    /// panel's error line, the animation frame.
    fn write_screenshot(&self, path: &Path, readback: &crate::gpu::TextureReadback) -> Result<()> {
        let bytes = readback.read(&self.gpu)?;
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create folder", dir.display()))?;
        }
        let (w, h) = (self.config.width, self.config.height);
        let bgra = matches!(self.config.format, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb);
        let mut rgb = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h as usize {
            for px in bytes[y * w as usize * 4..][..w as usize * 4].chunks_exact(4) {
                if bgra {
                    rgb.extend([px[2], px[1], px[0]]);
                } else {
                    rgb.extend([px[0], px[1], px[2]]);
                }
            }
        }
        let mut png_bytes = Vec::new();
        {
            let mut encoder = png::Encoder::new(&mut png_bytes, w, h);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            encoder.write_header()?.write_image_data(&rgb)?;
        }
        crate::files::write_atomic(path, &png_bytes)?;
        let info = serde_json::json!({
            "window": [w, h],
            "view": self.view_rect,
            "surface_format": format!("{:?}", self.config.format),
            "error": self.view.error,
            "frame": self.view.frame,
            "adapter": self.gpu.adapter.name,
        });
        crate::files::write_atomic(&path.with_extension("json"), &serde_json::to_vec_pretty(&info)?)?;
        Ok(())
    }
}

/// Orbit radians per pixel of drag.
const ORBIT_PER_PIXEL: f32 = 0.01;

/// Scroll (points, positive = away from the user) to a zoom factor on the camera distance.
fn zoom_factor(scroll: f32) -> f32 {
    (-scroll * 0.002).exp()
}
