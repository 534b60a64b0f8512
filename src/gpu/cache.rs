//! What a device compiles once and keeps: shader modules, bind group and pipeline layouts,
//! pipelines, and results that depend on nothing but the device (the DFG table). On lavapipe a
//! renderer's shader modules and pipelines are most of its set-up, and its first frame compiles
//! each pipeline's shaders again for the state they are drawn with: a second renderer on the
//! same device (the desktop app's reload, the Python module's sweep, docs/python.md) takes
//! them from here, compiled.
//!
//! A cache belongs to a [`Gpu`] and is dropped with it (a `Gpu` made by `from_device` for each
//! frame keeps nothing). Objects are keyed by their descriptor's `Debug` text, which names
//! every field, and the objects it refers to by their ids, so a descriptor is found again only
//! when it refers to the same (cached) modules and layouts.

use super::Gpu;
use std::any::Any;
use std::collections::HashMap;
use std::sync::Mutex;

/// Entries a device keeps before the cache starts over (a scene has a few dozen pipelines; the
/// bound keeps an app that reloads many different scenes from growing without end).
const MAX_ENTRIES: usize = 4096;

/// One device's cache (a `Gpu`'s).
#[derive(Default)]
pub(crate) struct DeviceCache {
    entries: Mutex<HashMap<String, Box<dyn Any + Send + Sync>>>,
}

/// The value cached for `device` under `key`, or `make()`'s, kept. `make` runs without the
/// lock held (it may itself reach the cache); two threads asking at once may both make it.
pub fn memo<T: Clone + Send + Sync + 'static>(gpu: &Gpu, key: String, make: impl FnOnce() -> T) -> T {
    let cache = &gpu.cache;
    let key = format!("{}:{key}", std::any::type_name::<T>());
    if let Some(v) = cache.entries.lock().unwrap_or_else(|e| e.into_inner()).get(&key) {
        if let Some(v) = v.downcast_ref::<T>() {
            return v.clone();
        }
    }
    let value = make();
    let mut entries = cache.entries.lock().unwrap_or_else(|e| e.into_inner());
    if entries.len() >= MAX_ENTRIES {
        entries.clear();
    }
    entries.insert(key, Box::new(value.clone()));
    value
}

/// `device.create_render_pipeline(desc)`, once per descriptor.
pub fn render_pipeline(gpu: &Gpu, desc: &wgpu::RenderPipelineDescriptor) -> wgpu::RenderPipeline {
    memo(gpu, format!("{desc:?}"), || gpu.device.create_render_pipeline(desc))
}

/// `device.create_compute_pipeline(desc)`, once per descriptor.
pub fn compute_pipeline(gpu: &Gpu, desc: &wgpu::ComputePipelineDescriptor) -> wgpu::ComputePipeline {
    memo(gpu, format!("{desc:?}"), || gpu.device.create_compute_pipeline(desc))
}

/// `device.create_bind_group_layout(desc)`, once per descriptor (so that the pipeline layouts
/// and pipelines made from it are found again).
pub fn bind_group_layout(gpu: &Gpu, desc: &wgpu::BindGroupLayoutDescriptor) -> wgpu::BindGroupLayout {
    memo(gpu, format!("{desc:?}"), || gpu.device.create_bind_group_layout(desc))
}

/// `device.create_pipeline_layout(desc)`, once per descriptor.
pub fn pipeline_layout(gpu: &Gpu, desc: &wgpu::PipelineLayoutDescriptor) -> wgpu::PipelineLayout {
    memo(gpu, format!("{desc:?}"), || gpu.device.create_pipeline_layout(desc))
}

/// How many objects `gpu`'s cache holds.
pub fn len(gpu: &Gpu) -> usize {
    gpu.cache.entries.lock().unwrap_or_else(|e| e.into_inner()).len()
}
