"""Spherical harmonics: the basis of docs/conventions.md, analytic projections, and the order-2
irradiance error against the brute-force convolution (the table in docs/pytools.md)."""
import json
import math

import numpy as np
import pytest
from conftest import asset, run_cli
from pytools.prefilter import irradiance_bruteforce, sh_irradiance_error
from pytools.probe import Probe, load_probe

from pytools import layouts as L
from pytools import sh as shm

RNG = np.random.default_rng(3)
DIRS = L.normalize(RNG.normal(size=(500, 3)))


def fine_grid(w=512, h=256):
    lay = L.LatLong(w, h)
    d, _ = lay.texel_dirs()
    return d.reshape(-1, 3), lay.solid_angles().reshape(-1)


def test_basis_matches_the_conventions_table():
    x, y, z = DIRS.T
    ref = np.stack([np.full_like(x, 0.282095), 0.488603 * y, 0.488603 * z, 0.488603 * x,
                    1.092548 * x * y, 1.092548 * y * z, 0.315392 * (3 * z * z - 1),
                    1.092548 * x * z, 0.546274 * (x * x - y * y)], axis=-1)
    assert np.abs(shm.sh_basis(2, DIRS) - ref).max() < 2e-6


def test_basis_is_orthonormal_to_order_8():
    d, om = fine_grid(256, 128)
    Y = shm.sh_basis(8, d)
    G = (Y * om[:, None]).T @ Y
    assert np.abs(G - np.eye(81)).max() < 1e-3


def test_clamped_cosine_projects_to_the_closed_form():
    """max(0, n0·d) has coefficients Â_l Y_lm(n0) (Â_0 = π, Â_1 = 2π/3, Â_2 = π/4, Â_3 = 0,
    Â_4 = −π/24, …)."""
    assert np.allclose([shm.clamped_cosine_band(l) for l in range(7)],
                       [math.pi, 2 * math.pi / 3, math.pi / 4, 0, -math.pi / 24, 0,
                        math.pi / 64])
    d, om = fine_grid(1024, 512)
    n0 = L.normalize(np.array([0.3, -0.5, 0.8]))
    f = np.maximum(d @ n0, 0)[:, None].repeat(3, axis=1)
    c = shm.project_texels(d, om, f, 6)[:, 0]
    a = np.array([shm.clamped_cosine_band(l) for l in range(7)])[shm.band_of_index(6)]
    assert np.abs(c - a * shm.sh_basis(6, n0)).max() < 2e-4


def test_constant_environment_gives_pi_L():
    L0 = np.array([0.7, 1.3, 2.0])
    p = Probe(np.ones((64, 128, 3), np.float32) * L0, "latlong")
    c = shm.project_probe(p, 2)
    assert np.allclose(c[0], L0 * math.sqrt(4 * math.pi), rtol=1e-6)
    # higher bands vanish up to the texel-centre quadrature of a 128x64 grid
    assert (np.abs(c[1:]) / c[0]).max() < 5e-4
    assert np.allclose(shm.irradiance_from_sh(c, DIRS), math.pi * L0, rtol=1e-3)
    # brute force: every texel as a point with its exact solid angle; the only error is the
    # clamped cosine's kink inside the horizon texels (2e-4 at 128x64, 1e-5 at 512x256)
    assert np.allclose(irradiance_bruteforce(p, DIRS), math.pi * L0, rtol=3e-4)
    cube = L.GpuCube(16)
    pc = Probe(np.ones((96, 16, 3), np.float32) * L0, cube)
    assert np.allclose(irradiance_bruteforce(pc, DIRS), math.pi * L0, rtol=2e-3)


def test_windows_and_auto_keep_irradiance_non_negative():
    assert np.allclose(shm.window_weights("hann", 2, 3.0), [1, 0.75, 0.25])
    assert np.allclose(shm.window_weights("lanczos", 2, 3.0)[0], 1)
    # a single bright texel: its order-4 SH irradiance rings negative
    img = np.zeros((32, 64, 3), np.float32)
    img[8, 20] = 1000.0
    c = shm.project_probe(Probe(img, "latlong"), 4)
    assert shm.min_irradiance(c) < 0
    kind, width, w = shm.auto_window(c)
    assert kind == "hann" and width is not None
    assert shm.min_irradiance(c, w) >= 0
    # weakest: a slightly wider (weaker) window goes negative again
    assert shm.min_irradiance(c, shm.window_weights("hann", 4, width * 1.01)) < 0
    # and a probe that is already non-negative gets no window
    assert shm.auto_window(shm.project_probe(Probe(img + 1, "latlong"), 2))[0] == "none"


# The table in docs/pytools.md: MSE of E/π per channel over a 256x128 lat-long grid, order 2.
TABLE = {"grace": 1.69e-4, "pisa": 2.51e-5, "wells": 3.68e-5}


@pytest.mark.parametrize("name", sorted(TABLE))
def test_sh_order2_irradiance_error_matches_the_documented_table(name):
    r = sh_irradiance_error(load_probe(asset(f"{name}.hdr")), 2, "none", (256, 128))
    assert abs(r["mse_mean"] / TABLE[name] - 1) < 0.02, r
    # and order 2 is a good irradiance approximation: relative MSE < 0.5 %
    assert r["relative_mse"] < 5e-3


def test_sh_cli_writes_the_documented_json(tmp_path):
    src = asset("pisa.hdr")
    r = run_cli("sh", src, "--sh-order", "3", "--out", tmp_path / "sh.json")
    assert r.returncode == 0, r.stderr
    j = json.loads((tmp_path / "sh.json").read_text())
    assert j["order"] == 3 and j["basis"] == "real-orthonormal"
    assert np.asarray(j["coefficients"]).shape == (16, 3)
    assert np.allclose(shm.read_sh_json(tmp_path / "sh.json"),
                       shm.project_probe(load_probe(src), 3))
