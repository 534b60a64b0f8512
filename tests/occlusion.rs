//! Baked ambient occlusion (src/bake/mod.rs, docs/occlusion.md): under a uniform white probe with
//! albedo 1 and no lights, a frame is the cosine-weighted visibility, which has a closed form
//! under a sphere; the cache; objects that move.

mod common;
use common::*;
use ibl::session::Prepared;

/// A unit-albedo floor and a sphere of radius 0.5 centred 1 above it, under a white probe, seen
/// from the side at floor level so that the point straight under the sphere is the centre pixel.
fn scene(occlusion: &str, sphere_extra: &str) -> String {
    format!(
        "[camera]\nposition = [3.0, 0.25, 0.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 30.0\nwidth = 65\nheight = 65\n\
         [probe]\ncolor = [1.0, 1.0, 1.0]\n\
         [render]\nocclusion = \"{occlusion}\"\nocclusion_samples = 1024\nocclusion_grid = 64\nmsaa = 1\ndominant_light = false\n\
         [[materials]]\nname = \"white\"\ndiffuse = [1.0, 1.0, 1.0]\nlighting = \"lambert\"\n\
         [[objects]]\nname = \"floor\"\nshape = \"plane\"\ncenter = [0.0, 0.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nsize = 10.0\nmaterial = \"white\"\n\
         [[objects]]\nname = \"ball\"\nshape = \"sphere\"\ncenter = [0.0, 1.0, 0.0]\nradius = 0.5\nmaterial = \"white\"\n{sphere_extra}"
    )
}

fn luminance(p: [f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

#[test]
fn a_white_frame_is_the_visibility_under_a_sphere() {
    let gpu = gpu();
    // seen from (0, 0, 0) straight up, a sphere of radius r at height h hides sin²α = (r/h)²
    // of the cosine-weighted hemisphere: V = 1 − 0.25
    let (session, frame) = render_toml(&gpu, "ao-white", &scene("baked", ""));
    let under = luminance(frame.pixel(32, 32));
    assert!((under - 0.75).abs() < 0.03, "floor under the sphere: {under}, expected 0.75");
    let report = session.occlusion.as_ref().expect("frame.json records the bake");
    assert_eq!((report.samples, report.occluder_spheres, report.moving_objects), (1024, 1, 0));
    // the floor far from the sphere sees nearly the whole sky; no pixel above 1 or below 0
    let far = luminance(frame.pixel(32, 40));
    assert!(far > under + 0.05 && far <= 1.001, "floor nearer the camera: {far}");
    for y in 0..65 {
        for x in 0..65 {
            let l = luminance(frame.pixel(x, y));
            assert!(l.is_finite() && (0.0..=1.001).contains(&l), "pixel ({x}, {y}) = {l}");
        }
    }
    // without occlusion the same pixel is lit by the whole white sky
    let (_, frame) = render_toml(&gpu, "ao-none", &scene("none", ""));
    let open = luminance(frame.pixel(32, 32));
    assert!((open - 1.0).abs() < 0.01, "no occlusion: {open}");
}

#[test]
fn a_moving_object_is_not_baked_but_occludes_live() {
    let gpu = gpu();
    // a spin about the vertical through its centre: the sphere stays where it is, but moves
    let spin = "animation = { kind = \"spin\", axis = [0.0, 1.0, 0.0], period_s = 4.0 }\n";
    let (session, frame) = render_toml(&gpu, "ao-moving", &scene("baked", spin));
    let r = session.occlusion.as_ref().unwrap();
    assert_eq!((r.occluder_spheres, r.moving_objects), (0, 1), "not in the bake");
    // its shadow comes from the live sphere occluder: the same closed form, 0.75
    let under = luminance(frame.pixel(32, 32));
    assert!((under - 0.75).abs() < 0.01, "floor under the moving sphere: {under}");
    // and it takes the static floor live (a half-space): its underside, seen at pixel (32, 5),
    // is as dark as the baked static sphere's (the bake sees the same finite floor)
    let moving = luminance(frame.pixel(32, 5));
    let (_, still) = render_toml(&gpu, "ao-moving-still", &scene("baked", ""));
    let baked = luminance(still.pixel(32, 5));
    // (the half-space is infinite, the floor 10 wide: 0.055 darker here)
    assert!(moving < 0.5 && (moving - baked).abs() < 0.07, "sphere's underside: live {moving}, baked {baked}");
}

#[test]
fn live_occlusion_matches_the_bake_on_a_static_frame() {
    let gpu = gpu();
    let (_, baked) = render_toml(&gpu, "ao-static-baked", &scene("baked", ""));
    let (session, live) = render_toml(&gpu, "ao-static-live", &scene("live", ""));
    assert!(session.occlusion.is_none(), "live occlusion bakes nothing");
    let under = luminance(live.pixel(32, 32));
    assert!((under - 0.75).abs() < 0.01, "live, floor under the sphere: {under}");
    // every pixel of the objects (the background is 1 in both): the analytic occluders against
    // the traced visibility; the sphere's underside sees an infinite plane where the bake sees a
    // finite one
    let mut diffs: Vec<f32> = Vec::new();
    for y in 0..65 {
        for x in 0..65 {
            let (a, b) = (luminance(baked.pixel(x, y)), luminance(live.pixel(x, y)));
            if a < 0.999 || b < 0.999 {
                diffs.push((a - b).abs());
            }
        }
    }
    diffs.sort_by(f32::total_cmp);
    let median = diffs[diffs.len() / 2];
    let p90 = diffs[diffs.len() * 9 / 10];
    assert!(diffs.len() > 500 && median < 0.02 && p90 < 0.06, "median {median}, p90 {p90}");
}

#[test]
fn the_bake_is_cached_by_its_geometry() {
    let path = write_scene("ao-cache", &scene("baked", ""));
    let first = Prepared::load(&path, None).unwrap();
    let r1 = first.occlusion.clone().unwrap();
    assert_eq!(r1.source, "baked");
    assert!(r1.file.starts_with(path.parent().unwrap().join(".ibl-cache")), "{}", r1.file.display());
    let second = Prepared::load(&path, None).unwrap();
    let r2 = second.occlusion.clone().unwrap();
    assert_eq!((r2.source, &r2.file), ("cache", &r1.file));
    for (a, b) in first.meshes.iter().zip(&second.meshes) {
        assert_eq!(a.occlusion, b.occlusion, "the cache gives the bake back bit for bit");
    }
    // a damaged cache file is baked again, not trusted
    std::fs::write(&r1.file, b"IBLAO001\x03\x00\x00\x00garbage").unwrap();
    let third = Prepared::load(&path, None).unwrap();
    assert_eq!(third.occlusion.as_ref().unwrap().source, "baked");
    assert_eq!(third.meshes[0].occlusion, first.meshes[0].occlusion);
    // other geometry, other file
    let moved =
        write_scene("ao-cache-2", &scene("baked", "").replace("center = [0.0, 1.0, 0.0]", "center = [0.0, 1.2, 0.0]"));
    let other = Prepared::load(&moved, None).unwrap();
    assert_ne!(other.occlusion.unwrap().file.file_name(), r1.file.file_name());
}

#[test]
fn ibl_bake_writes_the_file_a_render_finds() {
    let path = write_scene("ao-cli", &scene("none", ""));
    let dir = path.parent().unwrap();
    let ship = dir.join("ship");
    let run = |args: &[&str]| std::process::Command::new(env!("CARGO_BIN_EXE_ibl")).args(args).output().unwrap();
    // `ibl bake` bakes as a render with occlusion = "baked" would, whatever the file says, and
    // the local light too (the file leaves `local_light` to `auto`)
    let out = run(&["bake", path.to_str().unwrap(), "--out", ship.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.starts_with("baked ") && stdout.contains("the local light") && stdout.contains("copied to"),
        "{stdout}"
    );
    let mut files: Vec<_> = std::fs::read_dir(&ship).unwrap().map(|e| e.unwrap().file_name()).collect();
    files.sort();
    assert_eq!(files.len(), 2, "{files:?}");
    assert!(
        files[0].to_string_lossy().starts_with("local-light-") && files[1].to_string_lossy().starts_with("occlusion-")
    );
    for f in &files {
        assert!(dir.join(".ibl-cache").join(f).is_file(), "the bake lives beside the scene too");
    }
    // a render that asks for them finds them: `auto` bakes this scene with its local light
    let baked = write_scene("ao-cli-2", &scene("auto", ""));
    std::fs::create_dir_all(baked.parent().unwrap().join(".ibl-cache")).unwrap();
    for f in &files {
        std::fs::copy(ship.join(f), baked.parent().unwrap().join(".ibl-cache").join(f)).unwrap();
    }
    let report = Prepared::load(&baked, None).unwrap().occlusion.unwrap();
    assert_eq!((report.source, report.local_light.unwrap().source), ("cache", "cache"));
    // a bad scene: one line naming the file, exit 2
    let bad =
        write_scene("ao-cli-bad", &scene("baked", "").replace("occlusion_samples = 1024", "occlusion_samples = 4"));
    let out = run(&["bake", bad.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.lines().count() == 1 && stderr.contains("occlusion_samples"), "{stderr}");
}

#[test]
fn local_light_gives_a_diffuse_object_its_own_capture_instead_of_occlusion() {
    let gpu = gpu();
    // live occlusion: nothing is baked, so local light comes from a capture of the ball's own
    let text = scene("live", "").replace("dominant_light = false\n", "dominant_light = false\nlocal_light = true\n");
    let (session, frame) = render_toml(&gpu, "ao-local", &text);
    // the white ball has a capture of its own, low resolution (its SH is all it feeds)
    let captures = session.renderer.capture_reports();
    assert_eq!(captures.len(), 1, "one irradiance capture");
    assert_eq!((captures[0].plan.owner, captures[0].plan.resolution), (Some(1), 32));
    // it is still a live occluder of the floor, and the floor under it is as dark as before
    let under = luminance(frame.pixel(32, 32));
    assert!((under - 0.75).abs() < 0.03, "floor under the sphere: {under}");
    // its underside is dark from what its capture sees (the white floor is bright, so less
    // dark than the bake's 0.17): lit by the floor, not occluded twice
    let underside = luminance(frame.pixel(32, 5));
    let (_, baked) = render_toml(&gpu, "ao-local-baked", &scene("baked", ""));
    let baked_underside = luminance(baked.pixel(32, 5));
    assert!(underside > baked_underside + 0.1, "local light {underside} vs bake {baked_underside}");
}

/// `scene` with local light baked, the ball's albedo `ball`.
fn local_light_scene(ball: f32) -> String {
    let text = scene("baked", "").replace("dominant_light = false\n", "dominant_light = false\nlocal_light = true\n");
    let ball_material =
        format!("[[materials]]\nname = \"ball\"\ndiffuse = [{ball:?}, {ball:?}, {ball:?}]\nlighting = \"lambert\"\n");
    let at = text.rfind("material = \"white\"").unwrap();
    format!("{}material = \"ball\"{}{ball_material}", &text[..at], &text[at + "material = \"white\"".len()..])
}

#[test]
fn baked_local_light_is_the_visibility_under_a_black_sphere_and_more_under_a_white_one() {
    let gpu = gpu();
    // a black ball sends nothing: what the floor loses is exactly what the ball hides of the
    // white sky, E = π·V, so the white floor under it shows V = 0.75 (the closed form above)
    let (session, black) = render_toml(&gpu, "ll-black", &local_light_scene(0.0));
    let under_black = luminance(black.pixel(32, 32));
    assert!((under_black - 0.75).abs() < 0.02, "floor under a black ball: {under_black}, expected 0.75");
    let report = session.occlusion.as_ref().unwrap().local_light.as_ref().expect("the light is baked");
    assert!(report.points > 0);
    assert!(session.renderer.capture_reports().is_empty(), "a baked scene needs no capture");
    // a white ball sends back light of its own (its underside sees the white floor)
    let (_, white) = render_toml(&gpu, "ll-white", &local_light_scene(1.0));
    let under_white = luminance(white.pixel(32, 32));
    assert!(under_white > under_black + 0.05 && under_white < 1.0, "under a white ball: {under_white}");
    // in a white world of albedo 1 with the light of every bounce, the ball's underside is
    // lit by the floor nearly as by the sky; the occlusion bake alone leaves it at 0.17
    let underside = luminance(white.pixel(32, 5));
    assert!(underside > 0.5, "the white ball's underside: {underside}");
    for y in 0..65 {
        for x in 0..65 {
            let l = luminance(white.pixel(x, y));
            assert!(l.is_finite() && (0.0..=1.001).contains(&l), "pixel ({x}, {y}) = {l}");
        }
    }
}

/// A cache file that is damaged (one value changed, its checksum not), the wrong size, a link
/// to a device or to /proc, or a pipe is not used: the bake is traced again, bit for bit the
/// first one, and the report says why (docs/reliability.md, "Faults around the inputs").
#[test]
fn a_damaged_or_special_cache_is_rebuilt_and_said() {
    let path = write_scene(
        "ao-cache-faults",
        &scene("baked", "").replace("occlusion_samples = 1024", "occlusion_samples = 64"),
    );
    let first = Prepared::load(&path, None).unwrap();
    let file = first.occlusion.clone().unwrap().file;
    let good = std::fs::read(&file).unwrap();
    let reload = |what: &str, needle: &str| {
        let p = Prepared::load(&path, None).unwrap_or_else(|e| panic!("{what}: {e}"));
        let r = p.occlusion.clone().unwrap();
        assert_eq!(r.source, "baked", "{what}");
        let why = r.cache_rejected.clone().unwrap_or_default();
        assert!(why.contains(needle), "{what}: {why:?}");
        assert!(p.warnings.iter().any(|w| w.contains("occlusion cache")), "{what}: {:?}", p.warnings);
        assert_eq!(p.meshes[0].occlusion, first.meshes[0].occlusion, "{what}");
    };
    // every visibility set to 0 (the damage that darkened a frame): the checksum catches it
    let mut zeroed = good.clone();
    let n = zeroed.len();
    zeroed[12..n - 32].fill(0);
    std::fs::write(&file, &zeroed).unwrap();
    reload("zeroed", "checksum");
    std::fs::write(&file, &good[..good.len() - 1]).unwrap();
    reload("truncated", "bytes, not the");
    for target in ["/dev/zero", "/dev/urandom", "/proc/self/pagemap", "/proc/self/status"] {
        std::fs::remove_file(&file).unwrap();
        std::os::unix::fs::symlink(target, &file).unwrap();
        // (pagemap refuses a 1-byte read with EINVAL: refused all the same)
        reload(target, if target.starts_with("/proc") { "" } else { "not a regular file" });
    }
    // a 3 GiB sparse file in its place is refused by its size, not read
    std::fs::remove_file(&file).unwrap();
    std::fs::File::create(&file).unwrap().set_len(3 << 30).unwrap();
    reload("sparse", "over the limit");
    std::fs::remove_file(&file).unwrap();
    if std::process::Command::new("mkfifo").arg(&file).status().is_ok_and(|s| s.success()) {
        reload("fifo", "not a regular file");
    }
    // rebuilt in place: the next load finds a good cache again
    std::fs::remove_file(&file).ok();
    std::fs::write(&file, &good).unwrap();
    let again = Prepared::load(&path, None).unwrap().occlusion.unwrap();
    assert_eq!((again.source, again.cache_rejected), ("cache", None));
}

#[test]
fn the_light_bake_is_cached_by_the_probe_and_materials() {
    let gpu = gpu();
    let dir = std::env::temp_dir().join(format!("ibl-ll-cache-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scene.toml");
    let load = |text: &str| {
        std::fs::write(&path, text).unwrap();
        Prepared::load(&path, None).unwrap().occlusion.unwrap().local_light.unwrap()
    };
    let first = load(&local_light_scene(0.5));
    let again = load(&local_light_scene(0.5));
    assert_eq!((first.source, again.source), ("baked", "cache"));
    assert_eq!(first.file, again.file);
    // another albedo changes the light, not the geometry: a new light bake
    let other = load(&local_light_scene(0.25));
    assert_eq!(other.source, "baked");
    assert_ne!(other.file, first.file);
    drop(gpu);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn auto_bakes_a_static_contact_and_leaves_far_or_moving_objects_alone() {
    use ibl::scene::OcclusionMode;
    let load = |name: &str, text: &str| {
        let p = Prepared::load(&write_scene(name, text), None).unwrap();
        (p.scene.render.occlusion, p.scene.render.local_light, p.occlusion_rule)
    };
    // the ball 1 above the floor hides (0.5 / 1)² = 25 % of the sky under it: baked, lit locally
    let (mode, local, why) = load("auto-near", &scene("auto", ""));
    assert_eq!((mode, local), (OcclusionMode::Baked, true), "{why}");
    assert!(why.contains("25 %"), "{why}");
    // the file's local_light stands
    let text = scene("auto", "").replace("dominant_light = false\n", "dominant_light = false\nlocal_light = false\n");
    assert_eq!(load("auto-explicit", &text).0, OcclusionMode::Baked);
    assert!(!load("auto-explicit", &text).1);
    // 20 above it hides 0.06 %: not worth a bake
    let far = scene("auto", "").replace("center = [0.0, 1.0, 0.0]", "center = [0.0, 20.0, 0.0]");
    let (mode, local, why) = load("auto-far", &far);
    assert_eq!((mode, local), (OcclusionMode::None, false), "{why}");
    // a moving ball would cost every frame
    let spin = "animation = { kind = \"spin\", axis = [0.0, 1.0, 0.0], period_s = 4.0 }\n";
    let (mode, _, why) = load("auto-moving", &scene("auto", spin));
    assert_eq!(mode, OcclusionMode::None, "{why}");
    assert!(why.contains("moves"), "{why}");
}

#[test]
fn small_bright_lights_do_not_speckle_the_light_bake() {
    // a sky of 1 with eight one-texel lamps of 2000 (each under the dominant-light rule's 5 %):
    // a floor ray that meets the ball in a lamp's direction subtracts π·2000/256 uncapped, and
    // the grid point it came from is a dark speckle; capped per ray, the floor stays smooth
    let dir = temp_dir("ll-lamps");
    let probe = dir.join("lamps.hdr");
    let lamps = [(5, 3), (13, 5), (21, 2), (29, 6), (37, 4), (45, 3), (53, 5), (61, 2)];
    let image = ibl::probe::Image::from_fn(64, 32, |i, j| if lamps.contains(&(i, j)) { [2000.0; 3] } else { [1.0; 3] });
    ibl::probe::write_hdr(&probe, &image).unwrap();
    // seen from straight above: floor all round the ball
    let text = scene("auto", "")
        .replace("[probe]\ncolor = [1.0, 1.0, 1.0]\n", &format!("[probe]\npath = \"{}\"\n", probe.display()))
        .replace("position = [3.0, 0.25, 0.0]", "position = [0.0, 6.0, 0.001]");
    let (session, frame) = render_toml(&gpu(), "ll-lamps", &text);
    assert!(session.occlusion.as_ref().and_then(|o| o.local_light.as_ref()).is_some(), "baked with its light");
    assert!(session.probe.dominant_light.is_none(), "no lamp is a dominant light");
    // each floor pixel against the median of its 3 × 3 neighbourhood, away from the ball's disc
    let mut worst = 0.0f32;
    for y in 1..64u32 {
        for x in 1..64u32 {
            let (dx, dy) = (x as f32 - 32.0, y as f32 - 32.0);
            if dx * dx + dy * dy < 14.0 * 14.0 {
                continue;
            }
            let mut around: Vec<f32> = (0..9).map(|k| luminance(frame.pixel(x + k % 3 - 1, y + k / 3 - 1))).collect();
            around.sort_by(f32::total_cmp);
            let l = luminance(frame.pixel(x, y));
            worst = worst.max((l - around[4]).abs() / around[4]);
        }
    }
    assert!(worst < 0.05, "a speckle {:.1} % off its neighbourhood", 100.0 * worst);
}

/// The light bake's CPU twin of the dominant-light rule (`bake::local_light::Environment`)
/// finds the light the GPU finds (src/ibl/dominant.rs on the cube's SH level, read back): same
/// direction to within a texel of that level, same cone, and the same verdict on a probe
/// without one. Were they to differ, the bake would correct an SH the GPU does not have.
#[test]
fn the_bakes_dominant_light_is_the_one_the_gpu_finds() {
    use ibl::bake::local_light::Environment;
    use ibl::probe::EnvProbe;
    let gpu = gpu();
    for (probe, rotation, expect_light) in
        [("rooitou_park_1k.hdr", 0.0, true), ("rooitou_park_1k.hdr", 70.0, true), ("pisa.hdr", 0.0, false)]
    {
        let toml = format!(
            "[camera]\nposition = [0.0, 0.0, 3.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nwidth = 16\nheight = 16\n\
             [probe]\npath = \"{}\"\nrotation_y_deg = {rotation:?}\n[render]\ndominant_light = true\n",
            asset(&format!("probes/{probe}")).display()
        );
        let path = write_scene("dominant-twin", &toml);
        let prepared = Prepared::load(&path, None).unwrap();
        let loaded = prepared.probe.clone();
        let session = ibl::session::Session::upload(&gpu, prepared).unwrap();
        let face = session.probe.cube_size.min(ibl::ibl::PROBE_SH_FACE);
        let cpu = Environment::new(EnvProbe::new(loaded.layout, loaded.image).unwrap(), rotation, 1.0, true, face);
        match (session.probe.dominant_light.as_ref(), cpu.dominant_light()) {
            (Some(gpu_light), Some((dir, cos_cone, _))) => {
                assert!(expect_light, "{probe}: a light where none was expected");
                let g = glam::Vec3::from(gpu_light.direction);
                // one texel of the face² level spans (π/2)/face at the face centre
                let texel = std::f32::consts::FRAC_PI_2 / face as f32;
                assert!(g.dot(dir) > texel.cos(), "{probe} @{rotation}: GPU {g} vs CPU {dir}");
                let cone = gpu_light.half_angle_deg.to_radians().cos();
                assert!((cone - cos_cone).abs() < 1e-6, "{probe}: cone cos {cone} vs {cos_cone}");
            }
            (None, None) => assert!(!expect_light, "{probe}: neither found the light"),
            (g, c) => panic!("{probe} @{rotation}: the GPU found {g:?}, the CPU twin {c:?}"),
        }
    }
}

/// The floor's baked grid is smooth where the visibility is: its noise — each grid point against
/// the mean of its four neighbours, 1.5 to 4 from under the ball, where the visibility is
/// near-linear across them — is under 0.2 % at the default 256 rays a point (0.07 %; the raw
/// estimate's is 0.48 % there, drawn as grid-aligned streaks by the bilinear lookup;
/// src/bake/mod.rs `smooth_grid`).
#[test]
fn the_floors_bake_is_smooth() {
    let text = scene("baked", "").replace("occlusion_samples = 1024\n", "");
    let path = write_scene("ao-smooth", &text);
    let prepared = ibl::session::Prepared::load(&path, None).unwrap();
    let floor = prepared.meshes.iter().find(|m| m.occlusion_map.is_some()).expect("the floor's grid");
    let grid = floor.occlusion_map.as_ref().unwrap();
    let n = grid.cells as usize + 1;
    let v = |i: usize, j: usize| grid.values[j * n + i];
    let mut sq = 0.0f64;
    let mut count = 0usize;
    for j in 1..n - 1 {
        for i in 1..n - 1 {
            let p = grid.point(i as u32, j as u32);
            let d = (p - glam::Vec3::new(0.0, 0.0, 0.0)).length();
            // beyond the contact region (1.5 to 4 from under the ball: V changes slowly there)
            if !(1.5..4.0).contains(&d) {
                continue;
            }
            let around = (v(i - 1, j) + v(i + 1, j) + v(i, j - 1) + v(i, j + 1)) / 4.0;
            sq += ((v(i, j) - around) as f64 / around as f64).powi(2);
            count += 1;
        }
    }
    let rms = (sq / count as f64).sqrt();
    assert!(count > 500, "{count} grid points");
    assert!(rms < 0.002, "the floor's bake is {:.2} % noisy point to point", 100.0 * rms);
}
