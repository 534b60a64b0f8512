"""Glossy reflections against brute force (docs/glossy.md).

A sphere with reflectivity 1 and `reflection_shininess = n` reflects, at each pixel, the probe
convolved with the normalised Phong lobe about the reflected ray R. The reference evaluates that
integral over every probe texel (prefilter.phong_lobe_bruteforce, through
reference.render_bruteforce); the renderer reads it from its GPU-prefiltered glossy cube. The
error is the relative luminance error |Y − Y_ref| / Y_ref over the sphere's fully covered pixels
(one pixel in from the silhouette).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import cli, ibl_cli
from . import io as pio
from .io import ToolError
from .probe import load_probe

LUMA = np.array([0.2126, 0.7152, 0.0722])

# the held-out probes of the frontier suite (assets/frontier/suite.toml), box-reduced to
# 512 x 256 so that the brute force over every texel takes seconds
HELD_OUT = ("assets/probes/st_fagans_interior_1k.hdr", "assets/probes/rooitou_park_1k.hdr")
REDUCED_WIDTH = 512


def sphere_scene_text(probe: Path, shininess: float | None, size: int = 128,
                      tint=(1.0, 1.0, 1.0), render_keys: str = "") -> str:
    """One exact sphere of radius 1 at the origin seen from 4 units, reflectivity 1, no diffuse,
    no background, no bloom: what it shows is the reflection alone."""
    glossy = "" if shininess is None else f"reflection_shininess = {float(shininess)!r}\n"
    return f"""[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = {size}
height = {size}

[probe]
path = "{Path(probe).resolve()}"

[render]
background = false
{render_keys}

[post]
bloom = false

[[materials]]
name = "glossy"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
{glossy}reflection_tint = [{tint[0]!r}, {tint[1]!r}, {tint[2]!r}]

[[objects]]
shape = "sphere"
radius = 1.0
material = "glossy"
capture = false
"""


def reduce_latlong(src: Path, dst: Path, width: int = REDUCED_WIDTH) -> Path:
    """A lat-long probe box-reduced by an integer factor to `width` (EXR); kept if present."""
    if dst.is_file():
        return dst
    img = load_probe(src).image.astype(np.float64)
    h, w = img.shape[:2]
    k = max(1, w // width)
    if w % k or h % k:
        raise ToolError(f"{src}: {w}x{h} does not reduce by {k}")
    small = img.reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))
    dst.parent.mkdir(parents=True, exist_ok=True)
    pio.write_exr(dst, small.astype(np.float32))
    return dst


def render(ibl: Path, scene: Path, out: Path) -> np.ndarray:
    """The renderer's frame.exr of `scene` (RGB, float64)."""
    from .experiments import _render
    return _render(ibl, scene, out)[..., :3].astype(np.float64)


def interior(mask: np.ndarray) -> np.ndarray:
    """Pixels fully covered whose 4 neighbours are too (one pixel in from the silhouette)."""
    m = mask >= 1.0 - 1e-6
    inner = m.copy()
    inner[1:, :] &= m[:-1, :]
    inner[:-1, :] &= m[1:, :]
    inner[:, 1:] &= m[:, :-1]
    inner[:, :-1] &= m[:, 1:]
    return inner


def relative_error(frame: np.ndarray, ref: np.ndarray, mask: np.ndarray) -> dict:
    """Relative luminance error over `mask`: median, p90, p99, max; and NaN/Inf counts."""
    y, yr = frame @ LUMA, ref @ LUMA
    e = np.abs(y - yr)[mask] / np.maximum(yr[mask], 1e-12)
    return {"pixels": int(mask.sum()), "median": float(np.median(e)),
            "p90": float(np.quantile(e, 0.9)), "p99": float(np.quantile(e, 0.99)),
            "max": float(e.max()), "non_finite": int((~np.isfinite(frame)).sum())}


def compare(ibl: Path, probe: Path, shininess: float | None, work: Path, size: int = 128,
            log=None, render_keys: str = "", tag: str = "") -> dict:
    """Render the sphere of sphere_scene_text and its brute-force reference; their errors."""
    from .reference import render_bruteforce
    from .scene import load_scene
    tag = ("mirror" if shininess is None else f"n{shininess:g}") + tag
    folder = work / f"{Path(probe).stem}-{tag}"
    folder.mkdir(parents=True, exist_ok=True)
    scene_path = folder / "scene.toml"
    scene_path.write_text(sphere_scene_text(probe, shininess, size, render_keys=render_keys))
    frame = render(ibl, scene_path, folder / "render")
    t = time.perf_counter()
    ref, mask = render_bruteforce(load_scene(scene_path))
    if log:
        log(f"{folder.name}: brute force {time.perf_counter() - t:.1f} s")
    pio.write_exr(folder / "reference.exr", ref)
    err = relative_error(frame, ref.astype(np.float64), interior(mask))
    err.update(probe=str(probe), shininess=shininess)
    return err


def accuracy(ibl: Path, work: Path, probes=HELD_OUT, shininess=(8.0, 64.0), size: int = 128,
             log=print) -> list:
    """Every probe (reduced to REDUCED_WIDTH) at every n: the rows of docs/glossy.md's table."""
    rows = []
    root = Path(__file__).resolve().parents[2]
    for p in probes:
        src = Path(p) if Path(p).is_absolute() else root / p
        small = reduce_latlong(src, work / "probes" / f"{src.stem}-{REDUCED_WIDTH}.exr")
        for n in shininess:
            r = compare(ibl, small, n, work, size, log)
            log(f"{src.name} n={n:g}: median {100 * r['median']:.2f} %, p99 "
                f"{100 * r['p99']:.2f} %")
            rows.append(r)
    (work / "accuracy.json").write_text(json.dumps(rows, indent=1))
    return rows


def sun_probe(path: Path, width: int = 512, sky: float = 0.5, ratio: float = 1e5,
              radius_deg: float = 0.5, direction=(0.3, 0.8, 0.52)) -> Path:
    """A lat-long probe of a uniform-ish sky (a gentle gradient, `sky` at the horizon) with a
    sun disc `ratio` times brighter, `radius_deg` in radius (the real sun: 0.27°)."""
    h = width // 2
    v = (np.arange(h) + 0.5) / h
    u = (np.arange(width) + 0.5) / width
    theta, phi = np.meshgrid(np.pi * v, 2 * np.pi * u, indexing="ij")
    d = np.stack([np.sin(theta) * np.sin(phi), np.cos(theta), -np.sin(theta) * np.cos(phi)], -1)
    img = np.empty((h, width, 3))
    img[...] = sky * (1.0 + 0.5 * d[..., 1:2]) * np.array([0.6, 0.8, 1.0])
    s = np.asarray(direction, float)
    s /= np.linalg.norm(s)
    disc = d @ s > np.cos(np.radians(radius_deg))
    if not disc.any():
        raise ToolError(f"sun of {radius_deg}° is smaller than a texel of a {width}-wide probe")
    img[disc] = sky * ratio
    path.parent.mkdir(parents=True, exist_ok=True)
    pio.write_exr(path, img.astype(np.float32))
    return path


# ---- glossy captures: the error of a capture's face size ----------------------------------

# a speck behind the camera: alone in its scene the sphere would get no live capture
SPECK = """
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 9.0]
radius = 0.05
material = "glossy"
capture = false
"""


def capture_sizes(ibl: Path, work: Path, probes=HELD_OUT, shininess=(8.0, 64.0),
                  faces=(16, 32, 64, 128), size: int = 128, log=print) -> list:
    """The glossy sphere reading its own live capture (of the probe alone: the speck is out of
    its lobe) at each face size, against the brute force of the probe: what a capture's face
    costs in accuracy (docs/glossy.md, "Captures")."""
    from .reference import render_bruteforce
    from .scene import load_scene
    rows = []
    root = Path(__file__).resolve().parents[2]
    for p in probes:
        src = Path(p) if Path(p).is_absolute() else root / p
        small = reduce_latlong(src, work / "probes" / f"{src.stem}-{REDUCED_WIDTH}.exr")
        for n in shininess:
            folder = work / f"{src.stem}-n{n:g}-capture"
            folder.mkdir(parents=True, exist_ok=True)
            base = sphere_scene_text(small, n, size).replace("capture = false\n", "", 1) + SPECK
            ref = mask = None
            for face in (None,) + tuple(faces):
                text = base if face is None else base.replace(
                    'material = "glossy"\n', f'material = "glossy"\ncapture_resolution = {face}\n', 1)
                scene_path = folder / f"face{face or 'rule'}.toml"
                scene_path.write_text(text)
                frame = render(ibl, scene_path, folder / f"render-{face or 'rule'}")
                if ref is None:
                    ref, mask = render_bruteforce(load_scene(scene_path))
                info = json.loads((folder / f"render-{face or 'rule'}" / "frame.json").read_text())
                err = relative_error(frame, ref.astype(np.float64), interior(mask))
                err.update(probe=src.name, shininess=n, face=info["captures"][0]["resolution"],
                           rule=face is None)
                if log:
                    log(f"{src.name} n={n:g} face {err['face']}{' (rule)' if face is None else ''}: "
                        f"median {100 * err['median']:.2f} %, p90 {100 * err['p90']:.2f} %")
                rows.append(err)
    (work / "capture_sizes.json").write_text(json.dumps(rows, indent=1))
    return rows


def cmd_glossy_capture_sizes(a):
    rows = capture_sizes(ibl_cli.find(a.ibl), Path(a.work), size=a.size, log=cli.log)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_glossy_accuracy(a):
    ibl = ibl_cli.find(a.ibl)
    shininess = [float(x) for x in a.shininess.split(",")]
    work = Path(a.work)
    rows = accuracy(ibl, work, shininess=shininess, size=a.size, log=cli.log)
    sun = sun_probe(work / "probes" / "sun.exr")
    for keys, tag in (("", ""), ("dominant_light = false", "-through-the-prefilter")):
        for n in shininess:
            r = compare(ibl, sun, n, work, a.size, render_keys=keys, tag=tag)
            r["light"] = "through the prefilter" if keys else "taken out, its own lobe"
            cli.log(f"sun 1e5 n={n:g} ({r['light']}): median {100 * r['median']:.2f} %, "
                    f"p99 {100 * r['p99']:.2f} %, max {100 * r['max']:.1f} %")
            rows.append(r)
    text = json.dumps(rows, indent=1)
    (work / "accuracy.json").write_text(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


def add_arguments(sub):
    """The glossy-accuracy subcommand of `python -m pytools`."""
    s = sub.add_parser("glossy-accuracy", help="glossy spheres (reflection_shininess) under the "
                       "held-out probes and a 1e5 sun against a brute-force convolution over every "
                       "probe texel: median / p90 / p99 relative luminance error")
    s.add_argument("--work", default="out/glossy-accuracy")
    s.add_argument("--shininess", default="4,8,64,1024", help="comma-separated n values")
    s.add_argument("--size", type=int, default=128, help="image edge in pixels")
    s.add_argument("--json", help="also write the rows here")
    s.add_argument("--ibl", default=None)
    s.set_defaults(fn=cmd_glossy_accuracy)

    s = sub.add_parser("glossy-capture-sizes", help="a glossy sphere reading its live capture at "
                       "each face size (16 … 128, and the renderer's rule) against the brute force")
    s.add_argument("--work", default="out/glossy-capture-sizes")
    s.add_argument("--size", type=int, default=128, help="image edge in pixels")
    s.add_argument("--json", help="also write the rows here")
    s.add_argument("--ibl", default=None)
    s.set_defaults(fn=cmd_glossy_capture_sizes)
