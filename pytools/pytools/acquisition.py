"""Bracketed exposures -> HDR radiance map (docs/dissertation.md, §5.2.1.1; Debevec & Malik 1997,
Robertson 2003).

Model. Pixel i of exposure j records the code Z_ij = f(E_i t_j) of the irradiance E_i times the
exposure time t_j, through an unknown monotone response f (per channel). With the inverse
response I = f⁻¹ and g = ln I (Debevec's g), each unsaturated exposure gives an estimate
X_ij = I(Z_ij) / t_j of E_i, and ln E_i = g(Z_ij) − ln t_j.

Response recovery.
- Debevec & Malik: on chosen sample pixels (see `select_samples`), solve in the least-squares
  sense
      Σ_ij [w(Z_ij) (g(Z_ij) − ln E_i − ln t_j)]² + Σ_z [λ w(z) g''(z)]²,  g(z_mid) = 0,
  with the hat weight w(z) = min(z − z_min, z_max − z) + 1 and g'' the second difference.
- Robertson (default): start from Debevec's curve and alternate, over many pixels,
      E_i  = Σ_j w_ij t_j I(Z_ij) / Σ_j w_ij t_j²          (maximum likelihood, Var(q) ∝ 1/w)
      I(m) = mean of E_i t_j over the (i, j) with Z_ij = m  (each code level's mean exposure)
  with each pixel weighted by the rarity of its irradiance and a smoothness term on ln I
  (`robertson_response` says why both are needed).
Curves are per channel, each fixed by I(z_mid) = 1 (g(z_mid) = 0): the camera's own white
balance at mid-grey is kept, since the exposures cannot tell a channel's scale.

Merge. Inverse-variance weighting of the per-exposure estimates:
    E_i = Σ_j w_ij X_ij / Σ_j w_ij,   w_ij = taper(Z_ij) · t_j² / v(Z_ij)
where v(z) is the variance of the sensor exposure q = E t at code z (read, shot and
quantisation noise, film grain), measured from the data: the residuals I(Z_ij) − E_i t_j of a
first merge, binned by code and corrected for each exposure's own share of E_i. Since
Var(X_ij) = v(Z_ij) / t_j², long exposures of the same code count t² more: that is what the
plain hat weight misses. Codes at the ends (clipped: z ≤ z_min + 1 or z ≥ z_max − 1, by
default) get no weight, and the taper falls linearly to 0 over the last 8 codes so that
nothing jumps where a pixel leaves the range.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

from . import cli
from . import io as pio
from .io import ToolError, check_hdr_out

ZMAX = 255
ZMID = 128
REC709 = np.array([0.2126, 0.7152, 0.0722])


def _noop(*a):
    pass


# --------------------------------------------------------------------------------------------
# input: LDR frames and shooting lists
# --------------------------------------------------------------------------------------------

# Bounds of one assemble (docs/reliability.md, "pytools"): a bracket is 3-20 exposures; the
# merge holds every exposure as codes and floats, about 40 bytes a pixel an exposure, so the
# pixels of all exposures together are held to 2^26 (a 12-exposure 16 Mpx bracket fits);
# response recovery solves a dense system over the samples (Debevec: samples x exposures rows).
MAX_EXPOSURES = 64
MAX_BRACKET_PIXELS = 1 << 26
MAX_SAMPLES = 4096


def ldr_size(path) -> tuple[int, int]:
    """(width, height) from the image's header, without decoding its pixels."""
    from PIL import Image, UnidentifiedImageError
    import warnings
    path = pio.require_file(path)
    try:
        with warnings.catch_warnings():   # our budget (check_bracket) decides, not Pillow's
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                return im.size
    except UnidentifiedImageError:
        raise ToolError(f"{path}: not an image Pillow can read") from None
    except (OSError, Image.DecompressionBombError) as exc:
        raise ToolError(f"{path}: cannot read: {exc}") from None


def check_bracket(paths) -> None:
    """The bracket fits the budget, read from the headers before any pixel is decoded."""
    if len(paths) > MAX_EXPOSURES:
        raise ToolError(f"{len(paths)} exposures, more than {MAX_EXPOSURES} (a bracket is 3-20)")
    total = 0
    for p in paths:
        w, h = ldr_size(p)
        total += w * h
        if total > MAX_BRACKET_PIXELS:
            raise ToolError(f"{p}: the exposures reach {total} pixels together, over the budget "
                            f"of {MAX_BRACKET_PIXELS} (reduce them first)")


def read_ldr(path) -> np.ndarray:
    """An 8-bit image (PNG, JPEG, TIFF … via Pillow) -> (H, W, 3) uint8."""
    from PIL import Image, UnidentifiedImageError
    path = pio.require_file(path)
    try:
        with Image.open(path) as im:
            if im.mode not in ("RGB", "RGBA", "L", "P", "LA"):
                raise ToolError(f"{path}: unsupported image mode {im.mode} (expected 8-bit "
                                "RGB or grey)")
            a = np.asarray(im.convert("RGB"))
    except UnidentifiedImageError:
        raise ToolError(f"{path}: not an image Pillow can read") from None
    except OSError as exc:
        raise ToolError(f"{path}: cannot read: {exc}") from None
    return np.ascontiguousarray(a, dtype=np.uint8)


def parse_exposure_list(path) -> tuple[list[Path], np.ndarray]:
    """Debevec's shooting list (HDRShop `*.hdr_image_list.txt`) -> (image paths, exposure times).

    Lines: `FILE INV_SHUTTER [F_STOP [GAIN_DB [ND]]]`; `#` starts a comment; a line holding
    one number (the image count) is checked against the rows. The exposure is
    t = (1/INV_SHUTTER) · (N₀/N)² · 2^(gain/3): f-stop N quarters it per doubling (N₀: the
    first row's), gain doubles it every 3 dB. File names are relative to the list's folder."""
    path = Path(path)
    text = pio.read_input(path, "a shooting list", "text_bytes").decode("utf-8", errors="replace")
    files, times, count, n0 = [], [], None, None
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        if len(parts) == 1:
            try:
                count = int(parts[0])
                continue
            except ValueError:
                raise ToolError(f"{path}:{k}: expected 'FILE 1/SHUTTER …', got {raw.strip()!r}")\
                    from None
        try:
            nums = [float(x) for x in parts[1:5]]
        except ValueError:
            raise ToolError(f"{path}:{k}: bad number in {raw.strip()!r}") from None
        inv = nums[0]
        fstop = nums[1] if len(nums) > 1 else None
        gain = nums[2] if len(nums) > 2 else 0.0
        nd = nums[3] if len(nums) > 3 else 0.0
        if inv <= 0 or (fstop is not None and fstop <= 0):
            raise ToolError(f"{path}:{k}: 1/shutter and f-stop must be > 0")
        if nd != 0:
            raise ToolError(f"{path}:{k}: ND filters ({nd:g}) are not supported (their "
                            "density is not in the list)")
        if fstop is not None and n0 is None:
            n0 = fstop
        t = 1.0 / inv
        if fstop is not None:
            t *= (n0 / fstop) ** 2
        t *= 2.0 ** (gain / 3.0)
        files.append(path.parent / parts[0])
        times.append(t)
        if len(files) > MAX_EXPOSURES:
            raise ToolError(f"{path}:{k}: more than {MAX_EXPOSURES} exposures (a bracket is 3-20)")
    if not files:
        raise ToolError(f"{path}: no exposures listed")
    if count is not None and count != len(files):
        raise ToolError(f"{path}: says {count} images but lists {len(files)}")
    return files, np.array(times)


def load_exposures(paths, times, mask_color=None, log=_noop):
    """-> (Z (P, H, W, 3) uint8, t (P,) sorted ascending, valid (P, H, W) bool).

    valid is False where a frame holds the mask colour (e.g. the memorial scans' pure blue
    (0, 0, 255) borders)."""
    paths = [Path(p) for p in paths]
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if len(paths) < 2:
        raise ToolError(f"need at least 2 exposures, got {len(paths)}")
    if len(times) != len(paths):
        raise ToolError(f"{len(paths)} image{'s' * (len(paths) != 1)} but {len(times)} exposure "
                        f"time{'s' * (len(times) != 1)}")
    if not np.all(np.isfinite(times)) or np.any(times <= 0):
        raise ToolError("exposure times must be finite and > 0")
    for p in paths:
        if not p.is_file():
            raise ToolError(f"{p}: no such file")
    frames = []
    for p in paths:
        z = read_ldr(p)
        if frames and z.shape != frames[0].shape:
            raise ToolError(f"{p}: size {z.shape[1]}x{z.shape[0]} differs from "
                            f"{paths[0]}'s {frames[0].shape[1]}x{frames[0].shape[0]}")
        frames.append(z)
    order = np.argsort(times, kind="stable")
    Z = np.stack([frames[k] for k in order])
    t = times[order]
    if len(np.unique(t)) < 2:
        raise ToolError("all exposure times are equal: nothing to recover a response from")
    valid = np.ones(Z.shape[:3], bool)
    if mask_color is not None:
        valid = ~np.all(Z == np.asarray(mask_color, np.uint8), axis=-1)
        log(f"mask colour {tuple(mask_color)}: {int((~valid).sum())} of {valid.size} "
            "frame pixels ignored")
    usable = (Z > 1) & (Z < ZMAX - 1) & valid[..., None]
    if not usable.any():
        seen = valid[..., None] & np.ones(Z.shape, bool)
        if np.all(Z[seen] >= ZMAX - 1):
            raise ToolError(f"all {len(t)} images are saturated (every pixel at code "
                            f"{ZMAX - 1}-{ZMAX}): nothing to recover")
        if np.all(Z[seen] <= 1):
            raise ToolError(f"all {len(t)} images are black (every pixel at code 0-1)")
        raise ToolError("no usable pixel: every pixel of every image is saturated, black or "
                        "masked")
    return Z, t, valid


# --------------------------------------------------------------------------------------------
# alignment: median threshold bitmaps (Ward 2003), integer shifts
# --------------------------------------------------------------------------------------------

def _grey(z):
    z = z.astype(np.float64)
    return (54 * z[..., 0] + 183 * z[..., 1] + 19 * z[..., 2]) / 256


def _mtb(grey, valid, noise=4.0):
    med = np.median(grey[valid]) if valid.any() else 0.0
    return grey > med, (np.abs(grey - med) > noise) & valid


def _shifted(a, dx, dy, fill=False):
    """a shifted by (dx, dy) pixels (content moves right/down), uncovered area = fill."""
    out = np.full_like(a, fill)
    h, w = a.shape[:2]
    if abs(dx) >= w or abs(dy) >= h:
        return out
    ys, yd = (slice(0, h - dy), slice(dy, h)) if dy >= 0 else (slice(-dy, h), slice(0, h + dy))
    xs, xd = (slice(0, w - dx), slice(dx, w)) if dx >= 0 else (slice(-dx, w), slice(0, w + dx))
    out[yd, xd] = a[ys, xs]
    return out


def _xcorr(a, b, S):
    """c[dy + S, dx + S] = Σ_p a(p) b(p − (dx, dy)) for |dx|, |dy| ≤ S (zero outside)."""
    H, W = a.shape
    fh, fw = H + S, W + S                     # enough padding: no wrap-around within ±S
    fa = np.fft.rfft2(a, (fh, fw))
    fb = np.fft.rfft2(b, (fh, fw))
    c = np.fft.irfft2(fa * np.conj(fb), (fh, fw))
    c = np.roll(np.roll(c, S, axis=0), S, axis=1)
    return c[:2 * S + 1, :2 * S + 1]


def mtb_scores(ref_grey, grey, S, ref_valid=None, valid=None):
    """(2S+1, 2S+1) share of differing median-threshold bits when `grey` moves by (dx, dy)
    onto `ref_grey`, at [dy + S, dx + S] (Ward's bitmaps: each image split at its own median,
    so exposure-invariant; pixels within 4 codes of the median and masked pixels are left
    out). Every shift at once by FFT correlation: agreements − disagreements and the count of
    pixels both bitmaps keep. Shifts that keep under a quarter of the best overlap: inf.
    -> (scores, compared pixel counts)."""
    ones = np.ones(grey.shape, bool)
    ta, ea = _mtb(ref_grey, ones if ref_valid is None else ref_valid)
    tb, eb = _mtb(grey, ones if valid is None else valid)
    sa = np.where(ea, np.where(ta, 1.0, -1.0), 0.0)
    sb = np.where(eb, np.where(tb, 1.0, -1.0), 0.0)
    agree = _xcorr(sa, sb, S)
    both = np.maximum(_xcorr(ea.astype(np.float64), eb.astype(np.float64), S), 0.0)
    enough = both > 0.25 * max(float(both.max()), 1.0)
    return np.where(enough, (1.0 - agree / np.maximum(both, 1.0)) / 2, np.inf), both


def _argmin_shift(score, S):
    d = np.arange(-S, S + 1)
    score = score + 1e-9 * (np.abs(d)[:, None] + np.abs(d)[None, :])   # ties: smaller shift
    jy, jx = np.unravel_index(np.argmin(score), score.shape)
    return int(jx - S), int(jy - S)


def _max_shift(shape, max_shift):
    return int(max(0, min(max_shift, min(shape) // 2 - 1)))


def mtb_offset(ref_grey, grey, max_shift=32, ref_valid=None, valid=None):
    """Integer (dx, dy) that moves `grey` onto `ref_grey` (`mtb_scores`' best shift): Ward's
    median threshold bitmaps compared at every shift, instead of his coarse-to-fine search
    (which small or dark frames lead astray)."""
    S = _max_shift(grey.shape, max_shift)
    return _argmin_shift(mtb_scores(ref_grey, grey, S, ref_valid, valid)[0], S)


def align_exposures(Z, valid, max_shift=32, log=_noop):
    """Shift every frame onto the middle exposure (integer pixels); uncovered pixels become
    invalid. -> (Z, valid, offsets [(dx, dy)]).

    From the middle outwards, frame j's shift o minimises the sum of its `mtb_scores` against
    the middle frame (at o) and against its neighbour towards the middle, already placed at
    o_n (at o − o_n): the neighbour looks alike even where the first and last frames share
    few bits, the middle frame keeps errors from adding up along the chain. A shift other
    than the neighbour's must win by three standard errors."""
    P = len(Z)
    ref = P // 2
    S = _max_shift(Z.shape[1:3], max_shift)
    grey = [_grey(z) for z in Z]
    offsets = [(0, 0)] * P
    def var(p, n):        # variance of a share of differing bits p over n pixels
        q = np.clip(np.where(np.isfinite(p), p, 0.0), 0.0, 1.0)
        return q * (1 - q) / np.maximum(n, 1.0)

    for j in list(range(ref - 1, -1, -1)) + list(range(ref + 1, P)):
        n = j + 1 if j < ref else j - 1
        score, cnt = mtb_scores(grey[ref], grey[j], S, valid[ref], valid[j])
        v = var(score, cnt)
        if n != ref:
            pair, pcnt = mtb_scores(grey[n], grey[j], S, valid[n], valid[j])
            ox, oy = offsets[n]
            moved = np.full_like(pair, np.inf)    # pair indexed by o − o_n
            mvar = np.zeros_like(pair)
            ys = slice(max(0, oy), min(2 * S + 1, 2 * S + 1 + oy))
            xs = slice(max(0, ox), min(2 * S + 1, 2 * S + 1 + ox))
            yp = slice(max(0, -oy), min(2 * S + 1, 2 * S + 1 - oy))
            xp = slice(max(0, -ox), min(2 * S + 1, 2 * S + 1 - ox))
            moved[ys, xs] = pair[yp, xp]
            mvar[ys, xs] = var(pair, pcnt)[yp, xp]
            score, v = score + moved, v + mvar
        best = _argmin_shift(score, S)
        # a tripod drifts slowly: keep the neighbour's shift unless another one is better by
        # three standard errors of the shares (dark frames have few bits and chance minima)
        k0 = (offsets[n][1] + S, offsets[n][0] + S)
        kb = (best[1] + S, best[0] + S)
        if np.isfinite(score[k0]) and score[k0] - score[kb] < 3 * np.sqrt(v[k0] + v[kb]):
            best = offsets[n]
        offsets[j] = best
    Z, valid = Z.copy(), valid.copy()
    for j, (dx, dy) in enumerate(offsets):
        if dx or dy:
            Z[j] = _shifted(Z[j], dx, dy, 0)
            valid[j] = _shifted(valid[j], dx, dy, False)
    log("alignment (dx, dy) per frame, shortest first: " + " ".join(f"({x},{y})"
                                                                      for x, y in offsets))
    return Z, valid, offsets


# --------------------------------------------------------------------------------------------
# weights
# --------------------------------------------------------------------------------------------

def hat_weight(z, zmin=0, zmax=ZMAX):
    """Debevec & Malik's hat: z − z_min below the middle, z_max − z above (+1 so that the
    smoothness term also reaches the end codes)."""
    z = np.asarray(z, dtype=np.float64)
    return np.minimum(z - zmin, zmax - z) + 1.0


def taper_weight(lo=2, hi=ZMAX - 2, ramp=8):
    """(256,) merge taper: 0 at clipped codes (< lo or > hi), rising linearly over `ramp`
    codes to 1 in the well-exposed middle."""
    z = np.arange(ZMAX + 1, dtype=np.float64)
    w = np.clip(np.minimum(z - lo + 1, hi - z + 1) / ramp, 0.0, 1.0)
    return w


# --------------------------------------------------------------------------------------------
# sample pixels and Debevec & Malik's solve
# --------------------------------------------------------------------------------------------

def _local_range(a, r=1):
    """max − min over the (2r+1)² neighbourhood (edges replicated)."""
    p = np.pad(a, r, mode="edge")
    h, w = a.shape
    mx = np.full(a.shape, -np.inf)
    mn = np.full(a.shape, np.inf)
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            s = p[dy:dy + h, dx:dx + w]
            mx = np.maximum(mx, s)
            mn = np.minimum(mn, s)
    return mx - mn


def select_samples(Z, valid, n=256, seed=0):
    """Pixels for the Debevec & Malik solve, per channel -> (3, n) flat pixel indices.

    Chosen as the paper advises (smooth regions, a spread of radiances), automatically:
    1. candidates are unmasked in every frame and flat: the 3×3 code range, largest over the
       frames and channels, is in the lowest half (flat pixels keep their code when
       registration or the lens blur moves them by a pixel);
    2. per channel, the candidates are spread evenly over s_i = Σ_j Z_ij (a monotone proxy for
       ln E_i, since every Z_ij grows with E_i): n targets evenly spaced from the smallest to
       the largest s, each taking the candidate nearest to it (seeded random among ties), so
       dark and bright pixels are as many as middling ones and every code is constrained."""
    P, H, W, _ = Z.shape
    ok = valid.all(axis=0)
    rng_all = np.zeros((H, W))
    for j in range(P):
        for c in range(3):
            rng_all = np.maximum(rng_all, _local_range(Z[j, ..., c].astype(np.float64)))
    flat_ok = ok & (rng_all <= np.median(rng_all[ok]) if ok.any() else ok)
    cand = np.flatnonzero(flat_ok)
    if len(cand) < 16:
        cand = np.flatnonzero(ok) if ok.sum() >= 16 else np.arange(H * W)
    rng = np.random.default_rng(seed)
    cand = rng.permutation(cand)
    out = np.empty((3, n), np.int64)
    Zf = Z.reshape(P, H * W, 3)
    for c in range(3):
        s = Zf[:, cand, c].astype(np.float64).sum(axis=0)
        order = np.argsort(s, kind="stable")
        ss = s[order]
        targets = np.linspace(ss[0], ss[-1], n)
        pos = np.clip(np.searchsorted(ss, targets), 0, len(ss) - 1)
        out[c] = cand[order[pos]]
    return out


def gsolve(Zs, ln_t, lam=160.0, valid=None, zmid=ZMID):
    """Debevec & Malik's least squares for one channel.

    Zs: (N, P) codes of N sample pixels in P exposures, ln_t: (P,), valid: (N, P) or None.
    -> (g (256,), ln_E (N,)). Rows: w(Z_ij)(g(Z_ij) − ln E_i) = w(Z_ij) ln t_j for every
    sample, g(z_mid) = 0, and λ w(z)(g(z−1) − 2 g(z) + g(z+1)) = 0 for z = 1 … 254.

    Solved through the normal equations with the ln E_i eliminated (each is the weighted mean
    of its g(Z_ij) − ln t_j): a 255² system whatever N is, equal to the paper's dense
    solve to 1e-11."""
    Zs = np.asarray(Zs, np.int64)
    N, P = Zs.shape
    L = ZMAX + 1
    ok = np.ones((N, P), bool) if valid is None else np.asarray(valid, bool)
    a = np.where(ok, hat_weight(Zs) ** 2, 0.0)            # squared row weights
    A_i = a.sum(axis=1)
    keep = A_i > 0
    Zs, a, A_i = Zs[keep], a[keep], A_i[keep]
    lt = np.broadcast_to(np.asarray(ln_t, np.float64)[None, :], Zs.shape)
    # Σ_i G_iᵀ (D_i − a_i a_iᵀ / A_i) G_i and the matching right-hand side
    S = np.bincount((Zs * L + Zs).ravel(), weights=a.ravel(), minlength=L * L)
    b = np.bincount(Zs.ravel(), weights=(a * lt).ravel(), minlength=L)
    mean_lt = (a * lt).sum(axis=1) / A_i
    for j in range(P):
        for k in range(P):
            S -= np.bincount(Zs[:, j] * L + Zs[:, k], weights=a[:, j] * a[:, k] / A_i,
                             minlength=L * L)
        b -= np.bincount(Zs[:, j], weights=a[:, j] * mean_lt, minlength=L)
    S = S.reshape(L, L)
    D = np.zeros((L - 2, L))
    r = np.arange(L - 2)
    D[r, r], D[r, r + 1], D[r, r + 2] = 1.0, -2.0, 1.0
    S += (D.T * (lam * hat_weight(np.arange(1, L - 1))) ** 2) @ D
    free = np.arange(L) != zmid                            # g(z_mid) = 0
    g = np.zeros(L)
    g[free] = np.linalg.solve(S[np.ix_(free, free)], b[free])
    ln_E = np.full(N, np.nan)
    ln_E[keep] = (a * (g[Zs] - lt)).sum(axis=1) / A_i
    return g, ln_E


def debevec_response(Z, t, valid, n_samples=256, lam=160.0, seed=0):
    """(3, 256) g per channel from `select_samples` pixels."""
    P = len(t)
    idx = select_samples(Z, valid, n_samples, seed)
    Zf = Z.reshape(P, -1, 3)
    vf = valid.reshape(P, -1)
    g = np.empty((3, ZMAX + 1))
    for c in range(3):
        g[c] = gsolve(Zf[:, idx[c], c].T, np.log(t), lam, vf[:, idx[c]].T)[0]
    return _monotone(g), idx


def _monotone(g):
    """Strictly increasing g (a response is monotone; noise at empty codes may not be)."""
    g = np.maximum.accumulate(np.asarray(g, np.float64), axis=-1)
    return g + 1e-9 * np.arange(g.shape[-1])


# --------------------------------------------------------------------------------------------
# Robertson refinement and the noise model
# --------------------------------------------------------------------------------------------

def _subsample(Z, valid, max_pixels, seed):
    P, H, W, _ = Z.shape
    n = H * W
    idx = np.arange(n)
    if n > max_pixels:
        idx = np.sort(np.random.default_rng(seed).choice(n, max_pixels, replace=False))
    return Z.reshape(P, n, 3)[:, idx], valid.reshape(P, n)[:, idx]


def _merge_channel(z, ok, t, I, v, taper):
    """One channel of the weighted merge on flat arrays: z (P, n) codes, ok (P, n)."""
    w = taper[z] / v[z] * ok
    tt = t[:, None]
    num = (w * tt * I[z]).sum(axis=0)
    den = (w * tt * tt).sum(axis=0)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan), w, den


def noise_variance(z, ok, t, I, E, w, den, prior):
    """(256,) variance of the sensor exposure q = E t at each code, from the residuals
    r = I(Z) − E t, each divided by (1 − h) where h = w t² / Σ w t² is the exposure's own share
    of E (its leverage; without it the variance would come out too small). Codes with few
    residuals are pulled to `prior`, and the result is smoothed over neighbouring codes."""
    tt = t[:, None]
    fin = np.isfinite(E)[None, :] & ok & (w > 0)
    h = np.where(fin, w * tt * tt / np.where(den > 0, den, 1.0)[None, :], 1.0)
    use = fin & (h < 0.95)
    r = np.where(use, I[z] - np.nan_to_num(E)[None, :] * tt, 0.0)
    r2 = np.where(use, r * r / np.maximum(1 - h, 0.05), 0.0)
    cnt = np.bincount(z[use], minlength=ZMAX + 1).astype(np.float64)
    s = np.bincount(z[use], weights=r2[use], minlength=ZMAX + 1)
    k = 20.0   # residuals that weigh as much as the prior
    v = (s + k * prior) / (cnt + k)
    lv = np.log(v)
    kern = np.array([1, 2, 3, 2, 1], np.float64)
    kern /= kern.sum()
    lv = np.convolve(np.pad(lv, 2, mode="edge"), kern, mode="valid")
    return np.exp(lv)


def quantisation_variance(I):
    """(256,) variance of q at each code from 8-bit quantisation alone: (dI/dz)² / 12."""
    d = np.gradient(I)
    return np.maximum(d * d / 12.0, 1e-30)


def _smooth_fit(target, weight, kappa):
    """argmin_g Σ_z weight_z (g_z − target_z)² + κ Σ_z ŵ(z)² (g_{z−1} − 2 g_z + g_{z+1})²,
    ŵ the hat normalised to 1: a banded 256² solve."""
    n = ZMAX + 1
    hat = hat_weight(np.arange(n)) / hat_weight(ZMID)
    D = np.zeros((n - 2, n))
    r = np.arange(n - 2)
    D[r, r], D[r, r + 1], D[r, r + 2] = 1.0, -2.0, 1.0
    S = np.diag(weight) + kappa * (D.T * hat[1:-1] ** 2) @ D
    return np.linalg.solve(S + 1e-12 * np.eye(n), weight * target)


def robertson_response(Z, t, valid, g0, iters=8, kappa=3000.0, max_pixels=200_000, seed=0,
                       log=_noop, taper=None):
    """Refine (3, 256) g by Robertson's alternation over up to `max_pixels` pixels:

        E-step: E_i = Σ_j w_ij t_j I(Z_ij) / Σ_j w_ij t_j²   (the merge's noise-aware weights)
        g-step: μ_m = Σ u_i E_i t_j / Σ u_i over the (i, j) with Z_ij = m, then
                g = argmin Σ_m n_m (g_m − ln μ_m)² + κ n̄ Σ_z ŵ(z)² g''(z)²

    Two changes to the textbook scheme, both needed on measured data:
    - balance: u_i = 1 / (pixels in E_i's bin of a 64-bin histogram of ln E). Without it the
      scene's histogram decides which codes' errors are traded against which; with it every
      irradiance counts alike (what `select_samples` does for Debevec & Malik).
    - smoothness: with equal exposure ratios r the data cannot see a ln I perturbed by any
      function of period ln r in ln(E t) (Grossberg & Nayar's ambiguity); plain Robertson
      drifts along it. The second-difference penalty (as Debevec & Malik's λ) holds it.
    The noise model v is re-measured after each step."""
    taper = taper_weight() if taper is None else taper
    z_all, ok_all = _subsample(Z, valid, max_pixels, seed)
    g = np.array(g0, np.float64)
    n_lev = ZMAX + 1
    for c in range(3):
        z = z_all[..., c].astype(np.int64)
        I = np.exp(g[c] - g[c][ZMID])
        v = quantisation_variance(I)
        change = 0.0
        for it in range(iters):
            E, w, den = _merge_channel(z, ok_all, t, I, v, taper)
            good = np.isfinite(E) & (E > 0)
            fin = good[None, :] & ok_all & (w > 0)
            lnE = np.log(np.where(good, E, 1.0))
            hist, edges = np.histogram(lnE[good], bins=64)
            u = 1.0 / np.maximum(hist[np.clip(np.digitize(lnE, edges) - 1, 0, 63)], 1)
            uu = np.broadcast_to(u[None, :], z.shape)
            q = np.where(fin, np.where(good, E, 0.0)[None, :] * t[:, None], 0.0)
            zf = z[fin]
            n = np.bincount(zf, minlength=n_lev)
            su = np.bincount(zf, weights=uu[fin], minlength=n_lev)
            sq = np.bincount(zf, weights=(q * uu)[fin], minlength=n_lev)
            seen = n >= 4
            target = np.where(seen, np.log(np.maximum(sq, 1e-300) / np.maximum(su, 1e-300)),
                              np.log(I))
            wd = np.where(seen, su, 0.0)
            gn = _monotone(_smooth_fit(target, wd, kappa * wd.sum() / n_lev))
            gn -= gn[ZMID]
            change = float(np.max(np.abs(gn - np.log(I))[seen])) if seen.any() else 0.0
            I = np.exp(gn)
            v = noise_variance(z, ok_all, t, I, *_merge_channel(z, ok_all, t, I, v, taper)[:3],
                               prior=quantisation_variance(I))
            if change < 1e-4:
                break
        log(f"  Robertson channel {'RGB'[c]}: {it + 1} iterations, last change "
            f"{change:.1e} in ln I")
        g[c] = np.log(I)
    return g


def measure_noise(Z, t, valid, g, max_pixels=200_000, seed=0, taper=None, rounds=2):
    """(3, 256) variance of q per code and channel (see `noise_variance`)."""
    taper = taper_weight() if taper is None else taper
    z_all, ok_all = _subsample(Z, valid, max_pixels, seed)
    out = np.empty((3, ZMAX + 1))
    for c in range(3):
        z = z_all[..., c].astype(np.int64)
        I = np.exp(g[c])
        v = quantisation_variance(I)
        for _ in range(rounds):
            E, w, den = _merge_channel(z, ok_all, t, I, v, taper)
            v = noise_variance(z, ok_all, t, I, E, w, den, prior=quantisation_variance(I))
        out[c] = v
    return out


# --------------------------------------------------------------------------------------------
# merge
# --------------------------------------------------------------------------------------------

def merge_exposures(Z, t, valid, g, var=None, weighting="noise", taper=None, rows=64):
    """(H, W, 3) float32 irradiance (units of I(z_mid) per unit exposure time) and a
    dict of counts.

    weighting: 'noise' (w = taper · t² / v(z), the default; v = quantisation alone when `var`
    is None) or 'hat' (Debevec's w(z) in ln E, the paper's merge). Pixels with no usable
    exposure take the shortest exposure's value where they are saturated in every frame (a
    lower bound) and the longest's where black in every frame."""
    if weighting not in ("noise", "hat"):
        raise ToolError(f"unknown merge weighting {weighting!r} (known: noise, hat)")
    taper = taper_weight() if taper is None else taper
    P, H, W, _ = Z.shape
    out = np.empty((H, W, 3), np.float32)
    I = np.exp(np.asarray(g, np.float64))
    n_sat = n_dark = 0
    for y0 in range(0, H, rows):
        y1 = min(H, y0 + rows)
        zb = Z[:, y0:y1].reshape(P, -1, 3).astype(np.int64)
        ok = valid[:, y0:y1].reshape(P, -1)
        for c in range(3):
            z = zb[..., c]
            if weighting == "hat":
                w = hat_weight(z) * (taper[z] > 0) * ok
                num = (w * (g[c][z] - np.log(t)[:, None])).sum(axis=0)
                den = w.sum(axis=0)
                E = np.where(den > 0, np.exp(num / np.where(den > 0, den, 1.0)), np.nan)
            else:
                v = var[c] if var is not None else quantisation_variance(I[c])
                E = _merge_channel(z, ok, t, I[c], v, taper)[0]
            bad = ~np.isfinite(E)
            if bad.any():
                zz = np.where(ok, z, -1)
                sat = bad & np.all((zz >= ZMAX - 1) | (zz < 0), axis=0)
                # saturated everywhere: the shortest valid frame; else (dark): the longest
                first = np.argmax(ok, axis=0)
                last = P - 1 - np.argmax(ok[::-1], axis=0)
                k = np.where(sat, first, last)
                cols = np.arange(z.shape[1])
                fb = I[c][z[k, cols]] / t[k]
                fb = np.where(ok.any(axis=0), fb, 0.0)
                E = np.where(bad, fb, E)
                n_sat += int(sat.sum())
                n_dark += int((bad & ~sat).sum())
            out[y0:y1, :, c] = E.reshape(y1 - y0, W)
    return out, {"saturated_everywhere": n_sat, "dark_everywhere": n_dark}


# --------------------------------------------------------------------------------------------
# the whole pipeline
# --------------------------------------------------------------------------------------------

METHODS = ("robertson", "debevec")


def assemble_arrays(Z, t, valid=None, method="robertson", n_samples=256, lam=160.0,
                    kappa=3000.0, weighting=None, seed=0, log=_noop):
    """Z (P, H, W, 3) uint8 sorted by exposure time t (P,) -> dict(radiance, g, var, …)."""
    import time
    Z = np.asarray(Z)
    t = np.asarray(t, np.float64)
    valid = np.ones(Z.shape[:3], bool) if valid is None else valid
    if method not in METHODS:
        raise ToolError(f"unknown response method {method!r} (known: {', '.join(METHODS)})")
    t0 = time.perf_counter()
    g, idx = debevec_response(Z, t, valid, n_samples, lam, seed)
    log(f"Debevec & Malik: {n_samples} sample pixels a channel, lambda {lam:g} "
        f"({time.perf_counter() - t0:.1f} s)")
    if method == "robertson":
        t0 = time.perf_counter()
        g = robertson_response(Z, t, valid, g, kappa=kappa, seed=seed, log=log)
        log(f"Robertson refinement ({time.perf_counter() - t0:.1f} s)")
    g = g - g[:, ZMID:ZMID + 1]
    weighting = weighting or "noise"
    var = measure_noise(Z, t, valid, g, seed=seed) if weighting == "noise" else None
    t0 = time.perf_counter()
    rad, counts = merge_exposures(Z, t, valid, g, var, weighting)
    log(f"merged {len(t)} exposures, weighting {weighting} ({time.perf_counter() - t0:.1f} s)"
        + (f"; {counts['saturated_everywhere']} channel values saturated in every frame "
           "(lower bounds)" if counts["saturated_everywhere"] else ""))
    seen = np.stack([np.bincount(Z[..., c][valid], minlength=ZMAX + 1) > 0 for c in range(3)])
    return {"radiance": rad, "g": g, "var": var, "times": t, "method": method,
            "weighting": weighting, "samples": idx, "lambda": lam, "seen": seen, **counts}


def assemble_files(paths, times, out=None, mask_color=None, align=False, max_shift=32,
                   method="robertson", n_samples=256, lam=160.0, kappa=3000.0, weighting=None,
                   response_out=None, plot=None, log=_noop):
    Z, t, valid = load_exposures(paths, times, mask_color, log)
    log(f"{len(t)} exposures {Z.shape[2]}x{Z.shape[1]}, {t[0]:.4g} s … {t[-1]:.4g} s")
    offs = None
    if align:
        Z, valid, offs = align_exposures(Z, valid, max_shift, log)
    res = assemble_arrays(Z, t, valid, method=method, n_samples=n_samples, lam=lam,
                          kappa=kappa, weighting=weighting, log=log)
    res["Z"], res["valid"], res["offsets"] = Z, valid, offs
    if out is not None:
        from .io import write_image
        write_image(out, res["radiance"], **({"attrs": {
            "ibl_source": "pytools assemble", "ibl_response": method,
            "ibl_exposure_times": " ".join(f"{x:.6g}" for x in t)}}
            if str(out).lower().endswith(".exr") else {}))
        log(f"wrote {out}")
    if response_out:
        write_response_json(response_out, res)
        log(f"wrote {response_out}")
    if plot:
        plot_response(plot, res)
        log(f"wrote {plot}")
    return res


def write_response_json(path, res):
    d = {"what": "inverse camera response g(z) = ln I(z) per channel (Debevec & Malik's g): "
                 "the exposure E·t that gives code z is I(z), I(128) = 1",
         "method": res["method"], "codes": list(range(ZMAX + 1)), "channels": ["R", "G", "B"],
         "g": [[round(float(x), 6) for x in row] for row in res["g"]],
         "exposure_times_s": [float(x) for x in res["times"]],
         "merge_weighting": res["weighting"]}
    if res.get("seen") is not None:
        d["codes_seen"] = [[int(z) for z in np.flatnonzero(row)] for row in res["seen"]]
    if res.get("var") is not None:
        d["q_variance"] = [[float(f"{x:.4g}") for x in row] for row in res["var"]]
    try:
        Path(path).write_text(json.dumps(d, indent=1) + "\n")
    except OSError as exc:
        raise ToolError(f"{path}: cannot write: {exc.strerror or exc}") from None


def plot_response(path, res, title=None, truth=None):
    """The curves as in Debevec & Malik's figure: pixel code against ln exposure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4), dpi=110)
    z = np.arange(ZMAX + 1)
    seen = res.get("seen")
    for c, col in enumerate(("tab:red", "tab:green", "tab:blue")):
        g = res["g"][c]
        if seen is None:
            ax.plot(g, z, color=col, lw=1.4, label=f"{'RGB'[c]} ({res['method']})")
            continue
        # codes no pixel has are the smoothness term's extrapolation: dotted
        ax.plot(g, z, color=col, lw=0.8, ls=":")
        ax.plot(np.where(seen[c], g, np.nan), z, color=col, lw=1.4,
                label=f"{'RGB'[c]} ({res['method']})")
        if truth is not None:
            ax.plot(truth[c], z, color=col, lw=0.8, ls="--")
    if truth is not None:
        ax.plot([], [], color="k", lw=0.8, ls="--", label="true response")
    if seen is not None and not seen.all():
        ax.plot([], [], color="k", lw=0.8, ls=":", label="codes no pixel has")
    ax.set_xlabel("ln exposure  g(z) = ln(E·t)  (g(128) = 0)")
    ax.set_ylabel("pixel code z")
    ax.set_ylim(0, 255)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "recovered inverse response", fontsize=10)
    fig.tight_layout()
    try:
        fig.savefig(path)
    except OSError as exc:
        raise ToolError(f"{path}: cannot write: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)


# --------------------------------------------------------------------------------------------
# a simulated camera (ground truth for the tests and docs/acquisition.md)
# --------------------------------------------------------------------------------------------

def _aces(x):
    # Narkowicz's ACES fit: a film-like toe and shoulder, reaching 1 at x ≈ 7.24
    return np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


CONTRAST = (1.04, 1.0, 0.96)   # per-channel slope about the mid-grey exposure Q_MID
Q_MID = 0.2


def camera_response(q, channel):
    """Simulated response f_c(q) in [0, 1]: a contrast change about Q_MID (so the channels
    differ yet meet at mid-grey), then a film toe and shoulder, then display gamma 1/2.2."""
    q = np.maximum(np.asarray(q, np.float64), 0.0)
    qc = Q_MID * (q / Q_MID) ** CONTRAST[channel]
    return _aces(qc) ** (1 / 2.2)


def camera_inverse_log(channel, n=ZMAX + 1):
    """(256,) the true ln f_c⁻¹ at each code's centre, normalised to 0 at code 128 — what
    a recovered g should be."""
    qs = np.exp(np.linspace(np.log(1e-7), np.log(8.0), 200_000))
    f = camera_response(qs, channel) * ZMAX
    z = np.arange(n, dtype=np.float64)
    lq = np.interp(z, f, np.log(qs))
    return lq - lq[ZMID]


def simulate_exposures(radiance, times, seed=0, read_noise=2e-4, full_well=2e4, bits=8):
    """Photograph `radiance` (H, W, 3) at each exposure time: sensor exposure q = E t plus
    Gaussian read noise (std `read_noise`, units of q) and shot noise (variance q/full_well),
    through `camera_response`, quantised to `bits` bits. Seeded. -> (P, H, W, 3) uint8."""
    rng = np.random.default_rng(seed)
    rad = np.asarray(radiance, np.float64)
    levels = 2 ** bits - 1
    out = []
    for t in times:
        q = rad * t
        q = q + rng.standard_normal(q.shape) * np.sqrt(read_noise ** 2 + q / full_well)
        z = np.empty(q.shape, np.float64)
        for c in range(3):
            z[..., c] = camera_response(q[..., c], c)
        out.append(np.clip(np.round(z * levels), 0, levels).astype(np.uint8))
    return np.stack(out)


def well_exposed(Z, lo=10, hi=245):
    """(H, W) texels whose three channels are all within [lo, hi] in at least one frame."""
    return np.any(np.all((Z >= lo) & (Z <= hi), axis=-1), axis=0)


def luminance_error(est, truth, mask=None):
    """Relative luminance error after one global scale s = median(L_truth / L_est) over the
    mask: -> dict(median, p90, mean, scale, texels)."""
    le = np.asarray(est, np.float64) @ REC709
    lt = np.asarray(truth, np.float64) @ REC709
    m = (le > 0) & (lt > 0) & np.isfinite(le)
    if mask is not None:
        m &= mask
    s = float(np.median(lt[m] / le[m]))
    e = np.abs(s * le[m] - lt[m]) / lt[m]
    return {"median": float(np.median(e)), "p90": float(np.percentile(e, 90)),
            "mean": float(e.mean()), "scale": s, "texels": int(m.sum())}


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def _exposure_time(s):
    """Seconds, or a fraction such as 1/250."""
    try:
        if "/" in s:
            n, d = s.split("/", 1)
            v = float(n) / float(d)
        else:
            v = float(s)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected an exposure time in seconds (0.004 or "
                                         f"1/250), got {s!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite exposure time > 0, got {s!r}")
    return v


def _rgb8(s):
    try:
        v = [int(x) for x in s.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(0 <= x <= 255 for x in v):
        raise argparse.ArgumentTypeError(f"expected R,G,B codes 0-255, got {s!r}")
    return v


def cmd_assemble(a):
    check_hdr_out(a.out)
    if a.list:
        if a.images or a.times:
            raise ToolError("give either --list FILE or IMG... --times T..., not both")
        paths, times = parse_exposure_list(a.list)
    else:
        if not a.images:
            raise ToolError("no images: give IMG... --times T... or --list FILE")
        if a.times is None:
            raise ToolError(f"{len(a.images)} image{'s' * (len(a.images) != 1)} but no --times "
                            "(one exposure time each)")
        paths, times = a.images, a.times
    if not 1 <= a.samples <= MAX_SAMPLES:
        raise ToolError(f"--samples {a.samples}: expected 1 to {MAX_SAMPLES}")
    if not (math.isfinite(a.smoothness) and a.smoothness >= 0):
        raise ToolError(f"--smoothness {a.smoothness}: expected a finite value >= 0")
    if not 0 <= a.max_shift <= 1024:
        raise ToolError(f"--max-shift {a.max_shift}: expected 0 to 1024 pixels")
    if a.response_out:
        pio.check_output(a.response_out, (".json",), "--response-out")
    if a.plot:
        pio.check_output(a.plot, (".png", ".svg", ".pdf"), "--plot")
    check_bracket(paths)
    t0 = time.perf_counter()
    res = assemble_files(paths, times, out=a.out, mask_color=a.mask_color, align=a.align,
                         max_shift=a.max_shift, method=a.response, n_samples=a.samples,
                         lam=a.smoothness, weighting=a.weighting, response_out=a.response_out,
                         plot=a.plot, log=cli.log_err)
    rad = res["radiance"]
    cli.log_err(f"{a.out}: {rad.shape[1]}x{rad.shape[0]}, peak {float(rad.max()):.4g}, "
                f"{time.perf_counter() - t0:.1f} s")
    return 0


def add_arguments(sub):
    """The assemble subcommand of `python -m pytools`."""
    s = sub.add_parser("assemble", help="bracketed LDR exposures -> HDR radiance map: response "
                       "recovery (Debevec & Malik, Robertson) and a noise-weighted merge "
                       "(docs/acquisition.md)")
    s.add_argument("images", nargs="*", metavar="IMG", help="8-bit exposures (PNG, JPEG, TIFF)")
    s.add_argument("--times", nargs="+", type=_exposure_time, metavar="T",
                   help="exposure time of each image in seconds (0.004 or 1/250)")
    s.add_argument("--list", help="shooting list instead of IMG/--times: 'FILE 1/SHUTTER "
                   "[F-STOP [GAIN_DB [ND]]]' per line, # comments (HDRShop's "
                   "*.hdr_image_list.txt); files relative to the list")
    s.add_argument("--out", required=True, help="output radiance map (.exr float, or .hdr)")
    s.add_argument("--response", choices=("robertson", "debevec"), default="robertson",
                   help="response recovery: debevec (Debevec & Malik on chosen sample "
                        "pixels) or robertson (that, refined by Robertson's alternation over "
                        "many pixels; default)")
    s.add_argument("--samples", type=int, default=256,
                   help="Debevec & Malik sample pixels per channel (default 256)")
    s.add_argument("--smoothness", type=float, default=160.0,
                   help="Debevec & Malik's lambda (default 160)")
    s.add_argument("--weighting", choices=("noise", "hat"), default="noise",
                   help="merge weights: noise (t^2 / measured variance per code, clipped codes "
                        "excluded; default) or hat (the paper's hat weight, in ln E)")
    s.add_argument("--mask-color", type=_rgb8, metavar="R,G,B",
                   help="ignore pixels of exactly this colour in each frame (the memorial "
                        "scans' borders: 0,0,255)")
    s.add_argument("--align", action="store_true",
                   help="align frames to the middle exposure first (integer shifts, median "
                        "threshold bitmaps)")
    s.add_argument("--max-shift", type=int, default=32, help="--align: largest shift in pixels")
    s.add_argument("--response-out", metavar="JSON", help="write the recovered curves g(z)")
    s.add_argument("--plot", metavar="PNG", help="draw the recovered curves")
    s.set_defaults(fn=cmd_assemble)
