"""The models of [render] quality = "auto": the Python twins of src/quality.rs agree with what
the renderer predicts (same model file), and the fit recovers a known model from points that
model generated."""
import copy
import json
import subprocess

import pytest

from pytools import quality_fit as Q
from pytools.io import ToolError

from test_renderer import REPO, ibl_bin

SCENES = {
    "mirror_alone": """
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = 96
height = 80
[probe]
path = "{probe}"
[render]
{render}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[objects]]
name = "mirror"
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "mirror"
""",
    "pair_moving": """
[camera]
position = [0.0, 1.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
width = 96
height = 64
[probe]
path = "{probe}"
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
[[objects]]
name = "chalk"
shape = "sphere"
center = [0.6, 0.0, 0.0]
radius = 0.5
material = "chalk"
animation = {{ kind = "orbit", center = [0.0, 0.0, 0.0], axis = [0.0, 1.0, 0.0], period_s = 4.0 }}
[[objects]]
name = "ground"
shape = "plane"
center = [0.0, -0.5, 0.0]
normal = [0.0, 1.0, 0.0]
size = 6.0
material = "chalk"
""",
    "pbr_alone": """
[camera]
width = 96
height = 80
[probe]
path = "{probe}"
[render]
{render}
[[objects]]
name = "spheres"
shape = "gltf"
path = "%s"
""" % (REPO / "assets" / "models" / "MetalRoughSpheresNoTextures.glb"),
}


def render_quality(tmp_path, name, render):
    probe = REPO / "assets" / "probes" / "rooitou_park_1k.hdr"
    scene = tmp_path / f"{name}.toml"
    scene.write_text(SCENES[name].format(probe=probe, render=render))
    out = tmp_path / f"{name}-out"
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out)], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return json.loads((out / "frame.json").read_text())


@pytest.mark.parametrize("name", sorted(SCENES))
def test_python_twins_predict_what_the_renderer_predicts(tmp_path, name):
    pts = []
    for render in ["", 'quality = "manual"\nmsaa = 1\nreflection_taps = 1', 'quality = "auto"\nerror_budget = 0.02',
                   'quality = "auto"\nerror_budget = 0.3']:
        q = render_quality(tmp_path, name, render)["quality"]
        pts.append({"scene": name, "point": render or "defaults", "quality": q})
    assert Q.check_twins({"points": pts}) == 4
    # and a twin that disagrees is caught
    bad = copy.deepcopy(pts)
    bad[0]["quality"]["predicted_error"] *= 1.01
    with pytest.raises(ToolError):
        Q.check_twins({"points": bad})
    # points rendered with another model file are not compared
    bad[0]["quality"]["model"] = "another fit"
    assert Q.check_twins({"points": bad}) == 3


def synthetic_frontier(model, edges=False):
    """Points of seven scenes (a lone mirror, mirror + diffuse pairs, diffuse and pbr objects)
    whose measured errors and times are exactly what `model` predicts; with `edges`, their
    edge terms too, and a point of one ray a pixel."""
    def obj(mirror, px, r, cap, pbr=False, triangles=None):
        return {"mirror": mirror, "pbr": pbr, "pixels": px, "radius_px": r, "sphere": triangles is None,
                "capture_rule": cap, "triangles": triangles or 0.0}
    scenes = {
        "alone": {"width": 256, "height": 256, "objects": [obj(True, 34000, 104, 128)],
                  "sun_share": 0.03, "probe_detail": 0.012, "moving": False, "cube_rule": 128},
        "pair": {"width": 320, "height": 240, "objects": [obj(True, 7000, 48, 64), obj(False, 7000, 48, None)],
                 "sun_share": 0.5, "probe_detail": 0.03, "moving": True, "cube_rule": 512,
                 "parallax_steps": 4},
        "still_pair": {"width": 320, "height": 240,
                       "objects": [obj(True, 12000, 70, 128), obj(False, 5000, 40, None)],
                       "sun_share": 0.1, "probe_detail": 0.02, "moving": False, "cube_rule": 256,
                       "parallax_steps": 4, "baked": True},
        "sun": {"width": 256, "height": 256, "objects": [obj(False, 30000, 100, None)],
                "sun_share": 0.8, "probe_detail": 0.02, "moving": False, "cube_rule": 512},
        "calm": {"width": 256, "height": 256, "objects": [obj(False, 30000, 100, None)],
                 "sun_share": 0.03, "probe_detail": 0.012, "moving": False, "cube_rule": 128},
        "helmet": {"width": 320, "height": 240, "objects": [obj(False, 19000, 90, None, pbr=True)],
                   "sun_share": 0.1, "probe_detail": 0.01, "moving": False, "cube_rule": 256},
        "model": {"width": 320, "height": 240, "objects": [obj(False, 15000, 80, None, triangles=12000.0)],
                  "sun_share": 0.05, "probe_detail": 0.015, "moving": False, "cube_rule": 256},
        "pbr_pair": {"width": 320, "height": 240,
                     "objects": [obj(False, 9000, 60, None, pbr=True), obj(False, 5000, 40, None)],
                     "sun_share": 0.2, "probe_detail": 0.02, "moving": False, "cube_rule": 256},
    }
    for f in scenes.values():
        f["sphere_coverage"] = edges   # (without it the msaa1 error terms apply to every sphere)
    base = {"msaa": 4, "supersample": 1, "reflection_taps": 4, "resolution_scale": 1.0,
            "exact_spheres": True, "cube_step": 0, "capture_step": 0, "irradiance_map": False,
            "edge_aa": False, "mesh_coverage": False}
    variations = [("defaults", {}), ("msaa=1", {"msaa": 1}), ("ss=2", {"supersample": 2}),
                  ("msaa=1+coverage=false", {"msaa": 1, "coverage": False}),
                  ("taps=1", {"reflection_taps": 1}), ("scale=0.5", {"resolution_scale": 0.5}), ("exact=false", {"exact_spheres": False}),
                  ("cube=rule/2", {"cube_step": -1}), ("cube=rule/4", {"cube_step": -2}),
                  ("capture=rule/2", {"capture_step": -1}), ("capture=rule*2", {"capture_step": 1}),
                  ("diffuse=irradiance-map", {"irradiance_map": True}),
                  ("msaa1+edge_aa", {"msaa": 1, "edge_aa": True}),
                  ("msaa1+edge_aa+coverage=false", {"msaa": 1, "edge_aa": True, "coverage": False}),
                  ("msaa1+mesh_coverage", {"msaa": 1, "mesh_coverage": True})]
    pts = []
    for name, f in scenes.items():
        for vname, v in variations:
            v = dict(v)
            fv = dict(f, sphere_coverage=v.pop("coverage", f["sphere_coverage"]))
            s = {**base, **v}
            if vname in ("msaa=1+coverage=false", "msaa1+edge_aa+coverage=false") and not edges:
                continue
            per = {f"o{k}": {"median_rel": Q.object_error(model, fv, o, s)} for k, o in enumerate(f["objects"])}
            errors = {"objects": {"median_rel": Q.predict_error(model, fv, s)}, "per_object": per}
            if edges:
                errors["edges"] = {"median_rel": Q.predict_edges(model, fv, s, safety=False)}
            pts.append({"scene": name, "role": "fit", "point": vname,
                        "kind": "defaults" if vname == "defaults" else "axis",
                        "quality": {"features": fv, "chosen": s}, "errors": errors,
                        "frame_ms": Q.predict_ms(model, fv, s)})
    return {"points": pts}


def test_the_fit_recovers_the_model_that_made_the_points():
    truth = Q._embedded_model()
    truth = copy.deepcopy({k: truth[k] for k in ("version", "fitted_from", "mirror", "diffuse", "pbr", "cost")})
    truth["mirror"]["msaa1"] = 0.002
    truth["diffuse"]["msaa1"] = 0.001
    truth["diffuse"]["floor_local_baked"] = 0.004
    truth["pbr"] = {"floor": 0.09, "floor_local": 0.02, "msaa1": 0.004, "mesh": 0.003,
                    "half_resolution": 0.03, "cube_half": 0.002, "cube_quarter": 0.006,
                    "supersample2": 0.65}
    truth["cost"]["ms_per_pbr_mpx"] = 40.0
    truth["cost"]["ms_per_parallax_mpx"] = 30.0
    truth["cost"]["ms_per_parallax_mpx_msaa4"] = 20.0
    truth["cost"]["ms_per_mpx_edge_aa"] = 40.0
    truth["cost"]["ms_per_mpx_mesh_coverage"] = 5.0
    truth["cost"]["ms_per_ktri_mesh_coverage"] = 0.3
    got = Q.fit(synthetic_frontier(truth), source="synthetic")
    for part in ("mirror", "diffuse", "pbr", "cost"):
        for k, v in truth[part].items():
            assert got[part][k] == pytest.approx(v, rel=2e-3, abs=1e-6), f"{part}.{k}: {got[part][k]} vs {v}"
    assert got["fit_quality"]["cost_median_abs_rel"] < 1e-6
    # held-out scenes and auto points are never fitted
    fr = synthetic_frontier(truth)
    for p in fr["points"]:
        p["role"] = "heldout"
    with pytest.raises(ToolError):
        Q.fit(fr)


EDGE_TRUTH = {"mirror": {"coverage": 0.7, "msaa4": 0.8, "one_ray": 0.5},
              "diffuse": {"coverage": 0.02, "msaa4": 0.06, "one_ray": 0.1},
              "pbr": {"coverage": 0.12, "msaa4": 0.1, "one_ray": 0.2},
              "mesh": 1.4, "taps1": 1.5, "supersample2": 0.6, "half_resolution": 2.0, "edge_aa": 0.55,
              "mesh_coverage": 0.45, "safety": 1.0}


def test_the_edge_fit_recovers_the_edge_model_that_made_the_points():
    truth = copy.deepcopy(Q._embedded_model())
    truth["edges"] = copy.deepcopy(EDGE_TRUTH)
    got = Q.fit(synthetic_frontier(truth, edges=True), source="synthetic")["edges"]
    for k, v in EDGE_TRUTH.items():
        if isinstance(v, dict):
            for d, x in v.items():
                assert got[k][d] == pytest.approx(x, rel=2e-3), f"edges.{k}.{d}: {got[k][d]} vs {x}"
        else:
            assert got[k] == pytest.approx(v, rel=2e-3), f"edges.{k}: {got[k]} vs {v}"
    # the budget's measure is the larger of the two predictions
    f = synthetic_frontier(truth)["points"][0]["quality"]["features"]
    s = synthetic_frontier(truth)["points"][0]["quality"]["chosen"]
    assert Q.predict_seen(truth, f, s) == max(Q.predict_error(truth, f, s), Q.predict_edges(truth, f, s))
    # a frontier without edge terms keeps the base model's edge part
    kept = Q.fit(synthetic_frontier(truth), base=truth, only=["mirror", "diffuse", "pbr"])
    assert kept["edges"] == truth["edges"]


def test_a_fit_of_one_class_keeps_the_others():
    """frontier-fit --only pbr: the pbr terms from the points, mirror and diffuse as the base
    model has them (a refit of those is a separate decision, docs/frontier.md)."""
    truth = copy.deepcopy(Q._embedded_model())
    truth["pbr"] = {"floor": 0.09, "floor_local": 0.02, "msaa1": 0.004, "mesh": 0.003,
                    "half_resolution": 0.03, "cube_half": 0.002, "cube_quarter": 0.006,
                    "supersample2": 0.65}
    base = copy.deepcopy(truth)
    base["mirror"] = {k: v * 2 for k, v in base["mirror"].items()}   # not what made the points
    got = Q.fit(synthetic_frontier(truth), only=["pbr"], base=base)
    assert got["mirror"] == base["mirror"] and got["diffuse"] == base["diffuse"]
    base["safety"] = 1.2   # the kept parts' calibration is a floor on the factor
    assert Q.fit(synthetic_frontier(truth), only=["pbr"], base=base)["safety"] == 1.2
    for k, v in truth["pbr"].items():
        assert got["pbr"][k] == pytest.approx(v, rel=2e-3, abs=1e-6), k
    # a full fit recovers the truth instead
    assert Q.fit(synthetic_frontier(truth))["mirror"]["floor"] == pytest.approx(truth["mirror"]["floor"], rel=2e-3)


def test_heldout_check_reads_budget_ratio_and_time():
    pts = [{"scene": "s", "role": "heldout", "kind": "auto", "budget": b, "frame_ms": t,
            "errors": {"objects": {"median_rel": e}}, "quality": {"predicted_error": e, "met": True}}
           for b, t, e in ((0.01, 10.0, 0.012), (0.05, 8.0, 0.07))]
    r = Q.heldout_check({"points": pts})["s"]
    assert r["1%"]["within_1.25x"] and not r["5%"]["within_1.25x"]
    assert r["time_ratio_loose_over_tight"] == pytest.approx(0.8)
    # the edge term counts: a median within the budget with edges beyond it is not
    pts[0]["errors"]["edges"] = {"median_rel": 0.02}
    r = Q.heldout_check({"points": pts})["s"]
    assert r["1%"]["measured"] == 0.02 and not r["1%"]["within_1.25x"]


def test_the_silhouette_cost_is_fitted_from_its_own_pass():
    """frontier-fit --only edges: the silhouette pass's time (`passes.silhouette`) as a cost per
    frame megapixel (its copy of the frame) and per thousand mesh triangles (its edges)."""
    def point(w, h, tris, exact=True):
        f = {"width": w, "height": h, "objects": [
            {"mirror": False, "pbr": False, "pixels": 1000, "radius_px": 20, "sphere": False,
             "capture_rule": None, "triangles": tris},
            {"mirror": False, "pbr": False, "pixels": 1000, "radius_px": 20, "sphere": True,
             "capture_rule": None, "triangles": 5000.0}]}
        s = {"msaa": 1, "supersample": 1, "reflection_taps": 4, "resolution_scale": 1.0,
             "exact_spheres": exact, "cube_step": 0, "capture_step": 0, "mesh_coverage": True}
        ktris = tris * 1e-3 + (0.0 if exact else 5.0)
        return {"quality": {"features": f, "chosen": s},
                "passes": {"silhouette": 6.0 * w * h * 1e-6 + 0.25 * ktris}}
    pts = [point(320, 240, 12000.0), point(1280, 720, 15000.0), point(256, 256, 12.0, exact=False)]
    got = Q.mesh_coverage_cost(pts + [{"quality": pts[0]["quality"], "passes": {}}])
    assert got["ms_per_mpx_mesh_coverage"] == pytest.approx(6.0, rel=1e-6)
    assert got["ms_per_ktri_mesh_coverage"] == pytest.approx(0.25, rel=1e-6)
    assert Q.mesh_coverage_cost(pts[:1]) is None
