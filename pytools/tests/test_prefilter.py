"""Prefiltering: brute-force irradiance, the specular mips and the prefiltered-probe folder."""
import json
import math

import numpy as np
import pytest
from conftest import asset, run_cli, smooth_env
from pytools.probe import Probe, load_probe, resample

from pytools import io as pio
from pytools import layouts as L
from pytools import prefilter as pf
from pytools import sh as shm

RNG = np.random.default_rng(5)
DIRS = L.normalize(RNG.normal(size=(300, 3)))


def test_single_bright_texel_gives_the_cosine_lobe():
    img = np.zeros((32, 64, 3), np.float32)
    img[10, 40] = [100.0, 50.0, 25.0]
    p = Probe(img, "latlong")
    d, _ = p.layout.texel_dirs()
    om = p.layout.solid_angles()[10, 40]
    e = pf.irradiance_bruteforce(p, DIRS)
    lobe = np.maximum(DIRS @ d[10, 40], 0)[:, None] * img[10, 40] * om
    peak = img[10, 40].max() * om   # float32 accumulation: 1e-6 of the peak
    assert np.allclose(e, lobe, rtol=1e-5, atol=1e-6 * peak)
    # through the cube file as well: texel centres of the GPU cube
    cube = pf.irradiance_cube(p, 8)
    cd, _ = L.GpuCube(8).texel_dirs()
    assert np.allclose(cube, np.maximum(cd @ d[10, 40], 0)[..., None] * img[10, 40] * om,
                       rtol=1e-5, atol=1e-6 * peak)


def test_constant_environment_prefilters_to_constants():
    L0 = np.array([0.5, 1.0, 2.0], np.float32)
    p = Probe(np.ones((32, 64, 3), np.float32) * L0, "latlong")
    assert np.allclose(pf.irradiance_cube(p, 8), math.pi * L0, rtol=1e-3)
    mips = pf.CubeMips(resample(p, L.GpuCube(16)))
    assert np.allclose(pf.prefilter_ggx(mips, 0.5, 4, 64), L0, rtol=1e-4)
    assert np.allclose(pf.prefilter_phong(mips, 16, 4, 64), L0, rtol=1e-4)


@pytest.mark.parametrize("kind,param,size,tol", [("phong", 4.0, 8, 0.02), ("phong", 64.0, 12, 0.02),
                                                 ("ggx", 1.0, 8, 0.03), ("ggx", 0.5, 12, 0.03)])
def test_specular_prefilter_matches_brute_force_lobes(kind, param, size, tol):
    """Importance sampling with mip-filtered samples against the exact lobe convolution over
    every source texel (pisa 256x128): mean relative error below tol."""
    p = load_probe(asset("pisa.hdr"))
    mips = pf.CubeMips(resample(p, L.GpuCube(64)))
    d, _ = L.GpuCube(size).texel_dirs()
    d = d.reshape(-1, 3)
    ns = 512
    if kind == "phong":
        got = pf.prefilter_phong(mips, param, size, ns).reshape(-1, 3)
        ref = pf.phong_lobe_bruteforce(p, param, d)
    else:
        got = pf.prefilter_ggx(mips, param, size, ns).reshape(-1, 3)
        ref = pf.ggx_bruteforce(p, param, d)
    assert np.abs(got - ref).mean() / ref.mean() < tol


def test_prefilter_folder(tmp_path):
    """The documented folder: manifest.json, sh.json, irradiance.exr and the specular mips,
    every cube an N x 6N strip in the GPU face convention."""
    src = L.LatLong(64, 32)
    d, _ = src.texel_dirs()
    img = smooth_env(d).astype(np.float32)
    img[12, 16] = 400.0  # a small sun, so that the SH rings
    pio.write_hdr(tmp_path / "p.hdr", img)
    out = tmp_path / "pf"
    r = run_cli("prefilter", tmp_path / "p.hdr", "--out", out, "--irradiance-size", "8",
                "--spec-size", "16", "--spec-levels", "3", "--samples", "32", "--window",
                "auto", "--sh-order", "3")
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "manifest.json").read_text())
    assert m["format"] == "ibl-prefiltered-probe" and m["version"] == 1
    assert m["sh"]["order"] == 3
    assert [x["size"] for x in m["specular_ggx"]["mips"]] == [16, 8, 4]
    # the renderer's glossy cube A: n = (F/4)² (src/ibl/glossy.rs)
    assert [x["shininess"] for x in m["specular_phong"]["mips"]] == [16.0, 4.0, 1.0]
    assert [x["roughness"] for x in m["specular_ggx"]["mips"]] == [0.0, 0.5, 1.0]
    for k in range(3):
        for kind in ("phong", "ggx"):
            e = pio.read_exr(out / f"specular_{kind}_{k}.exr")
            assert e.shape == (6 * (16 >> k), 16 >> k, 3)
    sh = json.loads((out / "sh.json").read_text())
    assert sh["order"] == 3 and len(sh["coefficients"]) == 16
    assert sh["basis"] == "real-orthonormal"
    c = np.asarray(sh["coefficients"])
    w = sh["window"]
    assert w["requested"] == "auto"
    assert shm.min_irradiance(c) >= 0          # windowed coefficients: E >= 0 everywhere
    irr = load_probe(out / "irradiance.exr")    # tagged ibl_layout=cube
    assert irr.name == "cube" and irr.image.shape == (48, 8, 3)
    # the irradiance against a closed form, not the function that wrote it: for L(w) = 1 + w_x/2
    # (RGBE stores it to ~0.4 %), E(n) = pi + (2 pi / 3) (1/2) n_x. Measured: 0.34 % worst texel;
    # a strip with +X and -X swapped is 97 % off.
    lin = (1.0 + 0.5 * d[..., :1]).repeat(3, axis=-1).astype(np.float32)
    pio.write_hdr(tmp_path / "lin.hdr", lin)
    r = run_cli("prefilter", tmp_path / "lin.hdr", "--out", tmp_path / "pf_lin", "--irradiance-size",
                "8", "--spec-size", "4", "--spec-levels", "1", "--samples", "8")
    assert r.returncode == 0, r.stderr
    cd, _ = L.GpuCube(8).texel_dirs()
    want = np.pi + np.pi / 3.0 * cd.reshape(-1, 3)[:, 0]
    got = load_probe(tmp_path / "pf_lin" / "irradiance.exr").image.reshape(-1, 3)
    assert np.abs(got[:, 1] / want - 1).max() < 0.01, np.abs(got[:, 1] / want - 1).max()


def test_irradiance_strip_uses_the_gpu_face_order():
    # light only from +X: the first face of the strip (+X) gets the most, -X (second) none
    src = L.LatLong(64, 32)
    d, _ = src.texel_dirs()
    img = np.where(d[..., :1] > 0.9, 10.0, 0.0).astype(np.float32).repeat(3, axis=-1)
    cube = pf.irradiance_cube(Probe(img, src), 8).reshape(6, 8, 8, 3)
    means = cube[..., 0].mean(axis=(1, 2))
    assert np.argmax(means) == 0 and means[1] == 0
    # the GPU table: face +Y (index 2), u = 1 (right column) is +X, and v = 1 (bottom row) is +Z
    assert cube[2, :, -1, 0].mean() > cube[2, :, 0, 0].mean()


def test_prefilter_timings_are_reported(tmp_path):
    p = Probe(np.ones((16, 32, 3), np.float32), "latlong")
    kw = dict(irradiance_size=8, spec_size=8, spec_levels=2, samples=16, log=lambda *a: None)
    m = pf.run_prefilter(p, tmp_path / "o", device="cpu", **kw)
    assert set(m["timings_s"]) == {"sh", "irradiance", "base_cube", "specular_phong",
                                   "specular_ggx"}
    assert m["device"] == "cpu"
    m = pf.run_prefilter(p, tmp_path / "g", **kw)      # auto: the module is built here
    assert set(m["timings_s"]) == {"sh", "gpu"} and m["device"] == "gpu"


def _lum(a):
    return np.asarray(a, np.float64) @ np.array([0.2126, 0.7152, 0.0722])


def test_the_gpu_prefilter_is_its_numpy_twin(tmp_path):
    """`--device gpu` (the renderer's shaders, src/ibl/ladder.rs) and `--device cpu` (their
    numpy twins) write the same folder: every level of both ladders and the irradiance cube of
    pisa within 1.5 % median and 2 % in the mean, file names, sizes and parameters alike.
    Measured: medians 0.03-0.6 %, means within 0.8 % (the two trilinear lookups differ at the
    cube's edges); a GGX level at r² instead of r is 25 % off in the median, a Phong level at
    twice its shininess 11 %."""
    p = load_probe(asset("pisa.hdr"))
    kw = dict(irradiance_size=8, spec_size=16, spec_levels=3, samples=64, base_size=32,
              log=lambda *a: None)
    g = pf.run_prefilter(p, tmp_path / "gpu", device="gpu", **kw)
    c = pf.run_prefilter(p, tmp_path / "cpu", device="cpu", **kw)
    assert g["device"] == "gpu" and c["device"] == "cpu"
    for kind in ("specular_phong", "specular_ggx"):
        assert g[kind]["mips"] == c[kind]["mips"]
    files = ["irradiance.exr"] + [x["file"] for k in ("specular_phong", "specular_ggx")
                                  for x in g[k]["mips"]]
    for name in files:
        a, b = (_lum(pio.read_exr(tmp_path / d / name)) for d in ("gpu", "cpu"))
        assert a.shape == b.shape, name
        rel = np.abs(a - b) / np.maximum(b, 1e-6)
        assert np.median(rel) < 0.015 and abs(a.mean() / b.mean() - 1) < 0.02, \
            (name, np.median(rel), a.mean() / b.mean())


def test_a_small_base_cube_keeps_the_suns_power_in_the_irradiance(tmp_path):
    """E(n) does not depend on the base cube's size (src/ibl/ladder.rs sums a cube made at the
    probe's own resolution): Rooitou Park's sun is two texels of the 1k probe, and a 16² base
    resampled straight from it put E 26 % high in the sun's direction (measured; now within
    0.5 % of the automatic base's everywhere)."""
    p = load_probe(asset("rooitou_park_1k.hdr"))
    kw = dict(irradiance_size=8, spec_size=8, spec_levels=1, samples=16, lobes=("ggx",),
              device="gpu", log=lambda *a: None)
    pf.run_prefilter(p, tmp_path / "small", base_size=16, **kw)
    pf.run_prefilter(p, tmp_path / "auto", **kw)
    a, b = (_lum(pio.read_exr(tmp_path / d / "irradiance.exr")) for d in ("small", "auto"))
    rel = np.abs(a / np.maximum(b, 1e-9) - 1)
    assert rel.max() < 0.01, rel.max()


def test_the_gpu_prefilter_refuses_what_it_cannot_do(tmp_path):
    p = Probe(np.ones((16, 32, 3), np.float32), "latlong")
    with pytest.raises(pf.ToolError, match="--lod-bias"):
        pf.run_prefilter(p, tmp_path / "o", device="gpu", lod_bias=1.0, log=lambda *a: None)
    for bad in (dict(sample_growth=3), dict(lobes=("blinn",)), dict(samples=0),
                dict(device="tpu"), dict(ggx=[0, 2.0, 1.0], spec_levels=3)):
        with pytest.raises(pf.ToolError):
            pf.run_prefilter(p, tmp_path / "o", log=lambda *a: None, **bad)


def test_the_module_prefilter_rejects_bad_levels_with_one_line():
    import ibl
    img = np.ones((16, 32, 3), np.float32)
    for levels, base in (([("ggx", 2.0, 8, 64)], 16), ([("ggx", 0.5, 8, 0)], 16),
                         ([("blinn", 8.0, 8, 64)], 16), ([("ggx", 0.5, 0, 64)], 16),
                         ([("phong", float("nan"), 8, 64)], 16), ([], 100000)):
        with pytest.raises(ibl.Error) as e:
            ibl.prefilter(img, "latlong", levels, base)
        assert "\n" not in str(e.value) and "prefilter" in str(e.value), str(e.value)
    with pytest.raises(ibl.Error, match="layout"):
        ibl.prefilter(np.ones((16, 16, 3), np.float32), "latlong", [], 16)


def test_the_rough_kernel_is_the_brdfs_lobe_facing_the_view():
    """docs/pbr.md, "The kernel": at GGX_SMITH_FULL (r = 1) the prefilter weighs D(h) by Smith's
    G₁(l), so that facing the view (v = n) the prefiltered radiance is the BRDF's own normalised
    lobe, Σ L D V (n·l) Ω / Σ D V (n·l) Ω, over every texel (pisa). Karis's n·l weight misses it by
    percents here."""
    from pytools import brdf
    p = load_probe(asset("pisa.hdr"))
    d, om, rad = p.texels()
    n = L.normalize(np.random.default_rng(3).normal(size=(24, 3)))
    roughness = pf.SMITH_FULL
    a = roughness ** 2
    w, _, _ = brdf.weights(n @ d.T, np.ones((len(n), 1)), n @ d.T, a)
    w = w * om[None, :]
    lobe = (w @ rad) / w.sum(1)[:, None]
    got = pf.ggx_bruteforce(p, roughness, n)
    assert np.abs(got / lobe - 1).max() < 1e-6
    nl = np.maximum(n @ d.T, 0)
    karis = nl * brdf.ggx_d(np.sqrt(np.clip((1 + n @ d.T) / 2, 0, 1)), a) * om[None, :]
    karis = (karis @ rad) / karis.sum(1)[:, None]
    assert np.median(np.abs(karis / lobe - 1)) > 0.01
