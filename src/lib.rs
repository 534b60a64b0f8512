//! ibl — a real-time HDR image-based-lighting renderer (wgpu, WGSL).
//!
//! The pipeline, one module per stage:
//! probe (decode, layouts) → ibl (layout→cube, mips, SH, glossy prefilter on the GPU) → render
//! (live captures, forward, background, resolve) → post (compute post chain) → output
//! (EXR/PNG/JSON dumps, or the frame drawn into a caller's texture).
//!
//! Beside it: `scene` (the TOML format, its schema, meshes), `bake` (the CPU ray tracer: BVH,
//! baked occlusion and local light), `quality` (the settings `quality = "auto"` picks),
//! `session` (ties a scene to the GPU and reads frames back), `bench` (feature `bench`), `app`
//! (the egui desktop app, feature `app`). Underneath: `gpu` (device, shader composition,
//! readback, timers: no rendering logic), and the leaves `codes` (the enums, codes and sizes the
//! shaders share with Rust), `limits` (what one input may ask for), `error` (the one error type)
//! and `files` (bounded reads, atomic writes). Modules import downward only
//! (docs/architecture.md; tests/layers.rs holds the table).
//!
//! # Embedding
//!
//! On another program's device, into that program's texture, with no readback and no wait
//! (the whole program: `examples/offscreen`):
//!
//! ```no_run
//! # fn frame(adapter: &wgpu::Adapter, device: &wgpu::Device, queue: &wgpu::Queue,
//! #          target: &wgpu::TextureView) -> ibl::error::Result<()> {
//! use ibl::{gpu::Gpu, session::{Prepared, Session}};
//! let gpu = Gpu::from_device(adapter, device.clone(), queue.clone());
//! let prepared = Prepared::load(std::path::Path::new("assets/default.toml"), None)?;
//! let mut session = Session::upload(&gpu, prepared)?;
//! // the post chain's final pass draws into the program's target (made again with the chain)
//! let into = session.post.final_into(&gpu, wgpu::TextureFormat::Rgba8UnormSrgb);
//! let mut encoder = device.create_command_encoder(&Default::default());
//! session.encode_frame_into(queue, 0.0, &mut encoder, Some((&into, target)));
//! queue.submit([encoder.finish()]);
//! # Ok(()) }
//! ```
//!
//! Or `session.encode_frame` and then `output::DisplayPass`, from the renderer's display
//! texture (one full-screen pass more).

#![warn(missing_docs)]

#[cfg(feature = "app")]
pub mod app;
pub mod bake;
#[cfg(feature = "bench")]
pub mod bench;
pub mod codes;
pub mod error;
pub mod files;
pub mod gpu;
pub mod ibl;
pub mod limits;
pub mod output;
pub mod post;
pub mod probe;
pub mod quality;
pub mod render;
pub mod scene;
pub mod session;
