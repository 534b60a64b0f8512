"""pytools.stability_layouts (docs/stability.md §2): the mirror ball's singular direction +Z
shows in a round trip through the layout, the cube control does not, and the renderer's mirror
sphere shows it at its centre (small sizes: seconds)."""
import numpy as np

from conftest import asset
from pytools import stability_layouts as sl
from pytools.layouts import Sphere
from pytools.probe import load_probe
from test_renderer import ibl_bin


def test_direction_sets_are_where_they_say():
    d = sl.ring_dirs(2.0, 5.0, 500)
    assert np.allclose(np.linalg.norm(d, axis=-1), 1)
    a = sl.angle_deg(d)
    assert a.min() >= 2.0 - 1e-9 and a.max() <= 5.0 + 1e-9
    # uniform in solid angle: half of the directions below the cap's median angle
    half = np.degrees(np.arccos((np.cos(np.radians(2)) + np.cos(np.radians(5))) / 2))
    assert abs((a < half).mean() - 0.5) < 0.01
    # the singular direction of the disc layouts is +Z: it maps onto the rim
    lay = Sphere(64, 64)
    x, y, _ = lay.dir_to_pixel(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]))
    assert np.allclose([x[1], y[1]], [32, 32]) and np.isclose(np.hypot(x[0] - 32, y[0] - 32), 32)


def test_the_mirror_ball_fails_near_its_singular_direction_and_the_cube_does_not():
    truth = load_probe(asset("pisa.hdr"))
    res = sl.measure(truth, sizes=(128,), yaws=(0, 90, 180, 270), n_dirs=20_000, per_bin=300,
                     per_cap=2000, log=lambda *a: None)
    s = res["roundtrip"]["sphere"]["128"]["renderer"]["summary"]
    c = res["roundtrip"]["cube"]["128"]["renderer"]["summary"]
    near, anti = s["within_5deg"]["median"], s["antipode_within_5deg"]["median"]
    # the mirror ball: within 5 deg of +Z the error is far above the same content at -Z and
    # above the error elsewhere; away from +Z the round trip is accurate
    assert near > 0.2 and near > 5 * anti and near > 20 * s["beyond_90deg"]["median"]
    assert s["beyond_90deg"]["median"] < 0.03
    # the cube control sees the same content at +Z and -Z and has no singular direction
    assert c["within_5deg"]["median"] < 1.5 * c["antipode_within_5deg"]["median"]
    assert c["within_5deg"]["median"] < near / 3
    # the cause: mirror-ball texels near the rim span many degrees, cube texels do not
    fp = {k: res["footprint"][k]["128"] for k in ("sphere", "cube")}
    ext = {k: max(r.get("extent_max_deg", 0) for r in fp[k] if r["hi_deg"] <= 10) for k in fp}
    assert ext["sphere"] > 10 and ext["cube"] < 5


def test_the_section_writes_its_figure_and_the_render_shows_the_rim(tmp_path):
    probe = asset("pisa.hdr")
    res = sl.run(ibl_bin(), tmp_path, log=lambda *a: None, probe=probe, sizes=(128,),
                 yaws=(0, 180), n_dirs=5000, per_bin=100, per_cap=500, render_px=48,
                 render_map=128)
    zoom = res["render"]["views"]["zoom"]["sphere"]["bins"]
    full = res["render"]["views"]["full"]["sphere"]["bins"]
    near = [b["median"] for b in zoom if b["hi_deg"] <= 5 and b["n"]]
    far = [b["median"] for b in full if b["lo_deg"] >= 45 and b["n"]]
    assert near and far and min(near) > 0.1 and max(far) < 0.03
    assert (tmp_path / "layouts.json").is_file()
    assert (tmp_path / "layouts.png").stat().st_size > 20_000
