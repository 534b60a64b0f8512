//! Baked light from the local scene (`[render] local_light = true` with `occlusion = "baked"`;
//! docs/occlusion.md): what the neighbours change in the diffuse light a static point receives.
//!
//! The forward pass lights a diffuse point with the probe's irradiance E_env(n) (SH or the
//! irradiance map), as if nothing stood around it. The truth (one bounce off the neighbours)
//! replaces the environment by what a ray meets wherever it meets something:
//!
//! ```text
//! E(p, n) = ∫ L(p, ω) (n·ω) dω = E_env(n) + ΔE(p, n),
//! ΔE(p, n) = ∫_{ω hits} (L_hit(ω) − L_env(ω)) (n·ω) dω
//! ```
//!
//! so the bake stores ΔE per point, the forward pass adds it to E_env(n), and only the rays that
//! hit something carry noise (the open sky is exact). With cosine-weighted rays (pdf (n·ω)/π)
//! the estimator is ΔE ≈ π/N Σ_hits (L_hit − L_env). Under SH irradiance, E_env(n) is the SH's,
//! not the probe's: ΔE adds E_exact(n) − E_sh(n), tabulated over normals once per probe from a
//! brute-force convolution, so the SH's ringing is corrected too, without Monte-Carlo noise.
//! (Estimating that part with the rays instead, π/N Σ (L − L_sh) over the open ones, is further
//! off at the same ray count: docs/occlusion.md, "Estimators tried".)
//!
//! L_hit is what the hit surface sends back, evaluated as the forward pass would shade it:
//! ambient + the lights' diffuse term (unshadowed) + albedo · E_hit/π, blended by
//! `reflectivity` with what its mirror reflection sees — traced once more (so a mirror shows the
//! ground and the sky), the second surface taken without its own reflection. E_hit is the hit
//! point's irradiance as baked so far: in the first pass V · E_env(n_hit), V from the occlusion
//! bake that runs first (the AO approximation), in each later pass E_env + the previous pass's
//! ΔE (src/bake/mod.rs runs three: one more bounce each). Left out: the lights' specular terms and
//! shadows, and a mirror's reflection seen from a second surface.
//!
//! Environment radiance along a ray is the probe's bilinear lookup (rotation and intensity
//! applied as the GPU's probe_to_cube does), without the probe's dominant light: the GPU takes
//! that light (a small sun, or Grace Cathedral's three texels of 29 % of the power) out of the
//! SH and shades it as a directional light, and so does the bake, through a CPU twin of the
//! GPU's rule. A ray that met the sun would otherwise speckle the bake; the price is that the
//! dominant light casts no baked shadow. What a single ray sees is also capped at 50 × the sky's
//! mean luminance (smaller bright lights, such as ceiling lamps, would speckle it the same way);
//! the SH and the brute-force irradiance are not capped, so that ΔE corrects what the GPU has.
//! (Capping those too biases a probe whose power sits in a few texels, such as Grace Cathedral's:
//! docs/occlusion.md, "Diffuse light from the local scene".)
//!
//! Each ray stands for a beam of 2π/k² of the hemisphere (a ray cone, √(2π)/k wide), and the
//! environment it subtracts, or meets after a mirror, is the probe averaged over that beam: a
//! box-filtered lat-long pyramid of the capped radiance, looked up trilinearly
//! ([`Environment::radiance_cone`]). A curved mirror widens the beam by twice the normal's
//! turn across it (1 + 2t/r on an exact sphere; meshes are taken as flat), so the ground under a
//! mirror sphere sees the wide average the mirror really sends it, not one texel of the room per
//! ray, which would blotch the ground and mottle a diffuse neighbour (docs/occlusion.md, "Ray
//! cones", has the figures).

use glam::Vec3;
use std::f32::consts::PI;

use super::occlusion::{ceil_sqrt, cosine_direction, orthonormal_basis, strata, Bvh, Hit, Prim};
use crate::probe::sample::EnvProbe;
use crate::scene::{Light, LightKind, Material, Mesh};

/// Per-ray cap on the environment's luminance, in multiples of the sky's mean
/// ([`Environment::radiance`]).
const RAY_CAP: f32 = 50.0;

/// The probe as the bake sees it: radiance along a world direction, its order-2 SH irradiance
/// (the CPU twin of sh_project.wgsl + `env_irradiance` in common.wgsl, dominant light included)
/// and its brute-force irradiance.
pub struct Environment {
    probe: EnvProbe,
    cos: f32,
    sin: f32,
    intensity: f32,
    /// Radiance SH coefficients in the order of [`crate::ibl::sh_basis`].
    sh: [Vec3; 9],
    /// The dominant light as the GPU takes it out of the SH (src/ibl/dominant.rs): its
    /// direction, the cosine of its cone, and its irradiance at normal incidence.
    light: Option<(Vec3, f32, Vec3)>,
    /// Luminance a ray's environment radiance is capped at ([`Environment::radiance`]).
    ray_cap: f32,
    /// E_exact(n), the brute-force irradiance, on a CORR_W × CORR_H lat-long grid of normals.
    exact: Vec<Vec3>,
    /// [`Environment::radiance`] box-filtered into a lat-long pyramid (PYRAMID_H rows at level
    /// 0, halved per level): what a wide ray cone sees ([`Environment::radiance_cone`]).
    pyramid: Vec<(u32, u32, Vec<Vec3>)>,
}

/// Rows of the pyramid's finest level: its texels are π/128 wide, below which a cone takes the
/// probe's own lookup.
const PYRAMID_H: u32 = 128;

const CORR_W: u32 = 64;
const CORR_H: u32 = 32;

impl Environment {
    /// `rotation_y_deg` and `intensity` as in `[probe]`; `dominant_light` as `[render]`'s: the
    /// GPU then takes the probe's dominant light out of its SH and shades it as a directional
    /// light, and so does this (a CPU twin of the rule on a `face`² cube level, the face the GPU
    /// projects), so that ΔE corrects the SH the GPU has and no ray samples the sun.
    pub fn new(probe: EnvProbe, rotation_y_deg: f32, intensity: f32, dominant_light: bool, face: u32) -> Environment {
        let a = rotation_y_deg.to_radians();
        let mut env = Environment {
            probe,
            cos: a.cos(),
            sin: a.sin(),
            intensity,
            sh: [Vec3::ZERO; 9],
            light: None,
            ray_cap: f32::INFINITY,
            exact: Vec::new(),
            pyramid: Vec::new(),
        };
        if dominant_light {
            env.light = env.find_dominant_light(face.max(1));
        }
        // the SH and the brute-force irradiance of what the rays see: one probe for all of ΔE
        env.sh = env.project();
        let mean = env.sh[0].dot(Vec3::new(0.2126, 0.7152, 0.0722)) * 0.282095;
        env.ray_cap = RAY_CAP * mean.max(f32::MIN_POSITIVE);
        env.exact = env.tabulate_irradiance();
        env.pyramid = env.build_pyramid();
        env
    }

    /// The dominant light as this twin of the GPU's rule takes it out: its direction, the cosine
    /// of its cone and its irradiance at normal incidence (tests/occlusion.rs holds it against
    /// the light the GPU finds).
    pub fn dominant_light(&self) -> Option<(Vec3, f32, Vec3)> {
        self.light
    }

    /// The capped radiance on a 2H × H lat-long grid, then 2 × 2 box averages (weighted by the
    /// cells' solid angles) down to 4 × 2.
    fn build_pyramid(&self) -> Vec<(u32, u32, Vec<Vec3>)> {
        let (w, h) = (2 * PYRAMID_H, PYRAMID_H);
        let base: Vec<Vec3> = latlong_cells(w, h).map(|(d, _)| self.radiance(d)).collect();
        let mut levels = vec![(w, h, base)];
        while levels.last().is_some_and(|l| l.1 > 2) {
            let (w, h, src) = levels.last().unwrap();
            let (w2, h2) = (w / 2, h / 2);
            let weight = |j: u32| ((j as f32 + 0.5) / *h as f32 * PI).sin();
            let mut dst = Vec::with_capacity((w2 * h2) as usize);
            for j in 0..h2 {
                let (a, b) = (weight(2 * j), weight(2 * j + 1));
                for i in 0..w2 {
                    let at = |jj: u32, ii: u32| src[(jj * w + ii) as usize];
                    let top = at(2 * j, 2 * i) + at(2 * j, 2 * i + 1);
                    let bottom = at(2 * j + 1, 2 * i) + at(2 * j + 1, 2 * i + 1);
                    dst.push((top * a + bottom * b) / (2.0 * (a + b)));
                }
            }
            levels.push((w2, h2, dst));
        }
        levels
    }

    /// The environment averaged over a cone of directions `width` radians wide about d: the
    /// probe's own lookup below the pyramid's finest texel, else a trilinear lookup in it.
    /// One ray that stands for a wide beam (after a curved mirror) then sees the beam's
    /// average instead of one texel of it, which would speckle the bake.
    pub fn radiance_cone(&self, d: Vec3, width: f32) -> Vec3 {
        let texel = PI / PYRAMID_H as f32;
        if !(width > texel) {
            return self.radiance(d);
        }
        let lod = (width / texel).log2().min((self.pyramid.len() - 1) as f32);
        let l0 = lod.floor() as usize;
        let l1 = (l0 + 1).min(self.pyramid.len() - 1);
        let d = d.normalize_or_zero();
        let theta = d.y.clamp(-1.0, 1.0).acos();
        let phi = d.z.atan2(d.x).rem_euclid(2.0 * PI);
        let sample = |(w, h, texels): &(u32, u32, Vec<Vec3>)| {
            let x = phi / (2.0 * PI) * *w as f32 - 0.5;
            let y = (theta / PI * *h as f32 - 0.5).clamp(0.0, (*h - 1) as f32);
            let (x0, y0) = (x.floor(), y.floor());
            let (fx, fy) = (x - x0, y - y0);
            let y1 = (y0 as u32 + 1).min(h - 1);
            let col = |xi: f32| (xi as i64).rem_euclid(*w as i64) as u32;
            let at = |yy: u32, xx: u32| texels[(yy * w + xx) as usize];
            let (c0, c1) = (col(x0), col(x0 + 1.0));
            let row = |yy: u32| at(yy, c0).lerp(at(yy, c1), fx);
            row(y0 as u32).lerp(row(y1), fy)
        };
        sample(&self.pyramid[l0]).lerp(sample(&self.pyramid[l1]), lod - l0 as f32)
    }

    /// E_exact(n) for the normals of a lat-long grid whose first and last rows are the poles
    /// (a row half a cell off a pole is tilted towards one side, which skews the value straight
    /// down where the sky meets a dark ground: docs/occlusion.md, "Diffuse light from the local
    /// scene"): the brute-force convolution of the probe with the clamped cosine, on the
    /// projection's grid.
    fn tabulate_irradiance(&self) -> Vec<Vec3> {
        let texels: Vec<(Vec3, Vec3)> =
            latlong_cells(256, 128).map(|(d, d_omega)| (d, self.sky(d) * d_omega)).collect();
        (0..CORR_H)
            .flat_map(|j| (0..CORR_W).map(move |i| (i, j)))
            .map(|(i, j)| {
                let n = polar_dir(j as f32 / (CORR_H - 1) as f32 * PI, (i as f32 + 0.5) / CORR_W as f32 * 2.0 * PI);
                texels.iter().fold(Vec3::ZERO, |e, &(d, l)| e + l * n.dot(d).max(0.0))
            })
            .collect()
    }

    /// What the SH's ringing gets wrong at n: E_exact(n) − E_sh(n), E_exact bilinear in its
    /// table (wrapping in φ, clamped in θ; the SH's term at n itself, so that E_sh + this is
    /// the table's smooth E_exact whatever the SH does between the table's normals).
    pub fn sh_correction(&self, n: Vec3) -> Vec3 {
        let theta = n.y.clamp(-1.0, 1.0).acos();
        let phi = n.z.atan2(n.x).rem_euclid(2.0 * PI);
        let y = (theta / PI * (CORR_H - 1) as f32).clamp(0.0, (CORR_H - 1) as f32);
        let x = phi / (2.0 * PI) * CORR_W as f32 - 0.5;
        let (j0, fy) = ((y as u32).min(CORR_H - 2), y - (y as u32).min(CORR_H - 2) as f32);
        let x0 = x.floor();
        let fx = x - x0;
        let i0 = (x0 as i32).rem_euclid(CORR_W as i32) as u32;
        let i1 = (i0 + 1) % CORR_W;
        let at = |i: u32, j: u32| self.exact[(j * CORR_W + i) as usize];
        let row = |j: u32| at(i0, j) * (1.0 - fx) + at(i1, j) * fx;
        row(j0) * (1.0 - fy) + row(j0 + 1) * fy - self.irradiance(n)
    }

    /// The SH projection of [`Environment::radiance`] on a 128 × 64 grid of equal angle
    /// steps, each weighted by its solid angle.
    fn project(&self) -> [Vec3; 9] {
        let mut sh = [Vec3::ZERO; 9];
        for (d, d_omega) in latlong_cells(128, 64) {
            let l = self.sky(d);
            for (c, y) in sh.iter_mut().zip(crate::ibl::sh_basis(d)) {
                *c += l * (y * d_omega);
            }
        }
        sh
    }

    /// The GPU's rule (`dominant::find`) on a cube level of the probe, each texel the mean of
    /// 2 × 2 bilinear lookups; the light's irradiance is the power inside its cone.
    fn find_dominant_light(&self, face: u32) -> Option<(Vec3, f32, Vec3)> {
        use crate::ibl::dominant;
        use crate::probe::{cube_dir, cube_texel_solid_angle};
        let n = face as usize;
        let texel_dir = |f: usize, i: usize, j: usize, sx: f32, sy: f32| {
            cube_dir(f as u32, glam::Vec2::new(i as f32 + sx, j as f32 + sy) / face as f32).normalize()
        };
        let level: Vec<[f32; 4]> = (0..6 * n * n)
            .map(|t| {
                let (f, i, j) = (t / (n * n), t % n, (t / n) % n);
                let l = [0.25f32, 0.75]
                    .iter()
                    .flat_map(|&sy| [0.25f32, 0.75].map(|sx| (sx, sy)))
                    .map(|(sx, sy)| self.radiance_all(texel_dir(f, i, j, sx, sy)))
                    .sum::<Vec3>()
                    * 0.25;
                [l.x, l.y, l.z, 1.0]
            })
            .collect();
        let light = dominant::find(&level, face)?;
        let dir = Vec3::from(light.direction);
        let cos_cone = dominant::cone_half_angle(face).cos();
        let mut e = Vec3::ZERO;
        for (t, l) in level.iter().enumerate() {
            let (f, i, j) = (t / (n * n), t % n, (t / n) % n);
            if texel_dir(f, i, j, 0.5, 0.5).dot(dir) > cos_cone {
                e += Vec3::new(l[0], l[1], l[2]) * cube_texel_solid_angle(face, i as u32, j as u32) as f32;
            }
        }
        Some((dir, cos_cone, e))
    }

    fn radiance_all(&self, d: Vec3) -> Vec3 {
        // R_y(−angle)·d: the environment turns by +angle about +Y (shaders/probe_to_cube.wgsl)
        let (c, s) = (self.cos, self.sin);
        let l = self.probe.radiance(Vec3::new(c * d.x - s * d.z, d.y, s * d.x + c * d.z)) * self.intensity;
        if l.is_finite() {
            l.max(Vec3::ZERO)
        } else {
            Vec3::ZERO
        }
    }

    /// The probe outside the dominant light's cone (zero inside it: that light is shaded as a
    /// directional light): what the SH and the brute-force irradiance integrate.
    fn sky(&self, d: Vec3) -> Vec3 {
        match self.light {
            Some((dir, cos_cone, _)) if d.normalize_or_zero().dot(dir) > cos_cone => Vec3::ZERO,
            _ => self.radiance_all(d),
        }
    }

    /// What one ray sees of the environment: [`Environment::sky`], its luminance capped at
    /// `RAY_CAP` × the sky's mean. Above the cap a texel is a small bright light that one ray
    /// in k² meets by chance: uncapped, its shadow is a speckle of −π·L/k² (the ceiling lamps
    /// of the default probe, 256 rays: dark spots all over the floor). The part above the cap
    /// is left unshadowed, as the dominant light is.
    pub fn radiance(&self, d: Vec3) -> Vec3 {
        let l = self.sky(d);
        let y = l.dot(Vec3::new(0.2126, 0.7152, 0.0722));
        if y > self.ray_cap {
            l * (self.ray_cap / y)
        } else {
            l
        }
    }

    /// What the forward pass lights a surface with unit normal n by: the SH's irradiance plus
    /// the dominant light as a directional light (common.wgsl `env_irradiance`).
    pub fn irradiance_with_light(&self, n: Vec3) -> Vec3 {
        let light = self.light.map_or(Vec3::ZERO, |(dir, _, e)| e * n.dot(dir).max(0.0));
        self.irradiance(n) + light
    }

    /// Irradiance E(n) on a surface with unit normal n from the SH (Ramamoorthi & Hanrahan
    /// 2001: Â₀ = π, Â₁ = 2π/3, Â₂ = π/4), clamped at 0 as the GPU does.
    pub fn irradiance(&self, n: Vec3) -> Vec3 {
        let y = crate::ibl::sh_basis(n);
        let band =
            [PI, 2.0 * PI / 3.0, 2.0 * PI / 3.0, 2.0 * PI / 3.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0, PI / 4.0];
        let e = (0..9).fold(Vec3::ZERO, |e, i| e + self.sh[i] * (band[i] * y[i]));
        e.max(Vec3::ZERO)
    }
}

/// Which mesh a triangle of the occluders came from, and its corners in that mesh.
#[derive(Clone, Copy, Debug)]
pub struct TriangleSource {
    /// Index into the bake's meshes.
    pub mesh: usize,
    /// The triangle's vertex indices in that mesh.
    pub corners: [u32; 3],
}

/// A static exact sphere's baked visibility, resampled from its vertices onto a 32 × 16
/// lat-long table (nearest vertex normal), so a hit reads it without a search.
struct SphereTable {
    mesh: usize,
    /// (visibility, ΔE of the previous pass) per cell.
    values: Vec<(f32, Vec3)>,
}

const TABLE_W: u32 = 32;
const TABLE_H: u32 = 16;

/// The unit direction at polar angle θ from +Y and azimuth φ from +X towards +Z.
fn polar_dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
}

/// The centres of a `w` × `h` equal-angle lat-long grid (rows from +Y down), row by row, each
/// with its cell's solid angle: the quadrature of every integral over the sphere here.
fn latlong_cells(w: u32, h: u32) -> impl Iterator<Item = (Vec3, f32)> {
    (0..h).flat_map(move |j| {
        let theta = (j as f32 + 0.5) / h as f32 * PI;
        let d_omega = (2.0 * PI / w as f32) * (PI / h as f32) * theta.sin();
        (0..w).map(move |i| (polar_dir(theta, (i as f32 + 0.5) / w as f32 * 2.0 * PI), d_omega))
    })
}

fn table_cell(d: Vec3) -> usize {
    let theta = d.y.clamp(-1.0, 1.0).acos();
    let phi = d.z.atan2(d.x).rem_euclid(2.0 * PI);
    let j = ((theta / PI * TABLE_H as f32) as u32).min(TABLE_H - 1);
    let i = ((phi / (2.0 * PI) * TABLE_W as f32) as u32).min(TABLE_W - 1);
    (j * TABLE_W + i) as usize
}

impl SphereTable {
    fn new(mesh_index: usize, mesh: &Mesh) -> SphereTable {
        if mesh.occlusion.is_empty() && mesh.local_light.is_empty() {
            return SphereTable { mesh: mesh_index, values: vec![(1.0, Vec3::ZERO); (TABLE_W * TABLE_H) as usize] };
        }
        let values = latlong_cells(TABLE_W, TABLE_H)
            .map(|(d, _)| {
                let nearest = mesh
                    .normals
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.dot(d).total_cmp(&b.1.dot(d)))
                    .map_or(0, |(k, _)| k);
                (
                    mesh.occlusion.get(nearest).copied().unwrap_or(1.0),
                    mesh.local_light.get(nearest).copied().unwrap_or(Vec3::ZERO),
                )
            })
            .collect();
        SphereTable { mesh: mesh_index, values }
    }
}

/// The static scene as the light bake traces it: the occluders, where each primitive came from,
/// and how its surface is lit.
pub struct LocalScene<'a> {
    occluders: &'a Bvh,
    triangles: Vec<TriangleSource>,
    spheres: Vec<SphereTable>,
    meshes: &'a [Mesh],
    materials: &'a [Material],
    lights: &'a [Light],
    ambient: Vec3,
    env: &'a Environment,
    offset: f32,
    baseline: Baseline,
}

/// The irradiance the forward pass adds ΔE to, which ΔE corrects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Baseline {
    /// `diffuse = "sh"`: ΔE also carries what the SH's ringing gets wrong, E_exact(n) − E_sh(n),
    /// tabulated over normals from a brute-force convolution of the probe (noise-free): E_env + ΔE
    /// is then the point's own irradiance.
    Sh,
    /// `diffuse = "irradiance-map"`: a brute-force E_env(n), taken as exact.
    Exact,
}

impl<'a> LocalScene<'a> {
    /// `triangles[i]` / `sphere_meshes[i]`: the mesh of the occluders' triangle / sphere `i`.
    /// The meshes carry their baked visibility already (`occlusion`, `occlusion_map`).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        occluders: &'a Bvh,
        triangles: Vec<TriangleSource>,
        sphere_meshes: &[usize],
        meshes: &'a [Mesh],
        materials: &'a [Material],
        lights: &'a [Light],
        ambient: Vec3,
        env: &'a Environment,
        offset: f32,
        baseline: Baseline,
    ) -> LocalScene<'a> {
        let spheres = sphere_meshes.iter().map(|&m| SphereTable::new(m, &meshes[m])).collect();
        LocalScene { occluders, triangles, spheres, meshes, materials, lights, ambient, env, offset, baseline }
    }

    /// The hit point's mesh and what is baked there: visibility and ΔE (of the previous pass;
    /// zero in the first).
    fn surface(&self, hit: &Hit, p: Vec3) -> (usize, f32, Vec3) {
        match hit.prim {
            Prim::Triangle(i) => {
                let src = self.triangles[i as usize];
                let m = &self.meshes[src.mesh];
                let (u, v) = hit.uv;
                let w = [1.0 - u - v, u, v];
                let (vis, light) = if let Some(map) = &m.occlusion_map {
                    map.baked_at(p)
                } else {
                    let vis = match m.occlusion.len() == m.positions.len() {
                        true => (0..3).map(|k| w[k] * m.occlusion[src.corners[k] as usize]).sum(),
                        false => 1.0,
                    };
                    let light = match m.local_light.len() == m.positions.len() {
                        true => (0..3).map(|k| w[k] * m.local_light[src.corners[k] as usize]).sum(),
                        false => Vec3::ZERO,
                    };
                    (vis, light)
                };
                (src.mesh, vis, light)
            }
            Prim::Sphere(i) => {
                let t = &self.spheres[i as usize];
                let (vis, light) = t.values[table_cell(hit.normal)];
                (t.mesh, vis, light)
            }
        }
    }

    /// The curvature 1/r of the surface at `hit`: an exact sphere's; a mesh is taken as flat.
    /// (Its corner normals' turn along the edges, tried, widened the creases and concave parts
    /// of a mirror Suzanne into a blur: docs/occlusion.md, "Ray cones".)
    fn curvature(&self, hit: &Hit) -> f32 {
        let mesh = match hit.prim {
            Prim::Sphere(i) => self.spheres[i as usize].mesh,
            Prim::Triangle(i) => self.triangles[i as usize].mesh,
        };
        self.meshes[mesh].sphere.map_or(0.0, |(_, r)| 1.0 / r.max(1e-6))
    }

    /// The radiance the surface `hit` sends back along −dir, shaded as the forward pass would
    /// (module docs); `reflect`: trace its mirror reflection (else the environment's). `cone`:
    /// the angular width of the beam the ray stands for (a ray cone, Akenine-Möller et al.
    /// 2019): a curved mirror widens it by twice the normal's turn across the beam, and the
    /// environment it meets is looked up that wide ([`Environment::radiance_cone`]).
    fn outgoing(&self, origin: Vec3, dir: Vec3, hit: &Hit, reflect: bool, cone: f32) -> Vec3 {
        let p = origin + dir * hit.t;
        let n = hit.normal;
        let (mesh, visibility, light) = self.surface(hit, p);
        // a `pbr` neighbour as the Phong family's nearest (docs/pbr.md, "What the bake sees")
        let m = &self.materials[self.meshes[mesh].material].phong_equivalent();
        let mut c = m.ambient * self.ambient;
        for light in self.lights {
            let (l, atten) = match light.kind {
                LightKind::Directional { direction } => (-direction.normalize_or_zero(), 1.0),
                LightKind::Point { position } => {
                    let to = position - p;
                    let d = to.length();
                    let k = light.attenuation;
                    (to / d.max(1e-6), 1.0 / (k.x + k.y * d + k.z * d * d).max(1e-6))
                }
            };
            c += m.diffuse * light.color * (atten * n.dot(l).max(0.0));
        }
        // the hit's irradiance as the forward pass will light it: V·E_env + ΔE of the previous
        // pass (the first pass has ΔE = 0, V the occlusion bake's: the AO approximation)
        let e = self.env.irradiance_with_light(n);
        c += m.diffuse * (e * visibility + light.max(-e * visibility)) / PI;
        if m.reflectivity > 0.0 {
            let r = dir - 2.0 * dir.dot(n) * n;
            let mut cone = cone * (1.0 + 2.0 * hit.t * self.curvature(hit));
            if let Some(n) = m.reflection_shininess {
                // a glossy lobe spreads the beam by its own solid angle, 2π/(n + 1) (the
                // normalised lobe's 1/peak), added to the beam's as convolved widths add
                cone = (cone * cone + 2.0 * PI / (n.max(0.0) + 1.0)).sqrt();
            }
            let seen = if reflect { self.trace(p + n * self.offset, r, cone) } else { self.env.radiance_cone(r, cone) };
            // a glossy lobe is traced as its centre ray, the environment it meets seen through
            // the widened beam; the bake's hits are seen diffusely
            c = c.lerp(seen * m.reflection_tint, m.reflectivity);
        }
        c
    }

    /// What a ray from `origin` along `dir` sees: the environment, or the first surface.
    fn trace(&self, origin: Vec3, dir: Vec3, cone: f32) -> Vec3 {
        match self.occluders.closest(origin, dir, 0.0, f32::INFINITY) {
            None => self.env.radiance_cone(dir, cone),
            Some(hit) => self.outgoing(origin, dir, &hit, false, cone),
        }
    }

    /// ΔE at point p with unit normal n (module docs), from k × k stratified cosine-weighted
    /// rays (k = ⌈√samples⌉), jittered from `seed` as the occlusion bake's; deterministic.
    pub fn delta_irradiance(&self, p: Vec3, n: Vec3, samples: u32, seed: u64) -> Vec3 {
        let n = n.normalize_or_zero();
        if samples == 0 || n == Vec3::ZERO {
            return Vec3::ZERO;
        }
        let k = ceil_sqrt(samples);
        let (b1, b2) = orthonormal_basis(n);
        let origin = p + n * self.offset;
        // each ray stands for 2π/k² of the hemisphere: a beam about √(2π)/k wide
        let cone = (2.0 * PI).sqrt() / k as f32;
        let mut sum = Vec3::ZERO;
        for (u1, u2) in strata(k, seed) {
            let dir = cosine_direction(b1, b2, n, u1, u2);
            let hit = self.occluders.closest(origin, dir, 0.0, f32::INFINITY);
            sum += match hit {
                Some(hit) => self.outgoing(origin, dir, &hit, true, cone) - self.env.radiance_cone(dir, cone),
                None => Vec3::ZERO,
            };
        }
        let mut d = sum * (PI / (k * k) as f32);
        if self.baseline == Baseline::Sh {
            d += self.env.sh_correction(n);
        }
        if d.is_finite() {
            d
        } else {
            Vec3::ZERO
        }
    }
}

/// [`LocalScene::delta_irradiance`] for every (point, normal), seed = the point's index, over
/// the machine's threads; `progress(done, total)` as in [`super::occlusion::bake_points`].
pub fn bake_points(
    scene: &LocalScene,
    points: &[(Vec3, Vec3)],
    samples: u32,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Vec<Vec3> {
    super::occlusion::parallel_map(points.len(), progress, |i| {
        let (p, n) = points[i];
        scene.delta_irradiance(p, n, samples, i as u64)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::probe::Image;

    fn uniform(c: Vec3) -> Environment {
        let img = Image { width: 16, height: 8, data: vec![c.to_array(); 128] };
        Environment::new(EnvProbe::new(crate::probe::Layout::LatLong, img).unwrap(), 0.0, 1.0, true, 32)
    }

    #[test]
    fn a_uniform_environment_gives_pi_l_irradiance() {
        let env = uniform(Vec3::new(1.0, 2.0, 0.5));
        for n in [Vec3::Y, Vec3::X, -Vec3::Z, Vec3::new(1.0, 1.0, 1.0).normalize()] {
            let e = env.irradiance(n);
            assert!((e - PI * Vec3::new(1.0, 2.0, 0.5)).abs().max_element() < 2e-3 * PI * 2.0, "{n}: {e}");
        }
    }

    #[test]
    fn sh_plus_its_correction_is_the_brute_force_irradiance() {
        // a bright sky over a dark ground and a bright patch: SH9 rings, the table fixes it
        let (w, h) = (64u32, 32u32);
        let img = Image::from_fn(w, h, |i, j| {
            let sky = if j < h / 2 { 2.0 } else { 0.02 };
            let patch = if (10..14).contains(&i) && (4..8).contains(&j) { 6.0 } else { 0.0 };
            [sky + patch, sky, sky + 0.5 * patch]
        });
        let probe = EnvProbe::new(crate::probe::Layout::LatLong, img).unwrap();
        let reference = EnvProbe::new(probe.layout(), probe.image().clone()).unwrap();
        let env = Environment::new(probe, 0.0, 1.0, false, 32);
        // brute force on a finer grid than the table's, straight from the probe
        let exact = |n: Vec3| {
            latlong_cells(512, 256)
                .fold(Vec3::ZERO, |e, (d, d_omega)| e + reference.radiance(d) * (d_omega * n.dot(d).max(0.0)))
        };
        let mut worst_sh = 0.0f32;
        for n in
            [Vec3::Y, -Vec3::Y, Vec3::X, Vec3::new(0.3, -0.8, 0.5).normalize(), Vec3::new(-0.6, 0.2, -0.7).normalize()]
        {
            let truth = exact(n);
            let sh = env.irradiance(n);
            let fixed = sh + env.sh_correction(n);
            let rel = |e: Vec3| ((e - truth).abs() / truth).max_element();
            worst_sh = worst_sh.max(rel(sh));
            assert!(rel(fixed) < 0.01, "{n}: corrected {fixed} vs {truth}");
        }
        assert!(worst_sh > 0.02, "the SH alone should ring here ({worst_sh})");
    }

    #[test]
    fn the_dominant_light_is_taken_out_as_on_the_gpu() {
        // a sky of 1 and a sun of one texel holding most of the power, straight up
        let (w, h) = (64u32, 32u32);
        let img = Image::from_fn(w, h, |i, j| if j == 0 && i == 7 { [2e5; 3] } else { [1.0; 3] });
        let probe = EnvProbe::new(crate::probe::Layout::LatLong, img).unwrap();
        let with = Environment::new(probe.clone(), 0.0, 1.0, true, 32);
        let (dir, _, e) = with.light.expect("a dominant light");
        assert!(dir.dot(Vec3::Y) > 0.99, "{dir}");
        // no ray sees it, the SH is the sky's alone (πL), and it comes back as a directional light
        assert_eq!(with.radiance(dir), Vec3::ZERO);
        assert!((with.irradiance(-Vec3::Y) - Vec3::splat(PI)).abs().max_element() < 0.05 * PI);
        let up = with.irradiance_with_light(Vec3::Y);
        assert!((up - with.irradiance(Vec3::Y) - e * dir.y).abs().max_element() < 1e-3 * e.x, "{up} {e}");
        // without the rule the sun is in the SH
        let without = Environment::new(probe, 0.0, 1.0, false, 32);
        assert!(without.light.is_none() && without.irradiance(Vec3::Y).x > 3.0 * with.irradiance(Vec3::Y).x);
    }

    /// A lat-long sky of 1 with a lamp of `value` over the texels `rows` × `cols`, and the
    /// lamp's direction (its brightest texel centre, as the probe's lookup sees it).
    fn lamp_sky(
        w: u32,
        h: u32,
        rows: std::ops::Range<u32>,
        cols: std::ops::Range<u32>,
        value: f32,
    ) -> (Environment, Vec3) {
        let img =
            Image::from_fn(w, h, |i, j| if rows.contains(&j) && cols.contains(&i) { [value; 3] } else { [1.0; 3] });
        let env = Environment::new(EnvProbe::new(crate::probe::Layout::LatLong, img).unwrap(), 0.0, 1.0, false, 32);
        let brightest = |a: &Vec3, b: &Vec3| env.radiance(*a).x.total_cmp(&env.radiance(*b).x);
        let lamp = latlong_cells(w, h).map(|(d, _)| d).max_by(brightest).unwrap();
        (env, lamp)
    }

    /// A Lambertian material of albedo `diffuse` that mirrors `reflectivity` of what it sees.
    fn material(diffuse: Vec3, reflectivity: f32) -> Material {
        Material {
            name: "m".into(),
            ambient: Vec3::ZERO,
            diffuse,
            specular: Vec3::ZERO,
            shininess: 1.0,
            reflectivity,
            reflection_shininess: None,
            reflection_tint: Vec3::ONE,
            lighting: crate::scene::LightingModel::Lambert,
            shading: crate::scene::ShadingMode::Phong,
            ..Material::default()
        }
    }

    /// A wall through `centre` facing the origin (one triangle filling nearly all of the
    /// origin's hemisphere towards it), fully visible, as the occluders and the mesh.
    fn wall(centre: Vec3) -> (Bvh, [Mesh; 1]) {
        let (b1, b2) = orthonormal_basis(-centre.normalize());
        let corners = [(-50.0, -50.0), (50.0, -50.0), (0.0, 80.0)].map(|(x, y)| b1 * x + b2 * y + centre);
        let mut mesh = Mesh::new(corners.to_vec(), vec![-centre.normalize(); 3], vec![0, 1, 2], 0, 0);
        mesh.occlusion = vec![1.0; 3];
        (Bvh::new(&[corners], &[]), [mesh])
    }

    /// ΔE at the origin, normal towards `wall`'s centre, the wall made of `mat`.
    fn wall_delta(wall: &(Bvh, [Mesh; 1]), mat: &Material, env: &Environment, samples: u32, seed: u64) -> Vec3 {
        let src = vec![TriangleSource { mesh: 0, corners: [0, 1, 2] }];
        let materials = std::slice::from_ref(mat);
        let scene = LocalScene::new(&wall.0, src, &[], &wall.1, materials, &[], Vec3::ZERO, env, 1e-4, Baseline::Exact);
        scene.delta_irradiance(Vec3::ZERO, -wall.1[0].normals[0], samples, seed)
    }

    #[test]
    fn a_wide_cone_sees_the_average_of_what_it_covers() {
        // a sky of 1 with a lamp of 4 × 2 texels of 20 (under the ray cap, not the dominant light)
        let (env, lamp) = lamp_sky(256, 128, 60..64, 10..14, 20.0);
        // a narrow cone is the probe's own lookup
        assert_eq!(env.radiance_cone(lamp, 0.01), env.radiance(lamp));
        assert!(env.radiance(lamp).x > 19.0);
        // wider ones average the lamp with the sky around it: dimmer the wider, never below the sky
        let (a, b) = (env.radiance_cone(lamp, 0.1).x, env.radiance_cone(lamp, 0.6).x);
        assert!(a < 19.0 && b < a && b > 1.0, "{a} {b}");
        // and the sphere's total is kept at every width (the pyramid's averages are weighted by
        // solid angle): Σ L_cone dω = Σ L dω within 2 %
        let total =
            |width: f32| -> f32 { latlong_cells(128, 64).map(|(d, dw)| env.radiance_cone(d, width).x * dw).sum() };
        let exact = total(0.0);
        for width in [0.05, 0.2, 0.8, 3.0] {
            assert!((total(width) / exact - 1.0).abs() < 0.02, "{width}: {} vs {exact}", total(width));
        }
        // a uniform sky is uniform at every width
        let u = uniform(Vec3::splat(2.0));
        for width in [0.0, 0.3, 10.0] {
            assert!((u.radiance_cone(Vec3::new(0.3, -0.8, 0.5), width) - Vec3::splat(2.0)).abs().max_element() < 1e-4);
        }
    }

    #[test]
    fn a_glossy_wall_sends_back_a_blurred_environment() {
        // a point facing a wall that reflects what is behind the point: a sky of 1 with a lamp
        // of 200 (under the ray cap) straight behind. Through a mirror each ray sees the lamp or
        // not, and the estimate moves with the jitter; through a wide glossy lobe (n = 2) each
        // ray sees the lamp's blurred average, and the estimate holds still.
        let (env, back) = lamp_sky(128, 64, 30..34, 94..98, 200.0);
        let wall = wall(-back);
        let spread = |mat: &Material| {
            let e: Vec<f32> = (0..16).map(|seed| wall_delta(&wall, mat, &env, 64, seed).x).collect();
            let mean = e.iter().sum::<f32>() / 16.0;
            (mean, (e.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / 16.0).sqrt())
        };
        let mirror = material(Vec3::ZERO, 1.0);
        let (m_mean, m_sd) = spread(&mirror);
        let (g_mean, g_sd) = spread(&Material { reflection_shininess: Some(2.0), ..mirror.clone() });
        assert!(g_sd < 0.25 * m_sd, "seed-to-seed spread: glossy {g_sd} vs mirror {m_sd}");
        // the lamp is spread from straight behind (where the point's cosine weights it most) to
        // its sides: less than the mirror sends, but still the lamp's (the sky alone gives 0)
        assert!(g_mean > 0.2 * m_mean && g_mean < m_mean, "{g_mean} vs {m_mean}");
        // a sharp lobe is close to the mirror
        let (s_mean, _) = spread(&Material { reflection_shininess: Some(1e5), ..mirror });
        assert!((s_mean / m_mean - 1.0).abs() < 0.05, "{s_mean} vs {m_mean}");
    }

    #[test]
    fn a_white_wall_in_a_white_world_changes_nothing() {
        // a point in front of an unoccluded white Lambertian wall (albedo 1, V = 1) under a
        // uniform white sky: the wall sends back exactly what it blocks, so ΔE = 0
        let env = uniform(Vec3::ONE);
        let wall = wall(Vec3::Z);
        let d = wall_delta(&wall, &material(Vec3::ONE, 0.0), &env, 256, 7);
        assert!(d.abs().max_element() < 0.02, "{d}");
        // a black wall takes away all it blocks: ΔE = −π·L over the hemisphere it fills
        let d = wall_delta(&wall, &material(Vec3::ZERO, 0.0), &env, 256, 7);
        assert!((d + Vec3::splat(PI)).abs().max_element() < 0.05, "{d}");
    }
}
