"""The renderer's scene schema (scene_schema.json, written by `ibl schema` from
src/scene/schema.rs): every table, key, type, default and range of the scene file, read once.

`resolve(data, path)` checks a whole TOML document against it, and against the rules between
keys that the renderer's parser enforces (src/scene/parse.rs `Checker`), and returns it with
every default filled in: the same scene `ibl check` prints. Errors are ToolErrors naming the key:
"SCENE: objects[0].radius: must be > 0, got -2". docs/scene-format.md, "The schema file".
"""
from __future__ import annotations

import json
import math
import os
from functools import lru_cache
from pathlib import Path

from .errors import ToolError

SCHEMA_FILE = Path(__file__).with_name("scene_schema.json")

# the scene's numbers are f32 in the renderer: a larger magnitude is not finite there
_F32_MAX = 3.4028234663852886e38


@lru_cache(maxsize=1)
def schema() -> dict:
    """The JSON document (loaded once)."""
    try:
        return json.loads(SCHEMA_FILE.read_text())
    except (OSError, ValueError) as exc:
        raise ToolError(f"{SCHEMA_FILE}: cannot read the scene schema: {exc}") from None


def table(name: str) -> dict:
    """A schema table ("camera", "objects", "animation", "scene_animation", ...)."""
    return schema()["tables"][name]


def key(table_name: str, name: str) -> dict:
    return table(table_name)["keys"][name]


def default(table_name: str, name: str):
    """The schema's default of a key (KeyError for a key without one)."""
    return key(table_name, name)["default"]


def choices(table_name: str, name: str) -> tuple:
    return tuple(key(table_name, name)["choices"])


def _show(v) -> str:
    """A value as the renderer's messages write it: 2 for 2.0, 'name' for strings."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return str(int(v)) if v.is_integer() and abs(v) < 1e16 else repr(v)
    if isinstance(v, str):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_show(x) for x in v) + "]"
    if isinstance(v, dict):
        return "a table"
    return repr(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(x: float) -> bool:
    return math.isfinite(x) and abs(x) <= _F32_MAX


def _one_of(values) -> str:
    v = [str(x) for x in values]
    return v[0] if len(v) == 1 else f"{', '.join(v[:-1])} or {v[-1]}"


class _Resolver:
    def __init__(self, path=None, base=None):
        self.path = path
        self.base = base

    def fail(self, where: str, message: str):
        head = f"{self.path}: " if self.path is not None else ""
        raise ToolError(f"{head}{where}: {message}" if where else f"{head}{message}")

    # ---- values ------------------------------------------------------------------------------

    def number(self, v, where) -> float:
        if not _is_number(v):
            self.fail(where, f"must be a number, got {_show(v)}")
        return float(v)

    def vec3(self, v, where) -> list:
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            self.fail(where, f"must be an array of 3 numbers, got {_show(v)}")
        return [self.number(x, f"{where}[{i}]") for i, x in enumerate(v)]

    def value(self, spec: dict, v, where: str):
        t = spec["type"]
        if t == "float":
            x = self.number(v, where)
            ok = (_finite(x) and ("gt" not in spec or x > spec["gt"]) and ("ge" not in spec or x >= spec["ge"])
                  and ("lt" not in spec or x < spec["lt"]) and ("le" not in spec or x <= spec["le"]))
            if not ok:
                self.fail(where, f"must be {spec['rule']}, got {_show(x)}")
            return x
        if t in ("int", "power_of_two"):
            if not isinstance(v, int) or isinstance(v, bool):
                self.fail(where, f"must be an integer, got {_show(v)}")
            if "one_of" in spec:
                ok, rule = v in spec["one_of"], _one_of(spec["one_of"])
            else:
                ok, rule = spec["ge"] <= v <= spec["le"], f"in {spec['ge']}..={spec['le']}"
                if t == "power_of_two":
                    ok, rule = ok and v & (v - 1) == 0, f"a power of two {rule}"
            if not ok:
                self.fail(where, f"must be {rule}, got {v}")
            return v
        if t == "bool":
            if not isinstance(v, bool):
                self.fail(where, f"must be true or false, got {_show(v)}")
            return v
        if t == "string":
            if not isinstance(v, str) or not v:
                self.fail(where, f"must be a non-empty string, got {_show(v)}")
            return v
        if t == "path":
            if not isinstance(v, str):
                self.fail(where, f"must be a file name (a string), got {_show(v)}")
            return self.join(v)
        if t == "paths":
            if not isinstance(v, (list, tuple)):
                self.fail(where, f"must be an array of file names, got {_show(v)}")
            for i, f in enumerate(v):
                if not isinstance(f, str):
                    self.fail(f"{where}[{i}]", f"must be a file name (a string), got {_show(f)}")
            if len(v) != spec["count"]:
                self.fail(where, f"must list {spec['count']} files, got {len(v)}")
            return [self.join(f) for f in v]
        if t in ("vec3", "color", "direction"):
            x = self.vec3(v, where)
            if t == "color":
                if not all(_finite(c) and c >= 0 for c in x):
                    self.fail(where, f"must be non-negative and finite, got {_show(x)}")
                return x
            if not all(_finite(c) for c in x):
                self.fail(where, f"must be finite, got {_show(x)}")
            if t == "direction":
                n = math.sqrt(sum(c * c for c in x))
                if n == 0:
                    self.fail(where, f"must be non-zero, got {_show(x)}")
                x = [c / n for c in x]
            return x
        if t == "choice":
            if not isinstance(v, str) or v not in spec["choices"]:
                self.fail(where, f"unknown value {_show(v)} (expected one of: {', '.join(spec['choices'])})")
            return v
        if t == "update":
            if v == "every_frame" or (isinstance(v, int) and not isinstance(v, bool) and 1 <= v <= 6):
                return v
            self.fail(where, f"must be {schema()['update_rule']}, got {_show(v)}")
        if t == "scale":
            if _is_number(v):
                x = [float(v)] * 3
            elif isinstance(v, (list, tuple)) and len(v) == 3 and all(_is_number(c) for c in v):
                x = [float(c) for c in v]
            else:
                self.fail(where, f"must be a number or an array of 3 numbers, got {_show(v)}")
            if not all(_finite(c) and c != 0 for c in x):
                self.fail(where, f"must be finite and non-zero, got {_show(x)}")
            return x
        if t == "floats":
            if not isinstance(v, (list, tuple)):
                self.fail(where, f"must be an array of numbers, got {_show(v)}")
            x = [self.number(c, f"{where}[{i}]") for i, c in enumerate(v)]
            if not all(_finite(c) and c >= 0 for c in x) or sum(x) <= 0:
                self.fail(where, f"must be non-negative, finite and not all zero, got {_show(x)}")
            return x
        if t == "material_map":
            if not isinstance(v, dict):
                self.fail(where, f"must be a table of glTF material name = scene material name, got {_show(v)}")
            for k, name in v.items():
                if not isinstance(name, str):
                    self.fail(f"{where}.{k}", f"must be a material name (a string), got {_show(name)}")
            return dict(v)
        if t == "table":
            return self.table(spec["table"], v, where)
        raise ToolError(f"{SCHEMA_FILE}: {where}: unknown type {t!r}")

    def join(self, p: str) -> str:
        return p if self.base is None else os.path.join(self.base, p)

    # ---- tables ------------------------------------------------------------------------------

    def table(self, name: str, data, where: str) -> dict:
        """One table checked against schema table `name` and with its defaults filled in."""
        spec = table(name)
        keys = spec["keys"]
        if not isinstance(data, dict):
            self.fail(where, f"must be a table, got {_show(data)}")
        for k in data:
            if k not in keys:
                self.fail(where, f"unknown key '{k}' (expected one of: {', '.join(keys)})")
        selector, kind = spec.get("selector"), None
        what = None
        if selector is not None:
            if selector not in data:
                self.fail(where, f"missing key '{selector}'")
            kind = self.value(keys[selector], data[selector], f"{where}.{selector}")
            what = f"{selector} '{kind}'"
        applies = [k for k, s in keys.items() if "applies" not in s or kind in s["applies"]]
        for k in data:
            if k not in applies:
                self.fail(where, f"key '{k}' does not apply to {what} (expected one of: {', '.join(applies)})")
        sources = schema().get("exactly_one_of", {}).get(name)
        if sources:
            given = [k for k in sources if k in data]
            if len(given) != 1:
                if not given:
                    self.fail(where, f"needs one of {_one_of(sources)}")
                self.fail(f"{where}.{given[1]}", f"needs exactly one of {_one_of(sources)}, got {' and '.join(given)}")
        out = {}
        for k in applies:
            s = keys[k]
            if k in data:
                out[k] = self.value(s, data[k], f"{where}.{k}")
            elif s.get("required") or kind in s.get("required_for", ()):
                self.fail(where, f"missing key '{k}'" + (f" (required for {what})" if what else ""))
            elif "default" in s:
                out[k] = self.value(s, s["default"], f"{where}.{k}")
        rule = _TABLE_RULES.get(name)
        if rule is not None:
            rule(self, out, where, data)
        return out

    # ---- the rules between keys (src/scene/parse.rs `Checker`) --------------------------------

    def camera_rules(self, c: dict, where: str, data=None):
        """docs/scene-format.md, "The camera": placed by position and look_at, by a glTF camera
        (camera.gltf), or framed (neither); near and far default to 0.05 and 1000 only for the
        first (the others are fitted, scene.place_camera)."""
        if "gltf" in c:
            for k in ("position", "look_at"):
                if k in c:
                    self.fail(f"{where}.{k}", "does not go with camera.gltf (the glTF camera places the view)")
            for k in ("up", "fov_y_deg"):
                if k in (data or {}):
                    self.fail(f"{where}.{k}", "does not go with camera.gltf (the glTF camera sets it)")
        elif ("position" in c) != ("look_at" in c):
            other = "look_at" if "position" in c else "position"
            self.fail(where, f"missing key '{other}' (position and look_at go together; without both "
                      "the scene is framed)")
        placed = "position" in c
        position = c.get("position", [0.0, 0.0, 1.0])
        look_at = c.get("look_at", [0.0, 0.0, 0.0])
        d = [a - b for a, b in zip(look_at, position)]
        n = math.sqrt(sum(x * x for x in d))
        if not (n > 0 and math.isfinite(n)):
            self.fail(f"{where}.look_at", f"must differ from {where}.position")
        f = [x / n for x in d]
        u = c["up"]
        cross = [u[1] * f[2] - u[2] * f[1], u[2] * f[0] - u[0] * f[2], u[0] * f[1] - u[1] * f[0]]
        if math.sqrt(sum(x * x for x in cross)) < 1e-4:
            self.fail(f"{where}.up", "must not be parallel to the view direction")
        near, far = c.get("near", 0.05), c.get("far", 1000.0)
        if not far > near:
            self.fail(f"{where}.far", f"must be > near ({_show(near)}), got {_show(far)}")
        if placed:
            c.setdefault("near", near)
            c.setdefault("far", far)
        c.setdefault("height", 720)   # or width over a glTF camera's aspect (scene.place_camera)

    def probe_rules(self, p: dict, where: str, data=None):
        layout = p.get("layout")
        if "path" in p and layout == "faces":
            self.fail(f"{where}.layout", "'faces' needs faces = [six files] instead of path")
        if "faces" in p:
            if layout not in (None, "faces"):
                self.fail(f"{where}.layout", "must be 'faces' (or absent) with faces = [...]")
            p["layout"] = "faces"
        if "color" in p and layout is not None:
            self.fail(f"{where}.layout", "has no meaning for a uniform color probe")

    def light_rules(self, li: dict, where: str, data=None):
        if li["kind"] == "point" and not any(li["attenuation"]):
            self.fail(f"{where}.attenuation", "must not be all zero")

    def post_rules(self, p: dict, where: str, data=None):
        n = p["bloom_levels"]
        w = p.setdefault("bloom_weights", [1.0] * n)
        if len(w) != n:
            self.fail(f"{where}.bloom_weights", f"must list bloom_levels = {n} weights, got {len(w)}")

    def scene_rules(self, s: dict):
        names = {}
        for i, m in enumerate(s["materials"]):
            if m["name"] in names:
                self.fail(f"materials[{i}].name", f"duplicate material name '{m['name']}' "
                          f"(first defined as materials[{names[m['name']]}])")
            names[m["name"]] = i
        for i, o in enumerate(s["objects"]):
            if "material" in o and o["material"] not in names:
                self.fail(f"objects[{i}].material", f"no material named '{o['material']}'")
            for g, m in o.get("material_overrides", {}).items():
                if m not in names:
                    self.fail(f"objects[{i}].material_overrides.{g}", f"no material named '{m}'")
        r = s["render"]
        if r["supersample"] > 1 and r["resolution_scale"] < 1:
            self.fail("render.resolution_scale", "must be 1 with render.supersample > 1")

    def document(self, data: dict) -> dict:
        top = schema()["top_level"]
        if not isinstance(data, dict):
            self.fail("", "a scene file is a TOML table")
        for k in data:
            if k not in top:
                self.fail("", f"unknown key '{k}' (expected one of: {', '.join(top)})")
        out = {}
        for name, spec_name in top.items():
            spec = table(spec_name)
            v = data.get(name)
            if spec["array"]:
                v = [] if v is None else v
                if not isinstance(v, list):
                    self.fail(name, f"must be an array of tables ([[{name}]]), got {_show(v)}")
                out[name] = [self.entry(spec_name, e, f"{name}[{i}]") for i, e in enumerate(v)]
            elif v is not None:
                out[name] = self.table(spec_name, v, name)
            elif any(s.get("required") for s in spec["keys"].values()):
                self.fail("", f"missing key '{name}'")
            elif spec_name not in schema().get("exactly_one_of", {}):   # [probe]: absent stays absent
                out[name] = self.table(spec_name, {}, name)
        self.scene_rules(out)
        return out

    def entry(self, name: str, e, where: str) -> dict:
        # a capture point has no orientation: parse.rs refuses 'spin' before the animation's keys
        if name == "capture_points" and isinstance(e, dict) and isinstance(e.get("animation"), dict) \
                and e["animation"].get("kind") == "spin":
            self.fail(f"{where}.animation.kind", "'spin' does not apply to a capture point (a point has no "
                      "orientation; use orbit, translate or bounce)")
        return self.table(name, e, where)


_TABLE_RULES = {"camera": _Resolver.camera_rules, "probe": _Resolver.probe_rules,
                "lights": _Resolver.light_rules, "post": _Resolver.post_rules}


def resolve(data: dict, path) -> dict:
    """The scene document `data` (tomllib's dict of the file at `path`) checked against the
    schema and the renderer's rules between keys, with every default filled in: tables absent
    from the file resolve to their defaults ([probe] stays absent), arrays of tables to [];
    keys without a default (optional) stay absent. Paths are joined onto the file's folder,
    directions normalised, scales made 3 numbers, post.bloom_weights filled in. ToolError
    "PATH: key.path: message" on the first problem."""
    return _Resolver(path, os.path.dirname(os.fspath(path))).document(data)


def resolve_table(name: str, data: dict | None, where: str | None = None, path=None, base=None) -> dict:
    """One table (schema table `name`, at `where` in the file: "post") resolved alone, with its
    own rules; paths joined onto `base` (None: kept as given); messages start with `path`
    when given."""
    return _Resolver(path, base).table(name, {} if data is None else data, name if where is None else where)


def limit(name: str):
    """One of the renderer's input limits (src/limits.rs), from the `limits` block that
    `ibl schema` writes into scene_schema.json: pytools refuses what the renderer refuses."""
    try:
        return schema()["limits"][name]
    except KeyError:
        raise ToolError(f"scene_schema.json has no limit {name!r}: regenerate it with "
                        "`ibl schema --out pytools/pytools/scene_schema.json`") from None


def shader_constant(name: str):
    """A constant the renderer's shaders are compiled against (src/codes.rs), from the
    `shader_constants` block of scene_schema.json: the CPU twins use the renderer's values."""
    try:
        return schema()["shader_constants"][name]
    except KeyError:
        raise ToolError(f"scene_schema.json has no shader constant {name!r}: regenerate it with "
                        "`ibl schema --out pytools/pytools/scene_schema.json`") from None


def layouts() -> dict:
    """Every probe layout name the renderer's parser accepts -> its Rust variant
    (src/probe/layout.rs `Layout::BY_NAME`)."""
    return dict(schema()["layouts"])
