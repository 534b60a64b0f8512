"""Real orthonormal spherical harmonics (docs/conventions.md §Spherical harmonics).

Basis: Y_lm with z as the polar axis and no Condon–Shortley phase, so that
Y1-1 = 0.488603 y, Y10 = 0.488603 z, Y11 = 0.488603 x, Y2-2 = 1.092548 xy, …
Ordering (Ramamoorthi–Hanrahan): index l*l + l + m, i.e. l = 0; l = 1: m = -1, 0, 1; …
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import cli
from .io import ToolError


def n_coeffs(order: int) -> int:
    return (order + 1) ** 2


def sh_index(l: int, m: int) -> int:
    return l * l + l + m


def sh_basis(order: int, d) -> np.ndarray:
    """(..., 3) unit directions -> (..., (order+1)^2) basis values (float64)."""
    if order < 0:
        raise ToolError(f"SH order must be >= 0, got {order}")
    d = np.asarray(d, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    out = np.empty(d.shape[:-1] + (n_coeffs(order),))
    # C_m + i S_m = (x + i y)^m  (= sin^m(theta) e^{i m phi})
    C = [np.ones_like(x)]
    S = [np.zeros_like(x)]
    for m in range(1, order + 1):
        C.append(x * C[m - 1] - y * S[m - 1])
        S.append(x * S[m - 1] + y * C[m - 1])
    for m in range(order + 1):
        # reduced associated Legendre Q_l^m(z) = P_l^m(z) / sin^m, no Condon–Shortley phase
        qmm = np.full_like(z, float(np.prod(np.arange(1, 2 * m, 2))) if m > 0 else 1.0)
        qs = []
        for l in range(m, order + 1):
            if l == m:
                q = qmm
            elif l == m + 1:
                q = z * (2 * m + 1) * qmm
            else:
                q = ((2 * l - 1) * z * qs[-1] - (l + m - 1) * qs[-2]) / (l - m)
            qs.append(q)
            k = math.sqrt((2 * l + 1) / (4 * math.pi)
                          * math.exp(math.lgamma(l - m + 1) - math.lgamma(l + m + 1)))
            if m == 0:
                out[..., sh_index(l, 0)] = k * q
            else:
                out[..., sh_index(l, m)] = math.sqrt(2) * k * C[m] * q
                out[..., sh_index(l, -m)] = math.sqrt(2) * k * S[m] * q
    return out


def clamped_cosine_band(l: int) -> float:
    """Â_l: the clamped-cosine convolution factor, E_lm = Â_l L_lm
    (π, 2π/3, π/4, 0, -π/24, 0, π/64, …)."""
    if l == 0:
        return math.pi
    if l == 1:
        return 2 * math.pi / 3
    if l % 2 == 1:
        return 0.0
    h = l // 2
    return (2 * math.pi * (-1) ** (h - 1) / ((l + 2) * (l - 1))
            * math.exp(math.lgamma(l + 1) - l * math.log(2) - 2 * math.lgamma(h + 1)))


def band_of_index(order: int) -> np.ndarray:
    return np.concatenate([[l] * (2 * l + 1) for l in range(order + 1)]).astype(int)


def project_texels(dirs, omega, rad, order: int, chunk: int = 1 << 18) -> np.ndarray:
    """L_lm = Σ_texels L(d_i) Y_lm(d_i) Ω_i -> ((order+1)^2, 3)."""
    out = np.zeros((n_coeffs(order), rad.shape[-1]))
    for s in range(0, len(omega), chunk):
        y = sh_basis(order, dirs[s:s + chunk])
        out += y.T @ (rad[s:s + chunk] * omega[s:s + chunk, None])
    return out


def project_probe(probe, order: int = 2) -> np.ndarray:
    d, om, rad = probe.texels()
    return project_texels(d, om, rad, order)


def eval_sh(coeffs: np.ndarray, d) -> np.ndarray:
    """Σ c_lm Y_lm(d) -> (..., 3)."""
    order = int(round(math.sqrt(coeffs.shape[0]))) - 1
    return sh_basis(order, d) @ coeffs


def irradiance_from_sh(coeffs: np.ndarray, d, weights: np.ndarray | None = None) -> np.ndarray:
    """E(n) = Σ Â_l w_l L_lm Y_lm(n) (weights: optional per-band window w_l)."""
    order = int(round(math.sqrt(coeffs.shape[0]))) - 1
    a = np.array([clamped_cosine_band(l) for l in range(order + 1)])
    if weights is not None:
        a = a * np.asarray(weights)
    return eval_sh(coeffs * a[band_of_index(order)][:, None], d)


# --------------------------------------------------------------------------------------------
# windowing
# --------------------------------------------------------------------------------------------

def window_weights(kind: str, order: int, width: float) -> np.ndarray:
    """Per-band weights w_l, l = 0..order, for a window that reaches 0 at l = width.
    hann: ½(1 + cos(π l / width)); lanczos: sinc(l / width) = sin(π l/w)/(π l/w)."""
    l = np.arange(order + 1, dtype=np.float64)
    t = np.minimum(l / width, 1.0)
    if kind == "hann":
        return 0.5 * (1 + np.cos(math.pi * t))
    if kind == "lanczos":
        return np.where(t > 0, np.sin(math.pi * t) / np.maximum(math.pi * t, 1e-300), 1.0)
    if kind == "none":
        return np.ones(order + 1)
    raise ToolError(f"unknown SH window {kind!r} (hann, lanczos, auto, none)")


def _check_dirs(n: int = 48) -> np.ndarray:
    """Dense check directions: cube-face texel centres of an n² cube (plus the axes)."""
    from .layouts import GpuCube
    d, _ = GpuCube(n).texel_dirs()
    return np.concatenate([d.reshape(-1, 3), np.eye(3), -np.eye(3)])


def min_irradiance(coeffs, weights=None, dirs=None) -> float:
    dirs = _check_dirs() if dirs is None else dirs
    e = irradiance_from_sh(coeffs, dirs, weights)
    return float(e.min())


def auto_window(coeffs: np.ndarray, kind: str = "hann", tol: float = 1e-3):
    """The weakest window (largest width) whose reconstructed irradiance is non-negative in
    every check direction (all channels). Returns (kind or 'none', width or None, weights).
    Bisection over the width in [1, 64·(order+1)] (the window gets stronger as width falls;
    width 1 keeps only l = 0, which is non-negative for a non-negative probe)."""
    order = int(round(math.sqrt(coeffs.shape[0]))) - 1
    dirs = _check_dirs()
    if min_irradiance(coeffs, None, dirs) >= 0:
        return "none", None, np.ones(order + 1)
    lo, hi = 1.0, 64.0 * (order + 1)   # lo: OK (non-negative); hi: not OK
    if min_irradiance(coeffs, window_weights(kind, order, hi), dirs) >= 0:
        lo = hi
    else:
        while hi - lo > tol * lo:
            mid = 0.5 * (lo + hi)
            if min_irradiance(coeffs, window_weights(kind, order, mid), dirs) >= 0:
                lo = mid
            else:
                hi = mid
    return kind, lo, window_weights(kind, order, lo)


def sh_json(coeffs: np.ndarray, window=None, source=None, unwindowed=None) -> dict:
    order = int(round(math.sqrt(coeffs.shape[0]))) - 1
    out = {"order": order, "basis": "real-orthonormal",
           "ordering": "ramamoorthi-hanrahan (l=0; l=1: m=-1,0,1; l=2: m=-2..2; ...)",
           "coordinates": "world, +Y up, docs/conventions.md",
           "quantity": "radiance L_lm = ∫ L(d) Y_lm(d) dω (irradiance: E_lm = Â_l L_lm, "
                       "Â_0 = π, Â_1 = 2π/3, Â_2 = π/4)",
           "coefficients": [[float(v) for v in c] for c in coeffs]}
    if window is not None:
        out["window"] = window
    if unwindowed is not None:
        out["coefficients_unwindowed"] = [[float(v) for v in c] for c in unwindowed]
    if source is not None:
        out["source"] = source
    return out


def read_sh_json(path) -> np.ndarray:
    import json
    from .io import read_input
    raw = read_input(path, "an sh.json file", "text_bytes")
    try:
        j = json.loads(raw.decode("utf-8"))
        c = np.asarray(j["coefficients"], dtype=np.float64)
        order = int(j["order"])
    except (ValueError, KeyError, TypeError, IndexError, OverflowError) as exc:
        # (UnicodeDecodeError and JSONDecodeError are ValueErrors)
        raise ToolError(f"{path}: not a valid sh.json ({type(exc).__name__}: {exc})") from None
    if not 0 <= order <= 8:
        raise ToolError(f"{path}: order {order} is outside 0..=8")
    if c.shape != (n_coeffs(order), 3):
        raise ToolError(f"{path}: expected {n_coeffs(order)} RGB coefficients for order {order}")
    if not np.isfinite(c).all():
        raise ToolError(f"{path}: a coefficient is NaN or infinite")
    return c


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_sh(a):
    from .probe import load_probe
    p = load_probe(a.probe, a.layout)
    c = project_probe(p, a.sh_order)
    j = sh_json(c, source={"path": str(a.probe), "layout": p.name})
    text = json.dumps(j, indent=1)
    if a.out:
        Path(a.out).write_text(text)
        cli.log(f"wrote {a.out}")
    else:
        print(text)
    return 0


def add_arguments(sub):
    """The sh subcommand of `python -m pytools`."""
    from .probe import LAYOUT_HELP
    s = sub.add_parser("sh", help="SH projection of a probe's radiance (prints sh.json)")
    s.add_argument("probe")
    s.add_argument("--sh-order", type=int, default=2)
    s.add_argument("--layout", help=LAYOUT_HELP)
    s.add_argument("--out", help="write the JSON here instead of stdout")
    s.set_defaults(fn=cmd_sh)
