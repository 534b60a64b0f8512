"""`pytools frontier`: the suite format and its errors, where grid keys go, the reference scene
(one per scene, whatever the renderer-only keys), the Pareto front, and the whole runner on a
tiny suite (one 64x64 scene, Mitsuba 4 spp, 2 bench frames)."""
import json
import random
import tomllib
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, need, run_cli
from test_renderer import ibl_bin

from pytools import frontier as fr
from pytools.io import ToolError

PISA = REPO / "assets" / "probes" / "pisa.hdr"
BOX = REPO / "assets" / "models" / "Box.glb"

MIRROR_SCENE = """\
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = {w}
height = {w}

[probe]
path = "{probe}"

[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
{extra}
[[objects]]
name = "ball"
shape = "sphere"
radius = 1.0
material = "mirror"

# behind the camera: alone in its scene the ball would get no live capture (it would show only
# the probe), and the runner's capture knob would have nothing to turn
[[objects]]
name = "speck"
shape = "sphere"
center = [0.0, 0.0, 9.0]
radius = 0.1
material = "mirror"
capture = false
"""

MIXED_SCENE = """\
[camera]
position = [0.0, 1.0, 5.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
width = 64
height = 48

[probe]
path = "{probe}"

[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0

[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"

[[objects]]
name = "m"
shape = "sphere"
center = [-1.0, 0.0, 0.0]
radius = 0.5
material = "mirror"
segments = 32

[[objects]]
name = "c"
shape = "sphere"
center = [1.0, 0.0, 0.0]
radius = 0.5
material = "chalk"

[[objects]]
name = "floor"
shape = "plane"
center = [0.0, -0.5, 0.0]
normal = [0.0, 1.0, 0.0]
size = 6.0
material = "chalk"

[[objects]]
name = "cube"
shape = "gltf"
path = "{box}"
translation = [0.0, 0.0, -1.5]
material = "mirror"
"""




def write_suite(d: Path, body: str, scene_text: str | None = None, scene="s.toml") -> Path:
    d.mkdir(parents=True, exist_ok=True)
    if scene_text is not None:
        (d / scene).write_text(scene_text)
    (d / "suite.toml").write_text(body)
    return d


TAPS_AXIS = """\
[[axes]]
name = "taps"
key = "render.reflection_taps"
values = [1, 4]
default = 4
"""

SUITE = """\
[suite]
name = "tiny"

[[scenes]]
name = "a"
file = "s.toml"
role = "fit"

[[scenes]]
name = "b"
file = "s.toml"
role = "heldout"

""" + TAPS_AXIS + """
[[axes]]
key = "probe.cube_size"
values = ["rule/4", "rule"]
default = "rule"

[[combinations]]
name = "cheap"
set = { "render.msaa" = 1, "captures.capture_resolution" = "rule/2" }

[auto]
budgets = [0.02]

[quick]
points = ["taps=1"]
"""


def test_suite_points_quick_and_errors(tmp_path):
    d = write_suite(tmp_path / "ok", SUITE, MIRROR_SCENE.format(w=64, probe=PISA, extra=""))
    s = fr.load_suite(d)
    assert s.name == "tiny" and [x.name for x in s.scenes] == ["a", "b"]
    assert [p.name for p in s.points] == ["defaults", "taps=1", "cube_size=rule/4", "cheap",
                                          "auto@2%"]
    kinds = {p.name: p.kind for p in s.points}
    assert kinds["defaults"] == "defaults" and kinds["cheap"] == "combination"
    auto = s.points[-1]
    assert auto.kind == "auto" and auto.budget == 0.02
    assert auto.sets == {"render.quality": "auto", "render.error_budget": 0.02}
    assert fr.load_suite(d / "suite.toml").path == s.path     # the file works as well as the dir
    # --quick: the fit scenes, the defaults, the quick points and the auto points
    sc, pts = fr.select(s, quick=True)
    assert [x.name for x in sc] == ["a"] and [p.name for p in pts] == ["defaults", "taps=1",
                                                                       "auto@2%"]
    sc, pts = fr.select(s, scenes=["b"])
    assert [x.name for x in sc] == ["b"] and len(pts) == 5
    with pytest.raises(ToolError, match="no scene named 'zz'"):
        fr.select(s, scenes=["zz"])

    bad = {
        "unknown target 'camera'": SUITE.replace('key = "render.reflection_taps"',
                                                 'key = "camera.fov_y_deg"'),
        "no such scene file": SUITE.replace('file = "s.toml"\nrole = "heldout"',
                                            'file = "missing.toml"\nrole = "heldout"'),
        "relative values are for": SUITE.replace('"render.msaa" = 1', '"render.msaa" = "rule/2"'),
        "expected 'rule', 'rule/N'": SUITE.replace('"rule/4"', '"rule-4"'),
        "role must be one of": SUITE.replace('role = "heldout"', 'role = "test"'),
        "duplicate scene name": SUITE.replace('name = "b"', 'name = "a"'),
        "quick.points: no point named": SUITE.replace('points = ["taps=1"]', 'points = ["x"]'),
        "duplicate point names": SUITE.replace('name = "cheap"', 'name = "taps=1"'),
        "not valid TOML": SUITE + "\n[[axes]\n",
        "unknown table": SUITE + "\n[extra]\na = 1\n",
        "auto.budgets": SUITE.replace("budgets = [0.02]", "budgets = [2]"),
    }
    for i, (msg, body) in enumerate(bad.items()):
        d2 = write_suite(tmp_path / f"bad{i}", body, MIRROR_SCENE.format(w=64, probe=PISA, extra=""))
        with pytest.raises(ToolError, match=msg) as ei:
            fr.load_suite(d2)
        assert str(d2) in str(ei.value), ei.value     # names the file
    with pytest.raises(ToolError, match="no such file"):
        fr.load_suite(tmp_path / "nowhere")

    # the command: one line on stderr naming the file, exit 2
    d3 = write_suite(tmp_path / "cli", SUITE.replace('key = "render.reflection_taps"',
                                                     'key = "lights.color"'),
                     MIRROR_SCENE.format(w=64, probe=PISA, extra=""))
    r = run_cli("frontier", "--suite", d3, "--out", tmp_path / "o", "--ibl", "/bin/true")
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "suite.toml" in lines[0] and "unknown target 'lights'" in lines[0]
    r = run_cli("frontier", "--suite", tmp_path / "none", "--out", tmp_path / "o", "--ibl",
                "/bin/true")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "none" in r.stderr and "no such file" in r.stderr


def test_sets_go_to_their_targets_with_relative_values(tmp_path):
    need(PISA), need(BOX)
    sp = tmp_path / "mixed.toml"
    sp.write_text(MIXED_SCENE.format(probe=PISA, box=BOX))
    kinds = fr.object_kinds(sp)
    assert [(k["name"], k["shape"], k["reflective"]) for k in kinds] == [
        ("m", "sphere", True), ("c", "sphere", False), ("floor", "plane", False),
        ("cube", "gltf", True)]
    data = tomllib.loads(sp.read_text())
    frame = {"probe": {"cube_size": 128},
             "captures": [{"object": 0, "resolution": 64}, {"object": 3, "resolution": 1024}]}
    sets = {"render.msaa": 1, "post.bloom_levels": 2, "objects.capture_update": 2,
            "spheres.exact": False, "captures.capture_resolution": "rule/2",
            "probe.cube_size": "rule/4"}
    d, applied, unused = fr.apply_sets(data, sets, kinds, frame)
    assert unused == []
    assert d["render"] == {"msaa": 1} and d["post"] == {"bloom_levels": 2}
    assert d["probe"]["cube_size"] == 32 and applied["probe.cube_size"] == 32
    o = d["objects"]
    assert [x.get("capture_update") for x in o] == [2, 2, 2, 2]
    assert [x.get("exact") for x in o] == [False, False, None, None]
    assert [x.get("capture_resolution") for x in o] == [32, None, None, 512]
    assert applied["objects[3].capture_resolution"] == 512
    assert "render" not in data and "exact" not in data["objects"][0]   # input untouched
    # clamping: rule*2 of 1024 stays 1024, rule/8 of 64 stops at 16; "rule" is the rule's value
    d, _, _ = fr.apply_sets(data, {"captures.capture_resolution": "rule*2"}, kinds, frame)
    assert [x.get("capture_resolution") for x in d["objects"]] == [128, None, None, 1024]
    d, _, _ = fr.apply_sets(data, {"captures.capture_resolution": "rule/8",
                                   "probe.cube_size": "rule"}, kinds, frame)
    assert d["objects"][0]["capture_resolution"] == 16 and d["probe"]["cube_size"] == 128
    # an object the defaults gave no capture gets no relative value
    d, applied, unused = fr.apply_sets(data, {"captures.capture_resolution": "rule/2"}, kinds,
                                       {"probe": {}, "captures": [{"object": 3, "resolution": 256}]})
    assert "capture_resolution" not in d["objects"][0] and applied == {
        "objects[3].capture_resolution": 128}
    # keys that select nothing are reported (a scene without mirrors or spheres)
    plain = {"camera": {}, "objects": [{"shape": "plane", "normal": [0, 1, 0], "size": 1.0}]}
    _, applied, unused = fr.apply_sets(plain, {"captures.capture_resolution": 64,
                                               "spheres.exact": False}, [
        {"name": "p", "shape": "plane", "reflective": False}], frame)
    assert applied == {} and unused == ["captures.capture_resolution", "spheres.exact"]
    with pytest.raises(ToolError, match="defaults point"):
        fr.apply_sets(data, {"probe.cube_size": "rule/2"}, kinds, None)


def test_reference_scene_ignores_renderer_only_keys(tmp_path):
    """One reference per scene: the grid's keys (msaa, taps, exact, cube and capture sizes,
    post, diffuse method, quality) do not reach the reference scene or its cache key;
    a key Mitsuba reads (probe.intensity) does. toml_text round-trips."""
    need(PISA), need(BOX)
    from pytools.experiments import reference_key
    sp = tmp_path / "mixed.toml"
    sp.write_text(MIXED_SCENE.format(probe=PISA, box=BOX))
    data = fr.absolute_paths(tomllib.loads(sp.read_text()), sp.parent)
    kinds = fr.object_kinds(sp)
    frame = {"probe": {"cube_size": 128}, "captures": [{"object": 0, "resolution": 64}]}
    assert tomllib.loads(fr.toml_text(data)) == data
    probe, files = fr.scene_files(data)
    assert probe == PISA.resolve() and files == [BOX.resolve()]

    def key(sets):
        d, _, _ = fr.apply_sets(data, sets, kinds, frame)
        text = fr.toml_text(fr.reference_data(d))
        return reference_key(text, probe, 16, 8, "v", files), tomllib.loads(text)
    k0, r0 = key({})
    assert "segments" not in r0["objects"][0] and "post" not in r0
    for sets in ({"render.msaa": 1, "render.reflection_taps": 1, "spheres.exact": False},
                 {"probe.cube_size": "rule/2", "captures.capture_resolution": "rule*2"},
                 {"post.bloom_levels": 2, "render.diffuse": "irradiance-map",
                  "render.quality": "auto", "render.error_budget": 0.01}):
        assert key(sets)[0] == k0, sets
    k1, r1 = key({"probe.intensity": 2.0})
    assert k1 != k0 and r1["probe"]["intensity"] == 2.0
    # relative paths are made absolute against the scene's folder
    rel = fr.absolute_paths({"probe": {"path": "p.hdr"}, "objects": [{"path": "m/x.glb"}]},
                            tmp_path)
    assert rel["probe"]["path"] == str(tmp_path / "p.hdr")
    assert rel["objects"][0]["path"] == str(tmp_path / "m" / "x.glb")


def _pt(scene, ms, err):
    return {"scene": scene, "frame_ms": ms, "errors": {"objects": {"median_rel": err}}}


def test_pareto_front_on_synthetic_points():
    pts = [_pt("a", 10, 0.05), _pt("a", 20, 0.02), _pt("a", 15, 0.06), _pt("a", 30, 0.02),
           _pt("a", 5, None), _pt("a", 40, 0.01), _pt("b", 1, 0.001), _pt("b", 50, 0.5)]
    assert fr.pareto(pts) == [True, True, False, False, False, True, True, False]
    # equal times: neither is faster than the other, so both stay on the front
    assert fr.pareto([_pt("c", 10, 0.1), _pt("c", 10, 0.2)]) == [True, True]
    # properties on random clouds: along the front time rises and error falls strictly,
    # every point off it is dominated by a point on it, and no front point is dominated
    rng = random.Random(7)
    for _ in range(20):
        pts = [_pt(rng.choice("xy"), rng.uniform(1, 100), rng.uniform(0.001, 0.1))
               for _ in range(rng.randint(2, 30))]
        flags = fr.pareto(pts)
        for sc in "xy":
            front = sorted((p for p, f in zip(pts, flags) if f and p["scene"] == sc),
                           key=lambda p: p["frame_ms"])
            e = [p["errors"]["objects"]["median_rel"] for p in front]
            assert all(a > b for a, b in zip(e, e[1:]))
            for p, f in zip(pts, flags):
                if p["scene"] != sc:
                    continue
                dom = [q for q in front if q["frame_ms"] < p["frame_ms"]
                       and q["errors"]["objects"]["median_rel"] <= p["errors"]["objects"]["median_rel"]]
                assert bool(dom) != f


def test_point_errors_masks_and_flip():
    """Objects / per-object / background statistics follow the coverage masks."""
    ref = np.ones((8, 8, 3), np.float32)
    img = ref.copy()
    img[:4] *= 1.1          # 10 % too bright in the top half
    mask = np.zeros((8, 8))
    mask[:4, :2] = 1.0      # object 0: top-left, all wrong
    mask[6:, 6:] = 0.25     # object 1: partial coverage, bottom-right, exact
    per = [np.where(np.arange(8)[:, None] < 4, mask, 0), np.where(np.arange(8)[:, None] >= 6, mask, 0)]
    e = fr.point_errors(img, ref, mask, per, ["o0", "o1"], png=np.clip(img / 2, 0, 1),
                        ref_png=ref / 2)
    assert e["objects"]["pixels"] == 12
    assert e["per_object"]["o0"]["pixels"] == 8 and e["per_object"]["o1"]["pixels"] == 4
    assert abs(e["per_object"]["o0"]["median_rel"] - 0.1) < 1e-5
    assert e["per_object"]["o1"]["median_rel"] == 0
    assert e["background"]["pixels"] == 52
    assert abs(e["background"]["mean_rel"] - 0.1 * 24 / 52) < 1e-5
    if e["flip_mean"] is not None:
        assert e["flip_mean"] > 0 and e["flip_objects"] >= 0
    with pytest.raises(ToolError):
        fr.point_errors(img[:4], ref, mask, per, ["o0", "o1"])


def test_the_edge_term_sees_a_jagged_silhouette_the_median_does_not():
    """A bright disc on a dark background: the reference is its 4 x 4 coverage blended, a
    one-ray rendering has every pixel either disc or background. The objects' median stays
    near 0 (the interior is exact), the silhouette pixels' median does not; an edge between two
    objects counts as well."""
    n, aa = 48, 4
    yy, xx = (np.mgrid[0:n * aa, 0:n * aa] + 0.5) / aa
    inside = (xx - 20.3) ** 2 + (yy - 23.7) ** 2 < 14.2 ** 2
    cover = inside.reshape(n, aa, n, aa).mean(axis=(1, 3))
    disc, sky = 4.0, 0.5
    ref = np.repeat((sky + (disc - sky) * cover)[..., None], 3, axis=2).astype(np.float32)
    jagged = np.repeat(np.where(cover >= 0.5, disc, sky)[..., None], 3, axis=2).astype(np.float32)
    e_ref = fr.point_errors(ref, ref, cover, [cover], ["disc"])
    e_jag = fr.point_errors(jagged, ref, cover, [cover], ["disc"])
    edge = fr.edge_mask(cover, [cover])
    assert edge.sum() > 40 and not edge[cover == 1].any() and not edge[cover == 0].any()
    assert e_ref["edges"]["median_rel"] == 0 and e_jag["edges"]["pixels"] == edge.sum()
    assert e_jag["objects"]["median_rel"] < 0.01          # the median cannot see it ...
    assert e_jag["edges"]["median_rel"] > 0.2             # ... the edge term does
    # two objects meeting inside the frame: the seam between them is an edge too
    left = np.clip(cover * (np.arange(n)[None, :] < 20), 0, 1)
    left[:, 19] *= 0.5
    right = cover - left
    assert fr.edge_mask(cover, [left, right])[(cover == 1) & (left > 0) & (right > 0)].all()


# one fit scene, ball.toml (a suite's head; its axes follow)
TINY_SUITE = """\
[suite]
name = "tiny"

[[scenes]]
name = "ball"
file = "ball.toml"
role = "fit"

"""


def test_runner_on_a_tiny_suite(tmp_path, monkeypatch):
    """The whole runner: 1 scene (64x64 mirror sphere), the defaults and taps = 1 (plus the
    auto point when the renderer has render.quality); one reference, rendered once and reused
    by every point and by a second run; frontier.json's structure; frontier.png."""
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    ibl = ibl_bin()
    need(PISA)
    from pytools import reference
    suite = write_suite(tmp_path / "suite", TINY_SUITE + TAPS_AXIS + """
[[axes]]
key = "captures.capture_resolution"
values = ["rule/4", "rule"]
default = "rule"

[auto]
budgets = [0.05]
""", MIRROR_SCENE.format(w=64, probe=PISA, extra=""), scene="ball.toml")
    calls = []
    real = reference.render_mitsuba

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)
    monkeypatch.setattr(reference, "render_mitsuba", counting)
    out = tmp_path / "out"
    res = fr.run(suite, out, ibl, spp=8, frames=2, log=None)
    assert len(calls) == 1
    j = json.loads((out / "frontier.json").read_text())
    for k in ("suite", "ibl", "adapter", "spp", "metric", "masks", "seconds", "points",
              "skipped", "budgets"):
        assert k in j, k
    assert j["spp"] == 8 and j["frames"] == 2 and j["adapter"]["name"]
    # the reference's own noise, from its two half-sample renders
    nz = j["references"]["ball"]["noise"]
    assert 0 < nz["objects"] < 0.5 and set(nz["per_object"]) == {"ball", "speck"}
    names = [p["point"] for p in j["points"]]
    assert names[:3] == ["defaults", "taps=1", "capture_resolution=rule/4"]
    skipped = [s["point"] for s in j["skipped"]]
    assert ("auto@5%" in names) != ("auto@5%" in skipped)
    refs = {p["reference"]["key"] for p in j["points"]}
    assert len(refs) == 1 and len(list((out / "refs").glob("*.exr"))) == 1
    assert [p["reference"]["cached"] for p in j["points"]] == [False] + [True] * (len(names) - 1)
    by = {p["point"]: p for p in j["points"]}
    d, t1, c4 = by["defaults"], by["taps=1"], by["capture_resolution=rule/4"]
    for p in j["points"]:
        assert p["frame_ms"] > 0 and p["passes"] and all(v >= 0 for v in p["passes"].values())
        e = p["errors"]
        assert e["objects"]["pixels"] + e["background"]["pixels"] == 64 * 64
        assert set(e["per_object"]) == {"ball", "speck"}
        assert 0 <= e["objects"]["median_rel"] < 1
        assert e["flip_mean"] is None or 0 < e["flip_mean"] < 1
        assert isinstance(p["pareto"], bool)
        assert p["reference"]["noise_median_rel"] == nz["objects"]
    assert d["settings"]["settings"]["reflection_taps"] == 4
    assert t1["settings"]["settings"]["reflection_taps"] == 1
    rule = d["settings"]["captures"][0]["resolution"]
    # the grid is of settings fixed by hand (the renderer's default is auto)
    assert c4["applied"] == {"render.quality": "manual", "objects[0].capture_resolution": max(16, rule // 4)}
    assert d["quality"]["mode"] == "manual" and t1["quality"]["mode"] == "manual"
    assert c4["settings"]["captures"][0]["resolution"] == max(16, rule // 4)
    assert any(p["pareto"] for p in j["points"])
    if "auto@5%" in names:
        assert "quality" in by["auto@5%"] and j["auto"][0]["budget"] == 0.05
    for chart in ("frontier.png", "frontier_edges.png", "frontier_seen.png"):
        png = (out / chart).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000, chart
    assert res["points"][0]["errors"] == d["errors"]

    # a second run into the same folder renders no reference
    res2 = fr.run(suite, out, ibl, spp=8, frames=2, log=None)
    assert len(calls) == 1
    assert all(p["reference"]["cached"] for p in res2["points"])


def test_cached_reference_keeps_a_coverage_channel_per_object(tmp_path, monkeypatch):
    """cached_reference_objects: a cache file of an older pytools (mask and mirror channels
    only) is read without re-rendering and gets one coverage channel per [[objects]] entry;
    a glTF entry's parts count as one object."""
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    need(PISA), need(BOX)
    from pytools import experiments, reference
    from pytools import io as pio
    from pytools.scene import load_scene
    sp = tmp_path / "mixed.toml"
    sp.write_text(MIXED_SCENE.format(probe=PISA, box=BOX))
    data = fr.absolute_paths(tomllib.loads(sp.read_text()), sp.parent)
    text = fr.toml_text(fr.reference_data(data))
    probe, files = fr.scene_files(data)
    var = reference.choose_variant(None)
    key = experiments.reference_key(text, probe, 4, 8, var, files)
    refs = tmp_path / "refs"
    refs.mkdir()
    img = np.full((48, 64, 3), 0.5, np.float32)
    old = np.zeros((48, 64), np.float32)
    pio.write_exr(refs / f"{key}.exr", img, extra={"mask": old, "mirror": old})
    (refs / f"{key}.json").write_text(json.dumps({"key": key, "seconds": 1.0}))

    def boom(*a, **k):
        raise AssertionError("the reference should come from the cache")
    monkeypatch.setattr(reference, "render_mitsuba", boom)
    got, mask, per, info, noise = experiments.cached_reference_objects(
        text, probe, refs, 4, 8, var, log=None, files=files)
    assert info["cached"] and np.array_equal(got, img) and len(per) == 4 and noise is None
    want_mask, want_per = experiments.coverage(load_scene(sp))
    assert len(load_scene(sp).objects) >= 4
    assert np.array_equal(mask, want_mask) and all(np.array_equal(a, b) for a, b in zip(per, want_per))
    assert all(c.sum() > 0 for c in per)                     # every object is on screen
    assert np.allclose(sum(per), mask)                      # each ray hits one object at most
    _, ch = pio.read_exr(refs / f"{key}.exr", extra_channels=True)
    assert {"mask", "obj0", "obj1", "obj2", "obj3"} <= set(ch)
    # the mirror-named wrapper of experiment-accuracy still works on such a scene
    with pytest.raises(ToolError, match="no object named 'mirror'"):
        experiments.cached_reference(text, probe, refs, 4, 8, var, log=None)


def test_mitsuba_halves_average_to_the_image_and_measure_its_noise(tmp_path):
    """render_mitsuba(halves=[]): the two half-sample images average (sample-weighted) to the
    image; |A - B| / 2 falls as 1/sqrt(spp) like the image's own error."""
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    need(PISA)
    from pytools.experiments import lum
    from pytools.reference import render_mitsuba
    from pytools.scene import load_scene
    sp = tmp_path / "d.toml"
    sp.write_text(MIRROR_SCENE.format(w=24, probe=PISA, extra="").replace(
        'reflectivity = 1.0', 'reflectivity = 0.0\ndiffuse = [0.8, 0.8, 0.8]').replace(
        'diffuse = [0.0, 0.0, 0.0]\n', ''))
    sc = load_scene(sp)
    noise = {}
    for spp in (16, 256):
        h = []
        img, _ = render_mitsuba(sc, spp=spp, progress=False, halves=h)
        assert len(h) == 2 and np.allclose((h[0] + h[1]) / 2, img, rtol=1e-4, atol=1e-6)
        m = lum(img) > 0
        noise[spp] = float(np.median(np.abs(lum(h[0]) - lum(h[1]))[m] / 2 / lum(img)[m]))
    assert 2.5 < noise[16] / noise[256] < 6.5, noise     # 4 expected
    h = []
    render_mitsuba(sc, spp=4, progress=False, halves=h)   # one pass: nothing to split
    assert h == []


def test_an_optional_scene_whose_model_is_absent_is_skipped(tmp_path):
    """A suite scene marked optional (the helmet, read from outside the repository) is skipped
    with its reason where a file it names is absent; a scene not marked so is an error naming
    the file; --points narrows the grid (an unknown name is an error)."""
    ibl = ibl_bin()
    need(PISA)
    absent = tmp_path / "nowhere" / "Model.glb"
    body = """\
[suite]
name = "opt"

[[scenes]]
name = "ball"
file = "ball.toml"
role = "fit"

[[scenes]]
name = "far"
file = "far.toml"
role = "fit"
%s
""" + TAPS_AXIS
    far = MIRROR_SCENE.format(w=32, probe=PISA, extra="") + (
        f'\n[[objects]]\nname = "m"\nshape = "gltf"\npath = "{absent}"\n')
    suite = write_suite(tmp_path / "suite", body % "optional = true",
                        MIRROR_SCENE.format(w=32, probe=PISA, extra=""), scene="ball.toml")
    (suite / "far.toml").write_text(far)
    s = fr.load_suite(suite)
    assert [x.optional for x in s.scenes] == [False, True]
    assert s.scenes[1].missing_files() == [str(absent)]
    res = fr.run(suite, tmp_path / "out", ibl, spp=4, frames=1, log=None, point_names=["defaults"])
    assert {p["scene"] for p in res["points"]} == {"ball"}
    assert [p["point"] for p in res["points"]] == ["defaults"]
    assert any(x["scene"] == "far" and "not found" in x["reason"] for x in res["skipped"])
    with pytest.raises(ToolError, match="no point named"):
        fr.run(suite, tmp_path / "out", ibl, spp=4, frames=1, log=None, point_names=["nope"])
    (suite / "suite.toml").write_text(body % "")
    with pytest.raises(ToolError, match="Model.glb not found"):
        fr.run(suite, tmp_path / "out2", ibl, spp=4, frames=1, log=None)
    (suite / "suite.toml").write_text(body % "optional = 1")
    with pytest.raises(ToolError, match="optional must be true or false"):
        fr.load_suite(suite)


def test_the_runner_measures_alike_in_process_and_through_the_cli(tmp_path, monkeypatch):
    """The runner's renders go through the `ibl` module (one load serves a point's render and
    its benchmark) or, with PYTOOLS_VIA=cli, through `ibl render` + `ibl bench`: the same
    frames, so the same errors, point for point."""
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    from pytools import ibl_cli
    ibl = ibl_bin()
    need(PISA)
    suite = write_suite(tmp_path / "suite", TINY_SUITE + TAPS_AXIS, MIRROR_SCENE.format(w=48, probe=PISA, extra=""), scene="ball.toml")
    errors = {}
    for via in ("module", "cli"):
        monkeypatch.setenv("PYTOOLS_VIA", via)
        assert (ibl_cli.module(ibl) is None) == (via == "cli")
        res = fr.run(suite, tmp_path / via, ibl, spp=8, frames=2, log=None)
        errors[via] = {p["point"]: p["errors"] for p in res["points"]}
        for name in errors[via]:
            assert (tmp_path / via / "runs" / "ball" / fr.runner._slug(name) / "bench.json").is_file()
    assert len(errors["module"]) >= 2 and errors["module"] == errors["cli"]
