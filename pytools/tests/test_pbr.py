"""`pbr` materials (docs/pbr.md): spheres against the exact integral of glTF's BRDF over every
probe texel (pytools.pbr, the full BRDF per pixel, not the split sum), and the numpy BRDF twin
against closed forms."""
import math

import numpy as np
import pytest

from pytools import brdf
from pytools import glossy as G
from pytools import pbr
from test_renderer import REPO, ibl_bin


@pytest.fixture(scope="module")
def interior(tmp_path_factory):
    return G.reduce_latlong(REPO / G.HELD_OUT[0], tmp_path_factory.mktemp("probe") / "probe.exr")


@pytest.mark.parametrize("kind,roughness,samples,bound", [
    ("metal", 0.25, 0, 0.02),        # the split sum: 1.9 % here (2.5 % with Lagarde's lean)
    ("metal", 0.5, 128, 0.02),       # the sampled estimator: 1.4 % here (the split sum: 4.2 %)
    ("metal", 1.0, 0, 0.02),         # the split sum, Smith's G₁ kernel: 1.2 % (n·l's: 4.1 %)
    ("dielectric", 0.5, 0, 0.02),    # diffuse through the SH: 1.1 %
])
def test_spheres_match_the_exact_integral(tmp_path, interior, kind, roughness, samples, bound):
    r = pbr.compare(ibl_bin(), interior, kind, roughness, tmp_path, size=128,
                    render_keys=f"specular_samples = {samples}")
    assert r["non_finite"] == 0
    assert r["median"] <= bound, r


def test_the_sampled_estimator_beats_the_split_sum_on_mid_rough_metal(tmp_path, interior):
    """At r = 0.5 the view's stretched lobe is what one prefiltered lookup cannot follow
    (docs/pbr.md, "What one lookup cannot do"); at r = 1 the split sum is the closer one."""
    split = pbr.compare(ibl_bin(), interior, "metal", 0.5, tmp_path / "a", size=96)
    sampled = pbr.compare(ibl_bin(), interior, "metal", 0.5, tmp_path / "b", size=96,
                          render_keys="specular_samples = 128")
    assert sampled["median"] < 0.75 * split["median"], (split, sampled)


def test_the_brdf_twin_integrates_as_the_closed_forms_say():
    # a near-mirror white metal reflects everything facing the viewer (E_ss → 1)
    assert abs(brdf.single_scatter_albedo([0.99], 0.05)[0] - 1.0) < 0.01
    # GGX D is normalised: ∫ D(h) (n·h) dh = 1, by a midpoint rule over θ_h
    for a in (0.1, 0.5, 1.0):
        t = (np.arange(20000) + 0.5) / 20000 * math.pi / 2
        d = brdf.ggx_d(np.cos(t), a) * np.cos(t) * np.sin(t) * 2 * math.pi * (math.pi / 2 / 20000)
        assert abs(d.sum() - 1.0) < 1e-3, a
    # the three weights at normal incidence with l = v: Fresnel weight 0, the diffuse 1/π
    w1, w2, w3 = brdf.weights(np.array([1.0]), 1.0, np.array([1.0]), 0.5)
    assert w2[0] == 0.0 and abs(w3[0] - 1 / math.pi) < 1e-12 and w1[0] > 0
