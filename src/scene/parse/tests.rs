use super::*;

const EXAMPLE: &str = r#"
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = 256
height = 256
[probe]
path = "probe.hdr"
layout = "latlong"
intensity = 1.0
rotation_y_deg = 0.0
[[materials]]
name = "chalk"
ambient = [0.0, 0.0, 0.0]
diffuse = [0.8, 0.8, 0.8]
specular = [0.0, 0.0, 0.0]
shininess = 32.0
reflectivity = 0.0
lighting = "phong"
shading = "phong"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "chalk"
[[lights]]
kind = "point"
position = [3.0, 3.0, 3.0]
color = [1.0, 1.0, 1.0]
"#;

const CAMERA: &str = "[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n";

fn parse(text: &str) -> Result<Scene, SceneError> {
    parse_scene(text, Path::new("scenes/a.toml"))
}

/// Parses `text`, expects an error and checks it is one line naming the file and `line`.
fn error(text: &str, line: usize) -> String {
    let e = parse(text).expect_err("should fail").to_string();
    assert!(!e.contains('\n'), "not one line: {e:?}");
    assert!(e.starts_with(&format!("scenes/a.toml:{line}: ")), "wrong file/line: {e}");
    e
}

#[test]
fn example_parses() {
    let s = parse(EXAMPLE).unwrap();
    let c = s.camera;
    assert_eq!(c.position, Vec3::new(0.0, 0.0, 4.0));
    assert_eq!((c.look_at, c.up, c.fov_y_deg, c.width, c.height), (Vec3::ZERO, Vec3::Y, 35.0, 256, 256));
    assert_eq!((c.near, c.far), (0.05, 1000.0));
    let p = s.probe.as_ref().unwrap();
    assert_eq!(p.source, ProbeSource::File(PathBuf::from("scenes/probe.hdr")));
    assert_eq!((p.layout.as_deref(), p.intensity, p.rotation_y_deg, p.cube_size), (Some("latlong"), 1.0, 0.0, None));
    assert_eq!(s.materials.len(), 1);
    let m = &s.materials[0];
    assert_eq!((m.name.as_str(), m.diffuse, m.specular, m.shininess), ("chalk", Vec3::splat(0.8), Vec3::ZERO, 32.0));
    assert_eq!((m.lighting, m.shading, m.reflectivity), (LightingModel::Phong, ShadingMode::Phong, 0.0));
    assert_eq!(s.objects.len(), 1);
    assert_eq!(s.objects[0].material, Some(0));
    assert_eq!(
        s.objects[0].shape,
        Shape::Sphere { center: Vec3::ZERO, radius: 1.0, segments: 64, rings: 32, exact: true }
    );
    assert_eq!(
        s.lights,
        vec![Light { kind: LightKind::Point { position: Vec3::splat(3.0) }, color: Vec3::ONE, attenuation: Vec3::X }]
    );
    assert_eq!(s.ambient, Vec3::ONE);
    assert_eq!(s.render, RenderSettings::default());
    assert_eq!(s.post.ev, 0.0);
    assert_eq!(s.source_hash.len(), 64);
    assert_eq!(s.source_hash, format!("{:x}", Sha256::digest(EXAMPLE.as_bytes())));
}

#[test]
fn defaults_and_optional_sections() {
    let text = format!(
        "{CAMERA}[probe]\ncolor = [0.5, 0.5, 0.5]\n[[materials]]\nname = \"m\"\n\
         [[objects]]\nshape = \"plane\"\nnormal = [0, 2, 0]\nsize = 3\nmaterial = \"m\"\n\
         [[objects]]\nshape = \"gltf\"\npath = \"/abs/x.glb\"\nscale = 2\nname = \"g\"\n\
         material_overrides = {{ Red = \"m\" }}\n\
         [[lights]]\nkind = \"directional\"\ndirection = [0, -3, 0]\ncolor = [1, 0.5, 0]\nintensity = 2\n\
         [ambient]\ncolor = [0.1, 0.2, 0.3]\n[render]\ndiffuse = \"none\"\nbackground = false\n[post]\nev = -1.5\n"
    );
    let s = parse(&text).unwrap();
    assert_eq!(s.camera.up, Vec3::Y);
    let p = s.probe.unwrap();
    assert_eq!((p.source, p.layout, p.intensity), (ProbeSource::Uniform(Vec3::splat(0.5)), None, 1.0));
    let m = &s.materials[0];
    assert_eq!(
        (m.ambient, m.diffuse, m.specular, m.shininess, m.reflectivity),
        (Vec3::ZERO, Vec3::splat(0.8), Vec3::ZERO, 32.0, 0.0)
    );
    assert_eq!((m.lighting, m.shading), (LightingModel::Phong, ShadingMode::Phong));
    assert_eq!(s.objects[0].shape, Shape::Plane { center: Vec3::ZERO, normal: Vec3::Y, size: 3.0, subdivisions: 1 });
    let Shape::Gltf { path, transform, material_override, material_overrides, .. } = &s.objects[1].shape else {
        panic!()
    };
    assert_eq!(path, Path::new("/abs/x.glb"));
    assert_eq!(*transform, Mat4::from_scale(Vec3::splat(2.0)));
    assert_eq!((*material_override, s.objects[1].material), (None, None));
    assert_eq!(material_overrides.get("Red"), Some(&0));
    assert_eq!(s.objects[1].name.as_deref(), Some("g"));
    let l = s.lights[0];
    assert_eq!(l.kind, LightKind::Directional { direction: -Vec3::Y });
    assert_eq!(l.color, Vec3::new(2.0, 1.0, 0.0));
    assert_eq!(s.ambient, Vec3::new(0.1, 0.2, 0.3));
    let explicit = crate::scene::ExplicitKeys { diffuse: true, ..Default::default() };
    assert_eq!(
        s.render,
        RenderSettings { diffuse: DiffuseMethod::None, background: false, explicit, ..Default::default() }
    );
    assert_eq!(s.post.ev, -1.5);
}

#[test]
fn minimal_scene_has_no_probe() {
    let s = parse(CAMERA).unwrap();
    assert!(s.probe.is_none() && s.objects.is_empty() && s.materials.is_empty() && s.lights.is_empty());
}

#[test]
fn faces_probe_and_gltf_transform() {
    let text = format!(
        "{CAMERA}[probe]\nfaces = [\"px.hdr\",\"nx.hdr\",\"py.hdr\",\"ny.hdr\",\"pz.hdr\",\"nz.hdr\"]\ncube_size = 256\n\
         [[objects]]\nshape = \"gltf\"\npath = \"m/x.glb\"\ntranslation = [1, 2, 3]\nrotation_deg = [0, 90, 0]\nscale = [2, 2, 2]\n"
    );
    let s = parse(&text).unwrap();
    let p = s.probe.unwrap();
    let ProbeSource::Faces(faces) = &p.source else { panic!("{:?}", p.source) };
    assert_eq!(faces[0], PathBuf::from("scenes/px.hdr"));
    assert_eq!(faces[5], PathBuf::from("scenes/nz.hdr"));
    assert_eq!((p.layout.as_deref(), p.cube_size), (Some("faces"), Some(256)));
    let Shape::Gltf { path, transform, .. } = &s.objects[0].shape else { panic!() };
    assert_eq!(path, &PathBuf::from("scenes/m/x.glb"));
    // Scale 2, then +90° about Y takes +X to −Z, then translate.
    let p = transform.transform_point3(Vec3::X);
    assert!((p - Vec3::new(1.0, 2.0, 1.0)).length() < 1e-5, "{p}");
}

#[test]
fn unknown_key_names_line_key_and_expected() {
    let text = format!("{EXAMPLE}[[objects]]\nshape = \"sphere\"\nradus = 1.0\nmaterial = \"chalk\"\n");
    let line = text.lines().position(|l| l.starts_with("radus")).unwrap() + 1;
    let e = error(&text, line);
    assert!(e.contains("objects[1]: unknown key 'radus' (expected one of: shape, name, center, radius"), "{e}");

    let e = error(&format!("{CAMERA}colour = 1\n"), 7);
    assert!(e.contains("camera: unknown key 'colour'"), "{e}");
    let e = error(&format!("{CAMERA}[extra]\n"), 7);
    assert!(e.contains("unknown key 'extra'"), "{e}");
}

#[test]
fn key_that_belongs_to_another_shape() {
    let e = error(&EXAMPLE.replace("radius = 1.0\n", "radius = 1.0\nnormal = [0, 1, 0]\n"), 27);
    assert!(e.contains("objects[0]: key 'normal' does not apply to shape 'sphere'"), "{e}");
    let e = error(&format!("{EXAMPLE}direction = [0, 1, 0]\n"), 32);
    assert!(e.contains("lights[0]: key 'direction' does not apply to kind 'point'"), "{e}");
}

#[test]
fn wrong_type() {
    let e = error(&EXAMPLE.replace("radius = 1.0", "radius = \"big\""), 26);
    assert!(e.contains("objects[0].radius: invalid type: string \"big\""), "{e}");
    let e = error(&EXAMPLE.replace("width = 256", "width = 256.5"), 7);
    assert!(e.contains("camera.width: invalid type: floating point '256.5', expected a non-negative integer"), "{e}");
    let e = error("camera = 3\n", 1);
    assert!(e.ends_with("camera: invalid type: integer '3', expected a table"), "{e}");
    let e = error(&EXAMPLE.replace("position = [0.0, 0.0, 4.0]", "position = [0.0, 4.0]"), 3);
    assert!(e.contains("camera.position: invalid length 2"), "{e}");
    let e = error(&format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = \"x\"\n"), 10);
    assert!(e.contains("objects[0].scale: expected a number or an array of 3 numbers"), "{e}");
}

#[test]
fn missing_camera_and_missing_keys() {
    // no [camera]: framed, 1280 × 720, near and far left to the fit (docs/scene-format.md)
    let s = parse_scene("[probe]\ncolor = [1, 1, 1]\n", Path::new("s.toml")).unwrap();
    assert_eq!(s.camera.source.kind, CameraKind::Framed);
    assert_eq!((s.camera.width, s.camera.height, s.camera.source.near_set), (1280, 720, false));
    let e = error("\n[camera]\nposition = [0, 0, 1]\n", 2);
    assert!(e.contains("camera: missing key 'look_at'"), "{e}");
    let e = error(&EXAMPLE.replace("radius = 1.0\n", ""), 23);
    assert!(e.contains("objects[0]: missing key 'radius' (required for shape 'sphere')"), "{e}");
    let e = error(&EXAMPLE.replace("material = \"chalk\"\n", ""), 23);
    assert!(e.contains("objects[0]: missing key 'material'"), "{e}");
    let e = error(&EXAMPLE.replace("name = \"chalk\"\n", "").replace("material = \"chalk\"\n", ""), 14);
    assert!(e.contains("materials[0]: missing key 'name'"), "{e}");
}

#[test]
fn out_of_range_values() {
    let e = error(&EXAMPLE.replace("radius = 1.0", "radius = -2"), 26);
    assert!(e.ends_with("objects[0].radius: must be > 0, got -2"), "{e}");
    let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = -3"), 19);
    assert!(e.ends_with("materials[0].shininess: must be > 0, got -3"), "{e}");
    let e = error(&EXAMPLE.replace("shininess = 32.0", "shininess = 0"), 19);
    assert!(e.contains("materials[0].shininess: must be > 0, got 0"), "{e}");
    let e = error(&EXAMPLE.replace("reflectivity = 0.0", "reflectivity = 1.5"), 20);
    assert!(e.contains("materials[0].reflectivity: must be in [0, 1], got 1.5"), "{e}");
    let e = error(&EXAMPLE.replace("diffuse = [0.8, 0.8, 0.8]", "diffuse = [0.8, nan, 0.8]"), 17);
    assert!(e.contains("materials[0].diffuse: must be non-negative and finite"), "{e}");
    let e = error(&EXAMPLE.replace("intensity = 1.0", "intensity = -1.0"), 12);
    assert!(e.contains("probe.intensity: must be >= 0"), "{e}");
    let e = error(&format!("{CAMERA}[probe]\ncolor = [1, 1, 1]\ncube_size = 100\n"), 9);
    assert!(e.contains("probe.cube_size: must be a power of two"), "{e}");
    let e = error(&EXAMPLE.replace("fov_y_deg = 35.0", "fov_y_deg = 180"), 6);
    assert!(e.contains("camera.fov_y_deg"), "{e}");
    let e = error(&EXAMPLE.replace("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 1.0]"), 5);
    assert!(e.contains("camera.up: must not be parallel"), "{e}");
    let e = error(&format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nscale = [1, 0, 1]\n"), 10);
    assert!(e.contains("objects[0].scale: must be finite and non-zero"), "{e}");
}

#[test]
fn dangling_and_duplicate_materials() {
    let e = error(&EXAMPLE.replace("material = \"chalk\"", "material = \"chlk\""), 27);
    assert!(e.ends_with("objects[0].material: no material named 'chlk'"), "{e}");
    let e = error(&format!("{EXAMPLE}[[materials]]\nname = \"chalk\"\n"), 33);
    assert!(e.contains("materials[1].name: duplicate material name 'chalk' (first defined on line 15)"), "{e}");
    let text =
        format!("{CAMERA}[[objects]]\nshape = \"gltf\"\npath = \"a.glb\"\nmaterial_overrides = {{ Red = \"nope\" }}\n");
    let e = error(&text, 10);
    assert!(e.contains("objects[0].material_overrides.Red: no material named 'nope'"), "{e}");
}

#[test]
fn probe_sources_are_exclusive() {
    let e = error(&EXAMPLE.replace("layout = \"latlong\"", "faces = [\"a\", \"b\", \"c\", \"d\", \"e\", \"f\"]"), 11);
    assert!(e.contains("probe.faces: needs exactly one of path, faces or color, got path and faces"), "{e}");
    let e = error(&format!("{CAMERA}[probe]\nintensity = 2\n"), 7);
    assert!(e.contains("probe: needs one of path, faces or color"), "{e}");
    let e = error(&format!("{CAMERA}[probe]\nfaces = [\"a\", \"b\"]\n"), 8);
    assert!(e.contains("probe.faces: must list 6 files"), "{e}");
    let e = error(&format!("{CAMERA}[probe]\npath = \"a.hdr\"\nlayout = \"faces\"\n"), 9);
    assert!(e.contains("probe.layout"), "{e}");
}

#[test]
fn bad_enum_values() {
    let e = error(&EXAMPLE.replace("lighting = \"phong\"", "lighting = \"phongg\""), 21);
    assert!(
        e.contains("materials[0].lighting: unknown value 'phongg' (expected one of: lambert, phong, blinn-phong, pbr)"),
        "{e}"
    );
    let e = error(&EXAMPLE.replace("shape = \"sphere\"", "shape = \"cube\""), 24);
    assert!(e.contains("objects[0].shape: unknown value 'cube'"), "{e}");
    let e = error(&EXAMPLE.replace("layout = \"latlong\"", "layout = \"mercator\""), 11);
    assert!(e.contains("probe.layout: unknown value 'mercator' (expected one of: latlong, angular"), "{e}");
    let e = error(&format!("{CAMERA}[render]\ndiffuse = \"ibl\"\n"), 8);
    assert!(e.contains("render.diffuse: unknown value 'ibl'"), "{e}");
}

#[test]
fn set_overrides_keys_and_checks_them_as_the_files_own() {
    let dir = std::env::temp_dir().join(format!("ibl_set_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("s.toml");
    let text = format!(
        "{CAMERA}[[materials]]\nname = \"m\"\n[[objects]]\nshape = \"sphere\"\nradius = 1.0\nmaterial = \"m\"\n"
    );
    std::fs::write(&path, text).unwrap();
    let sets = |list: &[&str]| load_scene_with(&path, &list.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    let s = sets(&["render.msaa=2", "post.tonemap=aces", "objects[0].exact=false", "camera.width = 16"]).unwrap();
    assert_eq!((s.render.msaa, s.post.tonemap, s.camera.width), (2, ToneMapper::Aces, 16));
    assert!(matches!(s.objects[0].shape, Shape::Sphere { exact: false, .. }));
    // checked like the file's keys: range, unknown key, and the --set syntax itself
    for (set, want) in [
        ("render.msaa=3", "render.msaa"),
        ("render.speed=1", "unknown key 'speed'"),
        ("msaa=1", "expected TABLE.KEY=VALUE"),
        ("render.msaa", "expected TABLE.KEY=VALUE"),
        ("objects[5].exact=false", "no objects[5]"),
        ("camera.width.x=1", "unknown key 'width.x'"),
    ] {
        let e = sets(&[set]).expect_err(set).to_string();
        assert!(e.contains(want) && !e.contains('\n'), "{set}: {e}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn syntax_errors_are_one_line() {
    let e = error(&format!("{CAMERA}fov = \n"), 7);
    assert!(e.len() < 200, "{e}");
    let e = error(&format!("{CAMERA}[camera]\n"), 7);
    assert!(e.contains("duplicate key 'camera'"), "{e}");
}

#[test]
fn inline_tables_are_located_too() {
    let text =
        "camera = { position = [0, 0, 4], look_at = [0, 0, 0], fov_y_deg = 35, width = 8, height = 8, zoom = 2 }\n";
    let e = error(text, 1);
    assert!(e.contains("camera: unknown key 'zoom'"), "{e}");
}

/// Line number (1-based) of the first line of `text` that starts with `start`.
fn line_of_text(text: &str, start: &str) -> usize {
    text.lines().position(|l| l.starts_with(start)).unwrap_or_else(|| panic!("no line starting with {start:?}")) + 1
}

const DYNAMIC: &str = r#"[camera]
position = [0, 1, 6]
look_at = [0, 0, 0]
fov_y_deg = 40
width = 8
height = 8
[[materials]]
name = "mirror"
reflectivity = 1.0
[[materials]]
name = "glow"
ambient = [4, 4, 4]
[[objects]]
shape = "sphere"
name = "ball"
center = [0, 0, 0]
radius = 1
material = "mirror"
capture_resolution = 256
capture_update = 2
[[objects]]
shape = "sphere"
name = "moon"
center = [2, 0, 0]
radius = 0.2
material = "glow"
animation = { kind = "orbit", center = [0, 0, 0], axis = [0, 2, 0], period_s = 4.0, phase_deg = 45 }
[[objects]]
shape = "plane"
center = [0, -1, 0]
normal = [0, 1, 0]
size = 10
material = "glow"
capture = false
capture_update = "every_frame"
[objects.animation]
kind = "spin"
axis = [0, 0, -3]
period_s = 2.0
[[objects]]
shape = "gltf"
path = "m.glb"
translation = [1, 2, 3]
animation = { kind = "translate", velocity = [1, 0, -1] }
[[objects]]
shape = "sphere"
center = [0, 3, 0]
radius = 0.5
material = "mirror"
animation = { kind = "bounce", amplitude = 0.5, period_s = 2.0 }
[[capture_points]]
name = "room"
position = [0, 1, 0]
resolution = 64
update = 6
[[capture_points]]
position = [1, 0, 0]
[capture_points.animation]
kind = "bounce"
axis = [1, 0, 0]
amplitude = -0.25
period_s = 1
phase_deg = 90
[animation]
fps = 24
"#;

#[test]
fn animation_kinds_and_capture_keys() {
    let s = parse(DYNAMIC).unwrap();
    let o = &s.objects;
    assert_eq!(
        o[0].capture,
        CaptureSettings { resolution: Some(256), update: CaptureUpdate::FacesPerFrame(2), enabled: true }
    );
    assert_eq!(o[0].animation, None);
    assert_eq!(o[1].capture, CaptureSettings::default());
    assert_eq!(
        o[1].animation,
        Some(Animation::Orbit { center: Vec3::ZERO, axis: Vec3::Y, period_s: 4.0, phase_deg: 45.0 })
    );
    assert_eq!(o[2].capture, CaptureSettings { resolution: None, update: CaptureUpdate::EveryFrame, enabled: false });
    assert_eq!(o[2].animation, Some(Animation::Spin { axis: -Vec3::Z, period_s: 2.0, phase_deg: 0.0 }));
    assert_eq!(o[3].animation, Some(Animation::Translate { velocity: Vec3::new(1.0, 0.0, -1.0) }));
    assert_eq!(o[3].pivot(), Vec3::new(1.0, 2.0, 3.0));
    assert_eq!(
        o[4].animation,
        Some(Animation::Bounce { axis: Vec3::Y, amplitude: 0.5, period_s: 2.0, phase_deg: 0.0 })
    );
    let p = &s.capture_points;
    assert_eq!(p.len(), 2);
    assert_eq!(
        p[0],
        CapturePoint {
            name: Some("room".into()),
            position: Vec3::new(0.0, 1.0, 0.0),
            settings: CaptureSettings { resolution: Some(64), update: CaptureUpdate::FacesPerFrame(6), enabled: true },
            animation: None
        }
    );
    assert_eq!((p[1].name.as_deref(), p[1].settings), (None, CaptureSettings::default()));
    assert_eq!(
        p[1].animation,
        Some(Animation::Bounce { axis: Vec3::X, amplitude: -0.25, period_s: 1.0, phase_deg: 90.0 })
    );
    assert_eq!(s.fps, 24.0);
    assert!(!s.is_static());
}

#[test]
fn scene_transforms_follow_the_animations() {
    let s = parse(DYNAMIC).unwrap();
    let close = |a: Vec3, b: Vec3| (a - b).length() < 1e-4;
    // Static object: identity at any time.
    for t in [0.0, 0.7, 100.0] {
        assert_eq!(s.object_transform(0, t), Mat4::IDENTITY);
    }
    // The moon starts 45° along its orbit; a further quarter period (1 s) adds 90°.
    let moon = |t: f32| s.object_transform(1, t).transform_point3(Vec3::new(2.0, 0.0, 0.0));
    let c = 2.0 * std::f32::consts::FRAC_1_SQRT_2;
    assert!(close(moon(0.0), Vec3::new(c, 0.0, -c)), "{}", moon(0.0));
    assert!(close(moon(1.0), Vec3::new(-c, 0.0, -c)), "{}", moon(1.0));
    // The spinning plane keeps its centre; the glTF object moves from its translation.
    assert!(close(s.object_transform(2, 0.3).transform_point3(Vec3::new(0.0, -1.0, 0.0)), Vec3::new(0.0, -1.0, 0.0)));
    let g = s.object_transform(3, 2.0);
    assert!(close(g.transform_point3(s.objects[3].pivot()), Vec3::new(3.0, 2.0, 1.0)));
    // Capture points: static, and bouncing along X starting at the top (phase 90°).
    assert_eq!(s.capture_point_position(0, 5.0), Vec3::new(0.0, 1.0, 0.0));
    assert!(close(s.capture_point_position(1, 0.0), Vec3::new(0.75, 0.0, 0.0)));
    assert!(close(s.capture_point_position(1, 0.25), Vec3::new(1.0, 0.0, 0.0)));
    assert!(close(s.capture_point_position(1, 0.5), Vec3::new(1.25, 0.0, 0.0)));
}

#[test]
fn capture_and_animation_defaults_and_is_static() {
    let s = parse(EXAMPLE).unwrap();
    assert_eq!(s.objects[0].capture, CaptureSettings::default());
    assert_eq!(
        s.objects[0].capture,
        CaptureSettings { resolution: None, update: CaptureUpdate::EveryFrame, enabled: true }
    );
    assert_eq!(s.objects[0].animation, None);
    assert_eq!(s.objects[0].pivot(), Vec3::ZERO);
    assert!(s.capture_points.is_empty());
    assert_eq!(s.fps, 30.0);
    assert!(s.is_static());
    assert_eq!(s.object_transform(0, 1.5), Mat4::IDENTITY);

    // Capture points alone: static unless animated.
    let text = format!("{CAMERA}[[capture_points]]\nposition = [1, 2, 3]\n[animation]\n");
    let s = parse(&text).unwrap();
    assert!(s.is_static() && s.fps == 30.0);
    assert_eq!(s.capture_point_position(0, 3.0), Vec3::new(1.0, 2.0, 3.0));
    let s = parse(&format!(
        "{text}[[capture_points]]\nposition = [0, 0, 0]\n\
         animation = {{ kind = \"translate\", velocity = [0, 1, 0] }}\n"
    ))
    .unwrap();
    assert!(!s.is_static());
    assert_eq!(s.capture_point_position(1, 3.0), Vec3::new(0.0, 3.0, 0.0));
}

/// `DYNAMIC` with the first occurrence of `from` replaced by `to`; expects an error on the
/// line where the replacement starts (or on the first line starting with `line_start`)
/// and returns it.
fn dynamic_error(from: &str, to: &str, line_start: Option<&str>) -> String {
    let at = DYNAMIC.find(from).unwrap_or_else(|| panic!("{from:?} not found"));
    let text = DYNAMIC.replacen(from, to, 1);
    let line = match line_start {
        Some(start) => line_of_text(&text, start),
        None => line_of(&text, at),
    };
    error(&text, line)
}

#[test]
fn bad_capture_keys() {
    let e = dynamic_error("capture_update = 2", "capture_update = \"sometimes\"", None);
    assert!(
        e.ends_with("objects[0].capture_update: must be \"every_frame\" or an integer in 1..=6, got 'sometimes'"),
        "{e}"
    );
    let e = dynamic_error("capture_update = 2", "capture_update = 0", None);
    assert!(e.ends_with("objects[0].capture_update: must be \"every_frame\" or an integer in 1..=6, got 0"), "{e}");
    let e = dynamic_error("capture_update = 2", "capture_update = 7", None);
    assert!(e.contains("objects[0].capture_update: must be"), "{e}");
    assert!(e.ends_with("got 7"), "{e}");
    let e = dynamic_error("capture_update = 2", "capture_update = 2.5", None);
    assert!(e.ends_with("objects[0].capture_update: expected \"every_frame\" or an integer in 1..=6"), "{e}");
    let e = dynamic_error("update = 6", "update = -1", None);
    assert!(e.contains("capture_points[0].update: must be"), "{e}");
    let e = dynamic_error("capture_resolution = 256", "capture_resolution = 100", None);
    assert!(e.ends_with("objects[0].capture_resolution: must be a power of two in 16..=1024, got 100"), "{e}");
    let e = dynamic_error("capture_resolution = 256", "capture_resolution = 2048", None);
    assert!(e.contains("objects[0].capture_resolution: must be a power of two"), "{e}");
    let e = dynamic_error("capture_resolution = 256", "capture_resolution = 8", None);
    assert!(e.ends_with("got 8"), "{e}");
    let e = dynamic_error("resolution = 64", "resolution = 0", None);
    assert!(e.contains("capture_points[0].resolution: must be a power of two"), "{e}");
    let e = dynamic_error("capture = false", "capture = 0", None);
    assert!(e.contains("objects[2].capture: invalid type: integer '0'"), "{e}");
    // Capture keys are checked on non-reflective objects too.
    let e = dynamic_error("capture = false", "capture_resolution = 3", None);
    assert!(e.contains("objects[2].capture_resolution"), "{e}");
    // Capture points take no object keys.
    let e = dynamic_error("resolution = 64", "capture = false", None);
    assert!(
        e.contains(
            "capture_points[0]: unknown key 'capture' (expected one of: name, position, resolution, update, animation)"
        ),
        "{e}"
    );
    let e = dynamic_error("fps = 24", "fps = 0", None);
    assert!(e.ends_with("animation.fps: must be > 0, got 0"), "{e}");
    let e = dynamic_error("fps = 24", "frames = 10", None);
    assert!(e.contains("animation: unknown key 'frames' (expected one of: fps)"), "{e}");
}

#[test]
fn missing_capture_point_position() {
    let text = format!("{CAMERA}[[capture_points]]\nname = \"a\"\n");
    let e = error(&text, 7);
    assert!(e.ends_with("capture_points[0]: missing key 'position'"), "{e}");
}

#[test]
fn bad_animations() {
    let orbit =
        "animation = { kind = \"orbit\", center = [0, 0, 0], axis = [0, 2, 0], period_s = 4.0, phase_deg = 45 }";
    let bad_orbit = |to: &str| dynamic_error(orbit, to, None);
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 0 }");
    assert!(e.ends_with("objects[1].animation.period_s: must be > 0, got 0"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = -1 }");
    assert!(e.ends_with("objects[1].animation.period_s: must be > 0, got -1"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], axis = [0, 0, 0], period_s = 1 }");
    assert!(e.ends_with("objects[1].animation.axis: must be non-zero"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, nan, 0], period_s = 1 }");
    assert!(e.contains("objects[1].animation.center: must be finite"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, phase_deg = inf }");
    assert!(e.contains("objects[1].animation.phase_deg: must be finite"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", period_s = 1 }");
    assert!(e.ends_with("objects[1].animation: missing key 'center' (required for kind 'orbit')"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0] }");
    assert!(e.contains("objects[1].animation: missing key 'period_s'"), "{e}");
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, speed = 2 }");
    assert!(
        e.contains("objects[1].animation: unknown key 'speed' (expected one of: kind, center, axis, period_s, phase_deg, velocity, amplitude)"),
        "{e}"
    );
    let e = bad_orbit("animation = { kind = \"orbit\", center = [0, 0, 0], period_s = 1, velocity = [1, 0, 0] }");
    assert!(
        e.contains("objects[1].animation: key 'velocity' does not apply to kind 'orbit' (expected one of: kind, center, axis, period_s, phase_deg)"),
        "{e}"
    );
    let e = bad_orbit("animation = { kind = \"wobble\" }");
    assert!(
        e.contains(
            "objects[1].animation.kind: unknown value 'wobble' (expected one of: orbit, spin, translate, bounce)"
        ),
        "{e}"
    );
    let e = bad_orbit("animation = { period_s = 1 }");
    assert!(e.ends_with("objects[1].animation: missing key 'kind'"), "{e}");
    let e = bad_orbit("animation = \"orbit\"");
    assert!(e.contains("objects[1].animation: invalid type: string \"orbit\", expected a table"), "{e}");
    let e = bad_orbit("animation = { kind = \"translate\" }");
    assert!(e.contains("objects[1].animation: missing key 'velocity' (required for kind 'translate')"), "{e}");
    let e = bad_orbit("animation = { kind = \"bounce\", period_s = 1 }");
    assert!(e.contains("objects[1].animation: missing key 'amplitude'"), "{e}");

    // In a [objects.animation] sub-table the line is that of the offending key.
    let e = dynamic_error("period_s = 2.0", "period_s = 0.0", None);
    assert!(e.ends_with("objects[2].animation.period_s: must be > 0, got 0"), "{e}");
    let e = dynamic_error("axis = [0, 0, -3]", "axis = [0, 0, 0]", None);
    assert!(e.ends_with("objects[2].animation.axis: must be non-zero"), "{e}");
    let e = dynamic_error("axis = [0, 0, -3]", "spin_rate = 3", None);
    assert!(e.contains("objects[2].animation: unknown key 'spin_rate' (expected one of: kind"), "{e}");
    let e = dynamic_error("axis = [0, 0, -3]", "amplitude = 3", None);
    assert!(e.contains("objects[2].animation: key 'amplitude' does not apply to kind 'spin'"), "{e}");
    let e = dynamic_error("period_s = 2.0\n", "", Some("[objects.animation]"));
    assert!(e.contains("objects[2].animation: missing key 'period_s' (required for kind 'spin')"), "{e}");

    // A capture point cannot spin, inline or as a sub-table.
    let e = dynamic_error("update = 6", "animation = { kind = \"spin\", period_s = 1 }", None);
    assert!(e.contains("capture_points[0].animation.kind: 'spin' does not apply to a capture point"), "{e}");
    let e = dynamic_error("kind = \"bounce\"\naxis = [1, 0, 0]", "kind = \"spin\"", None);
    assert!(e.contains("capture_points[1].animation.kind: 'spin' does not apply to a capture point"), "{e}");
    let e = dynamic_error("amplitude = -0.25", "amplitude = nan", None);
    assert!(e.contains("capture_points[1].animation.amplitude: must be finite"), "{e}");
}

#[test]
fn documented_dynamic_example_parses() {
    let doc = include_str!("../../../docs/scene-format.md");
    let after = &doc[doc.find("## Example: a dynamic scene").unwrap()..];
    let start = after.find("```toml\n").unwrap() + "```toml\n".len();
    let text = &after[start..start + after[start..].find("```").unwrap()];
    let s = parse(text).unwrap();
    assert!(!s.is_static());
    assert_eq!(s.fps, 24.0);
    assert_eq!(s.materials[s.objects[0].material.unwrap()].reflectivity, 1.0);
    assert_eq!(s.objects[0].capture.resolution, Some(256));
    // The moon orbits the mirror ball: a quarter period (1 s) takes it from +X to −Z.
    let moon = s.object_transform(1, 1.0).transform_point3(s.objects[1].pivot());
    assert!((moon - Vec3::new(0.0, 0.0, -2.0)).length() < 1e-4, "{moon}");
    assert_eq!(s.objects[2].animation, None);
    assert_eq!(s.capture_points[0].settings.update, CaptureUpdate::FacesPerFrame(2));
    let top = s.capture_point_position(0, 0.5);
    assert!((top - Vec3::new(0.0, 2.5, 0.0)).length() < 1e-4, "{top}");
}

#[test]
fn missing_file() {
    let e = load_scene(Path::new("/nonexistent/dir/a.toml")).unwrap_err();
    assert_eq!(e.to_string(), "/nonexistent/dir/a.toml: no such file");
}
