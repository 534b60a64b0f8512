//! Helpers shared by the integration tests: temp folders, scene rendering, camera rays, and a
//! CPU port of the lighting in shaders/common.wgsl (eq. 5-8) for reference values.
#![allow(dead_code)]

use glam::{Vec3, Vec4Swizzles};
use ibl::gpu::Gpu;
use ibl::scene::{Camera, LightKind, LightingModel, Material, Scene};
use ibl::session::{Frame, Session};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

pub fn asset(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets").join(rel)
}

/// A fresh, empty folder under target/test-tmp.
pub fn temp_dir(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-tmp").join(format!(
        "{name}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

pub fn gpu() -> Gpu {
    Gpu::new().expect("a Vulkan adapter (lavapipe: apt-get install mesa-vulkan-drivers)")
}

/// A device that cannot filter Rgba32Float textures (as some GPUs cannot): the renderer falls
/// back to Rgba16Float cubes and chains, and reads the frame without bilinear samples.
pub fn gpu_without_float32_filtering() -> Gpu {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::VULKAN);
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).expect("an adapter");
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_features: ibl::gpu::wanted_features(&adapter) - wgpu::Features::FLOAT32_FILTERABLE,
        ..Default::default()
    }))
    .unwrap();
    Gpu::from_device(&adapter, device, queue)
}

/// Write `toml` as scene.toml in a fresh folder and return its path.
pub fn write_scene(name: &str, toml: &str) -> PathBuf {
    let path = temp_dir(name).join("scene.toml");
    std::fs::write(&path, toml).unwrap();
    path
}

pub fn render(gpu: &Gpu, scene_path: &Path) -> (Session, Frame) {
    let mut session = Session::load(gpu, scene_path, None).unwrap_or_else(|e| panic!("{e:#}"));
    let (frame, _) = session.render(gpu).unwrap();
    (session, frame)
}

pub fn render_toml(gpu: &Gpu, name: &str, toml: &str) -> (Session, Frame) {
    render(gpu, &write_scene(name, toml))
}

/// World-space ray through the centre of pixel (x, y) (row 0 on top).
pub fn camera_ray(cam: &Camera, x: u32, y: u32) -> (Vec3, Vec3) {
    camera_ray_at(cam, x as f32 + 0.5, y as f32 + 0.5)
}

/// World-space ray through image position (px, py) in pixels from the top-left corner.
pub fn camera_ray_at(cam: &Camera, px: f32, py: f32) -> (Vec3, Vec3) {
    let inv = (cam.proj() * cam.view()).inverse();
    let ndc_x = 2.0 * px / cam.width as f32 - 1.0;
    let ndc_y = 1.0 - 2.0 * py / cam.height as f32;
    let near = inv * glam::Vec4::new(ndc_x, ndc_y, 0.0, 1.0);
    let far = inv * glam::Vec4::new(ndc_x, ndc_y, 1.0, 1.0);
    let (near, far) = (near.xyz() / near.w, far.xyz() / far.w);
    (cam.position, (far - near).normalize())
}

/// Nearest positive hit of a ray with a sphere.
pub fn hit_sphere(o: Vec3, d: Vec3, c: Vec3, r: f32) -> Option<f32> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.dot(oc) - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// Möller–Trumbore: (t, barycentrics of v1, v2) of a ray–triangle hit.
pub fn hit_triangle(o: Vec3, d: Vec3, v: [Vec3; 3]) -> Option<(f32, f32, f32)> {
    let e1 = v[1] - v[0];
    let e2 = v[2] - v[0];
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det.abs() < 1e-12 {
        return None;
    }
    let s = o - v[0];
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let w = d.dot(q) / det;
    let t = e2.dot(q) / det;
    (u >= 0.0 && w >= 0.0 && u + w <= 1.0 && t > 0.0).then_some((t, u, w))
}

/// CPU port of `shade` without IBL: ambient + Σ lights (eq. 5-8).
pub fn shade_direct(scene: &Scene, m: &Material, p: Vec3, n: Vec3) -> Vec3 {
    let n = n.normalize();
    let v = (scene.camera.position - p).normalize();
    let mut c = m.ambient * scene.ambient;
    for light in &scene.lights {
        let (l, atten) = match light.kind {
            LightKind::Directional { direction } => (-direction.normalize(), 1.0),
            LightKind::Point { position } => {
                let to = position - p;
                let dist = to.length();
                let k = light.attenuation;
                (to / dist, 1.0 / (k.x + k.y * dist + k.z * dist * dist))
            }
        };
        let ndl = n.dot(l);
        if ndl <= 0.0 {
            continue;
        }
        let radiance = light.color * atten;
        if m.pbr() {
            c += std::f32::consts::PI * radiance * pbr_brdf(m, n, v, l) * ndl;
            continue;
        }
        c += m.diffuse * radiance * ndl;
        let spec = match m.lighting {
            LightingModel::Pbr => unreachable!("handled above"),
            LightingModel::Lambert => 0.0,
            LightingModel::Phong => (-l - 2.0 * n.dot(-l) * n).dot(v).max(0.0).powf(m.shininess),
            LightingModel::BlinnPhong => n.dot((l + v).normalize()).max(0.0).powf(m.shininess),
        };
        c += m.specular * radiance * spec;
    }
    c
}

/// glTF's metallic-roughness BRDF f(l, v) (common.wgsl `pbr_brdf_cos` without n·l), with the
/// forward pass's energy compensation and its α floor for point lights.
pub fn pbr_brdf(m: &Material, n: Vec3, v: Vec3, l: Vec3) -> Vec3 {
    use ibl::ibl::dfg::{dfg, ggx_d, smith_visibility};
    let a = m.roughness * m.roughness;
    let nv = n.dot(v).clamp(1e-4, 1.0);
    let h = (l + v).normalize();
    let f0 = Vec3::splat(m.dielectric_f0()).lerp(m.base_color, m.metallic);
    let c_diff = m.base_color * (1.0 - m.metallic);
    let fc = (1.0 - v.dot(h).max(0.0)).powi(5);
    let f = f0 + (Vec3::ONE - f0) * fc;
    let [ta, tb, _, _] = dfg(nv, m.roughness, 1024);
    let compensation = Vec3::ONE + f0 * (1.0 / (ta + tb).max(1e-3) - 1.0);
    let spec = f * ggx_d(n.dot(h).max(0.0), a.max(0.002)) * smith_visibility(n.dot(l), nv, a) * compensation;
    (Vec3::ONE - f) * c_diff / std::f32::consts::PI + spec
}

pub fn rgb(p: [f32; 4]) -> Vec3 {
    Vec3::new(p[0], p[1], p[2])
}

pub fn luminance(c: Vec3) -> f32 {
    0.2126 * c.x + 0.7152 * c.y + 0.0722 * c.z
}
