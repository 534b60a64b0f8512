"""The post chain of docs/post.md in numpy: firewall, reduce (Karis 2x2 average, then 13 taps), soft-knee
bright pass (its level 2 from the frame's 2x2 block means, then 13 taps), Gaussian bloom levels, bloom combine (summed coarse to fine), exposure (manual / auto with adaptation),
vignette, the seven tone mappers and the sRGB output.

One function per stage, named after the doc. Images are (H, W, 3) arrays, row 0 on top; pixel
(i, j) = column i, row j has its centre at continuous coordinates (i + 1/2, j + 1/2).
Everything is computed in **float64** (inputs are converted), so this is a reference for the
GPU's float32 passes; `run_chain` returns float64 images (write them as float32 EXR).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import cli
from . import schema as _schema
from .io import ToolError

# --------------------------------------------------------------------------------------------
# settings: the doc's [post] table
# --------------------------------------------------------------------------------------------

# the choices, defaults and ranges are the renderer's scene schema (pytools/scene_schema.json,
# `ibl schema`): the [post] table of src/scene/schema.rs
TONEMAPS = _schema.choices("post", "tonemap")
EXPOSURE_MODES = _schema.choices("post", "exposure")
BLOOM_MODES = _schema.choices("post", "bloom_mode")

# None: bloom_weights is derived ([1] * bloom_levels), vignette_image absent (no image)
DEFAULTS = {k: s.get("default") for k, s in _schema.table("post")["keys"].items()}


def post_settings(settings: dict | None = None) -> dict:
    """The [post] table with the schema's defaults filled in and checked against its types and
    ranges and the renderer's rules (ToolError "post.KEY: ..." on a bad key or value; a key
    given as None counts as absent). bloom_weights is returned as a list of L floats (not yet
    normalised), vignette_image as given (a path string, resolved by the caller) or None."""
    s = {k: (str(v) if isinstance(v, Path) else v) for k, v in (settings or {}).items() if v is not None}
    out = _schema.resolve_table("post", s)
    out.setdefault("vignette_image", None)
    return out


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------

LUMA = np.array([0.2126, 0.7152, 0.0722])


def luminance(c) -> np.ndarray:
    """Y(c) = 0.2126 r + 0.7152 g + 0.0722 b (Rec. 709) over the last axis."""
    c = np.asarray(c, dtype=np.float64)
    return c[..., 0] * LUMA[0] + c[..., 1] * LUMA[1] + c[..., 2] * LUMA[2]


def _img(F) -> np.ndarray:
    F = np.asarray(F, dtype=np.float64)
    if F.ndim != 3 or F.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) image, got shape {F.shape}")
    return F


def bilinear(F, x, y) -> np.ndarray:
    """The doc's S(F, p): bilinear sample at continuous coordinates (x, y) (arrays, broadcast
    together), clamp-to-edge texel indices. Returns (..., 3)."""
    F = _img(F)
    h, w = F.shape[:2]
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    xs, ys = x - 0.5, y - 0.5
    x0, y0 = np.floor(xs), np.floor(ys)
    fx, fy = (xs - x0)[..., None], (ys - y0)[..., None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    xa, xb = np.clip(x0, 0, w - 1), np.clip(x0 + 1, 0, w - 1)
    ya, yb = np.clip(y0, 0, h - 1), np.clip(y0 + 1, 0, h - 1)
    return ((1 - fx) * (1 - fy) * F[ya, xa] + fx * (1 - fy) * F[ya, xb]
            + (1 - fx) * fy * F[yb, xa] + fx * fy * F[yb, xb])


def _pixel_uv(w: int, h: int):
    """(u, v) = ((i + 1/2)/w, (j + 1/2)/h), each (h, w)."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    return np.broadcast_to(u[None, :], (h, w)), np.broadcast_to(v[:, None], (h, w))


# --------------------------------------------------------------------------------------------
# 1. firewall
# --------------------------------------------------------------------------------------------

def firewall(F):
    """A pixel with any NaN or ±Inf component becomes (0, 0, 0); remaining negative components
    become 0. Returns (F, n_nonfinite) with n_nonfinite = number of such pixels."""
    F = np.array(F, dtype=np.float64)      # a copy
    bad = ~np.isfinite(F).all(axis=-1)
    F[bad] = 0.0
    np.maximum(F, 0.0, out=F)
    return F, int(bad.sum())


# --------------------------------------------------------------------------------------------
# 2. reduce
# --------------------------------------------------------------------------------------------

_BOX_TAPS = {   # the five boxes of four taps (dx, dy) and their base weights
    "inner": (0.5, [(-1, -1), (1, -1), (-1, 1), (1, 1)]),
    "TL": (0.125, [(-2, -2), (0, -2), (-2, 0), (0, 0)]),
    "TR": (0.125, [(0, -2), (2, -2), (0, 0), (2, 0)]),
    "BL": (0.125, [(-2, 0), (0, 0), (-2, 2), (0, 2)]),
    "BR": (0.125, [(0, 0), (2, 0), (0, 2), (2, 2)]),
}


def reduce_size(w: int, h: int):
    """Size of the next level: (max(1, w // 2), max(1, h // 2))."""
    return max(1, w // 2), max(1, h // 2)


def _blocks(F):
    """The four texels of each 2x2 block of F (half size; an odd last column / row is left
    out, a 1-pixel-wide image uses its one column twice)."""
    F = _img(F)
    h, w = F.shape[:2]
    wo, ho = reduce_size(w, h)
    x0 = 2 * np.arange(wo)
    y0 = 2 * np.arange(ho)
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    return [F[ys][:, xs] for ys in (y0, y1) for xs in (x0, x1)]


def _karis(texels) -> np.ndarray:
    """The Karis average of equal-shaped images, weights 1 / (1 + Y) each."""
    num, den = 0.0, 0.0
    for t in texels:
        beta = 1.0 / (1.0 + luminance(t))[..., None]
        num = num + beta * t
        den = den + beta
    return num / den


def karis_reduce(F) -> np.ndarray:
    """R_1: the Karis average of each 2x2 block, pixel weights 1 / (1 + Y)."""
    return _karis(_blocks(F))


def reduce(F) -> np.ndarray:
    """One 13-tap reduction (half size): five boxes of four bilinear taps, base weights 0.5 and
    4 x 0.125 (levels k > 1 of both chains)."""
    F = _img(F)
    h, w = F.shape[:2]
    wo, ho = reduce_size(w, h)
    cx = (2 * np.arange(wo) + 1.0)[None, :]
    cy = (2 * np.arange(ho) + 1.0)[:, None]
    taps = {}
    for dx in (-2, -1, 0, 1, 2):
        for dy in (-2, -1, 0, 1, 2):
            if (dx % 2 == 0) == (dy % 2 == 0):   # {-2,0,2}^2 and {-1,1}^2: the 13 taps
                taps[dx, dy] = bilinear(F, cx + dx, cy + dy)
    out = np.zeros((ho, wo, 3))
    for base, offs in _BOX_TAPS.values():
        out += base * sum(taps[o] for o in offs) / 4.0
    return out


def reduce_chain(F, L: int) -> list:
    """[R_1, …, R_L]: R_1 = karis_reduce(F), R_k = reduce(R_{k-1})."""
    out = [karis_reduce(F)]
    for _ in range(1, L):
        out.append(reduce(out[-1]))
    return out


# --------------------------------------------------------------------------------------------
# 3. bright pass
# --------------------------------------------------------------------------------------------

def bright(R1, threshold: float, knee: float) -> np.ndarray:
    """B_1: soft-knee threshold in luminance on R_1."""
    R1 = _img(R1)
    T = float(threshold)
    K = knee * T + 1e-5
    y = luminance(R1)
    soft = np.clip(y - T + K, 0.0, 2.0 * K) ** 2 / (4.0 * K)
    return R1 * (np.maximum(soft, y - T) / np.maximum(y, 1e-5))[..., None]


def block_means(F) -> np.ndarray:
    """The mean of each 2x2 block of the raw frame F, each then firewalled: texel (i, j) is the
    bilinear sample at (2i + 1, 2j + 1), clamp to edge (2 * w_2 x 2 * h_2 of them, w_2 x h_2
    the size of level 2). A block with a NaN or Inf pixel is black."""
    F = _img(F)
    h, w = F.shape[:2]
    w2, h2 = reduce_size(*reduce_size(w, h))
    x = 2 * np.arange(2 * w2)
    y = 2 * np.arange(2 * h2)
    xs = (np.minimum(x, w - 1), np.minimum(x + 1, w - 1))
    ys = (np.minimum(y, h - 1), np.minimum(y + 1, h - 1))
    with np.errstate(invalid="ignore", over="ignore"):
        m = sum(F[yy][:, xx] for yy in ys for xx in xs) / 4.0
    return firewall(m)[0]


def quarter_bright(F, threshold: float, knee: float) -> np.ndarray:
    """B_2 straight from the raw frame F: the bright pass of the Karis average of the four
    block means each texel covers (weights 1 / (1 + Y) of a block's mean)."""
    M = block_means(F)
    return bright(_karis(M[dy::2, dx::2] for dy in (0, 1) for dx in (0, 1)), threshold, knee)


def bright_chain(F, L: int, threshold: float = 1.0, knee: float = 0.5) -> list:
    """[B_1, …, B_L] of the raw frame F: B_1 = bright(R_1), B_2 = quarter_bright(F) (not made
    from B_1), B_k = the 13-tap reduce applied to B_{k-1} for k > 2."""
    out = [bright(karis_reduce(firewall(F)[0]), threshold, knee)]
    for k in range(2, L + 1):
        out.append(quarter_bright(F, threshold, knee) if k == 2 else reduce(out[-1]))
    return out


# --------------------------------------------------------------------------------------------
# 4. bloom levels
# --------------------------------------------------------------------------------------------

def gaussian_weights(sigma: float) -> np.ndarray:
    """Taps t in [-r, r], r = ceil(3 sigma), weights exp(-t^2 / (2 sigma^2)) normalised to sum 1
    (sigma <= 0: the single tap [1])."""
    if sigma <= 0:
        return np.ones(1)
    r = math.ceil(3.0 * sigma)
    t = np.arange(-r, r + 1, dtype=np.float64)
    g = np.exp(-t * t / (2.0 * sigma * sigma))
    return g / g.sum()


def gaussian_blur(F, sigma: float) -> np.ndarray:
    """Separable Gaussian, horizontal then vertical, clamp-to-edge addressing."""
    F = _img(F)
    h, w = F.shape[:2]
    g = gaussian_weights(sigma)
    r = (len(g) - 1) // 2
    tmp = np.zeros_like(F)
    cols = np.arange(w)
    for t, a in zip(range(-r, r + 1), g):
        tmp += a * F[:, np.clip(cols + t, 0, w - 1)]
    out = np.zeros_like(F)
    rows = np.arange(h)
    for t, a in zip(range(-r, r + 1), g):
        out += a * tmp[np.clip(rows + t, 0, h - 1)]
    return out


def bloom_levels(F, L: int, sigma: float, start: int = 1, threshold: float = 1.0,
                 knee: float = 0.5) -> list:
    """[G_k0, …, G_{k0+L-1}] (k0 = start) of the raw frame F: G_k = gaussian_blur(B_k, sigma)
    with B_k from bright_chain(F, k0 + L - 1). The levels below k0 are reduced, not blurred."""
    B = bright_chain(F, start + L - 1, threshold, knee)
    return [gaussian_blur(b, sigma) for b in B[start - 1:]]


def bloom_span(w: int, h: int, s: dict):
    """(k0, L, chain) for a w×h frame: the bloom's finest level and level count, capped as the
    renderer caps them at the levels R_1 can be halved into (1 + floor(log2 max(w_1, h_1))),
    and the chains' length k0 + L - 1 (docs/post.md)."""
    w1, h1 = reduce_size(w, h)
    top = 1 + int(np.floor(np.log2(max(w1, h1))))
    k0 = min(max(int(s["bloom_start_level"]), 1), top)
    L = min(int(s["bloom_levels"]), top - k0 + 1)
    return k0, L, k0 + L - 1


# --------------------------------------------------------------------------------------------
# 5. bloom combine
# --------------------------------------------------------------------------------------------

def _texel_centres(w: int, h: int, wt: int, ht: int):
    """Continuous coordinates in a (wt × ht) image of the texel centres of a (w × h) image:
    (u·wt, v·ht) with (u, v) = ((i + 1/2)/w, (j + 1/2)/h), each (h, w)."""
    u, v = _pixel_uv(w, h)
    return u * wt, v * ht


def bloom_sums(G_list, weights) -> list:
    """[U_1, …, U_L], summed coarse to fine at the levels' own resolutions:
    U_L = â_L G_L, U_k = â_k G_k + S(U_{k+1}, (u_k w_{k+1}, v_k h_{k+1})), â_k = a_k / sum(a)."""
    a = np.asarray(weights, dtype=np.float64)
    if len(a) != len(G_list):
        raise ValueError(f"{len(a)} bloom weights for {len(G_list)} levels")
    a = a / a.sum()
    U = [None] * len(G_list)
    U[-1] = a[-1] * _img(G_list[-1])
    for k in range(len(G_list) - 2, -1, -1):
        G = _img(G_list[k])
        hk, wk = G.shape[:2]
        hn, wn = U[k + 1].shape[:2]
        U[k] = a[k] * G + bilinear(U[k + 1], *_texel_centres(wk, hk, wn, hn))
    return U


def bloom_image(G_list, weights, w: int, h: int) -> np.ndarray:
    """Bl (w×h) = S(U_1, (u w_1, v h_1)) with U_1 from bloom_sums (one bilinear tap per frame
    pixel; not the same as sum_k â_k S(G_k, …), bilinear of bilinear being a wider filter)."""
    U1 = bloom_sums(G_list, weights)[0]
    h1, w1 = U1.shape[:2]
    return bilinear(U1, *_texel_centres(w, h, w1, h1))


def bloom_combine(F, G_list, weights, strength: float, mode: str):
    """Returns (C, Bl): Bl = bloom_image(G_list, weights, w, h), C = F + s Bl ('add') or (1 - s) F + s Bl
    ('energy-conserving'). G_list None or empty: no bloom, C = F and Bl = 0."""
    F = _img(F)
    h, w = F.shape[:2]
    if not G_list:
        return F.copy(), np.zeros_like(F)
    Bl = bloom_image(G_list, weights, w, h)
    s = float(strength)
    if mode == "add":
        C = F + s * Bl
    elif mode == "energy-conserving":
        C = (1.0 - s) * F + s * Bl
    else:
        raise ValueError(f"unknown bloom mode {mode!r} (expected add or energy-conserving)")
    return C, Bl


# --------------------------------------------------------------------------------------------
# 6. exposure
# --------------------------------------------------------------------------------------------

def log_average_luminance(R1) -> float:
    """L_avg = exp(mean over R_1 texels of ln(1e-4 + Y))."""
    return float(np.exp(np.mean(np.log(1e-4 + luminance(_img(R1))))))


def adapt(prev_adapted: float | None, L_avg: float, adapt_speed: float, fps: float) -> float:
    """One step of the adaptation: L_adapted(0) = L_avg(0) (prev_adapted None), then
    L + (L_avg - L) (1 - exp(-adapt_speed / fps))."""
    if prev_adapted is None:
        return float(L_avg)
    return float(prev_adapted + (L_avg - prev_adapted) * (1.0 - math.exp(-adapt_speed / fps)))


def adapt_sequence(L_avgs, adapt_speed: float, fps: float) -> list:
    """L_adapted(f) for a sequence of log-average luminances."""
    out, prev = [], None
    for L in L_avgs:
        prev = adapt(prev, L, adapt_speed, fps)
        out.append(prev)
    return out


def exposure_scale(mode: str, ev: float, key: float = 0.18,
                   L_adapted: float | None = None) -> float:
    """k: manual 2^ev; auto key / L_adapted · 2^ev."""
    if mode == "manual":
        return float(2.0 ** ev)
    if mode == "auto":
        if L_adapted is None:
            raise ValueError("auto exposure needs L_adapted")
        return float(key / L_adapted * 2.0 ** ev)
    raise ValueError(f"unknown exposure mode {mode!r} (expected manual or auto)")


def exposure_sequence(L_avgs, settings: dict | None = None, fps: float = 30.0) -> list:
    """[(L_adapted, k)] per frame of a sequence with the given [post] settings."""
    s = post_settings(settings)
    return [(La, exposure_scale(s["exposure"], s["ev"], s["key"], La))
            for La in adapt_sequence(L_avgs, s["adapt_speed"], fps)]


# --------------------------------------------------------------------------------------------
# 7. vignette + exposure
# --------------------------------------------------------------------------------------------

def vignette_image(path, w: int, h: int) -> np.ndarray:
    """(h, w) factors M of docs/post.md §7: the PNG's code values / 255 (mean of its colour
    channels, alpha ignored), bilinear S at (u·W_m, v·H_m)."""
    import matplotlib.image as mpimg
    try:
        m = np.asarray(mpimg.imread(str(path)), np.float64)   # 8-bit PNG -> code / 255
    except (OSError, ValueError, SyntaxError) as exc:
        raise ToolError(f"{path}: cannot read PNG ({exc})") from None
    if m.ndim == 3:
        m = m[..., :3].mean(axis=2) if m.shape[2] >= 3 else m[..., 0]
    hm, wm = m.shape
    u, vv = _pixel_uv(w, h)
    img = np.repeat(m[..., None], 3, axis=2)
    return bilinear(img, u * wm, vv * hm)[..., 0]


def vignette_factor(w: int, h: int, v: float, image=None) -> np.ndarray:
    """(h, w) array (1 - v r^2)·M, r = |(u, v) - (1/2, 1/2)| / sqrt(1/2); M = 1 or the image."""
    u, vv = _pixel_uv(w, h)
    r2 = ((u - 0.5) ** 2 + (vv - 0.5) ** 2) / 0.5
    f = 1.0 - float(v) * r2
    return f if image is None else f * vignette_image(image, w, h)


def expose(C, k: float, vignette: float, image=None) -> np.ndarray:
    """X = k · C · (1 - v r^2) · M."""
    C = _img(C)
    h, w = C.shape[:2]
    return float(k) * C * vignette_factor(w, h, vignette, image)[..., None]


# --------------------------------------------------------------------------------------------
# 8. tone mappers (display linear, clamped to [0, 1])
# --------------------------------------------------------------------------------------------

def _by_luminance(X, Ld_of_L):
    L = luminance(X)
    safe = np.where(L > 0, L, 1.0)
    ratio = np.where(L > 0, Ld_of_L(safe) / safe, 0.0)
    return X * ratio[..., None]


def tonemap_reinhard(X):
    return _by_luminance(X, lambda L: L / (1.0 + L))


def tonemap_reinhard_extended(X, white_point: float = 4.0):
    Lw2 = float(white_point) ** 2
    return _by_luminance(X, lambda L: L * (1.0 + L / Lw2) / (1.0 + L))


_HABLE = {"A": 0.15, "B": 0.50, "C": 0.10, "D": 0.20, "E": 0.02, "F": 0.30}


def hable_curve(x):
    """Uncharted 2 f(x) = (x(Ax + CB) + DE) / (x(Ax + B) + DF) - E/F."""
    A, B, C, D, E, F = (_HABLE[k] for k in "ABCDEF")
    x = np.asarray(x, dtype=np.float64)
    return (x * (A * x + C * B) + D * E) / (x * (A * x + B) + D * F) - E / F


def tonemap_hable(X):
    return hable_curve(2.0 * np.asarray(X, np.float64)) / hable_curve(11.2)


def tonemap_aces(X):
    X = np.asarray(X, dtype=np.float64)
    return X * (2.51 * X + 0.03) / (X * (2.43 * X + 0.59) + 0.14)


def tonemap_pbr_neutral(X):
    start, desat = 0.76, 0.15
    X = np.asarray(X, dtype=np.float64)
    x = X.min(axis=-1, keepdims=True)
    offset = np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    c = X - offset
    p = c.max(axis=-1, keepdims=True)
    d = 1.0 - start
    psafe = np.where(p < start, 1.0, p)          # only used where p >= start (> 0)
    p_new = 1.0 - d * d / (psafe + d - start)
    cc = c * p_new / psafe
    g = 1.0 - 1.0 / (desat * (psafe - p_new) + 1.0)
    return np.where(p < start, c, cc * (1.0 - g) + p_new * g)


AGX_M_2020 = np.array([[0.6274, 0.3293, 0.0433], [0.0691, 0.9195, 0.0113],
                       [0.0164, 0.0880, 0.8956]])
AGX_M_709 = np.array([[1.6605, -0.5876, -0.0728], [-0.1246, 1.1329, -0.0083],
                      [-0.0182, -0.1006, 1.1187]])
AGX_M_INSET = np.array([[0.856627153315983, 0.0951212405381588, 0.0482516061458583],
                        [0.137318972929847, 0.761241990602591, 0.101439036467562],
                        [0.11189821299995, 0.0767994186031903, 0.811302368396859]])
AGX_M_OUTSET = np.array([[1.1271005818144368, -0.11060664309660323, -0.016493938717834573],
                         [-0.1413297634984383, 1.157823702216272, -0.016493938717834257],
                         [-0.14132976349843826, -0.11060664309660294, 1.2519364065950405]])


def _mat(M, c):
    return c @ M.T          # out_i = sum_j M_ij in_j over the last axis


def tonemap_agx(X):
    c = _mat(AGX_M_INSET, _mat(AGX_M_2020, np.asarray(X, dtype=np.float64)))
    c = np.clip((np.log2(np.maximum(c, 1e-10)) + 12.47393) / 16.5, 0.0, 1.0)
    c = (((((15.5 * c - 40.14) * c + 31.96) * c - 6.868) * c + 0.4298) * c + 0.1191) * c - 0.00232
    c = _mat(AGX_M_OUTSET, c)
    c = np.maximum(c, 0.0) ** 2.2
    return _mat(AGX_M_709, c)


def tonemap(X, name: str, white_point: float = 4.0) -> np.ndarray:
    """D = T(X) for one of TONEMAPS, clamped to [0, 1]."""
    X = np.asarray(X, dtype=np.float64)
    if name == "linear":
        D = X
    elif name == "reinhard":
        D = tonemap_reinhard(X)
    elif name == "reinhard-extended":
        D = tonemap_reinhard_extended(X, white_point)
    elif name == "hable":
        D = tonemap_hable(X)
    elif name == "aces":
        D = tonemap_aces(X)
    elif name == "pbr-neutral":
        D = tonemap_pbr_neutral(X)
    elif name == "agx":
        D = tonemap_agx(X)
    else:
        raise ValueError(f"unknown tone mapper {name!r} (expected one of {', '.join(TONEMAPS)})")
    return np.clip(D, 0.0, 1.0)


# --------------------------------------------------------------------------------------------
# 9. output
# --------------------------------------------------------------------------------------------

def srgb_encode(x) -> np.ndarray:
    """sRGB OETF: 12.92 x for x <= 0.0031308, else 1.055 x^(1/2.4) - 0.055 (x clamped to
    [0, 1] first)."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1.0 / 2.4) - 0.055)


def to_png8(D) -> np.ndarray:
    """frame.png's code values: round(255 · sRGB(D)) as uint8 (half-way rounds up)."""
    return np.floor(255.0 * srgb_encode(D) + 0.5).astype(np.uint8)


def write_png(path, rgb8: np.ndarray) -> None:
    """Write an (H, W, 3) uint8 image as an 8-bit RGB PNG (zlib only, no extra dependency)."""
    import struct
    import zlib
    rgb8 = np.ascontiguousarray(rgb8, dtype=np.uint8)
    h, w = rgb8.shape[:2]
    raw = b"".join(b"\x00" + rgb8[j].tobytes() for j in range(h))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"sRGB", b"\x00") + chunk(b"IDAT", zlib.compress(raw, 6))
           + chunk(b"IEND", b""))
    try:
        with open(path, "wb") as f:
            f.write(png)
    except OSError as exc:
        raise ToolError(f"{path}: cannot write: {exc.strerror or exc}") from None


# --------------------------------------------------------------------------------------------
# the whole chain
# --------------------------------------------------------------------------------------------

def run_chain(F, settings: dict | None = None, prev_adapted: float | None = None,
              fps: float = 30.0) -> dict:
    """Apply the chain to an HDR frame F with the [post] settings (doc defaults for missing
    keys). prev_adapted: L_adapted of the previous frame of a sequence (None: first frame).

    Returns a dict with the stage images (float64): "firewall", "reduce" (list R_1..R_L),
    "bright" (B_1) and "bloom_levels" (list G_k0..G_{k0+L-1}) and "bloom" (Bl) when bloom is on (None /
    [] otherwise), "combined" (C), "vignette" (the (h, w) factor), "exposed" (X), "tonemap" (D),
    "png" (uint8 code values); and the scalars "non_finite_pixels", "log_average_luminance",
    "adapted_luminance", "exposure_scale", plus "settings" (the completed table).

    L_adapted is tracked in manual mode too (it does not change k there)."""
    s = post_settings(settings)
    Ff, n_bad = firewall(F)
    h, w = Ff.shape[:2]
    # k0 and L are capped at the levels R_1 can be halved into (docs/post.md)
    k0, L, chain = bloom_span(w, h, s)
    if (k0, L) != (s["bloom_start_level"], s["bloom_levels"]):
        s = dict(s, bloom_start_level=k0, bloom_levels=L, bloom_weights=list(s["bloom_weights"])[:L])
    R = reduce_chain(Ff, chain)
    if s["bloom"]:
        B1 = bright(R[0], s["bloom_threshold"], s["bloom_knee"])
        G = bloom_levels(F, L, s["bloom_radius"], k0, s["bloom_threshold"], s["bloom_knee"])
        C, Bl = bloom_combine(Ff, G, s["bloom_weights"], s["bloom_strength"], s["bloom_mode"])
    else:
        B1, G, Bl, C = None, [], None, Ff.copy()
    L_avg = log_average_luminance(R[0])
    L_adapted = adapt(prev_adapted, L_avg, s["adapt_speed"], fps)
    k = exposure_scale(s["exposure"], s["ev"], s["key"], L_adapted)
    vig = vignette_factor(w, h, s["vignette"], s["vignette_image"])
    X = k * C * vig[..., None]
    D = tonemap(X, s["tonemap"], s["white_point"])
    return {"firewall": Ff, "non_finite_pixels": n_bad, "reduce": R, "bright": B1,
            "bloom_levels": G, "bloom": Bl, "combined": C, "log_average_luminance": L_avg,
            "adapted_luminance": L_adapted, "exposure_scale": k, "vignette": vig,
            "exposed": X, "tonemap": D, "png": to_png8(D), "settings": s}


def stage_files(result: dict) -> dict:
    """{file name: image} as `ibl render --dump-stages` writes them, plus post.exr
    (= stage_tonemap). stage_bloom.exr holds the stage's output C (F + s·Bl, or F without
    bloom), as the renderer dumps it; stage_bright and stage_bloom_k only with bloom on."""
    out = {"stage_firewall.exr": result["firewall"]}
    for k, R in enumerate(result["reduce"], 1):
        out[f"stage_reduce_{k}.exr"] = R
    if result["bright"] is not None:
        out["stage_bright.exr"] = result["bright"]
        for k, G in enumerate(result["bloom_levels"], result["settings"]["bloom_start_level"]):
            out[f"stage_bloom_{k}.exr"] = G
    out["stage_bloom.exr"] = result["combined"]
    out["stage_exposed.exr"] = result["exposed"]
    out["stage_tonemap.exr"] = result["tonemap"]
    out["post.exr"] = result["tonemap"]
    return out


def post_json(result: dict) -> dict:
    """The scalars as frame.json's "post" object."""
    return {"non_finite_pixels": result["non_finite_pixels"],
            "log_average_luminance": result["log_average_luminance"],
            "adapted_luminance": result["adapted_luminance"],
            "exposure_scale": result["exposure_scale"], "settings": result["settings"]}


# --------------------------------------------------------------------------------------------
# `python -m pytools post FRAME --scene SCENE --out DIR`
# --------------------------------------------------------------------------------------------

def scene_post_table(scene_path) -> tuple[dict, float]:
    """([post] table resolved with the schema's defaults, vignette_image joined onto the scene's
    folder; [animation] fps) of a renderer TOML scene."""
    import os
    import tomllib
    path = Path(scene_path)
    try:
        with open(path, "rb") as f:
            data = tomllib.load(f)
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ToolError(f"{path}: not valid TOML: {exc}") from None
    base = os.path.dirname(os.fspath(path))
    post = _schema.resolve_table("post", data.get("post"), path=path, base=base)
    post.setdefault("vignette_image", None)
    anim = _schema.resolve_table("scene_animation", data.get("animation"), "animation", path=path)
    return post, float(anim["fps"])


def run_post(frame_path, out_dir, scene=None, prev_adapted=None, fps=None, log=print) -> dict:
    """Read FRAME (EXR/HDR), apply the chain with the scene's [post] settings, write the stage
    files, post.exr, frame.png and post.json (the "post" object of frame.json) into out_dir."""
    import json
    from pathlib import Path

    from .io import read_image, write_exr
    settings, scene_fps = scene_post_table(scene) if scene else ({}, 30.0)
    fps = scene_fps if fps is None else float(fps)
    if not (math.isfinite(fps) and fps > 0):
        raise ToolError(f"--fps must be a positive number, got {fps}")
    F = read_image(frame_path)
    res = run_chain(F, settings, prev_adapted=prev_adapted, fps=fps)
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ToolError(f"{out}: cannot create folder: {exc.strerror or exc}") from None
    for name, img in stage_files(res).items():
        write_exr(out / name, img.astype(np.float32))
    write_png(out / "frame.png", res["png"])
    (out / "post.json").write_text(json.dumps(post_json(res), indent=1))
    log(f"wrote {out}/post.exr, frame.png, post.json and {len(stage_files(res)) - 1} stage files "
        f"(L_avg {res['log_average_luminance']:.4g}, k {res['exposure_scale']:.4g})")
    return res


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_post(a):
    run_post(a.frame, a.out, scene=a.scene, prev_adapted=a.prev_adapted, fps=a.fps, log=cli.log)
    return 0


def add_arguments(sub):
    """The post subcommand of `python -m pytools`."""
    s = sub.add_parser("post", help="apply the post chain of docs/post.md in numpy to an HDR "
                       "frame: stage_*.exr, post.exr, frame.png, post.json")
    s.add_argument("frame", help="HDR frame (EXR or .hdr), e.g. the renderer's frame.exr")
    s.add_argument("--scene", help="scene TOML whose [post] table is used (default: the doc's "
                                   "defaults)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--prev-adapted", type=float, default=None,
                   help="adapted luminance of the previous frame of a sequence (default: none, "
                        "the first frame)")
    s.add_argument("--fps", type=float, default=None,
                   help="frame rate for the adaptation (default: the scene's [animation] fps, "
                        "else 30)")
    s.set_defaults(fn=cmd_post)
