//! ibl — a real-time HDR image-based-lighting renderer (wgpu, WGSL).
//!
//! The pipeline, one module per stage:
//! probe (decode, layouts) → ibl (layout→cube, mips, SH on the GPU) → render (background,
//! forward) → output (EXR/PNG/JSON dumps). `gpu` holds the plumbing, `scene` the TOML format,
//! `session` ties them together for the CLI.

pub mod app;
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
