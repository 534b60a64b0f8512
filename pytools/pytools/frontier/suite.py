"""The suite file (assets/frontier/suite.toml; docs/frontier.md, docs/pytools.md "frontier"):
its scenes and roles, the grid of points (the defaults, one axis value at a time, named
combinations, one auto point per error budget), the [quick] subset, and which scenes and
points a run measures. Every problem is a ToolError naming the file."""
from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import ToolError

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
# the grid is of settings fixed by hand: without it a scene file is `quality = "auto"` (the
# renderer's default), which would choose the knobs a point leaves out
MANUAL = {"render.quality": "manual"}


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
    optional: bool = False   # skipped (with a note) where a file it reads is absent

    def missing_files(self) -> list:
        """The probe and model files the scene names that do not exist (paths relative to the
        scene file)."""
        probe, files = scene_files(tomllib.loads(self.path.read_text()))
        return [str(f) for f in ([probe] if probe else []) + files
                if not (f if f.is_absolute() else self.path.parent / f).exists()]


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
        optional = s.get("optional", False)
        if not isinstance(optional, bool):
            raise ToolError(f"{where}: optional must be true or false, got {optional!r}")
        scenes.append(SuiteScene(s["name"], role, sp, str(s.get("note", "")), optional))

    points = [Point("defaults", dict(MANUAL), "defaults")]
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
                                    f"{_label(key, v).partition('=')[2]}", {**MANUAL, key: v}, "axis"))
    for i, c in enumerate(_table(data, "combinations", list, str(p), [])):
        where = f"{p}: combinations[{i}]"
        if not isinstance(c, dict) or not isinstance(c.get("name"), str) \
                or not isinstance(c.get("set"), dict) or not c["set"]:
            raise ToolError(f"{where}: needs name = \"...\" and set = {{ \"TARGET.KEY\" = VALUE, … }}")
        for k, v in c["set"].items():
            check_set_key(f"{where} {c['name']!r}", k, v)
        points.append(Point(c["name"], {**MANUAL, **c["set"]}, "combination"))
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


def scene_files(data: dict) -> tuple:
    """(probe file or None, [other files the image depends on: glTF models, cube faces])."""
    pr = data.get("probe") or {}
    probe = Path(pr["path"]) if isinstance(pr.get("path"), str) else None
    files = [Path(f) for f in pr.get("faces", [])] if isinstance(pr.get("faces"), list) else []
    files += sorted({Path(o["path"]) for o in data.get("objects", []) if isinstance(o.get("path"), str)})
    return probe, files
