"""Local reflections in the right place (docs/reflections.md): a mirror sphere beside a chalk
sphere on a ground plane, its live capture looked up from the capture's centre
(`[render] parallax_steps = 0`, as if the neighbours were infinitely far) and through the
distance impostor (2, 4, 8 steps of its linear search), against a Mitsuba 3 path-traced reference of the same
scene. The metric is experiments.py's: the relative luminance error over the mirror's pixels
(mask eroded by 2 px), median and p90, and over the mirror pixels whose reflected ray meets
the local scene."""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import ibl_cli
from . import io as pio
from .check import erode
from .experiments import SCENE, lum
from .io import ToolError
from .reference import cast, load_meshes, render_mitsuba
from .scene import load_scene

REPO = Path(__file__).resolve().parents[2]

# experiments.py's mirror and chalk sphere, 2.2 apart (centre to centre), seen from the mirror's side
PLACES = dict(camera="[-0.4, 1.5, 3.6]", look_at="[-0.3, 0.4, 0.0]", mirror="[-1.1, 0.5, 0.0]",
              chalk="[1.1, 0.5, 0.0]")

STEPS = (0, 4, 8, 16)


def mirror_masks(scene, width, height):
    """The mirror's pixels (eroded 2 px) and those of them whose reflected ray meets the
    local scene (the ground or the other sphere)."""
    meshes = load_meshes(scene)
    d = scene.camera.rays(1).reshape(-1, 3)
    _, oid, normal, p = cast(scene, scene.camera.position, d, meshes)
    mirror = erode((oid == 0).reshape(height, width), 2)
    if mirror.sum() < 100:
        raise ToolError("the mirror sphere covers too few pixels")
    r = d - 2.0 * np.einsum("ij,ij->i", d, normal)[:, None] * normal
    sel = np.flatnonzero(mirror.reshape(-1))
    local = np.zeros(len(d), bool)
    for k in sel:   # cast takes one origin
        _, o2, _, _ = cast(scene, p[k] + 1e-4 * normal[k], r[k:k + 1], meshes)
        local[k] = o2[0] > 0
    return mirror, local.reshape(height, width) & mirror


def stats(rel, m):
    v = rel[m]
    return {"pixels": int(m.sum()), "median_rel": float(np.median(v)),
            "p90_rel": float(np.percentile(v, 90)), "mean_rel": float(v.mean())}


def measure(ibl: Path, scene_path: Path, out: Path, spp: int, log=print) -> dict:
    """One scene (its first object the mirror) at each of STEPS against its Mitsuba reference
    (cached in OUT as mitsuba_SPP.exr)."""
    out.mkdir(parents=True, exist_ok=True)
    frames = {}
    for steps in STEPS:
        frames[steps] = pio.read_exr(ibl_cli.render(ibl, scene_path, out / f"steps{steps}", "--set",
                                                    f"render.parallax_steps={steps}", timeout=600) / "frame.exr")
        if log:
            log(f"{scene_path.name}: rendered parallax_steps = {steps}")
    scene = load_scene(scene_path)
    cached = out / f"mitsuba_{spp}.exr"
    if cached.is_file():
        ref, variant, seconds = pio.read_exr(cached), "cached", 0.0
    else:
        t0 = time.time()
        ref, variant = render_mitsuba(scene, spp=spp, max_depth=8, progress=log is not None)
        seconds = time.time() - t0
        pio.write_exr(cached, ref)
    mirror, local = mirror_masks(scene, scene.camera.width, scene.camera.height)
    res = {"scene": str(scene_path), "spp": spp, "mitsuba_variant": variant, "mitsuba_seconds": round(seconds, 1),
           "steps": {}}
    for steps, img in frames.items():
        rel = np.abs(lum(img) - lum(ref)) / np.maximum(lum(ref), 1e-3)
        res["steps"][str(steps)] = {"mirror": stats(rel, mirror), "local": stats(rel, local)}
        pio.write_exr(out / f"error_steps{steps}.exr", np.repeat((rel * mirror)[..., None], 3, axis=2))
    return res


def run(ibl: Path, probe: Path, out: Path, width=320, height=240, spp=1024, log=print) -> dict:
    """The pair 2.2 apart under `probe`, and the frontier's dynamic scene (mirror and chalk
    1.05 apart under St Fagans) -> OUT/results.json."""
    out.mkdir(parents=True, exist_ok=True)
    pair = out / "pair.toml"
    pair.write_text(SCENE.format(width=width, height=height, probe=Path(probe).resolve(), capture="", **PLACES))
    res = {"metric": "relative luminance error |L - L_ref| / L_ref over the mirror sphere's pixels "
                     "(mask eroded by 2 px); local: those whose reflected ray meets another object",
           "probe": str(Path(probe).name),
           "scenes": {"pair": measure(ibl, pair, out / "pair", spp, log),
                      "dynamic": measure(ibl, REPO / "assets" / "frontier" / "dynamic.toml", out / "dynamic", spp, log)}}
    (out / "results.json").write_text(json.dumps(res, indent=1))
    return res


def figure(out: Path, png: Path, spp: int, steps=4):
    """Each scene's mirror: from the centre, through the impostor, Mitsuba, and the two
    relative-error maps (0 … 20 %)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def tone(x):
        return np.clip(x / (1 + x), 0, 1) ** (1 / 2.2)

    scenes = json.loads((out / "results.json").read_text())["scenes"]
    names = tuple(scenes)
    fig, axes = plt.subplots(len(names), 5, figsize=(15, 3.4 * len(names)))
    for row, name in zip(axes, names):
        d = out / name
        ref = pio.read_exr(d / f"mitsuba_{spp}.exr")
        ims = [pio.read_exr(d / f"steps{k}" / "frame.exr") for k in (0, steps)]
        scene = load_scene(scenes[name]["scene"])
        mirror, _ = mirror_masks(scene, scene.camera.width, scene.camera.height)
        ys, xs = np.nonzero(mirror)
        pad = 6
        crop = np.s_[max(ys.min() - pad, 0):ys.max() + pad, max(xs.min() - pad, 0):xs.max() + pad]
        panels = [tone(ims[0][crop]), tone(ims[1][crop]), tone(ref[crop])]
        for im in ims:
            rel = np.abs(lum(im) - lum(ref)) / np.maximum(lum(ref), 1e-3) * mirror
            panels.append(rel[crop])
        titles = ["from the capture's centre", f"distance impostor ({steps} steps)", "Mitsuba 3",
                  "error, from the centre", "error, impostor"]
        for ax, im, title in zip(row, panels, titles):
            if im.ndim == 2:
                ax.imshow(im, cmap="magma", vmin=0, vmax=0.2)
            else:
                ax.imshow(im)
            ax.set_title(f"{name}: {title}", fontsize=9)
            ax.axis("off")
    fig.tight_layout()
    fig.savefig(png, dpi=90)


def add_arguments(sub):
    p = sub.add_parser("experiment-reflections",
                       help="a mirror beside a chalk sphere against Mitsuba 3, its capture looked up "
                            "from the centre and through the distance impostor (results.json)")
    p.add_argument("--probe", type=Path, default=REPO / "assets" / "probes" / "rooitou_park_1k.hdr")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--ibl", help="renderer binary (default $IBL_BIN or target/debug/ibl)")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--spp", type=int, default=1024)
    p.add_argument("--figure", type=Path, help="also write the picture of docs/reflections.md here")
    p.set_defaults(fn=_main)


def _main(a):
    res = run(ibl_cli.find(a.ibl), a.probe, a.out, a.width, a.height, a.spp)
    for name, sc in res["scenes"].items():
        for steps, r in sc["steps"].items():
            m, lo = r["mirror"], r["local"]
            print(f"{name} parallax_steps {steps}: mirror median {100 * m['median_rel']:.2f} % "
                  f"p90 {100 * m['p90_rel']:.1f} % | local median {100 * lo['median_rel']:.2f} % "
                  f"p90 {100 * lo['p90_rel']:.1f} % ({lo['pixels']} of {m['pixels']} px)")
    if a.figure:
        figure(Path(a.out), a.figure, a.spp)
    return 0
