//! `[render] quality = "auto"` (src/quality.rs, docs/frontier.md): the choice is deterministic,
//! explicit keys win, a budget that cannot be met says so and takes the knee (the cheapest
//! within 10 % of the most accurate settings' error),
//! a looser budget never costs more, and the scene writer keeps the choice out of the file.
//! All CPU: the choice is made before any GPU work.

mod common;
use common::*;
use ibl::quality::{self, Settings};
use ibl::session::Prepared;

fn scene(render: &str, extra: &str) -> String {
    format!(
        r#"[camera]
position = [0.0, 0.6, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = 160
height = 120
[probe]
path = "{}"
[render]
{render}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"
[[objects]]
name = "mirror"
shape = "sphere"
center = [-0.6, 0.0, 0.0]
radius = 0.5
material = "mirror"
{extra}
[[objects]]
name = "chalk"
shape = "sphere"
center = [0.6, 0.0, 0.0]
radius = 0.5
material = "chalk"
animation = {{ kind = "orbit", center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period_s = 4.0 }}
"#,
        asset("probes/pisa.hdr").display()
    )
}

fn prepare(name: &str, toml: &str) -> Prepared {
    Prepared::load(&write_scene(name, toml), None).unwrap_or_else(|e| panic!("{e:#}"))
}

/// The settings `auto` could have chosen for the report's scene: the library's own candidate
/// list (src/quality.rs `candidates`), every knob open as in these test scenes.
fn grid(q: &quality::Report) -> Vec<Settings> {
    quality::candidates(&q.features, &q.chosen, Default::default())
}

#[test]
fn the_model_file_parses_with_finite_non_negative_coefficients() {
    let m = quality::model();
    let j = serde_json::to_value(&m).unwrap();
    let mut n = 0;
    for part in ["mirror", "diffuse", "pbr", "cost"] {
        for (k, v) in j[part].as_object().unwrap() {
            let x = v.as_f64().unwrap();
            assert!(x.is_finite() && x >= 0.0, "{part}.{k} = {x}");
            n += 1;
        }
    }
    assert!(n >= 20, "{n} coefficients");
    assert!(m.mirror.supersample2 > 0.0 && m.mirror.supersample2 <= 1.0);
    let e = &m.edges;
    for d in [e.mirror, e.diffuse, e.pbr] {
        for x in [d.coverage, d.msaa4, d.one_ray] {
            assert!(x.is_finite() && x > 0.0, "{e:?}");
        }
    }
    // the knobs' factors go the way they were measured to: supersampling lowers the edge
    // term, mesh spheres, one tap and half resolution raise it
    assert!(e.supersample2 > 0.0 && e.supersample2 <= 1.0, "{e:?}");
    assert!(e.mesh >= 1.0 && e.taps1 >= 1.0 && e.half_resolution >= 1.0 && e.safety >= 1.0, "{e:?}");
}

/// A `pbr` object (here a glTF metal) is its own class: not a mirror though its metallic is 1,
/// predicted by the pbr model (its floor, and the probe cube it reflects), costed per pbr pixel.
#[test]
fn a_pbr_object_is_predicted_by_the_pbr_model() {
    let toml = format!(
        "[camera]\nwidth = 96\nheight = 72\n[probe]\npath = \"{}\"\n[[materials]]\nname = \"metal\"\n\
         lighting = \"pbr\"\nmetallic = 1.0\nroughness = 0.3\n[[objects]]\nshape = \"sphere\"\n\
         center = [0.0, 0.0, 0.0]\nradius = 1.0\nmaterial = \"metal\"\n",
        asset("probes/pisa.hdr").display()
    );
    let p = prepare("q-pbr", &toml);
    let q = &p.quality;
    let o = &q.features.objects[0];
    assert!(o.pbr && !o.mirror, "{o:?}");
    let m = quality::model();
    let at = |f: fn(&mut Settings)| {
        let mut s = q.chosen;
        f(&mut s);
        m.object_error(&q.features, o, &s)
    };
    let base = at(|_| {});
    assert!((base - m.pbr.floor).abs() < 1e-12, "{base} against the floor {}", m.pbr.floor);
    let quarter = at(|s| s.cube_step = -2);
    assert!((quarter - (m.pbr.floor.powi(2) + m.pbr.cube_quarter.powi(2)).sqrt()).abs() < 1e-12);
    // the same sphere as a mirror is predicted by the mirror model instead
    let mirror = prepare("q-pbr-mirror", &toml.replace("lighting = \"pbr\"\nmetallic = 1.0\n", "reflectivity = 1.0\n"));
    let om = &mirror.quality.features.objects[0];
    assert!(om.mirror && !om.pbr);
    // a pbr pixel costs its own term
    let mut f = q.features.clone();
    f.objects[0].sphere = false; // the exact-sphere term apart
    let t0 = m.frame_ms(&f, &q.chosen);
    f.objects[0].pixels *= 2.0;
    let t1 = m.frame_ms(&f, &q.chosen);
    assert!((t1 - t0 - o.pixels * 1e-6 * m.cost.ms_per_pbr_mpx).abs() < 1e-9, "{t0} {t1}");
}

#[test]
fn the_choice_is_deterministic_and_applied() {
    let toml = scene("quality = \"auto\"\nerror_budget = 0.02", "");
    let a = prepare("q-det-a", &toml);
    let b = prepare("q-det-b", &toml);
    let ja = serde_json::to_string(&a.quality).unwrap();
    assert_eq!(ja, serde_json::to_string(&b.quality).unwrap());
    let q = &a.quality;
    assert_eq!(q.mode, "auto");
    assert_eq!(q.features.objects.len(), 2);
    assert!(q.features.moving, "the chalk sphere orbits");
    // what was chosen is what the scene now renders with
    assert_eq!(a.scene.render.msaa, q.chosen.msaa);
    assert_eq!(a.scene.render.reflection_taps, q.chosen.reflection_taps);
    assert_eq!(a.scene.render.resolution_scale, q.chosen.resolution_scale);
    let rule = q.features.objects[0].capture_rule.unwrap();
    assert_eq!(a.scene.objects[0].capture.resolution, Some(quality::capture_size(rule, q.chosen.capture_step)));
    assert_eq!(a.info.cube_size, quality::cube_size(q.features.cube_rule, q.chosen.cube_step));
    let exact = matches!(a.scene.objects[0].shape, ibl::scene::Shape::Sphere { exact: true, .. });
    assert_eq!(exact, q.chosen.exact_spheres);
    assert_eq!(a.meshes.iter().filter(|m| m.object == 0).all(|m| m.sphere.is_some()), exact);
}

#[test]
fn the_cheapest_within_the_budget_is_chosen() {
    let m = quality::model();
    for budget in [0.005, 0.01, 0.03, 0.1] {
        let p = prepare("q-cheapest", &scene(&format!("quality = \"auto\"\nerror_budget = {budget}"), ""));
        let q = &p.quality;
        let f = &q.features;
        let all = grid(q);
        // every knob open but those the edges keep (msaa, scale, exact): 2 taps × 3 cube × 3
        // capture × 2 diffuse methods × the ways of drawing the one-sample frame's edges — as
        // they are, the edge filter, the meshes' silhouette coverage (not with 2 × 2
        // supersampling, where it does nothing): 3 without supersampling and 2 with it
        assert_eq!(all.len(), 36 * (3 + 2), "every knob should be open in this scene");
        assert!(all.iter().all(|s| !s.mesh_coverage || s.supersample == 1));
        for s in all {
            let (e, t) = (m.error(f, &s), m.frame_ms(f, &s));
            if q.met {
                assert!(q.predicted_error <= budget);
                assert!(e > budget || t >= q.predicted_frame_ms - 1e-3, "{s:?}: {e} {t} beats {q:?}");
            } else {
                // unmet: the knee, the cheapest within the margin of the best
                let best = q.best_error.unwrap();
                assert!(e >= best, "{s:?} is more accurate than the best");
                assert!(
                    e > best * (1.0 + quality::KNEE_MARGIN) || t >= q.predicted_frame_ms - 1e-3,
                    "{s:?} beats the knee"
                );
            }
        }
    }
}

#[test]
fn a_looser_budget_never_costs_more() {
    let mut last = f64::INFINITY;
    for budget in [0.002, 0.005, 0.01, 0.02, 0.05, 0.2] {
        let p = prepare("q-loose", &scene(&format!("quality = \"auto\"\nerror_budget = {budget}"), ""));
        assert!(p.quality.predicted_frame_ms <= last + 1e-9, "budget {budget}: {}", p.quality.predicted_frame_ms);
        last = p.quality.predicted_frame_ms;
    }
}

#[test]
fn explicit_keys_win() {
    let p = prepare(
        "q-explicit",
        &scene("quality = \"auto\"\nerror_budget = 0.5\nmsaa = 4\nreflection_taps = 4", "capture_resolution = 256"),
    );
    let q = &p.quality;
    let rule = q.features.objects[0].capture_rule.unwrap();
    let step = (256.0 / rule as f64).log2().round() as i32;
    assert_eq!((q.chosen.msaa, q.chosen.reflection_taps, q.chosen.capture_step), (4, 4, step));
    assert_eq!(p.scene.objects[0].capture.resolution, Some(256));
    assert_eq!(q.explicit, ["render.msaa", "render.reflection_taps", "objects.capture_resolution"]);
    // a huge budget otherwise takes the cheapest: one sample, one tap
    let cheap = prepare("q-explicit-none", &scene("quality = \"auto\"\nerror_budget = 0.5", ""));
    assert_eq!((cheap.quality.chosen.msaa, cheap.quality.chosen.reflection_taps), (1, 1));
}

/// The edges are not traded for time (src/quality.rs `candidates`; docs/frontier.md "Edges"):
/// exact spheres keep one sample a pixel and their analytic coverage, at full resolution, at any
/// budget; spheres the file makes meshes keep 4× MSAA; what the file sets itself is kept.
#[test]
fn auto_does_not_trade_the_edges_for_time() {
    for budget in [0.005, 0.05, 0.5] {
        let auto = format!("quality = \"auto\"\nerror_budget = {budget}");
        let p = prepare("q-edges", &scene(&auto, ""));
        let q = &p.quality;
        for s in grid(q).iter().chain([&q.chosen]) {
            assert_eq!((s.msaa, s.resolution_scale, s.exact_spheres), (1, 1.0, true), "{s:?}");
        }
        assert_eq!((p.scene.render.msaa, p.scene.render.resolution_scale), (1, 1.0));
        // the same spheres as meshes: 4× MSAA, or one sample with the edge filter or with the
        // silhouettes' coverage (never one ray a pixel as it is), whatever the budget; mesh or
        // exact may be chosen
        let mesh = prepare(
            "q-edges-mesh",
            &scene(&auto, "exact = false").replace("material = \"chalk\"\n", "material = \"chalk\"\nexact = false\n"),
        );
        // (the candidates from the msaa rule's 4, as the scene was before the choice)
        let rule = Settings { msaa: 4, edge_aa: false, mesh_coverage: false, ..mesh.quality.chosen };
        let allowed = [(4, false, false), (1, true, false), (1, false, true)];
        let offered = quality::candidates(&mesh.quality.features, &rule, Default::default());
        assert!(offered
            .iter()
            .all(|s| allowed.contains(&(s.msaa, s.edge_aa, s.mesh_coverage)) && s.resolution_scale == 1.0));
        for way in allowed {
            assert!(offered.iter().any(|s| (s.msaa, s.edge_aa, s.mesh_coverage) == way), "{way:?} is offered");
        }
        let r = &mesh.scene.render;
        let c = &mesh.quality.chosen;
        assert_eq!((c.msaa, c.edge_aa, c.mesh_coverage), (r.msaa, r.edge_aa, r.mesh_coverage), "budget {budget}");
        assert!(allowed.contains(&(r.msaa, r.edge_aa, r.mesh_coverage)), "budget {budget}");
        if budget == 0.5 {
            // a loose budget takes one sample a pixel, the cheaper frame
            assert_eq!(r.msaa, 1, "{c:?}");
            assert!(mesh.quality.predicted_edges <= budget);
        }
        // the file's own half resolution is kept (and supersampling, which the parser refuses
        // with it, is not offered)
        let half = prepare("q-edges-half", &scene(&format!("{auto}\nresolution_scale = 0.5"), ""));
        assert!(grid(&half.quality).iter().all(|s| s.resolution_scale == 0.5 && s.supersample == 1));
        assert_eq!(half.scene.render.resolution_scale, 0.5);
        assert_eq!(half.quality.chosen.supersample, 1);
    }
}

#[test]
fn an_unreachable_budget_says_so_and_takes_the_knee() {
    let p = prepare("q-unmet", &scene("quality = \"auto\"\nerror_budget = 0.000001", ""));
    let q = &p.quality;
    assert!(!q.met);
    assert!(q.reason.contains("no candidate") && q.reason.contains("within 10 %"), "{}", q.reason);
    let m = quality::model();
    let all: Vec<(f64, f64)> = grid(q).iter().map(|s| (m.error(&q.features, s), m.frame_ms(&q.features, s))).collect();
    let best = all.iter().map(|c| c.0).fold(f64::INFINITY, f64::min);
    assert_eq!(q.best_error, Some(best));
    // within the margin of the best, and no candidate within it is cheaper
    assert!(q.predicted_error <= best * (1.0 + quality::KNEE_MARGIN), "{} against {best}", q.predicted_error);
    let cheapest_within =
        all.iter().filter(|c| c.0 <= best * (1.0 + quality::KNEE_MARGIN)).map(|c| c.1).fold(f64::INFINITY, f64::min);
    assert!(
        (q.predicted_frame_ms - cheapest_within).abs() < 1e-3,
        "{} against {cheapest_within}",
        q.predicted_frame_ms
    );
    // and it is cheaper than the most accurate here (the scene's front has a knee)
    let dearest_best = all.iter().filter(|c| c.0 == best).map(|c| c.1).fold(f64::INFINITY, f64::min);
    assert!(q.predicted_frame_ms < dearest_best, "{} against {dearest_best}", q.predicted_frame_ms);
}

/// `auto` is the default, at the schema's budget (docs/frontier.md, "The default").
#[test]
fn a_file_without_quality_is_auto_at_the_default_budget() {
    let p = prepare("q-default", &scene("", ""));
    let q = &p.quality;
    assert_eq!(q.mode, "auto");
    assert_eq!(q.error_budget, ibl::scene::RenderSettings::default().error_budget);
    assert!(q.candidates > 1, "{q:?}");
    // the same file with its settings fixed by hand keeps the msaa rule's and the keys' defaults
    let m = prepare("q-default-manual", &scene("quality = \"manual\"", ""));
    assert_eq!((m.quality.mode, m.quality.chosen.reflection_taps, m.quality.chosen.supersample), ("manual", 4, 1));
}

#[test]
fn manual_scenes_keep_their_settings_and_get_a_prediction() {
    let p = prepare("q-manual", &scene("quality = \"manual\"\nmsaa = 1", ""));
    let q = &p.quality;
    assert_eq!(q.mode, "manual");
    assert_eq!(p.scene.render.msaa, 1);
    assert_eq!(q.chosen.msaa, 1);
    assert!(q.predicted_error > 0.0 && q.predicted_error.is_finite());
}

#[test]
fn the_writer_leaves_the_choice_out_of_the_file() {
    let p = prepare("q-write", &scene("quality = \"auto\"\nerror_budget = 0.05\nsupersample = 1", ""));
    // the resolve step leaves the user's scene as parsed: auto's choices are in `scene` only
    let parsed = ibl::scene::load_scene(&p.source.source_path).unwrap();
    assert!(p.source == parsed, "Prepared.source is the scene as parsed");
    assert!(p.scene != p.source, "auto chose something");
    let text = ibl::scene::to_toml(&p.source);
    assert!(text.contains("quality = \"auto\"") && text.contains("error_budget = 0.05"), "{text}");
    assert!(text.contains("supersample = 1"), "an explicit key is kept");
    for key in ["msaa =", "reflection_taps =", "resolution_scale =", "capture_resolution =", "exact =", "diffuse = \""]
    {
        assert!(!text.contains(key), "{key} was chosen by auto, not written by the user:\n{text}");
    }
    // and reading it back makes the same choice
    let again = prepare("q-write-again", &text);
    assert_eq!(again.quality.chosen, p.quality.chosen);
}

#[test]
fn bad_budgets_are_refused() {
    for (v, what) in [("0.0", "in (0, 1]"), ("1.5", "in (0, 1]"), ("\"low\"", "")] {
        let path = write_scene("q-bad", &scene(&format!("quality = \"auto\"\nerror_budget = {v}"), ""));
        let e = format!("{:#}", Prepared::load(&path, None).err().expect("must fail"));
        assert!(e.contains("render.error_budget") && e.contains(what), "{e}");
    }
    let path = write_scene("q-bad-mode", &scene("quality = \"best\"", ""));
    let e = format!("{:#}", Prepared::load(&path, None).err().expect("must fail"));
    assert!(e.contains("render.quality") && e.contains("best"), "{e}");
}

/// The model sizes a capture as the renderer does (src/render/capture.rs `plan`): a glossy
/// mirror's capture by its sharpest lobe (4 √n, here under the screen rule's), a mirror alone
/// in its scene with none (it reads the static probe), a plain mirror by its radius on screen.
#[test]
fn the_model_sees_the_captures_the_renderer_makes() {
    let glossy = scene("quality = \"auto\"", "")
        .replace("reflectivity = 1.0\n", "reflectivity = 1.0\nreflection_shininess = 8.0\n");
    let p = prepare("q-glossy-capture", &glossy);
    let made = p.scene.objects[0].capture.resolution;
    let rule = p.quality.features.objects[0].capture_rule;
    assert_eq!(rule, Some(ibl::render::glossy_capture_face(8.0)), "{made:?}");
    let plain = prepare("q-plain-capture", &scene("quality = \"auto\"", ""));
    let plain_rule = plain.quality.features.objects[0].capture_rule.unwrap();
    assert!(plain_rule > rule.unwrap(), "the screen rule {plain_rule} is finer than the lobe's");
    let alone = scene("quality = \"auto\"", "").split("[[objects]]\nname = \"chalk\"").next().unwrap().to_string();
    let lone = prepare("q-lone-capture", &alone);
    assert_eq!(lone.quality.features.objects[0].capture_rule, None);
}

/// The budget is stated in what people see (src/quality.rs `Model::error`): the larger of the
/// objects' median and the silhouettes' edge term. Here a budget the objects' median meets at
/// one shading sample a pixel but the edges do not makes `auto` supersample.
#[test]
fn the_budget_sees_the_edges() {
    let m = quality::model();
    // a lone mirror ball, large on screen: its objects' median is small, its rim is not
    let lone = |render: &str| {
        let s = scene(render, "");
        s[..s.find("[[objects]]\nname = \"chalk\"").unwrap()]
            .replace("position = [0.0, 0.6, 4.0]", "position = [0.0, 0.3, 2.2]")
    };
    let probe = prepare("q-seen-probe", &lone("quality = \"auto\"\nerror_budget = 0.5"));
    let f = &probe.quality.features;
    assert_eq!(f.objects.len(), 1);
    let at = |ss: u32, taps: u32| Settings { supersample: ss, reflection_taps: taps, ..probe.quality.chosen };
    let (one, two) = (at(1, 4), at(2, 4));
    let (e1, e2) = (m.edge_error(f, &one), m.edge_error(f, &two));
    assert!(e2 < e1, "supersampling lowers the predicted edge term: {e2} against {e1}");
    let budget = (e1 + e2) / 2.0;
    // premise: the objects' median alone would have let one sample a pixel through
    assert!(m.scene_error(f, &one) <= budget, "{} against {budget}", m.scene_error(f, &one));
    let p = prepare("q-seen", &lone(&format!("quality = \"auto\"\nerror_budget = {budget}")));
    let q = &p.quality;
    assert_eq!(q.chosen.supersample, 2, "{q:?}");
    assert!(q.met && q.predicted_edges <= budget, "{q:?}");
    assert_eq!(q.predicted_error, q.predicted_median.max(q.predicted_edges));
    assert_eq!(q.predicted_edges, m.edge_error(f, &q.chosen));
    // a plane drawn by its analytic coverage is predicted as one, a flat-shaded one by one ray
    let mut g = f.clone();
    g.objects[0].mirror = false;
    g.objects[0].sphere = false;
    g.objects[0].plane = true;
    let covered = m.object_edge_error(&g, &g.objects[0], &one);
    g.objects[0].plane = false;
    let ray = m.object_edge_error(&g, &g.objects[0], &one);
    assert_eq!((covered, ray), (m.edges.diffuse.coverage, m.edges.diffuse.one_ray));
}

/// Where no model term sees the probe cube (a diffuse sphere alone), every cube size predicts
/// the same error and cost, and the tie keeps the rule's cube: the silhouettes blend in the
/// background drawn from it (docs/frontier.md, "The budget in what people see").
#[test]
fn a_tie_keeps_the_rules_cube() {
    let s = scene("quality = \"auto\"\nerror_budget = 0.5", "");
    let (i, j) = (s.find("[[objects]]\nname = \"mirror\"").unwrap(), s.find("[[objects]]\nname = \"chalk\"").unwrap());
    let p = prepare("q-tie", &format!("{}{}", &s[..i], &s[j..]));
    let q = &p.quality;
    assert_eq!(q.features.objects.len(), 1);
    let m = quality::model();
    let at = |step: i32| Settings { cube_step: step, ..q.chosen };
    for step in [-1, -2] {
        assert_eq!(m.error(&q.features, &at(step)), m.error(&q.features, &at(0)), "premise: a tie");
        assert_eq!(m.frame_ms(&q.features, &at(step)), m.frame_ms(&q.features, &at(0)), "premise: a tie");
    }
    assert_eq!(q.chosen.cube_step, 0, "{q:?}");
    assert_eq!(p.info.cube_size, quality::cube_size(q.features.cube_rule, 0));
}

/// `diffuse = "irradiance-map"` is one of the knobs: taken where only it meets the budget, not
/// where SH already does (the map is a convolution when the probe loads; the frame costs the
/// same), and never against the file's own `diffuse` (docs/frontier.md, "The irradiance map
/// as a knob").
#[test]
fn the_irradiance_map_is_taken_where_the_budget_needs_it() {
    let m = quality::model();
    assert!(m.diffuse.irradiance_map < 1.0, "the fitted map lowers the diffuse floor: {:?}", m.diffuse);
    // a chalk sphere alone under Rooitou Park's sun, where order-2 SH is least exact
    let chalk = |render: &str| {
        let s = scene(render, "");
        let start = s.find("[[objects]]\nname = \"mirror\"").unwrap();
        let end = s.find("[[objects]]\nname = \"chalk\"").unwrap();
        let s = format!("{}{}", &s[..start], &s[end..]);
        s.replace(
            &asset("probes/pisa.hdr").display().to_string(),
            &asset("probes/rooitou_park_1k.hdr").display().to_string(),
        )
        .replace("animation = {", "# animation = {")
    };
    let loose = prepare("q-map-loose", &chalk("quality = \"auto\"\nerror_budget = 0.5"));
    let f = &loose.quality.features;
    assert_eq!(f.objects.len(), 1);
    let sh = loose.quality.chosen;
    assert!(!sh.irradiance_map, "a budget SH meets keeps SH: {:?}", loose.quality);
    assert_eq!(loose.scene.render.diffuse, ibl::scene::DiffuseMethod::Sh);
    let map = Settings { irradiance_map: true, ..sh };
    let (e_sh, e_map) = (m.error(f, &sh), m.error(f, &map));
    assert!(e_map < e_sh, "premise: the map is predicted more accurate here ({e_map} against {e_sh})");
    assert_eq!(m.frame_ms(f, &sh), m.frame_ms(f, &map), "and no dearer a frame");
    let budget = (e_sh + e_map) / 2.0;
    let tight = prepare("q-map-tight", &chalk(&format!("quality = \"auto\"\nerror_budget = {budget}")));
    let q = &tight.quality;
    assert!(q.met && q.chosen.irradiance_map, "{q:?}");
    assert_eq!(tight.scene.render.diffuse, ibl::scene::DiffuseMethod::IrradianceMap, "and applied");
    // the file's own choice is kept, and said to be
    let kept = prepare("q-map-kept", &chalk(&format!("quality = \"auto\"\nerror_budget = {budget}\ndiffuse = \"sh\"")));
    assert!(!kept.quality.chosen.irradiance_map, "{:?}", kept.quality);
    assert!(kept.quality.explicit.contains(&"render.diffuse"), "{:?}", kept.quality.explicit);
    assert_eq!(kept.scene.render.diffuse, ibl::scene::DiffuseMethod::Sh);
    // nor where the app's diffuse menu changed SH to something else (no explicit key)
    let mut edited = tight.source.clone();
    edited.render.diffuse = ibl::scene::DiffuseMethod::None;
    assert!(!edited.render.explicit.diffuse);
    let none = Prepared::from_scene(&edited, None).unwrap();
    assert!(!none.quality.chosen.irradiance_map, "{:?}", none.quality);
    assert_eq!(none.scene.render.diffuse, ibl::scene::DiffuseMethod::None);
    // nor where local light comes from live captures (the orbiting chalk sphere's SH hold its
    // neighbour's light, which the map would drop)
    let live = prepare("q-map-live", &scene("quality = \"auto\"\nerror_budget = 0.01\nlocal_light = true", ""));
    assert!(live.quality.features.live_local_light, "{:?}", live.quality.features);
    assert!(grid(&live.quality).iter().all(|s| !s.irradiance_map));
    assert_eq!(live.scene.render.diffuse, ibl::scene::DiffuseMethod::Sh);
}
