//! ibl — a real-time HDR image-based-lighting renderer (wgpu, WGSL).
//!
//! The pipeline, one module per stage:
//! probe (decode, layouts) → ibl (layout→cube, mips, SH on the GPU) → render (live captures,
//! forward, background, resolve) → post (compute post chain) → output (EXR/PNG/JSON dumps).
//! `gpu` holds the plumbing (device, shader composition, generated constants, readback, timers),
//! `scene` the TOML format, `quality` the settings `quality = "auto"` picks, `session` ties
//! them together for the CLI, `bench` times frames, `app` is the egui desktop app.

#[cfg(feature = "app")]
pub mod app;
#[cfg(feature = "bench")]
pub mod bench;
pub mod gpu;
pub mod ibl;
pub mod output;
pub mod post;
pub mod probe;
pub mod quality;
pub mod render;
pub mod scene;
pub mod session;
