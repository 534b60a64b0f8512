"""pytools.stability: the probes it builds are what they say, and the `sun` section measures
the SH ringing and its mitigation (a small run through the renderer)."""
import numpy as np

from pytools import stability
from test_renderer import ibl_bin


def test_latlong_texels_cover_the_sphere():
    d, omega = stability.latlong_texels(64, 32)
    assert abs(omega.sum() - 4 * np.pi) < 1e-9
    assert np.allclose(np.linalg.norm(d, axis=-1), 1)
    # docs/conventions.md: the image centre faces +Z
    assert d[16, 32] @ np.array([0, 0, 1.0]) > 0.99


def test_the_sun_holds_the_share_it_is_given():
    img, (sd, sp) = stability.sun_probe(0.75, 512, 256)
    _, omega = stability.latlong_texels(512, 256)
    power = (img @ stability.LUMA) * omega
    sun = np.isclose(img[..., 0], img.max())
    assert abs(power[sun].sum() / power.sum() - 0.75) < 1e-9
    assert len(sd) == sun.sum() and np.all(sd @ stability.SUN_DIR > np.cos(np.radians(0.9)))


def test_the_sun_section_shows_the_ringing_and_its_mitigation(tmp_path):
    res = stability.sun(ibl_bin(), tmp_path, shares=(0.75,), size=48, log=lambda *a: None)
    row = res["rows"][0]
    assert row["sh"]["dark_median"] > 0.2                # order-2 SH alone rings
    assert row["sun_extracted"]["dark_median"] <= 0.10   # the bounds
    assert row["sun_extracted"]["lit_median"] <= 0.03
    assert row["sun_extracted"]["finite"] and row["sun_extracted"]["min_pixel"] >= 0
    assert (tmp_path / "sun.png").stat().st_size > 10_000
