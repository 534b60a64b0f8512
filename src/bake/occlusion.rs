//! Baked ambient occlusion: CPU ray casting against the scene's geometry (docs/dissertation.md,
//! §5.4.2.1, the scene rendered under a uniform white environment with diffuse materials).
//!
//! What is baked is the cosine-weighted visibility
//!
//! ```text
//! V(p, n) = (1/π) ∫_{hemisphere(n)} vis(p, ω) (n·ω) dω
//! ```
//!
//! which is exactly the irradiance a white Lambertian point receives from a uniform white sky,
//! divided by what it would receive unoccluded (π). Why the estimator is a plain count: drawing
//! ω with density pdf(ω) = (n·ω)/π makes each sample's weight vis·(n·ω)/π / pdf = vis, so the
//! Monte-Carlo estimate is the fraction of rays that escape, with no cosine to multiply in and
//! a result in [0, 1] by construction. The directions come from a jittered k × k grid over the
//! unit square (mapped by Malley's method: uniform on the disc, lifted onto the hemisphere),
//! because stratification removes most of the variance of a smooth visibility function at the
//! same ray count. Occlusion has no distance limit (every ray runs to infinity: anything in the
//! scene occludes) and is two-sided (a back face blocks light as well as a front face).
//!
//! The jitter comes from a splitmix64 stream seeded per point, so a bake is reproducible bit for
//! bit and independent of how the points are split over threads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use glam::Vec3;

/// Most triangles in a BVH leaf.
const MAX_LEAF: usize = 4;
/// Bins per axis of the SAH split search.
const SAH_BINS: usize = 12;
/// Below this depth the build stops trusting SAH and splits at the median, so the depth stays
/// under `MEDIAN_DEPTH + log2(n)` and the traversal stack below can never overflow.
const MEDIAN_DEPTH: usize = 32;
/// Traversal stack: holds at most one entry per level of the tree.
const STACK: usize = 64;
/// Relative widening of a box's exit distance so rounding in the slab test never culls a box
/// whose triangle the exact test would hit (PBRT's 1 + 2γ₃, γ₃ = 3ε/(1 − 3ε), ε = 2⁻²⁴).
const SLAB_PAD: f32 = 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A triangle ready for Möller–Trumbore: one vertex and the two edges from it.
#[derive(Clone, Copy, Debug)]
struct Tri {
    v0: Vec3,
    e1: Vec3,
    e2: Vec3,
    /// Index of the triangle in the input of [`Bvh::new`].
    id: u32,
}

/// A flattened BVH node. `count == 0`: interior node, children at `first` and `first + 1`;
/// otherwise a leaf holding `tris[first..first + count]`.
#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3,
    max: Vec3,
    first: u32,
    count: u32,
}

/// An analytic sphere.
#[derive(Clone, Copy, Debug)]
struct Sphere {
    centre: Vec3,
    radius_sq: f32,
    /// Index of the sphere in the input of [`Bvh::new`].
    id: u32,
}

/// What a ray met first ([`Bvh::closest`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Distance along the (unit) ray.
    pub t: f32,
    /// What was hit: its index in the input of [`Bvh::new`].
    pub prim: Prim,
    /// Unit geometric normal, on the side the ray came from (for a sphere: outward).
    pub normal: Vec3,
    /// Barycentric (u, v) of the hit in the triangle (w = 1 − u − v at its first vertex);
    /// zero for spheres.
    pub uv: (f32, f32),
}

/// A triangle or a sphere, by input index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Prim {
    /// `triangles[i]`.
    Triangle(u32),
    /// `spheres[i]`.
    Sphere(u32),
}

/// Everything that can occlude: triangles in a BVH, and analytic spheres (exact spheres of the
/// scene) in a BVH of their own (the same build over their bounding boxes): a ray's cost grows
/// with the log of the object count, not with it (a bake of 4096 small spheres tested every
/// sphere for every ray).
#[derive(Clone, Debug)]
pub struct Bvh {
    /// Triangles in BVH leaf order.
    tris: Vec<Tri>,
    /// The BVH, root first; empty when there are no triangles.
    nodes: Vec<Node>,
    /// Spheres in their BVH's leaf order.
    spheres: Vec<Sphere>,
    /// The spheres' BVH, root first; empty when there are none.
    sphere_nodes: Vec<Node>,
}

impl Bvh {
    /// Build from world-space triangles and analytic spheres (centre, radius). Degenerate
    /// (zero-area or non-finite) triangles are skipped. Empty input is fine (nothing occludes).
    /// Spheres with a non-finite centre or radius, or a radius ≤ 0, are skipped as well.
    pub fn new(triangles: &[[Vec3; 3]], spheres: &[(Vec3, f32)]) -> Bvh {
        let (ids, kept): (Vec<u32>, Vec<[Vec3; 3]>) = triangles
            .iter()
            .copied()
            .enumerate()
            .filter(|&(_, [a, b, c])| {
                let finite = a.is_finite() && b.is_finite() && c.is_finite();
                // `> 0.0` is false for NaN as well (an overflowing cross product)
                finite && (b - a).cross(c - a).length_squared() > 0.0
            })
            .map(|(i, t)| (i as u32, t))
            .unzip();
        let (nodes, tris) = build_bvh(&kept, &ids);
        let kept: Vec<Sphere> = spheres
            .iter()
            .enumerate()
            .filter(|&(_, &(c, r))| c.is_finite() && r.is_finite() && r > 0.0 && (r * r).is_finite())
            .map(|(i, &(centre, r))| Sphere { centre, radius_sq: r * r, id: i as u32 })
            .collect();
        // each sphere's box as the bounds of a stand-in "triangle" (lo, hi, centre), whose id
        // is the sphere's place in `kept`
        let boxes: Vec<[Vec3; 3]> = kept
            .iter()
            .map(|s| {
                let r = Vec3::splat(s.radius_sq.sqrt());
                [s.centre - r, s.centre + r, s.centre]
            })
            .collect();
        let slots: Vec<u32> = (0..kept.len() as u32).collect();
        let (sphere_nodes, order) = build_bvh(&boxes, &slots);
        let spheres = order.iter().map(|t| kept[t.id as usize]).collect();
        Bvh { tris, nodes, spheres, sphere_nodes }
    }

    /// Number of triangles kept in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Does the ray origin + t·dir (dir unit length) hit anything for t in (t_min, t_max)?
    /// Any hit is enough (no closest-hit search). Back faces count (occlusion is two-sided).
    /// A non-finite origin or direction, or an empty interval, hits nothing.
    pub fn occluded(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
        if t_min.is_nan() || t_max.is_nan() || t_min >= t_max || !origin.is_finite() || !dir.is_finite() {
            return false;
        }
        let mut hit = false;
        walk(&self.sphere_nodes, origin, dir, t_min, t_max, |leaf, _| {
            hit = self.spheres[leaf].iter().any(|s| hit_sphere(s, origin, dir, t_min, t_max));
            hit
        });
        if hit {
            return true;
        }
        walk(&self.nodes, origin, dir, t_min, t_max, |leaf, _| {
            hit = self.tris[leaf].iter().any(|t| hit_triangle(t, origin, dir, t_min, t_max));
            hit
        });
        hit
    }

    /// The first thing the ray origin + t·dir (dir unit length) meets for t in (t_min, t_max),
    /// or None. Both faces of a triangle count, as in [`Bvh::occluded`].
    pub fn closest(&self, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        if t_min.is_nan() || t_max.is_nan() || t_min >= t_max || !origin.is_finite() || !dir.is_finite() {
            return None;
        }
        let mut best: Option<Hit> = None;
        let mut t_far = t_max;
        walk(&self.sphere_nodes, origin, dir, t_min, t_max, |leaf, t_far| {
            for s in &self.spheres[leaf] {
                if let Some(t) = sphere_t(s, origin, dir, t_min, *t_far) {
                    let p = origin + dir * t;
                    let normal = (p - s.centre).normalize_or_zero();
                    best = Some(Hit { t, prim: Prim::Sphere(s.id), normal, uv: (0.0, 0.0) });
                    *t_far = t;
                }
            }
            false
        });
        if let Some(h) = best {
            t_far = h.t;
        }
        walk(&self.nodes, origin, dir, t_min, t_far, |leaf, t_far| {
            for tri in &self.tris[leaf] {
                if let Some((t, u, v)) = triangle_t(tri, origin, dir, t_min, *t_far) {
                    let mut normal = tri.e1.cross(tri.e2).normalize_or_zero();
                    if normal.dot(dir) > 0.0 {
                        normal = -normal;
                    }
                    best = Some(Hit { t, prim: Prim::Triangle(tri.id), normal, uv: (u, v) });
                    *t_far = t;
                }
            }
            false
        });
        best
    }
}

/// Walk a BVH (`nodes`, root first) along the ray for t in [t_min, t_far], calling
/// `leaf(range, t_far)` with the primitive range of each leaf box the ray meets; `leaf` may
/// shorten `t_far` (closest hit) or return true to stop (any hit).
fn walk(
    nodes: &[Node],
    origin: Vec3,
    dir: Vec3,
    t_min: f32,
    mut t_far: f32,
    mut leaf: impl FnMut(std::ops::Range<usize>, &mut f32) -> bool,
) {
    if nodes.is_empty() {
        return;
    }
    // 1/±0 = ±∞: `hit_box` handles the 0·∞ that produces
    let inv_dir = Vec3::ONE / dir;
    let mut stack = [0u32; STACK];
    let mut sp = 0;
    let mut node = 0usize;
    loop {
        let nd = &nodes[node];
        if hit_box(nd.min, nd.max, origin, inv_dir, t_min, t_far) {
            if nd.count == 0 {
                stack[sp] = nd.first + 1;
                sp += 1;
                node = nd.first as usize;
                continue;
            }
            let first = nd.first as usize;
            if leaf(first..first + nd.count as usize, &mut t_far) {
                return;
            }
        }
        if sp == 0 {
            return;
        }
        sp -= 1;
        node = stack[sp] as usize;
    }
}

/// The direction of a cosine-weighted sample about n (tangents b1, b2) from a point (u1, u2)
/// of the unit square, by Malley's method: uniform on the disc, lifted onto the hemisphere.
#[inline]
pub(crate) fn cosine_direction(b1: Vec3, b2: Vec3, n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let (s, c) = (std::f32::consts::TAU * u2).sin_cos();
    let z = (1.0 - u1).max(0.0).sqrt();
    b1 * (r * c) + b2 * (r * s) + n * z
}

/// The k × k jittered strata of the unit square, in a fixed order, from `seed`.
pub(crate) fn strata(k: u32, seed: u64) -> impl Iterator<Item = (f32, f32)> {
    let mut rng = SplitMix64::new(seed);
    let inv_k = 1.0 / k as f32;
    (0..k)
        .flat_map(move |i| (0..k).map(move |j| (i, j)))
        .map(move |(i, j)| ((i as f32 + rng.next_f32()) * inv_k, (j as f32 + rng.next_f32()) * inv_k))
}

/// Cosine-weighted visibility V = (1/π) ∫_hemisphere(n) vis(ω) (n·ω) dω at point p with unit
/// normal n, estimated with `samples` cosine-weighted rays on a stratified grid
/// (k × k strata, k = ceil(sqrt(samples)), so k² rays are traced), jittered by a small
/// deterministic hash RNG seeded with `seed` (splitmix64). The ray origin is offset by `offset`
/// along n (self-intersection). Returns the fraction of rays that hit nothing, in [0, 1].
/// Deterministic: same inputs, same result, bit for bit.
///
/// `n` is renormalised first (an interpolated normal need not be exactly unit); with
/// `samples == 0`, or a zero or non-finite `n`, nothing can be estimated and the result is 1
/// (unoccluded).
pub fn visibility(occ: &Bvh, p: Vec3, n: Vec3, samples: u32, offset: f32, seed: u64) -> f32 {
    let n = n.normalize_or_zero();
    if samples == 0 || n == Vec3::ZERO {
        return 1.0;
    }
    let k = ceil_sqrt(samples);
    let (b1, b2) = orthonormal_basis(n);
    let origin = p + n * offset;
    let mut free = 0u64;
    for (u1, u2) in strata(k, seed) {
        if !occ.occluded(origin, cosine_direction(b1, b2, n, u1, u2), 0.0, f32::INFINITY) {
            free += 1;
        }
    }
    let total = u64::from(k) * u64::from(k);
    (free as f64 / total as f64) as f32
}

/// `visibility` for every (point, normal) of `points`, with seed = index of the point (so the result
/// does not depend on the thread count), split over std::thread::available_parallelism()
/// threads with std::thread::scope (no rayon). `progress(done, total)` is called from the worker
/// threads now and then (at most once per 1 % of points; calls from different workers may
/// arrive slightly out of order) and, once every point is done, a last time with
/// done == total from the calling thread (so that call is always the last one; with no points
/// it is `progress(0, 0)`). `offset` as in `visibility`.
pub fn bake_points(
    occ: &Bvh,
    points: &[(Vec3, Vec3)],
    samples: u32,
    offset: f32,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<f32> {
    parallel_map(points.len(), progress, |i| {
        let (p, n) = points[i];
        visibility(occ, p, n, samples, offset, i as u64)
    })
}

/// `f(i)` for i in 0..total over std::thread::available_parallelism() threads (no rayon), the
/// results in order; `progress` as in [`bake_points`].
pub(crate) fn parallel_map<T: Default + Clone + Send>(
    total: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    let mut out = vec![T::default(); total];
    if total > 0 {
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(total);
        // small enough to balance the load (occluded and open points cost differently), large
        // enough that the lock is noise
        let chunk = (total / 256).clamp(1, 256);
        let step = total.div_ceil(100);
        let work = Mutex::new(out.chunks_mut(chunk).enumerate());
        let done = AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| loop {
                    // a panicking worker poisons nothing that matters: the iterator is intact
                    let next = work.lock().unwrap_or_else(|e| e.into_inner()).next();
                    let Some((ci, slice)) = next else { break };
                    let start = ci * chunk;
                    for (k, v) in slice.iter_mut().enumerate() {
                        *v = f(start + k);
                    }
                    let before = done.fetch_add(slice.len(), Ordering::Relaxed);
                    let after = before + slice.len();
                    if after < total && after / step > before / step {
                        progress(after, total);
                    }
                });
            }
        });
    }
    progress(total, total);
    out
}

/// Binned-SAH BVH over `tris` (all non-degenerate), flattened root first; returns the nodes
/// and the triangles in leaf order.
fn build_bvh(tris: &[[Vec3; 3]], ids: &[u32]) -> (Vec<Node>, Vec<Tri>) {
    if tris.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let bounds: Vec<(Vec3, Vec3)> = tris.iter().map(|t| (t[0].min(t[1]).min(t[2]), t[0].max(t[1]).max(t[2]))).collect();
    let centroids: Vec<Vec3> = bounds.iter().map(|&(lo, hi)| (lo + hi) * 0.5).collect();
    let mut order: Vec<u32> = (0..tris.len() as u32).collect();
    let empty = Node { min: Vec3::ZERO, max: Vec3::ZERO, first: 0, count: 0 };
    let mut nodes = vec![empty];
    // (node, start, end, depth): an explicit stack, so a degenerate tree cannot overflow the
    // thread's stack during the build either
    let mut todo = vec![(0usize, 0usize, order.len(), 0usize)];
    while let Some((ni, start, end, depth)) = todo.pop() {
        let range = &mut order[start..end];
        let (mut lo, mut hi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        let (mut clo, mut chi) = (Vec3::INFINITY, Vec3::NEG_INFINITY);
        for &t in range.iter() {
            let (b0, b1) = bounds[t as usize];
            lo = lo.min(b0);
            hi = hi.max(b1);
            let c = centroids[t as usize];
            clo = clo.min(c);
            chi = chi.max(c);
        }
        nodes[ni].min = lo;
        nodes[ni].max = hi;
        if range.len() <= MAX_LEAF {
            nodes[ni].first = start as u32;
            nodes[ni].count = range.len() as u32;
            continue;
        }
        let sah = if depth < MEDIAN_DEPTH { sah_split(range, &bounds, &centroids, clo, chi) } else { None };
        let mid = match sah {
            Some(m) => m,
            None => median_split(range, &centroids, chi - clo),
        };
        let left = nodes.len();
        nodes.push(empty);
        nodes.push(empty);
        nodes[ni].first = left as u32;
        nodes[ni].count = 0;
        todo.push((left, start, start + mid, depth + 1));
        todo.push((left + 1, start + mid, end, depth + 1));
    }
    let tris = order
        .iter()
        .map(|&t| {
            let [a, b, c] = tris[t as usize];
            Tri { v0: a, e1: b - a, e2: c - a, id: ids[t as usize] }
        })
        .collect();
    (nodes, tris)
}

/// Half the surface area of a box (the SAH only compares areas).
fn half_area(lo: Vec3, hi: Vec3) -> f32 {
    let d = hi - lo;
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// The binned-SAH split of `range`: partitions it in place and returns the size of the left
/// part (in 1..len), or None where no plane separates the centroids.
fn sah_split(range: &mut [u32], bounds: &[(Vec3, Vec3)], centroids: &[Vec3], clo: Vec3, chi: Vec3) -> Option<usize> {
    let extent = chi - clo;
    let bin_of = |c: Vec3, axis: usize| -> usize {
        let scale = SAH_BINS as f32 / extent[axis];
        // NaN (0·∞ from a subnormal extent) casts to 0; the min keeps the maximum in range
        (((c[axis] - clo[axis]) * scale) as usize).min(SAH_BINS - 1)
    };
    // (cost, axis, first bin of the right side)
    let mut best: Option<(f32, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis].is_nan() || extent[axis] <= 0.0 {
            continue;
        }
        let mut count = [0usize; SAH_BINS];
        let mut blo = [Vec3::INFINITY; SAH_BINS];
        let mut bhi = [Vec3::NEG_INFINITY; SAH_BINS];
        for &t in range.iter() {
            let b = bin_of(centroids[t as usize], axis);
            count[b] += 1;
            blo[b] = blo[b].min(bounds[t as usize].0);
            bhi[b] = bhi[b].max(bounds[t as usize].1);
        }
        // right-to-left sweep: area·count of bins split..SAH_BINS
        let mut right_cost = [0.0f32; SAH_BINS];
        let (mut lo, mut hi, mut n) = (Vec3::INFINITY, Vec3::NEG_INFINITY, 0usize);
        for b in (1..SAH_BINS).rev() {
            lo = lo.min(blo[b]);
            hi = hi.max(bhi[b]);
            n += count[b];
            right_cost[b] = if n > 0 { half_area(lo, hi) * n as f32 } else { f32::INFINITY };
        }
        let (mut lo, mut hi, mut n) = (Vec3::INFINITY, Vec3::NEG_INFINITY, 0usize);
        for split in 1..SAH_BINS {
            lo = lo.min(blo[split - 1]);
            hi = hi.max(bhi[split - 1]);
            n += count[split - 1];
            if n == 0 || n == range.len() {
                continue;
            }
            let cost = half_area(lo, hi) * n as f32 + right_cost[split];
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, split));
            }
        }
    }
    let (_, axis, split) = best?;
    // in-place partition, same binning as above, so both sides are non-empty
    let mut mid = 0;
    for i in 0..range.len() {
        if bin_of(centroids[range[i] as usize], axis) < split {
            range.swap(i, mid);
            mid += 1;
        }
    }
    (mid > 0 && mid < range.len()).then_some(mid)
}

/// Splits `range` in half at the median centroid along the largest axis of the centroids'
/// extent; returns the size of the left half.
fn median_split(range: &mut [u32], centroids: &[Vec3], extent: Vec3) -> usize {
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = range.len() / 2;
    range.select_nth_unstable_by(mid, |&a, &b| centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]));
    mid
}

/// Slab test: does the ray meet the box for some t in [t_min, t_max] (widened by rounding)?
#[inline]
fn hit_box(lo: Vec3, hi: Vec3, origin: Vec3, inv_dir: Vec3, t_min: f32, t_max: f32) -> bool {
    let mut near = t_min;
    let mut far = t_max;
    for axis in 0..3 {
        let t1 = (lo[axis] - origin[axis]) * inv_dir[axis];
        let t2 = (hi[axis] - origin[axis]) * inv_dir[axis];
        let (t_in, t_out) = if t1 <= t2 {
            (t1, t2)
        } else if t2 < t1 {
            (t2, t1)
        } else {
            // NaN: 0·∞, a ray parallel to this slab starting on one of its planes, so inside
            // the (closed) slab for every t: no constraint. (Parallel and outside gives ±∞ on
            // both sides, which culls as it should.)
            continue;
        };
        near = near.max(t_in);
        far = far.min(t_out);
    }
    // -∞ + ∞ = NaN compares false: a box behind at infinity stays culled
    near <= far + far.abs() * SLAB_PAD
}

/// Two-sided Möller–Trumbore: does the ray hit the triangle for t in (t_min, t_max)?
#[inline]
fn hit_triangle(tri: &Tri, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
    triangle_t(tri, origin, dir, t_min, t_max).is_some()
}

/// Two-sided Möller–Trumbore: (t, u, v) where the ray meets the triangle for t in (t_min, t_max).
#[inline]
fn triangle_t(tri: &Tri, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<(f32, f32, f32)> {
    let p = dir.cross(tri.e2);
    let det = tri.e1.dot(p);
    // either sign: both windings are hit; 0 is a ray in the triangle's plane
    if det == 0.0 {
        return None;
    }
    let inv_det = 1.0 / det;
    let s = origin - tri.v0;
    let u = s.dot(p) * inv_det;
    // written so that NaN (∞·0 from a subnormal det) rejects
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(tri.e1);
    let v = dir.dot(q) * inv_det;
    if !(v >= 0.0 && u + v <= 1.0) {
        return None;
    }
    let t = tri.e2.dot(q) * inv_det;
    (t > t_min && t < t_max).then_some((t, u, v))
}

/// Does the ray meet the sphere's surface for some t in (t_min, t_max)? A ray from inside
/// counts only where it exits within the interval.
#[inline]
fn hit_sphere(s: &Sphere, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> bool {
    sphere_t(s, origin, dir, t_min, t_max).is_some()
}

/// The nearest t in (t_min, t_max) where the ray meets the sphere's surface.
#[inline]
fn sphere_t(s: &Sphere, origin: Vec3, dir: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
    // |o + t·d − c|² = r²  ⇔  a t² + 2 b t + c = 0 (a = 1 for a unit dir, kept for safety)
    let oc = origin - s.centre;
    let a = dir.length_squared();
    let b = oc.dot(dir);
    let c = oc.length_squared() - s.radius_sq;
    let disc = b * b - a * c;
    if disc.is_nan() || disc < 0.0 || a == 0.0 {
        return None;
    }
    let root = disc.sqrt();
    let t0 = (-b - root) / a;
    let t1 = (-b + root) / a;
    [t0, t1].into_iter().find(|&t| t > t_min && t < t_max)
}

/// Tangents b1, b2 with (b1, b2, n) a right-handed orthonormal basis, branchless and without
/// the singularity of cross-product constructions (Duff et al. 2017, "Building an Orthonormal
/// Basis, Revisited").
pub(crate) fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// ceil(sqrt(s)), exact for every u32.
pub(crate) fn ceil_sqrt(s: u32) -> u32 {
    let s = u64::from(s);
    let mut k = (s as f64).sqrt().ceil() as u64;
    while k * k < s {
        k += 1;
    }
    while k > 0 && (k - 1) * (k - 1) >= s {
        k -= 1;
    }
    k as u32
}

/// splitmix64 (Steele, Lea & Flood 2014): tiny, fast, and good enough for jitter.
struct SplitMix64(u64);

impl SplitMix64 {
    /// The seed is hashed first, so consecutive seeds (point indices) start far apart.
    fn new(seed: u64) -> SplitMix64 {
        SplitMix64(mix64(seed ^ 0x6A09_E667_F3BC_C909))
    }

    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        mix64(self.0)
    }

    /// Uniform in [0, 1): the top 24 bits, so every value is exact in f32.
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }
}

fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rays_sphere_tests_grow_with_the_log_of_the_sphere_count() {
        // 64 × 64 small spheres on a grid, rays straight down and slanted: a ray tests the
        // spheres of the leaves it meets, not every sphere (a bake of 4096 small spheres took
        // 154 s testing them all, 8.7 s through the BVH: docs/reliability.md)
        let spheres: Vec<(Vec3, f32)> =
            (0..4096).map(|i| (Vec3::new((i % 64) as f32, 0.0, (i / 64) as f32), 0.2)).collect();
        let bvh = Bvh::new(&[], &spheres);
        let mut worst = 0;
        for k in 0..200 {
            let origin = Vec3::new((k * 37 % 64) as f32 + 0.1, 5.0, (k * 11 % 64) as f32 + 0.3);
            let dir = Vec3::new(0.3 * ((k % 7) as f32 - 3.0), -1.0, 0.2).normalize();
            let mut tested = 0;
            walk(&bvh.sphere_nodes, origin, dir, 1e-4, f32::INFINITY, |leaf, _| {
                tested += leaf.len();
                false
            });
            worst = worst.max(tested);
            // and the walk finds what testing every sphere finds
            let brute = spheres
                .iter()
                .filter_map(|&(c, r)| {
                    sphere_t(&Sphere { centre: c, radius_sq: r * r, id: 0 }, origin, dir, 1e-4, f32::INFINITY)
                })
                .fold(f32::INFINITY, f32::min);
            let got = bvh.closest(origin, dir, 1e-4, f32::INFINITY).map_or(f32::INFINITY, |h| h.t);
            assert_eq!(got, brute, "ray {k}");
            assert_eq!(bvh.occluded(origin, dir, 1e-4, f32::INFINITY), brute.is_finite(), "ray {k}");
        }
        assert!(worst < 4096 / 8, "a ray tested {worst} of 4096 spheres");
    }

    #[test]
    fn closest_hit_finds_the_nearest_of_spheres_and_triangles() {
        // a sphere at z = 5 and a triangle wall at z = 3, both on the ray along +z
        let wall = [[Vec3::new(-1.0, -1.0, 3.0), Vec3::new(1.0, -1.0, 3.0), Vec3::new(0.0, 1.0, 3.0)]];
        let occ = Bvh::new(&wall, &[(Vec3::new(0.0, 0.0, 5.0), 1.0)]);
        let hit = occ.closest(Vec3::ZERO, Vec3::Z, 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.prim, Prim::Triangle(0));
        assert!((hit.t - 3.0).abs() < 1e-5 && (hit.normal + Vec3::Z).length() < 1e-5, "{hit:?}");
        // past the wall the sphere is first, its outward normal towards the ray
        let hit = occ.closest(Vec3::new(0.0, 0.0, 3.5), Vec3::Z, 0.0, f32::INFINITY).unwrap();
        assert_eq!(hit.prim, Prim::Sphere(0));
        assert!((hit.t - 0.5).abs() < 1e-5 && (hit.normal + Vec3::Z).length() < 1e-5, "{hit:?}");
        // the barycentrics locate the hit: (0, 0.5) is halfway up to the third corner
        let hit = occ.closest(Vec3::new(0.0, 0.0, 0.0), Vec3::Z, 0.0, 10.0).unwrap();
        let (u, v) = hit.uv;
        let p = wall[0][0] * (1.0 - u - v) + wall[0][1] * u + wall[0][2] * v;
        assert!((p - Vec3::new(0.0, 0.0, 3.0)).length() < 1e-5, "{p}");
        // agrees with the any-hit query on random rays
        let mut rng = SplitMix64::new(3);
        for _ in 0..500 {
            let o = rand_vec(&mut rng, -4.0, 8.0);
            let d = rand_unit(&mut rng).normalize();
            assert_eq!(occ.closest(o, d, 0.0, f32::INFINITY).is_some(), occ.occluded(o, d, 0.0, f32::INFINITY));
        }
    }

    fn rand_vec(rng: &mut SplitMix64, lo: f32, hi: f32) -> Vec3 {
        let mut c = || lo + (hi - lo) * rng.next_f32();
        Vec3::new(c(), c(), c())
    }

    fn rand_unit(rng: &mut SplitMix64) -> Vec3 {
        loop {
            let v = rand_vec(rng, -1.0, 1.0);
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }

    fn brute_force(occ: &Bvh, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> bool {
        occ.tris.iter().any(|t| hit_triangle(t, o, d, t_min, t_max))
    }

    /// Triangulated UV sphere, every vertex on the sphere.
    fn uv_sphere(centre: Vec3, r: f32, segments: u32, rings: u32) -> Vec<[Vec3; 3]> {
        let vertex = |i: u32, j: u32| {
            let theta = std::f32::consts::PI * j as f32 / rings as f32;
            let phi = std::f32::consts::TAU * i as f32 / segments as f32;
            centre + r * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
        };
        let mut tris = Vec::new();
        for j in 0..rings {
            for i in 0..segments {
                let (a, b) = (vertex(i, j), vertex(i + 1, j));
                let (c, d) = (vertex(i, j + 1), vertex(i + 1, j + 1));
                // the caps' quads have one collapsed edge: one of the two triangles is
                // degenerate there and gets skipped
                tris.push([a, c, d]);
                tris.push([a, d, b]);
            }
        }
        tris
    }

    fn ground_quad(half: f32) -> Vec<[Vec3; 3]> {
        let a = Vec3::new(-half, 0.0, -half);
        let b = Vec3::new(half, 0.0, -half);
        let c = Vec3::new(half, 0.0, half);
        let d = Vec3::new(-half, 0.0, half);
        vec![[a, b, c], [a, c, d]]
    }

    #[test]
    fn bvh_matches_brute_force() {
        let mut rng = SplitMix64::new(7);
        let mut tris = Vec::new();
        for i in 0..500 {
            let c = rand_vec(&mut rng, -1.0, 1.0);
            if i % 10 == 0 {
                // axis-aligned triangles give flat boxes
                let s = 0.3 * rng.next_f32() + 0.01;
                tris.push([c, c + Vec3::X * s, c + Vec3::Z * s]);
            } else {
                tris.push([
                    c + rand_vec(&mut rng, -0.3, 0.3),
                    c + rand_vec(&mut rng, -0.3, 0.3),
                    c + rand_vec(&mut rng, -0.3, 0.3),
                ]);
            }
        }
        let occ = Bvh::new(&tris, &[]);
        assert_eq!(occ.triangle_count(), 500);
        assert!(occ.nodes.len() > 100, "a real tree: {} nodes", occ.nodes.len());
        let axes = [Vec3::X, Vec3::Y, Vec3::Z, -Vec3::X, -Vec3::Y, -Vec3::Z];
        let (mut hits, mut misses) = (0, 0);
        for i in 0..2000 {
            let o = rand_vec(&mut rng, -1.5, 1.5);
            let d = if i % 8 == 0 {
                // zero direction components: the ∞ inverse path of the slab test
                axes[i / 8 % 6]
            } else {
                rand_unit(&mut rng)
            };
            let (t_min, t_max) = match i % 3 {
                0 => (0.0, f32::INFINITY),
                1 => (0.0, 3.0 * rng.next_f32()),
                _ => (rng.next_f32(), 1.0 + 2.0 * rng.next_f32()),
            };
            let expected = brute_force(&occ, o, d, t_min, t_max);
            assert_eq!(occ.occluded(o, d, t_min, t_max), expected, "ray {i}: {o} + t·{d}, t in ({t_min}, {t_max})");
            if expected {
                hits += 1;
            } else {
                misses += 1;
            }
        }
        // both outcomes well represented, so the comparison means something
        assert!(hits > 200 && misses > 200, "{hits} hits, {misses} misses");
    }

    #[test]
    fn axis_parallel_ray_on_a_box_face() {
        // the ray runs in the plane x = 0, which is the box's min-x face, and meets the
        // triangle's edge lying in that plane: (min.x − o.x)·∞ is 0·∞ = NaN in the slab test
        let occ = Bvh::new(&[[Vec3::ZERO, Vec3::X, Vec3::new(0.0, 1.0, 1.0)]], &[]);
        let (o, d) = (Vec3::new(0.0, 0.25, -1.0), Vec3::Z);
        assert!(brute_force(&occ, o, d, 0.0, f32::INFINITY));
        assert!(occ.occluded(o, d, 0.0, f32::INFINITY));
        // parallel and outside the slab: culled
        assert!(!occ.occluded(Vec3::new(-0.1, 0.25, -1.0), d, 0.0, f32::INFINITY));
    }

    #[test]
    fn triangle_both_windings_and_interval() {
        let tri = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::Y];
        let flipped = [tri[0], tri[2], tri[1]];
        for t in [tri, flipped] {
            let occ = Bvh::new(&[t], &[]);
            let o = Vec3::new(0.0, 0.0, -2.0);
            assert!(occ.occluded(o, Vec3::Z, 0.0, f32::INFINITY));
            assert!(occ.occluded(-o, -Vec3::Z, 0.0, f32::INFINITY));
            // the hit is at t = 2: the open interval excludes it on either side
            assert!(!occ.occluded(o, Vec3::Z, 0.0, 1.9));
            assert!(!occ.occluded(o, Vec3::Z, 2.1, 5.0));
            assert!(!occ.occluded(o, -Vec3::Z, 0.0, f32::INFINITY));
            assert!(!occ.occluded(Vec3::new(2.0, 0.0, -2.0), Vec3::Z, 0.0, f32::INFINITY));
        }
    }

    #[test]
    fn sphere_roots_in_interval() {
        let occ = Bvh::new(&[], &[(Vec3::ZERO, 1.0)]);
        // from inside: the exit at t = 1 counts only if within the interval
        assert!(occ.occluded(Vec3::ZERO, Vec3::X, 0.0, f32::INFINITY));
        assert!(!occ.occluded(Vec3::ZERO, Vec3::X, 0.0, 0.9));
        // from outside: entry at 2, exit at 4
        let o = Vec3::new(-3.0, 0.0, 0.0);
        assert!(occ.occluded(o, Vec3::X, 0.0, f32::INFINITY));
        assert!(!occ.occluded(o, Vec3::X, 3.0, 3.5), "entry at 2 and exit at 4 both outside");
        assert!(occ.occluded(o, Vec3::X, 3.0, 4.5));
        assert!(occ.occluded(o, Vec3::X, 0.0, 3.0), "only the entry at 2 is inside");
        assert!(!occ.occluded(o, Vec3::X, 4.5, 9.0));
        assert!(!occ.occluded(o, -Vec3::X, 0.0, f32::INFINITY));
        assert!(!occ.occluded(Vec3::new(-3.0, 1.01, 0.0), Vec3::X, 0.0, f32::INFINITY));
    }

    #[test]
    fn sphere_above_point_analytic() {
        // a sphere of radius r at height h subtends a cap of half-angle α, sin α = r/h, around
        // the normal; its cosine-weighted share of the hemisphere is sin²α = 0.25
        let (c, r) = (Vec3::new(0.0, 1.0, 0.0), 0.5);
        let analytic = Bvh::new(&[], &[(c, r)]);
        let v = visibility(&analytic, Vec3::ZERO, Vec3::Y, 4096, 1e-4, 1);
        assert!((v - 0.75).abs() < 0.02, "analytic sphere: V = {v}");

        let mesh = Bvh::new(&uv_sphere(c, r, 64, 32), &[]);
        assert!(mesh.triangle_count() >= 64 * 30 * 2);
        let v = visibility(&mesh, Vec3::ZERO, Vec3::Y, 4096, 1e-4, 1);
        assert!((v - 0.75).abs() < 0.03, "mesh sphere: V = {v}");

        // a cap whose edge falls inside a stratum row (sin²α = 0.36): still within tolerance
        let wider = Bvh::new(&[], &[(c, 0.6)]);
        let v = visibility(&wider, Vec3::ZERO, Vec3::Y, 4096, 1e-4, 1);
        assert!((v - 0.64).abs() < 0.02, "analytic sphere, r = 0.6: V = {v}");

        // a sphere beside the point, under the horizon, occludes nothing
        let below = Bvh::new(&[], &[(Vec3::new(0.0, -1.0, 0.0), 0.5)]);
        assert_eq!(visibility(&below, Vec3::ZERO, Vec3::Y, 256, 1e-4, 1), 1.0);
    }

    #[test]
    fn ground_quad_above_and_below() {
        let occ = Bvh::new(&ground_quad(100.0), &[]);
        assert_eq!(occ.triangle_count(), 2);
        let p = Vec3::new(0.0, 1e-3, 0.0);
        let up = visibility(&occ, p, Vec3::Y, 1024, 1e-4, 3);
        assert!(up > 0.999, "nothing above: V = {up}");
        let down = visibility(&occ, p, -Vec3::Y, 1024, 1e-4, 3);
        assert!(down < 0.01, "facing the ground: V = {down}");
        // a tilted normal sees half of each: half-space occlusion of a tilted hemisphere
        let tilted = visibility(&occ, p, Vec3::X, 1024, 1e-4, 3);
        assert!((tilted - 0.5).abs() < 0.03, "tilted 90°: V = {tilted}");
    }

    #[test]
    fn bake_is_deterministic_and_thread_independent() {
        let mut tris = ground_quad(5.0);
        tris.extend(uv_sphere(Vec3::new(1.0, 0.6, 0.0), 0.5, 16, 8));
        let occ = Bvh::new(&tris, &[(Vec3::new(-1.0, 0.8, 0.5), 0.6)]);
        let mut rng = SplitMix64::new(11);
        let points: Vec<(Vec3, Vec3)> = (0..100)
            .map(|_| {
                let p = rand_vec(&mut rng, -2.0, 2.0) * Vec3::new(1.0, 0.0, 1.0);
                (p + Vec3::Y * 1e-3, (Vec3::Y + 0.5 * rand_unit(&mut rng)).normalize())
            })
            .collect();
        let calls = Mutex::new(Vec::new());
        let record = |done: usize, total: usize| calls.lock().unwrap().push((done, total));
        let a = bake_points(&occ, &points, 64, 1e-4, &record);
        let b = bake_points(&occ, &points, 64, 1e-4, &|_, _| {});
        assert_eq!(a, b);
        for (i, &(p, n)) in points.iter().enumerate() {
            let v = visibility(&occ, p, n, 64, 1e-4, i as u64);
            assert_eq!(a[i].to_bits(), v.to_bits(), "point {i}");
        }
        assert!(a.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(a.iter().any(|&v| v < 0.95), "some points are occluded");
        let calls = calls.into_inner().unwrap();
        assert_eq!(calls.last(), Some(&(100, 100)));
        assert!(calls.len() <= 101, "{} progress calls", calls.len());
        assert!(calls.iter().all(|&(d, t)| t == 100 && d <= t));

        let empty_calls = Mutex::new(Vec::new());
        let none = bake_points(&occ, &[], 64, 1e-4, &|d, t| empty_calls.lock().unwrap().push((d, t)));
        assert!(none.is_empty());
        assert_eq!(empty_calls.into_inner().unwrap(), [(0, 0)]);
    }

    #[test]
    fn degenerate_input_and_empty_occluders() {
        let nan = Vec3::new(f32::NAN, 0.0, 0.0);
        let inf = Vec3::new(0.0, f32::INFINITY, 0.0);
        let good = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let tris = [
            [Vec3::ZERO, Vec3::ZERO, Vec3::X],    // repeated vertex
            [Vec3::ZERO, Vec3::X, Vec3::X * 2.0], // collinear
            [nan, Vec3::X, Vec3::Y],              // NaN vertex
            [Vec3::ZERO, inf, Vec3::Y],           // infinite vertex
            good,
        ];
        let spheres = [(Vec3::ZERO, 0.0), (nan, 1.0), (Vec3::ZERO, f32::NAN)];
        let occ = Bvh::new(&tris, &spheres);
        assert_eq!(occ.triangle_count(), 1);
        assert!(occ.spheres.is_empty());
        assert!(occ.occluded(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 0.0, f32::INFINITY));
        assert!(!occ.occluded(Vec3::new(0.2, 0.2, 1.0), Vec3::Z, 0.0, f32::INFINITY));

        let empty = Bvh::new(&[], &[]);
        assert_eq!(empty.triangle_count(), 0);
        assert!(!empty.occluded(Vec3::ZERO, Vec3::Y, 0.0, f32::INFINITY));
        assert_eq!(visibility(&empty, Vec3::ZERO, Vec3::Y, 64, 1e-4, 0), 1.0);
        assert_eq!(bake_points(&empty, &[(Vec3::ZERO, Vec3::Y)], 16, 1e-4, &|_, _| {}), vec![1.0]);
        // only degenerate triangles: same as empty
        let all_bad = Bvh::new(&tris[..4], &[]);
        assert_eq!(all_bad.triangle_count(), 0);
        assert!(!all_bad.occluded(Vec3::ZERO, Vec3::Y, 0.0, f32::INFINITY));
        // non-finite rays and empty intervals hit nothing
        assert!(!occ.occluded(nan, -Vec3::Z, 0.0, f32::INFINITY));
        assert!(!occ.occluded(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, 2.0, 2.0));
        assert!(!occ.occluded(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, f32::NAN, 2.0));
    }

    #[test]
    fn sample_count_and_basis() {
        for (s, k) in [(0, 0), (1, 1), (2, 2), (4, 2), (5, 3), (4096, 64), (4097, 65)] {
            assert_eq!(ceil_sqrt(s), k, "ceil_sqrt({s})");
        }
        assert_eq!(ceil_sqrt(u32::MAX), 65536);
        let mut rng = SplitMix64::new(5);
        let mut normals: Vec<Vec3> = (0..200).map(|_| rand_unit(&mut rng)).collect();
        normals.extend([Vec3::Z, -Vec3::Z, Vec3::X, -Vec3::Y]);
        for n in normals {
            let (b1, b2) = orthonormal_basis(n);
            for (x, y) in [(b1, b2), (b1, n), (b2, n)] {
                assert!(x.dot(y).abs() < 1e-5, "{n}: not orthogonal");
            }
            assert!((b1.length() - 1.0).abs() < 1e-5 && (b2.length() - 1.0).abs() < 1e-5);
            assert!((b1.cross(b2) - n).length() < 1e-5, "{n}: not right-handed");
        }
        // zero samples: nothing estimated, unoccluded
        let occ = Bvh::new(&ground_quad(1.0), &[]);
        assert_eq!(visibility(&occ, Vec3::Y, -Vec3::Y, 0, 1e-4, 0), 1.0);
    }
}
