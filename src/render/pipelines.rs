//! Bind group layouts and render pipelines, built once. The same forward and background shaders
//! serve the camera view and the cube captures; captures get their own variants because they
//! render into the cube's format and their face views are mirrored (see capture.rs).

use crate::gpu::shader_module;
use crate::render::GpuVertex;
use crate::scene::LightingModel;

pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub struct Layouts {
    pub frame: wgpu::BindGroupLayout,
    pub object: wgpu::BindGroupLayout,
    pub env: wgpu::BindGroupLayout,
    /// Group 3: a surface's textures (src/render/surfaces.rs).
    pub surface: wgpu::BindGroupLayout,
}

fn uniform(binding: u32, dynamic: bool, min: u64) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(min),
        },
        count: None,
    }
}

fn texture_entry(binding: u32, view_dimension: wgpu::TextureViewDimension) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: true },
            view_dimension,
            multisampled: false,
        },
        count: None,
    }
}

fn cube_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    texture_entry(binding, wgpu::TextureViewDimension::Cube)
}

/// What `pbr` materials read beside the environment's cube: its GGX rungs (the sharp cube and
/// the rough cube array, `ibl::Ggx`) and the DFG table.
#[derive(Clone, Copy)]
pub struct PbrViews<'a> {
    pub sharp: &'a wgpu::TextureView,
    pub rough: &'a wgpu::TextureView,
    pub dfg: &'a wgpu::TextureView,
    /// The radiance cube with mips the GGX rungs are prefiltered from (the dominant light
    /// masked out): what `[render] specular_samples` reads.
    pub source: &'a wgpu::TextureView,
    /// The static probe's radiance cube, in every environment: where a live capture cannot see
    /// what a mirror's ray meets, the mirror reads the probe (shaders/forward.wgsl `parallax_dir`).
    pub probe: &'a wgpu::TextureView,
}

impl Layouts {
    pub fn new(gpu: &crate::gpu::Gpu) -> Layouts {
        let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let frame = crate::gpu::cache::bind_group_layout(
            gpu,
            &wgpu::BindGroupLayoutDescriptor {
                label: Some("frame"),
                entries: &[
                    uniform(0, true, std::mem::size_of::<super::uniforms::FrameUniform>() as u64),
                    uniform(1, false, 0),
                    wgpu::BindGroupLayoutEntry {
                        binding: 2,
                        visibility: vf,
                        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                        count: None,
                    },
                    // the live occluders, fragment stage only: visible to the vertex stage too, the
                    // Gouraud and flat pipelines (whose vertex shaders light) crashed lavapipe (Mesa 22.3)
                    wgpu::BindGroupLayoutEntry {
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ..uniform(3, false, std::mem::size_of::<super::occluders::OccluderUniform>() as u64)
                    },
                ],
            },
        );
        let object = crate::gpu::cache::bind_group_layout(
            gpu,
            &wgpu::BindGroupLayoutDescriptor {
                label: Some("object"),
                entries: &[
                    uniform(0, true, std::mem::size_of::<super::uniforms::ObjectUniform>() as u64),
                    // the planes' baked occlusion grids (docs/occlusion.md), read per pixel
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: true },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    },
                ],
            },
        );
        let env = crate::gpu::cache::bind_group_layout(
            gpu,
            &wgpu::BindGroupLayoutDescriptor {
                label: Some("environment"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: vf,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: true },
                            view_dimension: wgpu::TextureViewDimension::Cube,
                            multisampled: false,
                        },
                        count: None,
                    },
                    uniform(1, false, crate::ibl::IRRADIANCE_BYTES),
                    wgpu::BindGroupLayoutEntry {
                        binding: 2,
                        visibility: vf,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: true },
                            view_dimension: wgpu::TextureViewDimension::Cube,
                            multisampled: false,
                        },
                        count: None,
                    },
                    // the glossy cubes A and B (src/ibl/glossy.rs): binding 0 prefiltered by lobe
                    cube_entry(3),
                    cube_entry(4),
                    // `pbr` (docs/pbr.md): the GGX rungs and the DFG table
                    cube_entry(5),
                    texture_entry(6, wgpu::TextureViewDimension::CubeArray),
                    texture_entry(7, wgpu::TextureViewDimension::D2),
                    cube_entry(8),
                    // the static probe (PbrViews::probe)
                    cube_entry(9),
                ],
            },
        );
        Layouts { frame, object, env, surface: super::surfaces::layout(gpu) }
    }

    /// The environment a draw sees: a cube, its SH coefficients, the static irradiance cube and
    /// the glossy cubes (for either, any cube when there is none: it is then never sampled), and
    /// what `pbr` materials read.
    pub fn env_bind(
        &self,
        device: &wgpu::Device,
        cube: &wgpu::TextureView,
        sh: &wgpu::Buffer,
        irradiance: &wgpu::TextureView,
        glossy: [&wgpu::TextureView; 2],
        pbr: PbrViews,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("environment"),
            layout: &self.env,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(cube) },
                wgpu::BindGroupEntry { binding: 1, resource: sh.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(irradiance) },
                wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(glossy[0]) },
                wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(glossy[1]) },
                wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::TextureView(pbr.sharp) },
                wgpu::BindGroupEntry { binding: 6, resource: wgpu::BindingResource::TextureView(pbr.rough) },
                wgpu::BindGroupEntry { binding: 7, resource: wgpu::BindingResource::TextureView(pbr.dfg) },
                wgpu::BindGroupEntry { binding: 8, resource: wgpu::BindingResource::TextureView(pbr.source) },
                wgpu::BindGroupEntry { binding: 9, resource: wgpu::BindingResource::TextureView(pbr.probe) },
            ],
        })
    }
}

/// Which forward shader a draw uses: its shading mode, whether it pays for the cube lookup,
/// and whether it is an exact sphere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForwardVariant {
    Flat,
    Gouraud,
    Phong,
    PhongMirror,
    PhongGlossy,
    Sphere,
    SphereMirror,
    SphereGlossy,
}

impl ForwardVariant {
    /// An exact sphere (fs_sphere in the camera's pass).
    pub fn is_sphere(self) -> bool {
        matches!(self, ForwardVariant::Sphere | ForwardVariant::SphereMirror | ForwardVariant::SphereGlossy)
    }

    /// A mesh shaded per pixel (fs_phong).
    pub fn is_phong(self) -> bool {
        matches!(self, ForwardVariant::Phong | ForwardVariant::PhongMirror | ForwardVariant::PhongGlossy)
    }
}

/// A forward pipeline: the shader variant, the material's reflection model (the `LIGHTING`
/// pipeline constant) and the surface's sidedness and blending. Only the keys a scene's draws
/// use are built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PipelineKey {
    pub variant: ForwardVariant,
    pub lighting: LightingModel,
    /// A plane shaded per pixel: its border may be drawn by its analytic coverage.
    pub plane: bool,
    /// glTF `doubleSided`: no culling (the shader flips the normal on back faces).
    pub double_sided: bool,
    /// glTF `alphaMode` BLEND: blended over what is behind, no depth write.
    pub blend: bool,
    /// glTF `alphaMode` MASK: fragments below the cutoff are discarded (forward.wgsl
    /// `ALPHA_MASK`).
    pub mask: bool,
    /// The surface's texture slots, as bits of `Slot` (forward.wgsl `TEXTURES`).
    pub textures: u32,
}

/// Forward pipelines (one per [`PipelineKey`] the scene uses) and the background pipeline, for
/// one target.
pub struct PassPipelines {
    forward: Vec<(PipelineKey, wgpu::RenderPipeline)>,
    prepass: Vec<(PipelineKey, wgpu::RenderPipeline)>,
    interior: Vec<(PipelineKey, wgpu::RenderPipeline)>,
    pub background: wgpu::RenderPipeline,
    /// Exact spheres and planes blend their analytic coverage: they are drawn after the background, with
    /// the blended draws, back to front ([`PassPipelines::late`]).
    pub coverage: bool,
}

impl PassPipelines {
    /// The pipeline for `key`; it was built when the pipelines were, for every draw's key.
    pub fn forward(&self, key: PipelineKey) -> &wgpu::RenderPipeline {
        &self.forward.iter().find(|(k, _)| *k == key).expect("a pipeline is built for every draw's key").1
    }

    /// The depth-only pipeline drawn for `key` before the shading pass, if it has one
    /// ([`prepassed`]).
    pub fn prepass(&self, key: PipelineKey) -> Option<&wgpu::RenderPipeline> {
        self.prepass.iter().find(|(k, _)| *k == key).map(|p| &p.1)
    }

    /// The opaque draw of a covered plane's interior before the background, if `key` has one
    /// ([`interior`]).
    pub fn interior(&self, key: PipelineKey) -> Option<&wgpu::RenderPipeline> {
        self.interior.iter().find(|(k, _)| *k == key).map(|p| &p.1)
    }

    /// A draw of `key` comes after the background, back to front: it blends over what is behind
    /// it (glTF BLEND, or an exact sphere's coverage).
    pub fn late(&self, key: PipelineKey) -> bool {
        key.blend || (self.coverage && (key.variant.is_sphere() || key.plane))
    }
}

/// Does a draw of `key` get a depth prepass: its depth drawn first by a depth-only pipeline, so
/// that the shading pass shades each pixel once, not every surface the rasteriser meets on the
/// way (the helmet's forward pass about 10 % faster, docs/benchmarks.md, "The depth prepass"). Only
/// opaque `pbr` meshes shaded per pixel in the camera's pass: theirs is the costly fragment
/// shader; a cheap one costs less than drawing its depth twice; exact spheres and planes write
/// their own depth or coverage, masked and blended surfaces are not opaque where they draw, and
/// a capture face's few texels are not worth a second draw.
pub fn prepassed(key: PipelineKey, mirrored: bool) -> bool {
    !mirrored && key.variant.is_phong() && key.lighting == LightingModel::Pbr && !key.plane && !key.blend && !key.mask
}

/// Does a draw of `key` (in a pass drawing coverage) get an interior draw: a plane's border is
/// blended by its coverage after the background, but the pixels it covers whole need nothing
/// behind them. Drawn opaque before the background (shaders/forward.wgsl `PLANE_INTERIOR`: the
/// rest discarded), they keep the background from shading under them, and the late draw, with
/// the same vertices and so the same depth, fails its Less test there. The floor of
/// `assets/dynamic.toml` is half the frame (docs/benchmarks.md, "A covered plane's interior").
pub fn interior(key: PipelineKey, coverage: bool) -> bool {
    coverage && key.plane && !key.blend && !key.mask
}

/// What every forward pipeline of a pass is specialised by (WGSL `override` constants).
pub struct Specialisation {
    pub diffuse_mode: u32,
    pub samples: u32,
    pub reflection_taps: u32,
    /// `[render] specular_samples` (shaders/forward.wgsl `PBR_SAMPLES`).
    pub specular_samples: u32,
    /// `[render] rim_samples` (shaders/forward.wgsl `PBR_RIM_SAMPLES`; 0 in capture faces).
    pub rim_samples: u32,
    /// The scene has live occluders (shaders/forward.wgsl `LIVE_OCCLUSION`).
    pub live_occlusion: bool,
    /// Exact spheres write their hit's depth ([`crate::gpu::Gpu::sphere_depth`]).
    pub sphere_depth: bool,
    /// Steps of the distance-impostor lookup of live captures (`[render] parallax_steps`,
    /// shaders/forward.wgsl `parallax_dir`).
    pub parallax_steps: u32,
    /// `[render] sphere_coverage`: exact spheres of a single-sample camera pass blend their
    /// analytic coverage (shaders/forward.wgsl `COVERAGE`).
    pub sphere_coverage: bool,
}

impl PassPipelines {
    /// `mirrored`: the view flips handedness (cube faces), so front faces wind clockwise.
    /// `keys`: the draws' pipelines (duplicates are built once).
    pub fn new(
        gpu: &crate::gpu::Gpu,
        layouts: &Layouts,
        target: wgpu::TextureFormat,
        cube_format: wgpu::TextureFormat,
        mirrored: bool,
        spec: &Specialisation,
        keys: &[PipelineKey],
    ) -> PassPipelines {
        let samples = spec.samples;
        // exact spheres of the camera's single-sample pass blend their analytic coverage
        let coverage = !mirrored && samples == 1 && spec.sphere_coverage;
        let covered = |key: PipelineKey| coverage && (key.variant.is_sphere() || key.plane);
        let constants = |(mirror, glossy): (bool, bool), key: PipelineKey| {
            [
                ("DIFFUSE_MODE", spec.diffuse_mode as f64),
                ("MIRROR", mirror as u32 as f64),
                ("GLOSSY", glossy as u32 as f64),
                ("SAMPLES", samples as f64),
                // (a capture face holds a mirror a few texels wide: one tap of its footprint)
                ("REFLECTION_TAPS", if mirrored { 1.0 } else { spec.reflection_taps as f64 }),
                ("LIGHTING", key.lighting.gpu_code() as f64),
                ("LIVE_OCCLUSION", spec.live_occlusion as u32 as f64),
                ("SPHERE_DEPTH", spec.sphere_depth as u32 as f64),
                ("PBR_SAMPLES", spec.specular_samples as f64),
                // (a capture face shows a pbr object a few texels wide: its rim is a texel)
                ("PBR_RIM_SAMPLES", if mirrored { 0.0 } else { spec.rim_samples as f64 }),
                ("ALPHA_MASK", key.mask as u32 as f64),
                ("TEXTURES", key.textures as f64),
                ("WRITE_DISTANCE", mirrored as u32 as f64),
                // a mirror seen in a capture is small there: its own lookups stay uncorrected
                ("PARALLAX_STEPS", if mirrored { 0.0 } else { spec.parallax_steps as f64 }),
                ("COVERAGE", covered(key) as u32 as f64),
            ]
        };
        let multisample = wgpu::MultisampleState { count: samples, ..Default::default() };
        let front_face = if mirrored { wgpu::FrontFace::Cw } else { wgpu::FrontFace::Ccw };
        let forward_module = shader_module(gpu, "forward", cube_format);
        let forward_layout = crate::gpu::cache::pipeline_layout(
            gpu,
            &wgpu::PipelineLayoutDescriptor {
                label: Some("forward"),
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.object),
                    Some(&layouts.env),
                    Some(&layouts.surface),
                ],
                immediate_size: 0,
            },
        );
        let depth = |write: bool, compare| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        };
        // what a pipeline of `key` draws: its shading; its depth prepass (`prepassed`: the same
        // vertex stage, its depth written and no colour); or a covered plane's interior
        // (`interior`), opaque
        #[derive(PartialEq)]
        enum Draw {
            Shade,
            DepthPrepass,
            Interior,
        }
        let forward = |vs: &str, fs: &str, constants: &[(&str, f64)], key: PipelineKey, draw: Draw| {
            let depth_only = draw == Draw::DepthPrepass;
            let fs = if depth_only { "fs_depth" } else { fs };
            let cull_mode = if key.double_sided { None } else { Some(wgpu::Face::Back) };
            // a capture face keeps the distance of the surface behind a blended one in alpha
            let keep_alpha = wgpu::BlendComponent {
                src_factor: wgpu::BlendFactor::Zero,
                dst_factor: wgpu::BlendFactor::One,
                operation: wgpu::BlendOperation::Add,
            };
            let blend = (draw == Draw::Shade && (key.blend || covered(key))).then_some(if mirrored {
                wgpu::BlendState { color: wgpu::BlendState::ALPHA_BLENDING.color, alpha: keep_alpha }
            } else {
                wgpu::BlendState::ALPHA_BLENDING
            });
            crate::gpu::cache::render_pipeline(
                gpu,
                &wgpu::RenderPipelineDescriptor {
                    label: Some(if depth_only { "depth prepass" } else { fs }),
                    layout: Some(&forward_layout),
                    vertex: wgpu::VertexState {
                        module: &forward_module,
                        entry_point: Some(vs),
                        compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
                        buffers: &[Some(GpuVertex::layout())],
                    },
                    primitive: wgpu::PrimitiveState { cull_mode, front_face, ..Default::default() },
                    // after the prepass the depth is there: shade only the fragment that wrote it
                    depth_stencil: Some(if depth_only {
                        depth(true, wgpu::CompareFunction::Less)
                    } else if prepassed(key, mirrored) {
                        depth(false, wgpu::CompareFunction::LessEqual)
                    } else {
                        depth(!key.blend, wgpu::CompareFunction::Less)
                    }),
                    multisample,
                    fragment: Some(wgpu::FragmentState {
                        module: &forward_module,
                        entry_point: Some(fs),
                        compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
                        targets: &[Some(wgpu::ColorTargetState {
                            format: target,
                            blend,
                            write_mask: if depth_only { wgpu::ColorWrites::empty() } else { wgpu::ColorWrites::ALL },
                        })],
                    }),
                    multiview_mask: None,
                    cache: None,
                },
            )
        };
        let background_module = shader_module(gpu, "background", cube_format);
        let background_layout = crate::gpu::cache::pipeline_layout(
            gpu,
            &wgpu::PipelineLayoutDescriptor {
                label: Some("background"),
                // the forward pass's object group too, though unused: with an empty group 1 the
                // background sampled the object group's texture on lavapipe (Mesa 22.3) after a
                // forward draw, in place of its cube (a red sky under a uniform white probe)
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.object),
                    Some(&layouts.env),
                    Some(&layouts.surface),
                ],
                immediate_size: 0,
            },
        );
        let background = crate::gpu::cache::render_pipeline(
            gpu,
            &wgpu::RenderPipelineDescriptor {
                label: Some("background"),
                layout: Some(&background_layout),
                vertex: wgpu::VertexState {
                    module: &background_module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                // drawn after the local scene at the far plane: only uncovered pixels are shaded
                depth_stencil: Some(depth(false, wgpu::CompareFunction::LessEqual)),
                multisample,
                fragment: Some(wgpu::FragmentState {
                    module: &background_module,
                    entry_point: Some("fs_main"),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &[("WRITE_DISTANCE", mirrored as u32 as f64)],
                        ..Default::default()
                    },
                    targets: &[Some(target.into())],
                }),
                multiview_mask: None,
                cache: None,
            },
        );
        let mut forward_pipes: Vec<(PipelineKey, wgpu::RenderPipeline)> = Vec::new();
        let mut prepass_pipes: Vec<(PipelineKey, wgpu::RenderPipeline)> = Vec::new();
        let mut interior_pipes: Vec<(PipelineKey, wgpu::RenderPipeline)> = Vec::new();
        for &key in keys {
            if forward_pipes.iter().any(|(k, _)| *k == key) {
                continue;
            }
            // Captures draw spheres by their (bounding) mesh: seen minified in a curved mirror,
            // exact silhouettes buy nothing measurable and cost 2.5x the faces
            // (docs/antialiasing.md).
            let sphere = if mirrored { "fs_phong" } else { "fs_sphere" };
            // (MIRROR, GLOSSY); per-vertex shading reads the material's lobe itself
            let (vs, fs, mirror) = match key.variant {
                ForwardVariant::Flat => ("vs_flat", "fs_flat", (true, false)),
                ForwardVariant::Gouraud => ("vs_gouraud", "fs_gouraud", (true, false)),
                ForwardVariant::Phong => ("vs_main", "fs_phong", (false, false)),
                ForwardVariant::PhongMirror => ("vs_main", "fs_phong", (true, false)),
                ForwardVariant::PhongGlossy => ("vs_main", "fs_phong", (true, true)),
                ForwardVariant::Sphere => ("vs_main", sphere, (false, false)),
                ForwardVariant::SphereMirror => ("vs_main", sphere, (true, false)),
                ForwardVariant::SphereGlossy => ("vs_main", sphere, (true, true)),
            };
            let c = constants(mirror, key);
            forward_pipes.push((key, forward(vs, fs, &c, key, Draw::Shade)));
            if prepassed(key, mirrored) {
                prepass_pipes.push((key, forward(vs, fs, &c, key, Draw::DepthPrepass)));
            }
            if interior(key, coverage) {
                let mut c = c.to_vec();
                c.push(("PLANE_INTERIOR", 1.0));
                interior_pipes.push((key, forward(vs, fs, &c, key, Draw::Interior)));
            }
        }
        PassPipelines { forward: forward_pipes, prepass: prepass_pipes, interior: interior_pipes, background, coverage }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(variant: ForwardVariant, lighting: LightingModel) -> PipelineKey {
        PipelineKey { variant, lighting, plane: false, double_sided: false, blend: false, mask: false, textures: 0 }
    }

    /// Only an opaque covered plane has an interior draw: a sphere's coverage is its whole disc's
    /// ray cast, a blended or masked surface is not opaque where it draws, and without coverage
    /// (MSAA, capture faces) the plane is drawn opaque before the background anyway.
    #[test]
    fn only_opaque_covered_planes_get_an_interior_draw() {
        let plane = PipelineKey { plane: true, ..key(ForwardVariant::Phong, LightingModel::Lambert) };
        assert!(interior(plane, true));
        assert!(!interior(plane, false), "no coverage");
        assert!(!interior(PipelineKey { blend: true, ..plane }, true), "blended");
        assert!(!interior(PipelineKey { mask: true, ..plane }, true), "masked");
        assert!(!interior(key(ForwardVariant::Sphere, LightingModel::Lambert), true), "a sphere");
        assert!(!interior(key(ForwardVariant::Phong, LightingModel::Pbr), true), "a mesh");
    }

    /// The prepass is drawn only where its depth is the shading pass's and the shading is costly.
    #[test]
    fn only_opaque_pbr_meshes_of_the_camera_get_a_depth_prepass() {
        let pbr = key(ForwardVariant::Phong, LightingModel::Pbr);
        assert!(prepassed(pbr, false));
        assert!(!prepassed(pbr, true), "capture faces");
        assert!(!prepassed(PipelineKey { blend: true, ..pbr }, false), "blended");
        assert!(!prepassed(PipelineKey { mask: true, ..pbr }, false), "masked: the cutoff discards");
        assert!(!prepassed(PipelineKey { plane: true, ..pbr }, false), "a plane's coverage");
        assert!(
            !prepassed(key(ForwardVariant::Sphere, LightingModel::Pbr), false),
            "exact spheres write their own depth"
        );
        assert!(!prepassed(key(ForwardVariant::Gouraud, LightingModel::Pbr), false), "per-vertex shading");
        assert!(!prepassed(key(ForwardVariant::Phong, LightingModel::Lambert), false), "a cheap shader");
    }
}
