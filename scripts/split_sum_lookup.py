"""How far one prefiltered lookup can go: the split sum's own error on a white metal sphere,
against the exact integral of glTF's BRDF, for three choices of the lookup (docs/pbr.md,
"What one lookup cannot do").

The split sum writes the specular as P(d, r) · ∫ f (n·l) dl, with P the environment under the
n = v = R kernel D(h) w(l) about d (w = `prefilter.ggx_kernel`: n·l for sharp lobes, Smith's
G₁ for rough ones). Its error is then only how far P(d, r) is from the true
lobe's normalised mean, Σ L D V (n·l) Ω / Σ D V (n·l) Ω (white metal: F = 1). This compares, at
the same pixels as `pytools pbr-accuracy` (every third of a 128² sphere's interior, their
centres), the median relative luminance error of:
  * d = R leaned towards n (Lagarde & de Rousiers 2014), roughness r: the renderer's lookup from
    r = 0.5 (below, it blends to the centroid: docs/pbr.md, "The lookup direction");
  * d = the true lobe's centroid, roughness r;
  * d = the centroid, and the roughness whose kernel has the true lobe's mean cosine about it.

    .venv/bin/python scripts/split_sum_lookup.py --roughness 0.5 [--probe assets/probes/st_fagans_interior_1k.hdr]

`--kernel nl` or `--kernel g1` prefilters with Karis's n·l or Smith's G₁ weight at every roughness
instead of the renderer's blend, `--lean L` leans R' = n + L (R − n) instead of Lagarde's
lean, and `--renderer-only` measures that one lookup alone (docs/pbr.md, "The kernel").
"""
import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "pytools"))

from pytools import brdf, pbr  # noqa: E402
from pytools.glossy import LUMA, reduce_latlong  # noqa: E402
from pytools.prefilter import ggx_bruteforce, ggx_kernel  # noqa: E402
from pytools.scene import load_scene  # noqa: E402


def smith_g1(nl, r):
    """Smith's masking G₁(l) = G(l, v = n) of glTF's height-correlated V at roughness r."""
    nl = np.maximum(nl, 0.0)
    return 4.0 * nl * brdf.smith_visibility(nl, 1.0, max(r * r, 1e-4))


KERNELS = {"renderer": ggx_kernel, "nl": lambda nl, _r: np.maximum(nl, 0.0), "g1": smith_g1}


def kernel_mean_cosine(r):
    """The mean cosine about d of the n = v = R kernel D(h) w(l) at roughness r (quadrature)."""
    th = np.linspace(0.0, math.pi / 2, 4000)
    nl = np.cos(th)
    w = brdf.ggx_d(np.sqrt((1 + nl) / 2), max(r * r, 1e-4)) * ggx_kernel(nl, r) * np.sin(th)
    return float((w * nl).sum() / w.sum())


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--probe", default="assets/probes/st_fagans_interior_1k.hdr")
    p.add_argument("--roughness", type=float, default=0.5)
    p.add_argument("--work", default="out/split-sum-lookup")
    p.add_argument("--kernel", choices=("renderer", "nl", "g1"), default="renderer")
    p.add_argument("--renderer-only", action="store_true")
    p.add_argument("--lean", type=float, default=None,
                   help="R' = n + LEAN (R - n) instead of Lagarde's lean")
    a = p.parse_args()
    work = Path(a.work)
    work.mkdir(parents=True, exist_ok=True)
    src = Path(a.probe) if Path(a.probe).is_absolute() else ROOT / a.probe
    small = reduce_latlong(src, work / f"{src.stem}-512.exr")
    scene_path = work / "scene.toml"
    scene_path.write_text(pbr.sphere_scene_text(small, (1.0, 1.0, 1.0), 1.0, a.roughness))
    scene = load_scene(scene_path)
    _, _, n, v = pbr.sphere_pixels(scene)
    d, om, rad = scene.probe.load().texels()
    lum = rad @ LUMA
    r, al = a.roughness, a.roughness ** 2
    nv = np.clip(np.einsum("ij,ij->i", n, v), 1e-4, 1.0)
    true_mean = np.zeros(len(n))
    centroid = np.zeros((len(n), 3))
    mean_cos = np.zeros(len(n))
    for i in range(0, len(n), 256):
        s = slice(i, i + 256)
        w1, _, _ = brdf.weights(n[s] @ d.T, nv[s, None], v[s] @ d.T, al)
        w = w1 * om[None, :]
        true_mean[s] = (w @ lum) / w.sum(1)
        c = (w @ d) / w.sum(1)[:, None]
        mean_cos[s] = np.linalg.norm(c, axis=1)
        centroid[s] = c / mean_cos[s, None]
        print(f"  lobes: {min(i + 256, len(n))}/{len(n)} pixels", file=sys.stderr)

    def lookup(dirs, rough):
        return ggx_bruteforce((d, om, rad), rough, dirs, kernel=KERNELS[a.kernel]) @ LUMA

    def error(x):
        e = x / true_mean - 1
        return 100 * np.median(np.abs(e)), 100 * np.median(e)

    reflected = 2 * nv[:, None] * n - v
    lean = (1 - al) * (math.sqrt(1 - al) + al) if a.lean is None else a.lean
    leaned = n + lean * (reflected - n)
    leaned /= np.linalg.norm(leaned, axis=1)[:, None]
    grid = np.linspace(0.02, 1.0, 50)
    cosines = np.array([kernel_mean_cosine(x) for x in grid])
    matched = np.round(np.interp(-mean_cos, -cosines, grid), 2)
    by_matched = np.zeros(len(n))
    for q in np.unique(matched) if not a.renderer_only else ():
        m = matched == q
        by_matched[m] = lookup(centroid[m], max(q, 0.02))
    rows = [("R leaned towards n (Lagarde's lean)", lookup(leaned, r))]
    if not a.renderer_only:
        rows += [("the true lobe's centroid", lookup(centroid, r)),
                 ("the centroid, roughness matched", by_matched)]
    print(f"{src.name}, white metal, r = {r:g}, kernel {a.kernel}, {len(n)} pixels; median |error| and signed median"
          f" of one lookup against the true lobe's mean (matched roughness: median {np.median(matched):.2f}):")
    for name, x in rows:
        med, signed = error(x)
        print(f"  {name:40s} {med:5.2f} %  {signed:+5.2f} %")
    e = np.abs(rows[0][1] / true_mean - 1)
    bins = [(0.0, 0.5), (0.5, 0.75), (0.75, 0.9), (0.9, 1.01)]
    print("  Lagarde's lean by n·v: " + ", ".join(
        f"{lo:g}–{min(hi, 1):g}: {100 * np.median(e[(nv >= lo) & (nv < hi)]):.2f} %" for lo, hi in bins))


if __name__ == "__main__":
    main()
