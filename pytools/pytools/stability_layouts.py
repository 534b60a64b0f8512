"""Stability section `layouts` (docs/stability.md §2): the singular direction of the mirror-ball
(sphere map) and angular-map layouts.

Both disc layouts put -Z at the image centre and squeeze the opposite direction, **+Z**, onto
the whole rim circle (docs/conventions.md; pytools/layouts.py). A probe is resampled from a
lat-long ground truth into each layout (`pytools convert`'s own resampler: area-weighted
scatter where the output minifies, 4x4 supersampled gather where it magnifies), looked up again
with the layout's bilinear lookup, and compared with the lat-long truth, against the angle from
+Z. A cube layout (the GPU-convention `faces` strip, as many texels as the disc) is the control:
it has no singular direction. A second measure is the cause: the solid angle and the angular
extent of one texel against the angle from +Z. Last, the renderer draws a mirror sphere under the
sphere-map, angular and lat-long versions of the probe; with the default camera (on +Z looking
at the origin) the sphere's centre reflects +Z.

Two lookups of the disc layouts are measured:
- `renderer`: as shaders/probe_to_cube.wgsl, a bilinear lookup clamped to the image, so the
  four taps may include the black texels outside the disc (pytools writes 0 there);
- `masked`: as pytools's Probe.lookup, taps outside the disc get no weight.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from . import ibl_cli
from . import io as pio
from .io import ToolError
from .layouts import Angular, GpuCube, Sphere, cube_face_uv_to_dir, sample_image
from .probe import Probe, convert, load_probe, save_probe_image

REPO = Path(__file__).resolve().parents[2]
DEFAULT_PROBE = REPO / "assets" / "probes" / "pisa.hdr"
SINGULAR = np.array([0.0, 0.0, 1.0])          # +Z: the rim of both disc layouts
LUMA = np.array([0.2126, 0.7152, 0.0722])
LAYOUTS = ("sphere", "angular", "cube")
# angle bins from the singular direction (degrees): [0, 0.1], then log-spaced 0.1 .. 180
BIN_EDGES = np.concatenate([[0.0], np.geomspace(0.1, 180.0, 28)])
CAPS = (1.0, 5.0, 20.0)                        # "within X degrees" summaries
DARK_FRACTION = 0.1                            # truth below this x median luminance: left out
YAWS = tuple(range(0, 360, 45))               # the probe's turns for the round trip
RENDER_BINS = (0.0, 2.0, 5.0, 10.0, 20.0, 45.0, 90.0, 180.0)


# --------------------------------------------------------------------------------------------
# directions
# --------------------------------------------------------------------------------------------

GOLDEN = math.pi * (3.0 - math.sqrt(5.0))


def ring_dirs(a0_deg: float, a1_deg: float, n: int) -> np.ndarray:
    """n directions uniform in solid angle (a Fibonacci spiral) with angle in [a0, a1] degrees
    from SINGULAR (+Z)."""
    c0, c1 = math.cos(math.radians(a0_deg)), math.cos(math.radians(a1_deg))
    k = np.arange(n) + 0.5
    cz = c0 - k / n * (c0 - c1)
    sz = np.sqrt(np.maximum(0.0, 1.0 - cz * cz))
    phi = k * GOLDEN
    return np.stack([sz * np.cos(phi), sz * np.sin(phi), cz], axis=-1)


def fibonacci_dirs(n: int) -> np.ndarray:
    return ring_dirs(0.0, 180.0, n)


def angle_deg(d) -> np.ndarray:
    """Angle (degrees) of unit direction(s) d from SINGULAR."""
    return np.degrees(np.arccos(np.clip(np.asarray(d) @ SINGULAR, -1.0, 1.0)))


# --------------------------------------------------------------------------------------------
# the round trip
# --------------------------------------------------------------------------------------------

def control_cube_size(size: int) -> int:
    """Face size of the cube control with as many texels as a size^2 disc: 6 N^2 = pi size^2/4."""
    return max(2, int(round(size * math.sqrt(math.pi / 24.0))))


def roundtrip_image(truth: Probe, layout: str, size: int):
    """The probe resampled into `layout` (disc: size x size; cube: the control's face size)."""
    n = control_cube_size(size) if layout == "cube" else size
    return convert(truth, layout, n)


def lookup(img: np.ndarray, lay, d, masked: bool) -> np.ndarray:
    """Bilinear lookup of img in lay at directions d: `masked` gives taps outside a disc no
    weight (pytools), else the taps are clamped to the image (the renderer's probe_to_cube)."""
    valid = lay.texel_dirs()[1] if (masked and isinstance(lay, (Sphere, Angular))) else None
    return sample_image(img, lay, d, "bilinear", valid=valid)


def rel_lum_error(got, ref, keep) -> np.ndarray:
    """|Y(got) - Y(ref)| / Y(ref) where `keep`, NaN elsewhere."""
    yg, yr = np.asarray(got) @ LUMA, np.asarray(ref) @ LUMA
    return np.where(keep, np.abs(yg - yr) / np.where(keep, yr, 1.0), np.nan)


def _stats(e) -> dict:
    e = np.asarray(e)
    e = e[np.isfinite(e)]
    if not len(e):
        return {"n": 0, "median": None, "p90": None, "mean": None}
    return {"n": int(len(e)), "median": float(np.median(e)), "p90": float(np.percentile(e, 90)),
            "mean": float(e.mean())}


class DirectionSet:
    """The directions every layout is looked up at: a dense Fibonacci set over the sphere, a
    uniform-in-solid-angle set in every angle bin (so bins near the singularity are as well
    sampled as the others) and uniform sets in the caps of CAPS degrees around +Z and around
    its antipode -Z. With yaws that come in opposite pairs (0 and 180, ...) the two caps see the
    same content, so the -Z cap is the control for what the content alone costs."""

    def __init__(self, n_dirs: int, per_bin: int, per_cap: int):
        self.sets = {"global": fibonacci_dirs(n_dirs)}
        for k in range(len(BIN_EDGES) - 1):
            self.sets[f"bin{k}"] = ring_dirs(BIN_EDGES[k], BIN_EDGES[k + 1], per_bin)
        for c in CAPS:
            self.sets[f"cap{c:g}"] = ring_dirs(0.0, c, per_cap)
            self.sets[f"anti{c:g}"] = ring_dirs(180.0 - c, 180.0, per_cap)
        self.names = list(self.sets)
        self.all = np.concatenate([self.sets[k] for k in self.names])
        self.slices, o = {}, 0
        for k in self.names:
            self.slices[k] = slice(o, o + len(self.sets[k]))
            o += len(self.sets[k])
        self.angle = angle_deg(self.all)

    def truth(self, truth: Probe):
        """-> (radiance (N, 3), keep (N,)): the truth at every direction, and where it is bright
        enough for a relative error."""
        ref = truth.lookup(self.all)
        return ref, (ref @ LUMA) >= dark_floor(truth)

    def summarise(self, err) -> dict:
        """err: (N,) or (yaws, N), pooled over the yaws."""
        err = np.atleast_2d(err)
        return self._summarise(lambda sl: err[:, sl].reshape(-1))

    def _summarise(self, part) -> dict:
        bins = []
        for k in range(len(BIN_EDGES) - 1):
            s = _stats(part(self.slices[f"bin{k}"]))
            bins.append({"lo_deg": float(BIN_EDGES[k]), "hi_deg": float(BIN_EDGES[k + 1]), **s})
        g = self.slices["global"]
        far = np.nonzero(self.angle[g] > 90.0)[0] + g.start
        summary = {f"within_{c:g}deg": _stats(part(self.slices[f"cap{c:g}"])) for c in CAPS}
        summary.update({f"antipode_within_{c:g}deg": _stats(part(self.slices[f"anti{c:g}"]))
                        for c in CAPS})
        summary["beyond_90deg"] = _stats(part(far))
        summary["whole_sphere"] = _stats(part(g))
        return {"bins": bins, "summary": summary}


# --------------------------------------------------------------------------------------------
# the cause: what one texel covers
# --------------------------------------------------------------------------------------------

def _angle_between(a, b):
    return np.degrees(np.arccos(np.clip((a * b).sum(-1), -1.0, 1.0)))


def texel_footprint(lay) -> dict:
    """Per texel of `lay` (texels whose centre is in the domain): the angle of its centre from
    +Z, its solid angle (sr) and its angular extent (the larger of the angles spanned by its two
    diagonals, degrees; corners outside a disc are taken on the rim)."""
    if isinstance(lay, GpuCube):
        n = lay.N
        e = np.arange(n + 1) / n
        cv, cu = np.meshgrid(e, e, indexing="ij")
        c = (np.arange(n) + 0.5) / n
        mv, mu = np.meshgrid(c, c, indexing="ij")
        ang, ext = [], []
        for f in range(6):
            cd = cube_face_uv_to_dir(np.full(cu.shape, f), cu, cv)
            ext.append(np.maximum(_angle_between(cd[:-1, :-1], cd[1:, 1:]),
                                  _angle_between(cd[1:, :-1], cd[:-1, 1:])))
            ang.append(angle_deg(cube_face_uv_to_dir(np.full(mu.shape, f), mu, mv)))
        om = np.tile(lay._face_omega(), (6, 1))
        return {"angle": np.concatenate(ang).reshape(-1), "omega": om.reshape(-1),
                "extent": np.concatenate(ext).reshape(-1)}
    d, valid = lay.texel_dirs()
    om = lay.solid_angles()
    cj, ci = np.meshgrid(np.arange(lay.H + 1.0), np.arange(lay.W + 1.0), indexing="ij")
    cd, _ = lay.pixel_to_dir(ci, cj)            # the inverse clamps rho to 1 (the rim: +Z)
    ext = np.maximum(_angle_between(cd[:-1, :-1], cd[1:, 1:]),
                     _angle_between(cd[1:, :-1], cd[:-1, 1:]))
    keep = valid & (om > 0)
    return {"angle": angle_deg(d[keep]), "omega": om[keep], "extent": ext[keep]}


def footprint_bins(fp: dict) -> list:
    out = []
    for k in range(len(BIN_EDGES) - 1):
        lo, hi = BIN_EDGES[k], BIN_EDGES[k + 1]
        m = (fp["angle"] >= lo) & (fp["angle"] < hi) if k else fp["angle"] < hi
        row = {"lo_deg": float(lo), "hi_deg": float(hi), "texels": int(m.sum())}
        if m.any():
            row.update(omega_median_sr=float(np.median(fp["omega"][m])),
                       omega_min_sr=float(fp["omega"][m].min()),
                       omega_max_sr=float(fp["omega"][m].max()),
                       extent_median_deg=float(np.median(fp["extent"][m])),
                       extent_max_deg=float(fp["extent"][m].max()))
        out.append(row)
    return out


def dark_floor(truth: Probe) -> float:
    return DARK_FRACTION * float(np.median(truth.image @ LUMA))


def measure(truth: Probe, sizes=(256, 512, 1024), yaws=(0.0,), n_dirs: int = 200_000,
            per_bin: int = 4000, per_cap: int = 20_000, log=print) -> dict:
    """Round-trip error and texel footprint of every layout at every size (no renderer). The
    probe is turned by each of `yaws` (degrees about +Y) before the round trip, so that the
    singular direction meets different content; the errors are pooled over the yaws."""
    t0 = time.time()
    ds = DirectionSet(n_dirs, per_bin, per_cap)
    turned = [Probe(truth.image, truth.layout, path=truth.path, rotation_y_deg=y) for y in yaws]
    truths = [ds.truth(t) for t in turned]
    left_out = int(sum((~k).sum() for _, k in truths))
    log(f"layouts: {len(ds.all)} lookup directions ({n_dirs} Fibonacci, {per_bin} in each of "
        f"{len(BIN_EDGES) - 1} angle bins, {per_cap} in each cap {CAPS} deg) x {len(yaws)} "
        f"yaws; {left_out} left out (truth < {dark_floor(truth):.4g})")
    res = {"roundtrip": {}, "footprint": {}}
    for layout in LAYOUTS:
        res["roundtrip"][layout], res["footprint"][layout] = {}, {}
        for size in sizes:
            t = time.time()
            modes = ("renderer", "masked") if layout != "cube" else ("renderer",)
            errs = {m: [] for m in modes}
            for probe, (ref, keep) in zip(turned, truths):
                img, lay = roundtrip_image(probe, layout, size)
                for m in modes:
                    errs[m].append(rel_lum_error(lookup(img, lay, ds.all, masked=m == "masked"),
                                                 ref, keep))
            row = {"image": [lay.W, lay.H], "texels": int((lay.solid_angles() > 0).sum())}
            for m in modes:
                e = np.stack(errs[m])
                row[m] = ds.summarise(e)
                row[m]["per_yaw_within_5deg_median"] = [
                    ds.summarise(e[k])["summary"]["within_5deg"]["median"] for k in range(len(yaws))]
            res["roundtrip"][layout][str(size)] = row
            res["footprint"][layout][str(size)] = footprint_bins(texel_footprint(lay))
            s = row["renderer"]["summary"]
            log(f"layouts: {layout:>7} {size:>5} ({lay.W}x{lay.H}): median error within 1 deg "
                f"{_pc(s['within_1deg']['median'])}, 5 deg {_pc(s['within_5deg']['median'])}, "
                f"20 deg {_pc(s['within_20deg']['median'])}, beyond 90 deg "
                f"{_pc(s['beyond_90deg']['median'])}; within 5 deg of -Z "
                f"{_pc(s['antipode_within_5deg']['median'])} ({time.time() - t:.1f} s)")
    res["yaws_deg"] = [float(y) for y in yaws]
    res["lookups"] = len(ds.all) * len(yaws)
    res["left_out_dark"] = left_out
    res["dark_floor"] = dark_floor(truth)
    res["seconds_measure"] = round(time.time() - t0, 1)
    return res


def key_figures(res) -> dict:
    """Compact table: per layout and size, the renderer lookup's median and p90 error in the caps
    around +Z, beyond 90 deg and around -Z, and the largest texel extent within 5 deg of +Z."""
    out = {}
    for layout, rows in res["roundtrip"].items():
        for size, row in rows.items():
            s = row["renderer"]["summary"]
            k = {c: [s[c]["median"], s[c]["p90"]] for c in
                 ("within_1deg", "within_5deg", "within_20deg", "beyond_90deg",
                  "antipode_within_5deg")}
            if "masked" in row:
                k["masked_within_5deg"] = [row["masked"]["summary"]["within_5deg"]["median"],
                                           row["masked"]["summary"]["within_5deg"]["p90"]]
            fp = [r for r in res["footprint"][layout][size] if r["hi_deg"] <= 5.0 and r["texels"]]
            k["texel_extent_max_within_5deg_deg"] = max((r["extent_max_deg"] for r in fp),
                                                        default=None)
            k["texel_solid_angle_median_within_5deg_sr"] = (
                float(np.median([r["omega_median_sr"] for r in fp])) if fp else None)
            out[f"{layout} {row['image'][0]}x{row['image'][1]}"] = k
    return out


def _pc(x):
    return "   n/a" if x is None else f"{x * 100:6.2f} %"


# --------------------------------------------------------------------------------------------
# the renderer: a mirror sphere whose centre reflects +Z
# --------------------------------------------------------------------------------------------

SCENE = """[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = {fov}
width = {px}
height = {px}
[probe]
path = "{path}"
layout = "{layout}"
cube_size = {cube}
[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0
[[objects]]
name = "mirror"
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
material = "mirror"
capture = false
"""
VIEWS = {"full": 35.0, "zoom": 8.0}


def mirror_geometry(px: int, fov: float):
    """Per pixel centre of SCENE's camera: the angle (deg) of the reflected direction from +Z
    (NaN off the sphere) and n.v (the cosine to the viewer)."""
    from .scene import Camera
    cam = Camera(np.array([0.0, 0.0, 4.0]), np.zeros(3), np.array([0.0, 1.0, 0.0]), fov, px, px)
    v = cam.rays(1)[:, :, 0, :]
    o = cam.position
    b = v @ o
    disc = b * b - (o @ o - 1.0)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    n = o + v * t[..., None]
    vn = (v * n).sum(-1)
    r = v - 2 * vn[..., None] * n
    return angle_deg(r), -vn


def _render(ibl: Path, scene: Path, out: Path) -> np.ndarray:
    frame = ibl_cli.render(ibl, scene, out, timeout=600) / "frame.exr"
    return pio.read_exr(frame)[..., :3].astype(np.float64)


def render_check(ibl: Path, out: Path, probe_path: Path, truth: Probe, map_size: int = 512,
                 px: int = 128, cube: int = 256, log=print) -> tuple[dict, dict]:
    """Mirror sphere under the lat-long original and its sphere-map and angular versions
    (map_size^2, the same cube size for all three), full view and zoomed on the centre."""
    rdir = out / "layouts_render"
    rdir.mkdir(parents=True, exist_ok=True)
    probes = {"latlong": (probe_path.resolve(), "latlong")}
    for layout in ("sphere", "angular"):
        img, _ = convert(truth, layout, map_size)
        p = rdir / f"probe_{layout}_{map_size}.exr"
        save_probe_image(p, img, layout)
        probes[layout] = (p.resolve(), layout)
    floor = dark_floor(truth)
    res, images = {"views": {}}, {}
    for view, fov in VIEWS.items():
        ang, facing = mirror_geometry(px, fov)
        on = facing > 0.2                         # silhouette pixels mix with the background
        frames = {}
        for name, (path, layout) in probes.items():
            scene = rdir / f"{view}_{name}.toml"
            scene.write_text(SCENE.format(fov=fov, px=px, path=path.as_posix(), layout=layout,
                                          cube=cube))
            frames[name] = _render(ibl, scene, rdir / f"{view}_{name}")
        ref = frames["latlong"]
        keep = on & ((ref @ LUMA) >= floor)
        vres = {"fov_y_deg": fov, "pixels_on_sphere": int(keep.sum()),
                "reflected_angle_range_deg": [float(np.nanmin(ang[on])), float(np.nanmax(ang[on]))]}
        for name in ("sphere", "angular"):
            err = rel_lum_error(frames[name], ref, keep)
            bins = []
            for lo, hi in zip(RENDER_BINS[:-1], RENDER_BINS[1:]):
                m = keep & (ang >= lo) & (ang < hi)
                bins.append({"lo_deg": lo, "hi_deg": hi, **_stats(err[m])})
            vres[name] = {"bins": bins, "max": float(np.nanmax(err))}
            images[(view, name)] = err
            b5 = bins[0] if bins[0]["n"] else bins[1]
            log(f"layouts: render {view} ({fov} deg) {name}: median error, reflected direction "
                f"within {b5['hi_deg']:g} deg of +Z {_pc(b5['median'])}, 45-90 deg "
                f"{_pc(bins[5]['median'])}")
        images[(view, "frames")] = frames
        images[(view, "angle")] = np.where(on, ang, np.nan)
        res["views"][view] = vres
    res.update(map_size=map_size, px=px, cube_size=cube,
               scene="a mirror sphere (radius 1) at the origin, camera at (0, 0, 4) looking at it "
                     "(the sphere's centre reflects +Z), probe.cube_size fixed, capture = false "
                     "(the mirror reflects the probe's cube), renderer defaults otherwise; "
                     "reference: the same scene under the lat-long original")
    return res, images


# --------------------------------------------------------------------------------------------
# the section
# --------------------------------------------------------------------------------------------

def run(ibl: Path, out: Path, log=print, probe: Path | None = None, sizes=(256, 512, 1024),
        yaws=YAWS, n_dirs: int = 200_000, per_bin: int = 4000, per_cap: int = 20_000,
        render: bool = True, render_px: int = 128, render_map: int = 512) -> dict:
    """The `layouts` section (module docstring): OUT/layouts.json and OUT/layouts.png."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    probe = Path(probe) if probe else DEFAULT_PROBE
    if not probe.is_file():
        raise ToolError(f"{probe}: probe not found")
    t0 = time.time()
    truth = load_probe(probe)
    if truth.layout.name != "latlong":
        raise ToolError(f"{probe}: the ground truth must be a lat-long probe, got "
                        f"{truth.layout.name}")
    log(f"layouts: truth {probe} ({truth.layout.W}x{truth.layout.H} lat-long, bilinear); "
        f"sizes {', '.join(map(str, sizes))}")
    res = {
        "section": "layouts",
        "what": "a lat-long probe resampled into the mirror-ball (sphere) and angular layouts and a "
                "cube control, looked up again, against the angle from the singular direction +Z",
        "probe": str(probe), "probe_size": [truth.layout.W, truth.layout.H],
        "singular_direction": SINGULAR.tolist(),
        "metric": "relative luminance error |Y - Y_truth| / Y_truth (Rec.709 Y) of the round-"
                  "tripped probe's bilinear lookup against the lat-long truth's bilinear lookup at "
                  "the same direction; per angle bin the median, p90 and mean over directions "
                  "uniform in solid angle in the bin; directions whose truth is darker than "
                  f"{DARK_FRACTION} x the probe's median luminance are left out",
        "setup": {
            "resample": "pytools convert (probe.resample): area-weighted scatter of 2x2 sub-texels "
                        "of the source where the output minifies, 4x4 supersampled bilinear gather "
                        "weighted by the output's jacobian where it magnifies; 0 outside the disc",
            "layouts": {"sphere": "mirror ball, size x size", "angular": "angular map, size x size",
                        "cube": "GPU-convention faces strip N x 6N, N = round(size sqrt(pi/24)): "
                                "as many texels as the size^2 disc (control, no singular "
                                "direction; seamless bilinear across faces)"},
            "lookups": {"renderer": "bilinear clamped to the image, as shaders/probe_to_cube.wgsl "
                                    "(taps outside the disc read its black texels)",
                        "masked": "bilinear with the taps outside the disc given no weight "
                                  "(pytools Probe.lookup)"},
            "directions": f"{n_dirs} Fibonacci directions + {per_bin} per angle bin + {per_cap} per "
                          f"cap of {', '.join(f'{c:g}' for c in CAPS)} deg",
            "bins_deg": BIN_EDGES.tolist(),
            "footprint": "per texel (centre inside the domain): exact solid angle "
                         "(layouts.solid_angles) and angular extent (the larger angle spanned by "
                         "its two diagonals; corners outside the disc on the rim)",
        },
        "sizes": list(sizes),
    }
    res.update(measure(truth, sizes, yaws, n_dirs, per_bin, per_cap, log))
    res["key_figures"] = key_figures(res)
    images = None
    if render:
        res["render"], images = render_check(Path(ibl), out, probe, truth, map_size=render_map,
                                             px=render_px, log=log)
    res["seconds"] = round(time.time() - t0, 1)
    (out / "layouts.json").write_text(json.dumps(res, indent=1))
    _figure(res, images, out / "layouts.png")
    log(f"layouts: wrote {out / 'layouts.json'} and {out / 'layouts.png'} ({res['seconds']} s)")
    return res


# --------------------------------------------------------------------------------------------
# figure
# --------------------------------------------------------------------------------------------

COLORS = {"sphere": "tab:red", "angular": "tab:blue", "cube": "tab:green"}
LABELS = {"sphere": "mirror ball (sphere map)", "angular": "angular map",
          "cube": "cube (control)"}


def _centres(rows):
    lo = np.array([r["lo_deg"] for r in rows])
    hi = np.array([r["hi_deg"] for r in rows])
    return np.where(lo > 0, np.sqrt(np.maximum(lo, 1e-9) * hi), hi / 2)


def _figure(res, images, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    sizes = [str(s) for s in res["sizes"]]
    big = sizes[-1]
    styles = dict(zip(sizes[::-1], ("-", "--", ":", "-.")))
    widths = dict(zip(sizes[::-1], (2.0, 1.4, 1.1, 1.0)))
    render = images is not None
    fig = plt.figure(figsize=(17, 10.5 if render else 5.8))
    gs = fig.add_gridspec(2 if render else 1, 4)

    ax = fig.add_subplot(gs[0, :2])
    for layout in LAYOUTS:
        for s in sizes:
            rows = res["roundtrip"][layout][s]["renderer"]["bins"]
            y = [max(r["median"], 1e-5) if r["median"] is not None else np.nan for r in rows]
            n = res["roundtrip"][layout][s]["image"]
            lbl = f"{LABELS[layout]} {n[0]}x{n[1]}"
            ax.plot(_centres(rows), np.array(y) * 100, styles[s], color=COLORS[layout],
                    lw=widths[s], label=lbl)
        if layout != "cube":
            rows = res["roundtrip"][layout][big]["masked"]["bins"]
            y = [max(r["median"], 1e-5) if r["median"] is not None else np.nan for r in rows]
            ax.plot(_centres(rows), np.array(y) * 100, "x", color=COLORS[layout], ms=5,
                    label=f"{LABELS[layout]} {big}, masked lookup (pytools)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(0.05, 180)
    ax.set_xlabel("angle of the lookup direction from the singular direction +Z (degrees)")
    ax.set_ylabel("median relative luminance error (%)")
    ax.set_title(f"Round trip lat-long -> layout -> bilinear lookup ({Path(res['probe']).name}); "
                 "lines: the renderer's lookup", fontsize=10)
    ax.set_ylim(1e-3, 1e3)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper right")

    a2 = fig.add_subplot(gs[0, 2])
    a3 = fig.add_subplot(gs[0, 3])
    for layout in LAYOUTS:
        rows = [r for r in res["footprint"][layout][big] if r["texels"]]
        x = _centres(rows)
        a2.plot(x, [r["omega_median_sr"] for r in rows], "o-", ms=3, color=COLORS[layout],
                label=LABELS[layout])
        a2.fill_between(x, [r["omega_min_sr"] for r in rows], [r["omega_max_sr"] for r in rows],
                        color=COLORS[layout], alpha=0.15)
        a3.plot(x, [r["extent_median_deg"] for r in rows], "o-", ms=3, color=COLORS[layout],
                label=f"{LABELS[layout]}, median")
        a3.plot(x, [r["extent_max_deg"] for r in rows], ":", color=COLORS[layout],
                label=f"{LABELS[layout]}, max")
    n = float(big)
    a = np.geomspace(0.1, 180, 200)
    ext = np.degrees(4 / (n * np.sin(np.radians(a) / 2)))
    a3.plot(np.where(ext < a, a, np.nan), ext, "k--", lw=0.8,
            label="mirror ball radial extent 4/(W sin(a/2)) rad, W = " + big)
    for a_ in (a2, a3):
        a_.set_xscale("log")
        a_.set_yscale("log")
        a_.set_xlim(0.05, 180)
        a_.grid(True, which="both", alpha=0.3)
        a_.set_xlabel("angle of the texel centre from +Z (degrees)")
    a2.set_ylabel("solid angle of one texel (sr)")
    a2.set_title(f"Texel solid angle, {big}² disc / cube of equal texel count\n"
                 "(band: min..max in the bin)", fontsize=9)
    a2.legend(fontsize=7)
    a3.set_ylabel("angular extent of one texel (degrees)")
    a3.set_title(f"Texel extent (larger diagonal), {big}²: the cause", fontsize=9)
    a3.set_ylim(0.1, 50)
    a3.legend(fontsize=6)

    if render:
        rr = res["render"]
        frames = images[("zoom", "frames")]
        for k, name in enumerate(("latlong", "sphere")):
            a = fig.add_subplot(gs[1, k])
            img = frames[name]
            a.imshow(np.clip(img / (1 + img) * 3, 0, 1) ** (1 / 2.2))
            what = "lat-long original" if name == "latlong" else \
                f"mirror ball {rr['map_size']}² version"
            a.set_title(f"ibl render, zoomed on the sphere centre "
                        f"({rr['views']['zoom']['fov_y_deg']}°):\n{what}", fontsize=8)
            a.axis("off")
        a = fig.add_subplot(gs[1, 2])
        im = a.imshow(images[("zoom", "sphere")] * 100, vmin=0, vmax=50, cmap="magma")
        ang = images[("zoom", "angle")]
        cs = a.contour(ang, levels=[5, 10, 20], colors="w", linewidths=0.6)
        a.clabel(cs, fmt="%g°", fontsize=6)
        a.set_title("relative luminance error, mirror ball vs lat-long (%)\n"
                    "(contours: reflected direction's angle from +Z)", fontsize=8)
        a.axis("off")
        fig.colorbar(im, ax=a, fraction=0.046)
        a = fig.add_subplot(gs[1, 3])
        for name, mk in (("sphere", "o"), ("angular", "s")):
            for view, ls in (("full", "-"), ("zoom", "--")):
                rows = [r for r in rr["views"][view][name]["bins"] if r["n"]]
                a.plot(_centres(rows), [max(r["median"], 1e-5) * 100 for r in rows], mk + ls,
                       color=COLORS[name], ms=4,
                       label=f"{LABELS[name]}, {view} view ({rr['views'][view]['fov_y_deg']}°)")
        a.set_xscale("log")
        a.set_yscale("log")
        a.grid(True, which="both", alpha=0.3)
        a.set_xlabel("angle of the reflected direction from +Z (degrees)")
        a.set_ylabel("median relative luminance error per pixel (%)")
        a.set_title(f"Renderer end effect: mirror sphere {rr['px']}², cube {rr['cube_size']}²,"
                    f"\nagainst the lat-long original", fontsize=8)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
