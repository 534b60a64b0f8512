"""Compare a renderer frame dump with a reference over the object pixels."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from . import cli
from . import io as pio
from .io import ToolError

EPS = 1e-3          # absolute floor in relative errors (linear radiance units)
RELMSE_EPS = 1e-2   # the usual relMSE denominator offset: (d − r)² / (r² + 0.01)


def erode(mask: np.ndarray, px: int) -> np.ndarray:
    """Binary erosion with a (2 px + 1)² square (pixels outside the image count as outside)."""
    m = mask.astype(bool)
    for _ in range(px):
        p = np.pad(m, 1, constant_values=False)
        out = np.ones_like(m)
        for dy in (0, 1, 2):
            for dx in (0, 1, 2):
                out &= p[dy:dy + m.shape[0], dx:dx + m.shape[1]]
        m = out
    return m


def load_mask(path, shape) -> np.ndarray:
    path = Path(path)
    ext = path.suffix.lower()
    if ext == ".exr":
        img, extra = pio.read_exr(path, extra_channels=True)
        m = extra.get("mask", extra.get("A", img.max(axis=-1)))
    elif ext == ".png":
        import matplotlib.image as mpimg
        try:
            a = mpimg.imread(str(path))
        except Exception as exc:
            raise ToolError(f"{path}: cannot read PNG mask: {exc}") from None
        m = a if a.ndim == 2 else a[..., :3].max(axis=-1)
    elif ext == ".npy":
        try:
            m = np.load(path)
        except Exception as exc:
            raise ToolError(f"{path}: cannot read mask: {exc}") from None
    elif ext == ".json":
        try:
            j = json.loads(path.read_text())
            m = np.asarray(j["mask"], dtype=np.float64)
        except Exception as exc:
            raise ToolError(f"{path}: no usable 'mask' array in JSON ({exc})") from None
    else:
        raise ToolError(f"{path}: unsupported mask format (exr, png, npy, json)")
    if m.shape != tuple(shape):
        raise ToolError(f"{path}: mask is {m.shape[1]}x{m.shape[0]}, images are "
                        f"{shape[1]}x{shape[0]}")
    return np.asarray(m) > 0.5


def tonemap(img: np.ndarray, exposure: float) -> np.ndarray:
    """Exposure, Reinhard x/(1+x), sRGB encoding -> [0, 1] (the FLIP input)."""
    x = np.maximum(img * exposure, 0)
    x = x / (1 + x)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def metrics(dump: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    d = dump[mask].astype(np.float64)
    r = ref[mask].astype(np.float64)
    if d.size == 0:
        raise ToolError("the mask selects no pixels")
    e = d - r
    rel = np.abs(e) / (np.abs(r) + EPS)
    return {
        "pixels": int(mask.sum()),
        "rmse": float(np.sqrt(np.mean(e * e))),
        "rel_mse": float(np.mean(e * e / (r * r + RELMSE_EPS))),
        "rel_mean": float(np.mean(rel)),
        "rel_max": float(np.max(rel)),
        "smape": float(np.mean(2 * np.abs(e) / (np.abs(d) + np.abs(r) + EPS))),
        "mean_ref": float(np.mean(r)),
        "mean_dump": float(np.mean(d)),
    }


def flip(dump, ref, mask, exposure):
    try:
        import flip_evaluator
    except ImportError:
        return None, None
    # outside the mask the dump is replaced by the reference, so that FLIP's spatial filters
    # do not carry background (or silhouette) differences into the object pixels
    dump = np.where(mask[..., None], dump, ref)
    a = tonemap(ref, exposure).astype(np.float32)
    b = tonemap(dump, exposure).astype(np.float32)
    fmap, _, _ = flip_evaluator.evaluate(a, b, "LDR", inputsRGB=True, applyMagma=False)
    fmap = np.asarray(fmap)
    if fmap.ndim == 3:
        fmap = fmap[..., 0]
    return float(fmap[mask].mean()), fmap


def error_png(path, dump, ref, mask, fmap=None, title=""):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rel = np.abs(dump - ref).mean(axis=-1) / (np.abs(ref).mean(axis=-1) + EPS)
    rel = np.where(mask, rel, np.nan)
    ncol = 2 if fmap is not None else 1
    fig, axes = plt.subplots(1, ncol, figsize=(4.2 * ncol, 3.6), squeeze=False)
    ax = axes[0, 0]
    vmax = max(1e-4, float(np.nanpercentile(rel, 99))) if np.any(mask) else 1
    im = ax.imshow(rel, cmap="inferno", vmin=0, vmax=vmax, interpolation="nearest")
    ax.set_title("relative error |d−r|/(|r|+ε)", fontsize=9)
    ax.axis("off")
    fig.colorbar(im, ax=ax, fraction=0.046)
    if fmap is not None:
        ax = axes[0, 1]
        im = ax.imshow(np.where(mask, fmap, np.nan), cmap="magma", vmin=0, vmax=1,
                       interpolation="nearest")
        ax.set_title("FLIP (tone-mapped)", fontsize=9)
        ax.axis("off")
        fig.colorbar(im, ax=ax, fraction=0.046)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)


def save_figure(fig, path, dpi: int = 100) -> None:
    """Write a matplotlib figure as PNG and close it (ToolError naming the file on failure)."""
    import matplotlib.pyplot as plt
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as exc:
        raise ToolError(f"{path}: cannot write PNG: {exc.strerror or exc}") from None
    finally:
        plt.close(fig)


def auto_mask(ref_path, ref, scene=None, bg_tol=1e-3):
    """Object pixels: the reference's `mask` channel (written by `pytools reference`) where it
    is 1; otherwise, with a scene, the pixels whose reference differs from the bare background
    (relative difference > bg_tol); otherwise every pixel."""
    _, extra = pio.read_exr(ref_path, extra_channels=True) if str(ref_path).lower().endswith(
        ".exr") else (None, {})
    if "mask" in extra:
        return extra["mask"] >= 0.999, "reference mask channel"
    if scene is not None:
        from .reference import background
        from .scene import load_scene
        bg = background(load_scene(scene), aa=2)
        diff = np.abs(ref - bg).max(axis=-1) / (np.abs(bg).max(axis=-1) + EPS)
        return diff > bg_tol, "reference differs from the bare background"
    return np.ones(ref.shape[:2], bool), "all pixels (no mask channel, no --scene)"


def run_check(dump_path, ref_path, mask="auto", erode_px=2, scene=None, json_out=None,
              png_out=None, exposure=None, thresholds=None, log=print) -> tuple[dict, bool]:
    dump = pio.read_image(dump_path)
    ref = pio.read_image(ref_path)
    if dump.shape != ref.shape:
        raise ToolError(f"{dump_path}: image is {dump.shape[1]}x{dump.shape[0]}, reference "
                        f"{ref_path} is {ref.shape[1]}x{ref.shape[0]}")
    if mask in (None, "auto"):
        m, how = auto_mask(ref_path, ref, scene)
    elif mask == "none":
        m, how = np.ones(ref.shape[:2], bool), "all pixels"
    else:
        m, how = load_mask(mask, ref.shape[:2]), f"file {mask}"
    m = erode(m, erode_px)
    if not np.any(m):
        raise ToolError(f"{ref_path}: the mask ({how}, eroded {erode_px} px) selects no pixels")
    res = metrics(dump, ref, m)
    if exposure is None:
        # expose the reference's object-pixel luminance median to 0.18 ... to middle grey
        lum = (0.2126 * ref[..., 0] + 0.7152 * ref[..., 1] + 0.0722 * ref[..., 2])[m]
        med = float(np.median(lum)) if lum.size else 1.0
        exposure = 0.18 / med if med > 0 else 1.0
    fl, fmap = flip(dump, ref, m, exposure)
    res["flip"] = fl
    res["flip_exposure"] = exposure
    res["mask"] = f"{how}, eroded {erode_px} px"
    res["dump"] = str(dump_path)
    res["reference"] = str(ref_path)
    ok = True
    fails = []
    for key, lim in (thresholds or {}).items():
        if lim is None:
            continue
        val = res.get(key)
        if val is None or not math.isfinite(val) or val > lim:
            ok = False
            fails.append(f"{key} {val:.6g} > {lim:.6g}" if val is not None else f"{key} n/a")
    res["thresholds"] = {k: v for k, v in (thresholds or {}).items() if v is not None}
    res["pass"] = ok
    res["failures"] = fails
    if json_out is None:
        json_out = Path(dump_path).with_suffix(".check.json")
    if png_out is None:
        png_out = Path(dump_path).with_suffix(".error.png")
    try:
        Path(json_out).write_text(json.dumps(res, indent=1))
    except OSError as exc:
        raise ToolError(f"{json_out}: cannot write: {exc.strerror or exc}") from None
    error_png(png_out, dump, ref, m, fmap,
              title=f"rel mean {res['rel_mean']:.4g}  FLIP {fl if fl is None else round(fl, 4)}")
    log(f"pixels {res['pixels']} ({res['mask']})")
    for k in ("rmse", "rel_mse", "rel_mean", "rel_max", "smape", "flip"):
        v = res[k]
        log(f"{k:9s} {v:.6g}" if v is not None else f"{k:9s} n/a")
    log(f"wrote {json_out} and {png_out}")
    if not ok:
        log("FAIL: " + "; ".join(fails))
    return res, ok


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_check(a):
    th = {"rel_mean": a.max_rel_mean, "rmse": a.max_rmse, "rel_mse": a.max_rel_mse,
          "smape": a.max_smape, "flip": a.max_flip, "rel_max": a.max_rel_max}
    _, ok = run_check(a.dump, a.ref, mask=a.mask, erode_px=a.erode, scene=a.scene,
                      json_out=a.json, png_out=a.png, exposure=a.exposure, thresholds=th,
                      log=cli.log)
    return 0 if ok else 1


def add_arguments(sub):
    """The check subcommand of `python -m pytools`."""
    s = sub.add_parser("check", help="compare a frame dump with a reference over the object "
                       "pixels; exit 1 when over a threshold")
    s.add_argument("dump", help="renderer frame (EXR)")
    s.add_argument("ref", help="reference (EXR)")
    s.add_argument("--mask", default="auto",
                   help="auto (the reference's mask channel, else --scene background "
                        "difference), none, or a file (exr/png/npy/json)")
    s.add_argument("--erode", type=int, default=2, help="erode the mask by this many pixels")
    s.add_argument("--scene", help="scene TOML for the auto mask when the reference has no "
                                   "mask channel")
    s.add_argument("--json", help="metrics JSON (default DUMP.check.json)")
    s.add_argument("--png", help="false-colour error PNG (default DUMP.error.png)")
    s.add_argument("--exposure", type=float, default=None,
                   help="tone-mapping exposure for FLIP (default: object median -> 0.18)")
    for k, h in (("rel-mean", "mean relative error"), ("rmse", "RMSE"),
                 ("rel-mse", "relative MSE"), ("smape", "sMAPE"), ("flip", "mean FLIP"),
                 ("rel-max", "max relative error")):
        s.add_argument(f"--max-{k}", type=float, default=None, help=f"threshold on the {h}")
    s.set_defaults(fn=cmd_check)
