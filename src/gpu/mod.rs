//! GPU plumbing: adapter/device selection, shader composition, timestamp queries and readback.
//! No rendering logic lives here.

pub mod cache;
mod fullscreen;
#[cfg(test)]
pub(crate) mod layout_check;
mod readback;
mod shader;
mod timer;

pub use fullscreen::{draw_fullscreen, fullscreen_pipeline, texture_pass};
pub use readback::{read_texture, rgba_f32, TextureReadback};
pub use shader::{shader_module, shader_module_unchecked, ShaderSource, SHADERS};
pub use timer::{PassTimer, PassTimes};

use crate::error::{Error, Result};
use serde::Serialize;

pub use crate::error::NoAdapter;
/// What the dump and the logs record about the adapter.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterReport {
    /// Adapter name (`wgpu::AdapterInfo::name`).
    pub name: String,
    /// Driver name (`wgpu::AdapterInfo::driver`).
    pub driver: String,
    /// Driver version details (`wgpu::AdapterInfo::driver_info`).
    pub driver_info: String,
    /// Graphics backend, `Debug` form of `wgpu::Backend` (`Vulkan`, `Metal`, …).
    pub backend: String,
    /// `Debug` form of `wgpu::DeviceType` (`Cpu`, `DiscreteGpu`, …).
    pub device_type: String,
    /// Timestamp queries are available.
    pub timestamps: bool,
    /// "rgba32float" or "rgba16float" (see `Gpu::cube_format`)
    pub cube_format: &'static str,
}

/// The device the renderer draws with, and what it can do.
pub struct Gpu {
    /// The logical device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What frame.json and the logs record about the adapter.
    pub adapter: AdapterReport,
    /// Timestamp queries are available (feeds frame.json, `ibl bench` and the app's graph).
    pub timestamps: bool,
    /// Format of environment cubes: RGBA32Float where filterable, else RGBA16Float.
    pub cube_format: wgpu::TextureFormat,
    /// The first GPU error that no error scope caught, when this `Gpu` owns the device's
    /// uncaptured-error handler (`new`, `with_surface`; not `from_device`).
    uncaptured: Option<std::sync::Arc<std::sync::Mutex<Option<String>>>>,
    /// The adapter itself (format capabilities; surface capabilities for the desktop app).
    pub wgpu_adapter: wgpu::Adapter,
    /// The compiled modules, layouts and pipelines this `Gpu` keeps (src/gpu/cache.rs).
    cache: cache::DeviceCache,
}

/// The optional device features the renderer uses when an adapter has them.
pub fn wanted_features(adapter: &wgpu::Adapter) -> wgpu::Features {
    let wanted = wgpu::Features::TIMESTAMP_QUERY
        // f32 cubes where they can be filtered: f16 rounding biases SH projection by ~4e-4.
        | wgpu::Features::FLOAT32_FILTERABLE
        // fs_sphere declares that its frag_depth only moves away from the bounding mesh's
        // (conservative depth), so the depth test can still run before it
        | wgpu::Features::SHADER_EARLY_DEPTH_TEST
        // MSAA of rgba32float targets (and its resolve) is an adapter capability, not WebGPU's
        | wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES;
    adapter.features() & wanted
}

impl Gpu {
    /// The `ibl` program's GPU: Vulkan (lavapipe where there is no GPU) unless `WGPU_BACKEND`
    /// says otherwise, with every GPU error that no scope catches kept for [`Gpu::wait`].
    pub fn new() -> Result<Gpu> {
        let (gpu, _) = Gpu::with_surface(wgpu::InstanceDescriptor::new_without_display_handle(), |_| Ok(None))?;
        Ok(gpu)
    }

    /// As `new`, for a window: `surface` makes the window's surface from the instance, and the
    /// adapter is one that can present to it (the desktop app).
    pub fn with_surface(
        mut desc: wgpu::InstanceDescriptor,
        surface: impl FnOnce(&wgpu::Instance) -> Result<Option<wgpu::Surface<'static>>>,
    ) -> Result<(Gpu, Option<wgpu::Surface<'static>>)> {
        desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
        desc.flags = wgpu::InstanceFlags::empty();
        let instance = wgpu::Instance::new(desc);
        let surface = surface(&instance)?;
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: surface.as_ref(),
            ..Default::default()
        }))
        .map_err(|e| NoAdapter(e.to_string()))?;
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: adapter.limits().max_storage_buffer_binding_size,
            max_buffer_size: adapter.limits().max_buffer_size,
            ..wgpu::Limits::default()
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ibl"),
            required_features: wanted_features(&adapter),
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|e| NoAdapter(format!("device request failed: {e}")))?;
        let mut gpu = Gpu::from_device(&adapter, device, queue);
        gpu.keep_uncaptured_errors();
        Ok((gpu, surface))
    }

    /// The renderer on another program's device. It uses whichever of [`wanted_features`] the
    /// device was created with and works without any of them (RGBA16F cubes, no GPU timings).
    /// It installs no device-wide error handler: GPU errors outside the renderer's own error
    /// scopes go to the caller's handler.
    pub fn from_device(adapter: &wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Gpu {
        let info = adapter.get_info();
        let features = device.features();
        let timestamps = features.contains(wgpu::Features::TIMESTAMP_QUERY);
        let cube_format = if features.contains(wgpu::Features::FLOAT32_FILTERABLE) {
            wgpu::TextureFormat::Rgba32Float
        } else {
            wgpu::TextureFormat::Rgba16Float
        };
        let report = AdapterReport {
            name: info.name.clone(),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            timestamps,
            cube_format: shader::wgsl_format(cube_format),
        };
        Gpu {
            device,
            queue,
            adapter: report,
            timestamps,
            cube_format,
            uncaptured: None,
            wgpu_adapter: adapter.clone(),
            cache: Default::default(),
        }
    }

    /// Become the device's uncaptured-error handler: validation errors become Rust errors (at
    /// the next `wait`), never panics or silent garbage frames.
    fn keep_uncaptured_errors(&mut self) {
        let uncaptured: std::sync::Arc<std::sync::Mutex<Option<String>>> = Default::default();
        let sink = uncaptured.clone();
        self.device.on_uncaptured_error(std::sync::Arc::new(move |e| {
            let mut first = sink.lock().unwrap_or_else(|p| p.into_inner());
            first.get_or_insert_with(|| crate::error::one_line(&e.to_string()));
        }));
        self.uncaptured = Some(uncaptured);
    }

    /// What this device can do with `format`: the adapter's own capabilities where the device
    /// was granted them, else WebGPU's guaranteed ones.
    fn format_flags(&self, format: wgpu::TextureFormat) -> wgpu::TextureFormatFeatureFlags {
        if self.device.features().contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES) {
            self.wgpu_adapter.get_texture_format_features(format).flags
        } else {
            format.guaranteed_format_features(self.device.features()).flags
        }
    }

    /// The most MSAA samples, at most `wanted`, that every format in `formats` supports as a
    /// render target on this device (1 always works).
    pub fn msaa_samples(&self, wanted: u32, formats: &[wgpu::TextureFormat]) -> u32 {
        let ok = |n: u32| formats.iter().all(|&f| self.format_flags(f).sample_count_supported(n));
        [8, 4, 2, 1].into_iter().find(|&n| n <= wanted && ok(n)).unwrap_or(1)
    }

    /// Whether exact spheres write their hit's depth (shaders/forward.wgsl `SPHERE_DEPTH`): not
    /// on llvmpipe, whose lavapipe (Mesa 22.3) leaks about 1 MB for every draw whose fragment
    /// shader writes a depth of its own: 60 MB a second in the desktop app (docs/reliability.md).
    pub fn sphere_depth(&self) -> bool {
        !self.adapter.name.contains("llvmpipe")
    }

    /// Can a multisampled `format` target be resolved by the hardware (a pass's resolve target)?
    pub fn can_resolve(&self, format: wgpu::TextureFormat) -> bool {
        self.format_flags(format).contains(wgpu::TextureFormatFeatureFlags::MULTISAMPLE_RESOLVE)
    }

    /// Run `f` inside a validation error scope and turn any error into a Rust error.
    pub fn checked<T>(&self, what: &str, f: impl FnOnce() -> T) -> Result<T> {
        let scope = self.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let out = f();
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Gpu(format!(
                "GPU validation failed in {what}: {}",
                crate::error::one_line(&e.to_string())
            )));
        }
        Ok(out)
    }

    /// Block until the GPU is idle; fails if any GPU error was raised since the device was made.
    pub fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait { submission_index: None, timeout: None })
            .map_err(|e| Error::Gpu(format!("GPU wait failed: {e}")))?;
        self.wait_errors()
    }

    /// Block until the submission `index` has finished on the GPU (and everything before it).
    pub fn wait_for(&self, index: wgpu::SubmissionIndex) -> Result<()> {
        self.device
            .poll(wgpu::PollType::Wait { submission_index: Some(index), timeout: None })
            .map_err(|e| Error::Gpu(format!("GPU wait failed: {e}")))?;
        self.wait_errors()
    }

    fn wait_errors(&self) -> Result<()> {
        if let Some(first) = &self.uncaptured {
            if let Some(e) = first.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
                return Err(Error::Gpu(format!("GPU error: {e}")));
            }
        }
        Ok(())
    }

    /// Copy a buffer's bytes back to the CPU (blocking). Only used at the end of a frame.
    pub fn read_buffer(&self, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        let map_failed = |e: &dyn std::fmt::Display| Error::Gpu(format!("GPU buffer map failed: {e}"));
        rx.recv().map_err(|_| map_failed(&"callback lost"))?.map_err(|e| map_failed(&e))?;
        let bytes = slice.get_mapped_range().map_err(|e| map_failed(&e))?.to_vec();
        buffer.unmap();
        Ok(bytes)
    }
}

/// Bytes per row of a texture readback, padded to wgpu's copy alignment.
pub fn padded_row_bytes(width: u32, texel_bytes: u32) -> u32 {
    let unpadded = width * texel_bytes;
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    unpadded.div_ceil(align) * align
}
