//! Objects the camera cannot show as the file places them: a model off-screen, nearer than the
//! near plane (a 2 cm model at the default near of 0.05) or beyond the far plane renders nothing
//! of itself, which would otherwise pass in silence. Judged at the rest pose of static objects,
//! at their vertices (a triangle whose vertices all lie outside can still cross the view: the
//! "covers no pixel" verdict needs all of them on the outer side of one plane of the frustum,
//! which no such triangle has).

use glam::{Vec3, Vec4};

use super::gltf_import::GltfCamera;
use super::{CameraKind, Mesh, Scene, SceneError, Shape};

/// Far over near of a fitted camera at most: depth keeps ~10⁻³ of `far` at the far end.
const FIT_DEPTH_RATIO: f32 = 1.0e3;

/// Places a camera that the file leaves to the renderer (docs/scene-format.md, "The camera"):
/// `camera.gltf` takes the named glTF camera's place and projection; a camera without
/// `position` frames the scene's bounding sphere from +Z, the sphere touching the narrower
/// side of the view. In both, a near or far plane the file does not give is fitted to the
/// objects' bounding spheres. A camera placed by its keys is left as it is.
pub(super) fn place_camera(scene: &mut Scene, meshes: &[Mesh], cameras: &[GltfCamera]) -> Result<(), SceneError> {
    let spheres = bounding_spheres(scene, meshes);
    let error = |message: String| SceneError::Mesh { path: scene.source_path.clone(), message };
    let cam = &mut scene.camera;
    let mut far_given = None;
    match cam.source.kind.clone() {
        CameraKind::Table => return Ok(()),
        CameraKind::Gltf(name) => {
            let found: Vec<&GltfCamera> = cameras.iter().filter(|c| c.name == name).collect();
            let c = match found.as_slice() {
                [c] => *c,
                [] => {
                    let mut names: Vec<&str> = cameras.iter().map(|c| c.name.as_str()).collect();
                    names.dedup();
                    let list = if names.is_empty() { "none".to_string() } else { names.join(", ") };
                    return Err(error(format!(
                        "camera.gltf: no glTF camera '{name}' in the scene's models (their cameras: {list})"
                    )));
                }
                _ => {
                    return Err(error(format!(
                        "camera.gltf: '{name}' names {} cameras (models or node instances); it must name one",
                        found.len()
                    )))
                }
            };
            (cam.position, cam.look_at, cam.up) = (c.position, c.position + c.forward, c.up);
            (cam.fov_y_deg, cam.ortho_half_height) = (c.fov_y_deg, c.ortho_half_height);
            if let (false, Some(a)) = (cam.source.height_set, c.aspect) {
                cam.height = ((cam.width as f32 / a).round() as u32).clamp(1, crate::limits::MAX_DIMENSION);
            }
            if !cam.source.near_set {
                cam.near = if c.ortho_half_height.is_some() { c.znear } else { c.znear.max(f32::MIN_POSITIVE) };
            }
            far_given = c.zfar;
        }
        CameraKind::Framed => {
            let framed: Vec<(Vec3, f32)> = scene
                .objects
                .iter()
                .zip(&spheres)
                .filter(|(o, _)| !matches!(o.shape, Shape::Plane { .. }))
                .map(|(_, s)| *s)
                .collect();
            let (centre, radius) = enclosing(if framed.is_empty() { &spheres } else { &framed });
            let half_y = cam.fov_y_deg.to_radians() * 0.5;
            let half = half_y.min((half_y.tan() * cam.aspect()).atan());
            cam.look_at = centre;
            cam.position = centre + Vec3::Z * (radius / half.sin());
        }
    }
    let (near, far) = fitted_clip(cam, &spheres);
    if !cam.source.far_set {
        cam.far = far_given.unwrap_or(far);
    }
    if !cam.source.near_set && cam.ortho_half_height.is_none() && matches!(cam.source.kind, CameraKind::Framed) {
        cam.near = near;
    }
    if !(cam.far > cam.near) {
        return Err(error(format!("camera: far ({}) must be beyond near ({})", cam.far, cam.near)));
    }
    Ok(())
}

/// Each object's bounding sphere at rest (centre, radius): a sphere's own, a plane's
/// circumscribed one, a glTF model's about the centre of its vertices' box. What a framed
/// camera fits and a capture face's frustum tests (src/render/capture.rs `in_face`).
pub fn bounding_spheres(scene: &Scene, meshes: &[Mesh]) -> Vec<(Vec3, f32)> {
    let spheres = scene.objects.iter().enumerate().map(|(i, o)| match o.shape {
        Shape::Sphere { center, radius, .. } => (center, radius),
        Shape::Plane { center, size, .. } => (center, size * std::f32::consts::FRAC_1_SQRT_2),
        Shape::Gltf { .. } => {
            let points = || meshes.iter().filter(|m| m.object == i).flat_map(|m| m.positions.iter().copied());
            let (lo, hi) = points().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(p), hi.max(p)));
            let centre = if lo.is_finite() { (lo + hi) * 0.5 } else { Vec3::ZERO };
            (centre, points().map(|p| p.distance(centre)).fold(0.0, f32::max))
        }
    });
    spheres.collect()
}

/// A sphere holding `spheres`: about the centre of their box (the unit sphere for none).
fn enclosing(spheres: &[(Vec3, f32)]) -> (Vec3, f32) {
    if spheres.is_empty() {
        return (Vec3::ZERO, 1.0);
    }
    let lo = spheres.iter().fold(Vec3::INFINITY, |lo, (c, r)| lo.min(*c - *r));
    let hi = spheres.iter().fold(Vec3::NEG_INFINITY, |hi, (c, r)| hi.max(*c + *r));
    let centre = (lo + hi) * 0.5;
    (centre, spheres.iter().map(|(c, r)| c.distance(centre) + r).fold(0.0, f32::max).max(1e-6))
}

/// Near and far planes holding every object's bounding sphere in front of the camera (1 %
/// margin), far / near at most [`FIT_DEPTH_RATIO`].
fn fitted_clip(cam: &super::Camera, spheres: &[(Vec3, f32)]) -> (f32, f32) {
    let f = cam.forward();
    let depth = |(c, _): &(Vec3, f32)| (*c - cam.position).dot(f);
    let far = spheres.iter().map(|s| depth(s) + s.1).fold(f32::MIN_POSITIVE, f32::max) * 1.01;
    let nearest = spheres.iter().map(|s| depth(s) - s.1).fold(f32::INFINITY, f32::min) * 0.99;
    (nearest.clamp(far / FIT_DEPTH_RATIO, far * 0.5), far)
}

/// One line per object of `scene` that the camera cannot show whole: outside the view, nearer
/// than `near`, beyond `far`, or cut by either plane.
pub fn framing_warnings(scene: &Scene, meshes: &[Mesh]) -> Vec<String> {
    let cam = &scene.camera;
    let clip = cam.proj() * cam.view();
    let mut warnings = Vec::new();
    for (i, o) in scene.objects.iter().enumerate() {
        if o.animation.is_some() {
            continue; // it moves: where it is at rest says little
        }
        let world: Vec<Vec3> =
            meshes.iter().filter(|m| m.object == i).flat_map(|m| m.positions.iter().copied()).collect();
        let points: Vec<Vec4> = world.iter().map(|p| clip * p.extend(1.0)).collect();
        if points.is_empty() {
            continue;
        }
        let name = o.name.as_ref().map_or(format!("objects[{i}]"), |n| format!("objects[{i}] ('{n}')"));
        // wgpu clip space: −w ≤ x, y ≤ w and 0 ≤ z ≤ w inside; z < 0 is nearer than `near`
        let all = |f: &dyn Fn(&Vec4) -> bool| points.iter().all(f);
        // distance along the view direction of the nearest point in front of the camera
        let view = cam.view();
        let nearest =
            world.iter().map(|p| -view.transform_point3(*p).z).filter(|d| *d > 0.0).fold(f32::INFINITY, f32::min);
        let problem = if all(&|c| c.w > 0.0 && c.z < 0.0) {
            Some(format!("lies nearer than the camera's near plane (near = {}, its nearest point at {nearest:.3}): nothing of it is drawn", cam.near))
        } else if all(&|c| c.w > 0.0 && c.z > c.w) {
            Some(format!("lies beyond the camera's far plane (far = {}, its nearest point at {nearest:.1}): nothing of it is drawn", cam.far))
        } else if all(&|c| c.x > c.w)
            || all(&|c| c.x < -c.w)
            || all(&|c| c.y > c.w)
            || all(&|c| c.y < -c.w)
            || all(&|c| c.w <= 0.0)
        {
            Some("is outside the camera's view: it covers no pixel".to_string())
        } else if crosses_in_view(scene, meshes, i, cam.near) {
            Some(format!("is cut by the camera's near plane (near = {})", cam.near))
        } else if crosses_in_view(scene, meshes, i, cam.far) {
            Some(format!("is cut by the camera's far plane (far = {})", cam.far))
        } else {
            None
        };
        if let Some(p) = problem {
            warnings.push(format!("{}: {name} {p}", scene.source_path.display()));
        }
    }
    warnings
}

/// Does a triangle of object `object` cross the plane at view depth `depth` inside the view's
/// rectangle there? (An edge that crosses it outside the rectangle — a floor passing under the
/// camera — does not count: nothing visible is cut.)
fn crosses_in_view(scene: &Scene, meshes: &[Mesh], object: usize, depth: f32) -> bool {
    let cam = &scene.camera;
    let view = cam.view();
    let half_h = cam.half_height_at(depth);
    let half_w = half_h * cam.aspect();
    meshes.iter().filter(|m| m.object == object).any(|m| {
        let v: Vec<Vec3> = m.positions.iter().map(|p| view.transform_point3(*p)).collect();
        m.indices.chunks_exact(3).any(|t| {
            [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])].iter().any(|&(a, b)| {
                let (p, q) = (v[a as usize], v[b as usize]);
                let (dp, dq) = (-p.z - depth, -q.z - depth);
                if dp * dq >= 0.0 {
                    return false;
                }
                let x = p + (q - p) * (dp / (dp - dq));
                x.x.abs() <= half_w && x.y.abs() <= half_h
            })
        })
    })
}

/// Every edge the camera sees is drawn by its analytic coverage in a single-sample camera pass
/// (docs/antialiasing.md, "Analytic coverage"): `sphere_coverage` is on, and every object is a
/// sphere drawn exact or a plane shaded per pixel (`shading = "phong"`) that the far plane does
/// not cut (the cut would be an edge of its own). A glTF model, or a flat- or Gouraud-shaded
/// plane, needs MSAA. The msaa rule: `[render] msaa` left out is then 1, else 4 (4× MSAA would
/// buy such a frame nothing but its cost).
pub fn edges_are_analytic(scene: &Scene) -> bool {
    if !scene.render.sphere_coverage {
        return false;
    }
    scene.objects.iter().enumerate().all(|(i, o)| match o.shape {
        Shape::Sphere { exact, .. } => exact,
        Shape::Plane { .. } => plane_edges_are_analytic(scene, i),
        Shape::Gltf { .. } => false,
    })
}

/// Object `i` is a plane whose edges the analytic coverage draws: shaded per pixel, still, and
/// not cut by the far plane (a cut edge is the depth test's, which the coverage does not know).
pub fn plane_edges_are_analytic(scene: &Scene, i: usize) -> bool {
    let o = &scene.objects[i];
    let Shape::Plane { center, normal, size, .. } = o.shape else {
        return false;
    };
    let view_proj = scene.camera.proj() * scene.camera.view();
    // across the view and beyond the far plane: where the far plane cuts the square
    let beyond_far = |p: Vec3| {
        let c = view_proj * p.extend(1.0);
        c.w > 0.0 && c.x.abs() <= c.w && c.y.abs() <= c.w && c.z > c.w
    };
    let per_pixel = o.material.is_some_and(|m| scene.materials[m].shading == super::ShadingMode::Phong);
    let (u, v) = super::mesh::plane_axes(normal);
    let model = scene.object_transform(i, 0.0);
    // a 65 × 65 grid over the square: a far plane that cuts it cuts one of them
    let cut = (0..=64).any(|a| {
        (0..=64).any(|b| {
            let (s, t) = (a as f32 / 64.0 - 0.5, b as f32 / 64.0 - 0.5);
            beyond_far(model.transform_point3(center + size * (s * u + t * v)))
        })
    });
    per_pixel && o.animation.is_none() && !cut
}
