//! Objects the camera cannot show as the file places them: a model off-screen, nearer than the
//! near plane (a 2 cm model at the default near of 0.05) or beyond the far plane renders nothing
//! of itself, which would otherwise pass in silence. Judged at the rest pose of static objects,
//! at their vertices (a triangle whose vertices all lie outside can still cross the view: the
//! "covers no pixel" verdict needs all of them on the outer side of one plane of the frustum,
//! which no such triangle has).

use glam::{Vec3, Vec4};

use super::{Mesh, Scene};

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
    let half_h = depth * (cam.fov_y_deg.to_radians() * 0.5).tan();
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
