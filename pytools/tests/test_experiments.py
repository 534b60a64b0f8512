"""The live-capture check (README.md, "Measured"; `experiment-captures` in docs/pytools.md): with
a live cube capture, a mirror sphere beside a diffuse sphere on a diffuse ground agrees far better
with a Mitsuba 3 path-traced reference than with the static probe alone (median relative luminance
error over the mirror's pixels)."""
from conftest import asset
from pytools.experiments import captures
from test_renderer import ibl_bin


def test_dynamic_capture_beats_static_probe_against_mitsuba(tmp_path):
    res = captures(ibl_bin(), asset("pisa.hdr"), tmp_path, width=128, height=96, spp=32,
                   capture_resolution=128, log=None)
    print(res)
    dyn, sta = res["dynamic_capture"], res["static_probe"]
    assert res["mirror_pixels"] > 500
    # where the mirror reflects the ground or the other sphere, the capture must be far closer
    dl, sl = dyn["reflecting_local_scene"]["median_rel"], sta["reflecting_local_scene"]["median_rel"]
    assert dyn["reflecting_local_scene"]["pixels"] > 150
    assert dl < 0.6 * sl, f"local reflections: dynamic {dl:.3f} vs static {sl:.3f}"
    # and over the whole mirror it is no worse than the static probe
    assert dyn["median_rel"] <= sta["median_rel"] * 1.05


def test_accuracy_sets_go_where_they_belong(tmp_path):
    """--set: render.* into a new [render] table, probe.* into [probe], objects.* into every
    sphere (not the plane), mirror.* into the mirror only; a key already there is replaced;
    renderer-only keys stay out of the reference scene and its cache key, reference keys
    (probe.intensity) go into both."""
    import tomllib

    import pytest
    from pytools.experiments import accuracy_scene_text, parse_sets, reference_key
    from pytools.io import ToolError
    probe = asset("pisa.hdr")
    sets = parse_sets(["render.msaa=4", "probe.cube_size=256", "objects.segments=256",
                       "mirror.exact=true", "objects.radius=0.45"])
    d = tomllib.loads(accuracy_scene_text("dynamic", probe, sets))
    assert d["render"] == {"msaa": 4} and d["probe"]["cube_size"] == 256
    mirror, chalk, ground = d["objects"]
    assert mirror["segments"] == chalk["segments"] == 256 and "segments" not in ground
    assert mirror["exact"] is True and "exact" not in chalk
    assert mirror["radius"] == chalk["radius"] == 0.45
    plain = accuracy_scene_text("dynamic", probe)
    for k in ("segments", "rings", "capture", "cube_size", "[render]"):
        assert k not in plain, k
    ref_text = accuracy_scene_text("dynamic", probe, sets, reference=True)
    r = tomllib.loads(ref_text)
    assert "render" not in r and "cube_size" not in r["probe"]
    assert r["objects"][0]["radius"] == 0.45 and "exact" not in r["objects"][0]
    k0 = reference_key(accuracy_scene_text("mirror", probe, reference=True), probe, 256, 8, "v")
    k1 = reference_key(accuracy_scene_text("mirror", probe, parse_sets(["render.msaa=8"]),
                                           reference=True), probe, 256, 8, "v")
    k2 = reference_key(accuracy_scene_text("mirror", probe, parse_sets(["probe.intensity=2"]),
                                           reference=True), probe, 256, 8, "v")
    assert k0 == k1 != k2
    assert k0 != reference_key(accuracy_scene_text("mirror", probe, reference=True), probe, 64,
                               8, "v")
    for bad in ("msaa=4", "camera.fov_y_deg=20", "render.msaa", "render.msaa=[1,"):
        with pytest.raises(ToolError):
            parse_sets([bad])


def test_accuracy_mirror_scene_and_reference_cache(tmp_path, monkeypatch):
    """End to end on the mirror scene (32 spp): accuracy.json with every region, the
    reference cached, and a second run with a renderer-only key renders no new reference."""
    import json

    import pytest
    pytest.importorskip("mitsuba", reason="mitsuba is not installed")
    from pytools import experiments, reference
    res = experiments.accuracy(ibl_bin(), tmp_path, spp=32, scenes=("mirror",),
                               probes={"mirror": asset("pisa.hdr")}, log=None)
    sc = res["scenes"]["mirror"]
    reg = sc["regions"]
    assert set(reg) == {"object", "interior", "background"}
    assert reg["object"]["pixels"] > reg["interior"]["pixels"] > 25_000
    assert reg["object"]["pixels"] + reg["background"]["pixels"] == 256 * 256
    # the bare probe: the renderer's background against Mitsuba's (the 8x aligned hand-off)
    assert reg["background"]["median_rel"] < 0.01, reg
    assert reg["object"]["median_rel"] < 0.05, reg
    assert json.loads((tmp_path / "accuracy.json").read_text())["spp"] == 32
    assert not sc["reference_info"]["cached"]

    def boom(*a, **k):
        raise AssertionError("the reference should come from the cache")
    monkeypatch.setattr(reference, "render_mitsuba", boom)
    res2 = experiments.accuracy(ibl_bin(), tmp_path, sets=["probe.cube_size=128"], spp=32,
                                scenes=("mirror",), probes={"mirror": asset("pisa.hdr")},
                                log=None)
    assert res2["scenes"]["mirror"]["reference_info"]["cached"]
    assert res2["scenes"]["mirror"]["reference"] == sc["reference"]
