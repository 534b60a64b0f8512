"""`pbr` spheres against the exact integral (docs/pbr.md, "Accuracy").

A sphere of radius 1 seen from 4 units reflects, at each pixel, ∫ L(l) f(l, v) (n·l) dl with
f glTF's metallic-roughness BRDF (brdf.py) and the specular energy-compensated as the renderer
defines it (× 1 + F0 (1/E_ss − 1), E_ss by brdf.single_scatter_albedo). The reference integrates
the full BRDF per pixel — not the split sum:
  * the diffuse, and the specular at roughness ≥ TEXEL_SUM_MIN_ROUGHNESS, over every probe
    texel (each a small light of its solid angle);
  * the specular of sharper lobes, which a texel resolves no longer, by importance sampling D
    with SHARP_SAMPLES seeded directions per pixel and bilinear probe lookups.
It is evaluated on every STEP-th pixel across and down of the sphere's interior (one pixel in
from the silhouette), as the mean of AA × AA stratified points of the pixel (a pixel shows the
mean over its area: a near-mirror's reflection changes within it). The error is the relative luminance error |Y − Y_ref| / Y_ref there.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from . import brdf, cli, ibl_cli
from . import io as pio
from .glossy import HELD_OUT, LUMA, REDUCED_WIDTH, interior, reduce_latlong, render
from .io import ToolError
from .prefilter import _frame

STEP = 3
AA = 2
SHARP_SAMPLES = 1024
TEXEL_SUM_MIN_ROUGHNESS = 0.2
ROUGHNESS = (0.05, 0.25, 0.5, 1.0)
# (name, base colour, metallic)
KINDS = (("metal", (1.0, 1.0, 1.0), 1.0), ("dielectric", (0.8, 0.8, 0.8), 0.0))


def sphere_scene_text(probe, base, metallic: float, roughness: float, size: int = 128,
                      render_keys: str = "") -> str:
    """One exact `pbr` sphere of radius 1 at the origin seen from 4 units; no background, no
    bloom, no capture."""
    b = ", ".join(repr(float(x)) for x in base)
    return f"""[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = {size}
height = {size}

[probe]
{'color = [1.0, 1.0, 1.0]' if probe is None else f'path = "{Path(probe).resolve()}"'}

[render]
background = false
{render_keys}

[post]
bloom = false

[[materials]]
name = "pbr"
lighting = "pbr"
base_color = [{b}]
metallic = {float(metallic)!r}
roughness = {float(roughness)!r}

[[objects]]
shape = "sphere"
radius = 1.0
material = "pbr"
capture = false
"""


def sphere_pixels(scene, step: int = STEP, aa: int = 1):
    """The sphere's sampled interior pixels: (rows, cols, n (M, aa², 3), v (M, aa², 3)) for the
    scene's one sphere, its normals and view directions at aa × aa stratified points of each
    pixel (aa = 1: the centre, (M, 3))."""
    cam = scene.camera
    ob = scene.objects[0]
    c, r = np.asarray(ob.center, float), float(ob.radius)
    o = np.asarray(cam.position, float)

    def hits(d):
        oc = o - c
        b = d @ oc
        disc = b * b - (oc @ oc - r * r)
        return disc, b

    sub = cam.rays(4)
    disc, _ = hits(sub.reshape(-1, 3))
    cover = (disc >= 0).reshape(cam.height, cam.width, -1).mean(axis=2)
    inner = interior(cover)
    pick = np.zeros_like(inner)
    pick[::step, ::step] = True
    rows, cols = np.nonzero(inner & pick)
    d = cam.rays(aa)[rows, cols]
    disc, b = hits(d.reshape(-1, 3))
    t = -b - np.sqrt(np.maximum(disc, 0))
    n = ((o + t[:, None] * d.reshape(-1, 3) - c) / r).reshape(d.shape)
    if aa == 1:
        return rows, cols, n[:, 0], -d[:, 0]
    return rows, cols, n, -d


def reference(scene, aa: int = AA, log=None):
    """The exact integral at the sampled pixels, the mean over aa × aa points of each:
    (rows, cols, radiance (M, 3))."""
    m = scene.objects[0].material
    if m.lighting != "pbr":
        raise ToolError(f"material {m.name!r} is not lighting = \"pbr\"")
    rows, cols, n, v = sphere_pixels(scene, aa=aa)
    k = n.shape[1]
    n, v = n.reshape(-1, 3), v.reshape(-1, 3)
    probe = scene.probe.load()
    d, om, rad = probe.texels()
    lw = (rad * om[:, None]).astype(np.float32)
    D = d.astype(np.float32)
    f0, cdiff, a = brdf.material_terms(m.base_color, m.metallic, m.roughness, m.ior)
    nv = np.clip(np.einsum("ij,ij->i", n, v), 1e-4, 1.0)
    grid = np.linspace(0.0, 1.0, 65)[1:]
    e_ss = np.interp(nv, grid, brdf.single_scatter_albedo(grid, m.roughness))
    comp = 1.0 + f0[None, :] * (1.0 / np.maximum(e_ss, 1e-3)[:, None] - 1.0)
    s1 = np.zeros((len(n), 3))
    s2 = np.zeros((len(n), 3))
    s3 = np.zeros((len(n), 3))
    sharp = m.roughness < TEXEL_SUM_MIN_ROUGHNESS
    t0 = time.perf_counter()
    for i in range(0, len(n), 128):
        sl = slice(i, i + 128)
        nl = n[sl].astype(np.float32) @ D.T
        vd = v[sl].astype(np.float32) @ D.T
        w1, w2, w3 = brdf.weights(nl, nv[sl, None].astype(np.float32), vd, np.float32(a))
        s3[sl] = w3 @ lw
        if not sharp:
            s1[sl] = w1 @ lw
            s2[sl] = w2 @ lw
        if log and i % 1024 == 0:
            log(f"  texels: {i}/{len(n)} pixels, {time.perf_counter() - t0:.0f} s")
    if sharp:
        h_local = brdf.ggx_half_vectors(SHARP_SAMPLES, a, seed=2)
        t, b = _frame(n)
        F = np.stack([t, b, n], axis=2)   # columns t, b, n (common.wgsl tangent_frame)
        for i in range(len(n)):
            h = h_local @ F[i].T
            vh = h @ v[i]
            l = 2 * vh[:, None] * h - v[i]
            nl = l @ n[i]
            nh = h @ n[i]
            ok = (nl > 0) & (vh > 0)
            g = np.where(ok, brdf.smith_visibility(np.maximum(nl, 0), nv[i], a) * nl * 4 * vh
                         / np.maximum(nh, 1e-9), 0.0)
            L = probe.lookup(l)
            fc = (1 - np.clip(vh, 0, 1)) ** 5
            s1[i] = (L * g[:, None]).mean(axis=0)
            s2[i] = (L * (fc * g)[:, None]).mean(axis=0)
    spec = comp * (f0 * s1 + (1 - f0) * s2)
    out = spec + cdiff * (1 - f0) * s3
    return rows, cols, out.reshape(-1, k, 3).mean(axis=1)


def compare(ibl, probe, kind, roughness: float, work: Path, size: int = 128, log=None,
            render_keys: str = "") -> dict:
    from .scene import load_scene
    name, base, metallic = next(k for k in KINDS if k[0] == kind)
    tag = "uniform" if probe is None else Path(probe).stem
    folder = work / f"{tag}-{name}-r{roughness:g}"
    folder.mkdir(parents=True, exist_ok=True)
    scene_path = folder / "scene.toml"
    scene_path.write_text(sphere_scene_text(probe, base, metallic, roughness, size, render_keys))
    frame = render(ibl, scene_path, folder / "render")
    t = time.perf_counter()
    rows, cols, ref = reference(load_scene(scene_path), log=log)
    got = frame[rows, cols]
    y, yr = got @ LUMA, ref @ LUMA
    e = np.abs(y - yr) / np.maximum(yr, 1e-12)
    row = {"probe": tag, "kind": name, "roughness": roughness, "pixels": int(len(e)),
           "median": float(np.median(e)), "p90": float(np.quantile(e, 0.9)),
           "max": float(e.max()), "signed_median": float(np.median((y - yr) / np.maximum(yr, 1e-12))),
           "non_finite": int((~np.isfinite(frame)).sum()), "reference_s": time.perf_counter() - t}
    np.savez(folder / "reference.npz", rows=rows, cols=cols, ref=ref, got=got)
    return row


def accuracy(ibl, work: Path, probes=HELD_OUT, roughness=ROUGHNESS, kinds=("metal", "dielectric"),
             size: int = 128, render_keys: str = "", log=print) -> list:
    """Every probe (reduced to REDUCED_WIDTH) × kind × roughness: docs/pbr.md's table."""
    rows = []
    root = Path(__file__).resolve().parents[2]
    total = len(probes) * len(kinds) * len(roughness)
    t0 = time.perf_counter()
    for p in probes:
        src = Path(p) if Path(p).is_absolute() else root / p
        small = reduce_latlong(src, work / "probes" / f"{src.stem}-{REDUCED_WIDTH}.exr")
        for kind in kinds:
            for r in roughness:
                row = compare(ibl, small, kind, r, work, size, render_keys=render_keys)
                rows.append(row)
                log(f"[{len(rows)}/{total}, {time.perf_counter() - t0:.0f} s] {src.name} {kind} "
                    f"r={r:g}: median {100 * row['median']:.2f} %, p90 {100 * row['p90']:.2f} %")
    (work / "accuracy.json").write_text(json.dumps(rows, indent=1))
    return rows


def cmd_pbr_accuracy(a):
    ibl = ibl_cli.find(a.ibl)
    roughness = [float(x) for x in a.roughness.split(",")]
    kinds = tuple(a.kinds.split(","))
    if not set(kinds) <= {"metal", "dielectric"}:
        raise ToolError(f"--kinds must name metal and/or dielectric, got {a.kinds}")
    rows = accuracy(ibl, Path(a.work), roughness=roughness, kinds=kinds, size=a.size,
                    render_keys="\n".join(a.render), log=cli.log)
    text = json.dumps(rows, indent=1)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


def add_arguments(sub):
    """The pbr-accuracy subcommand of `python -m pytools`."""
    s = sub.add_parser("pbr-accuracy", help="pbr spheres (metal, dielectric) under the held-out "
                       "probes against the exact integral of the glTF BRDF: median / p90 relative "
                       "luminance error")
    s.add_argument("--work", default="out/pbr-accuracy")
    s.add_argument("--roughness", default=",".join(f"{r:g}" for r in ROUGHNESS),
                   help="comma-separated perceptual roughness values")
    s.add_argument("--size", type=int, default=128, help="image edge in pixels")
    s.add_argument("--json", help="also write the rows here")
    s.add_argument("--ibl", default=None)
    s.add_argument("--kinds", default="metal,dielectric", help="metal, dielectric or both")
    s.add_argument("--render", action="append", default=[], metavar="KEY = VALUE",
                   help="a line for the spheres' [render] table, e.g. 'specular_samples = 256' "
                        "(repeatable)")
    s.set_defaults(fn=cmd_pbr_accuracy)
