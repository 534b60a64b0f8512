"""glTF 2.0's metallic-roughness BRDF (the specification's Appendix B; docs/pbr.md), the numpy
twin of shaders/common.wgsl's: GGX D with α = roughness², height-correlated Smith visibility
V = G/(4 n·l n·v), Schlick's Fresnel F0 + (1 − F0)(1 − v·h)⁵, and

    f = mix(f_dielectric, f_metal, metallic),
    f_metal = F(base)·D·V,   f_dielectric = (1 − F(f0))·base/π + F(f0)·D·V.

Written as the three weights the integrals need, so that for per-channel F0 and c_diff

    f·(n·l) = F0·W1 + (1 − F0)·W2 + c_diff·(1 − F0)·W3,
    W1 = D V (n·l),  W2 = (1 − v·h)⁵ D V (n·l),  W3 = (1 − (1 − v·h)⁵)(n·l)/π.
"""
from __future__ import annotations

import math

import numpy as np


def ggx_d(nh, a):
    a2 = a * a
    d = nh * nh * (a2 - 1.0) + 1.0
    return a2 / (math.pi * d * d)


def smith_visibility(nl, nv, a):
    a2 = a * a
    gv = nl * np.sqrt(nv * nv * (1.0 - a2) + a2)
    gl = nv * np.sqrt(nl * nl * (1.0 - a2) + a2)
    s = gv + gl
    return np.where(s > 0, 0.5 / np.maximum(s, 1e-30), 0.0)


def weights(nl, nv, vd, a):
    """W1, W2, W3 for n·l, n·v and v·l (arrays of one shape; n·l ≤ 0 gives 0)."""
    lit = nl > 0
    nl = np.maximum(nl, 0.0)
    hl = np.sqrt(np.maximum(2.0 + 2.0 * vd, 1e-30))      # |l + v|
    nh = np.clip((nl + nv) / hl, 0.0, 1.0)
    vh = np.clip((1.0 + vd) / hl, 0.0, 1.0)
    fc = (1.0 - vh) ** 5
    w1 = np.where(lit, ggx_d(nh, a) * smith_visibility(nl, nv, a) * nl, 0.0)
    return w1, fc * w1, np.where(lit, (1.0 - fc) * nl / math.pi, 0.0)


def material_terms(base, metallic, roughness, ior=1.5):
    """(F0 (3,), c_diff (3,), α) of a material."""
    base = np.asarray(base, np.float64)
    f0d = ((ior - 1.0) / (ior + 1.0)) ** 2
    f0 = (1.0 - metallic) * f0d + metallic * base
    return f0, base * (1.0 - metallic), roughness * roughness


def ggx_half_vectors(n_samples, a, seed=0):
    """Half vectors about +Z drawn from D(h)(n·h) by a seeded generator (not the renderer's
    Hammersley set): (n_samples, 3)."""
    xi = np.random.default_rng(seed).random((n_samples, 2))
    cos_t = np.sqrt((1.0 - xi[:, 1]) / (1.0 + (a * a - 1.0) * xi[:, 1]))
    sin_t = np.sqrt(np.maximum(0.0, 1.0 - cos_t * cos_t))
    phi = 2 * math.pi * xi[:, 0]
    return np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], -1)


def single_scatter_albedo(nv, roughness, n_samples=1 << 17):
    """E_ss(n·v) = ∫ D V (n·l) dl, the specular's directional albedo at F0 = 1, by importance
    sampling D (estimator V (n·l) 4(v·h)/(n·h)). nv: (M,) -> (M,)."""
    a = roughness * roughness
    h = ggx_half_vectors(n_samples, a, seed=1)
    out = []
    for c in np.atleast_1d(np.asarray(nv, np.float64)):
        v = np.array([math.sqrt(max(0.0, 1 - c * c)), 0.0, c])
        vh = h @ v
        l = 2 * vh[:, None] * h - v
        ok = (l[:, 2] > 0) & (vh > 0)
        g = smith_visibility(np.maximum(l[:, 2], 0), c, a) * l[:, 2] * 4 * vh / h[:, 2]
        out.append(np.where(ok, g, 0.0).mean())
    return np.array(out)
