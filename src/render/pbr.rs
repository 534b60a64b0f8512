//! What `pbr` materials read besides the environment's cube (docs/pbr.md): the GGX rungs and
//! the DFG table. Made when a material is `pbr`; otherwise one-texel stand-ins fill the bind
//! group's slots (never sampled: the forward pipelines of other materials do not read them).

use super::pipelines::PbrViews;
use crate::gpu::Gpu;
use crate::ibl::{DfgTable, Environment};

pub struct PbrInputs {
    dfg: Option<DfgTable>,
    stand_in_2d: wgpu::TextureView,
    stand_in_cube_array: wgpu::TextureView,
}

impl PbrInputs {
    pub fn new(gpu: &Gpu, any_pbr: bool) -> PbrInputs {
        let texture = |layers: u32| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("pbr stand-in"),
                size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: layers },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba16Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
        };
        let stand_in_2d = texture(1).create_view(&Default::default());
        let stand_in_cube_array = texture(6).create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::CubeArray),
            ..Default::default()
        });
        PbrInputs { dfg: any_pbr.then(|| DfgTable::shared(gpu)), stand_in_2d, stand_in_cube_array }
    }

    /// The views for a draw lit by `env`'s GGX rungs (stand-ins where it has none).
    pub fn views<'a>(&'a self, env: &'a Environment) -> PbrViews<'a> {
        let [sharp, rough, source] =
            env.ggx_views().unwrap_or([&env.cube.cube_view, &self.stand_in_cube_array, &env.cube.cube_view]);
        let dfg = self.dfg.as_ref().map_or(&self.stand_in_2d, |t| &t.view);
        PbrViews { sharp, rough, dfg, source, probe: &env.cube.cube_view }
    }
}
