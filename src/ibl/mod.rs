//! Probe → cube map → mips → SH: the image-based-lighting precomputation, on the GPU (the
//! dominant light is found on a read-back SH level of the cube, `dominant`).
//! Each stage is a small struct: `new(device)` builds its pipeline once, `encode(...)` records it.

mod convert;
mod cube;
pub mod dfg;
pub mod dominant;
mod ggx;
mod glossy;
mod irradiance;
pub mod ladder;
mod masked;
mod mips;
mod sh;

pub use convert::{ProbeToCube, SourceImage};
pub use cube::EnvCube;
pub use dfg::DfgTable;
pub use dominant::DominantLight;
pub use ggx::{ggx_rung_roughness, ggx_rung_samples, Ggx};
pub use glossy::{level_shininess, rung_shininess, Glossy, GlossySamples, GLOSSY_FACE_PER_ROOT_N, GLOSSY_MAX_FACE};
pub use irradiance::{IrradianceMap, IRRADIANCE_FACE, IRRADIANCE_SOURCE_FACE};
pub use mips::CubeMips;
pub use sh::{sh_basis, ShProjection, CAPTURE_SH_FACE, IRRADIANCE_BYTES, PROBE_SH_FACE};

use crate::gpu::{Gpu, PassTimer};

/// Everything the passes need from the distant scene: the cube (with mips) and its SH.
pub struct Environment {
    /// The radiance cube with its mips (intensity and rotation applied).
    pub cube: EnvCube,
    /// Its SH projection (or the prefiltered folder's SH), on the GPU.
    pub sh: ShProjection,
    /// Brute-force irradiance cube E(n) (`diffuse = "irradiance-map"`): a prefiltered probe
    /// folder's, or made on the GPU ([`Environment::convolve_irradiance`]), if any.
    pub irradiance: Option<EnvCube>,
    /// The light taken out of the SH (`dominant.rs`); set by [`Environment::take_out_dominant_light`].
    pub dominant: Option<DominantLight>,
    /// The cube prefiltered for glossy reflections (`glossy.rs`), when a material asks for them;
    /// set by [`Environment::prefilter_glossy`].
    pub glossy: Option<Glossy>,
    /// The cube prefiltered for GGX (`ggx.rs`), when a material is `pbr`; set by
    /// [`Environment::prefilter_ggx`].
    pub ggx: Option<Ggx>,
}

/// What a static prefiltered probe folder (`pytools prefilter`) supplies.
pub struct Prefiltered<'a> {
    /// SH of the radiance (first 9 coefficients, already intensity-scaled), replacing the GPU
    /// projection.
    pub sh: [[f32; 3]; 9],
    /// The irradiance cube as a GPU-convention N×6N strip.
    pub irradiance: &'a crate::probe::Image,
}

impl Environment {
    /// Build the environment from a decoded probe: upload, convert, mip, project. The encoder's
    /// work is submitted by the caller; nothing is read back.
    pub fn build(
        gpu: &Gpu,
        src: &SourceImage,
        face_size: u32,
        prefiltered: Option<Prefiltered>,
        timer: &mut PassTimer,
        encoder: &mut wgpu::CommandEncoder,
    ) -> Environment {
        let cube = EnvCube::new(&gpu.device, face_size, gpu.cube_format);
        let convert = ProbeToCube::new(gpu, gpu.cube_format);
        convert.encode(gpu, encoder, src, &cube, timer);
        let mips = CubeMips::new(gpu, &cube);
        mips.encode(encoder, &cube, timer);
        let sh = ShProjection::new(gpu, &cube, sh::PROBE_SH_FACE, None);
        let irradiance = match prefiltered {
            None => {
                sh.encode(encoder, timer);
                None
            }
            Some(p) => {
                let coeffs: Vec<[f32; 4]> = p.sh.iter().map(|c| [c[0], c[1], c[2], 0.0]).collect();
                gpu.queue.write_buffer(&sh.coeffs, 0, bytemuck::cast_slice(&coeffs));
                let irr = EnvCube::new(&gpu.device, p.irradiance.width, gpu.cube_format);
                let src = SourceImage { image: p.irradiance, layout: crate::probe::Layout::Faces, ..*src };
                convert.encode(gpu, encoder, &src, &irr, timer);
                Some(irr)
            }
        };
        Environment { cube, sh, irradiance, dominant: None, glossy: None, ggx: None }
    }

    /// After `build` was submitted: find the probe's dominant light in the level the SH is
    /// projected from (a blocking readback, once at load) and, if there is one, project the SH
    /// again without it (docs/stability.md). Not for prefiltered probes: their SH is the file's.
    pub fn take_out_dominant_light(&mut self, gpu: &Gpu, timer: &mut PassTimer) -> crate::error::Result<()> {
        let face = self.sh.face_size();
        let level = (0..self.cube.mip_count).find(|&l| self.cube.level_size(l) == face).unwrap_or(0);
        self.dominant = dominant::find(&self.read_cube_level(gpu, level)?, face);
        if self.dominant.is_some() {
            self.sh.set_light(&gpu.queue, self.dominant.as_ref());
            let mut encoder = gpu.device.create_command_encoder(&Default::default());
            self.sh.encode_labeled(&mut encoder, timer, "sh_project_light");
            gpu.queue.submit([encoder.finish()]);
            gpu.wait()?;
        }
        Ok(())
    }
}

impl Environment {
    /// Record the glossy prefilter of the cube (pass `glossy_prefilter`): once, at load, for a
    /// scene with a `reflection_shininess` material. The cube's mips must be recorded before.
    pub fn prefilter_glossy(&mut self, gpu: &Gpu, timer: &mut PassTimer, encoder: &mut wgpu::CommandEncoder) {
        let glossy = Glossy::new(gpu, &self.cube, GlossySamples::STATIC, self.sh.light_param());
        glossy.encode(encoder, timer, "glossy_prefilter");
        self.glossy = Some(glossy);
    }

    /// Record the irradiance cube's convolution (pass `irradiance_convolve`): once, at load, for
    /// `diffuse = "irradiance-map"` without a prefiltered folder. After the dominant light was
    /// looked for: its cone is left out, as the SH leaves it out. The cube's mips must be
    /// recorded before.
    pub fn convolve_irradiance(&mut self, gpu: &Gpu, timer: &mut PassTimer, encoder: &mut wgpu::CommandEncoder) {
        let map = IrradianceMap::new(gpu, &self.cube, self.sh.light_param());
        map.encode(encoder, timer);
        self.irradiance = Some(map.into_cube());
    }

    /// Record the GGX prefilter of the cube (pass `ggx_prefilter`): once, at load, for a scene
    /// with a `pbr` material. The cube's mips must be recorded before.
    pub fn prefilter_ggx(&mut self, gpu: &Gpu, timer: &mut PassTimer, encoder: &mut wgpu::CommandEncoder) {
        let ggx = Ggx::new(gpu, &self.cube, self.sh.light_param(), false);
        ggx.encode(encoder, timer, "ggx_prefilter");
        self.ggx = Some(ggx);
    }

    /// The GGX rungs the forward pass reads (the sharp cube, the rough cube array) and the
    /// radiance they are prefiltered from (the dominant light masked out), or `None` where no
    /// material is `pbr`.
    pub fn ggx_views(&self) -> Option<[&wgpu::TextureView; 3]> {
        self.ggx.as_ref().map(|g| [&g.sharp.cube_view, &g.rough_view, g.source().unwrap_or(&self.cube.cube_view)])
    }

    /// The views the forward pass samples glossy reflections from: the glossy cubes A and B, or
    /// the radiance cube standing in where no material is glossy (it is then never sampled).
    pub fn glossy_views(&self) -> [&wgpu::TextureView; 2] {
        match &self.glossy {
            Some(g) => [&g.cubes[0].cube_view, &g.cubes[1].cube_view],
            None => [&self.cube.cube_view; 2],
        }
    }
}

/// Readbacks for tests and tools (never used inside a frame).
impl Environment {
    /// The 9 SH coefficients of the whole radiance, R&H order, rgb: the projection of what lies
    /// outside the dominant light's cone plus the light's own (E · Y_lm(d)).
    pub fn read_sh(&self, gpu: &Gpu) -> crate::error::Result<[[f32; 3]; 9]> {
        let (sh, light, cone) = self.read_irradiance(gpu)?;
        let y = sh::sh_basis(glam::Vec3::from(cone));
        Ok(std::array::from_fn(|i| std::array::from_fn(|c| sh[i][c] + light[c] * y[i])))
    }

    /// What the forward pass reads: the SH outside the dominant light's cone, the light's
    /// irradiance E (rgb, zero if none) and its direction.
    pub fn read_irradiance(&self, gpu: &Gpu) -> crate::error::Result<([[f32; 3]; 9], [f32; 3], [f32; 3])> {
        let bytes = gpu.read_buffer_copy("sh readback", &self.sh.coeffs, 11 * 16)?;
        let v: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        let sh = std::array::from_fn(|i| [v[i][0], v[i][1], v[i][2]]);
        Ok((sh, [v[9][0], v[9][1], v[9][2]], [v[10][0], v[10][1], v[10][2]]))
    }

    /// The irradiance cube E(n) (`diffuse = "irradiance-map"`) as f32 RGBA, faces in order, rows
    /// top to bottom, or `None` without one.
    pub fn read_irradiance_map(&self, gpu: &Gpu) -> crate::error::Result<Option<Vec<[f32; 4]>>> {
        self.irradiance.as_ref().map(|c| crate::gpu::read_texture(gpu, &c.texture, 0)).transpose()
    }

    /// One mip level of the cube as f32 RGBA: faces in order, rows top to bottom.
    pub fn read_cube_level(&self, gpu: &Gpu, level: u32) -> crate::error::Result<Vec<[f32; 4]>> {
        crate::gpu::read_texture(gpu, &self.cube.texture, level)
    }
}
