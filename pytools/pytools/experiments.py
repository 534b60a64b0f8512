"""Measured experiments that tie the renderer to a reference.

`captures`: does a dynamic cube capture make a mirror sphere right? A mirror sphere beside a
diffuse sphere on a diffuse ground plane under a real probe, rendered by `ibl render` with the
mirror's live capture and with the static probe alone (`capture = false`), against a Mitsuba 3
path-traced reference of the same scene. The metric is the **median relative luminance error
over the mirror sphere's pixels** (silhouette eroded): Mitsuba also renders caustics and
multiple bounces on the ground that no real-time method has, and a median over the mirror
ignores those few outliers and the path tracer's fireflies while still seeing whether the
neighbour and the ground are in the reflection at all."""
from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np

from . import io as pio
from .check import erode
from .io import ToolError
from .reference import cast, load_meshes, render_mitsuba
from .scene import load_scene

SCENE = """\
[camera]
position = [0.0, 2.6, 3.4]
look_at = [0.0, 0.35, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 35.0
width = {width}
height = {height}

[probe]
path = "{probe}"

[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0

[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"

[[materials]]
name = "ground"
diffuse = [0.5, 0.5, 0.5]
lighting = "lambert"

[[objects]]
name = "mirror"
shape = "sphere"
center = [-0.55, 0.5, 0.0]
radius = 0.5
segments = 128
rings = 64
material = "mirror"
{capture}

[[objects]]
name = "chalk"
shape = "sphere"
center = [0.5, 0.5, 0.0]
radius = 0.5
material = "chalk"

[[objects]]
name = "ground"
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 8.0
material = "ground"
"""


def lum(c):
    return 0.2126 * c[..., 0] + 0.7152 * c[..., 1] + 0.0722 * c[..., 2]


def _render(ibl: Path, scene: Path, out: Path) -> np.ndarray:
    r = subprocess.run([str(ibl), "render", str(scene), "--out", str(out)], capture_output=True, text=True,
                       timeout=600)
    if r.returncode != 0:
        raise ToolError(f"{scene}: ibl render failed: {r.stderr.strip()}")
    return pio.read_exr(out / "frame.exr")


def captures(ibl: Path, probe: Path, out: Path, width: int = 256, height: int = 192, spp: int = 256,
             capture_resolution: int = 256, log=print) -> dict:
    """Run the experiment; write scenes, frames, the reference and results.json into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    fmt = dict(width=width, height=height, probe=Path(probe).resolve())
    dyn = out / "dynamic.toml"
    dyn.write_text(SCENE.format(capture=f"capture_resolution = {capture_resolution}", **fmt))
    sta = out / "static.toml"
    sta.write_text(SCENE.format(capture="capture = false", **fmt))
    img_dyn = _render(ibl, dyn, out / "dynamic")
    img_sta = _render(ibl, sta, out / "static")

    scene = load_scene(dyn)
    t0 = time.time()
    ref, variant = render_mitsuba(scene, spp=spp, max_depth=8, progress=log is not None)
    ref_s = time.time() - t0
    pio.write_exr(out / "mitsuba.exr", ref)

    meshes = load_meshes(scene)
    d = scene.camera.rays(1).reshape(-1, 3)
    _, oid, normal, p = cast(scene, scene.camera.position, d, meshes)
    mirror = erode((oid == 0).reshape(height, width), 2)
    if mirror.sum() < 100:
        raise ToolError("mirror sphere covers too few pixels")
    # mirror pixels whose reflected ray hits the local scene (ground or the other sphere): the
    # part of the reflection a static probe cannot show
    r = d - 2.0 * np.einsum("ij,ij->i", d, normal)[:, None] * normal
    local = np.zeros(len(d), bool)
    sel = np.flatnonzero(mirror.reshape(-1))
    for k in sel:
        _, o2, _, _ = cast(scene, p[k] + 1e-4 * normal[k], r[k:k + 1], meshes)
        local[k] = o2[0] > 0
    local = local.reshape(height, width) & mirror

    def errors(img):
        rel = np.abs(lum(img) - lum(ref)) / np.maximum(lum(ref), 1e-3)

        def stats(m):
            v = rel[m]
            return {"pixels": int(m.sum()), "median_rel": float(np.median(v)), "mean_rel": float(v.mean()),
                    "p90_rel": float(np.percentile(v, 90))}
        return {**stats(mirror), "reflecting_local_scene": stats(local), "reflecting_probe": stats(mirror & ~local)}

    res = {
        "metric": "relative luminance error |L - L_ref| / L_ref over the mirror sphere's pixels "
                  "(mask eroded by 2 px); median is the headline figure",
        "width": width, "height": height, "spp": spp, "mitsuba_variant": variant,
        "mitsuba_seconds": round(ref_s, 2), "capture_resolution": capture_resolution,
        "mirror_pixels": int(mirror.sum()),
        "dynamic_capture": errors(img_dyn), "static_probe": errors(img_sta),
    }
    (out / "results.json").write_text(json.dumps(res, indent=1))
    return res
