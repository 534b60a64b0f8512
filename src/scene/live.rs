//! What a change of a scene asks the renderer to rebuild. The values the renderer reads every
//! frame from the scene (the camera, the lights, the materials' factors, the post settings:
//! uniforms) are *live*: an edit of them alone needs no new pipelines, meshes or environment.
//! The desktop app and the Python module's `Renderer.update` (docs/python.md) apply such
//! edits in place, and rebuild for any other.

use super::{ProbeSource, Scene};
use glam::Vec3;

/// What decides whether a decoded probe can be reused: the file(s) and the layout.
pub type ProbeKey = (ProbeSource, Option<String>);

/// The probe `scene` reads, as [`ProbeKey`] (none without `[probe]`).
pub fn probe_key(scene: &Scene) -> Option<ProbeKey> {
    scene.probe.as_ref().map(|p| (p.source.clone(), p.layout.clone()))
}

/// The scene with every field that the renderer reads per frame (uniforms) blanked: two scenes
/// with the same key differ only in live values.
pub fn structural_key(s: &Scene) -> Scene {
    let mut k = s.clone();
    k.source_hash.clear();
    let c = &mut k.camera;
    (c.position, c.look_at, c.up, c.fov_y_deg, c.near, c.far) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0.0, 0.0, 0.0);
    k.ambient = Vec3::ZERO;
    for m in &mut k.materials {
        (m.ambient, m.diffuse, m.specular, m.shininess) = (Vec3::ZERO, Vec3::ZERO, Vec3::ZERO, 0.0);
        // a mirror-like material has its own pipeline and a live capture; the amount is a uniform
        m.reflectivity = (m.reflectivity > 0.0) as u32 as f32;
        // a glossy one has its own pipeline and a prefiltered cube; the lobe and tint are uniforms
        m.reflection_shininess = m.reflection_shininess.map(|_| 1.0);
        m.reflection_tint = Vec3::ZERO;
        // `pbr` factors are uniforms too (the GGX rungs exist whenever some material is `pbr`)
        (m.base_color, m.metallic, m.roughness, m.ior, m.emissive) = (Vec3::ZERO, 0.0, 0.0, 0.0, Vec3::ZERO);
    }
    // the lights are uniforms, but whether there are any is not: without lights every
    // non-`pbr` material shares the Lambert pipeline (src/render/mesh.rs)
    k.lights.truncate(1);
    for l in &mut k.lights {
        *l = super::Light {
            kind: super::LightKind::Directional { direction: Vec3::ZERO },
            color: Vec3::ZERO,
            attenuation: Vec3::ZERO,
        };
    }
    k.render.background = false;
    k.post = Default::default();
    k
}

/// Copy the values [`structural_key`] blanks (the per-frame uniforms) from the user's scene into
/// the resolved one the renderer reads: the resolve step's choices stay as they are.
pub fn copy_live_values(from: &Scene, into: &mut Scene) {
    into.source_hash.clone_from(&from.source_hash);
    let (c, f) = (&mut into.camera, &from.camera);
    (c.position, c.look_at, c.up, c.fov_y_deg, c.near, c.far) =
        (f.position, f.look_at, f.up, f.fov_y_deg, f.near, f.far);
    into.ambient = from.ambient;
    for (m, f) in into.materials.iter_mut().zip(&from.materials) {
        (m.ambient, m.diffuse, m.specular, m.shininess) = (f.ambient, f.diffuse, f.specular, f.shininess);
        m.reflectivity = f.reflectivity;
        m.reflection_shininess = f.reflection_shininess;
        m.reflection_tint = f.reflection_tint;
        (m.base_color, m.metallic, m.roughness, m.ior, m.emissive) =
            (f.base_color, f.metallic, f.roughness, f.ior, f.emissive);
    }
    into.lights.clone_from(&from.lights);
    into.render.background = from.render.background;
    into.post.clone_from(&from.post);
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// `structural_key` and `copy_live_values` name the same fields: every value the key blanks
    /// is one the live copy carries, so a live edit reaches the resolved scene whole, and a
    /// structural one (the shape of an object) is left to a rebuild.
    #[test]
    fn the_live_values_are_the_ones_the_structural_key_blanks() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/default.toml");
        let base = crate::scene::load_scene(&path).unwrap();
        let mut edited = base.clone();
        edited.source_hash = "edited".into();
        edited.camera.position += Vec3::new(0.5, 0.25, 0.0);
        edited.camera.fov_y_deg += 3.0;
        edited.camera.near *= 2.0;
        edited.ambient += Vec3::splat(0.1);
        for m in &mut edited.materials {
            m.diffuse *= 0.5;
            m.specular += Vec3::splat(0.01);
            m.shininess += 1.0;
            m.reflection_tint *= 0.5;
            (m.base_color, m.metallic, m.roughness) = (m.base_color * 0.5, 0.25, 0.75);
            (m.ior, m.emissive) = (1.33, Vec3::splat(0.2));
        }
        edited.lights[0].color *= 0.5;
        edited.lights.push(edited.lights[0]);
        edited.render.background = !edited.render.background;
        edited.post.ev += 1.0;
        assert!(structural_key(&edited) == structural_key(&base), "only live values were edited");
        let mut resolved = base.clone();
        copy_live_values(&edited, &mut resolved);
        assert!(resolved == edited, "the live copy carries every live value");

        let mut moved = base.clone();
        if let crate::scene::Shape::Sphere { radius, .. } = &mut moved.objects[0].shape {
            *radius *= 2.0;
        }
        assert!(structural_key(&moved) != structural_key(&base), "a shape edit rebuilds");
        let mut dark = base.clone();
        dark.lights.clear();
        assert!(
            !base.lights.is_empty() && structural_key(&dark) != structural_key(&base),
            "no lights: other pipelines"
        );
    }
}
