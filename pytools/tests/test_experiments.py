"""Issue 4's correctness check: with a live cube capture, a mirror sphere beside a diffuse sphere
on a diffuse ground agrees far better with a Mitsuba 3 path-traced reference than with the
static probe alone (median relative luminance error over the mirror's pixels)."""
from conftest import asset
from pytools.experiments import captures
from test_renderer import ibl_bin


def test_dynamic_capture_beats_static_probe_against_mitsuba(tmp_path):
    res = captures(ibl_bin(), asset("latlong/pisa.hdr"), tmp_path, width=128, height=96, spp=32,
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
