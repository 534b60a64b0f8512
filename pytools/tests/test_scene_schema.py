"""pytools' scene reader (pytools.schema.resolve, pytools.scene.load_scene) against the renderer's
(`ibl check`, src/scene/parse.rs), which is the authority: the same resolved scene for every
shipped scene, and the same refusals, naming the same key, for every case of
tests/scene_cases/errors.toml. The renderer binary as in test_renderer (a failure if it is not built)."""
import math
import os
import re
import subprocess
import tomllib
from pathlib import Path

import pytest
from conftest import REPO
from pytools.scene import load_scene
from test_renderer import ibl_bin

from pytools import io as pio
from pytools import schema as S

CASES_FILE = REPO / "tests" / "scene_cases" / "errors.toml"
CASES = tomllib.loads(CASES_FILE.read_text())["case"]

SHIPPED = sorted(p for p in (REPO / "assets").rglob("*.toml")
                 if p != REPO / "assets" / "frontier" / "suite.toml"
                 and "camera" in tomllib.loads(p.read_text()))

# every feature the shipped scenes leave out (the renderer's check reads no probe or model file)
FEATURES = """
[camera]
position = [0.1, 0.2, 4.3]
look_at = [0.0, 0.3, 0.0]
up = [0, 2, 0.1]
fov_y_deg = 33.3
width = 17
height = 9
near = 0.1
far = 50
[probe]
faces = ["a.hdr", "b.hdr", "c.hdr", "d.hdr", "e.hdr", "f.hdr"]
intensity = 0.7
rotation_y_deg = 12.5
cube_size = 64
prefiltered = "pre"
[ambient]
color = [0.1, 0.2, 0.3]
[[materials]]
name = "m"
specular = [0.5, 0.5, 0.5]
shininess = 12
lighting = "blinn-phong"
shading = "gouraud"
[[objects]]
shape = "gltf"
name = "model"
path = "sub/m.glb"
scale = 2
rotation_deg = [0, 30, 0]
material_overrides = { Red = "m" }
capture_resolution = 32
capture_update = 3
animation = { kind = "spin", axis = [0, 0, 3], period_s = 2 }
[[objects]]
shape = "plane"
normal = [0, 0, 5]
size = 2
subdivisions = 4
material = "m"
capture = false
[objects.animation]
kind = "translate"
velocity = [0, 1, 0]
[[objects]]
shape = "sphere"
radius = 0.5
segments = 12
rings = 6
exact = false
material = "m"
animation = { kind = "orbit", center = [0, 0, 0], axis = [1, 1, 0], period_s = 4, phase_deg = 45 }
[[lights]]
kind = "directional"
direction = [1, -1, 0]
intensity = 2
color = [0.5, 1, 1]
[[lights]]
kind = "point"
position = [1, 2, 3]
attenuation = [1, 0.5, 0.25]
[render]
diffuse = "irradiance-map"
background = false
msaa = 8
supersample = 2
resolve = "luminance-weighted"
anisotropy = 16
reflection_taps = 1
quality = "auto"
error_budget = 0.05
[post]
exposure = "auto"
ev = -1.5
bloom_levels = 3
bloom_weights = [1, 2, 0]
bloom_mode = "energy-conserving"
vignette_image = "v.png"
tonemap = "agx"
[[capture_points]]
name = "c"
position = [0, 1, 0]
resolution = 128
update = 6
animation = { kind = "bounce", amplitude = -0.5, period_s = 1, axis = [2, 0, 0] }
[[capture_points]]
position = [1, 1, 1]
[animation]
fps = 24
"""


def ibl_check(scene: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(ibl_bin()), "check", str(scene)], capture_output=True, text=True, timeout=120)


def renderer_resolved(scene: Path) -> dict:
    r = ibl_check(scene)
    assert r.returncode == 0, f"ibl check {scene} failed ({r.returncode}): {r.stderr}"
    return tomllib.loads(r.stdout)


# ---- comparing two resolved scenes ----------------------------------------------------------

def _norm_path(p) -> str:
    return os.path.normpath(os.path.abspath(p))


def _unit(v):
    n = math.sqrt(sum(float(x) ** 2 for x in v))
    return [float(x) / n for x in v]


def _close(a, b) -> bool:
    """Equal at f32 precision (the renderer keeps f32 and prints the shortest decimal)."""
    return (isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool)
            and not isinstance(b, bool) and math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-7))


def _same_value(spec: dict, a, b) -> bool:
    t = spec["type"]
    if t == "float":
        return _close(a, b)
    if t in ("vec3", "color", "direction", "scale", "floats"):
        if t == "direction":
            a, b = _unit(a), _unit(b)
        return isinstance(a, list) and isinstance(b, list) and len(a) == len(b) \
            and all(_close(x, y) for x, y in zip(a, b))
    if t == "path":
        return isinstance(a, str) and isinstance(b, str) and _norm_path(a) == _norm_path(b)
    if t == "paths":
        return len(a) == len(b) and all(_norm_path(x) == _norm_path(y) for x, y in zip(a, b))
    if t == "material_map":   # the renderer adds the materials a glTF import converted
        return all(b.get(k, v) == v for k, v in a.items())
    return type(a) is type(b) and a == b


def _lights_as_the_renderer_writes_them(entries: list) -> list:
    """`ibl check` writes a light's color premultiplied by its intensity (and intensity 1)."""
    out = []
    for li in entries:
        li = dict(li)
        k = li.pop("intensity")
        li["color"] = [c * k for c in li["color"]]
        out.append(li)
    return out


def compare_table(spec_name: str, py: dict, rs: dict, where: str, problems: list):
    keys = S.table(spec_name)["keys"]
    for k in sorted(set(py) & set(rs)):
        spec = keys[k]
        if spec["type"] == "table":
            compare_table(spec["table"], py[k], rs[k], f"{where}.{k}", problems)
        elif not _same_value(spec, py[k], rs[k]):
            problems.append(f"{where}.{k}: pytools {py[k]!r}, renderer {rs[k]!r}")


def compare(py: dict, rs: dict) -> list:
    """The differences between two resolved scenes, key by key for every key both have."""
    problems = []
    if set(py) != set(rs):
        problems.append(f"tables: pytools {sorted(py)}, renderer {sorted(rs)}")
    for name, spec_name in S.schema()["top_level"].items():
        if name not in py or name not in rs:
            continue
        a, b = py[name], rs[name]
        if not S.table(spec_name)["array"]:
            compare_table(spec_name, a, b, name, problems)
            continue
        if len(a) != len(b):
            problems.append(f"{name}: pytools {len(a)} entries, renderer {len(b)}")
            continue
        if name == "lights":
            a, b = _lights_as_the_renderer_writes_them(a), _lights_as_the_renderer_writes_them(b)
        for i, (x, y) in enumerate(zip(a, b)):
            compare_table(spec_name, x, y, f"{name}[{i}]", problems)
    return problems


def missing_defaults(resolved: dict) -> list:
    """The keys with a schema default (or a derived one) absent from a resolved scene, and the
    tables with defaults only that are absent."""
    out = []

    def table(spec_name, t, where):
        spec = S.table(spec_name)
        kind = t.get(spec.get("selector"))
        for k, s in spec["keys"].items():
            if "applies" in s and kind not in s["applies"]:
                continue
            if ("default" in s or "derived" in s) and k not in t:
                out.append(f"{where}.{k}")
            if s["type"] == "table" and k in t:
                table(s["table"], t[k], f"{where}.{k}")

    for name, spec_name in S.schema()["top_level"].items():
        spec = S.table(spec_name)
        if name not in resolved:
            if not spec["array"] and spec_name not in S.schema()["exactly_one_of"]:
                out.append(name)
            continue
        for i, t in enumerate(resolved[name] if spec["array"] else [resolved[name]]):
            table(spec_name, t, f"{name}[{i}]" if spec["array"] else name)
    return out


# ---- a. the same resolved scene ---------------------------------------------------------------

def test_the_shipped_scenes_are_found():
    names = {p.name for p in SHIPPED}
    assert {"default.toml", "dynamic.toml", "shading.toml", "gltf_model.toml"} <= names, names


@pytest.mark.parametrize("scene", SHIPPED, ids=[str(p.relative_to(REPO / "assets")) for p in SHIPPED])
def test_shipped_scene_resolves_as_the_renderer_reads_it(scene):
    py = S.resolve(tomllib.loads(scene.read_text()), scene)
    rs = renderer_resolved(scene)
    assert not compare(py, rs)
    assert not missing_defaults(py)


def test_every_feature_resolves_as_the_renderer_reads_it(tmp_path):
    scene = tmp_path / "features.toml"
    scene.write_text(FEATURES)
    py = S.resolve(tomllib.loads(FEATURES), scene)
    rs = renderer_resolved(scene)
    assert not compare(py, rs)
    assert not missing_defaults(py)
    # what the comparison covered: every table, and the values that take converting
    assert set(py) == set(S.schema()["top_level"])
    assert py["camera"]["up"] == pytest.approx([0.0, 0.99875234, 0.04993762], rel=1e-6)
    assert py["objects"][0]["scale"] == [2.0, 2.0, 2.0]
    assert py["probe"]["layout"] == "faces" and py["probe"]["faces"][0] == str(tmp_path / "a.hdr")
    assert py["post"]["vignette_image"] == str(tmp_path / "v.png")
    assert py["capture_points"][1] == {"position": [1.0, 1.0, 1.0], "update": "every_frame"}


def test_a_minimal_scene_gets_every_default(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text("[camera]\nposition = [0, 0, 4]\nlook_at = [0, 0, 0]\nfov_y_deg = 35\nwidth = 8\nheight = 8\n")
    py = S.resolve(tomllib.loads(scene.read_text()), scene)
    assert "probe" not in py and py["objects"] == [] and py["post"]["bloom_weights"] == [1.0] * 5
    assert py["render"]["msaa"] == S.default("render", "msaa")
    assert not missing_defaults(py)
    assert not compare(py, renderer_resolved(scene))


def test_the_comparison_finds_a_difference(tmp_path):
    """The checks above can fail: a changed value, a missing default, a renamed path."""
    scene = REPO / "assets" / "dynamic.toml"
    rs = renderer_resolved(scene)
    py = S.resolve(tomllib.loads(scene.read_text()), scene)
    py["camera"]["fov_y_deg"] *= 1.00001
    py["objects"][1]["animation"]["period_s"] = 3.0
    py["lights"][0]["intensity"] = 2.0
    py["probe"]["path"] = py["probe"]["path"] + ".x"
    del py["post"]["vignette"], py["materials"][0]["shininess"]
    problems = compare(py, rs)
    for k in ("camera.fov_y_deg", "objects[1].animation.period_s", "lights[0].color", "probe.path"):
        assert any(p.startswith(k + ":") for p in problems), (k, problems)
    assert missing_defaults(py) == ["materials[0].shininess", "post.vignette"]


# ---- b. the same refusals -------------------------------------------------------------------

def names_key(message: str, key: str) -> bool:
    """`key` occurs in `message` as a whole key path (objects[0] is not named by objects[0].radius)."""
    return re.search(r"(?<![\w\].])" + re.escape(key) + r"(?![\w\[.])", message) is not None


def test_the_cases_file():
    assert len(CASES) >= 40
    assert len({c["name"] for c in CASES}) == len(CASES)
    for c in CASES:
        assert set(c) <= {"name", "scene", "key", "mentions", "source"}, c["name"]
        assert c["scene"].strip() and c["key"], c["name"]
    assert names_key("x.toml:3: objects[0]: missing key 'radius'", "objects[0]")
    assert not names_key("x.toml:3: objects[0].radius: must be > 0", "objects[0]")
    assert not names_key("x.toml:3: objects[10].radius: must be > 0", "objects[1]")


def _ids(cases):
    return [c["name"] for c in cases]


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_pytools_refuses(tmp_path, case):
    scene = tmp_path / "scene.toml"
    scene.write_text(case["scene"])
    with pytest.raises(pio.ToolError) as e:
        load_scene(scene)
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith(f"{scene}: "), msg
    assert names_key(msg, case["key"]), msg
    assert all(m in msg for m in case.get("mentions", [])), msg


@pytest.mark.parametrize("case", CASES, ids=_ids(CASES))
def test_the_renderer_refuses(tmp_path, case):
    scene = tmp_path / "scene.toml"
    scene.write_text(case["scene"])
    r = ibl_check(scene)
    assert r.returncode == 2, f"ibl check accepted it ({r.returncode}): {r.stdout[-300:]}{r.stderr}"
    msg = r.stderr.strip()
    assert names_key(msg, case["key"]), msg
    assert all(m in msg for m in case.get("mentions", [])), msg


def test_post_settings_use_the_schema():
    from pytools import post as P
    post = S.table("post")["keys"]
    assert P.TONEMAPS == tuple(post["tonemap"]["choices"])
    assert P.post_settings({}) == {**{k: s["default"] for k, s in post.items() if "default" in s},
                                   "bloom_weights": [1.0] * post["bloom_levels"]["default"],
                                   "vignette_image": None}
    with pytest.raises(pio.ToolError, match=r"^post\.bloom_radius: must be in \(0, 16\], got 17$"):
        P.post_settings({"bloom_radius": 17})


# ---- cameras the file leaves to the renderer (docs/scene-format.md, "The camera") ----------

def test_a_framed_camera_is_placed_as_the_renderer_places_it(tmp_path):
    """scene.place_camera is the twin of src/scene/framing.rs: the camera, near and far that
    frame.json records for a scene without [camera] (a model, a sphere and a floor)."""
    import json
    scene = tmp_path / "framed.toml"
    scene.write_text(f"""
[probe]
color = [0.5, 0.5, 0.5]
[[materials]]
name = "m"
[[objects]]
shape = "gltf"
path = "{REPO / 'assets' / 'models' / 'Box.glb'}"
translation = [2.0, 0.5, -1.0]
rotation_deg = [0, 30, 0]
[[objects]]
shape = "sphere"
center = [-1.5, 0.0, 0.0]
radius = 0.5
material = "m"
[[objects]]
shape = "plane"
center = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 20
material = "m"
""")
    out = tmp_path / "out"
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out), "--width", "64",
                        "--height", "36"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    got = json.loads((out / "frame.json").read_text())["settings"]
    assert got["camera_source"] == "framed"
    text = scene.read_text()
    scene.write_text("[camera]\nwidth = 64\nheight = 36\n" + text)
    cam = load_scene(scene).camera
    for ours, theirs in [(cam.position, got["camera_position"]), (cam.look_at, got["look_at"])]:
        assert max(abs(a - b) for a, b in zip(ours, theirs)) < 1e-4, (ours, theirs)
    assert math.isclose(cam.near, got["near"], rel_tol=1e-5) and math.isclose(cam.far, got["far"], rel_tol=1e-5)
    # the floor is left out of the framing: the camera is about the sphere and the box
    assert cam.position[2] < 10


def test_an_unknown_gltf_camera_is_refused_naming_the_key(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text(f'[camera]\ngltf = "overview"\n[[objects]]\nshape = "gltf"\n'
                     f'path = "{REPO / "assets" / "models" / "Box.glb"}"\n')
    with pytest.raises(pio.ToolError, match=r"camera.gltf: no glTF camera 'overview'.*their cameras: none"):
        load_scene(scene)
