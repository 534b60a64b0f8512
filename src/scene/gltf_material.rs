//! A glTF material → a `pbr` [`Material`] (its factors) and the [`SurfaceTextures`] its
//! primitives read (docs/pbr.md, "Textures"). Images are decoded once per file, on first use.

use std::path::Path;
use std::sync::Arc;

use glam::Vec3;
use gltf::texture::{MagFilter, MinFilter, WrappingMode};

use super::textures::{
    decode_image, AlphaMode, SamplerDesc, Slot, SurfaceTextures, TextureImage, TextureSlot, Wrap, IDENTITY_TRANSFORM,
};
use super::{LightingModel, Material, ShadingMode};

/// The material's factors: base colour (its alpha goes to the surface), metallic, roughness,
/// emissive × KHR_materials_emissive_strength, KHR_materials_ior.
pub(super) fn convert_material(m: &gltf::Material, name: String) -> Material {
    let pbr = m.pbr_metallic_roughness();
    let [r, g, b, _alpha] = pbr.base_color_factor();
    let emissive = Vec3::from(m.emissive_factor()) * m.emissive_strength().unwrap_or(1.0);
    Material {
        name,
        base_color: Vec3::new(r, g, b).clamp(Vec3::ZERO, Vec3::ONE),
        metallic: pbr.metallic_factor().clamp(0.0, 1.0),
        roughness: pbr.roughness_factor().clamp(0.0, 1.0),
        ior: m.ior().unwrap_or(1.5).clamp(1.0, 5.0),
        emissive: emissive.max(Vec3::ZERO),
        lighting: LightingModel::Pbr,
        shading: ShadingMode::Phong,
        ..Material::default()
    }
}

/// The file's images, decoded on first use and shared.
pub(super) struct Images<'a> {
    pub doc: &'a gltf::Document,
    pub buffers: &'a [gltf::buffer::Data],
    /// The glTF file (relative URIs resolve beside it; errors name it).
    pub path: &'a Path,
    pub decoded: Vec<Option<Arc<TextureImage>>>,
}

impl Images<'_> {
    fn get(&mut self, index: usize) -> Result<Arc<TextureImage>, String> {
        if self.decoded.len() < self.doc.images().len() {
            self.decoded.resize(self.doc.images().len(), None);
        }
        if let Some(img) = self.decoded.get(index).cloned().flatten() {
            return Ok(img);
        }
        let json = self.doc.as_json().images.get(index).ok_or_else(|| format!("image {index} does not exist"))?;
        let what = match (&json.uri, &json.name) {
            (Some(uri), _) if !uri.starts_with("data:") => format!("image {index} ('{uri}')"),
            (_, Some(name)) => format!("image {index} ('{name}')"),
            _ => format!("image {index}"),
        };
        let bytes: Vec<u8> = if let Some(view) = &json.buffer_view {
            let view = self.doc.views().nth(view.value()).ok_or_else(|| format!("{what}: no such buffer view"))?;
            let data = self.buffers.get(view.buffer().index()).ok_or_else(|| format!("{what}: no buffer"))?;
            let (start, len) = (view.offset(), view.length());
            data.0
                .get(start..start + len)
                .ok_or_else(|| format!("{what}: its buffer view runs past the buffer"))?
                .to_vec()
        } else if let Some(uri) = &json.uri {
            if let Some(rest) = uri.strip_prefix("data:") {
                let b64 = rest
                    .split_once(";base64,")
                    .map(|(_, d)| d)
                    .ok_or_else(|| format!("{what}: a data URI that is not base64"))?;
                base64::decode(b64).map_err(|_| format!("{what}: bad base64 in its data URI"))?
            } else {
                let file = super::gltf_check::resolve_uri(self.path.parent().unwrap_or(Path::new(".")), uri)
                    .map_err(|e| format!("{what}: {e}"))?;
                crate::files::read_regular(&file, crate::limits::MAX_FILE_BYTES)
                    .map_err(|e| format!("{what}: {}: {}", file.display(), crate::error::one_line(&e.to_string())))?
            }
        } else {
            return Err(format!("{what} has neither a uri nor a bufferView"));
        };
        let name = format!("{}#{what}", self.path.display());
        let img =
            Arc::new(decode_image(&bytes, &name, crate::limits::MAX_TEXTURE_EDGE).map_err(|e| format!("{what}: {e}"))?);
        self.decoded[index] = Some(img.clone());
        Ok(img)
    }
}

fn wrap(w: WrappingMode) -> Wrap {
    match w {
        WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        WrappingMode::Repeat => Wrap::Repeat,
    }
}

fn sampler(t: &gltf::Texture) -> SamplerDesc {
    let s = t.sampler();
    let (min_linear, mip_linear, mipmaps) = match s.min_filter() {
        None | Some(MinFilter::LinearMipmapLinear) => (true, true, true),
        Some(MinFilter::Nearest) => (false, false, false),
        Some(MinFilter::Linear) => (true, false, false),
        Some(MinFilter::NearestMipmapNearest) => (false, false, true),
        Some(MinFilter::LinearMipmapNearest) => (true, false, true),
        Some(MinFilter::NearestMipmapLinear) => (false, true, true),
    };
    SamplerDesc {
        wrap: [wrap(s.wrap_s()), wrap(s.wrap_t())],
        mag_linear: !matches!(s.mag_filter(), Some(MagFilter::Nearest)),
        min_linear,
        mip_linear,
        mipmaps,
    }
}

/// KHR_texture_transform (offset, rotation, scale; texCoord) as uv' = T·R·S·uv, from its JSON.
fn transform(ext: Option<&serde_json::Value>) -> ([[f32; 3]; 2], Option<u32>) {
    let Some(t) = ext else { return (IDENTITY_TRANSFORM, None) };
    let pair = |k: &str, d: [f32; 2]| {
        t.get(k)
            .and_then(|v| v.as_array())
            .filter(|a| a.len() == 2)
            .map(|a| [0, 1].map(|i| a[i].as_f64().unwrap_or(d[i] as f64) as f32))
            .unwrap_or(d)
    };
    let [ox, oy] = pair("offset", [0.0, 0.0]);
    let [sx, sy] = pair("scale", [1.0, 1.0]);
    let r = t.get("rotation").and_then(|v| v.as_f64()).unwrap_or(0.0) as f32;
    let (sin, cos) = r.sin_cos();
    let tex_coord = t.get("texCoord").and_then(|v| v.as_u64()).map(|v| v as u32);
    ([[cos * sx, sin * sy, ox], [-sin * sx, cos * sy, oy]], tex_coord)
}

/// How errors name a glTF material.
pub(super) fn material_label(m: &gltf::Material) -> String {
    match (m.name(), m.index()) {
        (Some(n), _) => format!("material '{n}'"),
        (None, Some(i)) => format!("material {i}"),
        (None, None) => "the default material".into(),
    }
}

/// The material's factors are finite and in the ranges glTF 2.0 gives them (colours and
/// metallic, roughness, occlusion strength in 0..1; emissive strength, alpha cutoff ≥ 0; IOR
/// ≥ 1 or 0), as a TOML material's keys are held to theirs (docs/reliability.md). A value a
/// rounding away (1e-4) passes and is clamped where it is used.
pub(super) fn check_factors(m: &gltf::Material) -> Result<(), String> {
    const TOL: f32 = 1e-4;
    let label = material_label(m);
    let within = |name: &str, v: &[f32], lo: f32, hi: f32| -> Result<(), String> {
        if v.iter().all(|x| x.is_finite() && *x >= lo - TOL && *x <= hi + TOL) {
            Ok(())
        } else {
            let shown: Vec<String> = v.iter().map(|x| format!("{x}")).collect();
            let range = if hi.is_infinite() { format!("at least {lo}") } else { format!("in {lo}..{hi}") };
            Err(format!("{label}: {name} [{}] must be finite and {range}", shown.join(", ")))
        }
    };
    let pbr = m.pbr_metallic_roughness();
    within("baseColorFactor", &pbr.base_color_factor(), 0.0, 1.0)?;
    within("metallicFactor", &[pbr.metallic_factor()], 0.0, 1.0)?;
    within("roughnessFactor", &[pbr.roughness_factor()], 0.0, 1.0)?;
    within("emissiveFactor", &m.emissive_factor(), 0.0, 1.0)?;
    if let Some(k) = m.emissive_strength() {
        within("KHR_materials_emissive_strength.emissiveStrength", &[k], 0.0, f32::INFINITY)?;
    }
    if let Some(c) = m.alpha_cutoff() {
        within("alphaCutoff", &[c], 0.0, f32::INFINITY)?;
    }
    if let Some(t) = m.occlusion_texture() {
        within("occlusionTexture.strength", &[t.strength()], 0.0, 1.0)?;
    }
    if let Some(t) = m.normal_texture() {
        within("normalTexture.scale", &[t.scale()], f32::MIN, f32::MAX)?;
    }
    if let Some(ior) = m.ior().filter(|&i| i != 0.0) {
        within("KHR_materials_ior.ior", &[ior], 1.0, f32::INFINITY)?;
    }
    Ok(())
}

/// The texture-coordinate sets a surface reads are ones the primitive has (`sets` of them).
pub(super) fn check_sets(s: &SurfaceTextures, sets: u32, material: &str) -> Result<(), String> {
    for (slot, t) in Slot::ALL.iter().zip(&s.slots) {
        if let Some(t) = t.as_ref().filter(|t| t.tex_coord >= sets) {
            return Err(format!(
                "{material}: {} reads TEXCOORD_{}, which the mesh does not have",
                slot.name(),
                t.tex_coord
            ));
        }
    }
    Ok(())
}

/// The surface of a glTF material: its five textures (which TEXCOORD set each reads, its
/// transform and sampler), alpha mode, sidedness, unlit. `None` when it has nothing beyond an
/// opaque, one-sided, untextured surface.
pub(super) fn surface(m: &gltf::Material, images: &mut Images) -> Result<Option<SurfaceTextures>, String> {
    check_factors(m)?;
    let mut s = SurfaceTextures {
        alpha: match m.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask(m.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        },
        base_alpha: m.pbr_metallic_roughness().base_color_factor()[3].clamp(0.0, 1.0),
        double_sided: m.double_sided(),
        unlit: m.unlit(),
        ..SurfaceTextures::default()
    };
    let label = material_label(m);
    let mut put =
        |slot: Slot, texture: gltf::Texture, set: u32, ext: Option<&serde_json::Value>| -> Result<(), String> {
            let (transform, set_override) = transform(ext);
            let tex_coord = set_override.unwrap_or(set);
            if tex_coord > 1 {
                return Err(format!("{label}: {} reads TEXCOORD_{tex_coord} (0 and 1 are read)", slot.name()));
            }
            let image = texture.source().index();
            let image = images.get(image).map_err(|e| format!("{label}: {}: {e}", slot.name()))?;
            s.slots[slot as usize] = Some(TextureSlot { image, tex_coord, transform, sampler: sampler(&texture) });
            Ok(())
        };
    let pbr = m.pbr_metallic_roughness();
    let ext = |i: &gltf::texture::Info| {
        i.extension_value("KHR_texture_transform").cloned().or_else(|| {
        i.texture_transform().map(|t| {
            serde_json::json!({"offset": t.offset(), "rotation": t.rotation(), "scale": t.scale(), "texCoord": t.tex_coord()})
        })
    })
    };
    if let Some(i) = pbr.base_color_texture() {
        put(Slot::BaseColor, i.texture(), i.tex_coord(), ext(&i).as_ref())?;
    }
    if let Some(i) = pbr.metallic_roughness_texture() {
        put(Slot::MetallicRoughness, i.texture(), i.tex_coord(), ext(&i).as_ref())?;
    }
    if let Some(i) = m.emissive_texture() {
        put(Slot::Emissive, i.texture(), i.tex_coord(), ext(&i).as_ref())?;
    }
    if let Some(t) = m.normal_texture() {
        s.normal_scale = t.scale();
        put(Slot::Normal, t.texture(), t.tex_coord(), t.extension_value("KHR_texture_transform"))?;
    }
    if let Some(t) = m.occlusion_texture() {
        s.occlusion_strength = t.strength().clamp(0.0, 1.0);
        put(Slot::Occlusion, t.texture(), t.tex_coord(), t.extension_value("KHR_texture_transform"))?;
    }
    Ok((s != SurfaceTextures::default()).then_some(s))
}
