//! The facts the shaders and the Rust side share, written once, in a leaf module that both the
//! GPU plumbing (`gpu::shader`, which prepends them to every shader) and the domain modules
//! (which re-export them) import: the enums the shaders switch on, each variant's code, and the
//! array sizes and rules the WGSL is written against.
//!
//! Every shader gets the codes as WGSL constants (`const LAYOUT_LATLONG: u32 = 0u;`), so the
//! WGSL names a case and cannot disagree with Rust — a misspelt or missing name does not
//! compile (`every_shader_validates_with_naga`). Struct layouts are checked against naga's by
//! `gpu::layout_check` in each module's tests. pytools reads the same table through
//! `ibl schema` (its `shader_constants` block).
//!
//! The enums' behaviour (names in a scene file, parsing, geometry) lives with their domain:
//! `probe::layout` for [`Layout`], `scene` for the others.

/// How an environment image maps onto the sphere of directions (`probe::layout`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Deserialize, serde::Serialize)]
#[serde(try_from = "String", into = "String")]
pub enum Layout {
    /// Equirectangular, 2:1, OpenEXR `envmap=latlong`.
    LatLong,
    /// Debevec angular map, square.
    Angular,
    /// Mirror-ball photograph, square.
    Sphere,
    /// 3 × 4 faces (HDRShop).
    VerticalCross,
    /// 4 × 3 faces.
    HorizontalCross,
    /// OpenEXR `envmap=cube`: N × 6N, faces +X, −X, +Y, −Y, +Z, −Z top to bottom.
    Strip,
    /// Six faces in the GPU cube convention, stacked as N × 6N in face order.
    Faces,
}

/// A material's `lighting`: the reflection model for the scene's lights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LightingModel {
    /// `lambert`: diffuse only.
    Lambert,
    /// `phong`: diffuse plus a Phong specular lobe (reflected ray · view).
    Phong,
    /// `blinn-phong`: diffuse plus a Blinn-Phong specular lobe (half vector · normal).
    BlinnPhong,
    /// `pbr`: glTF 2.0's metallic-roughness BRDF (GGX, height-correlated Smith, Schlick
    /// Fresnel) for the lights and the environment alike (docs/pbr.md).
    Pbr,
}

/// `[render] diffuse`: where the image-based diffuse term comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiffuseMethod {
    /// Irradiance from the probe's order-2 spherical harmonics.
    Sh,
    /// No image-based diffuse term.
    None,
    /// Irradiance looked up by the normal in a brute-force convolved irradiance cube
    /// (`probe.prefiltered`).
    IrradianceMap,
}

/// `[post] tonemap`: the operator from HDR to display range (formulas in docs/post.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ToneMapper {
    /// `linear`: no curve, clamped.
    Linear,
    /// `reinhard`: global, on luminance, `L / (1 + L)`.
    Reinhard,
    /// `reinhard-extended`: Reinhard with white point `white_point`.
    ReinhardExtended,
    /// `hable`: Uncharted 2 filmic curve, per channel.
    Hable,
    /// `aces`: Narkowicz's ACES fit, per channel.
    Aces,
    /// `pbr-neutral`: Khronos PBR Neutral.
    PbrNeutral,
    /// `agx`: minimal AgX (as three.js).
    Agx,
}

/// Lights live in a fixed-size uniform array (shaders/frame.wgsl `Lights`).
pub const MAX_LIGHTS: usize = 16;
/// Occluder spheres, moving and static together (shaders/frame.wgsl `Occluders`).
pub const MAX_OCCLUDER_SPHERES: usize = 16;
/// Occluder planes (static only); each takes two rows of the uniform.
pub const MAX_OCCLUDER_PLANES: usize = 4;
/// Mip k of glossy cube A holds the lobe of exponent n = (F_k / GLOSSY_FACE_PER_ROOT_N)²
/// (docs/glossy.md): common.wgsl's lookup inverts this rule, `ibl::glossy` builds by it, and
/// pytools' CPU twin reads it from `ibl schema`.
pub const GLOSSY_FACE_PER_ROOT_N: f32 = 4.0;
/// Source mips the glossy prefilter adds to Colbert & Křivánek's ½ log2(Ω_s / Ω_texel): they
/// add 1; with 16 samples a texel that blurred n = 1024 to 2.7× the error against brute force
/// (docs/glossy.md). shaders/glossy_prefilter.wgsl and pytools' twin both use it.
pub const GLOSSY_LOD_BIAS: f32 = 0.0;

/// The GGX-prefiltered environment of `pbr` materials (docs/pbr.md, "Prefiltered radiance"):
/// perceptual roughness r = GGX_ROUGHNESS_STEP · k is held at rung k. Rung 0 is the radiance
/// cube itself (a mirror); rungs 1 … GGX_SHARP_LEVELS by the mips of a cube of face
/// GGX_SHARP_FACE (rung k at mip k − 1); the rest, up to r = 1, by the layers of a cube array
/// of face GGX_ROUGH_FACE (a mip chain would shrink them below what bilinear filtering of a
/// wide lobe needs). forward.wgsl `ggx_prefiltered` reads by this rule, `ibl::ggx` builds by it.
pub const GGX_ROUGHNESS_STEP: f32 = 0.1;
/// The prefilter's kernel (docs/pbr.md, "The kernel"): D(h) times a weight of the light
/// direction, n·l (Karis) up to r = GGX_SMITH_FROM, the Smith masking G₁(l) at
/// r = GGX_SMITH_FULL, blended linearly between. G₁ makes the kernel the BRDF's own lobe at
/// n = v, which rough metals follow (r = 1: 4.1 % → 1.2 % off the integral); below r ≈ 0.25
/// n·l measured closer. shaders/ggx_prefilter.wgsl and pytools' `ggx_kernel` both use it.
pub const GGX_SMITH_FROM: f32 = 0.25;
/// See [`GGX_SMITH_FROM`].
pub const GGX_SMITH_FULL: f32 = 1.0;
/// The split sum's lookup direction R' = normalize(n + λ (R − n)) (docs/pbr.md, "The lookup
/// direction"): up to r = GGX_CENTROID_UNTIL, λ puts R' on the true lobe's centroid (the DFG
/// table's fourth channel); from r = GGX_LAGARDE_FROM, λ is Lagarde & de Rousiers' lean; blended
/// linearly between. forward.wgsl `shade_pbr` reads by it.
pub const GGX_CENTROID_UNTIL: f32 = 0.35;
/// See [`GGX_CENTROID_UNTIL`].
pub const GGX_LAGARDE_FROM: f32 = 0.5;
/// Edge filtering after the fact (`[render] edge_aa`, shaders/edge_aa.wgsl; docs/antialiasing.md,
/// "Edge filtering after the fact"): a pixel is filtered where its 4-neighbourhood spans at
/// least EDGE_AA_STOPS of luminance (log2).
pub const EDGE_AA_STOPS: f32 = 1.0;
/// Added to the luminance before its log2: darker than this counts as black.
pub const EDGE_AA_FLOOR: f32 = 1e-4;
/// The largest mix of a lone pixel with its neighbour (FXAA's sub-pixel amount).
pub const EDGE_AA_SUBPIX: f32 = 0.5;
/// Search steps each way along an edge (`edge_aa_step`: 5 of 1 pixel, 3 of 2, 2 of 4, then 8).
pub const EDGE_AA_STEPS: u32 = 12;
/// Face of the sharp cube's mip 0 (rung 1).
pub const GGX_SHARP_FACE: u32 = 256;
/// Mips of the sharp cube: rungs 1 … GGX_SHARP_LEVELS.
pub const GGX_SHARP_LEVELS: u32 = 5;
/// Face of every layer of the rough cube array.
pub const GGX_ROUGH_FACE: u32 = 16;
/// Cubes of the rough array: the rungs after the sharp ones, up to r = 1.
pub const GGX_ROUGH_LAYERS: u32 = 5;
/// The DFG (split-sum BRDF) table's edge in texels: n·v across, perceptual roughness down,
/// texel centres at (i + ½)/DFG_SIZE (shaders/dfg.wgsl; the CPU twin is `ibl::dfg`).
pub const DFG_SIZE: u32 = 64;

/// `impl $ty { GPU_CODES, gpu_code }` from one table of variant = code => WGSL suffix.
macro_rules! gpu_codes {
    ($ty:ty, $prefix:literal, { $($variant:ident = $code:literal => $name:literal),* $(,)? }) => {
        impl $ty {
            /// WGSL constant prefix of this enum's codes.
            pub const GPU_PREFIX: &'static str = $prefix;
            /// Every variant, its code and its WGSL constant suffix.
            pub const GPU_CODES: &'static [($ty, u32, &'static str)] = &[$((<$ty>::$variant, $code, $name)),*];
            /// The number the shaders see for this variant (the WGSL constant
            /// `<GPU_PREFIX>_<suffix>`).
            pub fn gpu_code(self) -> u32 {
                match self {
                    $(<$ty>::$variant => $code),*
                }
            }
        }
    };
}

// shaders/probe_to_cube.wgsl `params.src_layout`
gpu_codes!(Layout, "LAYOUT", {
    LatLong = 0 => "LATLONG",
    Angular = 1 => "ANGULAR",
    Sphere = 2 => "SPHERE",
    VerticalCross = 3 => "VCROSS",
    HorizontalCross = 4 => "HCROSS",
    Strip = 5 => "STRIP",
    Faces = 6 => "FACES",
});

// shaders/common.wgsl `phong_direct` (forward.wgsl LIGHTING, a pipeline constant per material)
gpu_codes!(LightingModel, "LIGHTING", {
    Lambert = 0 => "LAMBERT",
    Phong = 1 => "PHONG",
    BlinnPhong = 2 => "BLINN",
    Pbr = 3 => "PBR",
});

// shaders/common.wgsl `tonemap`, post_final.wgsl TONEMAP_OP
gpu_codes!(ToneMapper, "TONEMAP", {
    Linear = 0 => "LINEAR",
    Reinhard = 1 => "REINHARD",
    ReinhardExtended = 2 => "REINHARD_EXTENDED",
    Hable = 3 => "HABLE",
    Aces = 4 => "ACES",
    PbrNeutral = 5 => "PBR_NEUTRAL",
    Agx = 6 => "AGX",
});

// shaders/forward.wgsl DIFFUSE_MODE (a pipeline constant)
gpu_codes!(DiffuseMethod, "DIFFUSE", {
    None = 0 => "NONE",
    Sh = 1 => "SH",
    IrradianceMap = 2 => "IRRADIANCE_MAP",
});

/// A value the shaders are compiled against.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(untagged)]
pub enum ShaderValue {
    /// A `u32` constant (an enum code or an array size).
    U32(u32),
    /// An `f32` constant (a rule's coefficient).
    F32(f32),
}

/// Every constant the shaders get, by its WGSL name, in declaration order: the enum codes, then
/// the array sizes and rules. `wgsl_constants` writes it as WGSL, `ibl schema` as JSON.
pub fn shader_constants() -> Vec<(String, ShaderValue)> {
    fn codes<T: Copy>(prefix: &str, rows: &[(T, u32, &str)]) -> impl Iterator<Item = (String, ShaderValue)> {
        rows.iter().map(move |r| (format!("{prefix}_{}", r.2), ShaderValue::U32(r.1))).collect::<Vec<_>>().into_iter()
    }
    let mut all: Vec<(String, ShaderValue)> = Vec::new();
    all.extend(codes(Layout::GPU_PREFIX, Layout::GPU_CODES));
    all.extend(codes(LightingModel::GPU_PREFIX, LightingModel::GPU_CODES));
    all.extend(codes(ToneMapper::GPU_PREFIX, ToneMapper::GPU_CODES));
    all.extend(codes(DiffuseMethod::GPU_PREFIX, DiffuseMethod::GPU_CODES));
    all.push(("MAX_LIGHTS".into(), ShaderValue::U32(MAX_LIGHTS as u32)));
    all.push(("MAX_OCCLUDER_SPHERES".into(), ShaderValue::U32(MAX_OCCLUDER_SPHERES as u32)));
    all.push(("MAX_OCCLUDER_PLANE_ROWS".into(), ShaderValue::U32(2 * MAX_OCCLUDER_PLANES as u32)));
    all.push(("GLOSSY_FACE_PER_ROOT_N".into(), ShaderValue::F32(GLOSSY_FACE_PER_ROOT_N)));
    all.push(("GLOSSY_LOD_BIAS".into(), ShaderValue::F32(GLOSSY_LOD_BIAS)));
    all.push(("GGX_ROUGHNESS_STEP".into(), ShaderValue::F32(GGX_ROUGHNESS_STEP)));
    all.push(("GGX_SMITH_FROM".into(), ShaderValue::F32(GGX_SMITH_FROM)));
    all.push(("GGX_SMITH_FULL".into(), ShaderValue::F32(GGX_SMITH_FULL)));
    all.push(("GGX_CENTROID_UNTIL".into(), ShaderValue::F32(GGX_CENTROID_UNTIL)));
    all.push(("GGX_LAGARDE_FROM".into(), ShaderValue::F32(GGX_LAGARDE_FROM)));
    all.push(("EDGE_AA_STOPS".into(), ShaderValue::F32(EDGE_AA_STOPS)));
    all.push(("EDGE_AA_FLOOR".into(), ShaderValue::F32(EDGE_AA_FLOOR)));
    all.push(("EDGE_AA_SUBPIX".into(), ShaderValue::F32(EDGE_AA_SUBPIX)));
    all.push(("EDGE_AA_STEPS".into(), ShaderValue::U32(EDGE_AA_STEPS)));
    all.push(("GGX_SHARP_FACE".into(), ShaderValue::U32(GGX_SHARP_FACE)));
    all.push(("GGX_SHARP_LEVELS".into(), ShaderValue::U32(GGX_SHARP_LEVELS)));
    all.push(("GGX_ROUGH_FACE".into(), ShaderValue::U32(GGX_ROUGH_FACE)));
    all.push(("GGX_ROUGH_LAYERS".into(), ShaderValue::U32(GGX_ROUGH_LAYERS)));
    all.push(("DFG_SIZE".into(), ShaderValue::U32(DFG_SIZE)));
    all
}

/// The WGSL declarations of every constant of [`shader_constants`].
pub fn wgsl_constants() -> String {
    use std::fmt::Write;
    let mut s = String::from("// generated from src/codes.rs: do not write these by hand\n");
    for (name, value) in shader_constants() {
        let _ = match value {
            ShaderValue::U32(v) => writeln!(s, "const {name}: u32 = {v}u;"),
            ShaderValue::F32(v) => writeln!(s, "const {name}: f32 = {v:?};"),
        };
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Codes and names are unique. Complete by construction: the table and `gpu_code`'s
    /// exhaustive `match` come from the same rows, so a variant without a row does not compile.
    fn distinct<T: Copy + PartialEq + std::fmt::Debug>(codes: &[(T, u32, &str)], f: impl Fn(T) -> u32) {
        for (i, a) in codes.iter().enumerate() {
            assert_eq!(f(a.0), a.1, "{:?}", a.0);
            for b in &codes[i + 1..] {
                assert!(a.1 != b.1 && a.2 != b.2 && a.0 != b.0, "{:?} and {:?} share a code or a name", a.0, b.0);
            }
        }
    }

    #[test]
    fn codes_are_distinct_and_complete() {
        distinct(Layout::GPU_CODES, Layout::gpu_code);
        distinct(LightingModel::GPU_CODES, LightingModel::gpu_code);
        distinct(ToneMapper::GPU_CODES, ToneMapper::gpu_code);
        distinct(DiffuseMethod::GPU_CODES, DiffuseMethod::gpu_code);
    }

    /// The WGSL is the table: every name once, each value as declared.
    #[test]
    fn wgsl_declares_each_constant_once() {
        let w = wgsl_constants();
        let all = shader_constants();
        for (name, value) in &all {
            let decl = match value {
                ShaderValue::U32(v) => format!("const {name}: u32 = {v}u;"),
                ShaderValue::F32(v) => format!("const {name}: f32 = {v:?};"),
            };
            assert_eq!(w.matches(&format!("const {name}:")).count(), 1, "{name}");
            assert!(w.contains(&decl), "{decl}");
        }
        assert_eq!(w.lines().filter(|l| l.starts_with("const ")).count(), all.len());
    }
}
