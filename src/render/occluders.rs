//! Live occlusion (docs/occlusion.md): the scene's occluders as analytic shapes the forward
//! pass evaluates per pixel, for what a bake cannot hold — objects that move.
//!
//! - every **moving** object is a sphere (a sphere its own, any other shape its rest mesh's
//!   bounding sphere), moved each frame with the object;
//! - every **static** sphere (or bounding sphere) and plane is listed too, for receivers that
//!   have no bake of them: moving objects, and every object under `occlusion = "live"`.
//!
//! A sphere hides the exact cosine-weighted solid angle of a sphere (its form factor, horizon
//! clipping included); a plane, the half-space behind it, (1 − n·m)/2 of the cosine-weighted
//! hemisphere, where the receiver is over the plane. Occluders combine as a product of
//! visibilities (overlaps count twice: the price of no ray tracing).

use crate::scene::{Mesh, OcclusionMode, Scene, Shape};
use glam::{Mat4, Vec3};

pub use crate::codes::{MAX_OCCLUDER_PLANES, MAX_OCCLUDER_SPHERES};

/// The occluders of one frame, world space (group 0, binding 3).
#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OccluderUniform {
    /// x: moving spheres (first in `spheres`), y: static spheres (after them), z: planes.
    pub counts: [u32; 4],
    /// Centre (xyz) and radius (w).
    pub spheres: [[f32; 4]; MAX_OCCLUDER_SPHERES],
    /// Per plane two rows: unit normal (xyz) and n·centre (w); centre (xyz) and half size (w).
    pub planes: [[f32; 4]; 2 * MAX_OCCLUDER_PLANES],
}

/// The scene's occluders at rest, and each frame's uniform.
pub struct Occluders {
    /// (object, rest centre, rest radius) of every moving object, in the order of the uniform.
    moving: Vec<(usize, Vec3, f32)>,
    /// This frame's occluders, as the forward pass reads them.
    pub uniform: OccluderUniform,
}

/// An object's bounding sphere at rest: its own for a sphere, its meshes' otherwise (the centre
/// of their bounding box and the farthest vertex from it); `None` for planes and empty meshes.
fn bounding_sphere(scene: &Scene, meshes: &[Mesh], object: usize) -> Option<(Vec3, f32)> {
    match scene.objects[object].shape {
        Shape::Sphere { center, radius, .. } => Some((center, radius)),
        Shape::Plane { .. } => None,
        Shape::Gltf { .. } => {
            let points = || meshes.iter().filter(|m| m.object == object).flat_map(|m| m.positions.iter());
            let (lo, hi) =
                points().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
            if lo.x > hi.x {
                return None;
            }
            let c = (lo + hi) * 0.5;
            Some((c, points().map(|p| p.distance(c)).fold(0.0, f32::max)))
        }
    }
}

impl Occluders {
    /// The occluders `scene.render.occlusion` asks for: none under `none`; moving spheres, and
    /// static spheres and planes for the receivers without a bake, under `baked` and `live`.
    /// Occluders past the limits are left out (the first in the file are kept).
    pub fn new(scene: &Scene, meshes: &[Mesh]) -> Occluders {
        let mut uniform = OccluderUniform::zeroed_value();
        let mut moving = Vec::new();
        if matches!(scene.render.occlusion, OcclusionMode::None | OcclusionMode::Auto) {
            return Occluders { moving, uniform };
        }
        let mut statics = Vec::new();
        let mut planes = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            if let Shape::Plane { center, normal, size, .. } = o.shape {
                if o.animation.is_none() {
                    let n = normal.normalize();
                    planes.push([n.extend(n.dot(center)).to_array(), center.extend(0.5 * size).to_array()]);
                }
                continue;
            }
            let Some((c, r)) = bounding_sphere(scene, meshes, i) else { continue };
            if o.animation.is_some() {
                moving.push((i, c, r));
            } else {
                statics.push(c.extend(r).to_array());
            }
        }
        moving.truncate(MAX_OCCLUDER_SPHERES);
        statics.truncate(MAX_OCCLUDER_SPHERES - moving.len());
        planes.truncate(MAX_OCCLUDER_PLANES);
        uniform.counts = [moving.len() as u32, statics.len() as u32, planes.len() as u32, 0];
        for (k, s) in statics.iter().enumerate() {
            uniform.spheres[moving.len() + k] = *s;
        }
        for (k, p) in planes.iter().enumerate() {
            uniform.planes[2 * k] = p[0];
            uniform.planes[2 * k + 1] = p[1];
        }
        Occluders { moving, uniform }
    }

    /// Whether any occluder moves (else the uniform never changes after creation).
    pub fn moves(&self) -> bool {
        !self.moving.is_empty()
    }

    /// Move the moving spheres with their objects (`models`: each object's transform this
    /// frame; rigid, so a column's length is the scale).
    pub fn update(&mut self, models: &[Mat4]) {
        for (k, &(object, c, r)) in self.moving.iter().enumerate() {
            let m = models[object];
            self.uniform.spheres[k] = m.transform_point3(c).extend(r * m.x_axis.truncate().length()).to_array();
        }
    }
}

/// Whether object `object` takes the static occluders live: it has no bake of them (it moves,
/// or the scene asks for `occlusion = "live"`).
pub fn receives_static(scene: &Scene, object: usize) -> bool {
    match scene.render.occlusion {
        OcclusionMode::None | OcclusionMode::Auto => false,
        OcclusionMode::Live => true,
        OcclusionMode::Baked => scene.objects[object].animation.is_some(),
    }
}

impl Occluders {
    /// Whether any receiver has an occluder to evaluate (else the forward pass skips the loops).
    pub fn any(&self, scene: &Scene) -> bool {
        let u = &self.uniform.counts;
        u[0] > 0 || ((0..scene.objects.len()).any(|i| receives_static(scene, i)) && (u[1] > 0 || u[2] > 0))
    }
}

impl OccluderUniform {
    fn zeroed_value() -> OccluderUniform {
        bytemuck::Zeroable::zeroed()
    }
}
