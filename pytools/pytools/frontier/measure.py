"""The error record of one point against its reference (relative luminance statistics over
the objects mask, per object, the background, FLIP of the tone-mapped frames), the
reference's own noise, and each scene's Pareto front."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ToolError
from ..experiments import _stats, lum


def flip_map(ref8: np.ndarray, test: np.ndarray):
    """LDR-FLIP map of two sRGB images in [0, 1] (None when flip_evaluator is missing)."""
    try:
        import flip_evaluator
    except ImportError:
        return None
    fmap, _, _ = flip_evaluator.evaluate(np.ascontiguousarray(ref8, np.float32),
                                         np.ascontiguousarray(test, np.float32), "LDR",
                                         inputsRGB=True, applyMagma=False)
    fmap = np.asarray(fmap)
    return fmap[..., 0] if fmap.ndim == 3 else fmap


def edge_mask(mask, per) -> np.ndarray:
    """The silhouette pixels: where the reference's 4 x 4 sub-pixel coverage of any object, or
    of all objects together, is strictly between 0 and 1 — an object's edge against the
    background or against another object (a ground plane included)."""
    edge = (mask > 0) & (mask < 1)
    for c in per:
        edge |= (c > 0) & (c < 1)
    return edge


def point_errors(img, ref, mask, per, names, png=None, ref_png=None) -> dict:
    """The error record of one rendering: relative luminance error statistics over the
    objects mask (coverage > 0), per object, over the background, over the silhouette pixels
    (`edge_mask`: what the median over the objects cannot see, docs/frontier.md "Edges"), and
    FLIP of the tone-mapped frames (when given)."""
    if img.shape != ref.shape:
        raise ToolError(f"frame is {img.shape[1]}x{img.shape[0]}, the reference "
                        f"{ref.shape[1]}x{ref.shape[0]}")
    rel = np.abs(lum(img) - lum(ref)) / np.maximum(lum(ref), 1e-3)
    obj = mask > 0
    e = {"objects": _stats(rel, obj),
         "per_object": {n: _stats(rel, c > 0) for n, c in zip(names, per)},
         "background": _stats(rel, ~obj), "edges": _stats(rel, edge_mask(mask, per)),
         "flip_mean": None, "flip_objects": None}
    if png is not None and ref_png is not None:
        fm = flip_map(ref_png, png)
        if fm is not None:
            e["flip_mean"] = float(fm.mean())
            e["flip_objects"] = float(fm[obj].mean()) if obj.any() else None
    return e


def reference_noise(ref, noise, mask, per, names) -> dict | None:
    """The reference's own Monte Carlo error as the metric sees it: the median over the
    objects mask (and per object) of noise / max(L_ref, 1e-3), noise = |L_A - L_B| / 2 of its
    two half-sample renders. An error near this figure is the reference's, not the
    renderer's. None without a noise channel."""
    if noise is None:
        return None
    rel = noise / np.maximum(lum(ref), 1e-3)

    def med(m):
        return float(np.median(rel[m])) if m.any() else None
    return {"objects": med(mask > 0), "per_object": {n: med(c > 0) for n, c in zip(names, per)},
            "background": med(mask == 0), "edges": med(edge_mask(mask, per))}


def pareto(points: list, err=lambda p: p["errors"]["objects"]["median_rel"],
           ms=lambda p: p["frame_ms"]) -> list:
    """Per point: on its scene's front? A point is on the front when no other point of the
    same scene is both faster and at most as wrong; points without an error are not."""
    out = []
    for p in points:
        e, t = err(p), ms(p)
        if e is None or t is None:
            out.append(False)
            continue
        out.append(not any(q is not p and q["scene"] == p["scene"] and err(q) is not None
                           and ms(q) is not None and ms(q) < t and err(q) <= e for q in points))
    return out
