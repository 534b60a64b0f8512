//! A prefilter ladder of any levels, read back: what `pytools prefilter` writes (docs/pytools.md,
//! "prefilter"), made by the renderer's own passes. The radiance cube and mirror levels come
//! from probe_to_cube, the GGX and Phong levels from ggx_prefilter and glossy_prefilter (one
//! dispatch a level, any roughness, shininess, face and sample count), E(n) from
//! irradiance_convolve. The tool's numpy filters (pytools/pytools/prefilter.py) are the CPU
//! twins of these shaders; this path exists so that the tool runs at a GPU's speed.
//!
//! Nothing is masked: the folder holds the probe's whole radiance (the renderer masks a dominant
//! light when it loads it, docs/stability.md).

use super::masked::prefilter_pipeline;
use super::{CubeMips, EnvCube, IrradianceMap, ProbeToCube, SourceImage, IRRADIANCE_SOURCE_FACE};
use crate::gpu::{Gpu, PassTimer};
use wgpu::util::DeviceExt;

/// The lobe a level is convolved with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lobe {
    /// The radiance itself, resampled from the probe onto the level's face.
    Mirror,
    /// GGX of perceptual roughness r (α = r²), the split sum's n = v = R lobe, weighted by n·l.
    Ggx(f32),
    /// The normalised Phong lobe of this shininess about R.
    Phong(f32),
}

/// One level of the ladder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Level {
    /// What it is convolved with.
    pub lobe: Lobe,
    /// Face edge in texels.
    pub size: u32,
    /// Importance samples a texel (ignored for `Mirror`).
    pub samples: u32,
}

/// What [`prefilter_ladder`] read back: each level and the irradiance cube as GPU cube strips
/// (face after face in the order +X, −X, +Y, −Y, +Z, −Z, rows from the top; docs/conventions.md).
pub struct Ladder {
    /// One strip a level, `6 · size²` texels.
    pub levels: Vec<Vec<[f32; 4]>>,
    /// E(n), not divided by π, if it was asked for.
    pub irradiance: Option<Vec<[f32; 4]>>,
}

/// shaders/ggx_prefilter.wgsl and glossy_prefilter.wgsl `Params` (the same four fields: the
/// lobe's parameter, samples, the source's mean texel solid angle and last mip).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    lobe: f32,
    samples: u32,
    texel_omega: f32,
    max_lod: f32,
}

/// No dominant light's cone (the prefilters' and the irradiance pass's `light.w > 1`).
const NO_LIGHT: [f32; 4] = [0.0, 0.0, 1.0, 2.0];

/// Largest face a level may ask for: a 1024² face with 4096 samples is already 26 G lookups,
/// minutes on llvmpipe; beyond these is a typo.
pub const MAX_LEVEL_FACE: u32 = 2048;
/// Largest sample count a level may ask for.
pub const MAX_LEVEL_SAMPLES: u32 = 65536;

/// The probe `src` resampled onto a radiance cube of face `base_size` (with mips), every level
/// of `levels` filtered from it, and E(n) on a cube of face `irradiance_face` if asked; all in
/// one submission, then read back.
pub fn prefilter_ladder(
    gpu: &Gpu,
    src: &SourceImage,
    base_size: u32,
    levels: &[Level],
    irradiance_face: Option<u32>,
) -> crate::error::Result<Ladder> {
    let bad = |what: String| crate::error::Error::Unsupported(format!("prefilter ladder: {what}"));
    if !(1..=MAX_LEVEL_FACE).contains(&base_size) {
        return Err(bad(format!("base face {base_size} is outside 1..{MAX_LEVEL_FACE}")));
    }
    for l in levels {
        if !(1..=MAX_LEVEL_FACE).contains(&l.size) || l.samples > MAX_LEVEL_SAMPLES {
            return Err(bad(format!("level {l:?} is outside face 1..{MAX_LEVEL_FACE}, samples ..{MAX_LEVEL_SAMPLES}")));
        }
        let ok = match l.lobe {
            Lobe::Mirror => true,
            Lobe::Ggx(r) => r.is_finite() && r > 0.0 && r <= 1.0 && l.samples > 0,
            Lobe::Phong(s) => s.is_finite() && s >= 0.0 && l.samples > 0,
        };
        if !ok {
            return Err(bad(format!("level {l:?}: roughness in (0, 1], shininess ≥ 0 and samples ≥ 1")));
        }
    }
    let device = &gpu.device;
    let format = gpu.cube_format;
    let mut timer = PassTimer::disabled();
    let mut encoder = device.create_command_encoder(&Default::default());
    let convert = ProbeToCube::new(gpu, format);
    let base = EnvCube::new(device, base_size, format);
    convert.encode(gpu, &mut encoder, src, &base, &mut timer);
    CubeMips::new(gpu, &base).encode(&mut encoder, &base, &mut timer);

    let texel_omega = base.mean_texel_solid_angle();
    let targets: Vec<EnvCube> = levels.iter().map(|l| EnvCube::with_mips(device, l.size, 1, format)).collect();
    // each prefilter's pipeline only if a level uses it: a compile costs llvmpipe a tenth of a second
    let uses =
        |phong: bool| levels.iter().any(|l| matches!((l.lobe, phong), (Lobe::Ggx(_), false) | (Lobe::Phong(_), true)));
    let shaders = [("ggx_prefilter", false), ("glossy_prefilter", true)].map(|(name, faces)| {
        uses(faces).then(|| {
            let (pipeline, sampler) = prefilter_pipeline(gpu, name, format);
            (pipeline, sampler, faces)
        })
    });
    // glossy_prefilter reads which faces to fill (a live capture's); here all six from +X
    let all_faces = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("ladder faces"),
        contents: bytemuck::cast_slice(&[0u32; 4]),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    for (level, target) in levels.iter().zip(&targets) {
        let (shader, lobe) = match level.lobe {
            Lobe::Mirror => {
                convert.encode(gpu, &mut encoder, src, target, &mut timer);
                continue;
            }
            Lobe::Ggx(r) => (shaders[0].as_ref(), r),
            Lobe::Phong(s) => (shaders[1].as_ref(), s),
        };
        let Some(shader) = shader else { unreachable!("a pipeline is built for every lobe a level uses") };
        let (pipeline, sampler, faces) = shader;
        let params = Params { lobe, samples: level.samples, texel_omega, max_lod: (base.mip_count - 1) as f32 };
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("ladder level params"),
            contents: bytemuck::bytes_of(&params),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let mut entries = vec![
            wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&base.cube_view) },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(sampler) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(&target.level_views[0]) },
            wgpu::BindGroupEntry { binding: 3, resource: buffer.as_entire_binding() },
        ];
        if *faces {
            entries.push(wgpu::BindGroupEntry { binding: 8, resource: all_faces.as_entire_binding() });
        }
        let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("ladder level"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &entries,
        });
        // one pass a level: a pass boundary lets the device finish a big level before the next
        let mut pass = encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("ladder level"), timestamp_writes: None });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, &bind, &[]);
        pass.dispatch_workgroups(level.size.div_ceil(8), level.size.div_ceil(8), 6);
    }
    // E(n) sums a 32² level of a cube made at the probe's own resolution, never of a coarser
    // base: resampled straight into a small face, a sun of a few texels falls between the
    // lookups and its power is aliased (measured: a 16² base put E 26 % high under Rooitou Park's
    // two-texel sun; docs/stability.md, "The irradiance map made at load")
    let irradiance = irradiance_face.map(|face| {
        let (natural, _) = crate::probe::setup::auto_cube_size(src.layout, src.image.width, src.image.height);
        let fine;
        let from = if base_size < natural.max(IRRADIANCE_SOURCE_FACE) {
            fine = EnvCube::new(device, natural.max(IRRADIANCE_SOURCE_FACE), format);
            convert.encode(gpu, &mut encoder, src, &fine, &mut timer);
            CubeMips::new(gpu, &fine).encode(&mut encoder, &fine, &mut timer);
            &fine
        } else {
            &base
        };
        let map = IrradianceMap::with_face(gpu, from, NO_LIGHT, face);
        map.encode(&mut encoder, &mut timer);
        map.into_cube()
    });
    gpu.queue.submit([encoder.finish()]);
    let levels = targets
        .iter()
        .map(|t| crate::gpu::read_texture(gpu, &t.texture, 0))
        .collect::<crate::error::Result<Vec<_>>>()?;
    let irradiance = irradiance.map(|c| crate::gpu::read_texture(gpu, &c.texture, 0)).transpose()?;
    Ok(Ladder { levels, irradiance })
}
