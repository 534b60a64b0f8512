//! Hostile input (docs/reliability.md): each case a hostile user found, refused with a
//! one-line error naming the file, the key and the limit, before memory is reserved, and never
//! a panic or a hang. The scene parser and the glTF importer are called directly, with no GPU;
//! only the GPU memory budget is checked by uploading the scene (to lavapipe), which must refuse
//! it before any target is allocated.

mod common;
use common::*;
use std::path::{Path, PathBuf};

fn scene_text(probe: &str, objects: &str) -> String {
    format!(
        "[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\nwidth = 64\nheight = 64\n\
         [probe]\n{probe}\n[[materials]]\nname = \"m\"\n{objects}"
    )
}

fn parse_error(name: &str, text: &str) -> String {
    let path = write_scene(name, text);
    let e = ibl::scene::parse_scene(text, &path).expect_err("refused").to_string();
    assert!(!e.contains('\n'), "one line: {e}");
    assert!(e.contains(&path.display().to_string()), "names the scene file: {e}");
    e
}

/// A one-triangle glTF (JSON + a .bin beside it) with `edit` applied to its JSON text.
fn gltf_file(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let dir = temp_dir(name);
    let mut bin = Vec::new();
    for v in [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        for c in v {
            bin.extend(c.to_le_bytes());
        }
    }
    std::fs::write(dir.join("tri.bin"), &bin).unwrap();
    let json = r#"{"asset":{"version":"2.0"},"scene":0,"scenes":[{"nodes":[0]}],
        "nodes":[{"mesh":0}],"meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                      "min":[0,0,0],"max":[1,1,0]}],
        "bufferViews":[{"buffer":0,"byteLength":36}],
        "buffers":[{"uri":"tri.bin","byteLength":36}]}"#;
    let path = dir.join("m.gltf");
    std::fs::write(&path, edit(json.to_string())).unwrap();
    path
}

/// The one-triangle glTF with `levels` nodes above the mesh, each listing the next twice:
/// 2^levels instances of the triangle from a file of a few hundred bytes.
fn doubling_graph(name: &str, levels: usize) -> PathBuf {
    gltf_file(name, |j| {
        let nodes: Vec<String> =
            (0..=levels)
                .map(|i| {
                    if i < levels {
                        format!(r#"{{"children":[{},{}]}}"#, i + 1, i + 1)
                    } else {
                        r#"{"mesh":0}"#.into()
                    }
                })
                .collect();
        j.replace(r#""nodes":[{"mesh":0}]"#, &format!(r#""nodes":[{}]"#, nodes.join(",")))
    })
}

fn import(name: &str, model: &Path) -> Result<usize, String> {
    let text = scene_text(
        "color = [1.0, 1.0, 1.0]",
        &format!("[[objects]]\nshape = \"gltf\"\npath = \"{}\"\n", model.display()),
    );
    let path = write_scene(name, &text);
    let mut scene = ibl::scene::parse_scene(&text, &path).map_err(|e| e.to_string())?;
    ibl::scene::build_meshes(&mut scene).map(|m| m.len()).map_err(|e| e.to_string())
}

fn import_error(name: &str, model: &Path, needle: &str) {
    let e = import(name, model).expect_err("refused");
    assert!(!e.contains('\n') && e.contains(&model.display().to_string()), "one line naming the model: {e}");
    assert!(e.contains(needle), "expected '{needle}' in: {e}");
}

#[test]
fn the_test_model_imports() {
    assert_eq!(import("hostile-ok", &gltf_file("hostile-ok", |j| j)), Ok(1));
}

#[test]
fn a_primitive_accessor_past_the_array_is_an_error_not_a_panic() {
    let m = gltf_file("hostile-accessor", |j| j.replace(r#""POSITION":0"#, r#""POSITION":7"#));
    import_error("hostile-accessor", &m, "mesh 0 primitive 0 refers to accessor 7, and there are 1");
}

#[test]
fn an_accessor_count_of_2_63_is_an_error_not_an_overflow() {
    let m = gltf_file("hostile-count", |j| j.replace(r#""count":3"#, r#""count":9223372036854775808"#));
    import_error("hostile-count", &m, "over 2^32");
    let m = gltf_file("hostile-extent", |j| j.replace(r#""count":3"#, r#""count":4"#));
    import_error("hostile-extent", &m, "runs past the end of buffer view 0");
}

#[test]
fn a_glb_header_shorter_than_itself_is_an_error_not_an_underflow() {
    let dir = temp_dir("hostile-glb");
    let mut glb = b"glTF".to_vec();
    glb.extend(2u32.to_le_bytes());
    glb.extend(8u32.to_le_bytes());
    let path = dir.join("m.glb");
    std::fs::write(&path, &glb).unwrap();
    import_error("hostile-glb", &path, "GLB header gives 8 bytes");
}

#[test]
fn a_buffer_uri_that_is_a_device_is_refused() {
    let m = gltf_file("hostile-devzero", |j| j.replace("tri.bin", "/dev/zero"));
    import_error("hostile-devzero", &m, "'/dev/zero' is not a regular file");
}

#[test]
fn a_node_graph_that_doubles_each_level_is_refused_by_its_triangle_count() {
    // 25 nodes, each listing the next twice: 2^24 instances of the triangle
    let m = doubling_graph("hostile-dag", 24);
    import_error("hostile-dag", &m, "instances 16777216 triangles, over");
}

#[test]
fn special_files_directories_and_empty_paths_are_refused_with_their_key() {
    let e = parse_error("hostile-urandom", &scene_text("path = \"/dev/urandom\"", ""));
    assert!(e.contains("probe.path: '/dev/urandom' is not a regular file"), "{e}");
    let e = parse_error("hostile-dir", &scene_text("path = \".\"", ""));
    assert!(e.contains("probe.path: '.' is a directory"), "{e}");
    let e = parse_error("hostile-empty", &scene_text("path = \"\"", ""));
    assert!(e.contains("probe.path: empty path"), "{e}");
    let e = parse_error(
        "hostile-vignette",
        &format!("{}[post]\nvignette_image = \"\"\n", scene_text("color = [1.0, 1.0, 1.0]", "")),
    );
    assert!(e.contains("post.vignette_image: empty path"), "{e}");
    // a named pipe would block the reader until a writer came
    let dir = temp_dir("hostile-fifo");
    let fifo = dir.join("probe.hdr");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status().map(|s| s.success()).unwrap_or(false);
    if made {
        let e = parse_error("hostile-fifo-scene", &scene_text(&format!("path = \"{}\"", fifo.display()), ""));
        assert!(e.contains("is not a regular file"), "{e}");
        let e = import_error_text(&fifo);
        assert!(e.contains("is not a regular file"), "{e}");
    }
}

fn import_error_text(model: &Path) -> String {
    import("hostile-fifo-model", model).expect_err("refused")
}

#[test]
fn scenes_past_the_budget_are_refused_before_anything_is_built() {
    let big = "[[objects]]\nshape = \"sphere\"\nradius = 1.0\nsegments = 4096\nrings = 4096\nmaterial = \"m\"\n";
    let e = parse_error("hostile-sphere", &scene_text("color = [1.0, 1.0, 1.0]", big));
    assert!(e.contains("objects[0]") && e.contains("33554432 triangles here, over the limit of 8000000"), "{e}");
    // four planes of 1024² quads (the most one may have): 2.1 M triangles each
    let plane =
        "[[objects]]\nshape = \"plane\"\nnormal = [0.0, 1.0, 0.0]\nsize = 1.0\nsubdivisions = 1024\nmaterial = \"m\"\n";
    let e = parse_error("hostile-plane", &scene_text("color = [1.0, 1.0, 1.0]", &plane.repeat(4)));
    assert!(e.contains("objects[3]") && e.contains("over the limit of 8000000"), "{e}");
    let one = "[[objects]]\nshape = \"sphere\"\nradius = 0.1\nsegments = 3\nrings = 2\nmaterial = \"m\"\n";
    let e = parse_error("hostile-objects", &scene_text("color = [1.0, 1.0, 1.0]", &one.repeat(5000)));
    assert!(e.contains("5000 objects, over the limit of 4096"), "{e}");
    let point = "[[capture_points]]\nposition = [0.0, 0.0, 0.0]\n";
    let e = parse_error("hostile-points", &scene_text("color = [1.0, 1.0, 1.0]", &point.repeat(1000)));
    assert!(e.contains("1000 capture points, over the limit of 64"), "{e}");
}

#[test]
fn render_targets_and_captures_past_the_gpu_memory_budget_are_refused_before_allocation() {
    let gpu = gpu();
    let upload = |name: &str, text: &str| {
        let path = write_scene(name, text);
        let prepared = ibl::session::Prepared::load(&path, None).expect("the scene parses");
        ibl::session::Session::upload(&gpu, prepared).map(|_| ()).map_err(|e| e.to_string())
    };
    // 64 capture points at 1024² (4x MSAA): about 30 GiB, which would exhaust memory
    let point = "[[capture_points]]\nposition = [0.0, 0.0, 0.0]\nresolution = 1024\n";
    let e = upload("hostile-capture-memory", &scene_text("color = [1.0, 1.0, 1.0]", &point.repeat(64)))
        .expect_err("refused");
    assert!(!e.contains('\n') && e.contains("hostile-capture-memory"), "one line naming the scene: {e}");
    assert!(e.contains("64 live captures") && e.contains("capture_points[0] 1024²"), "{e}");
    assert!(e.contains("over the limit of 4.00 GiB"), "{e}");
    // an 8192² camera (lavapipe's largest texture) with 4x MSAA: 8 GiB of targets
    let text = scene_text("color = [1.0, 1.0, 1.0]", "[render]\nmsaa = 4\n")
        .replace("width = 64\nheight = 64", "width = 8192\nheight = 8192");
    let e = upload("hostile-camera-memory", &text).expect_err("refused");
    assert!(e.contains("camera 8192x8192 with 4 samples") && e.contains("render.msaa"), "{e}");
    // what fits is not refused: two capture points at 256²
    let ok = scene_text("color = [1.0, 1.0, 1.0]", &point.replace("1024", "256").repeat(2));
    upload("hostile-capture-fits", &ok).expect("two 256² captures fit the budget");
}

#[test]
fn the_automatic_bake_is_not_chosen_for_more_vertices_than_it_can_bake_in_reasonable_time() {
    let ball = |segments: u32| {
        format!(
            "[[objects]]\nshape = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 1.0\nsegments = {segments}\nrings = 600\n\
             material = \"m\"\n[[objects]]\nshape = \"plane\"\nnormal = [0.0, 1.0, 0.0]\nsize = 4.0\nmaterial = \"m\"\n"
        )
    };
    let choose = |name: &str, segments: u32| {
        let text = scene_text("color = [1.0, 1.0, 1.0]", &ball(segments));
        let mut scene = ibl::scene::parse_scene(&text, &write_scene(name, &text)).unwrap();
        let meshes = ibl::scene::build_meshes(&mut scene).unwrap();
        ibl::bake::choose_occlusion(&scene, &meshes)
    };
    // a ball on a floor is baked ...
    let (mode, _, why) = choose("auto-bake-small", 64);
    assert_eq!(mode, ibl::scene::OcclusionMode::Baked, "{why}");
    // ... but not with 1024 x 600 (over 600,000 vertices): the rule says why
    let (mode, _, why) = choose("auto-bake-huge", 1024);
    assert_eq!(mode, ibl::scene::OcclusionMode::None, "{why}");
    assert!(why.contains("rays to bake, over the automatic bake's"), "{why}");
}

#[test]
fn an_explicit_bake_past_the_ray_limit_is_refused_before_it_traces() {
    // 261,634 vertices x 16384 rays: 4 x the limit (2^30 rays is about 8 minutes on two cores)
    let text = format!(
        "{}[render]\nocclusion = \"baked\"\nlocal_light = false\nocclusion_samples = 16384\n",
        scene_text(
            "color = [1.0, 1.0, 1.0]",
            "[[objects]]\nshape = \"sphere\"\nradius = 1.0\nsegments = 512\nrings = 512\nexact = false\nmaterial = \"m\"\n"
        )
    );
    let path = write_scene("hostile-bake-rays", &text);
    let e = ibl::session::Prepared::load(&path, None).map(|_| ()).expect_err("refused").to_string();
    assert!(!e.contains('\n') && e.contains(&path.display().to_string()), "one line naming the scene: {e}");
    assert!(e.contains("render.occlusion = \"baked\": 261634 points x 16384 rays"), "{e}");
    assert!(e.contains("over the bake's limit of 1073741824"), "{e}");
    // a small one at 16 rays bakes
    let ok = text.replace("occlusion_samples = 16384", "occlusion_samples = 16").replace("512", "64");
    ibl::session::Prepared::load(&write_scene("hostile-bake-fits", &ok), None).map(|_| ()).expect("bakes");
}

/// A sparse accessor whose offsets overflow the glTF crate's own arithmetic is refused by the
/// check before the crate reads it (it used to exit 3: "attempt to add with overflow").
#[test]
fn a_sparse_accessor_past_its_view_is_an_error_not_an_overflow() {
    let sparse = r#""sparse":{"count":1,"indices":{"bufferView":0,"byteOffset":0,"componentType":5125},
        "values":{"bufferView":0,"byteOffset":18446744073709551615}},"#;
    let m = gltf_file("hostile-sparse", |j| j.replace(r#""type":"VEC3","#, &format!(r#""type":"VEC3",{sparse}"#)));
    import_error("hostile-sparse", &m, "its values (offset 18446744073709551615, 1 elements) run past buffer view 0");
}

/// A buffer named by a `file://` URI is resolved before the special-file check, so a device
/// behind one is refused as a device is (the crate's loader would read /dev/zero forever).
#[test]
fn a_file_uri_buffer_is_checked_as_the_file_it_names() {
    let m = gltf_file("hostile-file-uri", |j| j.replace("tri.bin", "file:///dev/zero"));
    import_error("hostile-file-uri", &m, "is not a regular file");
    let m = gltf_file("hostile-http", |j| j.replace("tri.bin", "http://example.com/tri.bin"));
    import_error("hostile-http", &m, "the http: scheme is not read");
    // percent-escapes resolve to the file beside the model
    let m = gltf_file("hostile-escape", |j| j.replace("\"tri.bin\"", "\"tr%69.bin\""));
    assert_eq!(import("hostile-escape", &m), Ok(1));
}

/// Files whose size is a lie (/proc reports 0 bytes and holds more) are refused after one byte
/// too many, as the scene, as a model and as a buffer — not read until memory runs out.
#[test]
fn files_whose_size_is_a_lie_are_refused() {
    let lie = Path::new("/proc/self/status");
    if !lie.exists() {
        return; // not Linux
    }
    let e = ibl::scene::load_scene(lie).expect_err("refused").to_string();
    assert!(e.contains("holds more than the 0 bytes its size says"), "{e}");
    let e = import_error_text(lie);
    assert!(e.contains("holds more than the 0 bytes its size says"), "{e}");
    let m = gltf_file("hostile-proc-buffer", |j| j.replace("tri.bin", "/proc/self/status"));
    let e = import("hostile-proc-buffer", &m).expect_err("refused");
    assert!(e.contains("holds more than"), "{e}");
    // pagemap, gigabytes behind its 0 bytes, refuses the one byte read (it reads 8 at a time):
    // refused either way, after one read
    for path in [Path::new("/proc/self/pagemap")].iter().filter(|p| p.exists()) {
        let e = ibl::scene::load_scene(path).expect_err("refused").to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains("pagemap"), "{e}");
    }
}

/// The node graph's work is bounded by its mesh instances, not only its triangles: 2^17
/// one-triangle instances (far under the triangle limit) are refused before they are built.
#[test]
fn a_node_graph_of_many_small_instances_is_refused_by_its_instance_count() {
    let m = doubling_graph("hostile-instances", 17);
    import_error("hostile-instances", &m, "makes 131072 mesh instances, over the limit of 65536");
    // wide: one root node listed 70,000 times
    let m = gltf_file("hostile-wide", |j| {
        let roots = vec!["0"; 70_000].join(",");
        j.replace(r#""scenes":[{"nodes":[0]}]"#, &format!(r#""scenes":[{{"nodes":[{roots}]}}]"#))
    });
    import_error("hostile-wide", &m, "makes 70000 mesh instances");
}
