//! What the gltf crate assumes and does not check, checked before it walks a file: the GLB
//! container's lengths (it subtracts before it compares), every index a primitive, node, scene,
//! accessor and buffer view holds (its walkers `unwrap` them), accessor extents (a count of 2⁶³
//! overflows its arithmetic), buffer files (a `uri` of `/dev/zero` is read forever) and the
//! triangles the node graph instances (a hierarchy that lists each child twice doubles them a
//! level). Each problem is one line for [`super::SceneError::Mesh`].

use crate::limits;
use gltf::json::{self, validation::Checked};
use std::path::Path;

/// The GLB header and chunk lengths, if `bytes` is a GLB (a JSON file passes).
pub fn check_glb(bytes: &[u8]) -> Result<(), String> {
    if !bytes.starts_with(b"glTF") {
        return Ok(());
    }
    let word = |o: usize| bytes.get(o..o + 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as u64);
    let (Some(version), Some(length)) = (word(4), word(8)) else {
        return Err(format!("GLB header truncated ({} bytes, 12 expected)", bytes.len()));
    };
    if version != 2 {
        return Err(format!("GLB version {version}, expected 2"));
    }
    if length < 20 || length > bytes.len() as u64 {
        return Err(format!("GLB header gives {length} bytes, the file has {}", bytes.len()));
    }
    let mut at = 12u64;
    while at < length {
        let (Some(chunk), Some(_kind)) = (word(at as usize), word(at as usize + 4)) else {
            return Err(format!("GLB chunk header at byte {at} truncated"));
        };
        if chunk > length - at - 8 {
            return Err(format!("GLB chunk at byte {at} of {chunk} bytes runs past the end ({length})"));
        }
        at += 8 + chunk;
    }
    Ok(())
}

fn index<T>(i: json::Index<T>, len: usize, what: &str, of: &str) -> Result<usize, String> {
    let v = i.value();
    if v < len {
        Ok(v)
    } else {
        Err(format!("{of} refers to {what} {v}, and there are {len}"))
    }
}

/// A node's `EXT_mesh_gpu_instancing`: the accessors of its TRANSLATION, ROTATION and SCALE
/// (f32 VEC3, VEC4, VEC3) and the instance count they share.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Instancing {
    /// Instances of the node's mesh.
    pub count: u64,
    /// Accessor of the per-instance translations.
    pub translation: Option<usize>,
    /// Accessor of the per-instance rotations (unit quaternions x, y, z, w).
    pub rotation: Option<usize>,
    /// Accessor of the per-instance scales.
    pub scale: Option<usize>,
}

/// Node `i`'s instancing, its accessors checked (index, type, one count), if it has any.
pub fn gpu_instancing(root: &json::Root, i: usize) -> Result<Option<Instancing>, String> {
    let Some(ext) = root.nodes[i].extensions.as_ref().and_then(|e| e.others.get("EXT_mesh_gpu_instancing")) else {
        return Ok(None);
    };
    let of = format!("node {i} EXT_mesh_gpu_instancing");
    let attributes = ext.get("attributes").and_then(|a| a.as_object()).ok_or(format!("{of}: no attributes"))?;
    let mut out = Instancing::default();
    let mut count = None;
    for (name, dims) in [
        ("TRANSLATION", json::accessor::Type::Vec3),
        ("ROTATION", json::accessor::Type::Vec4),
        ("SCALE", json::accessor::Type::Vec3),
    ] {
        let Some(v) = attributes.get(name) else { continue };
        let a = v
            .as_u64()
            .filter(|&a| (a as usize) < root.accessors.len())
            .ok_or(format!("{of}: {name} refers to accessor {v}, and there are {}", root.accessors.len()))?
            as usize;
        let acc = &root.accessors[a];
        let f32_of = matches!(
            acc.component_type,
            Checked::Valid(json::accessor::GenericComponentType(json::accessor::ComponentType::F32))
        ) && acc.type_ == Checked::Valid(dims)
            && !acc.normalized;
        if !f32_of {
            return Err(format!("{of}: {name} accessor {a} is not float {dims:?} (quantised instances are not read)"));
        }
        if count.is_some_and(|c| c != acc.count.0) {
            return Err(format!("{of}: its attributes have different counts"));
        }
        count = Some(acc.count.0);
        match name {
            "TRANSLATION" => out.translation = Some(a),
            "ROTATION" => out.rotation = Some(a),
            _ => out.scale = Some(a),
        }
    }
    out.count = count.ok_or(format!("{of}: none of TRANSLATION, ROTATION, SCALE"))?;
    Ok(Some(out))
}

fn element_bytes(a: &json::Accessor) -> Option<u64> {
    match (&a.component_type, &a.type_) {
        (Checked::Valid(c), Checked::Valid(t)) => Some((c.0.size() * t.multiplicity()) as u64),
        _ => None,
    }
}

/// The file a buffer or image `uri` (not a `data:` one) names, resolved as the import reads it,
/// so that what is checked is what is read: percent-escapes decoded, relative to the glTF's
/// folder, a `file://` URI taken as its absolute path; any other scheme (http, …) is refused.
pub fn resolve_uri(base: &Path, uri: &str) -> Result<std::path::PathBuf, String> {
    let decoded = percent_decode(uri).ok_or_else(|| format!("'{uri}' has a bad percent-escape"))?;
    if let Some(rest) = decoded.strip_prefix("file://") {
        // file:///abs/path, or file://localhost/abs/path
        let rest = rest.strip_prefix("localhost").unwrap_or(rest);
        return Ok(std::path::PathBuf::from(rest));
    }
    if let Some((scheme, _)) = decoded.split_once(':') {
        if scheme.len() > 1 && scheme.chars().all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c)) {
            return Err(format!("'{uri}': the {scheme}: scheme is not read (files beside the model, or data: URIs)"));
        }
    }
    Ok(base.join(decoded))
}

fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Every index and extent the import reads, and the triangles the scene's node graph instances
/// (refused over `max_triangles`). `base`: the folder buffer `uri`s are relative to.
pub fn check_document(root: &json::Root, base: Option<&Path>, max_triangles: u64) -> Result<u64, String> {
    let (n_acc, n_views, n_buffers) = (root.accessors.len(), root.buffer_views.len(), root.buffers.len());
    let mut buffer_bytes = 0u64;
    for (i, b) in root.buffers.iter().enumerate() {
        buffer_bytes = buffer_bytes.saturating_add(b.byte_length.0);
        if buffer_bytes > limits::MAX_GLTF_BUFFER_BYTES {
            return Err(format!(
                "buffers reach {buffer_bytes} bytes at buffer {i}, over the limit of {}",
                limits::MAX_GLTF_BUFFER_BYTES
            ));
        }
        if let (Some(uri), Some(base)) = (&b.uri, base) {
            if !uri.starts_with("data:") {
                let file = resolve_uri(base, uri).map_err(|e| format!("buffer {i}: {e}"))?;
                if !file.exists() {
                    return Err(format!("buffer {i}: '{uri}' not found ({}: no such file)", file.display()));
                }
                if let Some(problem) = crate::files::regular_file_problem(&file, limits::MAX_FILE_BYTES) {
                    return Err(format!("buffer {i}: '{uri}' {problem}"));
                }
            }
        }
    }
    for (i, v) in root.buffer_views.iter().enumerate() {
        let b = index(v.buffer, n_buffers, "buffer", &format!("buffer view {i}"))?;
        let end = v.byte_offset.map_or(0, |o| o.0).checked_add(v.byte_length.0);
        if end.is_none_or(|e| e > root.buffers[b].byte_length.0) {
            return Err(format!("buffer view {i} runs past the end of buffer {b}"));
        }
    }
    for (i, a) in root.accessors.iter().enumerate() {
        let count = a.count.0;
        if count > u32::MAX as u64 {
            return Err(format!("accessor {i} has {count} elements, over 2^32"));
        }
        if let Some(sparse) = &a.sparse {
            let of = format!("accessor {i} (sparse)");
            let iv = index(sparse.indices.buffer_view, n_views, "buffer view", &of)?;
            let vv = index(sparse.values.buffer_view, n_views, "buffer view", &of)?;
            // both arrays lie inside their views: checked here in u64 with overflow refused,
            // before the glTF crate adds the offsets in its own arithmetic
            let n = sparse.count.0;
            if n > count {
                return Err(format!("{of}: {n} sparse elements, more than its {count}"));
            }
            let index_bytes = match &sparse.indices.component_type {
                Checked::Valid(c) => c.0.size() as u64,
                Checked::Invalid => return Err(format!("{of}: its indices' componentType is not one glTF has")),
            };
            for (what, view, offset, size) in [
                ("indices", iv, sparse.indices.byte_offset.0, Some(index_bytes)),
                ("values", vv, sparse.values.byte_offset.0, element_bytes(a)),
            ] {
                let Some(size) = size else { continue };
                let end = n.checked_mul(size).and_then(|b| b.checked_add(offset));
                if end.is_none_or(|e| e > root.buffer_views[view].byte_length.0) {
                    return Err(format!(
                        "{of}: its {what} (offset {offset}, {n} elements) run past buffer view {view}"
                    ));
                }
            }
        }
        let Some(view) = a.buffer_view else { continue };
        let v = index(view, n_views, "buffer view", &format!("accessor {i}"))?;
        let Some(size) = element_bytes(a) else { continue }; // the crate's validation names it
        let view = &root.buffer_views[v];
        let stride = view.byte_stride.map_or(size, |s| s.0 as u64);
        let extent = count.checked_sub(1).map_or(Some(0), |c| c.checked_mul(stride).and_then(|x| x.checked_add(size)));
        let end = extent.and_then(|e| e.checked_add(a.byte_offset.map_or(0, |o| o.0)));
        if count > 0 && end.is_none_or(|e| e > view.byte_length.0) {
            return Err(format!("accessor {i} ({count} elements) runs past the end of buffer view {v}"));
        }
    }
    let mut mesh_triangles = Vec::with_capacity(root.meshes.len());
    for (m, mesh) in root.meshes.iter().enumerate() {
        let mut triangles = 0u64;
        for (p, prim) in mesh.primitives.iter().enumerate() {
            let of = format!("mesh {m} primitive {p}");
            for a in prim.attributes.values().chain(prim.indices.iter()) {
                index(*a, n_acc, "accessor", &of)?;
            }
            for t in prim.targets.iter().flatten() {
                for a in [t.positions, t.normals, t.tangents].into_iter().flatten() {
                    index(a, n_acc, "accessor", &of)?;
                }
            }
            if let Some(mat) = prim.material {
                index(mat, root.materials.len(), "material", &of)?;
            }
            let corners = match prim.indices {
                Some(a) => Some(root.accessors[a.value()].count.0),
                None => prim
                    .attributes
                    .get(&Checked::Valid(json::mesh::Semantic::Positions))
                    .map(|a| root.accessors[a.value()].count.0),
            };
            use json::mesh::Mode;
            triangles += match prim.mode {
                Checked::Valid(Mode::Triangles) => corners.unwrap_or(0) / 3,
                Checked::Valid(Mode::TriangleStrip | Mode::TriangleFan) => corners.unwrap_or(0).saturating_sub(2),
                _ => 0,
            };
        }
        mesh_triangles.push(triangles);
    }
    let n_nodes = root.nodes.len();
    for (i, node) in root.nodes.iter().enumerate() {
        for c in node.children.iter().flatten() {
            index(*c, n_nodes, "node", &format!("node {i}"))?;
        }
        if let Some(m) = node.mesh {
            index(m, root.meshes.len(), "mesh", &format!("node {i}"))?;
        }
        gpu_instancing(root, i)?;
    }
    for (s, scene) in root.scenes.iter().enumerate() {
        for n in &scene.nodes {
            index(*n, n_nodes, "node", &format!("scene {s}"))?;
        }
    }
    if let Some(s) = root.scene {
        index(s, root.scenes.len(), "scene", "the document")?;
    }
    // the triangles and mesh instances each node makes, children included, memoised: linear
    // in the graph however often a subtree is shared; a cycle is left to the walk's depth limit
    let mut memo: Vec<Option<(u64, u64)>> = vec![None; n_nodes];
    fn instanced(
        root: &json::Root,
        i: usize,
        meshes: &[u64],
        memo: &mut [Option<(u64, u64)>],
        depth: usize,
    ) -> (u64, u64) {
        if let Some(t) = memo[i] {
            return t;
        }
        if depth > crate::limits::MAX_GLTF_NODE_DEPTH {
            return (0, 0);
        }
        let node = &root.nodes[i];
        let instances = gpu_instancing(root, i).ok().flatten().map_or(1, |g| g.count);
        let own = node.mesh.map_or(0, |m| meshes[m.value()]).saturating_mul(instances);
        let own_instances = if node.mesh.is_some() { instances } else { 0 };
        let (tris, inst) = node.children.iter().flatten().fold((own, own_instances), |(t, n), c| {
            let (ct, cn) = instanced(root, c.value(), meshes, memo, depth + 1);
            (t.saturating_add(ct), n.saturating_add(cn))
        });
        memo[i] = Some((tris, inst));
        (tris, inst)
    }
    let scene = root.scene.map(|s| s.value()).or((!root.scenes.is_empty()).then_some(0));
    let roots = scene.map_or(&[][..], |s| &root.scenes[s].nodes[..]);
    let (total, instances) = roots.iter().fold((0u64, 0u64), |(t, n), r| {
        let (rt, rn) = instanced(root, r.value(), &mesh_triangles, &mut memo, 0);
        (t.saturating_add(rt), n.saturating_add(rn))
    });
    if total > max_triangles {
        return Err(format!(
            "its scene instances {total} triangles, over the {max_triangles} left of the scene's limit of {} (docs/reliability.md)",
            limits::MAX_SCENE_TRIANGLES
        ));
    }
    if instances > limits::MAX_GLTF_INSTANCES {
        return Err(format!(
            "its node graph makes {instances} mesh instances, over the limit of {} (docs/reliability.md)",
            limits::MAX_GLTF_INSTANCES
        ));
    }
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_lengths_are_checked_before_the_crate_reads_them() {
        let mut glb = b"glTF".to_vec();
        glb.extend(2u32.to_le_bytes());
        glb.extend(4u32.to_le_bytes()); // a length below the header's own 12 bytes
        assert!(check_glb(&glb).unwrap_err().contains("header gives 4 bytes"));
        assert!(check_glb(b"glTF\x02\x00").unwrap_err().contains("truncated"));
        let mut ok = b"glTF".to_vec();
        ok.extend(2u32.to_le_bytes());
        ok.extend(24u32.to_le_bytes());
        ok.extend(4u32.to_le_bytes());
        ok.extend(b"JSON{}  ");
        assert_eq!(check_glb(&ok), Ok(()));
        ok[12] = 200; // a chunk longer than the file
        assert!(check_glb(&ok).unwrap_err().contains("runs past the end"));
        assert_eq!(check_glb(b"{\"asset\":{}}"), Ok(()));
    }
}
