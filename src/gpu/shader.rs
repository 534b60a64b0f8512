//! WGSL sources: one file per pass in `shaders/`, with the enum codes generated from Rust
//! (`crate::codes`), `common.wgsl` (conventions, SH, lighting) and, for the render passes,
//! `frame.wgsl` (the shared per-frame bind group) prepended.

/// One WGSL shader: its `shaders/` file and the preludes it needs.
pub struct ShaderSource {
    /// File stem in `shaders/` (`forward` for `forward.wgsl`); also the module's label.
    pub name: &'static str,
    /// Prelude files prepended, in order.
    pub prelude: &'static [&'static str],
    /// The shader file's own text.
    pub body: &'static str,
}

const COMMON: &str = include_str!("../../shaders/common.wgsl");
const FRAME: &str = include_str!("../../shaders/frame.wgsl");

/// Every shader the renderer compiles.
pub const SHADERS: &[ShaderSource] = &[
    ShaderSource { name: "probe_to_cube", prelude: &[COMMON], body: include_str!("../../shaders/probe_to_cube.wgsl") },
    ShaderSource { name: "cube_mips", prelude: &[COMMON], body: include_str!("../../shaders/cube_mips.wgsl") },
    ShaderSource {
        name: "glossy_prefilter",
        prelude: &[COMMON],
        body: include_str!("../../shaders/glossy_prefilter.wgsl"),
    },
    ShaderSource { name: "mask_light", prelude: &[COMMON], body: include_str!("../../shaders/mask_light.wgsl") },
    ShaderSource { name: "ggx_prefilter", prelude: &[COMMON], body: include_str!("../../shaders/ggx_prefilter.wgsl") },
    ShaderSource { name: "texture_mips", prelude: &[COMMON], body: include_str!("../../shaders/texture_mips.wgsl") },
    ShaderSource { name: "dfg", prelude: &[COMMON], body: include_str!("../../shaders/dfg.wgsl") },
    ShaderSource { name: "sh_project", prelude: &[COMMON], body: include_str!("../../shaders/sh_project.wgsl") },
    ShaderSource {
        name: "irradiance_convolve",
        prelude: &[COMMON],
        body: include_str!("../../shaders/irradiance_convolve.wgsl"),
    },
    ShaderSource { name: "background", prelude: &[COMMON, FRAME], body: include_str!("../../shaders/background.wgsl") },
    ShaderSource { name: "forward", prelude: &[COMMON, FRAME], body: include_str!("../../shaders/forward.wgsl") },
    ShaderSource { name: "resolve", prelude: &[COMMON], body: include_str!("../../shaders/resolve.wgsl") },
    ShaderSource { name: "edge_aa", prelude: &[COMMON], body: include_str!("../../shaders/edge_aa.wgsl") },
    ShaderSource { name: "silhouette", prelude: &[COMMON], body: include_str!("../../shaders/silhouette.wgsl") },
    ShaderSource { name: "post_reduce", prelude: &[COMMON], body: include_str!("../../shaders/post_reduce.wgsl") },
    ShaderSource { name: "post_blur", prelude: &[COMMON], body: include_str!("../../shaders/post_blur.wgsl") },
    ShaderSource { name: "post_exposure", prelude: &[COMMON], body: include_str!("../../shaders/post_exposure.wgsl") },
    ShaderSource { name: "post_final", prelude: &[COMMON], body: include_str!("../../shaders/post_final.wgsl") },
    ShaderSource { name: "display", prelude: &[COMMON], body: include_str!("../../shaders/display.wgsl") },
];

/// Texture formats are spelled out in WGSL storage-texture types; passes that write the cube
/// name it `CUBE_FORMAT` and get the one the device chose (see `Gpu::cube_format`).
pub fn wgsl_format(format: wgpu::TextureFormat) -> &'static str {
    match format {
        wgpu::TextureFormat::Rgba32Float => "rgba32float",
        _ => "rgba16float",
    }
}

impl ShaderSource {
    /// The full WGSL: generated constants, the preludes, the body, with `CUBE_FORMAT` replaced by
    /// the storage format of `cube_format`.
    pub fn composed(&self, cube_format: wgpu::TextureFormat) -> String {
        let mut s = crate::codes::wgsl_constants();
        // the largest finite value the cube stores: radiance above it is clamped, not Inf
        let max = if cube_format == wgpu::TextureFormat::Rgba32Float { f32::MAX } else { half::f16::MAX.to_f32() };
        s.push_str(&format!("const CUBE_MAX: f32 = {max:e};\n"));
        for p in self.prelude {
            s.push_str(p);
            s.push('\n');
        }
        s.push_str(self.body);
        s.replace("CUBE_FORMAT", wgsl_format(cube_format))
    }
}

pub fn source(name: &str) -> &'static ShaderSource {
    SHADERS.iter().find(|s| s.name == name).unwrap_or_else(|| unreachable!("unknown shader {name}"))
}

/// Conservative-depth attribute of fs_sphere; dropped on devices without the feature (the
/// shader is then correct, only without early depth tests).
const EARLY_DEPTH: &str = "@early_depth_test(greater_equal)";

/// Compiles shader `name` (one of [`SHADERS`]) for `gpu`'s device, once (src/gpu/cache.rs), dropping the conservative-depth
/// attribute where the device lacks `SHADER_EARLY_DEPTH_TEST`.
pub fn shader_module(gpu: &super::Gpu, name: &str, cube_format: wgpu::TextureFormat) -> wgpu::ShaderModule {
    let device = &gpu.device;
    super::cache::memo(gpu, format!("shader {name} {cube_format:?}"), || {
        let src = source(name);
        let mut text = src.composed(cube_format);
        if !device.features().contains(wgpu::Features::SHADER_EARLY_DEPTH_TEST) {
            text = text.replace(EARLY_DEPTH, "");
        }
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(src.name),
            source: wgpu::ShaderSource::Wgsl(text.into()),
        })
    })
}

/// A module without wgpu's injected bounds checks and loop bounding. Only for shaders whose
/// every texel and buffer index is clamped or guarded in the WGSL itself (the post chain): on
/// llvmpipe the injected checks (a size query per textureLoad) dominated their cost.
pub fn shader_module_unchecked(gpu: &super::Gpu, name: &str, cube_format: wgpu::TextureFormat) -> wgpu::ShaderModule {
    let device = &gpu.device;
    super::cache::memo(gpu, format!("unchecked shader {name} {cube_format:?}"), || {
        let src = source(name);
        let desc = wgpu::ShaderModuleDescriptor {
            label: Some(src.name),
            source: wgpu::ShaderSource::Wgsl(src.composed(cube_format).into()),
        };
        // SAFETY: the post shaders clamp or derive from the guarded dispatch size every
        // textureLoad coordinate and storage index (samplers clamp themselves); loops have
        // uniform bounds.
        unsafe { device.create_shader_module_trusted(desc, wgpu::ShaderRuntimeChecks::unchecked()) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// No shader writes a shared constant by hand: every `const NAME` of `crate::codes` is
    /// declared only by the generated prelude.
    #[test]
    fn shaders_declare_no_shared_constants_of_their_own() {
        let names: Vec<String> = crate::codes::shader_constants().into_iter().map(|c| c.0).collect();
        for s in SHADERS {
            for text in s.prelude.iter().chain([&s.body]) {
                for name in &names {
                    assert!(!text.contains(&format!("const {name}:")), "{}: declares {name} by hand", s.name);
                }
            }
        }
    }

    /// naga parses and validates every composed shader (catches WGSL errors without a GPU).
    #[test]
    fn every_shader_validates_with_naga() {
        for (s, format) in
            SHADERS.iter().flat_map(|s| [(s, wgpu::TextureFormat::Rgba16Float), (s, wgpu::TextureFormat::Rgba32Float)])
        {
            let text = s.composed(format);
            let module = naga::front::wgsl::parse_str(&text)
                .unwrap_or_else(|e| panic!("{}: {}", s.name, e.emit_to_string(&text)));
            let caps = naga::valid::Capabilities::EARLY_DEPTH_TEST | naga::valid::Capabilities::CUBE_ARRAY_TEXTURES;
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), caps)
                .validate(&module)
                .unwrap_or_else(|e| panic!("{}: {e:?}", s.name));
        }
    }
}
