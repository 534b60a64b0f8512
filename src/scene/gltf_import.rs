//! glTF 2.0 (`.gltf` / `.glb`) → world-space [`Mesh`]es and `pbr` [`Material`]s.
//!
//! We read geometry (positions, normals, indices of triangle lists, strips and fans) and the
//! metallic-roughness factors, the emissive factor and strength, and the IOR. What is not drawn — points and lines, textures, skins and morph
//! targets (drawn in their rest pose), extensions we do not read — is reported, one warning line
//! per file (`GltfImport::run`'s second result), not dropped in silence.
//!
//! We do not call `gltf::import`: it refuses files whose `extensionsRequired` lists an
//! extension the crate doesn't know (IridescenceSuzanne.glb requires
//! KHR_materials_iridescence) and decodes every image, which we don't use. Instead we parse,
//! drop required extensions that only change appearance, validate, and load the buffers.

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat3, Mat4, Quat, Vec2, Vec3, Vec4};
use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;

use super::gltf_material::{check_sets, convert_material, material_label, surface, Images};
use super::parse::io_error;
use super::textures::{Slot, SurfaceTextures};
use super::{Material, Mesh, SceneError};

use crate::limits::MAX_GLTF_NODE_DEPTH as MAX_NODE_DEPTH;

/// What [`GltfImport::run`] gives.
pub(super) struct Imported {
    /// World-space meshes.
    pub meshes: Vec<Mesh>,
    /// One line naming what of the file is not drawn (`None` when everything is).
    pub warning: Option<String>,
    /// The cameras its nodes hold.
    pub cameras: Vec<GltfCamera>,
}

/// One `shape = "gltf"` object to import.
pub(super) struct GltfImport<'a> {
    pub path: &'a Path,
    /// Object → world, applied after the file's node transforms.
    pub transform: Mat4,
    pub material_override: Option<usize>,
    pub material_overrides: &'a HashMap<String, usize>,
    /// First half of the names of the materials we create.
    pub name_prefix: &'a str,
    /// Index of the object in `Scene::objects`.
    pub object: usize,
    /// Triangles this file may instance: what the scene's limit leaves (`limits`).
    pub max_triangles: u64,
}

impl GltfImport<'_> {
    /// The file's meshes and cameras (world space), its materials appended to `materials`.
    pub fn run(&self, materials: &mut Vec<Material>) -> Result<Imported, SceneError> {
        let path = self.path;
        let with_context =
            |context: &str, e: gltf::Error| self.error(format!("{context}{}", e.to_string().replace('\n', "; ")));

        let gltf = read_gltf(path)?;
        let mut json = gltf.document.into_json();
        super::gltf_check::check_document(&json, path.parent(), self.max_triangles).map_err(|e| self.error(e))?;
        if let Some(ext) = json.extensions_required.iter().find(|e| !only_changes_appearance(e)) {
            return Err(self.error(format!("requires unsupported extension '{ext}'")));
        }
        json.extensions_required.clear();
        let doc = gltf::Document::from_json(json).map_err(|e| with_context("", e))?; // "invalid glTF: ..."
        let buffers = load_buffers(&doc, path, gltf.blob).map_err(|e| self.error(e))?;

        let scene =
            doc.default_scene().or_else(|| doc.scenes().next()).ok_or_else(|| self.error("has no scene".into()))?;
        // an override must name one of the file's materials: a misspelt name would be ignored
        for key in self.material_overrides.keys() {
            if !doc.materials().any(|m| m.name() == Some(key.as_str())) {
                let mut names: Vec<&str> = doc.materials().filter_map(|m| m.name()).collect();
                names.sort_unstable();
                names.dedup();
                let list = if names.is_empty() { "none".to_string() } else { names.join(", ") };
                return Err(self.error(format!(
                    "material_overrides.{key}: the model has no material '{key}' (its named materials: {list})"
                )));
            }
        }
        let instancing: Vec<Option<super::gltf_check::Instancing>> = (0..doc.nodes().len())
            .map(|i| super::gltf_check::gpu_instancing(doc.as_json(), i).map_err(|e| self.error(e)))
            .collect::<Result<_, _>>()?;
        let mut walk = Walk {
            import: self,
            doc: &doc,
            instancing: &instancing,
            buffers: &buffers,
            materials,
            images: Images { doc: &doc, buffers: &buffers, path, decoded: Vec::new() },
            surfaces: HashMap::new(),
            converted: HashMap::new(),
            duplicate_names: duplicate_material_names(&doc),
            meshes: Vec::new(),
            cameras: Vec::new(),
            not_drawn: Vec::new(),
        };
        for node in scene.nodes() {
            walk.node(node, self.transform, 0)?;
        }
        if walk.meshes.is_empty() {
            return Err(self.error("has no triangle meshes in its scene".into()));
        }
        let mut dropped = walk.not_drawn;
        let ignored: Vec<&str> = doc.extensions_used().filter(|e| !READ_EXTENSIONS.contains(e)).collect();
        if !ignored.is_empty() {
            dropped.push(format!("extensions {}", ignored.join(", ")));
        }
        dropped.dedup();
        let warning =
            (!dropped.is_empty()).then(|| format!("{}: not drawn: {}", self.path.display(), dropped.join("; ")));
        Ok(Imported { meshes: walk.meshes, warning, cameras: walk.cameras })
    }

    fn error(&self, message: String) -> SceneError {
        SceneError::Mesh { path: self.path.into(), message }
    }
}

/// The names of a model's materials in file order (`None` for an unnamed one): what
/// `material_overrides` keys can name (`ibl check` lists them).
pub fn material_names(path: &Path) -> Result<Vec<Option<String>>, SceneError> {
    let gltf = read_gltf(path)?;
    Ok(gltf.document.materials().map(|m| m.name().map(str::to_string)).collect())
}

/// What `camera.gltf` can name in a model: each camera's name, `#INDEX` for an unnamed one
/// (`ibl check` lists them).
pub fn camera_names(path: &Path) -> Result<Vec<String>, SceneError> {
    let gltf = read_gltf(path)?;
    Ok(gltf.document.cameras().map(|c| c.name().map_or_else(|| format!("#{}", c.index()), str::to_string)).collect())
}

/// The file read (bounded) and parsed, its GLB container checked first: the crate's own
/// validation is left for after our checks (`GltfImport::run`).
fn read_gltf(path: &Path) -> Result<gltf::Gltf, SceneError> {
    let error = |message: String| SceneError::Mesh { path: path.into(), message };
    let bytes = crate::files::read_regular(path, crate::limits::MAX_FILE_BYTES).map_err(|e| io_error(path, e))?;
    super::gltf_check::check_glb(&bytes).map_err(|e| error(format!("not a valid glTF 2.0 file: {e}")))?;
    gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|e| error(format!("not a valid glTF 2.0 file: {}", e.to_string().replace('\n', "; "))))
}

/// The file's buffers, read as [`super::gltf_check::check_document`] checked them (the same URI
/// resolution, the bounded reader; not the glTF crate's loader, which resolves `file://` URIs
/// to paths the check never saw): the GLB's binary chunk, `data:` URIs, files.
fn load_buffers(
    doc: &gltf::Document,
    path: &Path,
    mut blob: Option<Vec<u8>>,
) -> Result<Vec<gltf::buffer::Data>, String> {
    let base = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for b in doc.buffers() {
        let i = b.index();
        let what = match b.source() {
            gltf::buffer::Source::Uri(uri) if !uri.starts_with("data:") => format!("buffer {i} ('{uri}')"),
            _ => format!("buffer {i}"),
        };
        let mut bytes = match b.source() {
            gltf::buffer::Source::Bin => {
                blob.take().ok_or_else(|| format!("buffer {i}: the GLB has no binary chunk"))?
            }
            gltf::buffer::Source::Uri(uri) if uri.starts_with("data:") => {
                let b64 = uri
                    .split_once(";base64,")
                    .map(|(_, d)| d)
                    .ok_or_else(|| format!("buffer {i}: a data URI that is not base64"))?;
                base64::decode(b64).map_err(|_| format!("buffer {i}: bad base64 in its data URI"))?
            }
            gltf::buffer::Source::Uri(uri) => {
                let file = super::gltf_check::resolve_uri(base, uri).map_err(|e| format!("buffer {i}: {e}"))?;
                crate::files::read_regular(&file, crate::limits::MAX_FILE_BYTES).map_err(|e| {
                    format!("buffer {i}: cannot read {}: {}", file.display(), crate::error::one_line(&e.to_string()))
                })?
            }
        };
        if (bytes.len() as u64) < b.length() as u64 {
            return Err(format!("{what}: holds {} bytes, its byteLength says {}", bytes.len(), b.length()));
        }
        // the GLB chunk may be padded to 4 bytes past byteLength
        bytes.truncate(b.length());
        out.push(gltf::buffer::Data(bytes));
    }
    Ok(out)
}

/// The file's `extensionsUsed`.
pub(super) fn extensions_used(path: &Path) -> Result<Vec<String>, SceneError> {
    Ok(read_gltf(path)?.document.extensions_used().map(str::to_string).collect())
}

/// The import reads what `ext` says.
pub(super) fn reads_extension(ext: &str) -> bool {
    READ_EXTENSIONS.contains(&ext)
}

/// Extensions whose content the import reads.
const READ_EXTENSIONS: &[&str] = &[
    "EXT_mesh_gpu_instancing",
    "KHR_materials_emissive_strength",
    "KHR_materials_ior",
    "KHR_materials_unlit",
    "KHR_texture_transform",
    "KHR_mesh_quantization",
];

/// Required extensions we can safely ignore: they change how surfaces look, not where they are.
fn only_changes_appearance(ext: &str) -> bool {
    // (KHR_mesh_quantization is read: `read_floats`)
    ext.starts_with("KHR_materials_")
        || ext == "KHR_mesh_quantization"
        || ["KHR_texture_transform", "KHR_texture_basisu", "EXT_texture_webp", "KHR_lights_punctual"].contains(&ext)
}

fn duplicate_material_names(doc: &gltf::Document) -> Vec<String> {
    let mut count = HashMap::<&str, usize>::new();
    for m in doc.materials() {
        *count.entry(m.name().unwrap_or("")).or_default() += 1;
    }
    count.into_iter().filter(|&(_, n)| n > 1).map(|(name, _)| name.to_string()).collect()
}

struct Walk<'a> {
    import: &'a GltfImport<'a>,
    doc: &'a gltf::Document,
    /// Each node's `EXT_mesh_gpu_instancing` (checked), by node index.
    instancing: &'a [Option<super::gltf_check::Instancing>],
    buffers: &'a [gltf::buffer::Data],
    materials: &'a mut Vec<Material>,
    images: Images<'a>,
    /// glTF material index → its surface (textures, alpha, sidedness), made once.
    surfaces: HashMap<Option<usize>, Option<std::sync::Arc<SurfaceTextures>>>,
    /// glTF material index (None = the glTF default material) → index in `materials`.
    converted: HashMap<Option<usize>, usize>,
    /// glTF material names used more than once; ours get `#index` appended to stay unique.
    duplicate_names: Vec<String>,
    meshes: Vec<Mesh>,
    /// The cameras its nodes hold, world space, in walk order.
    cameras: Vec<GltfCamera>,
    /// What the walk met and does not draw, one phrase each.
    not_drawn: Vec<String>,
}

/// A camera of a glTF model, placed by its node (world space): what `camera.gltf` names.
#[derive(Debug, Clone, PartialEq)]
pub struct GltfCamera {
    /// Its `name`, or `#INDEX` (its index in the file's `cameras`) when it has none.
    pub name: String,
    /// The `[[objects]]` entry whose file holds it.
    pub object: usize,
    /// Eye, world space.
    pub position: Vec3,
    /// Unit view direction: the node's −Z.
    pub forward: Vec3,
    /// Unit up: the node's +Y.
    pub up: Vec3,
    /// `Some(ymag)` when orthographic (half the view's height), `None` perspective.
    pub ortho_half_height: Option<f32>,
    /// Perspective `yfov` in degrees.
    pub fov_y_deg: f32,
    /// Width over height, when the file states one (`aspectRatio`, or `xmag / ymag`).
    pub aspect: Option<f32>,
    /// Near plane distance.
    pub znear: f32,
    /// `None`: an infinite perspective projection (fitted to the scene).
    pub zfar: Option<f32>,
}

impl Walk<'_> {
    fn node(&mut self, node: gltf::Node, parent: Mat4, depth: usize) -> Result<(), SceneError> {
        if depth > MAX_NODE_DEPTH {
            return Err(self.import.error(format!("node hierarchy deeper than {MAX_NODE_DEPTH} (a cycle?)")));
        }
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if node.skin().is_some() {
            self.not_drawn.push("skins (drawn in their rest pose)".into());
        }
        if let Some(camera) = node.camera() {
            let c = self.camera(&camera, world)?;
            self.cameras.push(c);
        }
        if let Some(mesh) = node.mesh() {
            match self.instancing[node.index()] {
                // each instance's TRS applies before the node's own transform
                Some(g) => {
                    for local in self.instances(&g)? {
                        self.mesh(&mesh, world * local)?;
                    }
                }
                None => self.mesh(&mesh, world)?,
            }
        }
        for child in node.children() {
            self.node(child, world, depth + 1)?;
        }
        Ok(())
    }

    /// `camera` as its node at `world` places it, its projection checked.
    fn camera(&self, camera: &gltf::Camera, world: Mat4) -> Result<GltfCamera, SceneError> {
        let name = camera.name().map_or_else(|| format!("#{}", camera.index()), str::to_string);
        let bad = |what: &str| self.import.error(format!("camera '{name}': {what}"));
        let position = world.transform_point3(Vec3::ZERO);
        let (forward, up) = (world.transform_vector3(-Vec3::Z), world.transform_vector3(Vec3::Y));
        let (Some(forward), Some(up)) = (forward.try_normalize(), up.try_normalize()) else {
            return Err(bad("its node's transform is degenerate"));
        };
        if !position.is_finite() || up.cross(forward).length() < 1e-4 {
            return Err(bad("its node's transform is degenerate"));
        }
        let finite_pos = |x: f32| x.is_finite() && x > 0.0;
        // (orthographic half-height, yfov in degrees, aspect, znear, zfar)
        let (ortho_half_height, fov_y_deg, aspect, znear, zfar) = match camera.projection() {
            gltf::camera::Projection::Perspective(p) => {
                let fov_y_deg = p.yfov().to_degrees();
                if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
                    return Err(bad(&format!("yfov {} is outside (0, pi)", p.yfov())));
                }
                if !finite_pos(p.znear()) {
                    return Err(bad("a perspective znear must be positive and finite"));
                }
                if p.aspect_ratio().is_some_and(|a| !finite_pos(a)) {
                    return Err(bad("aspectRatio must be positive and finite"));
                }
                (None, fov_y_deg, p.aspect_ratio(), p.znear(), p.zfar())
            }
            gltf::camera::Projection::Orthographic(o) => {
                let (x, y) = (o.xmag().abs(), o.ymag().abs());
                if !finite_pos(x) || !finite_pos(y) {
                    return Err(bad("xmag and ymag must be non-zero and finite"));
                }
                (Some(y), 0.0, Some(x / y), o.znear(), Some(o.zfar()))
            }
        };
        let c = GltfCamera {
            name: name.clone(),
            object: self.import.object,
            position,
            forward,
            up,
            ortho_half_height,
            fov_y_deg,
            aspect,
            znear,
            zfar,
        };
        if !(c.znear.is_finite() && c.znear >= 0.0) || c.zfar.is_some_and(|f| !(f.is_finite() && f > c.znear)) {
            return Err(bad("znear must be finite and non-negative, zfar finite and beyond it"));
        }
        Ok(c)
    }

    /// The instance transforms T·R·S of an `EXT_mesh_gpu_instancing` node.
    fn instances(&self, g: &super::gltf_check::Instancing) -> Result<Vec<Mat4>, SceneError> {
        let buffers = self.buffers;
        let read = |a: Option<usize>, what: &str| -> Result<Option<Vec<[f32; 4]>>, SceneError> {
            let Some(a) = a else { return Ok(None) };
            let accessor = self.doc.accessors().nth(a).expect("checked by gpu_instancing");
            let data = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.0.as_slice());
            let values: Option<Vec<[f32; 4]>> = if what == "ROTATION" {
                gltf::accessor::Iter::<[f32; 4]>::new(accessor, data).map(|it| it.collect())
            } else {
                gltf::accessor::Iter::<[f32; 3]>::new(accessor, data)
                    .map(|it| it.map(|v| [v[0], v[1], v[2], 0.0]).collect())
            };
            let values = values.ok_or_else(|| {
                self.import.error(format!("EXT_mesh_gpu_instancing: {what} accessor {a} cannot be read"))
            })?;
            if values.iter().flatten().any(|x| !x.is_finite()) {
                return Err(self.import.error(format!("EXT_mesh_gpu_instancing: non-finite {what}")));
            }
            Ok(Some(values))
        };
        let (t, r, s) = (read(g.translation, "TRANSLATION")?, read(g.rotation, "ROTATION")?, read(g.scale, "SCALE")?);
        Ok((0..g.count as usize)
            .map(|i| {
                let t = t.as_ref().map_or(Vec3::ZERO, |t| Vec3::new(t[i][0], t[i][1], t[i][2]));
                // a zero quaternion has no rotation to normalise: taken as none
                let r = r.as_ref().map_or(Quat::IDENTITY, |r| {
                    let q = Quat::from_array(r[i]);
                    if q.length() > 1e-6 {
                        q.normalize()
                    } else {
                        Quat::IDENTITY
                    }
                });
                let s = s.as_ref().map_or(Vec3::ONE, |s| Vec3::new(s[i][0], s[i][1], s[i][2]));
                Mat4::from_scale_rotation_translation(s, r, t)
            })
            .collect())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, world: Mat4) -> Result<(), SceneError> {
        let name = mesh.name().map_or_else(|| format!("#{}", mesh.index()), str::to_string);
        let linear = Mat3::from_mat4(world);
        let det = linear.determinant();
        if det == 0.0 || !det.is_finite() {
            return Ok(()); // scaled to nothing (a common way to hide a node): nothing to draw
        }
        // Normals transform by the inverse transpose; a mirroring transform (det < 0) turns
        // counter-clockwise triangles clockwise, so we swap two indices to restore the winding.
        let normal_matrix = linear.inverse().transpose();
        let mirrored = det < 0.0;

        let buffers = self.buffers;
        let mut triangle_primitives = 0;
        let mut kept = 0;
        for prim in mesh.primitives() {
            if !matches!(prim.mode(), Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
                self.not_drawn.push("points and lines".into());
                continue;
            }
            if prim.morph_targets().next().is_some() {
                self.not_drawn.push("morph targets (drawn in the rest pose)".into());
            }
            triangle_primitives += 1;
            let fail = |what: &str| self.import.error(format!("mesh '{name}': {what}"));
            check_accessors(&prim).map_err(|e| fail(&e))?;
            let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));

            let attribute = |s: gltf::Semantic| prim.get(&s);
            let local: Vec<Vec3> = attribute(gltf::Semantic::Positions)
                .and_then(|a| read_floats::<3>(&a, buffers))
                .ok_or_else(|| fail("no POSITION data"))?
                .into_iter()
                .map(Vec3::from)
                .collect();
            if local.iter().any(|p| !p.is_finite()) {
                return Err(fail("non-finite (NaN or infinite) vertex position"));
            }
            let positions: Vec<Vec3> = local.iter().map(|&p| world.transform_point3(p)).collect();
            let corners: Vec<u32> = match reader.read_indices() {
                Some(indices) => indices.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let corners = triangle_list(prim.mode(), &corners);
            let indices = valid_triangles(&positions, &corners, mirrored);
            if indices.is_empty() {
                continue;
            }
            let mut normals = area_weighted_normals(&positions, &indices);
            if let Some(file_normals) = attribute(gltf::Semantic::Normals).and_then(|a| read_floats::<3>(&a, buffers)) {
                // Keep the file's normals where they are usable, the generated ones elsewhere.
                for (n, file_n) in normals.iter_mut().zip(file_normals) {
                    *n = (normal_matrix * Vec3::from(file_n)).try_normalize().unwrap_or(*n);
                }
            }
            let gltf_material = prim.material();
            let material = self.material(&gltf_material);
            let mut mesh = Mesh::new(positions, normals, indices, material, self.import.object);
            for set in 0..2 {
                if let Some(uv) = attribute(gltf::Semantic::TexCoords(set)).and_then(|a| read_floats::<2>(&a, buffers))
                {
                    mesh.uvs[set as usize] = uv.into_iter().map(Vec2::from).collect();
                }
            }
            if let Some(colors) = reader.read_colors(0) {
                mesh.colors = colors.into_rgba_f32().map(Vec4::from).collect();
            }
            if let Some(tangents) = attribute(gltf::Semantic::Tangents).and_then(|a| read_floats::<4>(&a, buffers)) {
                // xyz turn with the model (a tangent is a direction on the surface); a mirroring
                // transform flips the bitangent's handedness
                let sign = if mirrored { -1.0 } else { 1.0 };
                mesh.tangents = tangents
                    .into_iter()
                    .map(|t| (linear * Vec3::new(t[0], t[1], t[2])).normalize_or_zero().extend(t[3].signum() * sign))
                    .collect();
            }
            let sets = mesh.uvs.iter().filter(|uv| uv.len() == mesh.positions.len()).count() as u32;
            mesh.uvs.iter_mut().filter(|uv| uv.len() != mesh.positions.len()).for_each(Vec::clear);
            if mesh.colors.len() != mesh.positions.len() {
                mesh.colors.clear();
            }
            if mesh.tangents.len() != mesh.positions.len() || mesh.tangents.iter().any(|t| t.truncate() == Vec3::ZERO) {
                mesh.tangents.clear();
            }
            let surface = self.surface(&gltf_material).map_err(|e| fail(&e))?;
            if let Some(s) = &surface {
                check_sets(s, sets, &material_label(&gltf_material)).map_err(|e| fail(&e))?;
                if s.slots[Slot::Normal as usize].is_some() && mesh.tangents.is_empty() {
                    mesh.tangents = super::tangents::mikktspace(
                        &mesh,
                        s.slots[Slot::Normal as usize].as_ref().map_or(0, |t| t.tex_coord),
                    );
                    mesh.tangents_generated = true;
                }
            }
            mesh.surface = surface;
            self.meshes.push(mesh);
            kept += 1;
        }
        if triangle_primitives > 0 && kept == 0 {
            return Err(self.import.error(format!("mesh '{name}' has no valid triangles")));
        }
        Ok(())
    }

    /// The surface of a glTF material (its textures decoded on first use), once per material.
    fn surface(&mut self, m: &gltf::Material) -> Result<Option<std::sync::Arc<SurfaceTextures>>, String> {
        if let Some(s) = self.surfaces.get(&m.index()) {
            return Ok(s.clone());
        }
        let s = surface(m, &mut self.images)?.map(std::sync::Arc::new);
        self.surfaces.insert(m.index(), s.clone());
        Ok(s)
    }

    /// Scene material index for a glTF material: the object's override, a per-name override,
    /// or the glTF material converted (once per object).
    fn material(&mut self, m: &gltf::Material) -> usize {
        if let Some(index) = self.import.material_override {
            return index;
        }
        if let Some(&index) = m.name().and_then(|n| self.import.material_overrides.get(n)) {
            return index;
        }
        if let Some(&index) = self.converted.get(&m.index()) {
            return index;
        }
        let label = match (m.name(), m.index()) {
            (Some(name), Some(i)) if self.duplicate_names.iter().any(|d| d == name) => {
                format!("{name}#{i}")
            }
            (Some(name), _) => name.to_string(),
            (None, Some(i)) => i.to_string(),
            (None, None) => "default".to_string(),
        };
        self.materials.push(convert_material(m, format!("{}/{label}", self.import.name_prefix)));
        self.converted.insert(m.index(), self.materials.len() - 1);
        self.materials.len() - 1
    }
}

/// An accessor's elements as floats, whatever its component type: glTF 2.0's float, or
/// KHR_mesh_quantization's 8- and 16-bit integers, normalized (signed: max(c / (2^(b−1) − 1), −1);
/// unsigned: c / (2^b − 1)) or not (the integer's value). `None` when it cannot be read.
fn read_floats<const N: usize>(a: &gltf::Accessor, buffers: &[gltf::buffer::Data]) -> Option<Vec<[f32; N]>>
where
    [f32; N]: gltf::accessor::Item,
    [i8; N]: gltf::accessor::Item,
    [u8; N]: gltf::accessor::Item,
    [i16; N]: gltf::accessor::Item,
    [u16; N]: gltf::accessor::Item,
{
    use gltf::accessor::Iter;
    let data = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.0.as_slice());
    let norm = a.normalized();
    fn map<T: Copy, const N: usize>(it: impl Iterator<Item = [T; N]>, f: impl Fn(T) -> f32) -> Vec<[f32; N]> {
        it.map(|v| v.map(&f)).collect()
    }
    Some(match a.data_type() {
        DataType::F32 => Iter::<[f32; N]>::new(a.clone(), data)?.collect(),
        DataType::I8 => {
            map(Iter::<[i8; N]>::new(a.clone(), data)?, |c| if norm { (c as f32 / 127.0).max(-1.0) } else { c as f32 })
        }
        DataType::U8 => map(Iter::<[u8; N]>::new(a.clone(), data)?, |c| if norm { c as f32 / 255.0 } else { c as f32 }),
        DataType::I16 => {
            map(
                Iter::<[i16; N]>::new(a.clone(), data)?,
                |c| if norm { (c as f32 / 32767.0).max(-1.0) } else { c as f32 },
            )
        }
        DataType::U16 => {
            map(Iter::<[u16; N]>::new(a.clone(), data)?, |c| if norm { c as f32 / 65535.0 } else { c as f32 })
        }
        DataType::U32 => return None,
    })
}

/// The gltf crate's readers assume the formats the spec prescribes (it only debug-asserts
/// them) and a non-zero count; check so that a malformed file is an error, not a panic.
fn check_accessors(prim: &gltf::Primitive) -> Result<(), String> {
    // `types`: float; `normalized`: integer types read as normalized fractions
    let check_with =
        |a: gltf::Accessor, what: &str, dims: &[Dimensions], types: &[DataType], normalized: &[DataType]| {
            let t = a.data_type();
            let format_ok = dims.contains(&a.dimensions())
                && ((types.contains(&t) && !a.normalized()) || (normalized.contains(&t) && a.normalized()));
            let count_ok = a.count() > 0 && a.sparse().is_none_or(|s| s.count() > 0);
            let stride_ok = a.view().and_then(|v| v.stride()).is_none_or(|s| s >= a.size());
            if format_ok && count_ok && stride_ok {
                Ok(())
            } else {
                Err(format!("{what} accessor {} has an unsupported format or layout", a.index()))
            }
        };
    let check =
        |a: gltf::Accessor, what: &str, dims: Dimensions, types: &[DataType]| check_with(a, what, &[dims], types, &[]);
    // KHR_mesh_quantization: positions and texture coordinates in 8- or 16-bit integers,
    // normalized or not; normals and tangents in normalized signed ones
    let ints = [DataType::F32, DataType::I8, DataType::U8, DataType::I16, DataType::U16];
    let snorm = [DataType::I8, DataType::I16];
    let unorm = [DataType::U8, DataType::U16];
    for set in 0..2 {
        if let Some(uv) = prim.get(&gltf::Semantic::TexCoords(set)) {
            check_with(uv, &format!("TEXCOORD_{set}"), &[Dimensions::Vec2], &ints, &ints[1..])?;
        }
    }
    if let Some(t) = prim.get(&gltf::Semantic::Tangents) {
        check_with(t, "TANGENT", &[Dimensions::Vec4], &[DataType::F32], &snorm)?;
    }
    if let Some(c) = prim.get(&gltf::Semantic::Colors(0)) {
        check_with(c, "COLOR_0", &[Dimensions::Vec3, Dimensions::Vec4], &[DataType::F32], &unorm)?;
    }
    let position = prim.get(&gltf::Semantic::Positions).ok_or("no POSITION attribute")?;
    check_with(position, "POSITION", &[Dimensions::Vec3], &ints, &ints[1..])?;
    if let Some(normal) = prim.get(&gltf::Semantic::Normals) {
        check_with(normal, "NORMAL", &[Dimensions::Vec3], &[DataType::F32], &snorm)?;
    }
    if let Some(indices) = prim.indices() {
        check(indices, "index", Dimensions::Scalar, &[DataType::U8, DataType::U16, DataType::U32])?;
    }
    Ok(())
}

/// A primitive's corners as a triangle list (glTF 2.0 §3.7.2.1): a strip's triangle i is
/// (i, i+1+i%2, i+2−i%2), which keeps every triangle's winding; a fan's is (i+1, i+2, 0).
fn triangle_list(mode: Mode, corners: &[u32]) -> Vec<u32> {
    let n = corners.len();
    match mode {
        Mode::TriangleStrip if n >= 3 => {
            (0..n - 2).flat_map(|i| [corners[i], corners[i + 1 + i % 2], corners[i + 2 - i % 2]]).collect()
        }
        Mode::TriangleFan if n >= 3 => (0..n - 2).flat_map(|i| [corners[i + 1], corners[i + 2], corners[0]]).collect(),
        Mode::TriangleStrip | Mode::TriangleFan => Vec::new(),
        _ => corners.to_vec(),
    }
}

/// The triangles of `corners` whose indices are in range and whose area is not (numerically)
/// zero, wound counter-clockwise after the transform.
fn valid_triangles(positions: &[Vec3], corners: &[u32], mirrored: bool) -> Vec<u32> {
    let mut out = Vec::with_capacity(corners.len());
    for t in corners.chunks_exact(3) {
        let [a, b, c] = if mirrored { [t[0], t[2], t[1]] } else { [t[0], t[1], t[2]] };
        let (Some(&pa), Some(&pb), Some(&pc)) =
            (positions.get(a as usize), positions.get(b as usize), positions.get(c as usize))
        else {
            continue;
        };
        let (e1, e2) = (pb - pa, pc - pa);
        // |e1 × e2| = |e1||e2| sin(angle): relative, so it also drops collinear slivers.
        if e1.cross(e2).length() > 1e-6 * e1.length() * e2.length() {
            out.extend([a, b, c]);
        }
    }
    out
}

/// Vertex normals as the area-weighted mean of the adjacent faces (flat for unshared vertices).
fn area_weighted_normals(positions: &[Vec3], indices: &[u32]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for t in indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let face = (positions[b] - positions[a]).cross(positions[c] - positions[a]); // length = 2·area
        for i in [a, b, c] {
            normals[i] += face;
        }
    }
    // Vertices no triangle uses keep an arbitrary unit normal.
    normals.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect()
}

#[cfg(test)]
mod tests {
    use std::path::PathBuf;

    use super::super::mesh::checks::*;
    use super::*;
    use crate::scene::{build_meshes, parse_scene, LightingModel, Scene, ShadingMode};

    fn model(name: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models").join(name)
    }

    /// A scene with one glTF object; `extra` goes into its `[[objects]]` table.
    fn scene_with(path: &Path, extra: &str) -> Scene {
        let text = format!(
            "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n\
             [[materials]]\nname = \"grey\"\n\
             [[objects]]\nshape = \"gltf\"\npath = {path:?}\n{extra}\n"
        );
        parse_scene(&text, Path::new("test.toml")).unwrap()
    }

    fn bounds(meshes: &[Mesh]) -> (Vec3, Vec3) {
        let all = meshes.iter().flat_map(|m| m.indices.iter().map(|&i| m.positions[i as usize]));
        all.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)))
    }

    /// MeshPrimitiveModes: the same hexagon as a triangle list, a strip and a fan (glTF 2.0
    /// §3.7.2.1) — three meshes of the same area, every triangle facing +Z (a strip whose odd
    /// triangles kept their index order would face −Z) — and its points and lines, not drawn,
    /// named in the file's one warning line.
    #[test]
    fn strips_and_fans_are_triangles_and_points_and_lines_are_reported() {
        let mut scene = scene_with(&model("MeshPrimitiveModes/MeshPrimitiveModes.gltf"), "");
        let (meshes, warnings) = crate::scene::build_meshes_reporting(&mut scene).unwrap();
        let counts: Vec<usize> = meshes.iter().map(|m| m.indices.len() / 3).collect();
        assert_eq!(counts, [6, 4, 6], "list, strip, fan");
        for m in &meshes {
            well_formed(m);
            assert!((area(m) - area(&meshes[0])).abs() < 1e-5, "{} vs {}", area(m), area(&meshes[0]));
            for t in m.indices.chunks_exact(3) {
                let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.positions[i as usize]);
                assert!((b - a).cross(c - a).z > 0.0, "a triangle faces away");
            }
        }
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("MeshPrimitiveModes.gltf: not drawn: points and lines"), "{warnings:?}");
    }

    /// SimpleInstancing: one box node with EXT_mesh_gpu_instancing draws its 125 instances, each
    /// at the accessor's translation (5 × 5 × 5 distinct centres), the extension not reported.
    #[test]
    fn gpu_instancing_draws_every_instance() {
        let mut scene = scene_with(&model("SimpleInstancing.glb"), "");
        let (meshes, warnings) = crate::scene::build_meshes_reporting(&mut scene).unwrap();
        assert_eq!(meshes.len(), 125);
        let mut centres: Vec<[i64; 3]> = meshes
            .iter()
            .map(|m| {
                let c = m.positions.iter().copied().sum::<Vec3>() / m.positions.len() as f32;
                (c * 1000.0).round().as_i64vec3().to_array()
            })
            .collect();
        centres.sort_unstable();
        centres.dedup();
        assert_eq!(centres.len(), 125, "every instance in its own place");
        assert!(warnings.iter().all(|w| !w.contains("EXT_mesh_gpu_instancing")), "{warnings:?}");
    }

    /// A missing buffer file is named; a `material_overrides` key that names no material of
    /// the model is refused, naming the key and listing the model's material names.
    #[test]
    fn a_missing_buffer_and_a_misspelt_override_are_named() {
        let dir = std::env::temp_dir().join(format!("ibl-gltf-missing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let gltf = dir.join("m.gltf");
        std::fs::copy(model("MeshPrimitiveModes/MeshPrimitiveModes.gltf"), &gltf).unwrap();
        let e = build_meshes(&mut scene_with(&gltf, "")).unwrap_err().to_string();
        assert!(e.contains("m.gltf: ") && e.contains("'buffer.bin' not found"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();

        let mut scene =
            scene_with(&model("MetalRoughSpheresNoTextures.glb"), "material_overrides = { Nope = \"grey\" }");
        let e = build_meshes(&mut scene).unwrap_err().to_string();
        assert!(
            e.contains("MetalRoughSpheresNoTextures.glb: material_overrides.Nope: the model has no material 'Nope'"),
            "{e}"
        );
    }

    #[test]
    fn box_has_12_triangles_in_a_unit_cube() {
        let mut scene = scene_with(&model("Box.glb"), "");
        let meshes = build_meshes(&mut scene).unwrap();
        assert_eq!(meshes.len(), 1);
        let m = &meshes[0];
        assert_eq!((m.positions.len(), m.indices.len() / 3), (24, 12));
        well_formed(m);
        let (lo, hi) = bounds(&meshes);
        assert!((lo + Vec3::splat(0.5)).abs().max_element() < 1e-5, "{lo}");
        assert!((hi - Vec3::splat(0.5)).abs().max_element() < 1e-5, "{hi}");
        assert!((area(m) - 6.0).abs() < 1e-4);
        // Closed and convex: every face normal points away from the centre.
        for [a, b, c] in triangles(m) {
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0, "inward-facing triangle");
        }
        // The file's one material ("Red") was converted and appended.
        assert_eq!(scene.materials.len(), 2);
        assert_eq!(m.material, 1);
        let red = &scene.materials[1];
        assert_eq!(red.name, "Box/Red");
        assert!(red.base_color.x > 0.5 && red.base_color.y < 0.1, "{:?}", red.base_color);
        assert_eq!((red.lighting, red.shading), (LightingModel::Pbr, ShadingMode::Phong));
    }

    #[test]
    fn object_transform_and_overrides_apply() {
        let extra = "name = \"crate\"\ntranslation = [10, 0, 0]\nrotation_deg = [0, 0, 90]\nscale = [2, 1, 1]";
        let mut scene = scene_with(&model("Box.glb"), extra);
        let meshes = build_meshes(&mut scene).unwrap();
        // Scale x by 2 ([-1, 1]), rotate +90° about Z (x → y), then move by +10 x.
        let (lo, hi) = bounds(&meshes);
        assert!((lo - Vec3::new(9.5, -1.0, -0.5)).abs().max_element() < 1e-5, "{lo}");
        assert!((hi - Vec3::new(10.5, 1.0, 0.5)).abs().max_element() < 1e-5, "{hi}");
        assert_eq!(scene.materials[1].name, "crate/Red");
        well_formed(&meshes[0]);

        let mut scene = scene_with(&model("Box.glb"), "material_overrides = { Red = \"grey\" }");
        assert_eq!(build_meshes(&mut scene).unwrap()[0].material, 0);
        assert_eq!(scene.materials.len(), 1, "nothing appended");
        let mut scene = scene_with(&model("Box.glb"), "material = \"grey\"");
        assert_eq!(build_meshes(&mut scene).unwrap()[0].material, 0);
    }

    #[test]
    fn mirroring_scale_keeps_faces_outward() {
        let mut scene = scene_with(&model("Box.glb"), "scale = [-1, 1, 1]");
        let meshes = build_meshes(&mut scene).unwrap();
        well_formed(&meshes[0]);
        for [a, b, c] in triangles(&meshes[0]) {
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0, "inward-facing triangle");
        }
    }

    #[test]
    fn metal_rough_spheres_materials() {
        let mut scene = scene_with(&model("MetalRoughSpheresNoTextures.glb"), "");
        let meshes = build_meshes(&mut scene).unwrap();
        let imported = &scene.materials[1..];
        // 98 file materials, plus the glTF default for the primitives that name none.
        let from_file = imported.iter().filter(|m| !m.name.ends_with("/default")).count();
        assert_eq!((from_file, imported.len()), (98, 99));
        assert!(imported.iter().all(|m| m.name.starts_with("MetalRoughSpheresNoTextures/")));
        assert!(meshes.iter().all(|m| m.material >= 1 && m.material < scene.materials.len()));
        assert!(imported.iter().all(|m| m.pbr()));
        // Both ends of the metallic range are present, and both ends of the roughness range.
        assert!(imported.iter().any(|m| m.metallic == 1.0));
        assert!(imported.iter().any(|m| m.metallic == 0.0));
        assert!(imported.iter().any(|m| m.roughness == 0.0));
        assert!(imported.iter().any(|m| m.roughness == 1.0));
        meshes.iter().for_each(well_formed);
    }

    #[test]
    fn suzanne_loads_despite_required_extensions() {
        let mut scene = scene_with(&model("IridescenceSuzanne.glb"), "");
        let meshes = build_meshes(&mut scene).unwrap();
        assert_eq!(meshes.len(), 3);
        assert!(meshes.iter().all(|m| m.indices.len() > 300));
        // Three materials all called "Material" stay distinguishable.
        let names: Vec<&str> = scene.materials[1..].iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names.len(), 3);
        assert!(names.iter().all(|n| n.starts_with("IridescenceSuzanne/Material#")), "{names:?}");
    }

    #[test]
    fn conversion_follows_the_formulas() {
        let json = r#"{"asset":{"version":"2.0"},"extensionsUsed":["KHR_materials_emissive_strength",
            "KHR_materials_ior"],"materials":[{"name":"m","pbrMetallicRoughness":
            {"baseColorFactor":[0.5,0.25,1.0,1.0],"metallicFactor":0.5,"roughnessFactor":0.75},
            "emissiveFactor":[1.0,0.5,0.0],"extensions":{"KHR_materials_emissive_strength":
            {"emissiveStrength":4.0},"KHR_materials_ior":{"ior":2.0}}}]}"#;
        let doc = gltf::Gltf::from_slice(json.as_bytes()).unwrap();
        let m = convert_material(&doc.materials().next().unwrap(), "x".into());
        assert_eq!(m.lighting, LightingModel::Pbr);
        assert_eq!((m.base_color, m.metallic, m.roughness), (Vec3::new(0.5, 0.25, 1.0), 0.5, 0.75));
        assert_eq!(m.emissive, Vec3::new(4.0, 2.0, 0.0));
        assert!((m.dielectric_f0() - 1.0 / 9.0).abs() < 1e-6, "(2 − 1)²/(2 + 1)²");
        // the Phong family's view of it (what the local-light bake reads)
        let p = m.phong_equivalent();
        assert_eq!((p.diffuse, p.reflectivity, p.reflection_tint), (Vec3::new(0.25, 0.125, 0.5), 0.5, m.base_color));
    }

    fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("ibl-scene-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    fn import_error(path: &Path) -> String {
        let mut scene = scene_with(path, "");
        let e = build_meshes(&mut scene).expect_err("should fail").to_string();
        assert!(!e.contains('\n'), "not one line: {e}");
        assert!(e.starts_with(&path.display().to_string()), "does not name the file: {e}");
        e
    }

    /// Writes `<stem>.gltf` and `<stem>.bin`: one mesh 'Foo' drawing `positions` with `indices`.
    fn write_gltf(stem: &str, positions: &[f32], indices: &[u16]) -> PathBuf {
        let mut bytes: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
        let index_offset = bytes.len();
        bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
        temp_file(&format!("{stem}.bin"), &bytes);
        let count = positions.len() / 3;
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
            "meshes":[{{"name":"Foo","primitives":[{{"attributes":{{"POSITION":0}},"indices":1}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[1,1,1]}},
                         {{"bufferView":1,"componentType":5123,"count":{},"type":"SCALAR"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{index_offset}}},
                           {{"buffer":0,"byteOffset":{index_offset},"byteLength":{}}}],
            "buffers":[{{"byteLength":{},"uri":"{stem}.bin"}}]}}"#,
            indices.len(),
            indices.len() * 2,
            bytes.len()
        );
        temp_file(&format!("{stem}.gltf"), json.as_bytes())
    }

    #[test]
    fn garbage_and_degenerate_files_are_errors() {
        let e = import_error(&temp_file("garbage.glb", b"glTF\x02\0\0\0\xff\xff\0\0not really a model"));
        assert!(e.contains("garbage.glb: not a valid glTF 2.0 file: "), "{e}");
        import_error(&temp_file("noise.glb", &(0..=255u8).cycle().take(4096).collect::<Vec<_>>()));
        import_error(&temp_file("empty.gltf", b""));

        // All triangles degenerate or out of range → the mesh is named.
        let unit = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        let e = import_error(&write_gltf("degenerate", &unit, &[0, 0, 1, 0, 1, 7, 1, 2, 2]));
        assert!(e.ends_with("degenerate.gltf: mesh 'Foo' has no valid triangles"), "{e}");

        let e = import_error(&write_gltf("nan", &[0.0, 0.0, 0.0, 1.0, f32::NAN, 0.0, 0.0, 1.0, 0.0], &[0, 1, 2]));
        assert!(e.contains("nan.gltf: mesh 'Foo': non-finite"), "{e}");

        let missing = import_error(&model("NoSuchModel.glb"));
        assert!(missing.ends_with("NoSuchModel.glb: no such file"), "{missing}");
    }

    #[test]
    fn degenerate_triangles_are_dropped_not_fatal() {
        let unit = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
        // One good triangle, one with a repeated index, one out of range; no NORMAL attribute.
        let mut scene = scene_with(&write_gltf("partly", &unit, &[0, 1, 2, 0, 0, 1, 0, 1, 9]), "");
        let meshes = build_meshes(&mut scene).unwrap();
        assert_eq!(meshes[0].indices, vec![0, 1, 2]);
        // Generated normals: the triangle is counter-clockwise seen from +Z.
        assert!(meshes[0].normals.iter().all(|&n| (n - Vec3::Z).length() < 1e-6));
        assert_eq!(scene.materials.last().unwrap().name, "partly/default");
    }

    /// Writes `<stem>.gltf` and `<stem>.bin` with a NORMAL attribute too.
    fn write_gltf_with_normals(stem: &str, positions: &[f32], normals: &[f32], indices: &[u16]) -> PathBuf {
        let mut bytes: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
        let normal_offset = bytes.len();
        bytes.extend(normals.iter().flat_map(|f| f.to_le_bytes()));
        let index_offset = bytes.len();
        bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
        temp_file(&format!("{stem}.bin"), &bytes);
        let count = positions.len() / 3;
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0]}}],"nodes":[{{"mesh":0}}],
            "meshes":[{{"name":"Foo","primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2}}]}}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[2,1,0]}},
                         {{"bufferView":1,"componentType":5126,"count":{count},"type":"VEC3"}},
                         {{"bufferView":2,"componentType":5123,"count":{},"type":"SCALAR"}}],
            "bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{normal_offset}}},
                           {{"buffer":0,"byteOffset":{normal_offset},"byteLength":{}}},
                           {{"buffer":0,"byteOffset":{index_offset},"byteLength":{}}}],
            "buffers":[{{"byteLength":{},"uri":"{stem}.bin"}}]}}"#,
            indices.len(),
            index_offset - normal_offset,
            indices.len() * 2,
            bytes.len()
        );
        temp_file(&format!("{stem}.gltf"), json.as_bytes())
    }

    /// docs/stability.md §6: zero and non-unit normals in a model, and a zero-area (collinear)
    /// triangle: every normal the renderer gets is finite and unit length — the file's where it
    /// is usable (normalised), the generated one where it is zero.
    #[test]
    fn zero_and_non_unit_normals_and_zero_area_triangles_give_unit_normals() {
        // a good triangle (0, 1, 2) and a collinear one (0, 1, 3) sharing two vertices
        let positions = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 2.0, 0.0, 0.0];
        let normals = [0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 1e-30, 0.0, 0.0, 0.0];
        let mut scene = scene_with(&write_gltf_with_normals("normals", &positions, &normals, &[0, 1, 2, 0, 1, 3]), "");
        let meshes = build_meshes(&mut scene).unwrap();
        for (i, n) in meshes[0].normals.iter().enumerate() {
            assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-5, "normal {i}: {n}");
        }
        // vertex 0: zero in the file -> generated from the good triangle (+Z)
        assert!((meshes[0].normals[0] - Vec3::Z).length() < 1e-6, "{}", meshes[0].normals[0]);
        // vertex 1: (0, 0, 5) -> normalised
        assert!((meshes[0].normals[1] - Vec3::Z).length() < 1e-6);
        // vertex 3: zero in the file and only on the zero-area triangle -> any unit normal
        assert!(meshes[0].normals[3].is_normalized());
    }
}
