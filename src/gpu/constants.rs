//! The numbers the shaders switch on, written once: each enum's GPU code lives here, and every
//! shader gets them as WGSL constants (`const LAYOUT_LATLONG: u32 = 0u;`, prepended by
//! `ShaderSource::composed`), so the WGSL names a case and cannot disagree with the Rust side —
//! a misspelt or missing name does not compile (`every_shader_validates_with_naga`). Array sizes
//! shared with Rust (`MAX_LIGHTS`) are generated the same way; struct layouts are checked
//! against naga's by `gpu::layout_check` in each module's tests.

use crate::probe::Layout;
use crate::scene::{DiffuseMethod, LightingModel, ToneMapper};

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

// shaders/forward.wgsl DIFFUSE_MODE, frame.wgsl flags.y
gpu_codes!(DiffuseMethod, "DIFFUSE", {
    None = 0 => "NONE",
    Sh = 1 => "SH",
    IrradianceMap = 2 => "IRRADIANCE_MAP",
});

/// The WGSL declarations of every code above.
pub fn wgsl_constants() -> String {
    use std::fmt::Write;
    let mut s = String::from("// generated from src/gpu/constants.rs (the Rust enums): do not write these by hand\n");
    let mut table = |prefix: &str, rows: &mut dyn Iterator<Item = (u32, &'static str)>| {
        for (code, name) in rows {
            let _ = writeln!(s, "const {prefix}_{name}: u32 = {code}u;");
        }
    };
    table(Layout::GPU_PREFIX, &mut Layout::GPU_CODES.iter().map(|r| (r.1, r.2)));
    table(LightingModel::GPU_PREFIX, &mut LightingModel::GPU_CODES.iter().map(|r| (r.1, r.2)));
    table(ToneMapper::GPU_PREFIX, &mut ToneMapper::GPU_CODES.iter().map(|r| (r.1, r.2)));
    table(DiffuseMethod::GPU_PREFIX, &mut DiffuseMethod::GPU_CODES.iter().map(|r| (r.1, r.2)));
    // sizes a shader's arrays share with the Rust side
    let _ = writeln!(s, "const MAX_LIGHTS: u32 = {}u;", crate::render::MAX_LIGHTS);
    let _ = writeln!(s, "const MAX_OCCLUDER_SPHERES: u32 = {}u;", crate::render::occluders::MAX_OCCLUDER_SPHERES);
    let _ = writeln!(s, "const MAX_OCCLUDER_PLANE_ROWS: u32 = {}u;", 2 * crate::render::occluders::MAX_OCCLUDER_PLANES);
    // the rule a glossy cube's levels follow (src/ibl/glossy.rs)
    let _ = writeln!(s, "const GLOSSY_FACE_PER_ROOT_N: f32 = {:?};", crate::ibl::GLOSSY_FACE_PER_ROOT_N);
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distinct<T: Copy + PartialEq + std::fmt::Debug>(codes: &[(T, u32, &str)], f: impl Fn(T) -> u32) {
        for (i, a) in codes.iter().enumerate() {
            assert_eq!(f(a.0), a.1, "{:?}", a.0);
            for b in &codes[i + 1..] {
                assert!(a.1 != b.1 && a.2 != b.2 && a.0 != b.0, "{:?} and {:?} share a code or a name", a.0, b.0);
            }
        }
    }

    /// Codes and names are unique, and every variant is in its table (a new variant without a
    /// code does not compile: `gpu_code` matches exhaustively).
    #[test]
    fn codes_are_distinct_and_complete() {
        distinct(Layout::GPU_CODES, Layout::gpu_code);
        distinct(LightingModel::GPU_CODES, LightingModel::gpu_code);
        distinct(ToneMapper::GPU_CODES, ToneMapper::gpu_code);
        distinct(DiffuseMethod::GPU_CODES, DiffuseMethod::gpu_code);
        assert_eq!(Layout::GPU_CODES.len(), 7);
        assert_eq!(ToneMapper::GPU_CODES.len(), 7);
    }

    /// No shader writes a code by hand: the only `const LAYOUT_…`, `LIGHTING_…`, `TONEMAP_…`,
    /// `DIFFUSE_…` declarations are the generated ones.
    #[test]
    fn shaders_declare_no_codes_of_their_own() {
        for s in crate::gpu::shader::SHADERS {
            for text in s.prelude.iter().chain([&s.body]) {
                for prefix in ["LAYOUT_", "LIGHTING_", "TONEMAP_", "DIFFUSE_", "MAX_LIGHTS", "MAX_OCCLUDER", "GLOSSY_"]
                {
                    assert!(!text.contains(&format!("const {prefix}")), "{}: declares a {prefix} code by hand", s.name);
                }
            }
        }
        let w = wgsl_constants();
        assert!(w.contains("const LAYOUT_HCROSS: u32 = 4u;") && w.contains("const TONEMAP_AGX: u32 = 6u;"), "{w}");
    }
}
