"""Speed against accuracy: a measured frontier (docs/frontier.md).

For each scene of a suite (assets/frontier/suite.toml) and each point of a grid of method
settings, `frontier` measures the frame time (`ibl bench`) and the error against the scene's
Mitsuba 3 reference (`ibl render`: frame.exr against the reference, frame.png against the
reference through the CPU twin of the post chain), marks each scene's Pareto front and
writes OUT/frontier.json and OUT/frontier.png. Formats: docs/pytools.md, "frontier"."""
from __future__ import annotations

import copy
import json
import math
import os
import re
import subprocess
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import io as pio
from .experiments import REFERENCE_KEYS, _render, _stats, cached_reference_objects, lum
from .io import ToolError

TARGETS = ("render", "probe", "post", "objects", "spheres", "captures")
TARGET_HELP = ("render.KEY: [render]; probe.KEY: [probe]; post.KEY: [post]; objects.KEY: "
               "every object; spheres.KEY: every sphere; captures.KEY: every object whose "
               "material has reflectivity > 0")
# keys that take a value relative to the renderer's own choice ("rule", "rule/2", "rule*2"),
# read from the defaults point's frame.json, and the range the result is clamped to
RELATIVE = {"cube_size": (16, 2048), "capture_resolution": (16, 1024)}
_REL = re.compile(r"^rule(?:([/*])([0-9]+))?$")
ROLES = ("fit", "heldout")
DEFAULT_BUDGETS = (0.01, 0.05)
QUICK_SPP, QUICK_FRAMES = 32, 5
DEFAULT_SPP, DEFAULT_FRAMES = 256, 20

METRIC = ("relative luminance error |L - L_ref| / max(L_ref, 1e-3) per pixel, L = 0.2126 R + "
          "0.7152 G + 0.0722 B of the renderer's linear frame.exr (before post) and of the "
          "Mitsuba 3 reference; median (the headline, 'error' in the chart), mean and p90")
MASKS = {
    "objects": "pixels where any of the 4x4 stratified sub-pixel rays of the reference's "
               "coverage (experiments.coverage, reference.cast) hits an object: coverage > 0, "
               "so silhouette pixels count; every object, ground planes included",
    "per_object": "per [[objects]] entry (by name, else objects[K]): its own coverage > 0",
    "background": "coverage == 0: no sub-pixel ray hits an object",
}
FLIP_NOTE = ("mean LDR-FLIP (flip_evaluator) of the renderer's frame.png (post-chain output) "
             "against the reference through pytools.post.run_chain with the point's [post] "
             "settings: flip_mean over the whole frame, flip_objects over the objects mask")
TIME_NOTE = ("ibl bench SCENE --frames N: median wall-clock frame time (submit to GPU idle) "
             "and per-pass medians (GPU timestamps where the adapter has them)")


# --------------------------------------------------------------------------------------------
# the suite
# --------------------------------------------------------------------------------------------

@dataclass
class Point:
    name: str
    sets: dict                    # {"render.msaa": 1, "probe.cube_size": "rule/2", …}
    kind: str = "axis"            # defaults | axis | combination | auto
    budget: float | None = None   # auto points


@dataclass
class SuiteScene:
    name: str
    role: str
    path: Path
    note: str = ""


@dataclass
class Suite:
    path: Path
    name: str
    scenes: list
    points: list
    budgets: list
    quick: dict = field(default_factory=dict)
    not_yet: list = field(default_factory=list)


def check_set_key(where: str, key: str, value) -> None:
    """A grid key 'TARGET.KEY' with its value: ToolError naming `where` when bad."""
    target, dot, k = str(key).partition(".")
    if not dot or not k:
        raise ToolError(f"{where}: {key!r}: expected TARGET.KEY ({TARGET_HELP})")
    if target not in TARGETS:
        raise ToolError(f"{where}: {key!r}: unknown target {target!r} (expected one of "
                        f"{', '.join(TARGETS)})")
    if not re.fullmatch(r"[A-Za-z0-9_-]+", k):
        raise ToolError(f"{where}: {key!r}: bad key {k!r}")
    if isinstance(value, str) and value.startswith("rule"):
        if k not in RELATIVE or (k == "cube_size") != (target == "probe"):
            raise ToolError(f"{where}: {key!r} = {value!r}: relative values are for "
                            "probe.cube_size and objects/spheres/captures.capture_resolution")
        if not _REL.match(value) or value in ("rule/0", "rule*0"):
            raise ToolError(f"{where}: {key!r} = {value!r}: expected 'rule', 'rule/N' or "
                            "'rule*N'")


def _label(key: str, value) -> str:
    v = ("true" if value else "false") if isinstance(value, bool) else str(value)
    return f"{key.partition('.')[2]}={v}"


def _table(d: dict, key: str, typ, where: str, default=None):
    v = d.get(key, default)
    if v is not None and not isinstance(v, typ):
        raise ToolError(f"{where}: {key}: expected {typ.__name__ if isinstance(typ, type) else typ}")
    return v


def load_suite(path) -> Suite:
    """Read suite.toml (or DIR/suite.toml): scenes, axes, combinations, auto budgets, quick
    subset. Every problem is one ToolError naming the file."""
    p = Path(path)
    if p.is_dir():
        p = p / "suite.toml"
    if not p.is_file():
        raise ToolError(f"{p}: no such file (--suite takes a folder holding suite.toml, or the "
                        "file)")
    try:
        data = tomllib.loads(p.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise ToolError(f"{p}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ToolError(f"{p}: not valid TOML: {exc}") from None
    known = {"suite", "scenes", "axes", "combinations", "auto", "quick", "not_yet_in_renderer"}
    for k in data:
        if k not in known:
            raise ToolError(f"{p}: unknown table {k!r} (expected one of: {', '.join(sorted(known))})")
    head = _table(data, "suite", dict, str(p), {})
    name = str(head.get("name", p.parent.name))
    scenes, seen = [], set()
    raw_scenes = _table(data, "scenes", list, str(p), [])
    if not raw_scenes:
        raise ToolError(f"{p}: no [[scenes]]")
    for i, s in enumerate(raw_scenes):
        where = f"{p}: scenes[{i}]"
        if not isinstance(s, dict) or not isinstance(s.get("name"), str) or not s["name"]:
            raise ToolError(f"{where}: needs name = \"...\"")
        if s["name"] in seen:
            raise ToolError(f"{where}: duplicate scene name {s['name']!r}")
        seen.add(s["name"])
        where = f"{p}: scenes[{i}] {s['name']!r}"
        role = s.get("role", "fit")
        if role not in ROLES:
            raise ToolError(f"{where}: role must be one of {', '.join(ROLES)}, got {role!r}")
        f = s.get("file")
        if not isinstance(f, str) or not f:
            raise ToolError(f"{where}: needs file = \"SCENE.toml\"")
        sp = (p.parent / f).resolve()
        if not sp.is_file():
            raise ToolError(f"{where}: {sp}: no such scene file")
        try:
            tomllib.loads(sp.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ToolError(f"{sp}: not valid TOML: {exc}") from None
        scenes.append(SuiteScene(s["name"], role, sp, str(s.get("note", ""))))

    points = [Point("defaults", {}, "defaults")]
    for i, a in enumerate(_table(data, "axes", list, str(p), [])):
        where = f"{p}: axes[{i}]"
        if not isinstance(a, dict) or "key" not in a or not isinstance(a.get("values"), list):
            raise ToolError(f"{where}: needs key = \"TARGET.KEY\" and values = [...]")
        key = a["key"]
        if "default" not in a:
            raise ToolError(f"{where} {key!r}: needs default = (the renderer's default value)")
        for v in a["values"] + [a["default"]]:
            check_set_key(where, key, v)
        for v in a["values"]:
            if v != a["default"]:
                points.append(Point(f"{a.get('name', key.partition('.')[2])}="
                                    f"{_label(key, v).partition('=')[2]}", {key: v}, "axis"))
    for i, c in enumerate(_table(data, "combinations", list, str(p), [])):
        where = f"{p}: combinations[{i}]"
        if not isinstance(c, dict) or not isinstance(c.get("name"), str) \
                or not isinstance(c.get("set"), dict) or not c["set"]:
            raise ToolError(f"{where}: needs name = \"...\" and set = {{ \"TARGET.KEY\" = VALUE, … }}")
        for k, v in c["set"].items():
            check_set_key(f"{where} {c['name']!r}", k, v)
        points.append(Point(c["name"], dict(c["set"]), "combination"))
    auto = _table(data, "auto", dict, str(p), {})
    budgets = auto.get("budgets", list(DEFAULT_BUDGETS))
    if not isinstance(budgets, list) or any(isinstance(b, bool) or not isinstance(b, (int, float))
                                            or not 0 < b < 1 for b in budgets):
        raise ToolError(f"{p}: auto.budgets: expected a list of fractions in (0, 1), got {budgets!r}")
    for b in budgets:
        points.append(Point(f"auto@{100 * b:g}%", {"render.quality": "auto",
                                                   "render.error_budget": float(b)}, "auto",
                            float(b)))
    names = [pt.name for pt in points]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ToolError(f"{p}: duplicate point names: {', '.join(sorted(dup))}")
    quick = _table(data, "quick", dict, str(p), {})
    for n in quick.get("points", []):
        if n not in names:
            raise ToolError(f"{p}: quick.points: no point named {n!r} (points: {', '.join(names)})")
    for n in quick.get("scenes", []):
        if n not in seen:
            raise ToolError(f"{p}: quick.scenes: no scene named {n!r}")
    for r in quick.get("roles", []):
        if r not in ROLES:
            raise ToolError(f"{p}: quick.roles: {r!r} is not a role ({', '.join(ROLES)})")
    ny = data.get("not_yet_in_renderer", {})
    not_yet = ny.get("axes", []) if isinstance(ny, dict) else []
    return Suite(p, name, scenes, points, [float(b) for b in budgets], quick, list(not_yet))


# --------------------------------------------------------------------------------------------
# scene data: targets, relative values, paths, the reference scene, TOML text
# --------------------------------------------------------------------------------------------

def object_kinds(scene_path: Path) -> list:
    """Per [[objects]] entry: {"name", "shape", "reflective"} (reflective: some material of the
    entry has reflectivity > 0, as pytools' scene model reads it: glTF overrides and
    converted materials included)."""
    from .scene import load_scene
    data = tomllib.loads(Path(scene_path).read_text())
    sc = load_scene(scene_path)
    out = []
    for k, o in enumerate(data.get("objects", [])):
        parts = [ob for ob in sc.objects if ob.source == k]
        out.append({"name": o.get("name") or f"objects[{k}]", "shape": str(o.get("shape", "")),
                    "reflective": any(ob.material.reflectivity > 0 for ob in parts)})
    return out


def _selected(target: str, kinds: list) -> list:
    if target == "objects":
        return list(range(len(kinds)))
    if target == "spheres":
        return [k for k, o in enumerate(kinds) if o["shape"] == "sphere"]
    return [k for k, o in enumerate(kinds) if o["reflective"]]


def _relative(value: str, rule: int, lo: int, hi: int) -> int:
    m = _REL.match(value)
    v = rule if not m.group(1) else (rule // int(m.group(2)) if m.group(1) == "/"
                                     else rule * int(m.group(2)))
    return int(min(hi, max(lo, v)))


def apply_sets(data: dict, sets: dict, kinds: list, defaults_frame: dict | None = None):
    """-> (scene dict with the sets applied, {where: value} of what was written, [keys that
    selected nothing]). Relative values ('rule/2') are resolved against the defaults point's
    frame.json: probe.cube_size against "probe.cube_size", capture_resolution against the
    object's "captures[].resolution"; an object without a capture gets no relative value."""
    d = copy.deepcopy(data)
    applied, unused = {}, []
    caps = {c.get("object"): c.get("resolution") for c in (defaults_frame or {}).get("captures", [])
            if isinstance(c, dict)}
    for key, val in sets.items():
        target, _, k = key.partition(".")
        rel = isinstance(val, str) and val.startswith("rule")
        if rel and defaults_frame is None:
            raise ToolError(f"{key} = {val!r}: a relative value needs the defaults point's frame.json")
        if target in ("render", "post", "probe"):
            if target == "probe" and not isinstance(d.get("probe"), dict):
                unused.append(key)
                continue
            v = val
            if rel:
                rule = (defaults_frame.get("probe") or {}).get("cube_size")
                if not isinstance(rule, int):
                    unused.append(key)
                    continue
                v = _relative(val, rule, *RELATIVE[k])
            d.setdefault(target, {})[k] = v
            applied[key] = v
            continue
        sel = _selected(target, kinds)
        objs = d.get("objects", [])
        done = False
        for i in sel:
            v = val
            if rel:
                if not isinstance(caps.get(i), int):
                    continue
                v = _relative(val, caps[i], *RELATIVE[k])
            objs[i][k] = v
            applied[f"objects[{i}].{k}"] = v
            done = True
        if not done:
            unused.append(key)
    return d, applied, unused


def absolute_paths(data: dict, base: Path) -> dict:
    """The file paths of a scene dict (probe path/faces/prefiltered, glTF paths, the vignette
    image) made absolute against the scene's folder."""
    d = copy.deepcopy(data)

    def ab(s):
        return str((base / s).resolve())
    pr = d.get("probe")
    if isinstance(pr, dict):
        for k in ("path", "prefiltered"):
            if isinstance(pr.get(k), str):
                pr[k] = ab(pr[k])
        if isinstance(pr.get("faces"), list):
            pr["faces"] = [ab(f) for f in pr["faces"]]
    for o in d.get("objects", []):
        if isinstance(o, dict) and isinstance(o.get("path"), str):
            o["path"] = ab(o["path"])
    po = d.get("post")
    if isinstance(po, dict) and isinstance(po.get("vignette_image"), str):
        po["vignette_image"] = ab(po["vignette_image"])
    return d


# Mitsuba reads these; every other key is renderer-only and stays out of the reference scene
# (so one reference per scene serves the whole grid). experiments.REFERENCE_KEYS, except
# render.diffuse: Mitsuba has no equivalent of it (docs/pytools.md).
_REF_TABLE_KEYS = {"render": {"background"}, "probe": REFERENCE_KEYS["probe"],
                   "objects": REFERENCE_KEYS["objects"] | {"name"}}


def reference_data(data: dict) -> dict:
    """The reference scene of a scene dict: camera, ambient, materials and lights whole; the
    probe, render and object keys that Mitsuba reads; no [post], captures, animation."""
    out = {}
    for k in ("camera", "probe", "ambient", "render", "materials", "objects", "lights"):
        if k not in data:
            continue
        v = data[k]
        if k in ("probe", "render"):
            v = {a: b for a, b in v.items() if a in _REF_TABLE_KEYS[k]}
            if not v:
                continue
        elif k == "objects":
            v = [{a: b for a, b in o.items() if a in _REF_TABLE_KEYS["objects"]} for o in v]
        out[k] = copy.deepcopy(v)
    return out


def scene_files(data: dict) -> tuple:
    """(probe file or None, [other files the image depends on: glTF models, cube faces])."""
    pr = data.get("probe") or {}
    probe = Path(pr["path"]) if isinstance(pr.get("path"), str) else None
    files = [Path(f) for f in pr.get("faces", [])] if isinstance(pr.get("faces"), list) else []
    files += sorted({Path(o["path"]) for o in data.get("objects", []) if isinstance(o.get("path"), str)})
    return probe, files


def _toml_key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(a)} = {_toml_value(b)}" for a, b in v.items()) + " }"
    raise ToolError(f"cannot write {v!r} as TOML")


def toml_text(data: dict) -> str:
    """A scene dict as TOML: top-level tables as [table], arrays of tables as [[name]], nested
    tables inline; strings JSON-quoted (a TOML basic string)."""
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v
                                                  and all(isinstance(x, dict) for x in v))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{_toml_key(k)}]"] + [f"{_toml_key(a)} = {_toml_value(b)}"
                                                 for a, b in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                lines += ["", f"[[{_toml_key(k)}]]"] + [f"{_toml_key(a)} = {_toml_value(b)}"
                                                       for a, b in x.items()]
    return "\n".join(lines).lstrip("\n") + "\n"


# --------------------------------------------------------------------------------------------
# measuring
# --------------------------------------------------------------------------------------------

def _bench(ibl: Path, scene: Path, frames: int, out: Path) -> dict:
    r = subprocess.run([str(ibl), "bench", str(scene), "--frames", str(frames), "--json", str(out)],
                       capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        raise ToolError(f"{scene}: ibl bench failed: {r.stderr.strip()}")
    try:
        return json.loads(out.read_text())
    except (OSError, ValueError) as exc:
        raise ToolError(f"{out}: unreadable bench JSON: {exc}") from None


def _png(path: Path) -> np.ndarray:
    import matplotlib.image as mpimg
    try:
        a = mpimg.imread(str(path))
    except Exception as exc:   # noqa: BLE001 - a PNG the renderer wrote; say which
        raise ToolError(f"{path}: cannot read PNG: {exc}") from None
    return np.asarray(a[..., :3], dtype=np.float32)


def flip_map(ref8: np.ndarray, test: np.ndarray):
    """LDR-FLIP map of two sRGB images in [0, 1] (None when flip_evaluator is missing)."""
    try:
        import flip_evaluator
    except ImportError:
        return None
    fmap, _, _ = flip_evaluator.evaluate(np.ascontiguousarray(ref8, np.float32),
                                         np.ascontiguousarray(test, np.float32), "LDR",
                                         inputsRGB=True, applyMagma=False)
    fmap = np.asarray(fmap)
    return fmap[..., 0] if fmap.ndim == 3 else fmap


def point_errors(img, ref, mask, per, names, png=None, ref_png=None) -> dict:
    """The error record of one rendering: relative luminance error statistics over the
    objects mask (coverage > 0), per object, over the background, and FLIP of the tone-mapped
    frames (when given)."""
    if img.shape != ref.shape:
        raise ToolError(f"frame is {img.shape[1]}x{img.shape[0]}, the reference "
                        f"{ref.shape[1]}x{ref.shape[0]}")
    rel = np.abs(lum(img) - lum(ref)) / np.maximum(lum(ref), 1e-3)
    obj = mask > 0
    e = {"objects": _stats(rel, obj),
         "per_object": {n: _stats(rel, c > 0) for n, c in zip(names, per)},
         "background": _stats(rel, ~obj), "flip_mean": None, "flip_objects": None}
    if png is not None and ref_png is not None:
        fm = flip_map(ref_png, png)
        if fm is not None:
            e["flip_mean"] = float(fm.mean())
            e["flip_objects"] = float(fm[obj].mean()) if obj.any() else None
    return e


def reference_noise(ref, noise, mask, per, names) -> dict | None:
    """The reference's own Monte Carlo error as the metric sees it: the median over the
    objects mask (and per object) of noise / max(L_ref, 1e-3), noise = |L_A - L_B| / 2 of its
    two half-sample renders. An error near this figure is the reference's, not the
    renderer's. None without a noise channel."""
    if noise is None:
        return None
    rel = noise / np.maximum(lum(ref), 1e-3)

    def med(m):
        return float(np.median(rel[m])) if m.any() else None
    return {"objects": med(mask > 0), "per_object": {n: med(c > 0) for n, c in zip(names, per)},
            "background": med(mask == 0)}


def pareto(points: list, err=lambda p: p["errors"]["objects"]["median_rel"],
           ms=lambda p: p["frame_ms"]) -> list:
    """Per point: on its scene's front? A point is on the front when no other point of the
    same scene is both faster and at most as wrong; points without an error are not."""
    out = []
    for p in points:
        e, t = err(p), ms(p)
        if e is None or t is None:
            out.append(False)
            continue
        out.append(not any(q is not p and q["scene"] == p["scene"] and err(q) is not None
                           and ms(q) is not None and ms(q) < t and err(q) <= e for q in points))
    return out


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_") or "point"


def make_prefiltered(probe: Path, layout, out: Path, log=print) -> Path:
    """The irradiance folder of `pytools prefilter` for a probe, cached in out/<name>-<sha>:
    SH order 2 and the 32² brute-force irradiance cube (what diffuse = "irradiance-map"
    reads); the specular mips are made as small as the command allows (8², 16 samples)."""
    from .experiments import _sha256_file
    from .prefilter import run_prefilter
    from .probe import load_probe
    d = out / f"{probe.stem}-{_sha256_file(probe)[:12]}"
    if (d / "manifest.json").is_file() and (d / "irradiance.exr").is_file():
        return d
    t0 = time.perf_counter()
    run_prefilter(load_probe(probe, layout), d, irradiance_size=32, spec_size=8, spec_levels=1,
                  samples=16, base_size=16, log=lambda *a: None)
    if log:
        log(f"  prefiltered {probe.name} -> {d} ({time.perf_counter() - t0:.1f} s)")
    return d


def _ibl_info(ibl: Path) -> dict:
    st = ibl.stat()
    return {"path": str(ibl), "modified": time.strftime("%Y-%m-%dT%H:%M:%S",
                                                        time.localtime(st.st_mtime))}


def _auto_rejected(msg: str) -> bool:
    m = msg.lower()
    return "quality" in m or "error_budget" in m


def select(suite: Suite, quick: bool = False, scenes=None) -> tuple:
    """-> (scenes, points) to measure: everything, or with quick the [quick] subset (its
    scenes, else its roles, default the fit scenes; its points plus the defaults, and the auto
    points unless auto = false); --scenes narrows the scenes (a name not in the suite is an
    error)."""
    chosen, points = list(suite.scenes), list(suite.points)
    if quick:
        q = suite.quick
        if q.get("scenes"):
            chosen = [s for s in chosen if s.name in q["scenes"]]
        else:
            roles = q.get("roles", ["fit"])
            chosen = [s for s in chosen if s.role in roles]
        if q.get("points"):
            keep = set(q["points"]) | {"defaults"}
            points = [p for p in points if p.name in keep
                      or (p.kind == "auto" and q.get("auto", True))]
        elif not q.get("auto", True):
            points = [p for p in points if p.kind != "auto"]
    if scenes:
        names = [s.name for s in suite.scenes]
        for n in scenes:
            if n not in names:
                raise ToolError(f"{suite.path}: --scenes: no scene named {n!r} "
                                f"({', '.join(names)})")
        chosen = [s for s in suite.scenes if s.name in scenes]
    return chosen, points


def run(suite_path, out, ibl: Path, quick: bool = False, spp: int | None = None,
        frames: int | None = None, scenes=None, max_depth: int = 8, variant: str | None = None,
        log=print) -> dict:
    """Measure the suite; write out/frontier.json and out/frontier.png; return the result."""
    from .post import run_chain, scene_post_table
    from .reference import choose_variant
    t_all = time.perf_counter()
    suite = load_suite(suite_path)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    spp = spp or (QUICK_SPP if quick else DEFAULT_SPP)
    frames = frames or (QUICK_FRAMES if quick else DEFAULT_FRAMES)
    if spp < 1 or frames < 1:
        raise ToolError(f"--spp and --frames must be positive (got {spp}, {frames})")
    chosen, points = select(suite, quick, scenes)
    var = choose_variant(variant)

    # plan: which points apply to which scene (a point whose keys all select nothing is
    # the defaults again: skipped)
    plan, skipped, warnings = [], [], []
    info = {}
    for sc in chosen:
        data = tomllib.loads(sc.path.read_text())
        kinds = object_kinds(sc.path)
        info[sc.name] = (data, kinds)
        for p in points:
            if p.kind in ("defaults", "auto"):
                plan.append((sc, p))
                continue
            dummy = {"probe": {"cube_size": 64}, "captures": [{"object": k, "resolution": 64}
                                                              for k in range(len(kinds))]}
            _, applied, _ = apply_sets(data, p.sets, kinds, dummy)
            if applied:
                plan.append((sc, p))
            else:
                skipped.append({"scene": sc.name, "point": p.name,
                                "reason": "no object of the scene is a target of its keys"})
    n_total = len(plan)
    res = {"suite": str(suite.path), "suite_name": suite.name, "ibl": _ibl_info(ibl),
           "adapter": None, "spp": spp, "max_depth": max_depth, "mitsuba_variant": var,
           "frames": frames, "quick": quick, "metric": METRIC, "masks": MASKS,
           "flip": FLIP_NOTE, "time": TIME_NOTE, "budgets": suite.budgets,
           "not_yet_in_renderer": suite.not_yet, "seconds": None, "skipped": skipped,
           "warnings": warnings, "references": {}, "auto": [], "points": [],
           # other work on the machine skews the times: the load averages say whether there was
           "machine": {"cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
                       "loadavg_end": None}}
    auto_ok = True
    k = 0
    for sc in chosen:
        data, kinds = info[sc.name]
        names = [o["name"] for o in kinds]
        base = absolute_paths(data, sc.path.parent)
        probe, files = scene_files(base)
        sdir = out / "scenes" / sc.name
        sdir.mkdir(parents=True, exist_ok=True)
        if log:
            log(f"{sc.name} ({sc.role}): {sc.path}")
        ref_text = toml_text(reference_data(base))
        ref, mask, per, rinfo, noise = cached_reference_objects(
            ref_text, probe, out / "refs", spp, max_depth, var, log=log, files=files)
        ref_path = out / "refs" / f"{rinfo['key']}.exr"
        rnoise = reference_noise(ref, noise, mask, per, names)
        res["references"][sc.name] = {"key": rinfo["key"], "path": str(ref_path),
                                      "seconds": rinfo["seconds"],
                                      "cached": rinfo["cached"], "noise": rnoise}
        ref_cached = rinfo["cached"]
        ref_pngs = {}
        defaults_frame = None
        for sc2, p in plan:
            if sc2 is not sc:
                continue
            k += 1
            if p.kind == "auto" and not auto_ok:
                skipped.append({"scene": sc.name, "point": p.name,
                                "reason": "the renderer rejects render.quality"})
                continue
            d, applied, unused = apply_sets(base, p.sets, kinds, defaults_frame)
            why = _add_prefiltered(d, applied, probe, out / "prefiltered", log)
            if why:
                skipped.append({"scene": sc.name, "point": p.name, "reason": why})
                continue
            slug = _slug(p.name)
            spath = sdir / f"{slug}.toml"
            spath.write_text(toml_text(d))
            rdir = out / "runs" / sc.name / slug
            try:
                img = _render(ibl, spath, rdir)
            except ToolError as exc:
                if p.kind == "auto" and _auto_rejected(str(exc)):
                    auto_ok = False
                    msg = f"render.quality / error_budget rejected by {ibl}: {exc}"
                    warnings.append(msg)
                    if log:
                        log(f"[{k}/{n_total}] {sc.name} {p.name}: WARNING: skipped ({exc})")
                    skipped.append({"scene": sc.name, "point": p.name,
                                    "reason": "the renderer rejects render.quality"})
                    continue
                raise ToolError(f"{suite.path}: scene {sc.name!r}, point {p.name!r}: {exc}") from None
            frame = json.loads((rdir / "frame.json").read_text())
            if p.kind == "defaults":
                defaults_frame = frame
            bench = _bench(ibl, spath, frames, rdir / "bench.json")
            if res["adapter"] is None:
                res["adapter"] = bench.get("adapter", frame.get("adapter"))
                res["ibl"]["version"] = frame.get("ibl_version")
            post_table, _ = scene_post_table(spath)
            pkey = json.dumps(post_table, sort_keys=True)
            if pkey not in ref_pngs:
                ref_pngs[pkey] = run_chain(ref, post_table)["png"].astype(np.float32) / 255.0
            errors = point_errors(img, ref, mask, per, names, _png(rdir / "frame.png"),
                                  ref_pngs[pkey])
            rec = {"scene": sc.name, "role": sc.role, "point": p.name, "kind": p.kind,
                   "budget": p.budget, "sets": p.sets, "applied": applied,
                   "not_applied": unused, "scene_file": str(spath), "run": str(rdir),
                   **_measured(frame, bench), "errors": errors,
                   "reference": {"key": rinfo["key"], "spp": spp, "path": str(ref_path),
                                 "seconds": rinfo["seconds"], "cached": ref_cached,
                                 "noise_median_rel": (rnoise or {}).get("objects")},
                   "pareto": False}
            if "quality" in frame:
                rec["quality"] = frame["quality"]
            ref_cached = True
            res["points"].append(rec)
            if log:
                med = errors["objects"]["median_rel"]
                log(f"[{k}/{n_total}] {sc.name} {p.name}: {rec['frame_ms']:.1f} ms, "
                    f"{'–' if med is None else f'{100 * med:.2f} %'}")
        _finish(res, out, t_all, plot_it=False)
    _finish(res, out, t_all, plot_it=True)
    return res


def _add_prefiltered(d: dict, applied: dict, probe: Path | None, folder: Path, log) -> str | None:
    """render.diffuse = "irradiance-map" needs probe.prefiltered: add the probe's cached
    prefiltered folder to the scene dict. -> None, or why the point cannot run."""
    pr = d.get("probe") or {}
    if d.get("render", {}).get("diffuse") != "irradiance-map" or "prefiltered" in pr:
        return None
    if probe is None or float(pr.get("rotation_y_deg", 0.0)) != 0.0:
        return "irradiance-map needs a probe file with rotation_y_deg 0"
    pf = make_prefiltered(probe, pr.get("layout"), folder, log)
    pr["prefiltered"] = applied["probe.prefiltered"] = str(pf)
    return None


def _measured(frame: dict, bench: dict) -> dict:
    """A point's effective settings (frame.json) and times (bench JSON)."""
    return {
        "settings": {"settings": frame.get("settings", {}),
                     "antialiasing": frame.get("antialiasing"),
                     "probe.cube_size": (frame.get("probe") or {}).get("cube_size"),
                     "captures": frame.get("captures", [])},
        "frame_ms": bench.get("frame_ms_median"),
        "frame_ms_p10_p90": [(bench.get("frame_ms") or {}).get("p10"),
                             (bench.get("frame_ms") or {}).get("p90")],
        "timing_source": bench.get("timing_source"),
        "passes": {n: v.get("median") for n, v in (bench.get("passes") or {}).items()},
        "bench": {k: v for k, v in bench.items()
                  if k not in ("scene", "adapter", "passes", "frame_ms", "frame_ms_median")},
    }


def auto_summary(points: list) -> list:
    """Per auto point: its error against its budget and its time against the defaults."""
    dflt = {p["scene"]: p for p in points if p["kind"] == "defaults"}
    out = []
    for p in points:
        if p["kind"] != "auto":
            continue
        e = p["errors"]["objects"]["median_rel"]
        d = dflt.get(p["scene"])
        out.append({"scene": p["scene"], "role": p["role"], "point": p["point"],
                    "budget": p["budget"], "median_rel": e,
                    "within_budget": None if e is None else bool(e <= p["budget"]),
                    "frame_ms": p["frame_ms"],
                    "defaults_frame_ms": d["frame_ms"] if d else None,
                    "defaults_median_rel": d["errors"]["objects"]["median_rel"] if d else None})
    return out


def _finish(res: dict, out: Path, t0: float, plot_it: bool) -> None:
    for p, f in zip(res["points"], pareto(res["points"])):
        p["pareto"] = f
    res["auto"] = auto_summary(res["points"])
    res["seconds"] = round(time.perf_counter() - t0, 1)
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    tmp = out / "frontier.json.tmp"
    tmp.write_text(json.dumps(res, indent=1))
    os.replace(tmp, out / "frontier.json")
    if plot_it:
        plot(res, out / "frontier.png")


# --------------------------------------------------------------------------------------------
# the chart
# --------------------------------------------------------------------------------------------

def _err(p):
    return p["errors"]["objects"]["median_rel"]


def _log_ticks(ax, fmt_x, fmt_y) -> None:
    """Labelled ticks at 1, 2, 3, 5 x 10^k on both log axes (a frontier spans less than a
    decade of time, where the default locator labels one tick)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    for axis, fmt in ((ax.xaxis, fmt_x), (ax.yaxis, fmt_y)):
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _p, f=fmt: f(v)))
        axis.set_minor_locator(LogLocator(base=10, subs=tuple(range(1, 10))))
        axis.set_minor_formatter(NullFormatter())


def plot(res: dict, path: Path) -> None:
    """Time (x, ms, log) against the objects' median relative error (y, log), one panel per
    scene: every point, the Pareto front as a step line with its points named, the defaults
    as a star, the auto points as diamonds named by budget, each budget a dotted line."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from .check import save_figure
    scenes = list(dict.fromkeys(p["scene"] for p in res["points"])) or ["(no points)"]
    ncol = min(3, len(scenes))
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 4.4 * nrow + 0.9), squeeze=False)
    for ax in axes.flat[len(scenes):]:
        ax.axis("off")
    budgets = res.get("budgets", [])
    for ax, sc in zip(axes.flat, scenes):
        pts = [p for p in res["points"] if p["scene"] == sc and _err(p) and p["frame_ms"]]
        ax.set_title(f"{sc} ({pts[0]['role']})" if pts else sc, fontsize=10)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("frame time (ms, ibl bench median)", fontsize=8)
        ax.set_ylabel("objects' median relative error", fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.grid(True, which="minor", alpha=0.1)
        ax.tick_params(labelsize=7)
        if not pts:
            continue
        x = np.array([p["frame_ms"] for p in pts])
        y = np.array([_err(p) for p in pts])
        ax.scatter(x, y, s=16, c="0.6", zorder=2)
        front = sorted((p for p in pts if p["pareto"]), key=lambda p: p["frame_ms"])
        fx, fy = [p["frame_ms"] for p in front], [_err(p) for p in front]
        if front:
            ax.plot(fx + [x.max() * 1.2], fy + [fy[-1]], drawstyle="steps-post", c="tab:blue",
                    lw=1.3, zorder=3)
            ax.scatter(fx, fy, s=26, c="tab:blue", zorder=4)
        for i, p in enumerate(q for q in front if q["kind"] not in ("defaults", "auto")):
            ax.annotate(p["point"], (p["frame_ms"], _err(p)), xytext=(4, 4 if i % 2 else -9),
                        textcoords="offset points", fontsize=6.5, color="tab:blue")
        for p in pts:
            if p["kind"] == "defaults":
                ax.scatter([p["frame_ms"]], [_err(p)], marker="*", s=170, c="gold",
                           edgecolors="k", linewidths=0.6, zorder=5)
                ax.annotate("defaults", (p["frame_ms"], _err(p)), xytext=(6, 5),
                            textcoords="offset points", fontsize=6.5)
        # auto points: budgets that landed (nearly) on the same point share one label
        groups = []
        for p in (q for q in pts if q["kind"] == "auto"):
            ax.scatter([p["frame_ms"]], [_err(p)], marker="D", s=46, c="tab:red",
                       edgecolors="k", linewidths=0.5, zorder=6)
            g = next((g for g in groups if abs(math.log(g[0] / p["frame_ms"])) < 0.1
                      and abs(math.log(g[1] / _err(p))) < 0.1), None)
            if g is None:
                groups.append(g := [p["frame_ms"], _err(p), []])
            g[2].append(f"{100 * p['budget']:g} %")
        for i, (x0, y0, labels) in enumerate(groups):
            ax.annotate("auto @ " + ", ".join(labels), (x0, y0), xytext=(6, -12 if i % 2 == 0
                                                                         else 6),
                        textcoords="offset points", fontsize=7, color="tab:red")
        nz = pts[0]["reference"].get("noise_median_rel")
        if nz:
            ax.axhspan(nz / 1e3, nz, color="0.85", alpha=0.5, zorder=0, lw=0)
            ax.annotate("reference noise", (0.01, nz), xycoords=("axes fraction", "data"),
                        xytext=(0, -9), textcoords="offset points", fontsize=6.5, color="0.4")
        for b in budgets:
            ax.axhline(b, ls=":", c="tab:red", lw=0.9, zorder=1)
            ax.annotate(f"budget {100 * b:g} %", (0.99, b), xycoords=("axes fraction", "data"),
                        xytext=(0, 2), textcoords="offset points", fontsize=6.5,
                        color="tab:red", ha="right")
        lo = min([y.min()] + budgets + ([nz] if nz else [])) / 1.4
        hi = max([y.max()] + budgets) * 1.4
        ax.set_ylim(lo, hi)
        ax.set_xlim(x.min() / 1.25, x.max() * 1.3)
        _log_ticks(ax, lambda v: f"{v:.3g}", lambda v: f"{100 * v:.3g} %")
    handles = [Line2D([], [], ls="", marker="o", c="0.6", label="grid point"),
               Line2D([], [], c="tab:blue", marker="o", label="Pareto front (named)"),
               Line2D([], [], ls="", marker="*", ms=12, mfc="gold", mec="k", label="defaults"),
               Line2D([], [], ls="", marker="D", mfc="tab:red", mec="k",
                      label='render.quality = "auto" (error_budget)'),
               Line2D([], [], ls=":", c="tab:red", label="error budget"),
               Line2D([], [], lw=6, c="0.85", label="below the reference's own noise")]
    ad = (res.get("adapter") or {}).get("name", "?")
    fig.suptitle(f"Speed against accuracy: suite {res.get('suite_name', '')!r} on {ad}; "
                 f"Mitsuba 3 reference {res.get('spp')} spp; ibl bench {res.get('frames')} "
                 "frames", fontsize=10, y=0.995)
    fig.legend(handles=handles, loc="upper center", ncol=6, fontsize=7.5, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.3 / fig.get_figheight()))
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / fig.get_figheight()))
    save_figure(fig, path, dpi=110)


def table(res: dict) -> str:
    rows = ["| scene | point | frame ms | objects median | FLIP | front |",
            "|---|---|---|---|---|---|"]
    for p in res["points"]:
        e = p["errors"]["objects"]["median_rel"]
        f = p["errors"]["flip_mean"]
        rows.append(f"| {p['scene']} | {p['point']} | {p['frame_ms']:.1f} | "
                    f"{'–' if e is None else f'{100 * e:.2f} %'} | "
                    f"{'–' if f is None else f'{f:.4f}'} | {'●' if p['pareto'] else ''} |")
    return "\n".join(rows)
