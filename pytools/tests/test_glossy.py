"""Glossy reflections (docs/glossy.md): the renderer's GPU-prefiltered glossy cubes against a
brute-force convolution over every probe texel, under held-out probes and under a small sun
10⁵ times its sky; and against pytools' own prefilter (the CPU twin of the GPU pass)."""
import json
import math

import numpy as np
import pytest

from pytools import glossy as G
from pytools import io as pio
from pytools.layouts import GpuCube, normalize, sample_image
from pytools.prefilter import CubeMips, prefilter_phong, samples_for_level
from pytools.probe import load_probe, resample
from pytools.scene import load_scene
from test_renderer import REPO, ibl_bin


@pytest.mark.parametrize("probe", G.HELD_OUT)
def test_glossy_spheres_match_the_bruteforce_convolution(tmp_path, probe):
    # the bound: median relative luminance error <= 2 % at n = 8 and n = 64
    small = G.reduce_latlong(REPO / probe, tmp_path / "probe.exr")
    for n in (8.0, 64.0):
        r = G.compare(ibl_bin(), small, n, tmp_path, size=96)
        assert r["non_finite"] == 0
        assert r["median"] <= 0.02, f"{probe} n={n}: {r}"
        assert r["p90"] <= 0.08, f"{probe} n={n}: {r}"


@pytest.mark.parametrize("probe", G.HELD_OUT)
def test_a_glossy_sphere_through_its_live_capture_meets_the_same_bound(tmp_path, probe):
    # with its capture (a speck beside it, so that it gets one) at the renderer's face size: the
    # same bound as the static probe's; at 16² and n = 64 the face is too coarse (6 %: it can
    # fail), and with the old 8 samples a texel at 16² n = 8 was 5 % off (docs/glossy.md)
    rows = G.capture_sizes(ibl_bin(), tmp_path, probes=(probe,), faces=(16,), size=96, log=None)
    rule = {r["shininess"]: r for r in rows if r["rule"]}
    for n in (8.0, 64.0):
        assert rule[n]["non_finite"] == 0
        assert rule[n]["median"] <= 0.02, f"{probe} n={n}: {rule[n]}"
    coarse = next(r for r in rows if r["shininess"] == 64.0 and not r["rule"])
    assert coarse["face"] == 16 and coarse["median"] > 2 * rule[64.0]["median"], coarse


def test_a_bright_sun_leaves_no_fireflies(tmp_path):
    # a 0.5° sun 10⁵ x its sky: the light is taken out of the prefilter and reflected by its own
    # lobe; through the prefilter's filtered lookups instead (dominant_light = false) its
    # highlight is blotched (p99 21-58 %, docs/glossy.md)
    sun = G.sun_probe(tmp_path / "sun.exr")
    for n in (8.0, 64.0):
        r = G.compare(ibl_bin(), sun, n, tmp_path, size=96)
        assert r["non_finite"] == 0
        assert r["p99"] <= 0.05 and r["median"] <= 0.01, f"n={n}: {r}"
    blotched = G.compare(ibl_bin(), sun, 64.0, tmp_path, size=96, render_keys="dominant_light = false",
                         tag="-through-the-prefilter")
    assert blotched["p99"] > 0.15, blotched


def test_the_renderer_agrees_with_pytools_prefilter(tmp_path):
    # n = 64 is a rung of the ladder (for a 128 cube: (128/4)² / 2⁴, cube A's mip 2, 32²), so
    # the renderer reads one level of one cube, which pytools computes sample for sample from
    # the same probe resampled onto the same cube
    probe = REPO / "assets" / "probes" / "pisa.hdr"
    scene = tmp_path / "scene.toml"
    scene.write_text(G.sphere_scene_text(probe, 64.0, size=256, render_keys="dominant_light = false"))
    frame = G.render(ibl_bin(), scene, tmp_path / "render")
    info = json.loads((tmp_path / "render" / "frame.json").read_text())
    cube = info["probe"]["cube_size"]
    top = min(cube, 256)
    j = math.log2((top / 4) ** 2 / 64.0)
    assert j == int(j) and int(j) % 2 == 0, f"n = 64 is not on cube A for a {cube} cube"
    level = int(j) // 2
    size = top >> level
    base = resample(load_probe(probe), GpuCube(cube))
    strip = prefilter_phong(CubeMips(base), 64.0, size, samples=samples_for_level(level, 16))
    # the sphere's reflected rays, pixel centres
    sc = load_scene(scene)
    d = sc.camera.rays(1).reshape(-1, 3)
    o = sc.camera.position
    b = d @ o
    disc = b * b - (o @ o - 1.0)
    hit = disc > 0
    t = -b[hit] - np.sqrt(disc[hit])
    nrm = normalize(o + t[:, None] * d[hit])
    r = d[hit] - 2 * np.einsum("ij,ij->i", d[hit], nrm)[:, None] * nrm
    want = sample_image(strip, GpuCube(size), r)
    got = frame.reshape(-1, 3)[hit]
    inner = G.interior(np.where(hit, 1.0, 0.0).reshape(frame.shape[:2]))[hit.reshape(frame.shape[:2])]
    e = np.abs(got @ G.LUMA - want @ G.LUMA)[inner] / (want @ G.LUMA)[inner]
    assert np.median(e) < 0.01 and np.quantile(e, 0.9) < 0.03, (np.median(e), np.quantile(e, 0.9))


def test_a_uniform_probe_prefilters_to_itself_in_pytools_too():
    L = np.array([0.5, 1.0, 2.0], np.float32)
    strip = np.broadcast_to(L, (6 * 16, 16, 3)).copy()
    for n in (0.0, 8.0, 1024.0):
        out = prefilter_phong(CubeMips(strip), n, 8, samples=64)
        assert np.allclose(out, L, rtol=1e-5), n


def test_the_sun_probe_has_the_ratio_it_says(tmp_path):
    img = pio.read_exr(G.sun_probe(tmp_path / "s.exr", ratio=1e5))
    y = img[..., :3] @ G.LUMA
    assert 0.9e5 < y.max() / np.median(y) < 1.3e5


def test_the_ladder_and_lod_bias_are_the_renderers():
    """The CPU twin's ladder is the renderer's: its rungs at a 256² top face are the exponents
    src/ibl/glossy.rs builds, n_j = (256 / GLOSSY_FACE_PER_ROOT_N)² / 2^j, with the renderer's
    values as `ibl schema` exports them (the binary's, not the committed JSON's)."""
    import subprocess
    from pytools import prefilter as pf
    from test_renderer import ibl_bin
    out = subprocess.run([str(ibl_bin()), "schema"], capture_output=True, text=True, check=True).stdout
    consts = json.loads(out)["shader_constants"]
    assert pf.GLOSSY_FACE_PER_ROOT_N == consts["GLOSSY_FACE_PER_ROOT_N"]
    assert pf.LOD_BIAS == consts["GLOSSY_LOD_BIAS"]
    assert (256 / pf.GLOSSY_FACE_PER_ROOT_N) ** 2 == 4096.0  # docs/glossy.md: rung 0 is n = 4096
