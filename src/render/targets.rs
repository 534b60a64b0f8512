//! The camera's targets: the frame (one sample a pixel, what the post chain reads), and where
//! the camera renders when it is not the frame itself (more samples a pixel, more pixels with
//! supersampling, fewer with `resolution_scale`), with how those samples become the frame's
//! pixels.

use super::edge_aa::EdgeAa;
use super::pipelines::DEPTH_FORMAT;
use super::resolve::Resolve;
use super::HDR_FORMAT;
use crate::error::{Error, Result};
use crate::gpu::Gpu;
use crate::scene::{ResolveFilter, Scene};

pub(super) fn render_target(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
    sample_count: u32,
) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

/// How the camera's samples become the frame's pixels.
pub enum CameraResolve {
    /// One sample a pixel: the camera renders straight into the frame.
    Direct,
    /// MSAA with a box filter: the render pass's resolve target (fixed-function).
    Hardware,
    /// Supersampling and / or weighted MSAA: shaders/resolve.wgsl.
    Shader(Resolve),
    /// `resolution_scale` < 1: the camera renders a smaller target, resolved (when
    /// multisampled: into `low`, by the hardware or by the shader) and upsampled to the frame.
    Upscale { up: Resolve, low: Option<(wgpu::TextureView, Option<Resolve>)> },
}

pub struct CameraTargets {
    /// The frame (one sample a pixel, camera size): what the post chain reads and frame.exr is.
    pub hdr: wgpu::Texture,
    pub hdr_view: wgpu::TextureView,
    /// Where the camera renders when it is not the frame itself: `samples` samples a pixel,
    /// `supersample`² pixels per frame pixel.
    pub color_view: Option<wgpu::TextureView>,
    pub resolve: CameraResolve,
    pub depth_view: wgpu::TextureView,
    /// `[render] edge_aa`: the resolved frame is written into its input and filtered into
    /// `hdr`.
    pub edge_aa: Option<EdgeAa>,
    /// `[render] mesh_coverage` at one sample a pixel: the camera renders into this, and the
    /// silhouette pass (src/render/silhouette.rs) writes the frame (or the edge filter's input).
    pub silhouette_in: Option<(wgpu::Texture, wgpu::TextureView)>,
}

impl CameraTargets {
    /// Where the camera's resolved frame goes: the edge filter's input, else the frame itself.
    pub fn frame_in(&self) -> &wgpu::TextureView {
        match &self.silhouette_in {
            Some((_, view)) => view,
            None => self.silhouette_out().1,
        }
    }

    /// Where the silhouette pass writes: the edge filter's input, else the frame.
    pub fn silhouette_out(&self) -> (&wgpu::Texture, &wgpu::TextureView) {
        self.edge_aa.as_ref().map_or((&self.hdr, &self.hdr_view), |a| (&a.input_texture, &a.input))
    }
}

/// Whether the meshes' silhouettes are drawn by their coverage (`[render] mesh_coverage`): only
/// where the camera renders the frame itself, one sample a pixel at the frame's size.
pub fn silhouettes_apply(scene: &Scene, samples: u32) -> bool {
    let rs = &scene.render;
    rs.mesh_coverage && samples == 1 && rs.supersample == 1 && rs.resolution_scale >= 1.0
}

/// The camera target's size: the frame's, scaled by `resolution_scale`, times `supersample`.
pub fn target_size(device: &wgpu::Device, scene: &Scene) -> Result<(u32, u32)> {
    let rs = &scene.render;
    let k = rs.supersample;
    let scaled = |n: u32| ((n as f32 * rs.resolution_scale).ceil() as u32).clamp(1, n);
    let target_size = (scaled(scene.camera.width) * k, scaled(scene.camera.height) * k);
    let max = device.limits().max_texture_dimension_2d;
    if target_size.0 > max || target_size.1 > max {
        return Err(Error::Unsupported(format!(
            "{}: render.supersample = {k}: {}x{} exceeds this adapter's texture limit {max}",
            scene.source_path.display(),
            target_size.0,
            target_size.1
        )));
    }
    Ok(target_size)
}

impl CameraTargets {
    /// The targets for `samples` MSAA samples at `target_size` (see [`target_size`]), and the
    /// name of their resolve for frame.json.
    pub fn new(gpu: &Gpu, scene: &Scene, samples: u32, target_size: (u32, u32)) -> (CameraTargets, &'static str) {
        let device = &gpu.device;
        let rs = &scene.render;
        let (width, height) = (scene.camera.width, scene.camera.height);
        let k = rs.supersample;
        let hdr = render_target(
            device,
            "hdr frame",
            width,
            height,
            HDR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST
                | wgpu::TextureUsages::TEXTURE_BINDING,
            1,
        );
        let hdr_view = hdr.create_view(&Default::default());
        let (tw, th) = target_size;
        let weighted = rs.resolve == ResolveFilter::LuminanceWeighted;
        let upscale = (tw, th) != (width * k, height * k);
        let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let samples_view = || {
            render_target(device, "camera samples", tw, th, HDR_FORMAT, usage, samples).create_view(&Default::default())
        };
        let (color_view, resolve, resolve_name) = if upscale {
            // dynamic resolution: render (and resolve MSAA) at the scaled size, then upsample
            let low = render_target(device, "camera low resolution", tw, th, HDR_FORMAT, usage, 1)
                .create_view(&Default::default());
            let up = Resolve::upsample(gpu, &low, (width, height), HDR_FORMAT);
            if samples == 1 {
                (Some(low), CameraResolve::Upscale { up, low: None }, "none, then bilinear upsample")
            } else {
                let ms = samples_view();
                if !weighted && gpu.can_resolve(HDR_FORMAT) {
                    (
                        Some(ms),
                        CameraResolve::Upscale { up, low: Some((low, None)) },
                        "hardware box, then bilinear upsample",
                    )
                } else {
                    let r = Resolve::new(gpu, &ms, samples, 1, rs.resolve, HDR_FORMAT);
                    (
                        Some(ms),
                        CameraResolve::Upscale { up, low: Some((low, Some(r))) },
                        "shader, then bilinear upsample",
                    )
                }
            }
        } else if samples == 1 && k == 1 {
            (None, CameraResolve::Direct, "none")
        } else {
            let view = samples_view();
            if k == 1 && !weighted && gpu.can_resolve(HDR_FORMAT) {
                (Some(view), CameraResolve::Hardware, "hardware box")
            } else {
                let r = Resolve::new(gpu, &view, samples, k, rs.resolve, HDR_FORMAT);
                let name = if weighted { "shader luminance-weighted" } else { "shader box" };
                (Some(view), CameraResolve::Shader(r), name)
            }
        };
        // the silhouette pass reads it
        let depth_usage = wgpu::TextureUsages::RENDER_ATTACHMENT
            | if silhouettes_apply(scene, samples) {
                wgpu::TextureUsages::TEXTURE_BINDING
            } else {
                wgpu::TextureUsages::empty()
            };
        let depth_view =
            render_target(device, "depth", tw, th, DEPTH_FORMAT, depth_usage, samples).create_view(&Default::default());
        let edge_aa = rs.edge_aa.then(|| EdgeAa::new(gpu, (width, height), HDR_FORMAT));
        // the silhouettes need the camera's own one-sample frame and its depth
        let silhouette_in = silhouettes_apply(scene, samples).then(|| {
            let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC;
            let texture = render_target(device, "silhouette input", width, height, HDR_FORMAT, usage, 1);
            let view = texture.create_view(&Default::default());
            (texture, view)
        });
        (CameraTargets { hdr, hdr_view, color_view, resolve, depth_view, edge_aa, silhouette_in }, resolve_name)
    }
}
