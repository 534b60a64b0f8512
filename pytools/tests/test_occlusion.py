"""Baked ambient occlusion against Mitsuba 3 (docs/occlusion.md): the white version of
assets/occlusion.toml (white probe, albedo 1, no lights), whose frame is the cosine-weighted
visibility, against its committed one-bounce reference (4096 spp, 160x120)."""
import json
import subprocess
import tomllib

import numpy as np

from pytools import io as pio
from pytools import occlusion as O
from test_renderer import REPO, ibl_bin

SCENE = REPO / "assets" / "occlusion.toml"
REF = REPO / "assets" / "references" / "occlusion"


def render(scene, out):
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out)],
                       capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, f"ibl render failed:\n{r.stdout}\n{r.stderr}"
    return pio.read_image(out / "frame.exr")


def test_white_scene_is_the_committed_one():
    # the reference was made from this transformation: regenerate it if the scene changes
    white = O.white_scene(tomllib.loads(SCENE.read_text()), SCENE.parent)
    white["camera"] = dict(white["camera"], width=160, height=120)
    assert white == tomllib.loads((REF / "white.toml").read_text())
    assert all(m["diffuse"] == [1.0, 1.0, 1.0] and "reflectivity" not in m for m in white["materials"])
    assert white["probe"] == {"color": [1.0, 1.0, 1.0]} and "lights" not in white


def test_baked_occlusion_matches_mitsuba(tmp_path):
    ref, mask = O.read_reference(REF / "reference.exr")
    baked = O.occlusion_error(render(REF / "white.toml", tmp_path / "baked"), ref, mask)
    # the issue's bound: median |error| <= 0.03 over the ground's and the spheres' pixels
    assert baked["median_abs"] <= 0.03, baked
    # live occlusion (analytic spheres and planes, no bake) meets the same bound
    live = tmp_path / "live.toml"
    live.write_text((REF / "white.toml").read_text().replace('occlusion = "baked"', 'occlusion = "live"'))
    analytic = O.occlusion_error(render(live, tmp_path / "live"), ref, mask)
    assert analytic["median_abs"] <= 0.03, analytic
    # without occlusion every object pixel is 1: the test sees the difference
    none = tmp_path / "none.toml"
    none.write_text((REF / "white.toml").read_text().replace('occlusion = "baked"', 'occlusion = "none"'))
    unoccluded = O.occlusion_error(render(none, tmp_path / "none"), ref, mask)
    assert unoccluded["median_abs"] > 4 * baked["median_abs"] + 0.02, (unoccluded, baked)


def test_occlusion_error_names_a_size_mismatch():
    ref = np.zeros((4, 6, 3))
    try:
        O.occlusion_error(np.zeros((4, 5, 3)), ref, np.ones((4, 6), bool))
    except pio.ToolError as exc:
        assert "5x4" in str(exc) and "6x4" in str(exc)
    else:
        raise AssertionError("a size mismatch must fail")


FULL_REF = REF / "path-traced.exr"


def object_errors(frame, ref_path, names):
    """Each object's median relative luminance error over its fully covered pixels (the
    frontier's metric) against a reference EXR with 'objK' coverage channels."""
    ref, ch = pio.read_exr(ref_path, extra_channels=True)
    Y = np.asarray(frame, np.float64)[..., :3] @ O.LUMA
    Yref = np.asarray(ref, np.float64)[..., :3] @ O.LUMA
    rel = np.abs(Y - Yref) / np.maximum(Yref, 1e-3)
    return {n: float(np.median(rel[ch[f"obj{k}"] > 0.999])) for k, n in enumerate(names)}


def speckle_p90(frame, ref_path, k):
    """The 90th percentile, over object k's covered pixels, of |Y − median₃ₓ₃(Y)| / median."""
    _, ch = pio.read_exr(ref_path, extra_channels=True)
    Y = np.asarray(frame, np.float64)[..., :3] @ O.LUMA
    p = np.pad(Y, 1, mode="edge")
    med = np.median(np.stack([p[i:i + Y.shape[0], j:j + Y.shape[1]] for i in range(3) for j in range(3)]), axis=0)
    dev = np.abs(Y - med) / np.maximum(med, 1e-3)
    return float(np.percentile(dev[ch[f"obj{k}"] > 0.999], 90))


def test_the_defaults_meet_the_full_scene_bounds(tmp_path):
    # assets/occlusion.toml at the renderer's defaults (no [render] keys: `occlusion = "auto"`
    # bakes the occlusion and the local light, 256 rays a point) against Mitsuba 3 path tracing
    # of the same scene (1024 spp, max depth 8; committed from `pytools occlusion-accuracy`): the
    # issue's bounds, ground <= 5 %, chalk sphere <= 3 %
    data = O.absolute_scene(SCENE)
    names = [o["name"] for o in data["objects"]]
    assert "render" not in data
    out = O.render_mode(ibl_bin(), data, "auto", tmp_path)
    rule = json.loads((out / "frame.json").read_text())["occlusion_rule"]
    assert rule.startswith("auto: static") and "local light" in rule, rule
    frame = pio.read_image(out / "frame.exr")
    err = object_errors(frame, FULL_REF, names)
    assert err["ground"] <= 0.05 and err["chalk"] <= 0.03, err
    # and the bake's noise does not show as blotches on the ground: the 90th percentile of each
    # ground pixel's deviation from its 3 x 3 median is under 0.6 % (0.36 % with the ray cones
    # of src/bake/local_light.rs; 0.98 % when the rays off the mirror saw single texels)
    assert speckle_p90(frame, FULL_REF, names.index("ground")) < 0.006
    # the occlusion bake alone (no local light) misses both: the test sees the difference
    alone = dict(data, render={"local_light": False})
    (tmp_path / "ao").mkdir()
    err_alone = object_errors(pio.read_image(O.render_mode(ibl_bin(), alone, "baked", tmp_path / "ao")
                                             / "frame.exr"), FULL_REF, names)
    assert err_alone["ground"] > 0.05 and err_alone["chalk"] > 0.03, err_alone
