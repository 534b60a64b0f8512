"""Where methods fail (docs/stability.md): experiments that put a technique where it is known to
break, measure it against an exact reference, and chart the failure with and without the
renderer's mitigation. Each section writes OUT/<section>.json and a figure OUT/<section>.png.

Sections:
  sun  SH ringing under a small bright sun: a Lambertian sphere under a sky + a 0.9 deg sun of
       growing share of the power; order-2 SH alone, SH with the weakest Hann window that keeps
       it non-negative (`pytools prefilter --window auto`), and the renderer's default (the sun
       taken out of the SH as a directional light, src/ibl/dominant.rs). Reference: the exact
       irradiance of the probe's texels, E(n) = pi L_sky + sum_sun L dOmega max(n.d, 0).
  layouts  the mirror ball's and the angular map's singular direction: a probe round-tripped
       through each layout, error against the angle from +Z (stability_layouts.py).
  shading  flat / Gouraud / Phong (mesh and exact) highlights on coarse spheres
       (stability_shading.py).
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from . import cli, ibl_cli
from . import io as pio
from .io import ToolError

SUN_DIR = np.array([1.0, 0.6, 0.4]) / np.linalg.norm([1.0, 0.6, 0.4])
SKY = np.array([0.3, 0.4, 0.6])
SUN_RADIUS_DEG = 0.9
LUMA = np.array([0.2126, 0.7152, 0.0722])


def latlong_texels(w: int, h: int):
    """Texel-centre directions (h, w, 3) and solid angles (h, w) of a w x h lat-long
    (pytools.layouts.LatLong, docs/conventions.md)."""
    from .layouts import LatLong
    lay = LatLong(w, h)
    d, _ = lay.texel_dirs()
    return d.reshape(h, w, 3), lay.solid_angles().reshape(h, w)


def sun_probe(share: float, w: int = 1024, h: int = 512):
    """A uniform sky and a sun disc holding `share` of the luminance power. Returns the image
    (h, w, 3) and the sun's texels as (directions (k, 3), radiance x solid angle (k, 3))."""
    d, omega = latlong_texels(w, h)
    disc = d @ SUN_DIR > np.cos(np.radians(SUN_RADIUS_DEG))
    sky_power = float(omega[~disc].sum() * (SKY @ LUMA))
    l_sun = share / (1 - share) * sky_power / float(omega[disc].sum())
    img = np.broadcast_to(SKY, (h, w, 3)).copy()
    img[disc] = l_sun
    return img, (d[disc], np.full((int(disc.sum()), 3), l_sun) * omega[disc][:, None])


SCENE = """[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = {size}
height = {size}
[probe]
path = "sun.exr"
{probe_extra}
[render]
dominant_light = {dominant}
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "chalk"
"""

METHODS = {
    "sh": "order-2 SH alone",
    "sh_hann_auto": "SH, weakest non-negative Hann window",
    "sun_extracted": "renderer default: sun taken out as a directional light",
}


def _run(cmd, what):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=900)
    if r.returncode != 0:
        raise ToolError(f"{what} failed: {r.stderr.strip() or r.stdout.strip()}")
    return r


def sphere_normals(size: int):
    """Unit normals (size, size, 3) of the unit sphere seen by SCENE's camera (NaN off it) and
    the cosine to the viewer, through pixel centres."""
    from .scene import Camera
    cam = Camera(np.array([0.0, 0.0, 4.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), 35.0, size, size)
    rays = cam.rays(1)[:, :, 0, :]
    o = cam.position
    b = rays @ o
    disc = b * b - (o @ o - 1.0)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    n = o + rays * t[..., None]
    return n, -(rays * n).sum(-1)


def sun(ibl: Path, out: Path, shares=(0.25, 0.5, 0.75, 0.9), size: int = 128, log=print) -> dict:
    """The `sun` section (module docstring)."""
    out.mkdir(parents=True, exist_ok=True)
    n, facing = sphere_normals(size)
    cos_sun = n @ SUN_DIR
    keep = facing > 0.3                     # silhouette pixels mix with the background
    lit, dark = keep & (cos_sun > 0.3), keep & (cos_sun < -0.3)
    rows, images = [], {}
    t0 = time.time()
    for share in shares:
        img, (sd, sp) = sun_probe(share)
        case = out / f"sun_{int(round(share * 100))}"
        case.mkdir(exist_ok=True)
        pio.write_exr(case / "sun.exr", img.astype(np.float32))
        exact = np.pi * SKY + np.einsum("hwk,kc->hwc", np.maximum(np.nan_to_num(n) @ sd.T, 0), sp)
        expected = 0.8 * exact / np.pi
        row = {"share": share}
        for method in METHODS:
            extra, dominant = "", "true"
            if method == "sh":
                dominant = "false"
            elif method == "sh_hann_auto":
                _run([sys.executable, "-m", "pytools", "prefilter", case / "sun.exr", "--out", case / "pre",
                      "--window", "auto"], "pytools prefilter")
                extra = 'prefiltered = "pre"'
            scene = case / f"{method}.toml"
            scene.write_text(SCENE.format(size=size, probe_extra=extra, dominant=dominant))
            ibl_cli.render(ibl, scene, case / method, timeout=900)
            got = pio.read_exr(case / method / "frame.exr")[..., :3].astype(np.float64)
            rel = (np.abs(got - expected) / expected).max(-1)
            row[method] = {
                "lit_median": float(np.median(rel[lit])), "dark_median": float(np.median(rel[dark])),
                "lit_p90": float(np.percentile(rel[lit], 90)),
                "dark_p90": float(np.percentile(rel[dark], 90)),
                "min_pixel": float(np.nanmin(got)), "finite": bool(np.isfinite(got).all()),
            }
            images[(share, method)] = (got, rel)
            log(f"sun share {share:.2f} {method:>14}: median error lit "
                f"{row[method]['lit_median'] * 100:6.2f} %, dark {row[method]['dark_median'] * 100:6.2f} %")
        rows.append(row)
    res = {
        "section": "sun",
        "what": "Lambertian sphere (albedo 0.8) under a uniform sky + a 0.9 deg sun, camera "
                f"{size}x{size}, the renderer's defaults otherwise",
        "metric": "relative error of the pixel against 0.8 E(n)/pi, E the exact irradiance of the "
                  "probe's texels (max over channels); median over the lit (n.sun > 0.3) and dark "
                  "(n.sun < -0.3) sides, silhouette pixels (n.v < 0.3) left out",
        "methods": METHODS, "rows": rows, "seconds": round(time.time() - t0, 1),
    }
    (out / "sun.json").write_text(json.dumps(res, indent=1))
    _sun_figure(res, images, out / "sun.png", lit | dark)
    return res


def _sun_figure(res, images, path: Path, mask) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(12, 6.5))
    gs = fig.add_gridspec(2, 4)
    ax = fig.add_subplot(gs[:, :2])
    shares = [r["share"] for r in res["rows"]]
    for method, style in zip(METHODS, ("o-", "s--", "^-")):
        for side, c in (("dark", "tab:blue"), ("lit", "tab:orange")):
            ax.plot(shares, [max(r[method][f"{side}_median"], 1e-5) * 100 for r in res["rows"]], style,
                    color=c, label=f"{side} side, {METHODS[method]}")
    ax.axhline(10, color="tab:blue", lw=0.8, ls=":")
    ax.axhline(3, color="tab:orange", lw=0.8, ls=":")
    ax.set_yscale("log")
    ax.set_xlabel("sun's share of the probe's power")
    ax.set_ylabel("median relative error against the exact irradiance (%)")
    ax.set_title("SH ringing under a 0.9° sun (bounds: dark 10 %, lit 3 %)")
    ax.legend(fontsize=7)
    share = 0.75 if any(abs(s - 0.75) < 1e-9 for s in shares) else shares[-1]
    for k, method in enumerate(("sh", "sun_extracted")):
        got, rel = images[(share, method)]
        a = fig.add_subplot(gs[k, 2])
        a.imshow(np.clip(got / (1 + got), 0, 1) ** (1 / 2.2))
        a.set_title(f"{'SH alone' if method == 'sh' else 'sun taken out'} (share {share})", fontsize=8)
        a.axis("off")
        b = fig.add_subplot(gs[k, 3])
        im = b.imshow(np.where(mask, rel * 100, np.nan), vmin=0, vmax=60, cmap="magma")
        b.set_title("relative error (%)", fontsize=8)
        b.axis("off")
        fig.colorbar(im, ax=b, fraction=0.046)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _shading(ibl: Path, out: Path, log=print) -> dict:
    from .stability_shading import run
    return run(ibl, out, log=log)


def _layouts(ibl: Path, out: Path, log=print) -> dict:
    from .stability_layouts import run
    return run(ibl, out, log=log)


SECTIONS = {"sun": sun, "layouts": _layouts, "shading": _shading}


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_experiment_stability(a):
    names = [n.strip() for n in a.sections.split(",") if n.strip()]
    for n in names:
        if n not in SECTIONS:
            raise ToolError(f"--sections: unknown section {n!r} (known: {', '.join(SECTIONS)})")
    for n in names:
        SECTIONS[n](ibl_cli.find(a.ibl), Path(a.out), log=cli.log)
        print(f"wrote {Path(a.out) / (n + '.json')} and {Path(a.out) / (n + '.png')}")
    return 0


def add_arguments(sub):
    """The experiment-stability subcommand of `python -m pytools`."""
    s = sub.add_parser("experiment-stability", help="where methods fail (docs/stability.md): each "
                       "section puts a technique where it breaks and charts it with and without "
                       "the renderer's mitigation (SECTION.json, SECTION.png)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--sections", default="sun", help="comma-separated: sun, layouts, shading")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN or target/debug/ibl)")
    s.set_defaults(fn=cmd_experiment_stability)
