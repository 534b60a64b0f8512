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
import time
from pathlib import Path

import numpy as np

from . import cli, ibl_cli
from . import io as pio
from .check import erode
from .io import ToolError
from .reference import cast, load_meshes, render_mitsuba
from .scene import load_scene

# the mirror and the chalk sphere on a grey ground; PLACES are the captures experiment's
SCENE = """\
[camera]
position = {camera}
look_at = {look_at}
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
center = {mirror}
radius = 0.5
segments = 128
rings = 64
material = "mirror"
{capture}

[[objects]]
name = "chalk"
shape = "sphere"
center = {chalk}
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


PLACES = dict(camera="[0.0, 2.6, 3.4]", look_at="[0.0, 0.35, 0.0]", mirror="[-0.55, 0.5, 0.0]",
              chalk="[0.5, 0.5, 0.0]")


def lum(c):
    return 0.2126 * c[..., 0] + 0.7152 * c[..., 1] + 0.0722 * c[..., 2]


def _render(ibl: Path, scene: Path, out: Path) -> np.ndarray:
    return pio.read_exr(ibl_cli.render(ibl, scene, out, timeout=600) / "frame.exr")


def _envmap_note(scene) -> str:
    from .reference import envmap_grid
    h, w, fv, fu = envmap_grid(scene.probe.load())
    return (f"our bilinear lookup on Mitsuba's grid, {w}x{h} (rows x{fv}, columns x{fu}, "
            "aligned: exact)")


def _renderer_note(out: Path) -> dict:
    """The renderer settings that decide accuracy, from its frame.json (when it has them)."""
    try:
        j = json.loads((out / "frame.json").read_text())
    except (OSError, ValueError):
        return {}
    st = j.get("settings", {})
    note = {k: st[k] for k in ("msaa", "supersample", "resolve", "anisotropy") if k in st}
    if "probe" in j and "cube_size" in j["probe"]:
        note["cube_size"] = j["probe"]["cube_size"]
    if j.get("captures"):
        note["captures"] = j["captures"]
    if "adapter" in j:
        note["adapter"] = j["adapter"].get("name")
    return note


def captures(ibl: Path, probe: Path, out: Path, width: int = 256, height: int = 192, spp: int = 256,
             capture_resolution: int = 256, log=print) -> dict:
    """Run the experiment; write scenes, frames, the reference and results.json into `out`."""
    out.mkdir(parents=True, exist_ok=True)
    fmt = dict(width=width, height=height, probe=Path(probe).resolve(), **PLACES)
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
        "mitsuba_envmap": _envmap_note(scene),
        "renderer": _renderer_note(out / "dynamic"),
        "dynamic_capture": errors(img_dyn), "static_probe": errors(img_sta),
    }
    (out / "results.json").write_text(json.dumps(res, indent=1))
    return res


# --------------------------------------------------------------------------------------------
# accuracy: the renderer as a new user runs it, against cached Mitsuba references
# --------------------------------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[2]
ACCURACY_PROBES = {"mirror": REPO / "assets" / "probes" / "pisa.hdr",
                   "dynamic": REPO / "assets" / "probes" / "st_fagans_interior_1k.hdr"}

# A scene is a list of tables: (header, role, {key: raw TOML value}). Roles: "probe",
# "render", "sphere" (every sphere object), "mirror" (the mirror sphere, also a "sphere"),
# "other". Only the keys a new user writes: no segments/rings, cube_size or capture keys.


def _accuracy_tables(name: str, probe: Path) -> list:
    cam = {"up": "[0.0, 1.0, 0.0]", "fov_y_deg": "35.0"}
    mirror_mat = ("[[materials]]", "other", {"name": '"mirror"', "diffuse": "[0.0, 0.0, 0.0]",
                                             "reflectivity": "1.0"})
    probe_t = ("[probe]", "probe", {"path": json.dumps(str(Path(probe).resolve()))})
    if name == "mirror":
        return [("[camera]", "other", {"position": "[0.0, 0.0, 4.0]", "look_at": "[0.0, 0.0, 0.0]",
                                       **cam, "width": "256", "height": "256"}),
                probe_t, mirror_mat,
                ("[[objects]]", "mirror", {"name": '"mirror"', "shape": '"sphere"',
                                           "center": "[0.0, 0.0, 0.0]", "radius": "1.0",
                                           "material": '"mirror"'})]
    if name == "dynamic":    # the experiment-captures scene (SCENE above) without optional keys
        return [("[camera]", "other", {"position": "[0.0, 2.6, 3.4]", "look_at": "[0.0, 0.35, 0.0]",
                                       **cam, "width": "320", "height": "240"}),
                probe_t, mirror_mat,
                ("[[materials]]", "other", {"name": '"chalk"', "diffuse": "[0.8, 0.8, 0.8]",
                                            "lighting": '"lambert"'}),
                ("[[materials]]", "other", {"name": '"ground"', "diffuse": "[0.5, 0.5, 0.5]",
                                            "lighting": '"lambert"'}),
                ("[[objects]]", "mirror", {"name": '"mirror"', "shape": '"sphere"',
                                           "center": "[-0.55, 0.5, 0.0]", "radius": "0.5",
                                           "material": '"mirror"'}),
                ("[[objects]]", "sphere", {"name": '"chalk"', "shape": '"sphere"',
                                           "center": "[0.5, 0.5, 0.0]", "radius": "0.5",
                                           "material": '"chalk"'}),
                ("[[objects]]", "other", {"name": '"ground"', "shape": '"plane"',
                                          "center": "[0.0, 0.0, 0.0]", "normal": "[0.0, 1.0, 0.0]",
                                          "size": "8.0", "material": '"ground"'})]
    raise ToolError(f"unknown accuracy scene {name!r} (mirror, dynamic)")


ACCURACY_SCENES = ("mirror", "dynamic")
SET_SECTIONS = ("render", "probe", "objects", "mirror")
# --set keys that pytools' scene model (and so the Mitsuba reference) reads: these go into the
# reference scene too (and into its cache key); every other key is renderer-only.
REFERENCE_KEYS = {"render": {"background", "diffuse"},
                  "probe": {"path", "layout", "intensity", "rotation_y_deg", "color", "faces"},
                  "objects": {"shape", "material", "center", "radius", "normal", "size", "path",
                              "translation", "rotation_deg", "scale", "material_overrides"}}


def parse_sets(items) -> list:
    """['render.msaa=4', …] -> [(section, key, raw TOML value)]; the value must parse as TOML."""
    import tomllib
    out = []
    for it in items or []:
        lhs, eq, val = it.partition("=")
        sec, dot, key = lhs.strip().partition(".")
        if not eq or not dot or not key or sec not in SET_SECTIONS:
            raise ToolError(f"--set {it!r}: expected SECTION.KEY=VALUE with SECTION one of "
                            f"{', '.join(SET_SECTIONS)} (VALUE is raw TOML, e.g. render.msaa=4)")
        key, val = key.strip(), val.strip()
        if not key.replace("_", "").replace("-", "").isalnum():
            raise ToolError(f"--set {it!r}: bad key {key!r}")
        try:
            tomllib.loads(f"{key} = {val}")
        except tomllib.TOMLDecodeError as exc:
            raise ToolError(f"--set {it!r}: VALUE is not a TOML value ({exc})") from None
        out.append((sec, key, val))
    return out


def is_reference_key(sec: str, key: str) -> bool:
    return key in REFERENCE_KEYS["objects" if sec == "mirror" else sec]


def accuracy_scene_text(name: str, probe: Path, sets=(), reference: bool = False) -> str:
    """The scene file of an accuracy scene with the --set keys applied: render.KEY into a
    [render] table (made when missing), probe.KEY into [probe], objects.KEY into every sphere,
    mirror.KEY into the mirror sphere (a key already there is replaced). reference=True keeps
    only the keys that the reference reads (is_reference_key)."""
    tables = [(h, role, dict(kv)) for h, role, kv in _accuracy_tables(name, probe)]
    for sec, key, val in sets:
        if reference and not is_reference_key(sec, key):
            continue
        if sec == "render" and not any(r == "render" for _, r, _ in tables):
            tables.append(("[render]", "render", {}))
        for _, role, kv in tables:
            if (sec == role or (sec == "objects" and role in ("sphere", "mirror"))):
                kv[key] = val
    return "\n".join(h + "\n" + "".join(f"{k} = {v}\n" for k, v in kv.items())
                     for h, _, kv in tables)


REF_VERSION = 1   # bump when the reference's making changes (envmap hand-off, masks, …)


def _sha256_file(path: Path) -> str:
    import hashlib
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for b in iter(lambda: f.read(1 << 20), b""):
            h.update(b)
    return h.hexdigest()


def reference_key(ref_text: str, probe: Path | None, spp: int, max_depth: int, variant: str,
                  files=()) -> str:
    """Cache key of a reference: the reference scene text, the probe file's content, spp,
    path depth, Mitsuba variant, the envmap hand-off (ENVMAP_UPSAMPLE) and REF_VERSION; `files`
    (glTF models, cube faces) are keyed by content too. Every file is named by its file name
    in the text, so a moved checkout keeps its cache. probe None: no probe file (a colour)."""
    import hashlib

    from .reference import ENVMAP_MAX_HEIGHT, ENVMAP_UPSAMPLE
    meta = {"spp": spp, "max_depth": max_depth, "variant": variant,
            "probe_sha256": _sha256_file(probe) if probe is not None else None,
            "envmap_upsample": ENVMAP_UPSAMPLE, "envmap_max_height": ENVMAP_MAX_HEIGHT,
            "version": REF_VERSION}
    files = [Path(f) for f in files]
    if files:
        meta["files_sha256"] = {f.name: _sha256_file(f) for f in files}
    text = ref_text
    for f in ([Path(probe)] if probe is not None else []) + files:
        text = text.replace(json.dumps(str(f.resolve())), json.dumps(f.name))
    meta = json.dumps(meta, sort_keys=True)
    return hashlib.sha256((text + "\n" + meta).encode()).hexdigest()[:16]


def coverage(scene, aa: int = 4):
    """-> (any-object coverage, per-object coverage list), each (H, W): the fraction of aa x aa
    stratified sub-pixel rays that hit an object (resp. the k-th [[objects]] entry: a glTF
    entry is every one of its parts), by reference.cast."""
    meshes = load_meshes(scene)
    d = scene.camera.rays(aa).reshape(-1, 3)
    _, oid, _, _ = cast(scene, scene.camera.position, d, meshes)
    H, W = scene.camera.height, scene.camera.width
    oid = oid.reshape(H, W, aa * aa)
    src = np.array([ob.source if ob.source >= 0 else k for k, ob in enumerate(scene.objects)]
                   + [-1])
    entry = src[oid]    # oid -1 -> the sentinel -1
    n = int(src.max()) + 1
    return (oid >= 0).mean(axis=2), [(entry == k).mean(axis=2) for k in range(n)]


REF_MASK = ("coverage: fraction of 4x4 stratified sub-pixel rays hitting an object "
            "(reference.cast); channel 'mask' any object, 'objK' the K-th [[objects]] entry")


def cached_reference_objects(ref_text: str, probe: Path | None, refs: Path, spp: int,
                             max_depth: int = 8, variant: str | None = None, log=print,
                             files=()):
    """-> (image, mask, per-object coverage list, info, noise): the Mitsuba reference of a
    scene text (paths in it absolute), from refs/<key>.exr when there, else rendered (box pixel
    filter) and written there with its scene (refs/<key>.toml) and info (refs/<key>.json).
    The EXR holds the coverage channels 'mask' (any object) and 'obj0', 'obj1', … (one per
    [[objects]] entry; a cached file without them, from an older pytools, gets them added) and
    'noise': |L_A - L_B| / 2, the luminance difference of the two half-sample renders whose
    mean the image is, distributed as the reference's own Monte Carlo error (None when the
    file has no such channel, or spp < 8)."""
    from .reference import choose_variant, render_mitsuba
    var = choose_variant(variant)
    key = reference_key(ref_text, probe, spp, max_depth, var, files)
    refs.mkdir(parents=True, exist_ok=True)
    exr, js, toml = refs / f"{key}.exr", refs / f"{key}.json", refs / f"{key}.toml"
    n_obj = len(_object_names(ref_text))
    if exr.is_file() and js.is_file():
        img, ch = pio.read_exr(exr, extra_channels=True)
        info = json.loads(js.read_text())
        per = [ch.get(f"obj{k}") for k in range(n_obj)]
        if any(c is None for c in per):
            toml.write_text(ref_text)
            mask, per = coverage(load_scene(toml))
            _write_reference(exr, img, mask, per, info, ch.get("noise"))
        else:
            mask = ch["mask"]
        info["cached"] = True
        if log:
            log(f"  reference {exr.name}: cached (rendered in {info['seconds']:.1f} s)")
        return img, mask, per, info, ch.get("noise")
    toml.write_text(ref_text)
    scene = load_scene(toml)
    if log:
        log(f"  reference {exr.name}: Mitsuba {var}, {spp} spp, max depth {max_depth} "
            f"({scene.camera.width}x{scene.camera.height}, box pixel filter)")
    t0 = time.perf_counter()
    halves = []
    img, var = render_mitsuba(scene, spp=spp, max_depth=max_depth, variant=var,
                              progress=log is not None, halves=halves)
    secs = time.perf_counter() - t0
    noise = np.abs(lum(halves[0]) - lum(halves[1])) / 2 if len(halves) == 2 else None
    mask, per = coverage(scene)
    from .reference import ENVMAP_UPSAMPLE, envmap_grid
    grid = None
    if scene.probe.path is not None or scene.probe.faces is not None:
        gh, gw, fv, fu = envmap_grid(scene.probe.load())
        grid = f"{gw}x{gh} (rows x{fv}, columns x{fu})"
    info = {"key": key, "spp": spp, "max_depth": max_depth, "variant": var,
            "pixel_filter": "box", "seconds": round(secs, 2), "envmap_upsample": ENVMAP_UPSAMPLE,
            "envmap_grid": grid, "mask": REF_MASK, "cached": False,
            "noise": None if noise is None else "channel 'noise': |L_A - L_B| / 2 of the two "
                     "half-sample renders (luminance; the reference's Monte Carlo error)"}
    _write_reference(exr, img, mask, per, info, noise)
    js.write_text(json.dumps(info, indent=1))
    return img, mask, per, info, noise


def _write_reference(exr: Path, img, mask, per, info, noise=None) -> None:
    extra = {"mask": mask.astype(np.float32)}
    extra.update({f"obj{k}": c.astype(np.float32) for k, c in enumerate(per)})
    if noise is not None:
        extra["noise"] = noise.astype(np.float32)
    pio.write_exr(exr, img, extra=extra, attrs={"pytools_reference": json.dumps(info)})


def cached_reference(ref_text: str, probe: Path, refs: Path, spp: int, max_depth: int = 8,
                     variant: str | None = None, log=print):
    """-> (image, mask, mirror coverage, info): cached_reference_objects for a scene with an
    object named "mirror" (the accuracy scenes)."""
    names = _object_names(ref_text)
    if "mirror" not in names:
        raise ToolError("the reference scene has no object named 'mirror'")
    img, mask, per, info, _ = cached_reference_objects(ref_text, probe, refs, spp, max_depth,
                                                       variant, log)
    return img, mask, per[names.index("mirror")], info


def _object_names(text: str) -> list:
    import tomllib
    return [o.get("name", "") for o in tomllib.loads(text).get("objects", [])]


ACCURACY_METRIC = ("relative luminance error |L - L_ref| / max(L_ref, 1e-3) per pixel "
                   "(L = 0.2126 R + 0.7152 G + 0.0722 B of the linear frame.exr)")
ACCURACY_MASKS = {
    "object": "pixels whose reference mask channel > 0: any coverage by any object (4x4 "
              "sub-pixel rays), so silhouette pixels count",
    "interior": "the object mask eroded by 2 px (3x3 square, twice): no silhouette pixels",
    "background": "mask == 0: no sub-pixel ray hits an object (scene 'mirror' only)",
    "mirror": "pixels the mirror sphere covers at all (object id from reference.cast, 4x4 "
              "sub-pixel rays; scene 'dynamic' only)",
    "mirror_interior": "the mirror mask eroded by 2 px (scene 'dynamic' only)",
}


def _frame_info(out: Path) -> dict:
    try:
        j = json.loads((out / "frame.json").read_text())
    except (OSError, ValueError):
        return {}
    return {k: j[k] for k in ("ibl_version", "settings", "probe", "captures", "adapter", "timing")
            if k in j}


def _stats(rel: np.ndarray, m: np.ndarray) -> dict:
    v = rel[m]
    if v.size == 0:
        return {"pixels": 0, "median_rel": None, "mean_rel": None, "p90_rel": None}
    return {"pixels": int(v.size), "median_rel": float(np.median(v)), "mean_rel": float(v.mean()),
            "p90_rel": float(np.percentile(v, 90))}


def accuracy(ibl: Path, out: Path, sets=(), spp: int = 256, max_depth: int = 8,
             variant: str | None = None, scenes=ACCURACY_SCENES, probes: dict | None = None,
             log=print) -> dict:
    """Render the accuracy scenes with `ibl render` (the --set keys applied), compare each with
    its Mitsuba reference (cached in out/refs, keyed by the reference scene text: renderer-only
    keys do not make a new reference), write out/accuracy.json and return it."""
    from .reference import choose_variant
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if sets and isinstance(next(iter(sets)), str):
        sets = parse_sets(sets)
    sets = list(sets)
    probes = {**ACCURACY_PROBES, **(probes or {})}
    var = choose_variant(variant)
    res = {"metric": ACCURACY_METRIC, "masks": ACCURACY_MASKS,
           "sets": [f"{s}.{k}={v}" for s, k, v in sets],
           "reference_sets": [f"{s}.{k}={v}" for s, k, v in sets if is_reference_key(s, k)],
           "spp": spp, "max_depth": max_depth, "mitsuba_variant": var, "pixel_filter": "box",
           "ibl": str(ibl), "scenes": {}}
    t_all = time.perf_counter()
    for i, name in enumerate(scenes):
        if name not in ACCURACY_SCENES:
            raise ToolError(f"unknown accuracy scene {name!r} ({', '.join(ACCURACY_SCENES)})")
        probe = Path(probes[name]).resolve()
        if not probe.is_file():
            raise ToolError(f"{probe}: probe not found (scene {name!r})")
        text = accuracy_scene_text(name, probe, sets)
        ref_text = accuracy_scene_text(name, probe, sets, reference=True)
        sp = out / f"{name}.toml"
        sp.write_text(text)
        if log:
            log(f"[{i + 1}/{len(scenes)}] {name}: ibl render {sp}")
        t0 = time.perf_counter()
        img = _render(ibl, sp, out / name)
        render_s = time.perf_counter() - t0
        ref, mask, mirror, info = cached_reference(ref_text, probe, out / "refs", spp, max_depth,
                                                   var, log=log)
        if img.shape != ref.shape:
            raise ToolError(f"{out / name / 'frame.exr'}: {img.shape[1]}x{img.shape[0]}, the "
                            f"reference is {ref.shape[1]}x{ref.shape[0]}")
        rel = np.abs(lum(img) - lum(ref)) / np.maximum(lum(ref), 1e-3)
        obj = mask > 0
        regions = {"object": obj, "interior": erode(obj, 2)}
        if name == "mirror":
            regions["background"] = mask == 0
        else:
            regions["mirror"] = mirror > 0
            regions["mirror_interior"] = erode(mirror > 0, 2)
        pio.write_exr(out / name / "rel_error.exr", np.repeat(rel[..., None], 3, axis=-1)
                      .astype(np.float32), extra={"mask": mask.astype(np.float32)})
        res["scenes"][name] = {
            "probe": str(probe), "width": int(img.shape[1]), "height": int(img.shape[0]),
            "scene": str(sp), "reference": str(out / "refs" / f"{info['key']}.exr"),
            "reference_info": info, "render_seconds": round(render_s, 2),
            "renderer": _frame_info(out / name),
            "regions": {k: _stats(rel, m) for k, m in regions.items()}}
    res["seconds"] = round(time.perf_counter() - t_all, 2)
    (out / "accuracy.json").write_text(json.dumps(res, indent=1))
    return res


def accuracy_table(res: dict) -> str:
    rows = ["| scene | region | pixels | median | mean | p90 |", "|---|---|---|---|---|---|"]
    for name, sc in res["scenes"].items():
        for reg, s in sc["regions"].items():
            if not s["pixels"]:
                rows.append(f"| {name} | {reg} | 0 | – | – | – |")
                continue
            rows.append(f"| {name} | {reg} | {s['pixels']} | {100 * s['median_rel']:.2f} % | "
                        f"{100 * s['mean_rel']:.2f} % | {100 * s['p90_rel']:.2f} % |")
    return "\n".join(rows)


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_experiment_captures(a):
    res = captures(ibl_cli.find(a.ibl), Path(a.probe), Path(a.out), a.width, a.height, a.spp,
                   a.capture_resolution)
    print(json.dumps(res, indent=1))
    return 0


def cmd_experiment_accuracy(a):
    sets = parse_sets(a.set)
    scenes = [s.strip() for s in a.scenes.split(",") if s.strip()]
    probes = {k: Path(v) for k, v in (("mirror", a.mirror_probe), ("dynamic", a.dynamic_probe))
              if v}
    res = accuracy(ibl_cli.find(a.ibl), Path(a.out), sets, spp=a.spp, max_depth=a.max_depth,
                   variant=a.variant, scenes=scenes, probes=probes, log=cli.log)
    print(f"settings: {' '.join(res['sets']) or '(binary defaults)'}; Mitsuba {res['spp']} spp, "
          f"{res['mitsuba_variant']}, box filter; metric: median/mean/p90 relative luminance "
          "error")
    print(accuracy_table(res))
    print(f"wrote {Path(a.out) / 'accuracy.json'} ({res['seconds']:.1f} s)")
    return 0


def add_arguments(sub):
    """The experiment-captures and experiment-accuracy subcommands of `python -m pytools`."""
    s = sub.add_parser("experiment-captures", help="mirror sphere error against Mitsuba 3 with the "
                       "dynamic cube capture and with the static probe alone (results.json)")
    s.add_argument("--probe", required=True, help="lat-long probe")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN or target/debug/ibl)")
    s.add_argument("--width", type=int, default=256)
    s.add_argument("--height", type=int, default=192)
    s.add_argument("--spp", type=int, default=256)
    s.add_argument("--capture-resolution", type=int, default=256)
    s.set_defaults(fn=cmd_experiment_captures)

    s = sub.add_parser("experiment-accuracy", help="the renderer's error against cached Mitsuba 3 "
                       "references in two scenes as a new user writes them: a mirror sphere "
                       "under pisa, the captures scene under St Fagans (accuracy.json)")
    s.add_argument("--out", required=True, help="output folder (references cached in OUT/refs)")
    s.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="extra scene key, repeatable: render.KEY into [render], probe.KEY into "
                        "[probe], objects.KEY into every sphere, mirror.KEY into the mirror "
                        "sphere; VALUE is raw TOML (render.msaa=4, probe.cube_size=256, "
                        "objects.segments=256)")
    s.add_argument("--spp", type=int, default=256, help="Mitsuba samples per pixel (256)")
    s.add_argument("--max-depth", type=int, default=8, help="Mitsuba path depth (8)")
    s.add_argument("--variant", default=None, help="Mitsuba variant (default: llvm_ad_rgb if it "
                   "works here, else scalar_rgb)")
    s.add_argument("--scenes", default="mirror,dynamic", help="comma-separated subset of "
                   "mirror,dynamic")
    s.add_argument("--mirror-probe", help="probe of the mirror scene (default "
                   "assets/probes/pisa.hdr)")
    s.add_argument("--dynamic-probe", help="probe of the dynamic scene (default "
                   "assets/probes/st_fagans_interior_1k.hdr)")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN or target/debug/ibl)")
    s.set_defaults(fn=cmd_experiment_accuracy)
