//! frame.json `gltf`: per glTF object, what of its file was drawn and how (docs/pbr.md,
//! "What frame.json says"): meshes, triangles, materials, the textures by slot, each image
//! with its decoded and uploaded size, alpha modes, sidedness, vertex colours, the extensions
//! the file uses split into the ones read and the ones ignored, and the load's warning line.

use std::collections::BTreeMap;
use std::sync::Arc;

use super::textures::{AlphaMode, Slot, TextureImage};
use super::{Mesh, Scene, Shape};

/// One glTF object's report.
#[derive(Debug, Clone, serde::Serialize)]
pub struct GltfReport {
    /// The model file.
    pub file: String,
    /// Primitives drawn (each instance counted).
    pub meshes: usize,
    /// Their triangles.
    pub triangles: usize,
    /// The world-space box of their vertices (min, max), rest pose: what a camera frames.
    pub bounds: [[f32; 3]; 2],
    /// Distinct scene materials they use.
    pub materials: usize,
    /// Meshes reading each texture slot (glTF's names).
    pub textures: BTreeMap<&'static str, usize>,
    /// Every image uploaded: its name, size on the GPU, and size as decoded (larger when it was
    /// halved to fit `MAX_TEXTURE_EDGE`).
    pub images: Vec<ImageReport>,
    /// Meshes by alpha mode.
    pub alpha: BTreeMap<&'static str, usize>,
    /// Meshes drawn double-sided.
    pub double_sided: usize,
    /// Meshes under KHR_materials_unlit.
    pub unlit: usize,
    /// Meshes with COLOR_0.
    pub vertex_colors: usize,
    /// Meshes whose normal map uses MikkTSpace tangents (the file had none).
    pub generated_tangents: usize,
    /// The file's `extensionsUsed` that the import reads.
    pub extensions_read: Vec<String>,
    /// And the ones it ignores.
    pub extensions_ignored: Vec<String>,
    /// The load's one warning line for the file (what is not drawn), if any.
    pub warning: Option<String>,
}

/// An uploaded image.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ImageReport {
    /// The file and the image's index or URI.
    pub name: String,
    /// Width and height on the GPU.
    pub size: [u32; 2],
    /// As decoded.
    pub decoded: [u32; 2],
}

fn bounds(meshes: &[&Mesh]) -> [[f32; 3]; 2] {
    let mut lo = glam::Vec3::splat(f32::INFINITY);
    let mut hi = glam::Vec3::splat(f32::NEG_INFINITY);
    for p in meshes.iter().flat_map(|m| &m.positions) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    if lo.is_finite() && hi.is_finite() {
        [lo.to_array(), hi.to_array()]
    } else {
        [[0.0; 3]; 2]
    }
}

/// The reports of `scene`'s glTF objects from the meshes `build_meshes` made and the load's
/// warnings (one line per file that dropped something, naming the file).
pub fn gltf_reports(scene: &Scene, meshes: &[Mesh], warnings: &[String]) -> Vec<GltfReport> {
    let mut out = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        let Shape::Gltf { path, .. } = &o.shape else { continue };
        let file = path.display().to_string();
        let mine: Vec<&Mesh> = meshes.iter().filter(|m| m.object == i).collect();
        let mut materials: Vec<usize> = mine.iter().map(|m| m.material).collect();
        materials.sort_unstable();
        materials.dedup();
        let mut textures = BTreeMap::new();
        let mut alpha = BTreeMap::new();
        let mut images: Vec<Arc<TextureImage>> = Vec::new();
        let (mut double_sided, mut unlit, mut generated) = (0, 0, 0);
        for m in &mine {
            let s = m.surface.as_deref();
            let mode = match s.map(|s| s.alpha) {
                None | Some(AlphaMode::Opaque) => "OPAQUE",
                Some(AlphaMode::Mask(_)) => "MASK",
                Some(AlphaMode::Blend) => "BLEND",
            };
            *alpha.entry(mode).or_insert(0) += 1;
            let Some(s) = s else { continue };
            double_sided += s.double_sided as usize;
            unlit += s.unlit as usize;
            for (slot, t) in Slot::ALL.iter().zip(&s.slots) {
                if let Some(t) = t {
                    *textures.entry(slot.name()).or_insert(0) += 1;
                    if !images.iter().any(|i| Arc::ptr_eq(i, &t.image)) {
                        images.push(t.image.clone());
                    }
                }
            }
            generated += m.tangents_generated as usize;
        }
        let used = super::gltf_import::extensions_used(path).unwrap_or_default();
        let (read, ignored) = used.into_iter().partition(|e| super::gltf_import::reads_extension(e));
        out.push(GltfReport {
            file: file.clone(),
            meshes: mine.len(),
            triangles: mine.iter().map(|m| m.indices.len() / 3).sum(),
            bounds: bounds(&mine),
            materials: materials.len(),
            textures,
            images: images
                .iter()
                .map(|i| ImageReport {
                    name: i.name.clone(),
                    size: [i.width, i.height],
                    decoded: [i.decoded.0, i.decoded.1],
                })
                .collect(),
            alpha,
            double_sided,
            unlit,
            vertex_colors: mine.iter().filter(|m| !m.colors.is_empty()).count(),
            generated_tangents: generated,
            extensions_read: read,
            extensions_ignored: ignored,
            warning: warnings.iter().find(|w| w.starts_with(&format!("{file}:"))).cloned(),
        });
    }
    out
}
