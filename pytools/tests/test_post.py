"""The post chain of docs/post.md: pytools.post (numpy) on known values, then the renderer's
stage dumps (`ibl render --dump-stages`) against pytools.post, stage by stage.

Every renderer stage is recomputed from the renderer's *previous* stage dump, so errors do not
accumulate: pointwise stages (firewall, bright, exposed, tonemap) to 1e-3 relative + 1e-6
absolute, filters (reduce, bloom levels, bloom) to 1e-2 relative + 1e-6 absolute.

The binary: $IBL_BIN, else <repo>/target/debug/ibl. Missing: the test fails (scripts/test.sh builds it)."""
import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import asset, run_cli

from pytools import io as pio
from pytools import post as P

RNG = np.random.default_rng(20240601)


# ============================================================================================
# pure numpy
# ============================================================================================

def grey(v):
    return np.full(3, float(v))


def test_reinhard_maps_luminance_one_to_half_and_keeps_chromaticity():
    assert np.allclose(P.tonemap(grey(1.0), "reinhard"), 0.5)
    X = np.array([0.5, 1.0, 0.25])
    L = P.luminance(X)
    D = P.tonemap(X, "reinhard")
    assert np.allclose(D, X / (1 + L))
    assert np.allclose(P.tonemap(np.zeros(3), "reinhard"), 0.0)     # L = 0 -> 0, no NaN
    assert np.allclose(P.tonemap(grey(1e6), "reinhard"), 1.0, atol=1e-5)


@pytest.mark.parametrize("Lw", [1.0, 4.0, 11.0])
def test_reinhard_extended_maps_the_white_point_to_one(Lw):
    assert np.allclose(P.luminance(P.tonemap(grey(Lw), "reinhard-extended", Lw)), 1.0)
    # below the white point it lies above plain Reinhard, and it is monotone
    x = np.linspace(0.01, Lw, 50)[:, None] * np.ones(3)
    d = P.tonemap(x, "reinhard-extended", Lw)[:, 1]
    assert np.all(np.diff(d) > 0)
    assert np.all(d >= P.tonemap(x, "reinhard")[:, 1] - 1e-12)


def test_hable_white_and_black():
    assert np.allclose(P.tonemap(grey(11.2 / 2), "hable"), 1.0)
    assert np.allclose(P.hable_curve(0.0), 0.0)
    assert np.allclose(P.tonemap(np.zeros(3), "hable"), 0.0)
    x = np.linspace(0, 5.6, 100)[:, None] * np.ones(3)
    assert np.all(np.diff(P.tonemap(x, "hable")[:, 0]) > 0)
    # per channel: the green channel does not depend on red
    assert np.allclose(P.tonemap(np.array([5.0, 0.3, 0.0]), "hable")[1],
                       P.tonemap(grey(0.3), "hable")[1])


def test_aces_zero_monotone_and_saturates():
    assert P.tonemap(np.zeros(3), "aces").max() == 0.0
    x = np.linspace(0, 20, 400)[:, None] * np.ones(3)
    d = P.tonemap(x, "aces")[:, 0]
    assert np.all(np.diff(d) >= 0) and d[-1] == 1.0
    assert abs(P.tonemap(grey(1.0), "aces")[0] - 2.54 / 3.16) < 1e-12


def test_pbr_neutral_is_the_identity_below_the_knee_minus_the_offset():
    X = np.array([[0.1, 0.2, 0.5], [0.3, 0.3, 0.79], [0.08, 0.5, 0.6]])   # min >= 0.08
    assert np.allclose(P.tonemap(X, "pbr-neutral"), X - 0.04)
    x = 0.05     # min < 0.08: offset x - 6.25 x^2
    X = np.array([x, 0.3, 0.6])
    assert np.allclose(P.tonemap(X, "pbr-neutral"), X - (x - 6.25 * x * x))
    assert np.allclose(P.tonemap(np.zeros(3), "pbr-neutral"), 0.0)
    # above the knee: compressed below 1, monotone, hue moves towards white
    x = np.linspace(0.8, 50, 200)[:, None] * np.ones(3)
    d = P.tonemap(x, "pbr-neutral")[:, 0]
    assert np.all(np.diff(d) > 0) and d.max() < 1.0
    d = P.tonemap(np.array([4.0, 1.0, 0.5]), "pbr-neutral")
    assert d[0] < 1.0 and d[0] > d[1] > d[2]


def test_agx_mid_grey_black_and_monotone():
    g = P.tonemap(grey(0.18), "agx")
    assert np.all((0.18 <= g) & (g <= 0.25)), g
    assert np.ptp(g) < 1e-3            # neutral stays (nearly) neutral
    assert P.tonemap(np.zeros(3), "agx").max() < 1e-6
    x = np.geomspace(1e-3, 1e3, 300)[:, None] * np.ones(3)
    y = P.luminance(P.tonemap(x, "agx"))
    assert np.all(np.diff(y) >= 0) and y.max() <= 1.0
    # strictly increasing inside the log2 window (the curve saturates from 2^4.03 ≈ 16 on)
    assert np.all(np.diff(y[x[:, 0] < 15]) > 0)


def test_agx_matrices_are_the_three_js_ones():
    assert np.allclose(P.AGX_M_2020.sum(axis=1), 1.0, atol=1e-3)      # white stays white
    assert np.allclose(P.AGX_M_709 @ P.AGX_M_2020, np.eye(3), atol=2e-3)
    assert np.allclose(P.AGX_M_INSET.sum(axis=1), 1.0, atol=1e-6)


def test_linear_clamps():
    assert np.allclose(P.tonemap(np.array([-1.0, 0.5, 3.0]), "linear"), [0.0, 0.5, 1.0])


def test_unknown_tonemap_is_an_error():
    with pytest.raises(ValueError):
        P.tonemap(grey(1), "filmic")


def test_every_tone_mapper_stays_in_0_1_and_finite():
    X = np.concatenate([RNG.random((50, 3)) * 100, RNG.random((50, 3)) * 1e-3,
                        np.zeros((1, 3)), np.full((1, 3), 1e30)])
    for name in P.TONEMAPS:
        D = P.tonemap(X, name)
        assert np.all(np.isfinite(D)) and D.min() >= 0 and D.max() <= 1, name


def test_srgb_and_png_codes():
    assert P.srgb_encode(0.0) == 0.0 and abs(P.srgb_encode(1.0) - 1.0) < 1e-12
    assert abs(P.srgb_encode(0.0031308) - 0.0404499) < 1e-6
    assert abs(P.srgb_encode(0.0031309) - 0.0404500) < 1e-5      # continuous at the break
    assert P.to_png8(np.array([0.0, 0.5, 1.0])).tolist() == [0, 188, 255]
    assert P.to_png8(np.array([2.0, -1.0, np.inf])).tolist() == [255, 0, 255]


def test_bilinear_centres_midpoints_and_clamp_to_edge():
    F = RNG.random((5, 7, 3))
    j, i = np.mgrid[0:5, 0:7]
    assert np.allclose(P.bilinear(F, i + 0.5, j + 0.5), F)
    assert np.allclose(P.bilinear(F, 2.0, 1.5), (F[1, 1] + F[1, 2]) / 2)
    assert np.allclose(P.bilinear(F, 2.0, 2.0), F[1:3, 1:3].mean(axis=(0, 1)))
    assert np.allclose(P.bilinear(F, -3.0, -3.0), F[0, 0])
    assert np.allclose(P.bilinear(F, 100.0, 0.2), F[0, 6])
    assert np.allclose(P.bilinear(F, 7.0, 3.25), 0.25 * F[2, 6] + 0.75 * F[3, 6])
    assert P.bilinear(F, np.zeros((2, 4)), np.zeros((2, 4))).shape == (2, 4, 3)


def _reduce_scalar(F):
    """The doc's 13-tap reduce, one destination texel at a time (no vectorisation tricks)."""
    h, w = F.shape[:2]
    wo, ho = max(1, w // 2), max(1, h // 2)

    def S(x, y):
        x0, y0 = math.floor(x - 0.5), math.floor(y - 0.5)
        fx, fy = x - 0.5 - x0, y - 0.5 - y0

        def t(a, b):
            return F[min(max(b, 0), h - 1), min(max(a, 0), w - 1)]
        return ((1 - fx) * (1 - fy) * t(x0, y0) + fx * (1 - fy) * t(x0 + 1, y0)
                + (1 - fx) * fy * t(x0, y0 + 1) + fx * fy * t(x0 + 1, y0 + 1))
    out = np.zeros((ho, wo, 3))
    for j in range(ho):
        for i in range(wo):
            cx, cy = 2 * i + 1, 2 * j + 1

            def T(dx, dy, cx=cx, cy=cy):
                return S(cx + dx, cy + dy)
            boxes = [(0.5, [T(-1, -1), T(1, -1), T(-1, 1), T(1, 1)]),
                     (0.125, [T(-2, -2), T(0, -2), T(-2, 0), T(0, 0)]),
                     (0.125, [T(0, -2), T(2, -2), T(0, 0), T(2, 0)]),
                     (0.125, [T(-2, 0), T(0, 0), T(-2, 2), T(0, 2)]),
                     (0.125, [T(0, 0), T(2, 0), T(0, 2), T(2, 2)])]
            out[j, i] = sum(base * sum(taps) / 4 for base, taps in boxes)
    return out


def _karis_scalar(F):
    """R_1 one texel at a time: the Karis average of pixels (2i..2i+1, 2j..2j+1), clamped."""
    h, w = F.shape[:2]
    wo, ho = max(1, w // 2), max(1, h // 2)
    out = np.zeros((ho, wo, 3))
    for j in range(ho):
        for i in range(wo):
            num, den = 0.0, 0.0
            for y in (2 * j, min(2 * j + 1, h - 1)):
                for x in (2 * i, min(2 * i + 1, w - 1)):
                    t = F[y, x]
                    b = 1 / (1 + 0.2126 * t[0] + 0.7152 * t[1] + 0.0722 * t[2])
                    num, den = num + b * t, den + b
            out[j, i] = num / den
    return out


@pytest.mark.parametrize("shape", [(6, 8), (7, 9), (1, 5), (3, 1), (1, 1)])
def test_reduce_matches_a_scalar_implementation(shape):
    F = RNG.random(shape + (3,)) * 4
    for R, ref in ((P.reduce(F), _reduce_scalar(F)), (P.karis_reduce(F), _karis_scalar(F))):
        assert R.shape == (max(1, shape[0] // 2), max(1, shape[1] // 2), 3)
        assert np.allclose(R, ref, rtol=1e-12, atol=1e-14)


def test_reduce_of_a_constant_stays_constant():
    c = np.array([0.3, 2.0, 7.5])
    F = np.broadcast_to(c, (64, 96, 3))
    for R in (P.reduce(F), P.karis_reduce(F)):
        assert R.shape == (32, 48, 3) and np.allclose(R, c, rtol=1e-12)
    for R in P.reduce_chain(F, 8):
        assert np.allclose(R, c, rtol=1e-12)
    assert [R.shape[:2] for R in P.reduce_chain(np.zeros((90, 160, 3)), 8)] == \
        [(45, 80), (22, 40), (11, 20), (5, 10), (2, 5), (1, 2), (1, 1), (1, 1)]


def test_plain_reduce_keeps_the_mean_of_a_smooth_image():
    j, i = np.mgrid[0:64, 0:64]
    F = np.repeat((1 + 0.5 * np.sin(i / 9.0) * np.cos(j / 7.0))[..., None], 3, axis=-1)
    for R in (P.reduce(F), P.karis_reduce(F)):
        assert abs(R.mean() / F.mean() - 1) < 5e-3


def test_karis_keeps_a_firefly_from_spreading():
    """One 1e6 pixel in a 0.1 image. A plain 2x2 mean gives its R_1 texel 1e6/4 and the 13-tap
    spreads that over a 3x3 footprint at level 2; the Karis average weighs the pixel by
    1/(1 + 1e6), so its texel gets (3 * 0.1/1.1 + 1e6/(1 + 1e6)) / (3/1.1 + 1/(1 + 1e6))."""
    F = np.full((32, 32, 3), 0.1)
    F[15, 16] = 1e6                        # R_1 texel (8, 7)
    R1 = P.karis_reduce(F)
    expected = (3 * 0.1 / 1.1 + 1e6 / (1 + 1e6)) / (3 / 1.1 + 1 / (1 + 1e6))
    assert np.isclose(R1[7, 8, 0], expected, rtol=1e-9)
    R1[7, 8] = 0.1
    assert np.allclose(R1, 0.1, rtol=1e-12)                       # no neighbour touched
    plain = P.reduce(F) - 0.1                                        # the 13-tap alone
    assert np.count_nonzero(np.abs(plain[..., 0]) > 1e-9) == 9 and np.abs(plain).max() > 1e4


def test_firewall_counts_and_zeroes_non_finite_pixels():
    F = RNG.random((8, 10, 3)).astype(np.float32)
    F[1, 2, 0] = np.nan
    F[3, 4, 2] = np.inf
    F[5, 6] = -np.inf
    F[7, 9, 1] = -0.5                      # finite negative: that component only -> 0
    out, n = P.firewall(F)
    assert n == 3
    assert np.all(np.isfinite(out)) and out.min() >= 0
    for j, i in ((1, 2), (3, 4), (5, 6)):
        assert np.all(out[j, i] == 0)
    assert out[7, 9, 1] == 0 and out[7, 9, 0] == F[7, 9, 0] and out[7, 9, 2] == F[7, 9, 2]
    keep = np.ones((8, 10), bool)
    keep[[1, 3, 5, 7], [2, 4, 6, 9]] = False
    assert np.array_equal(out[keep], F[keep].astype(np.float64))
    assert np.isnan(F[1, 2, 0])            # the input is not modified


def test_bright_pass_soft_knee():
    T, knee = 1.0, 0.5
    K = knee * T + 1e-5
    y = np.array([0.0, 0.3, T - K - 1e-3, T, T + K, T + K + 1e-6, 3.0, 100.0])
    R1 = np.repeat(y[None, :, None], 3, axis=2)           # grey: Y = y
    B = P.bright(R1, T, knee)[0, :, 0]
    soft = np.clip(y - T + K, 0, 2 * K) ** 2 / (4 * K)
    assert np.allclose(B, y * np.maximum(soft, y - T) / np.maximum(y, 1e-5))
    assert B[0] == 0 and B[1] == 0 and B[2] == 0          # under the knee: nothing
    assert np.isclose(B[3], K / 4)                        # at T: soft = K/4
    assert np.isclose(B[4], K, rtol=1e-9)                 # the knee meets y - T at y = T + K
    assert np.allclose(B[6:], y[6:] - T)                  # above: y - T
    # colour is kept: B_1 = R_1 * scalar
    c = np.array([[[3.0, 1.0, 0.2]]])
    b = P.bright(c, T, knee)
    assert np.allclose(b / c, (b / c)[..., :1])
    assert np.all(P.bright(np.zeros((2, 2, 3)), T, knee) == 0)


@pytest.mark.parametrize("sigma", [0.5, 1.0, 2.0, 3.3])
def test_gaussian_weights_and_blur(sigma):
    g = P.gaussian_weights(sigma)
    r = math.ceil(3 * sigma)
    assert len(g) == 2 * r + 1 and abs(g.sum() - 1) < 1e-12 and np.allclose(g, g[::-1])
    t = np.arange(-r, r + 1)
    assert np.allclose(g / g[r], np.exp(-t * t / (2 * sigma * sigma)))
    c = np.array([0.2, 1.0, 40.0])
    F = np.broadcast_to(c, (11, 13, 3))
    assert np.allclose(P.gaussian_blur(F, sigma), c, rtol=1e-12)
    # a delta far from the edges becomes the outer product of the weights
    F = np.zeros((41, 41, 3))
    F[20, 20] = 1.0
    G = P.gaussian_blur(F, sigma)
    assert np.allclose(G[20 - r:21 + r, 20 - r:21 + r, 0], np.outer(g, g))
    assert abs(G.sum() / 3 - 1) < 1e-12


def test_gaussian_blur_clamps_to_edge():
    F = np.zeros((1, 6, 3))
    F[0, 0] = 1.0                         # the edge texel is repeated outside the image
    G = P.gaussian_blur(F, 1.0)
    g = P.gaussian_weights(1.0)           # taps -3..3
    assert np.isclose(G[0, 0, 0], g[:4].sum())     # taps t = -3..0 all read texel 0
    assert np.isclose(G[0, 1, 0], g[:3].sum())


def test_the_bloom_level_2_from_the_frame():
    """B_2 (docs/post.md §3): the bright pass of the Karis average of the four 2x2 block means
    a texel covers, each block firewalled on its own."""
    F = RNG.random((16, 24, 3)) * 3.0
    B2 = P.quarter_bright(F, 1.0, 0.5)
    assert B2.shape[:2] == (4, 6)
    # texel (1, 2) by hand: pixels x 8..11, y 4..7
    blocks = [F[4 + 2 * by:6 + 2 * by, 8 + 2 * bx:10 + 2 * bx].reshape(-1, 3).mean(axis=0)
              for by in (0, 1) for bx in (0, 1)]
    w = [1.0 / (1.0 + P.luminance(b)) for b in blocks]
    r = sum(wi * b for wi, b in zip(w, blocks)) / sum(w)
    assert np.allclose(B2[1, 2], P.bright(r[None, None], 1.0, 0.5)[0, 0])
    # a NaN blacks its own block only: the texel is the bright pass of its other three blocks
    G = F.copy()
    G[4, 8] = np.nan
    M = P.block_means(G)
    assert np.all(M[2, 4] == 0) and np.allclose(M[2, 5], blocks[1]) and np.all(np.isfinite(M))
    w3 = w[1:]
    r3 = sum(wi * b for wi, b in zip(w3, blocks[1:])) / (sum(w3) + 1.0)
    assert np.allclose(P.quarter_bright(G, 1.0, 0.5)[1, 2], P.bright(r3[None, None], 1.0, 0.5)[0, 0])
    # one firefly among black pixels: its block's mean is weighted down, the texel stays < 1/3
    H = np.zeros((16, 16, 3))
    H[5, 6] = 1e6
    assert np.all(P.quarter_bright(H, 0.34, 1e-3) == 0)
    assert P.luminance(P.quarter_bright(H, 0.32, 1e-3)).max() > 0


def test_bloom_levels_and_combine():
    F = RNG.random((64, 96, 3)) * 4.0
    G = P.bloom_levels(F, 3, 2.0)
    assert [x.shape[:2] for x in G] == [(32, 48), (16, 24), (8, 12)]
    # B_1 from R_1, B_2 from the frame's 2x2 block means, B_3 the 13-tap reduce of B_2
    B1 = P.bright(P.karis_reduce(F), 1.0, 0.5)
    B2 = P.quarter_bright(F, 1.0, 0.5)
    assert np.allclose(G[0], P.gaussian_blur(B1, 2.0))
    assert np.allclose(G[1], P.gaussian_blur(B2, 2.0))
    assert np.allclose(G[2], P.gaussian_blur(P.reduce(B2), 2.0))
    consts = [np.full((32, 48, 3), 1.0), np.full((16, 24, 3), 2.0), np.full((8, 12, 3), 4.0)]
    C, Bl = P.bloom_combine(F, consts, [1, 1, 2], 0.1, "add")
    assert np.allclose(Bl, (1 + 2 + 8) / 4) and np.allclose(C, F + 0.1 * 11 / 4)
    C, Bl = P.bloom_combine(F, consts, [2, 0, 0], 0.25, "energy-conserving")
    assert np.allclose(Bl, 1.0) and np.allclose(C, 0.75 * F + 0.25)
    C, Bl = P.bloom_combine(F, [], [], 0.1, "add")
    assert np.array_equal(C, F) and np.all(Bl == 0)
    # one level: Bl is the bilinear S at (u w_1, v h_1)
    lvl = RNG.random((16, 24, 3))
    _, Bl = P.bloom_combine(F, [lvl], [1], 1.0, "add")
    assert np.allclose(Bl[5, 7], P.bilinear(lvl, 7.5 / 96 * 24, 5.5 / 64 * 16))


def test_bloom_is_summed_coarse_to_fine():
    """U_2 = â_2 G_2, U_1 = â_1 G_1 + S(U_2, level-1 texel centres in level 2), Bl = S(U_1, …),
    written out for single texels."""
    G1, G2 = RNG.random((16, 24, 3)), RNG.random((8, 12, 3))
    a1, a2 = 1 / 4, 3 / 4
    U = P.bloom_sums([G1, G2], [1.0, 3.0])
    assert np.allclose(U[1], a2 * G2)
    j, i = 5, 7                                   # level-1 texel (7, 5) -> (u, v) in level 2
    x, y = (i + 0.5) / 24 * 12, (j + 0.5) / 16 * 8
    assert np.allclose(U[0][j, i], a1 * G1[j, i] + a2 * P.bilinear(G2, x, y))
    Bl = P.bloom_image([G1, G2], [1.0, 3.0], 96, 64)
    assert np.allclose(Bl[40, 50], P.bilinear(U[0], 50.5 / 96 * 24, 40.5 / 64 * 16))


def test_log_average_and_exposure():
    assert np.isclose(P.log_average_luminance(np.zeros((4, 6, 3))), 1e-4, rtol=1e-12)
    k = P.exposure_scale("auto", 0.0, 0.18, P.log_average_luminance(np.zeros((4, 6, 3))))
    assert math.isfinite(k) and np.isclose(k, 1800.0)
    R1 = np.ones((4, 4, 3))
    R1[:2] *= 4.0
    Y = P.luminance(R1)
    assert np.isclose(P.log_average_luminance(R1), math.exp(np.log(1e-4 + Y).mean()))
    assert np.isclose(P.exposure_scale("manual", 1.5), 2 ** 1.5)
    assert np.isclose(P.exposure_scale("auto", -1.0, 0.18, 0.36), 0.25)


def test_adaptation_over_a_sequence():
    Ls = [1.0, 4.0, 4.0, 0.5]
    a = 1 - math.exp(-2.0 / 10.0)
    got = P.adapt_sequence(Ls, 2.0, 10.0)
    want = [1.0]
    for L in Ls[1:]:
        want.append(want[-1] + (L - want[-1]) * a)
    assert np.allclose(got, want)
    assert P.adapt_sequence(Ls, 0.0, 10.0) == [1.0] * 4          # 0: never adapts
    assert np.allclose(P.adapt_sequence(Ls, 1e6, 10.0), Ls)      # very fast: follows L_avg
    seq = P.exposure_sequence(Ls, {"exposure": "auto", "ev": 1.0, "key": 0.2,
                                   "adapt_speed": 2.0}, fps=10.0)
    assert np.allclose([k for _, k in seq], [0.2 / La * 2.0 for La in want])
    seq = P.exposure_sequence(Ls, {"ev": -1.0}, fps=10.0)       # manual: k fixed
    assert np.allclose([k for _, k in seq], 0.5)


def test_vignette_factor():
    v = P.vignette_factor(96, 64, 0.3)
    assert v.shape == (64, 96)
    assert np.allclose(v, v[::-1]) and np.allclose(v, v[:, ::-1])
    assert v.max() <= 1 and v.max() > 0.999
    u0, v0 = 0.5 / 96, 0.5 / 64                  # the corner pixel's centre
    assert np.isclose(v[0, 0], 1 - 0.3 * ((u0 - 0.5) ** 2 + (v0 - 0.5) ** 2) / 0.5)
    assert v.min() > 0.7
    assert np.all(P.vignette_factor(5, 3, 0.0) == 1.0)


def test_settings_defaults_and_errors():
    s = P.post_settings({})
    assert s["exposure"] == "manual" and s["tonemap"] == "reinhard" and s["bloom"] is True
    assert s["bloom_levels"] == 5 and s["bloom_weights"] == [1.0] * 5 and s["vignette"] == 0.3
    assert P.post_settings({"bloom_levels": 3})["bloom_weights"] == [1.0] * 3
    for bad in ({"exposur": "auto"}, {"tonemap": "filmic"}, {"bloom_levels": 9},
                {"bloom_levels": 3, "bloom_weights": [1, 1]}, {"ev": float("nan")},
                {"bloom": 1}, {"bloom_mode": "screen"}):
        with pytest.raises(pio.ToolError):
            P.post_settings(bad)


def test_run_chain_on_a_black_frame_with_auto_exposure():
    r = P.run_chain(np.zeros((64, 96, 3), np.float32), {"exposure": "auto"})
    assert np.isclose(r["log_average_luminance"], 1e-4)
    assert math.isfinite(r["exposure_scale"])
    for name, img in P.stage_files(r).items():
        assert np.all(np.isfinite(img)), name
    assert np.all(r["tonemap"] == 0) and np.all(r["png"] == 0)


def test_run_chain_is_the_composition_of_the_stages():
    F = (RNG.random((64, 96, 3)) ** 4 * 8).astype(np.float32)
    F[3, 3] = np.nan
    s = {"exposure": "auto", "ev": 0.5, "tonemap": "aces", "bloom_levels": 3, "bloom_start_level": 1,
         "bloom_weights": [1, 2, 3], "bloom_strength": 0.2, "bloom_mode": "energy-conserving",
         "vignette": 0.4}
    r = P.run_chain(F, s, prev_adapted=0.3, fps=24.0)
    Ff, n = P.firewall(F)
    assert n == 1 and np.array_equal(r["firewall"], Ff)
    R = P.reduce_chain(Ff, 3)
    G = P.bloom_levels(F, 3, 2.0)
    C, Bl = P.bloom_combine(Ff, G, [1, 2, 3], 0.2, "energy-conserving")
    La = 0.3 + (P.log_average_luminance(R[0]) - 0.3) * (1 - math.exp(-2.0 / 24.0))
    k = 0.18 / La * 2 ** 0.5
    X = k * C * P.vignette_factor(96, 64, 0.4)[..., None]
    assert np.isclose(r["adapted_luminance"], La) and np.isclose(r["exposure_scale"], k)
    assert np.allclose(r["bloom"], Bl) and np.allclose(r["exposed"], X)
    assert np.allclose(r["tonemap"], P.tonemap(X, "aces"))
    assert sorted(P.stage_files(r)) == sorted(
        ["stage_firewall.exr", "stage_reduce_1.exr", "stage_reduce_2.exr", "stage_reduce_3.exr",
         "stage_bright.exr", "stage_bloom_1.exr", "stage_bloom_2.exr", "stage_bloom_3.exr",
         "stage_bloom.exr", "stage_exposed.exr", "stage_tonemap.exr", "post.exr"])
    assert np.array_equal(P.stage_files(r)["stage_bloom.exr"], C)
    # the default bloom starts at level 2: levels 2..4 are blurred, R and B reduced to level 4
    r = P.run_chain(F, {"bloom_levels": 3, "bloom_weights": [1, 2, 3]})
    R = P.reduce_chain(Ff, 4)
    G = P.bloom_levels(F, 3, 2.0, start=2)
    assert len(G) == 3 and G[0].shape == R[1].shape and G[2].shape == R[3].shape
    for g, g_all in zip(G, P.bloom_levels(F, 4, 2.0)[1:]):
        assert np.array_equal(g, g_all)
    assert np.allclose(r["bloom"], P.bloom_combine(Ff, G, [1, 2, 3], 0.05, "add")[1])
    assert sorted(k for k in P.stage_files(r) if k.startswith(("stage_bloom_", "stage_reduce_"))) == [
        "stage_bloom_2.exr", "stage_bloom_3.exr", "stage_bloom_4.exr", "stage_reduce_1.exr",
        "stage_reduce_2.exr", "stage_reduce_3.exr", "stage_reduce_4.exr"]
    # a small frame caps the start level and then the level count (96x64: R_1 halves 6 times)
    assert P.bloom_span(96, 64, P.post_settings({"bloom_start_level": 8})) == (6, 1, 6)
    assert P.bloom_span(96, 64, P.post_settings({"bloom_levels": 8})) == (2, 5, 6)
    r = P.run_chain(F, {"bloom": False, "vignette": 0.0, "ev": -1})
    assert np.allclose(r["tonemap"], P.tonemap(0.5 * Ff, "reinhard"))
    files = P.stage_files(r)
    assert "stage_bright.exr" not in files and np.array_equal(files["stage_bloom.exr"], Ff)


def read_png(path) -> np.ndarray:
    from PIL import Image
    with Image.open(path) as im:
        assert im.mode == "RGB", f"{path}: PNG mode {im.mode}, expected RGB"
        return np.asarray(im, dtype=np.uint8)


def test_post_command_writes_the_stage_files(tmp_path):
    F = (RNG.random((40, 60, 3)) ** 3 * 6).astype(np.float32)
    pio.write_exr(tmp_path / "frame.exr", F)
    scene = tmp_path / "s.toml"
    scene.write_text('[camera]\nposition = [0, 0, 4]\nfov_y_deg = 30\nwidth = 60\nheight = 40\n'
                     '[animation]\nfps = 12.0\n'
                     '[post]\nexposure = "auto"\ntonemap = "agx"\nbloom_levels = 2\n'
                     'bloom_weights = [1.0, 3.0]\nvignette = 0.2\n')
    r = run_cli("post", tmp_path / "frame.exr", "--scene", scene, "--out", tmp_path / "o",
                "--prev-adapted", "0.5")
    assert r.returncode == 0, r.stderr
    want = P.run_chain(F, {"exposure": "auto", "tonemap": "agx", "bloom_levels": 2,
                           "bloom_weights": [1.0, 3.0], "vignette": 0.2},
                       prev_adapted=0.5, fps=12.0)
    for name, img in P.stage_files(want).items():
        got = pio.read_exr(tmp_path / "o" / name)
        assert np.allclose(got, img, rtol=1e-6, atol=1e-7), name
    assert np.array_equal(read_png(tmp_path / "o" / "frame.png"), want["png"])
    j = json.loads((tmp_path / "o" / "post.json").read_text())
    assert np.isclose(j["exposure_scale"], want["exposure_scale"])
    assert np.isclose(j["adapted_luminance"], want["adapted_luminance"])
    scene.write_text(scene.read_text() + "bloom_radiu = 3\n")
    r = run_cli("post", tmp_path / "frame.exr", "--scene", scene, "--out", tmp_path / "o2")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "bloom_radiu" in r.stderr


# ============================================================================================
# the renderer
# ============================================================================================

from test_renderer import ibl_bin


def toml_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, str):
        return json.dumps(x)
    if isinstance(x, (list, tuple)):
        return "[" + ", ".join(toml_value(a) for a in x) + "]"
    if isinstance(x, int):
        return str(x)
    return repr(float(x))


def write_post_scene(path: Path, post: dict | None, probe: str | None = None,
                     objects=("chalk", "mirror"), size=(96, 64), extra: str = "",
                     layout: str | None = None) -> Path:
    """A small scene: a chalk sphere left, a mirror sphere right (it reflects the whole probe,
    grace's sun included), a point light; `post` None = no [post] table (the defaults)."""
    w, h = size
    lines = ["[camera]", "position = [0.0, 0.3, 4.0]", "look_at = [0.0, 0.0, 0.0]",
             "fov_y_deg = 40.0", f"width = {w}", f"height = {h}"]
    if probe is not None:
        lines += ["[probe]", f"path = {json.dumps(str(probe))}"]
        if layout:
            lines.append(f'layout = "{layout}"')
    lines += ["[[materials]]", 'name = "chalk"', "diffuse = [0.8, 0.7, 0.6]",
              "specular = [0.5, 0.5, 0.5]", "shininess = 40.0",
              "[[materials]]", 'name = "mirror"', "diffuse = [0.0, 0.0, 0.0]",
              "reflectivity = 1.0",
              "[[materials]]", 'name = "black"', "diffuse = [0.0, 0.0, 0.0]"]
    centers = {"chalk": [-0.8, 0.0, 0.0], "mirror": [0.8, 0.0, 0.0], "black": [0.0, 0.0, 0.0]}
    for m in objects:
        lines += ["[[objects]]", 'shape = "sphere"', f"center = {toml_value(centers[m])}",
                  "radius = 0.7", f'material = "{m}"']
    if probe is not None:
        lines += ["[[lights]]", 'kind = "point"', "position = [2.0, 3.0, 3.0]",
                  "color = [6.0, 6.0, 6.0]"]
    text = "\n".join(lines) + "\n" + extra + "\n"
    if post is not None:
        text += "[post]\n" + "".join(f"{k} = {toml_value(v)}\n" for k, v in post.items())
    path.write_text(text)
    return path


def ibl_render(scene: Path, out: Path, *args) -> Path:
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out), *map(str, args)],
                       capture_output=True, text=True, timeout=300, check=False)
    assert r.returncode == 0, f"ibl render failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    return out


def frame_post(path: Path) -> dict:
    j = json.loads(path.read_text())
    assert isinstance(j.get("post"), dict), f"{path}: no \"post\" object"
    for k in ("non_finite_pixels", "log_average_luminance", "adapted_luminance",
              "exposure_scale"):
        assert k in j["post"], f"{path}: post.{k} missing"
    return j["post"]


def read(out: Path, name: str) -> np.ndarray:
    p = out / name
    assert p.is_file(), f"ibl render --dump-stages wrote no {name}"
    return pio.read_exr(p).astype(np.float64)


def assert_close(got, want, rel, name, atol=1e-6):
    """|got - want| <= rel |want| + atol everywhere (atol may be an array: a per-value extra
    allowance)."""
    got, want = np.asarray(got, np.float64), np.asarray(want, np.float64)
    assert got.shape == want.shape, f"{name}: shape {got.shape}, expected {want.shape}"
    assert np.all(np.isfinite(got)), f"{name}: {np.count_nonzero(~np.isfinite(got))} non-finite"
    err = np.abs(got - want)
    tol = rel * np.abs(want) + atol
    bad = err > tol
    if bad.any():
        idx = np.unravel_index(np.argmax(err - tol), err.shape)
        pytest.fail(f"{name}: {int(bad.sum())} of {bad.size} values off by more than {rel:g} "
                    f"relative + {np.max(atol):g}; worst at (row, col, ch) = {idx}: got "
                    f"{got[idx]:.7g}, numpy {want[idx]:.7g}")


def close(a, b, rel=1e-3):
    return abs(a - b) <= rel * abs(b) + 1e-12


def stage_names(k0: int, L: int, bloom: bool) -> list:
    """The dumps check_stages needs (the renderer may write the bloom levels with bloom off
    too; they are not looked at then): reduce levels 1 … k0 + L - 1, bloom levels k0 … ."""
    names = ["stage_firewall.exr"] + [f"stage_reduce_{k}.exr" for k in range(1, k0 + L)]
    if bloom:
        names += ["stage_bright.exr"] + [f"stage_bloom_{k}.exr" for k in range(k0, k0 + L)]
    return names + ["stage_bloom.exr", "stage_exposed.exr", "stage_tonemap.exr"]


def check_stages(out: Path, settings: dict | None, fps: float = 30.0):
    """Every stage dump in `out` against numpy, each from the renderer's previous dump."""
    s = P.post_settings(settings)
    # the renderer caps k0 and L at the levels R_1 can be halved into (docs/post.md)
    h0, w0 = pio.read_exr(out / "frame.exr").shape[:2]
    k0, L, chain = P.bloom_span(w0, h0, s)
    s = dict(s, bloom_start_level=k0, bloom_levels=L, bloom_weights=list(s["bloom_weights"])[:L])
    for f in ["frame.exr", "post.exr", "frame.png", "frame.json"] + stage_names(k0, L, s["bloom"]):
        assert (out / f).is_file(), f"ibl render --dump-stages wrote no {f}"
    post = frame_post(out / "frame.json")
    for name in sorted(p.name for p in out.glob("stage_*.exr")):
        assert np.all(np.isfinite(read(out, name))), f"{name}: non-finite values"

    # the renderer read our [post] table (frame.json echoes it as settings.post)
    j = json.loads((out / "frame.json").read_text())
    echo = post.get("settings") or (j.get("settings") or {}).get("post")
    if isinstance(echo, dict):
        for k, v in s.items():
            if k not in echo:
                continue
            e = echo[k]
            if k == "vignette_image":   # a path: the renderer echoes it resolved
                ok = (e is None) == (v is None) and (v is None or Path(e).name == Path(v).name)
            elif isinstance(v, (str, bool)):
                ok = e == v
            elif isinstance(v, list):
                ok = len(e) == len(v) and all(close(float(a), b, 1e-6) for a, b in zip(e, v))
            else:
                ok = close(float(e), float(v), 1e-6)
            assert ok, f"frame.json settings.post.{k} = {e!r}, expected {v!r}"

    frame = pio.read_exr(out / "frame.exr")
    h, w = frame.shape[:2]
    Ff, n_bad = P.firewall(frame)
    assert post["non_finite_pixels"] == n_bad, (post["non_finite_pixels"], n_bad)
    F = read(out, "stage_firewall.exr")
    assert_close(F, Ff, 1e-3, "stage_firewall")

    R = [read(out, f"stage_reduce_{k}.exr") for k in range(1, chain + 1)]
    prev = F
    for k, Rk in enumerate(R, 1):
        if k == 1:   # the Karis 2x2 average: pointwise enough for the pointwise tolerance
            assert_close(Rk, P.karis_reduce(prev), 1e-3, "stage_reduce_1")
        else:
            assert_close(Rk, P.reduce(prev), 1e-2, f"stage_reduce_{k}")
        prev = Rk
    wk, hk = w, h
    for k, Rk in enumerate(R, 1):
        wk, hk = P.reduce_size(wk, hk)
        assert Rk.shape[:2] == (hk, wk), f"stage_reduce_{k}: {Rk.shape[:2]} != {(hk, wk)}"

    if s["bloom"]:
        B1 = read(out, "stage_bright.exr")
        assert_close(B1, P.bright(R[0], s["bloom_threshold"], s["bloom_knee"]), 1e-3,
                     "stage_bright")
        G_want = P.bloom_levels(frame, L, s["bloom_radius"], k0, s["bloom_threshold"],
                                s["bloom_knee"])
        G = [read(out, f"stage_bloom_{k}.exr") for k in range(k0, k0 + L)]
        for k, (g, gw) in enumerate(zip(G, G_want), k0):
            assert_close(g, gw, 1e-2, f"stage_bloom_{k}")
        # stage_bloom.exr is the stage's output C = F + s Bl (or (1 - s) F + s Bl): F to the
        # pointwise 1e-3, the s Bl part (filtered, from the G_k dumps) to 1e-2
        C_want, Bl = P.bloom_combine(F, G, s["bloom_weights"], s["bloom_strength"],
                                     s["bloom_mode"])
        C = read(out, "stage_bloom.exr")
        assert_close(C, C_want, 1e-3, "stage_bloom (C)",
                     atol=1e-6 + 1e-2 * s["bloom_strength"] * np.abs(Bl))
    else:
        C = read(out, "stage_bloom.exr")
        assert_close(C, F, 1e-3, "stage_bloom (C = F without bloom)")

    # exposure: the scalars, then X with the renderer's k
    L_avg = P.log_average_luminance(R[0])
    assert close(post["log_average_luminance"], L_avg), (post["log_average_luminance"], L_avg)
    if s["exposure"] == "auto":     # a single frame: L_adapted = L_avg
        assert close(post["adapted_luminance"], L_avg), (post["adapted_luminance"], L_avg)
    k_mine = P.exposure_scale(s["exposure"], s["ev"], s["key"], L_avg)
    k = post["exposure_scale"]
    assert math.isfinite(k) and close(k, k_mine), (k, k_mine)
    X = read(out, "stage_exposed.exr")
    assert_close(X, P.expose(C, k, s["vignette"], s["vignette_image"]), 1e-3, "stage_exposed")

    D = read(out, "stage_tonemap.exr")
    assert_close(D, P.tonemap(X, s["tonemap"], s["white_point"]), 1e-3, "stage_tonemap")
    assert_close(read(out, "post.exr"), D, 0.0, "post.exr (= stage_tonemap)", atol=1e-7)

    png = read_png(out / "frame.png")
    assert png.shape == (h, w, 3)
    assert_png_codes(png, P.to_png8(D), "frame.png vs round(255 sRGB(stage_tonemap))")
    if not s["bloom"] and s["vignette"] == 0:
        # the whole chain from frame.exr alone, with the renderer's k and with ours
        for kk, what in ((k, "frame.json's k"), (k_mine, "numpy's k")):
            want = P.to_png8(P.tonemap(kk * Ff, s["tonemap"], s["white_point"]))
            assert_png_codes(png, want, f"frame.png vs round(255 sRGB(tonemap(k frame.exr))) "
                                        f"with {what}")
    return post


def assert_png_codes(png, want, what):
    """Within one code value everywhere, and off by one only where float rounding lands on
    the other side of a code boundary (rare: < 5 % of the values; `floor` would give ~50 %)."""
    d = np.abs(png.astype(int) - want.astype(int))
    assert d.max() <= 1, f"{what}: max {d.max()} codes at (row, col, ch) {np.argwhere(d > 1)[0]}"
    assert np.mean(d) < 0.05, f"{what}: {100 * np.mean(d):.1f} % of the values off by one"


GRACE, PISA = "grace.hdr", "pisa.hdr"

CASES = {
    "linear": (PISA, {"tonemap": "linear", "ev": -1.0, "bloom": False, "vignette": 0.0}),
    "reinhard": (GRACE, {"tonemap": "reinhard", "exposure": "auto"}),
    "reinhard-extended": (GRACE, {"tonemap": "reinhard-extended", "white_point": 3.0,
                                  "ev": 0.5, "bloom_mode": "energy-conserving",
                                  "bloom_strength": 0.3, "vignette": 0.5}),
    "start-1": (GRACE, {"bloom_start_level": 1, "exposure": "auto"}),
    "hable": (GRACE, {"tonemap": "hable", "exposure": "auto", "ev": 1.0, "bloom_levels": 3,
                      "bloom_start_level": 3,
                      "bloom_weights": [1.0, 2.0, 3.0], "bloom_radius": 1.5,
                      "bloom_threshold": 0.8, "bloom_knee": 0.3, "bloom_strength": 0.2,
                      "vignette": 0.0}),
    "aces": (PISA, {"tonemap": "aces", "exposure": "auto", "key": 0.25, "bloom": False,
                    "vignette": 0.0}),
    "pbr-neutral": (PISA, {"tonemap": "pbr-neutral", "ev": 0.0, "bloom_threshold": 0.5,
                           "vignette": 0.3}),
    "agx": (PISA, {"tonemap": "agx", "exposure": "auto", "ev": -0.5, "bloom": False,
                   "vignette": 0.0}),
    "agx-bloom8": (GRACE, {"tonemap": "agx", "exposure": "auto", "bloom_levels": 8,
                           "bloom_weights": [1.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0, 2.0],
                           "bloom_mode": "energy-conserving", "bloom_strength": 0.1,
                           "vignette": 0.0}),
    "defaults": (GRACE, None),
}


@pytest.mark.parametrize("case", list(CASES))
def test_renderer_stages_match_numpy(tmp_path, case):
    probe, post = CASES[case]
    size = (160, 90) if case == "agx-bloom8" else (96, 64)
    scene = write_post_scene(tmp_path / "scene.toml", post, probe=asset(probe), size=size)
    out = ibl_render(scene, tmp_path / "out", "--dump-stages")
    check_stages(out, post)
    s = P.post_settings(post)
    if s["bloom"] and probe == GRACE:      # grace's sun in the mirror: the bloom is exercised
        assert read(out, "stage_bright.exr").max() > 0, "nothing above the bloom threshold"


def _latlong_with_nan(path: Path) -> Path:
    d = np.zeros((32, 64, 3), np.float32)
    j = np.arange(32)[:, None]
    d[:] = (0.4 + 0.6 * np.sin(np.pi * (j + 0.5) / 32))[..., None] * np.array([1.0, 0.9, 0.8])
    d[10, 20, 1] = np.nan
    pio.write_exr(path, d)
    return path


def _all_finite_downstream(out: Path):
    h, w = pio.read_exr(out / "frame.exr").shape[:2]
    k0, L, _ = P.bloom_span(w, h, P.post_settings())
    for f in ["post.exr", "frame.png", "frame.json"] + stage_names(k0, L, True):
        assert (out / f).is_file(), f"ibl render --dump-stages wrote no {f}"
    for p in sorted(out.glob("stage_*.exr")) + [out / "post.exr"]:
        img = pio.read_exr(p)
        assert np.all(np.isfinite(img)), f"{p.name}: {np.count_nonzero(~np.isfinite(img))} " \
                                         "non-finite values"
    read_png(out / "frame.png")
    post = frame_post(out / "frame.json")
    for k in ("log_average_luminance", "adapted_luminance", "exposure_scale"):
        assert isinstance(post[k], (int, float)) and math.isfinite(post[k]), (k, post[k])
    return post


def test_a_nan_probe_texel_does_not_reach_the_output(tmp_path):
    probe = _latlong_with_nan(tmp_path / "nan_probe.exr")
    scene = write_post_scene(tmp_path / "scene.toml", {"exposure": "auto"}, probe=probe,
                             layout="latlong")
    out = ibl_render(scene, tmp_path / "out", "--dump-stages")
    post = _all_finite_downstream(out)
    frame = pio.read_exr(out / "frame.exr")
    assert post["non_finite_pixels"] == P.firewall(frame)[1]


def test_an_inf_pixel_is_firewalled_and_counted(tmp_path):
    scene = write_post_scene(tmp_path / "scene.toml", {"exposure": "auto"}, probe=asset(PISA),
                             extra='[ambient]\ncolor = [2.0, 2.0, 2.0]\n')
    text = scene.read_text().replace(
        'name = "chalk"\n', 'name = "chalk"\nambient = [3e38, 3e38, 3e38]\n', 1)
    scene.write_text(text)
    out = ibl_render(scene, tmp_path / "out", "--dump-stages")
    post = _all_finite_downstream(out)
    frame = pio.read_exr(out / "frame.exr")
    n = P.firewall(frame)[1]
    assert n > 0, "frame.exr has no non-finite pixel: the overflow did not happen"
    assert post["non_finite_pixels"] == n, (post["non_finite_pixels"], n)
    bad = ~np.isfinite(frame).all(axis=-1)
    assert np.all(pio.read_exr(out / "stage_firewall.exr")[bad] == 0)
    check_stages(out, {"exposure": "auto"})


def test_an_all_black_frame_stays_black_with_auto_exposure(tmp_path):
    post_s = {"exposure": "auto"}
    scene = write_post_scene(tmp_path / "scene.toml", post_s, probe=None, objects=("black",),
                             extra="[render]\nbackground = false\n")
    out = ibl_render(scene, tmp_path / "out", "--dump-stages")
    frame = pio.read_exr(out / "frame.exr")
    assert np.all(frame == 0), "the scene is not black before post"
    post = _all_finite_downstream(out)
    assert close(post["log_average_luminance"], 1e-4), post
    assert close(post["exposure_scale"], 0.18 / 1e-4), post
    assert np.all(pio.read_exr(out / "post.exr") == 0)
    assert np.all(read_png(out / "frame.png") == 0)


def test_auto_exposure_adapts_over_a_sequence(tmp_path):
    """A bright sphere flies across the view: L_avg changes from frame to frame, and
    L_adapted follows the adaptation formula at --fps 10."""
    fps, speed = 10.0, 3.0
    post_s = {"exposure": "auto", "adapt_speed": speed, "ev": 0.25, "bloom": False,
              "vignette": 0.0, "tonemap": "reinhard"}
    extra = ('[[materials]]\nname = "glow"\nambient = [30.0, 25.0, 20.0]\nlighting = "lambert"\n'
             '[[objects]]\nshape = "sphere"\ncenter = [-1.6, 0.6, 1.0]\nradius = 0.5\n'
             'material = "glow"\nanimation = { kind = "translate", velocity = [16.0, 0.0, 0.0] }\n')
    scene = write_post_scene(tmp_path / "scene.toml", post_s, probe=asset(PISA), extra=extra)
    out = ibl_render(scene, tmp_path / "out", "--frames", 3, "--fps", fps)
    posts, frames = [], []
    for f in range(3):
        for ext in ("exr", "png", "json"):
            assert (out / f"frame_{f:04d}.{ext}").is_file(), f"no frame_{f:04d}.{ext}"
        posts.append(frame_post(out / f"frame_{f:04d}.json"))
        frames.append(pio.read_exr(out / f"frame_{f:04d}.exr"))
    L_json = [p["log_average_luminance"] for p in posts]
    for f in range(3):
        L_mine = P.log_average_luminance(P.karis_reduce(P.firewall(frames[f])[0]))
        assert close(L_json[f], L_mine), (f, L_json[f], L_mine)
    assert max(L_json) > 1.05 * min(L_json), f"L_avg hardly changes: {L_json}"
    want = P.adapt_sequence(L_json, speed, fps)
    for f in range(3):
        La, k = posts[f]["adapted_luminance"], posts[f]["exposure_scale"]
        assert close(La, want[f]), (f, La, want[f])
        assert close(k, 0.18 / want[f] * 2 ** 0.25), (f, k)
        png = read_png(out / f"frame_{f:04d}.png")
        ref = P.to_png8(P.tonemap(k * P.firewall(frames[f])[0], "reinhard"))
        assert_png_codes(png, ref, f"frame_{f:04d}.png vs round(255 sRGB(tonemap(k frame)))")
    assert not close(posts[1]["adapted_luminance"], L_json[1], 1e-2), \
        "frame 1 did not lag behind L_avg: no adaptation"


def test_renderer_vignette_image_matches_numpy(tmp_path):
    """`vignette_image`: an 8-bit PNG multiplied into the falloff, resampled bilinearly."""
    import matplotlib.image as mpimg
    yy, xx = np.mgrid[0:13, 0:17]
    mask = np.stack([(255 * (xx / 16)).astype(np.uint8), (255 * (yy / 12)).astype(np.uint8),
                     np.full((13, 17), 200, np.uint8)], axis=2)
    png = tmp_path / "mask.png"
    mpimg.imsave(png, mask)
    post = {"bloom": False, "vignette": 0.25, "vignette_image": str(png)}
    scene = write_post_scene(tmp_path / "scene.toml", post, probe=asset(GRACE))
    out = ibl_render(scene, tmp_path / "out", "--dump-stages")
    check_stages(out, post)
    # and the image did something: without it stage_exposed would be far off
    X, C = read(out, "stage_exposed.exr"), read(out, "stage_bloom.exr")
    k = frame_post(out / "frame.json")["exposure_scale"]
    plain = P.expose(C, k, 0.25)
    assert np.abs(X - plain).mean() > 0.1 * np.abs(plain).mean()


# (key, value) at and past each [post] range's ends, as TOML values
POST_BOUNDARIES = [
    ("ev", "-20.0"), ("key", "0.0"), ("key", "0.001"), ("adapt_speed", "-0.1"), ("adapt_speed", "0.0"),
    ("white_point", "0.0"), ("white_point", "0.01"), ("bloom_threshold", "-0.01"), ("bloom_threshold", "0.0"),
    ("bloom_knee", "-0.01"), ("bloom_knee", "1.0"), ("bloom_knee", "1.01"),
    ("bloom_strength", "1.0"), ("bloom_strength", "1.5"), ("bloom_radius", "0.0"), ("bloom_radius", "16.0"),
    ("bloom_radius", "16.5"), ("bloom_levels", "0"), ("bloom_levels", "8"), ("bloom_levels", "9"),
    ("vignette", "-0.1"), ("vignette", "1.0"), ("vignette", "1.2"), ("tonemap", '"agx"'), ("tonemap", '"filmic"'),
    ("exposure", '"auto"'), ("bloom_mode", '"energy-conserving"'), ("bloom", "false"),
]


def test_post_ranges_match_the_renderer(tmp_path):
    """The renderer's scene reader is the authority: every boundary value is accepted or refused
    by pytools' [post] reader exactly as by `ibl render`."""
    import tomllib
    mismatches = []
    for k, (key, value) in enumerate(POST_BOUNDARIES):
        scene = tmp_path / f"s{k}.toml"
        scene.write_text("[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 30.0\n"
                         f"width = 8\nheight = 8\n[post]\n{key} = {value}\n")
        r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(tmp_path / f"o{k}")],
                           capture_output=True, text=True, timeout=120)
        renderer_ok = r.returncode == 0
        assert renderer_ok or f"post.{key}" in r.stderr, r.stderr
        try:
            P.post_settings(tomllib.loads(f"{key} = {value}"))
            python_ok = True
        except pio.ToolError:
            python_ok = False
        if python_ok != renderer_ok:
            mismatches.append(f"post.{key} = {value}: renderer {'accepts' if renderer_ok else 'refuses'}, "
                              f"pytools {'accepts' if python_ok else 'refuses'}")
    assert not mismatches, mismatches
