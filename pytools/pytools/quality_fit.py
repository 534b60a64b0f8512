"""Fit the models of `[render] quality = "auto"` to a measured frontier, and check them.

`python -m pytools frontier-fit FRONTIER.json --out assets/frontier/model.json` reads the
points of the suite's "fit" scenes (never the held-out ones) and writes the model the renderer
embeds at build time (src/quality.rs reads it; the format is that struct's serde form).

The error model is per object: e = sqrt(floor² + Σ term²) (docs/frontier.md). Each term is
fitted from the one-at-a-time points: the excess sqrt(e² − e_defaults²) of every object of
that class, median over objects and scenes. The floors come from the defaults points. The cost
model is a non-negative least-squares fit of the median frame time over every fit point.

`predict_error` and `predict_ms` are the CPU twins of `Model::scene_error` and
`Model::frame_ms` in src/quality.rs (same names, same arithmetic): `check_twins` compares them
with the predictions the renderer wrote into frame.json for every point of a frontier run."""
from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path

import numpy as np

from . import cli, ibl_cli
from .io import ToolError

COST_TERMS = ("fixed_ms", "ms_per_mpx", "ms_per_mpx_msaa4", "ms_per_mirror_mpx_taps4",
              "ms_per_sphere_mpx_exact", "ms_per_capture_mtexel",
              "ms_per_mpx_upsample", "ms_per_pbr_mpx", "ms_per_parallax_mpx",
              "ms_per_parallax_mpx_msaa4", "ms_per_mpx_edge_aa",
              "ms_per_mpx_mesh_coverage", "ms_per_ktri_mesh_coverage")


# --------------------------------------------------------------------------------------------
# twins of src/quality.rs
# --------------------------------------------------------------------------------------------

def _shift(n: int, step: int) -> int:
    return n << step if step >= 0 else n >> -step


def capture_size(rule: int, step: int) -> int:
    return min(max(_shift(rule, step), 16), 1024)


def object_error(model: dict, f: dict, o: dict, s: dict) -> float:
    """Model::object_error."""
    local = len(f["objects"]) > 1
    ss = model["mirror"]["supersample2"] if s["supersample"] >= 2 else 1.0
    silhouette = 100.0 / max(o["radius_px"], 1.0)
    # one sample a pixel aliases the silhouette, unless the sphere's coverage draws it
    aliased = s["msaa"] < 4 and not (o["sphere"] and s["exact_spheres"]
                                     and f.get("sphere_coverage", False))
    if o.get("pbr"):
        p = model["pbr"]
        floor = (p["floor"] + (p["floor_local"] if local else 0.0)) * \
            (p["supersample2"] if s["supersample"] >= 2 else 1.0)
        e2 = floor * floor
        if aliased:
            e2 += (p["msaa1"] * silhouette * ss) ** 2
        if o["sphere"] and not s["exact_spheres"]:
            e2 += (p["mesh"] * ss) ** 2
        if s["resolution_scale"] < 1.0:
            e2 += p["half_resolution"] ** 2
        e2 += {0: 0.0, -1: p["cube_half"]}.get(s["cube_step"], p["cube_quarter"]) ** 2
        return math.sqrt(e2)
    if o["mirror"]:
        m = model["mirror"]
        terms = [m["floor"]]
        if s["reflection_taps"] == 1:
            terms.append(m["taps1"])
        if o["sphere"] and not s["exact_spheres"]:
            terms.append(m["mesh"])
        if aliased:
            terms.append(m["msaa1"] * silhouette)
        if s["resolution_scale"] < 1.0:
            terms.append(m["half_resolution"])
        terms.append({0: 0.0, -1: m["cube_half"]}.get(s["cube_step"], m["cube_quarter"]))
        if o["capture_rule"] is not None:
            terms.append({-1: m["capture_half"], 1: m["capture_double"]}.get(s["capture_step"], 0.0))
        gain = m["local_gain"] if local else 1.0
        aliasing = sum(t * t for t in terms) * (ss * gain * f["probe_detail"]) ** 2
        loc = m["floor_local"] if local else 0.0
        return math.sqrt(aliasing + loc * loc)
    d = model["diffuse"]
    local_floor = 0.0 if not local else d["floor_local_baked"] if f.get("baked") else d["floor_local"]
    mp = d.get("irradiance_map", 1.0) if s.get("irradiance_map") else 1.0
    floor = (d["floor"] + d["floor_per_sun_share"] * f["sun_share"]) * mp + local_floor
    e2 = floor * floor
    if aliased:
        e2 += (d["msaa1"] * silhouette * ss) ** 2
    if o["sphere"] and not s["exact_spheres"]:
        e2 += (d["mesh"] * ss) ** 2
    if s["resolution_scale"] < 1.0:
        e2 += d["half_resolution"] ** 2
    return math.sqrt(e2)


def predict_error(model: dict, f: dict, s: dict, safety: bool = True) -> float:
    """Model::scene_error: the pixel-weighted mean of the objects' errors, times the safety
    factor (without it: `safety=False`, what the fit compares with)."""
    e = _pixel_weighted_mean(f, lambda o: object_error(model, f, o, s))
    return e * (model.get("safety", 1.0) if safety else 1.0)


def _pixel_weighted_mean(f: dict, per_object) -> float:
    """pixel_weighted_mean: `per_object` over the objects, weighted by their pixels."""
    w = [max(o["pixels"], 1e-9) for o in f["objects"]]
    if not w:
        return 0.0
    return sum(wi * per_object(o) for wi, o in zip(w, f["objects"])) / sum(w)


def object_edge_error(model: dict, f: dict, o: dict, s: dict) -> float:
    """Model::object_edge_error: the class's term for how the silhouette is drawn, times the
    settings' factors (without the safety factor)."""
    e = model["edges"]
    rim = o["mirror"] and o["sphere"]   # a mirror mesh's silhouette is drawn as a diffuse one's
    cls = e["pbr"] if o.get("pbr") else e["mirror"] if rim else e["diffuse"]
    analytic = (o["sphere"] and s["exact_spheres"]) or o.get("plane", False)
    if s["msaa"] >= 4:
        x = cls["msaa4"]
    elif analytic and f.get("sphere_coverage", False):
        x = cls["coverage"]
    elif silhouettes_drawn(s):
        x = cls["one_ray"] * e.get("mesh_coverage", 1.0)
    else:
        x = cls["one_ray"] * (e.get("edge_aa", 1.0) if s.get("edge_aa") else 1.0)
    if rim:
        x *= f["probe_detail"]
        if s["reflection_taps"] == 1:
            x *= e["taps1"]
    if o["sphere"] and not s["exact_spheres"]:
        x *= e["mesh"]
    if s["supersample"] >= 2:
        x *= e["supersample2"]
    if s["resolution_scale"] < 1.0:
        x *= e["half_resolution"]
    return x


def predict_edges(model: dict, f: dict, s: dict, safety: bool = True) -> float:
    """Model::edge_error: the pixel-weighted mean of the objects' edge terms, times the edge
    model's safety factor."""
    e = _pixel_weighted_mean(f, lambda o: object_edge_error(model, f, o, s))
    return e * (model["edges"].get("safety", 1.0) if safety else 1.0)


def predict_seen(model: dict, f: dict, s: dict) -> float:
    """Model::error, the measure the budget is stated in: the larger of the objects' median and
    the edge term."""
    return max(predict_error(model, f, s), predict_edges(model, f, s))


def cost_features(f: dict, s: dict) -> list:
    """The features the cost model multiplies, in COST_TERMS order."""
    scale = s["resolution_scale"]
    ss2 = s["supersample"] ** 2 * scale * scale
    msaa4 = 1.0 if s["msaa"] >= 4 else 0.0
    frame_mpx = f["width"] * f["height"] * 1e-6
    mpx = frame_mpx * ss2
    mirror = sum(o["pixels"] for o in f["objects"] if o["mirror"]) * 1e-6 * ss2
    sphere = sum(o["pixels"] for o in f["objects"] if o["sphere"]) * 1e-6 * ss2
    pbr = sum(o["pixels"] for o in f["objects"] if o.get("pbr")) * 1e-6 * ss2
    par = (sum(o["pixels"] * math.log2(capture_size(o["capture_rule"], s["capture_step"]) / 16) / 2
               for o in f["objects"] if o["mirror"] and o["capture_rule"] is not None)
           * 1e-6 * ss2 if f.get("parallax_steps", 0) > 0 else 0.0)
    cap = (sum(6.0 * capture_size(o["capture_rule"], s["capture_step"] if o["mirror"] else 0) ** 2 * 1e-6
               for o in f["objects"] if o["capture_rule"] is not None) if f["moving"] else 0.0)
    covered = silhouettes_drawn(s)
    return [1.0, mpx, mpx * msaa4, mirror if s["reflection_taps"] == 4 else 0.0,
            sphere if s["exact_spheres"] else 0.0, cap,  # (captures: one sample, whatever msaa)
            frame_mpx if scale < 1.0 else 0.0, pbr, par, par * msaa4,
            frame_mpx if s.get("edge_aa") else 0.0,
            frame_mpx if covered else 0.0, mesh_ktris(f, s) if covered else 0.0]


def silhouettes_drawn(s: dict) -> bool:
    """Settings::silhouettes_drawn: `mesh_coverage` at one sample a pixel, on the camera's own
    pixels (no supersampling, full resolution)."""
    return (bool(s.get("mesh_coverage")) and s["msaa"] == 1 and s["supersample"] == 1
            and s["resolution_scale"] >= 1.0)


def mesh_ktris(f: dict, s: dict) -> float:
    """mesh_ktris: thousands of triangles of the meshes whose silhouettes `mesh_coverage` draws
    (not exact spheres', nor planes')."""
    return sum(o.get("triangles", 0.0) * 1e-3 for o in f["objects"]
               if not o.get("plane", False) and not (o["sphere"] and s["exact_spheres"]))


def predict_ms(model: dict, f: dict, s: dict) -> float:
    """Model::frame_ms."""
    return float(sum(model["cost"].get(k, 0.0) * x for k, x in zip(COST_TERMS, cost_features(f, s))))


# --------------------------------------------------------------------------------------------
# the fit
# --------------------------------------------------------------------------------------------

def _settings(p: dict) -> dict:
    """The settings a point ran with (the renderer's own record; msaa as it ran)."""
    s = dict(p["quality"]["chosen"])
    aa = (p.get("settings") or {}).get("antialiasing") or {}
    if "msaa" in aa:
        s["msaa"] = aa["msaa"]
    s["edge_aa"] = bool(aa.get("edge_aa", s.get("edge_aa", False)))
    s["mesh_coverage"] = bool(aa.get("mesh_coverage", s.get("mesh_coverage", False)))
    s.setdefault("irradiance_map", False)   # (points from before the knob)
    return s


def _object_errors(p: dict) -> list:
    """Measured median per object, in the scene's object order (None where unmeasured)."""
    per = list(p["errors"]["per_object"].values())
    return [v.get("median_rel") for v in per]


def _fit_points(frontier: dict, roles) -> tuple:
    """The measured non-auto points of the `roles` scenes, by scene, and each scene's defaults
    point (None where it has none)."""
    pts = [p for p in frontier["points"] if p.get("role") in roles and p.get("kind") != "auto"
           and p.get("quality") and p["errors"]["objects"]["median_rel"] is not None]
    by_scene: dict = {}
    for p in pts:
        by_scene.setdefault(p["scene"], []).append(p)
    defaults = {s: next((p for p in ps if p["kind"] == "defaults"), None) for s, ps in by_scene.items()}
    return pts, by_scene, defaults


def _map_factor(by_scene: dict, defaults: dict, floor_local: float, floor_local_baked: float) -> float:
    """The irradiance map's factor on the probe's part of the diffuse floor: per diffuse object
    at a point that differs from its scene's defaults only by `diffuse = "irradiance-map"`,
    (e_map − L) / (e_sh − L) with L the object's local floor; the median, in 0.05..1 (the
    map is the exact E, never worse than SH by the model), 1 without such points."""
    ratios = []
    for s, ps in by_scene.items():
        d = defaults[s]
        f = d["quality"]["features"]
        local = len(f["objects"]) > 1
        loc = 0.0 if not local else floor_local_baked if f.get("baked") else floor_local
        s0 = _settings(d)
        for p in ps:
            s1 = _settings(p)
            if p["kind"] != "axis" or not s1.get("irradiance_map") or s0.get("irradiance_map") \
                    or {k: v for k, v in s1.items() if k != "irradiance_map"} != \
                    {k: v for k, v in s0.items() if k != "irradiance_map"}:
                continue
            for o, e1, e0 in zip(f["objects"], _object_errors(p), _object_errors(d)):
                if o["mirror"] or o.get("pbr") or e1 is None or e0 is None or e0 - loc <= 1e-6:
                    continue
                ratios.append(max(e1 - loc, 0.0) / (e0 - loc))
    return min(max(_median(ratios, 1.0), 0.05), 1.0)


def _nnls(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Non-negative least squares by trying every support (the problems here are tiny)."""
    n = A.shape[1]
    best, best_r = np.zeros(n), float(np.sum(b * b))
    for k in range(1, n + 1):
        for sup in itertools.combinations(range(n), k):
            x, *_ = np.linalg.lstsq(A[:, sup], b, rcond=None)
            if np.all(x >= 0):
                r = float(np.sum((A[:, sup] @ x - b) ** 2))
                if r < best_r - 1e-15:
                    best, best_r = np.zeros(n), r
                    best[list(sup)] = x
    return best


def _median(v, default=0.0) -> float:
    v = [x for x in v if x is not None and math.isfinite(x)]
    return float(np.median(v)) if v else default


def _class(o: dict) -> str:
    return "pbr" if o.get("pbr") else "mirror" if o["mirror"] else "diffuse"


EDGE_CLASSES = ("mirror", "diffuse", "pbr")
EDGE_DRAWINGS = ("coverage", "msaa4", "one_ray")


def _with_planes(p: dict) -> dict:
    """The point's features, with each object's `plane` flag: the renderer's own where it wrote
    one, else (a frontier run from before the flag) the scene file's plane shapes."""
    f = p["quality"]["features"]
    if all("plane" in o for o in f["objects"]):
        return f
    import tomllib
    try:
        shapes = [o.get("shape") for o in tomllib.loads(Path(p["scene_file"]).read_text()).get("objects", [])]
    except (KeyError, OSError, ValueError):
        shapes = []
    f = dict(f, objects=[dict(o, plane=o.get("plane", i < len(shapes) and shapes[i] == "plane"))
                         for i, o in enumerate(f["objects"])])
    return f


def _edges(p: dict):
    e = (p.get("errors") or {}).get("edges") or {}
    v = e.get("median_rel")
    return v if v is not None and math.isfinite(v) and v > 0 else None


def fit_edges(points: list) -> dict:
    """The edge model (Model::edge_error) from the fit scenes' points that measured the edge
    term. The class terms by drawing: a non-negative least-squares fit of the measured edge
    term of the points at one sample or 4x MSAA, one shading sample a pixel, full resolution,
    four taps and exact spheres, each column an object's pixel share (× the probe's detail for
    mirrors); a drawing no fit point shows for a class takes the class's 4x MSAA term (coverage)
    or the largest class's. Each factor: the median over scenes of the ratio of the edge term
    with the knob changed alone to the same point without it. `safety`: the 90th percentile of
    measured / predicted over every point."""
    pts = [p for p in points if _edges(p) is not None and p.get("quality")]
    if not pts:
        raise ToolError("frontier: no fit point measured the edge term (run `pytools frontier` with "
                        "a pytools that has errors.edges)")
    cols = [(c, d) for c in EDGE_CLASSES for d in EDGE_DRAWINGS]
    unit = {"edges": {c: {d: 1.0 for d in EDGE_DRAWINGS} for c in EDGE_CLASSES}, }

    def row(p):
        f, s = _with_planes(p), _settings(p)
        w = [max(o["pixels"], 1e-9) for o in f["objects"]]
        r = np.zeros(len(cols))
        for wi, o in zip(w, f["objects"]):
            rim = o["mirror"] and o["sphere"]
            cls = "pbr" if o.get("pbr") else "mirror" if rim else "diffuse"
            analytic = (o["sphere"] and s["exact_spheres"]) or o.get("plane", False)
            d = "msaa4" if s["msaa"] >= 4 else "coverage" if analytic and f.get("sphere_coverage") else "one_ray"
            r[cols.index((cls, d))] += wi / sum(w) * (f["probe_detail"] if rim else 1.0)
        return r

    plain = lambda s: (s["supersample"] == 1 and s["resolution_scale"] >= 1.0   # noqa: E731
                       and s["reflection_taps"] == 4 and s["exact_spheres"] and not s["edge_aa"]
                       and not s["mesh_coverage"])
    base = [p for p in pts if plain(_settings(p))]
    A = np.array([row(p) for p in base])
    b = np.array([_edges(p) for p in base])
    # relative least squares: a 1 % edge counts as much as a 20 % one
    x = _nnls(A / b[:, None], np.ones_like(b))
    seen = A.sum(axis=0) > 0
    terms = {c: {} for c in EDGE_CLASSES}
    for (c, d), v, has in zip(cols, x, seen):
        terms[c][d] = float(v) if has else None
    for c in EDGE_CLASSES:
        if terms[c]["coverage"] is None and terms[c]["msaa4"] is not None:
            terms[c]["coverage"] = terms[c]["msaa4"]
    for d in EDGE_DRAWINGS:
        known = [terms[c][d] for c in EDGE_CLASSES if terms[c][d] is not None and c != "mirror"]
        for c in EDGE_CLASSES:
            if terms[c][d] is None:
                terms[c][d] = max(known) if known else 0.1

    by_scene: dict = {}
    for p in pts:
        by_scene.setdefault(p["scene"], []).append(p)

    def ratio(changed, key, value):
        """Median over scenes of edge(point with `key` = value, all else equal) / edge(point
        without); `changed` selects the scenes' objects the factor is about."""
        out = []
        for ps in by_scene.values():
            for p in ps:
                s = _settings(p)
                if s[key] != value or not changed(_with_planes(p)):
                    continue
                for q in ps:
                    t = _settings(q)
                    same = all(t[k] == s[k] for k in s if k != key) and t[key] != value
                    if same and q["quality"]["features"].get("sphere_coverage") == \
                            p["quality"]["features"].get("sphere_coverage"):
                        out.append(_edges(p) / _edges(q))
                        break
        return out

    anything = lambda f: True   # noqa: E731
    lone_mirror = lambda f: (len(f["objects"]) == 1 and f["objects"][0]["mirror"]   # noqa: E731
                             and f["objects"][0]["sphere"])
    spheres = lambda f: any(o["sphere"] for o in f["objects"])   # noqa: E731
    # every silhouette one ray a pixel: no sphere's (or plane's) coverage draws it
    one_ray = lambda f: (not f.get("sphere_coverage")   # noqa: E731
                         or not any(o["sphere"] or o.get("plane") for o in f["objects"]))
    # a mesh among the objects: what the silhouette pass draws
    meshes = lambda f: any(not o["sphere"] and not o.get("plane") for o in f["objects"])   # noqa: E731
    model = {"edges": {**terms,
                       "mesh": max(_median(ratio(spheres, "exact_spheres", False), 1.0), 1.0),
                       "taps1": max(_median(ratio(lone_mirror, "reflection_taps", 1), 1.0), 1.0),
                       "supersample2": min(_median(ratio(anything, "supersample", 2), 1.0), 1.0),
                       "half_resolution": max(_median(ratio(anything, "resolution_scale", 0.5), 1.0), 1.0),
                       "edge_aa": min(_median(ratio(one_ray, "edge_aa", True), 1.0), 1.0),
                       "mesh_coverage": min(_median(ratio(meshes, "mesh_coverage", True), 1.0), 1.0),
                       "safety": 1.0}}
    del unit
    r = [_edges(p) / max(predict_edges(model, _with_planes(p), _settings(p), safety=False), 1e-9) for p in pts]
    model["edges"]["safety"] = max(1.0, float(np.percentile(r, 90)))
    model["edges_fit_quality"] = {
        "points": len(pts),
        "median_abs_log2": _median([abs(math.log2(v)) for v in r]),
    }
    return model


def edge_aa_cost(points: list):
    """The edge filter's cost per million frame pixels: the median over the points that ran it
    of its own timestamped pass (`passes.edge_aa`) over the frame's megapixels; None without
    such points."""
    v = [p["passes"]["edge_aa"] / (p["quality"]["features"]["width"] * p["quality"]["features"]["height"] * 1e-6)
         for p in points if (p.get("passes") or {}).get("edge_aa") is not None and p.get("quality")]
    return _median(v) if v else None


def mesh_coverage_cost(points: list):
    """The silhouette pass's cost: least squares of its own timestamped pass
    (`passes.silhouette`) over the frame's megapixels (its copy of the frame) and the meshes'
    thousands of triangles (their edges), over the points that ran it; None without two."""
    rows, ms = [], []
    for p in points:
        t = (p.get("passes") or {}).get("silhouette")
        if t is None or not p.get("quality"):
            continue
        f = p["quality"]["features"]
        rows.append([f["width"] * f["height"] * 1e-6, mesh_ktris(f, _settings(p))])
        ms.append(t)
    if len(rows) < 2:
        return None
    x = _nnls(np.array(rows), np.array(ms))
    return {"ms_per_mpx_mesh_coverage": float(x[0]), "ms_per_ktri_mesh_coverage": float(x[1])}


def fit(frontier: dict, roles=("fit",), source: str = "", only=None, base: dict | None = None) -> dict:
    """The model from the fit scenes' points. `only`: the error classes to fit ("mirror",
    "diffuse", "pbr"); the others are copied from `base` (the embedded model by default). The
    cost model and the safety factor are always fitted anew."""
    if only is not None and list(only) == ["irradiance_map"]:
        # the irradiance map's factor alone, on the base's diffuse floors; the rest as the base has it
        model = copy.deepcopy(base or _embedded_model())
        _, by_scene, defaults = _fit_points(frontier, roles)
        by_scene = {s: ps for s, ps in by_scene.items() if defaults[s] is not None}
        d = model["diffuse"]
        d["irradiance_map"] = _map_factor(by_scene, defaults, d["floor_local"],
                                          d.get("floor_local_baked", d["floor_local"]))
        model["fitted_from"] = source or model.get("fitted_from", "")
        return model
    if only is not None and list(only) == ["edges"]:
        # the edge model alone: everything else, cost and safety included, as the base has it
        model = copy.deepcopy(base or _embedded_model())
        edge_pts = [p for p in frontier["points"] if p.get("role") in roles and p.get("quality")
                    and _edges(p) is not None]
        model.update(fit_edges(edge_pts))
        cost = edge_aa_cost(edge_pts)
        if cost is not None:
            model["cost"]["ms_per_mpx_edge_aa"] = cost
        model["cost"].update(mesh_coverage_cost(edge_pts) or {})
        model["fitted_from"] = source or model.get("fitted_from", "")
        return model
    pts, by_scene, defaults = _fit_points(frontier, roles)
    if not pts:
        raise ToolError("frontier: no measured points of the fit scenes with a frame.json quality record "
                        "(run `pytools frontier` with a renderer that has [render] quality)")
    missing = [s for s, d in defaults.items() if d is None]
    if missing:
        raise ToolError(f"frontier: scenes without a defaults point: {', '.join(missing)}")

    # floors, from the defaults points
    mirror_alone, mirror_local, diff_rows, diff_e, pbr_rows, pbr_e = [], [], [], [], [], []
    for s, d in defaults.items():
        f = d["quality"]["features"]
        local = len(f["objects"]) > 1
        for o, e in zip(f["objects"], _object_errors(d)):
            if e is None:
                continue
            if o.get("pbr"):
                pbr_rows.append([1.0, 1.0 if local else 0.0])
                pbr_e.append(e)
            elif o["mirror"]:
                (mirror_local if local else mirror_alone).append((e, max(f["probe_detail"], 1e-9)))
            else:
                baked = bool(f.get("baked"))
                diff_rows.append([1.0, f["sun_share"], 1.0 if local and not baked else 0.0,
                                  1.0 if local and baked else 0.0])
                diff_e.append(e)
    # mirror terms are per unit of the probe's detail (they scale with it)
    m_floor = _median([e / d for e, d in mirror_alone], _median([e / d for e, d in mirror_local]) / 2)

    if diff_rows:
        a, b, c, cb = _nnls(np.array(diff_rows), np.array(diff_e))
    else:
        a, b, c, cb = 0.01, 0.0, 0.0, 0.0

    # one-at-a-time terms: excess over the defaults, per object class
    def excess(pred, cls, scale=lambda f, o: 1.0, where=None):
        """sqrt(e² − e_defaults²) of every object of class `cls` at the points `pred` selects,
        divided by `scale` (and, for mirrors, by the probe's detail); `where`: "alone" or
        "local" mirrors only (other objects in the scene or not)."""
        out = []
        for s, ps in by_scene.items():
            d = defaults[s]
            f = d["quality"]["features"]
            e0 = _object_errors(d)
            for p in ps:
                if p["kind"] != "axis" or not pred(_settings(p), _settings(d)):
                    continue
                local = len(f["objects"]) > 1
                if where and (where == "local") != local:
                    continue
                for o, e, b0 in zip(f["objects"], _object_errors(p), e0):
                    if e is None or b0 is None or _class(o) != cls:
                        continue
                    if cls == "mirror" and p["point"].startswith("capture") and o["capture_rule"] is None:
                        continue
                    per = max(f["probe_detail"], 1e-9) if cls == "mirror" else 1.0
                    out.append(math.sqrt(max(e * e - b0 * b0, 0.0)) / scale(f, o) / per)
        return out

    diff = lambda key, v: (lambda s, d: s[key] == v and d[key] != v)   # noqa: E731
    sil = lambda f, o: 100.0 / max(o["radius_px"], 1.0)                 # noqa: E731
    # the mirror terms from lone mirrors (else from all), and one gain for mirrors among other
    # objects: the median ratio of their excess to the lone terms over every knob
    knobs = {"taps1": (diff("reflection_taps", 1), None), "mesh": (diff("exact_spheres", False), None),
             "msaa1": (diff("msaa", 1), sil), "cube_half": (diff("cube_step", -1), None),
             "cube_quarter": (diff("cube_step", -2), None), "capture_half": (diff("capture_step", -1), None),
             "capture_double": (diff("capture_step", 1), None),
             "half_resolution": (diff("resolution_scale", 0.5), None)}
    mirror_terms, gains = {}, []
    for name, (pred, sc) in knobs.items():
        args = (pred, "mirror") if sc is None else (pred, "mirror", sc)
        alone = excess(*args, where="alone")
        t = _median(alone) if alone else _median(excess(*args))
        mirror_terms[name] = t
        if t > 1e-9:
            gains += [v / t for v in excess(*args, where="local")]
    gain = max(_median(gains, 1.0), 0.0)
    m_local = _median([math.sqrt(max(e * e - (gain * m_floor * d) ** 2, 0.0)) for e, d in mirror_local])
    ratios = []   # supersampling's factor, from lone mirrors when there are any
    alone_scenes = [s for s, d in defaults.items() if len(d["quality"]["features"]["objects"]) == 1
                    and d["quality"]["features"]["objects"][0]["mirror"]]
    for s, ps in by_scene.items():
        d = defaults[s]
        f = d["quality"]["features"]
        if alone_scenes and s not in alone_scenes:
            continue
        for p in ps:
            if p["kind"] == "axis" and _settings(p)["supersample"] == 2:
                for o, e, b0 in zip(f["objects"], _object_errors(p), _object_errors(d)):
                    if _class(o) == "mirror" and e and b0:
                        loc = m_local if len(f["objects"]) > 1 else 0.0   # not per detail
                        num, den = max(e * e - loc * loc, 0.0), max(b0 * b0 - loc * loc, 1e-12)
                        ratios.append(math.sqrt(num / den))
    model = {
        "version": 1,
        "fitted_from": source or "a frontier run",
        "mirror": {
            "floor": m_floor, "floor_local": m_local, **mirror_terms,
            "local_gain": gain,
            "supersample2": min(max(_median(ratios, 1.0), 0.05), 1.0),
        },
        "diffuse": {
            "floor": float(a), "floor_per_sun_share": float(b), "floor_local": float(c),
            "floor_local_baked": float(cb),
            "msaa1": _median(excess(diff("msaa", 1), "diffuse", sil)),
            "mesh": _median(excess(diff("exact_spheres", False), "diffuse")),
            "half_resolution": _median(excess(diff("resolution_scale", 0.5), "diffuse")),
            "irradiance_map": _map_factor(by_scene, defaults, float(c), float(cb)),
        },
    }
    pa, pc = _nnls(np.array(pbr_rows), np.array(pbr_e)) if pbr_rows else (0.03, 0.0)
    # supersampling's factor on the pbr floor: its error over the defaults', per pbr object
    pbr_ratios = []
    for s, ps in by_scene.items():
        d = defaults[s]
        for p in ps:
            if p["kind"] == "axis" and _settings(p)["supersample"] == 2:
                for o, e, b0 in zip(d["quality"]["features"]["objects"], _object_errors(p), _object_errors(d)):
                    if o.get("pbr") and e and b0:
                        pbr_ratios.append(e / b0)
    model["pbr"] = {
        "floor": float(pa), "floor_local": float(pc),
        "msaa1": _median(excess(diff("msaa", 1), "pbr", sil)),
        "mesh": _median(excess(diff("exact_spheres", False), "pbr")),
        "half_resolution": _median(excess(diff("resolution_scale", 0.5), "pbr")),
        "cube_half": _median(excess(diff("cube_step", -1), "pbr")),
        "cube_quarter": _median(excess(diff("cube_step", -2), "pbr")),
        "supersample2": min(max(_median(pbr_ratios, 1.0), 0.05), 1.0),
    }
    if only is not None:
        base = base or _embedded_model()
        for part in ("mirror", "diffuse", "pbr"):
            if part not in only:
                if part not in base:
                    raise ToolError(f"the base model has no {part!r} part to keep (fit it: --only)")
                model[part] = dict(base[part])
        # a base from before the bake feature: its local floor, baked or not
        model["diffuse"].setdefault("floor_local_baked", model["diffuse"]["floor_local"])
    # the edge model, from every fit point that measured the edge term (auto points too: they
    # are settings like any other); a frontier from before the edge term keeps the base's
    edge_pts = [p for p in frontier["points"] if p.get("role") in roles and p.get("quality")
                and _edges(p) is not None]
    if only is not None:
        # --only the error classes: the edge model as the base has it (`--only edges` refits it)
        kept = base or _embedded_model()
        model["edges"] = dict(kept["edges"])
        if "edges_fit_quality" in kept:
            model["edges_fit_quality"] = dict(kept["edges_fit_quality"])
    elif edge_pts:
        model.update(fit_edges(edge_pts))
    else:
        kept = base or _embedded_model()
        if "edges" not in kept:
            raise ToolError("frontier: no fit point measured the edge term, and the base model has no "
                            "edge model to keep")
        model["edges"] = dict(kept["edges"])
    rows, ms = [], []
    for p in pts:
        if p.get("frame_ms"):
            rows.append(cost_features(p["quality"]["features"], _settings(p)))
            ms.append(p["frame_ms"])
    # relative least squares (rows and times divided by the time): a 6 ms point counts as much
    # as a 100 ms one, so the cheap settings `auto` compares are predicted as well as the dear
    A, b = np.array(rows), np.array(ms)
    x = _nnls(A / b[:, None], np.ones_like(b))
    model["cost"] = {k: float(v) for k, v in zip(COST_TERMS, x)}
    pred = np.array(rows) @ x
    # the safety factor: 90th percentile of measured / predicted over the fit points
    ratio = [p["errors"]["objects"]["median_rel"] / max(predict_error(model, p["quality"]["features"],
                                                                      _settings(p), safety=False), 1e-9)
             for p in pts]
    model["safety"] = max(1.0, float(np.percentile(ratio, 90)))
    if only is not None:
        # the kept parts were calibrated with the base model's factor: never below it
        model["safety"] = max(model["safety"], float((base or _embedded_model()).get("safety", 1.0)))
    model["fit_quality"] = {
        "points": len(pts), "scenes": sorted(by_scene),
        "cost_median_abs_rel": float(np.median(np.abs(pred - ms) / np.array(ms))),
        "error_median_abs_log2": _median([abs(math.log2(max(predict_error(model, p["quality"]["features"],
                                                                          _settings(p), safety=False), 1e-6)
                                                      / max(p["errors"]["objects"]["median_rel"], 1e-6)))
                                          for p in pts]),
    }
    return model


def check_twins(frontier: dict, model: dict | None = None, tol: float = 1e-6) -> int:
    """Compare predict_error / predict_ms with what the renderer wrote into each point's
    frame.json `quality`, for the points rendered with this model file (its `fitted_from`).
    -> number of points compared; raises on a mismatch."""
    n = 0
    m = model or _embedded_model()
    for p in frontier["points"]:
        q = p.get("quality")
        if not q or q.get("model") != m["fitted_from"]:
            continue   # rendered with another model file
        e = predict_seen(m, q["features"], q["chosen"])
        t = predict_ms(m, q["features"], q["chosen"])
        if abs(e - q["predicted_error"]) > tol * max(1.0, abs(e)) or \
           abs(t - q["predicted_frame_ms"]) > 1e-4 * max(1.0, abs(t)):
            raise ToolError(f"{p['scene']} {p['point']}: python predicts {e:.6g} / {t:.6g} ms, "
                            f"the renderer {q['predicted_error']:.6g} / {q['predicted_frame_ms']:.6g} ms")
        n += 1
    return n


MODEL_PATH = Path(__file__).resolve().parents[2] / "assets" / "frontier" / "model.json"


def _embedded_model() -> dict:
    return json.loads(MODEL_PATH.read_text())


def heldout_check(frontier: dict, roles=("heldout",), budgets=(0.01, 0.05)) -> dict:
    """The held-out check: under auto the measured error (the larger of the objects' median and
    the edge term) stays within 1.25x the budget, and the looser budget costs at least 10 % less
    frame time. -> per-scene records."""
    out = {}
    for p in frontier["points"]:
        if p.get("role") not in roles or p.get("kind") != "auto":
            continue
        rec = out.setdefault(p["scene"], {})
        med, edges = p["errors"]["objects"]["median_rel"], _edges(p)
        # the budget's measure (Model::error): the larger of the objects' median and the edge
        # term (a run from before the edge term: the median alone)
        e = None if med is None else max(med, edges or 0.0)
        rec[f"{100 * p['budget']:g}%"] = {
            "budget": p["budget"], "measured": e, "measured_median": med, "measured_edges": edges,
            "predicted": (p.get("quality") or {}).get("predicted_error"),
            "met_predicted": (p.get("quality") or {}).get("met"),
            "frame_ms": p.get("frame_ms_rebench", p["frame_ms"]),
            "within_1.25x": e is not None and e <= 1.25 * p["budget"],
            "chosen": (p.get("quality") or {}).get("chosen")}
    lo, hi = (f"{100 * b:g}%" for b in budgets)
    for rec in out.values():
        if lo in rec and hi in rec:
            rec["time_ratio_loose_over_tight"] = rec[hi]["frame_ms"] / rec[lo]["frame_ms"]
    return out


def rebench(frontier: dict, ibl: Path, roles=("heldout",), frames: int = 40, rounds: int = 3,
            log=print) -> dict:
    """Frame time of each scene's auto points again, less noisily than the sweep: `rounds`
    rounds of `ibl bench --frames N`, the scene's auto points interleaved within each round (so a
    slow spell of the machine hits them alike), median of the rounds' medians. -> {scene:
    {point: ms}}; also stored into the points as "frame_ms_rebench"."""
    import tempfile
    pts = [p for p in frontier["points"] if p.get("role") in roles and p.get("kind") == "auto"]
    times: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for k, p in enumerate(pts):
                js = Path(tmp) / f"{k}.json"
                bench = ibl_cli.bench(ibl, p["scene_file"], frames, js, timeout=600)
                times.setdefault(k, []).append(bench["frame_ms_median"])
                if log:
                    log(f"  rebench round {r + 1}/{rounds}: {p['scene']} {p['point']}: {times[k][-1]:.1f} ms")
    out: dict = {}
    for k, p in enumerate(pts):
        p["frame_ms_rebench"] = float(np.median(times[k]))
        out.setdefault(p["scene"], {})[p["point"]] = p["frame_ms_rebench"]
    return out


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def read_frontiers(paths) -> dict:
    """One frontier from the points of several runs (the first run's other fields). A later
    run's point replaces an earlier one of the same scene and name: a point measured again."""
    fr = None
    for path in paths:
        try:
            one = json.loads(Path(path).read_text())
        except OSError as exc:
            raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except ValueError as exc:
            raise ToolError(f"{path}: not JSON: {exc}") from None
        if not isinstance(one, dict) or not isinstance(one.get("points"), list):
            raise ToolError(f"{path}: not a frontier.json (no points list)")
        if fr is None:
            fr = dict(one, points=list(one["points"]))
        else:
            again = {(p.get("scene"), p.get("point")) for p in one["points"]}
            fr["points"] = [p for p in fr["points"] if (p.get("scene"), p.get("point")) not in again]
            fr["points"] += one["points"]
    return fr


def cmd_frontier_fit(a):
    fr = read_frontiers(a.frontier)
    a.frontier = ", ".join(a.frontier)
    n = check_twins(fr)
    print(f"{n} points rendered with the current model file: the renderer's predictions equal "
          "the Python twins'" if n else "no point was rendered with the current model file: "
          "twins not compared")
    only = a.only.split(",") if a.only else None
    if only and only not in (["edges"], ["irradiance_map"]) \
            and any(x not in ("mirror", "diffuse", "pbr") for x in only):
        raise ToolError(f"--only: expected a comma-separated subset of mirror,diffuse,pbr, or edges, "
                        f"or irradiance_map, got {a.only!r}")
    base = None
    if a.base:
        try:
            base = json.loads(Path(a.base).read_text())
        except (OSError, ValueError) as exc:
            raise ToolError(f"{a.base}: cannot read the base model: {exc}") from None
    model = fit(fr, source=a.source or f"{a.frontier} (fit scenes), pytools frontier-fit", only=only,
                base=base)
    fq = model.get("fit_quality", {})
    if only != ["edges"]:
        print(f"fitted to {fq['points']} points of {', '.join(fq['scenes'])}: frame time median "
              f"|rel| {100 * fq['cost_median_abs_rel']:.1f} %, error median |log2| "
              f"{fq['error_median_abs_log2']:.2f}")
    for part in ("mirror", "diffuse", "pbr", "cost"):
        print(f"  {part}: " + ", ".join(f"{k} {v:.4g}" for k, v in model[part].items()))
    print("  edges: " + ", ".join(
        f"{k} " + ("/".join(f"{v[d]:.4g}" for d in EDGE_DRAWINGS) if isinstance(v, dict) else f"{v:.4g}")
        for k, v in model["edges"].items()) + " (class terms: coverage/msaa4/one_ray)")
    if "edges_fit_quality" in model:
        print(f"  edges fitted to {model['edges_fit_quality']['points']} points: median |log2| "
              f"{model['edges_fit_quality']['median_abs_log2']:.2f}")
    if a.rebench:
        rebench(fr, ibl_cli.find(a.ibl), rounds=a.rebench, log=cli.log)
    check = heldout_check(fr)
    for scene, rec in check.items():
        print(f"  held out {scene}: " + "; ".join(
            f"{k}: measured {100 * v['measured']:.2f} % at {v['frame_ms']:.1f} ms"
            for k, v in rec.items() if isinstance(v, dict) and v["measured"] is not None))
        if "time_ratio_loose_over_tight" in rec:
            print(f"    5 % / 1 % frame time: {rec['time_ratio_loose_over_tight']:.2f}")
    if a.heldout_out:
        Path(a.heldout_out).write_text(json.dumps(check, indent=1) + "\n")
        print(f"wrote {a.heldout_out}")
    if a.out:
        Path(a.out).write_text(json.dumps(model, indent=1) + "\n")
        print(f"wrote {a.out} (rebuild the renderer to embed it)")
    return 0


def add_arguments(sub):
    """The frontier-fit subcommand of `python -m pytools`."""
    s = sub.add_parser("frontier-fit", help="fit the models of [render] quality = \"auto\" to a "
                       "frontier.json (its fit scenes) and write assets/frontier/model.json")
    s.add_argument("frontier", nargs="+", help="frontier.json of `pytools frontier` (several: "
                   "their points together)")
    s.add_argument("--out", help="model file to write (e.g. assets/frontier/model.json)")
    s.add_argument("--source", help="text for the model's fitted_from")
    s.add_argument("--only", help="fit only these error classes (comma-separated: mirror, "
                   "diffuse, pbr; the others are kept from assets/frontier/model.json), or "
                   "`edges`: the edge model alone, or `irradiance_map`: the diffuse "
                   "irradiance map's factor alone, everything else kept")
    s.add_argument("--base", help="with --only: the model whose other parts (and safety factor, "
                   "as a floor) are kept (default: assets/frontier/model.json)")
    s.add_argument("--rebench", type=int, default=0, metavar="ROUNDS", help="time the held-out "
                   "auto points again: ROUNDS interleaved rounds of ibl bench --frames 40")
    s.add_argument("--heldout-out", help="write the held-out check (JSON) here")
    s.add_argument("--ibl", help="renderer binary for --rebench (default $IBL_BIN or "
                   "target/debug/ibl)")
    s.set_defaults(fn=cmd_frontier_fit)
