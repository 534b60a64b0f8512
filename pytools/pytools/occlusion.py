"""Ambient occlusion alone (docs/occlusion.md): a scene's *white* version and its reference.

Under a uniform white environment of radiance 1, with every material Lambertian of albedo 1 and
no lights, the light leaving a point is (1/π) ∫ V(ω) cos θ dω: the cosine-weighted visibility
that `[render] occlusion = "baked"` stores. So the renderer's frame of the white scene *is* its
occlusion, and Mitsuba 3 path-traces the same quantity with one bounce (max_depth 2: camera →
surface → environment; the local scene's own light is left out, as the renderer leaves it out).
"""
from __future__ import annotations

import json
import os
import tomllib
from pathlib import Path

import numpy as np

from . import cli, ibl_cli
from . import io as pio
from .io import ToolError

LUMA = np.array([0.2126, 0.7152, 0.0722])


def absolute_scene(scene_path) -> dict:
    """A scene file as a dict with its file paths (probe, prefiltered folder, glTF models,
    vignette image) made absolute, so that it can be written anywhere."""
    scene_path = Path(scene_path)
    try:
        data = tomllib.loads(scene_path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ToolError(f"{scene_path}: cannot read the scene: {exc}") from None
    absolute = lambda rel: str((scene_path.parent / rel).resolve())  # noqa: E731
    for table, key in (("probe", "path"), ("probe", "prefiltered"), ("post", "vignette_image")):
        if isinstance(data.get(table), dict) and key in data[table]:
            data[table] = dict(data[table], **{key: absolute(data[table][key])})
    data["objects"] = [dict(o, path=absolute(o["path"])) if "path" in o else o
                       for o in data.get("objects", [])]
    return data


def render_mode(ibl, data: dict, mode: str, work: Path) -> Path:
    """Render the scene dict (absolute paths) with `[render] occlusion = mode` into work/mode;
    returns that folder."""
    from .frontier import toml_text
    d = dict(data, render=dict(data.get("render", {}), occlusion=mode))
    p = work / f"{mode}.toml"
    p.write_text(toml_text(d))
    return ibl_cli.render(ibl, p, work / mode)


def white_scene(data: dict, base: Path) -> dict:
    """The white version of a scene dict (`base`: the scene's folder, for its relative paths):
    probe `color = [1, 1, 1]`, every material Lambertian with albedo 1 and no mirror, no lights,
    no ambient; `[render]` keeps its keys (the occlusion settings among them) with `occlusion`
    "baked" unless it is set to another mode, and `local_light = false`: the white frame is the
    occlusion alone, one bounce."""
    out = {k: v for k, v in data.items() if k not in ("lights", "ambient", "probe", "materials")}
    render = dict(data.get("render", {}))
    if render.get("occlusion", "auto") == "auto":
        render["occlusion"] = "baked"
    out["render"] = dict(render, local_light=False)
    out["probe"] = {"color": [1.0, 1.0, 1.0]}
    out["materials"] = [{"name": m["name"], "diffuse": [1.0, 1.0, 1.0], "lighting": "lambert",
                         **({"shading": m["shading"]} if "shading" in m else {})}
                        for m in data.get("materials", [])]
    if not out["materials"]:
        out["materials"] = [{"name": "white", "diffuse": [1.0, 1.0, 1.0], "lighting": "lambert"}]
    objects = []
    for o in data.get("objects", []):
        o = dict(o)
        if "path" in o:  # glTF files: absolute, the white scene is written elsewhere
            o["path"] = str((base / o["path"]).resolve())
        if "material_overrides" in o or o.get("shape") == "gltf":
            o.pop("material_overrides", None)
            if out["materials"]:
                o["material"] = out["materials"][0]["name"]
        objects.append(o)
    out["objects"] = objects
    return out


def write_white_scene(scene_path, out_path, width: int | None = None,
                      height: int | None = None) -> Path:
    """Write the white version of the scene file `scene_path` to `out_path` (optionally at
    another size) and return its path."""
    from .frontier import toml_text
    scene_path = Path(scene_path)
    try:
        data = tomllib.loads(scene_path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ToolError(f"{scene_path}: cannot read the scene: {exc}") from None
    white = white_scene(data, scene_path.parent)
    if width or height:
        white["camera"] = dict(white["camera"], **({"width": width} if width else {}),
                               **({"height": height} if height else {}))
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    out_path.write_text(toml_text(white))
    return out_path


def read_reference(path):
    """(RGB (h, w, 3), object mask (h, w)) of a reference EXR written by `pytools reference`."""
    import OpenEXR
    try:
        with OpenEXR.File(str(path)) as f:
            ch = f.channels()
            rgb = np.asarray(ch["RGB"].pixels, dtype=np.float64)
            mask = np.asarray(ch["mask"].pixels, dtype=np.float64)
    except Exception as exc:  # noqa: BLE001 (OpenEXR raises plain exceptions)
        raise ToolError(f"{path}: not a reference EXR with RGB and mask: {exc}") from None
    return rgb, mask > 0.5


def occlusion_error(frame, ref, mask) -> dict:
    """Median and 90th percentile of |Y(frame) − Y(ref)| over the objects' pixels: the
    visibility's absolute error (both are in [0, 1])."""
    frame = np.asarray(frame, dtype=np.float64)[..., :3]
    if frame.shape[:2] != ref.shape[:2]:
        raise ToolError(f"frame is {frame.shape[1]}x{frame.shape[0]}, reference "
                        f"{ref.shape[1]}x{ref.shape[0]}")
    e = np.abs(frame @ LUMA - ref @ LUMA)[mask]
    return {"pixels": int(mask.sum()), "median_abs": float(np.median(e)),
            "p90_abs": float(np.quantile(e, 0.9)), "mean_abs": float(e.mean())}


def make_reference(scene_path, out_dir, spp: int = 4096, width: int | None = None,
                   height: int | None = None, log=print) -> dict:
    """White scene (out_dir/white.toml) and its Mitsuba 3 reference (out_dir/reference.exr,
    one bounce, `spp` samples per pixel); returns the reference's record."""
    from .reference import run_reference
    out_dir = Path(out_dir)
    white = write_white_scene(scene_path, out_dir / "white.toml", width, height)
    _, _, info = run_reference(white, out_dir / "reference.exr", method="mitsuba", spp=spp,
                               max_depth=2, log=log)
    info = dict(info, source_scene=str(scene_path), white_scene="white.toml")
    (out_dir / "reference.json").write_text(json.dumps(info, indent=1) + "\n")
    return info


def figure(scene_path, white_dir, out_png, ibl, workdir) -> dict:
    """docs/images/occlusion.png: the scene with `occlusion = "none"` and at the defaults
    (`"auto"`: for a static scene with touching objects, the occlusion and the local light
    baked; PNG frames of `ibl render`), and its white version (the occlusion alone) beside the Mitsuba reference
    (white_dir/reference.exr), tone-mapped alike. Returns the white frame's error record."""
    from PIL import Image, ImageDraw
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    data = absolute_scene(scene_path)
    frames = {mode: Image.open(render_mode(ibl, data, mode, workdir) / "frame.png").convert("RGB")
              for mode in ("none", "auto")}
    ibl_cli.render(ibl, Path(white_dir) / "white.toml", workdir / "white")
    white = pio.read_image(workdir / "white" / "frame.exr")
    ref, mask = read_reference(Path(white_dir) / "reference.exr")
    err = occlusion_error(white, ref, mask)

    def grey(img):  # visibility in [0, 1], displayed with the sRGB curve
        v = np.clip(np.asarray(img, np.float64)[..., :3] @ LUMA, 0, 1)
        s = np.where(v <= 0.0031308, 12.92 * v, 1.055 * v ** (1 / 2.4) - 0.055)
        return Image.fromarray((s * 255 + 0.5).astype(np.uint8)).convert("RGB")

    w, h = frames["none"].size
    tiles = [(frames["none"], "occlusion = \"none\""),
             (frames["auto"], "defaults (auto: occlusion and local light baked)"),
             (grey(white).resize((w, h), Image.NEAREST), "white scene: the renderer"),
             (grey(ref).resize((w, h), Image.NEAREST), "white scene: Mitsuba 3, 1 bounce")]
    sheet = Image.new("RGB", (2 * w + 6, 2 * h + 6), (255, 255, 255))
    for k, (img, label) in enumerate(tiles):
        x, y = (k % 2) * (w + 6), (k // 2) * (h + 6)
        sheet.paste(img, (x, y))
        ImageDraw.Draw(sheet).text((x + 6, y + 4), label, fill=(255, 255, 160) if k < 2 else (60, 60, 60))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    sheet.save(out_png)
    return err


def full_scene_errors(scene_path, work, ibl, spp: int = 1024, modes=("auto", "none", "baked", "live"),
                      log=print) -> dict:
    """The scene at its own settings with each `occlusion` mode against Mitsuba 3 path tracing
    (max_depth 8, `spp`; cached in work/refs): each object's median relative luminance error
    over its pixels (the frontier's metric, docs/frontier.md). Returns {mode: {object: error}}."""
    from .experiments import cached_reference_objects
    from .frontier import toml_text
    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    data = absolute_scene(scene_path)
    ref_data = dict(data, render={k: v for k, v in data.get("render", {}).items()
                                  if not k.startswith("occlusion") and k != "local_light"})
    probe = Path(data["probe"]["path"]) if "path" in data.get("probe", {}) else None
    ref, _, per, _, _ = cached_reference_objects(toml_text(ref_data), probe, work / "refs", spp,
                                                 log=log)
    names = [o.get("name", f"objects[{k}]") for k, o in enumerate(data.get("objects", []))]
    Yref = np.asarray(ref, np.float64)[..., :3] @ LUMA
    out = {}
    for mode in modes:
        Y = pio.read_image(render_mode(ibl, data, mode, work) / "frame.exr").astype(np.float64) @ LUMA
        rel = np.abs(Y - Yref) / np.maximum(Yref, 1e-3)
        out[mode] = {n: float(np.median(rel[c > 0.999])) for n, c in zip(names, per) if c is not None
                     and (c > 0.999).any()}
        if log:
            log(f"  {mode}: " + ", ".join(f"{n} {e * 100:.2f} %" for n, e in out[mode].items()))
    return out


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_occlusion_reference(a):
    info = make_reference(a.scene, a.out, spp=a.spp, width=a.width, height=a.height, log=cli.log)
    cli.log(json.dumps(info))
    return 0


def cmd_occlusion_figure(a):
    err = figure(a.scene, a.reference, a.out, a.ibl, a.work)
    cli.log(json.dumps(err))
    return 0


def cmd_occlusion_accuracy(a):
    r = full_scene_errors(a.scene, a.work, a.ibl, spp=a.spp, log=cli.log)
    cli.log(json.dumps(r))
    return 0


def add_arguments(sub):
    """The occlusion-reference, occlusion-figure and occlusion-accuracy subcommands."""
    s = sub.add_parser("occlusion-reference", help="the scene's white version (white probe, "
                       "albedo 1, no lights: its frame is the ambient occlusion) and its Mitsuba 3 "
                       "one-bounce reference: OUT/white.toml, OUT/reference.exr (docs/occlusion.md)")
    s.add_argument("scene")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--spp", type=int, default=4096)
    s.add_argument("--width", type=int)
    s.add_argument("--height", type=int)
    s.set_defaults(fn=cmd_occlusion_reference)

    s = sub.add_parser("occlusion-figure", help="docs/images/occlusion.png: a scene without and "
                       "with baked occlusion, and its white version against the reference")
    s.add_argument("scene")
    s.add_argument("--reference", required=True, help="folder from occlusion-reference")
    s.add_argument("--out", required=True, help="PNG to write")
    s.add_argument("--ibl", default=os.environ.get("IBL_BIN", "target/debug/ibl"))
    s.add_argument("--work", default="out/occlusion-figure")
    s.set_defaults(fn=cmd_occlusion_figure)

    s = sub.add_parser("occlusion-accuracy", help="a scene with occlusion auto, none, baked and live "
                       "against Mitsuba 3 path tracing: each object's median relative error")
    s.add_argument("scene")
    s.add_argument("--work", default="out/occlusion-accuracy", help="output folder (refs cached)")
    s.add_argument("--spp", type=int, default=1024)
    s.add_argument("--ibl", default=os.environ.get("IBL_BIN", "target/debug/ibl"))
    s.set_defaults(fn=cmd_occlusion_accuracy)
