"""pytools.stability_shading (docs/stability.md section 5): the reference puts the highlight where
it is asked to, and a small run through the renderer shows Gouraud and flat shading losing the
highlight on a coarse sphere while the exact ray-cast sphere keeps it."""
import numpy as np

from pytools import stability_shading as ss
from test_renderer import ibl_bin


def test_the_light_puts_the_reference_highlight_on_the_chosen_normal():
    for lighting in ("phong", "blinn-phong"):
        n_h = ss.highlight_normal(*ss.PLACEMENTS[0])
        ref, facing = ss.reference(96, lighting, 256.0, ss.light_for(n_h))
        _, n, _ = ss.sphere_hits(96)
        lum = np.where(facing > 0, ref @ ss.LUMA, -1)
        i = np.unravel_index(np.argmax(lum), lum.shape)
        # within about a pixel (the sphere is ~78 px across: 1 px is ~1.5 deg near the centre)
        assert np.degrees(np.arccos(np.clip(n[i] @ n_h, -1, 1))) < 2.0
        # the peak is at most diffuse (n.l) + the whole specular (r.v = 1) + ambient, and pixel
        # centres sample it to within 2 % at shininess 256 (measured 0.8 %)
        l = ss.light_for(n_h) - n_h
        exact_peak = ss.AMBIENT + ss.DIFFUSE * (n_h @ l) / np.linalg.norm(l) + ss.SPECULAR
        assert exact_peak * 0.98 < lum.max() <= exact_peak + 1e-9


def test_gouraud_and_flat_lose_the_highlight_on_a_coarse_sphere(tmp_path):
    """64 x 64, one placement, shininess 32, Phong lighting, 8 and 64 segments. Measured: Gouraud
    peak error 52 % at 8 segments (all of the specular lost) and 1.0 % at 64; exact sphere 0.00 %;
    median error at 8 segments flat 23 %, Gouraud 17 %, Phong on the mesh 4.4 %, exact 0.00 %;
    port against the exact render: max relative 7e-4 (terminator pixels), median 3e-6."""
    res = ss.run(ibl_bin(), tmp_path, segments=(8, 64), shininesses=(32.0,), lightings=("phong",),
                 placements=ss.PLACEMENTS[:1], size=64, log=lambda *a: None)
    r = {(x["mode"], x["segments"]): x for x in res["rows"]}
    assert r[("gouraud", 8)]["peak_error"] > 0.35
    assert r[("gouraud", 64)]["peak_error"] < r[("gouraud", 8)]["peak_error"] / 5
    assert r[("gouraud", 8)]["peak_ratio"] < 1           # lost, not overshot
    assert r[("gouraud", 8)]["position_error_px"] > 3
    assert r[("phong_exact", 8)]["peak_error"] < 0.02
    assert r[("phong_exact", 8)]["position_error_px"] < 1
    assert r[("phong_mesh", 8)]["peak_error"] < 0.02
    for seg in (8, 64):
        flat = r[("flat", seg)]["median_error"]
        assert all(flat > r[(m, seg)]["median_error"] for m in ("gouraud", "phong_mesh", "phong_exact"))
    assert r[("flat", 8)]["median_error"] > 0.1
    assert r[("phong_exact", 8)]["median_error"] < 1e-3
    pv = res["port_validation"]
    assert pv["max_median_rel"] < 1e-4 and pv["max_rel"] < 3e-3 and pv["max_abs_over_peak"] < 1e-3
    assert (tmp_path / "shading.json").is_file()
    assert (tmp_path / "shading.png").stat().st_size > 10_000
