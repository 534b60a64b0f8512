"""The probe's hand-off to Mitsuba's envmap without Mitsuba: Mitsuba 3.9's envmap lookup
(`eval_spectrum` in src/emitters/envmap.cpp, emulated below) of the bitmap from
reference.mitsuba_envmap_image must equal our bilinear lookup (Probe.lookup) in any direction.
The aligned grid (envmap_grid) makes that exact; the unaligned grids (the old 2x, a plain 8x)
and the probe's own pixels do not."""
import numpy as np
import pytest
from conftest import asset
from pytools import reference as ref
from pytools.layouts import latlong_uv_to_dir
from pytools.probe import Probe, load_probe


def mitsuba_eval(bitmap: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Mitsuba 3's envmap eval at (u, v) = (atan2(x, −z)/2π, acos(y)/π): the bitmap with its
    first column appended on the right (res = (W + 1, H)), u shifted by half a column, scaled
    by (res − 1), bilinear."""
    data = np.concatenate([bitmap, bitmap[:, :1]], axis=1)
    H, W1 = data.shape[:2]
    x = u - 0.5 / (W1 - 1)
    x = (x - np.floor(x)) * (W1 - 1)
    y = (v - np.floor(v)) * (H - 1)
    px = np.minimum(np.floor(x).astype(np.int64), W1 - 2)
    py = np.minimum(np.floor(y).astype(np.int64), H - 2)
    wx, wy = (x - px)[..., None], (y - py)[..., None]
    return ((1 - wy) * ((1 - wx) * data[py, px] + wx * data[py, px + 1])
            + wy * ((1 - wx) * data[py + 1, px] + wx * data[py + 1, px + 1]))


def _errors(probe, upsample, n=200_000, seed=1):
    rng = np.random.default_rng(seed)
    u = rng.random(n)
    v = np.arccos(1 - 2 * rng.random(n)) / np.pi         # uniform over the sphere
    v = np.clip(v, 1e-6, 1 - 1e-6)
    ours = Probe(probe.image, probe.layout).lookup(latlong_uv_to_dir(u, v))
    theirs = mitsuba_eval(ref.mitsuba_envmap_image(probe, upsample=upsample), u, v)
    lo = lambda c: c @ np.array([0.2126, 0.7152, 0.0722])  # noqa: E731
    rel = np.abs(lo(theirs) - lo(ours)) / np.maximum(lo(ours), 1e-3)
    return float(np.median(rel)), float(rel.max())


def test_aligned_grid_reproduces_our_lookup_exactly():
    """pisa (256×128): aligned 8x (2304 × 1025) and the minimal aligned grid (1 x 2: 256 × 257)
    equal our lookup to float rounding (max < 1e-5; measured 1e-7); the old 2x (512 × 257) and
    a plain 8x (2048 × 1025) differ where a probe texel centre falls between two grid lines
    (max > 1 %; measured 528 % and 108 % next to the brightest texels, median 0), and the
    probe's own pixels (rows half a texel off) by a median > 0.5 % (measured 0.63 %)."""
    p = load_probe(asset("pisa.hdr"))
    assert ref.envmap_grid(p) == (1025, 2304, 8, 9)
    assert ref.mitsuba_envmap_image(p).shape == (1025, 2304, 3)
    for up in (8, 1):
        med, mx = _errors(p, up)
        assert mx < 1e-5, (up, med, mx)
    for up in (-2, -8):
        med, mx = _errors(p, up)
        assert mx > 0.01, (up, med, mx)
    med, mx = _errors(p, 0)
    assert med > 0.005, (med, mx)


def test_grid_is_capped_for_large_probes():
    """At most ENVMAP_MAX_HEIGHT = 4097 rows: a 1k lat-long probe still gets 8 x 9
    (9216 × 4097), a 2k one 4 x 3, a 4k one 2 x 3 -> the minimal aligned 2 x 1."""
    def grid(h):
        return ref.envmap_grid(Probe(np.zeros((h, 2 * h, 3), np.float32), "latlong"))
    assert grid(512) == (4097, 9216, 8, 9)
    assert grid(1024) == (4097, 6144, 4, 3)
    assert grid(2048) == (4097, 4096, 2, 1)
    assert grid(4096)[2:] == (2, 1)


def test_other_layouts_are_sampled_by_our_lookup():
    """Other layouts (here the six-face cube StageEnvCube): the bitmap is Probe.lookup at
    Mitsuba's grid points (8x the height of an equally large lat-long grid: 3545 × 7088) —
    checked at a few rows — and Mitsuba's bilinear interpolation between them stays close to
    our lookup (median < 0.05 %, measured 1.4e-5; max 22 %, at the sharpest edges; angular
    rnl_probe: 6e-5 and 28 %)."""
    p = load_probe(asset("StageEnvCube.exr"))
    env = ref.mitsuba_envmap_image(p)
    H, W = env.shape[:2]
    assert H <= ref.ENVMAP_MAX_HEIGHT and W == 2 * (H - 1)
    for j in (1, H // 3, H // 2, H - 2):
        d = latlong_uv_to_dir((np.arange(W) + 0.5) / W, np.full(W, j / (H - 1)))
        assert np.allclose(env[j], Probe(p.image, p.layout).lookup(d), rtol=1e-5, atol=1e-6)
    med, _ = _errors(p, 8, n=50_000)
    assert med < 5e-4, med
