"""Scene data for the grid: where a point's TARGET.KEY values go (apply_sets, relative values
resolved against the defaults point's frame.json), absolute file paths, the reference scene
Mitsuba renders (one per scene for the whole grid), and TOML text of a scene dict."""
from __future__ import annotations

import copy
import json
import math
import re
import tomllib
from pathlib import Path

from ..errors import ToolError
from ..experiments import REFERENCE_KEYS
from .suite import _REL, RELATIVE, scene_files  # noqa: F401 (scene_files: re-exported)


def object_kinds(scene_path: Path) -> list:
    """Per [[objects]] entry: {"name", "shape", "reflective"} (reflective: some material of the
    entry has reflectivity > 0, as pytools' scene model reads it: glTF overrides and
    converted materials included)."""
    from ..scene import load_scene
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
