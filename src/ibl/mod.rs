//! Probe → cube map → mips → SH: the image-based-lighting precomputation, all on the GPU.
//! Each stage is a small struct: `new(device)` builds its pipeline once, `encode(...)` records it.

mod convert;
mod cube;
mod mips;
mod sh;

pub use convert::{ProbeToCube, SourceImage};
pub use cube::EnvCube;
pub use mips::CubeMips;
pub use sh::{ShProjection, CAPTURE_SH_FACE, PROBE_SH_FACE};

use crate::gpu::{Gpu, PassTimer};

/// Everything the passes need from the distant scene: the cube (with mips) and its SH.
pub struct Environment {
    pub cube: EnvCube,
    pub sh: ShProjection,
    /// Brute-force irradiance cube E(n) from a prefiltered probe folder (`diffuse =
    /// "irradiance-map"`), if any.
    pub irradiance: Option<EnvCube>,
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
        let convert = ProbeToCube::new(&gpu.device, gpu.cube_format);
        convert.encode(gpu, encoder, src, &cube, timer);
        let mips = CubeMips::new(&gpu.device, &cube);
        mips.encode(encoder, &cube, timer);
        let sh = ShProjection::new(&gpu.device, &cube, sh::PROBE_SH_FACE);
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
        Environment { cube, sh, irradiance }
    }
}

/// Readbacks for tests and tools (never used inside a frame).
impl Environment {
    /// The 9 SH coefficients of the radiance, R&H order, rgb.
    pub fn read_sh(&self, gpu: &Gpu) -> crate::error::Result<[[f32; 3]; 9]> {
        let bytes = gpu.read_buffer_copy("sh readback", &self.sh.coeffs, 9 * 16)?;
        let v: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        Ok(std::array::from_fn(|i| [v[i][0], v[i][1], v[i][2]]))
    }

    /// One mip level of the cube as f32 RGBA: faces in order, rows top to bottom.
    pub fn read_cube_level(&self, gpu: &Gpu, level: u32) -> crate::error::Result<Vec<[f32; 4]>> {
        crate::gpu::read_texture(gpu, &self.cube.texture, level)
    }
}
