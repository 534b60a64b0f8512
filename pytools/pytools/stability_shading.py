"""Stability section 5 (docs/stability.md): Gouraud and flat shading on coarse meshes.

One shiny sphere under one point light, rendered by `ibl render` with flat, Gouraud and Phong
shading (Phong both on the mesh, `exact = false`, and ray-cast exactly, the default) for a range
of tessellations (`segments`, `rings = segments / 2`), against the exact per-pixel reference:
the pixel-centre ray meets the true sphere and the renderer's own lighting model
(`phong_direct` in shaders/common.wgsl, `shade` in shaders/forward.wgsl), ported to numpy below.

Metrics per (lighting, shininess, mode, segments, placement), on luminance:
  peak_error       |max over the sphere of the render - max of the reference| / max of the
                   reference: how much of the highlight's peak survives (signed: peak_ratio - 1)
  position_error   pixels between the highlight in the render and in the reference (the
                   centroid of the pixels within 1e-4 of the maximum: a flat face is a plateau)
  median_error     median of |render - reference| / reference over the non-silhouette pixels
                   (inside the reference sphere with n.v > 0.2 and covered, with all eight
                   neighbours, in both the render and the reference)

The highlight is placed at a chosen normal n_h (longitude, latitude in degrees, longitude 0
towards the camera, which is where the UV sphere's seam column j = 0 lies): the light sits on
the mirror direction of the view about n_h, so the reference's highlight is at n_h exactly for
both Phong and Blinn-Phong. Several placements are run because the loss depends on where the
highlight falls between the vertices (on a vertex Gouraud keeps the peak); the figure shows the
mean over placements and their range.

A small ambient term (m_amb = AMBIENT, [ambient] colour 1) is part of the model and of the
reference; it makes every covered pixel non-zero, so coverage is read from the render itself.
"""
from __future__ import annotations

import json
import math
import shutil
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from . import ibl_cli
from . import io as pio
from .io import ToolError

LUMA = np.array([0.2126, 0.7152, 0.0722])
EYE = np.array([0.0, 0.0, 4.0])
FOV_Y_DEG = 35.0
DIFFUSE = 0.5
SPECULAR = 0.5
AMBIENT = 0.01
LIGHT_DISTANCE = 6.0
SEGMENTS = (8, 12, 16, 24, 32, 48, 64, 128)
SHININESS = (32.0, 256.0)
LIGHTINGS = ("phong", "blinn-phong")
# (longitude, latitude) of the highlight's normal in degrees. The first is the main one (inside
# a cell at every tessellation of SEGMENTS); the others spread over a 45-degree cell.
PLACEMENTS = ((17.0, 11.0), (5.0, 3.0), (30.0, -19.0), (-11.0, 27.0), (23.0, 23.0), (-37.0, -8.0))

MODES = {
    "flat": "flat shading (per face, at the centroid with the face normal)",
    "gouraud": "Gouraud shading (per vertex, colour interpolated)",
    "phong_mesh": "Phong shading on the mesh (exact = false: interpolated normals)",
    "phong_exact": "Phong shading, exact ray-cast sphere (the renderer's default)",
}

SCENE = """# stability section 5: {mode}, {segments} segments, {lighting} lighting, shininess {shininess}
[camera]
position = [{eye[0]!r}, {eye[1]!r}, {eye[2]!r}]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = {fov!r}
width = {size}
height = {size}

[render]
background = false
diffuse = "none"
msaa = 1

[[materials]]
name = "shiny"
ambient = [{amb!r}, {amb!r}, {amb!r}]
diffuse = [{dif!r}, {dif!r}, {dif!r}]
specular = [{spec!r}, {spec!r}, {spec!r}]
shininess = {shininess!r}
lighting = "{lighting}"
shading = "{shading}"

[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
segments = {segments}
rings = {rings}
exact = {exact}
material = "shiny"

[[lights]]
kind = "point"
position = [{light[0]!r}, {light[1]!r}, {light[2]!r}]
color = [1.0, 1.0, 1.0]
"""


def highlight_normal(lon_deg: float, lat_deg: float) -> np.ndarray:
    """Unit normal at longitude lon (0 towards +Z, the camera; the mesh's phi) and latitude lat."""
    lo, la = math.radians(lon_deg), math.radians(lat_deg)
    return np.array([math.cos(la) * math.sin(lo), math.sin(la), math.cos(la) * math.cos(lo)])


def light_for(n_h: np.ndarray, eye=EYE, distance: float = LIGHT_DISTANCE) -> np.ndarray:
    """The point light position that puts the mirror highlight of the unit sphere at n_h."""
    v = eye - n_h
    v = v / np.linalg.norm(v)
    l = 2 * (n_h @ v) * n_h - v
    return n_h + distance * l


def scene_text(mode: str, segments: int, lighting: str, shininess: float, light, size: int) -> str:
    shading = {"flat": "flat", "gouraud": "gouraud"}.get(mode, "phong")
    return SCENE.format(mode=mode, segments=segments, rings=max(2, segments // 2), lighting=lighting,
                        shininess=float(shininess), shading=shading,
                        exact="true" if mode == "phong_exact" else "false",
                        light=[float(x) for x in light], size=size, eye=[float(x) for x in EYE],
                        fov=FOV_Y_DEG, amb=AMBIENT, dif=DIFFUSE, spec=SPECULAR)


# ---- the reference: shaders/common.wgsl phong_direct + forward.wgsl shade, in float64 ----

def phong_direct(light_pos, light_color, attenuation, diffuse, specular, shininess, lighting,
                 p, n, v):
    """Port of `phong_direct` (point light): p, n, v (..., 3), n and v unit. Returns (..., 3)."""
    to_light = np.asarray(light_pos, float) - p
    dist = np.linalg.norm(to_light, axis=-1, keepdims=True)
    l = to_light / np.maximum(dist, 1e-6)
    k = np.asarray(attenuation, float)
    atten = 1.0 / np.maximum(k[0] + k[1] * dist + k[2] * dist * dist, 1e-6)
    n_dot_l = (n * l).sum(-1, keepdims=True)
    radiance = np.asarray(light_color, float) * atten
    c = np.asarray(diffuse, float) * radiance * n_dot_l                      # eq. 5-2
    if lighting == "phong":
        r = 2 * n_dot_l * n - l                                              # reflect(-l, n)
        c = c + np.asarray(specular, float) * radiance * \
            np.maximum((r * v).sum(-1, keepdims=True), 0.0) ** shininess
    elif lighting == "blinn-phong":
        h = l + v
        h = h / np.linalg.norm(h, axis=-1, keepdims=True)
        c = c + np.asarray(specular, float) * radiance * \
            np.maximum((n * h).sum(-1, keepdims=True), 0.0) ** shininess
    elif lighting != "lambert":
        raise ToolError(f"unknown lighting '{lighting}'")
    return np.where(n_dot_l > 0.0, c, 0.0)                                  # light behind: 0


def sphere_hits(size: int, eye=EYE, radius: float = 1.0):
    """Pixel-centre rays of the section's camera against the sphere at the origin: the hit
    points p (size, size, 3; NaN off the sphere), the unit normals and n.v."""
    from .scene import Camera
    cam = Camera(np.asarray(eye, float), np.zeros(3), np.array([0.0, 1.0, 0.0]), FOV_Y_DEG, size, size)
    d = cam.rays(1)[:, :, 0, :]
    oc = cam.position
    b = d @ oc
    disc = b * b - (oc @ oc - radius * radius)
    t = -b - np.sqrt(np.where(disc >= 0, disc, np.nan))
    p = oc + d * t[..., None]
    n = p / radius
    return p, n, -(d * n).sum(-1)


def reference(size: int, lighting: str, shininess: float, light) -> tuple:
    """Exact radiance (size, size, 3) of the section's sphere (0 off it) and its n.v."""
    p, n, facing = sphere_hits(size)
    v = EYE - p
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    c = AMBIENT * np.ones(3) * np.ones(3)                                    # m_amb * c_amb
    c = c + phong_direct(light, [1.0, 1.0, 1.0], [1.0, 0.0, 0.0], [DIFFUSE] * 3, [SPECULAR] * 3,
                         shininess, lighting, p, n, v)
    hit = np.isfinite(facing)
    return np.where(hit[..., None], np.nan_to_num(c), 0.0), np.where(hit, facing, -1.0)


# ---- metrics ----

def _peak_position(lum: np.ndarray, mask: np.ndarray) -> np.ndarray:
    m = np.where(mask, lum, -np.inf)
    top = m >= m.max() * (1 - 1e-4)
    ys, xs = np.nonzero(top)
    return np.array([xs.mean(), ys.mean()])


def _erode(mask: np.ndarray) -> np.ndarray:
    out = mask.copy()
    h, w = mask.shape
    pad = np.pad(mask, 1, constant_values=False)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            out &= pad[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
    return out


def metrics(got: np.ndarray, ref: np.ndarray, facing: np.ndarray) -> dict:
    lg, lr = got @ LUMA, ref @ LUMA
    sphere = facing > 0
    covered = lg > 0.5 * AMBIENT                   # every covered pixel has at least the ambient
    interior = _erode(covered & sphere) & (facing > 0.2)
    peak_ref = float(lr[sphere].max())
    peak_got = float(lg[covered].max()) if covered.any() else 0.0
    pos_ref = _peak_position(lr, sphere)
    pos_got = _peak_position(lg, covered) if covered.any() else np.array([np.nan, np.nan])
    rel = np.abs(lg - lr) / np.where(lr > 0, lr, 1.0)
    return {
        "peak_error": abs(peak_got - peak_ref) / peak_ref,
        "peak_ratio": peak_got / peak_ref,
        "peak_reference": peak_ref,
        "position_error_px": float(np.linalg.norm(pos_got - pos_ref)),
        "median_error": float(np.median(rel[interior])),
        "p90_error": float(np.percentile(rel[interior], 90)),
        "interior_pixels": int(interior.sum()),
    }


# ---- running ----

def _render(ibl: Path, scene: Path, out: Path) -> np.ndarray:
    frame = ibl_cli.render(ibl, scene, out, timeout=600) / "frame.exr"
    return pio.read_exr(frame)[..., :3].astype(np.float64)


def _summary(rows, lightings, shininesses, segments):
    summary = []
    for lighting in lightings:
        for s in shininesses:
            for mode in MODES:
                for seg in segments:
                    rs = [r for r in rows if (r["lighting"], r["shininess"], r["mode"], r["segments"])
                          == (lighting, s, mode, seg)]
                    if not rs:
                        continue
                    e = {"lighting": lighting, "shininess": s, "mode": mode, "segments": seg}
                    for k in ("peak_error", "position_error_px", "median_error"):
                        v = np.array([r[k] for r in rs])
                        e[f"{k}_main"] = float(rs[0][k])
                        e[f"{k}_mean"] = float(v.mean())
                        e[f"{k}_min"] = float(v.min())
                        e[f"{k}_max"] = float(v.max())
                    summary.append(e)
    return summary


def run(ibl: Path, out: Path, log=print, segments=SEGMENTS, shininesses=SHININESS,
        lightings=LIGHTINGS, placements=PLACEMENTS, size: int = 128, modes=tuple(MODES),
        example_segments: int | None = None, figure: bool = True, jobs: int = 4) -> dict:
    """Run the section (module docstring); writes OUT/shading.json and OUT/shading.png."""
    ibl, out = Path(ibl), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scenes = out / "shading_scenes"
    scenes.mkdir(exist_ok=True)
    if example_segments is None:
        example_segments = min(segments, key=lambda s: abs(s - 12))
    t0 = time.time()

    refs, cases = {}, []
    for pk, (lon, lat) in enumerate(placements):
        light = light_for(highlight_normal(lon, lat))
        for lighting in lightings:
            for s in shininesses:
                refs[(pk, lighting, s)] = reference(size, lighting, s, light)
                for mode in modes:
                    for seg in segments:
                        name = f"p{pk}_{lighting}_s{int(s)}_{mode}_{seg}"
                        scene = scenes / f"{name}.toml"
                        scene.write_text(scene_text(mode, seg, lighting, s, light, size))
                        cases.append((name, scene, pk, lighting, s, mode, seg))
    log(f"shading: {len(cases)} renders at {size}x{size} ({len(placements)} highlight placements)")

    keep = {c[0] for c in cases if c[2] == 0 and c[6] == example_segments}
    rows, examples, validation = [], {}, []

    def one(case):
        name, scene, pk, lighting, s, mode, seg = case
        dest = out / "shading_renders" / name
        got = _render(ibl, scene, dest)
        if name not in keep:
            shutil.rmtree(dest, ignore_errors=True)
        return case, got

    done = 0
    with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
        for case, got in pool.map(one, cases):
            name, scene, pk, lighting, s, mode, seg = case
            ref, facing = refs[(pk, lighting, s)]
            m = metrics(got, ref, facing)
            row = {"placement": pk, "lighting": lighting, "shininess": s, "mode": mode,
                   "segments": seg, **m}
            if mode == "phong_exact":
                # the port against the exact-sphere render, per channel, away from the edge
                interior = _erode(facing > 0) & (facing > 0.2)
                rel = np.abs(got - ref)[interior] / ref[interior]
                row["port_max_rel"] = float(rel.max())
                row["port_p99_rel"] = float(np.percentile(rel, 99))
                row["port_median_rel"] = float(np.median(rel))
                row["port_max_abs_over_peak"] = float(np.abs(got - ref)[interior].max() / ref.max())
                validation.append((row["port_max_rel"], row["port_p99_rel"], row["port_median_rel"],
                                   row["port_max_abs_over_peak"]))
            rows.append(row)
            if name in keep:
                examples[(lighting, s, mode)] = got
            done += 1
            if pk == 0 or done % 50 == 0:
                log(f"shading [{done}/{len(cases)}] p{pk} {lighting:>11} s{int(s):<3} {mode:>11} "
                    f"{seg:>3} seg: peak {m['peak_error'] * 100:7.2f} % (ratio {m['peak_ratio']:.3f}), "
                    f"position {m['position_error_px']:5.2f} px, median {m['median_error'] * 100:6.2f} %")

    summary = _summary(rows, lightings, shininesses, segments)
    res = {
        "section": "shading",
        "what": f"unit sphere, camera at {list(EYE)} fov {FOV_Y_DEG} deg, {size}x{size}, msaa 1, "
                f"no probe, one white point light {LIGHT_DISTANCE} from the highlight point; "
                f"material ambient {AMBIENT}, diffuse {DIFFUSE}, specular {SPECULAR}; "
                "rings = segments / 2",
        "metric": __doc__.split("Metrics per", 1)[1].split("The highlight", 1)[0].strip(),
        "modes": {k: MODES[k] for k in modes},
        "placements_deg": [list(p) for p in placements],
        "lights": [light_for(highlight_normal(*p)).tolist() for p in placements],
        "port_validation": {
            "what": "exact-sphere Phong render against the numpy port, relative per channel, "
                    "pixels whose 3x3 neighbourhood is on the sphere and n.v > 0.2",
            "max_rel": max(v[0] for v in validation) if validation else None,
            "max_p99_rel": max(v[1] for v in validation) if validation else None,
            "max_median_rel": max(v[2] for v in validation) if validation else None,
            "max_abs_over_peak": max(v[3] for v in validation) if validation else None,
            "renders": len(validation),
        },
        "summary": summary, "rows": rows, "seconds": round(time.time() - t0, 1),
    }
    if validation:
        pv = res["port_validation"]
        log(f"shading: port validation over {pv['renders']} exact-sphere renders: relative error "
            f"max {pv['max_rel']:.2e}, p99 {pv['max_p99_rel']:.2e}, median {pv['max_median_rel']:.2e}; "
            f"max |difference| / peak {pv['max_abs_over_peak']:.2e}")
    (out / "shading.json").write_text(json.dumps(res, indent=1))
    if figure:
        _figure(res, examples, refs, out / "shading.png", example_segments, lightings, shininesses)
    log(f"shading: wrote {out / 'shading.json'}, {out / 'shading.png'} ({res['seconds']} s)")
    return res


# ---- figure ----

def _figure(res, examples, refs, path: Path, example_segments, lightings, shininesses) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    colors = {"flat": "tab:red", "gouraud": "tab:orange", "phong_mesh": "tab:blue",
              "phong_exact": "tab:green"}
    styles = {s: st for s, st in zip(sorted(shininesses), ("o-", "s--", "^:", "d-."))}
    fig = plt.figure(figsize=(15, 9.5))
    outer = fig.add_gridspec(2, 1, height_ratios=[1.5, 1])
    top = outer[0].subgridspec(1, len(lightings) + 1)
    panels_n = 1 + len(res["modes"])
    bottom = outer[1].subgridspec(1, panels_n)
    summ = res["summary"]
    floor = 1e-4       # per cent: smaller values (exact spheres) are drawn at the floor
    segs = sorted({x["segments"] for x in summ})

    def axis_style(ax, ylabel):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(segs)
        ax.set_xticklabels([str(x) for x in segs])
        ax.minorticks_off()
        ax.set_xlabel("sphere segments (rings = segments / 2)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)

    def series(lighting, s, mode):
        return [x for x in summ if (x["lighting"], x["shininess"], x["mode"]) == (lighting, s, mode)]

    for k, lighting in enumerate(lightings):
        ax = fig.add_subplot(top[0, k])
        for mode in res["modes"]:
            for s in shininesses:
                e = series(lighting, s, mode)
                if not e:
                    continue
                seg = [x["segments"] for x in e]
                ax.plot(seg, [max(x["peak_error_mean"] * 100, floor) for x in e], styles[s],
                        color=colors[mode], ms=4)
                ax.fill_between(seg, [max(x["peak_error_min"] * 100, floor) for x in e],
                                [max(x["peak_error_max"] * 100, floor) for x in e],
                                color=colors[mode], alpha=0.08)
        ax.axhline(2, color="k", lw=0.7, ls=":")
        axis_style(ax, "peak highlight error (%)")
        ax.set_title(f"{lighting} lighting: |peak - exact peak| / exact peak\n"
                     f"mean over {len(res['placements_deg'])} highlight placements, band: their "
                     f"range; floor {floor:g} %", fontsize=9)
    ax = fig.add_subplot(top[0, len(lightings)])
    lighting = lightings[0]
    for mode in res["modes"]:
        for s in shininesses:
            e = series(lighting, s, mode)
            if e:
                ax.plot([x["segments"] for x in e], [max(x["median_error_mean"] * 100, floor) for x in e],
                        styles[s], color=colors[mode], ms=4,
                        label=f"{mode.replace('_', ' ')}, shininess {int(s)}")
    axis_style(ax, "median relative error over the sphere (%)")
    ax.set_title(f"{lighting} lighting: median error, non-silhouette pixels\n"
                 "(mean over placements)", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")

    s = min(shininesses)
    lighting = lightings[0]
    ref = refs[(0, lighting, s)][0]
    panels = [("exact reference (numpy)", ref)] + [
        (f"{m.replace('_', ' ')}", examples.get((lighting, s, m))) for m in res["modes"]]
    scale = ref.max()
    for k, (title, img) in enumerate(panels):
        a = fig.add_subplot(bottom[0, k])
        if img is not None:
            x = img / scale
            a.imshow(np.clip(x / (1 + x) * 2, 0, 1) ** (1 / 2.2))
        a.set_title(f"{title}\n{example_segments} segments, {lighting}, shininess {int(s)}"
                    if k else f"{title}\n{lighting}, shininess {int(s)}", fontsize=8)
        a.axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None):   # python -m pytools.stability_shading OUT [IBL]
    import sys
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else Path("out/stability")
    ibl = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[2] / "target" / "debug" / "ibl"
    run(ibl, out)


if __name__ == "__main__":
    main()
