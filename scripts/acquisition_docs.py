"""Figures and numbers of docs/acquisition.md.

    .venv/bin/python scripts/acquisition_docs.py [--ibl target/debug/ibl]

Writes docs/images/acquisition_*.png and docs/experiments/acquisition.json; work files go to
out/acquisition/. Reads the full memorial set from ../shared/assets/exposures/memorial when it
is there (else the decimated copy in assets/), and uses OpenCV for the comparison rows when
`cv2` imports (pip install opencv-python-headless; the tools never need it). ~2 min on 2 cores.
"""
import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "pytools"))
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from pytools import acquisition as A  # noqa: E402
from pytools import unwrap as U  # noqa: E402
from pytools.io import read_image, write_image  # noqa: E402
from pytools.layouts import LatLong  # noqa: E402
from pytools.probe import Probe, convert, load_probe  # noqa: E402

IMG = REPO / "docs" / "images"
WORK = REPO / "out" / "acquisition"
PROBE = REPO / "assets" / "probes" / "st_fagans_interior_1k.hdr"
FULL = REPO / ".." / "shared" / "assets" / "exposures" / "memorial"
SMALL = REPO / "assets" / "exposures" / "memorial"


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def tonemap(x, key=0.18, ref=None):
    """Exposure to put the median luminance of `ref` at `key`, Reinhard x/(1+x), sRGB."""
    lum = (ref if ref is not None else x) @ A.REC709
    s = key / max(float(np.median(lum[lum > 0])), 1e-12)
    y = np.clip(x * s, 0, None)
    y = y / (1 + y)
    y = np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(y, 1 / 2.4) - 0.055)
    return np.clip(y, 0, 1)


def save(fig, name):
    """A 256-colour PNG (a third of the size of matplotlib's, no visible loss here)."""
    import io

    from PIL import Image
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    im = Image.open(buf).convert("RGB").quantize(256, method=Image.Quantize.MEDIANCUT)
    im.save(IMG / name, optimize=True)


def down(a, k):
    h, w = a.shape[0] // k * k, a.shape[1] // k * k
    return a[:h, :w].reshape(h // k, k, w // k, k, 3).mean(axis=(1, 3))


def pct(e):
    return {k: round(100 * e[k], 3) for k in ("median", "p90", "mean")}


# --------------------------------------------------------------------------------------------

def memorial(res):
    src = FULL if (FULL / "memorial.hdr").is_file() else SMALL
    files, times = A.parse_exposure_list(src / "memorial.hdr_image_list.txt")
    Z, t, valid = A.load_exposures(files, times, mask_color=(0, 0, 255))
    ref = read_image(src / "memorial.hdr")
    ok = valid.all(axis=0)
    out = {"source": "../shared/assets/exposures/memorial" if src == FULL else
           "assets/exposures/memorial (decimated 4x)", "size": [int(Z.shape[2]), int(Z.shape[1])]}
    runs = {}
    for method in ("robertson", "debevec"):
        for weighting in ("noise", "hat"):
            t0 = time.perf_counter()
            r = A.assemble_arrays(Z, t, valid, method=method, weighting=weighting)
            e = A.luminance_error(r["radiance"], ref, ok)
            runs[f"{method}+{weighting}"] = dict(pct(e), seconds=round(time.perf_counter() - t0, 1))
            log(f"memorial {method} {weighting}: {runs[f'{method}+{weighting}']}")
            if method == "robertson" and weighting == "noise":
                best = r
    # the shipped 4x decimation, as the test sees it
    for method in ("robertson", "debevec"):
        r = A.assemble_arrays(Z[:, ::4, ::4], t, valid[:, ::4, ::4], method=method)
        runs[f"{method}+noise, decimated 4x"] = pct(A.luminance_error(
            r["radiance"], ref[::4, ::4], ok[::4, ::4]))
    out["runs"] = runs
    try:
        import cv2
        imgs = [np.ascontiguousarray(z[..., ::-1]) for z in Z]
        tt = t.astype(np.float32)
        for name, cal, mer in (("opencv debevec", cv2.createCalibrateDebevec,
                                cv2.createMergeDebevec),
                               ("opencv robertson", cv2.createCalibrateRobertson,
                                cv2.createMergeRobertson)):
            hdr = mer().process(imgs, tt, cal().process(imgs, tt))[..., ::-1]
            runs[name] = pct(A.luminance_error(hdr, ref, ok))
            log(f"memorial {name}: {runs[name]}")
        out["opencv"] = cv2.__version__
    except ImportError:
        pass
    res["memorial"] = out

    # picture: the exposures
    pick = list(range(0, 16, 2))
    fig, axs = plt.subplots(1, len(pick), figsize=(2.0 * len(pick), 3.3), dpi=100)
    for ax, j in zip(axs, pick):
        ax.imshow(Z[j])
        ax.set_title(f"{t[j]:.4g} s" if t[j] >= 1 else f"1/{1 / t[j]:.0f} s", fontsize=9)
        ax.axis("off")
    fig.suptitle("the memorial sequence (Debevec & Malik 1997), every second frame of 16; "
                 "pure blue: unusable border", fontsize=10)
    fig.tight_layout()
    save(fig, "acquisition_exposures.png")

    # picture: merged map against memorial.hdr
    rad = best["radiance"]
    s = A.luminance_error(rad, ref, ok)["scale"]
    le, lr = (s * rad) @ A.REC709, ref @ A.REC709
    fig, axs = plt.subplots(1, 3, figsize=(11, 5.4), dpi=100)
    axs[0].imshow(tonemap(s * rad, ref=ref))
    axs[0].set_title("pytools assemble (Robertson, noise weights)", fontsize=9)
    axs[1].imshow(tonemap(ref))
    axs[1].set_title("memorial.hdr (Debevec, HDRShop)", fontsize=9)
    im = axs[2].imshow(np.where(ok, np.log2(np.maximum(le, 1e-9) / np.maximum(lr, 1e-9)),
                                np.nan), cmap="RdBu_r", vmin=-0.2, vmax=0.2)
    axs[2].set_title(f"log2 ratio of luminance (median |error| "
                     f"{runs['robertson+noise']['median']:.2f} %)", fontsize=9)
    fig.colorbar(im, ax=axs[2], fraction=0.046)
    for ax in axs:
        ax.axis("off")
    fig.tight_layout()
    save(fig, "acquisition_merged.png")
    return best


def simulated(res):
    truth = down(read_image(PROBE).astype(np.float64), 4)
    rows = []
    cv2 = None
    try:
        import cv2
    except ImportError:
        pass
    keep = None
    for n, stops in ((7, 2.0), (9, 1.5), (9, 1.0), (5, 2.0)):
        times = 2.5e-3 * 2.0 ** (stops * np.arange(n))
        Z = A.simulate_exposures(truth, times, seed=1)
        well = A.well_exposed(Z)
        row = {"exposures": n, "stops_apart": stops, "well_exposed_share": round(
            float(well.mean()), 4)}
        for method in ("robertson", "debevec"):
            for weighting in ("noise", "hat"):
                r = A.assemble_arrays(Z, times, method=method, weighting=weighting)
                row[f"{method}+{weighting}"] = pct(A.luminance_error(r["radiance"], truth,
                                                                     well))
                if (n, stops, method, weighting) == (7, 2.0, "robertson", "noise"):
                    keep = r
        # the true response with the same merge: the floor the curve recovery can reach
        g = np.stack([A.camera_inverse_log(c) for c in range(3)])
        var = A.measure_noise(Z, times, np.ones(Z.shape[:3], bool), g)
        rad, _ = A.merge_exposures(Z, times, np.ones(Z.shape[:3], bool), g, var)
        row["true response+noise"] = pct(A.luminance_error(rad, truth, well))
        if cv2 is not None:
            imgs = [np.ascontiguousarray(z[..., ::-1]) for z in Z]
            tt = times.astype(np.float32)
            for name, cal, mer in (("opencv debevec", cv2.createCalibrateDebevec,
                                    cv2.createMergeDebevec),
                                   ("opencv robertson", cv2.createCalibrateRobertson,
                                    cv2.createMergeRobertson)):
                hdr = mer().process(imgs, tt, cal().process(imgs, tt))[..., ::-1]
                row[name] = pct(A.luminance_error(hdr, truth, well))
        log(f"simulated {n} x {stops} stops: {row}")
        rows.append(row)
    res["simulated"] = {"probe": "st_fagans_interior_1k.hdr, 4x box-downscaled to 256x128",
                        "camera": "read noise 2e-4, shot noise q/2e4, 8 bits, seed 1",
                        "rows": rows}
    return keep


def curves(mem, sim):
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2), dpi=100)
    z = np.arange(256)
    for ax, r, title, truth in ((axs[0], mem, "memorial scans (film): recovered g", None),
                                (axs[1], sim, "simulated camera: recovered g and the truth",
                                 np.stack([A.camera_inverse_log(c) for c in range(3)]))):
        for c, col in enumerate(("tab:red", "tab:green", "tab:blue")):
            g = r["g"][c]
            ax.plot(g, z, color=col, lw=0.8, ls=":")
            ax.plot(np.where(r["seen"][c], g, np.nan), z, color=col, lw=1.5, label="RGB"[c])
            if truth is not None:
                ax.plot(truth[c], z, color="k", lw=0.7, ls="--")
        if truth is not None:
            ax.plot([], [], color="k", lw=0.7, ls="--", label="true")
        ax.plot([], [], color="grey", lw=0.8, ls=":", label="no pixel has the code")
        ax.set_xlabel("ln exposure g(z) = ln(E·t), g(128) = 0")
        ax.set_ylabel("pixel code z")
        ax.set_ylim(0, 255)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    save(fig, "acquisition_curves.png")


# --------------------------------------------------------------------------------------------

def unwrap_error(res):
    """Error against the angle from view 1's singular direction (+Z)."""
    sys.path.insert(0, str(REPO / "pytools" / "tests"))
    from conftest import smooth_env
    H = 128
    lay = LatLong(2 * H, H)
    d, _ = lay.texel_dirs()
    ang = np.degrees(np.arccos(np.clip(d[..., 2], -1, 1)))
    bands = np.arange(0, 181, 10)
    real = load_probe(PROBE)
    real_ll, _ = convert(real, "latlong", H)
    smooth = smooth_env(d).astype(np.float32)
    cases = {}
    for name, img in (("smooth analytic environment", smooth), ("St Fagans 1k", real_ll)):
        probe = Probe(img, "latlong") if name.startswith("smooth") else real
        n = 512
        rows = {}
        ortho = U.render_mirror_ball(probe, n)
        near = U.render_mirror_ball(probe, n, distance=20)
        side = U.render_mirror_ball(probe, n, yaw_deg=90.0)
        for label, views in (
                ("one view, camera 10^4 radii away", [U.BallView(ortho)]),
                ("one view, camera 20 radii away", [U.BallView(near)]),
                ("the same, --distance 20", [U.BallView(near, distance=20)]),
                ("two views 90° apart", [U.BallView(ortho), U.BallView(side, yaw_deg=90.0)])):
            out = U.unwrap(views, size=H)
            e = np.abs(out @ A.REC709 - img @ A.REC709) / np.maximum(img @ A.REC709, 1e-9)
            rows[label] = [round(100 * float(np.median(e[(ang >= a) & (ang < a + 10)])), 4)
                           for a in bands[:-1]]
        cases[name] = rows
        log(f"unwrap {name}: {rows}")
    res["unwrap"] = {"ball_px": 512, "latlong": f"{2 * H}x{H}", "band_deg": 10,
                     "median_relative_luminance_error_percent": cases}
    fig, axs = plt.subplots(1, 2, figsize=(11, 4), dpi=100, sharey=False)
    mid = bands[:-1] + 5
    for ax, (name, rows) in zip(axs, cases.items()):
        for label, v in rows.items():
            ax.semilogy(mid, np.maximum(v, 1e-4), marker="o", ms=3, label=label)
        ax.set_xlabel("angle from the singular direction +Z (degrees; the camera is at 180)")
        ax.set_ylabel("median relative luminance error, %")
        ax.set_title(f"{name}: 512-px ball -> 256x128 lat-long", fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.tight_layout()
    save(fig, "acquisition_unwrap_error.png")


def paint_photographer(ball):
    """A dark figure with a brighter camera at the ball's centre (ρ < 0.2, θ < 23°)."""
    n = ball.shape[0]
    c = (np.arange(n) + 0.5) / n * 2 - 1
    yy, xx = np.meshgrid(c, c, indexing="ij")
    out = ball.copy()
    body = (np.abs(xx) < 0.09) & (yy > -0.05) & (yy < 0.2) | (np.hypot(xx, yy + 0.11) < 0.05)
    cam = (np.abs(xx) < 0.05) & (np.abs(yy - 0.02) < 0.03)
    out[body] = (0.02, 0.018, 0.015)
    out[cam] = (0.005, 0.005, 0.005)
    return out


def probe_pipeline(res, ibl):
    """Two bracketed ball photos -> assemble -> unwrap -> ibl render."""
    WORK.mkdir(parents=True, exist_ok=True)
    probe = load_probe(PROBE)
    n = 384
    times = 2.5e-3 * 4.0 ** np.arange(7)
    views, photos = [], []
    for k, yaw in enumerate((0.0, 90.0)):
        ball = paint_photographer(U.render_mirror_ball(probe, n, yaw_deg=yaw))
        Z = A.simulate_exposures(ball, times, seed=10 + k)
        r = A.assemble_arrays(Z, times)
        # one global scale to the truth's units (a grey card would give it in practice)
        inside = U.ball_pixel_dirs(n)[1]
        s = A.luminance_error(r["radiance"], ball, inside & A.well_exposed(Z))["scale"]
        photos.append((Z, s * r["radiance"]))
        path = WORK / f"ball{k}.exr"
        write_image(path, s * r["radiance"])
        views.append(path)
    H = 256
    one = WORK / "unwrapped_one.exr"
    two = WORK / "unwrapped_two.exr"
    for cmd in (["unwrap", views[0], "--out", one, "--size", H],
                ["unwrap", views[0], "--second", views[1], "--second-yaw-deg", "90", "--out",
                 two, "--size", H]):
        p = subprocess.run([sys.executable, "-m", "pytools", *map(str, cmd)],
                           capture_output=True, text=True, cwd=REPO / "pytools")
        if p.returncode:
            raise SystemExit(p.stderr)
    orig = convert(probe, "latlong", H)[0]
    frames = {}
    for name, path in (("original", PROBE), ("one view", one), ("two views", two)):
        scene = WORK / f"scene_{name.replace(' ', '_')}.toml"
        scene.write_text(SCENE.replace("PROBE", str(Path(path).resolve())))
        outdir = WORK / f"render_{name.replace(' ', '_')}"
        p = subprocess.run([str(ibl), "render", str(scene), "--out", str(outdir)],
                           capture_output=True, text=True)
        if p.returncode:
            raise SystemExit(p.stderr)
        frames[name] = plt.imread(outdir / "frame.png")
    errs = {}
    lay = LatLong(2 * H, H)
    d, _ = lay.texel_dirs()
    cam = np.degrees(np.arccos(np.clip(-d[..., 2], -1, 1))) < 20
    for name, path in (("one view", one), ("two views", two)):
        ll = read_image(path)
        e = np.abs(ll @ A.REC709 - orig @ A.REC709) / np.maximum(orig @ A.REC709, 1e-9)
        errs[name] = {"median_percent": round(100 * float(np.median(e)), 2),
                      "within_20deg_of_camera_1_median_percent": round(
                          100 * float(np.median(e[cam])), 2)}
    res["pipeline"] = {"ball_px": n, "exposures": len(times), "latlong": f"{2 * H}x{H}",
                       "against_the_original_probe": errs}
    log(f"pipeline: {errs}")
    fig = plt.figure(figsize=(12, 6.4), dpi=100)
    gs = fig.add_gridspec(2, 12)
    ax = fig.add_subplot(gs[0, 0:3])
    ax.imshow(photos[0][0][3])
    ax.set_title("ball, view 1 (1 of 7 exposures)", fontsize=9)
    ax = fig.add_subplot(gs[0, 3:6])
    ax.imshow(tonemap(photos[1][1]))
    ax.set_title("ball, view 2 (90° around), assembled", fontsize=9)
    for k, (name, path) in enumerate((("one view", one), ("two views", two))):
        ax = fig.add_subplot(gs[0, 6 + 3 * k:9 + 3 * k])
        ax.imshow(tonemap(read_image(path), ref=orig))
        ax.set_title(f"unwrapped, {name} ({errs[name]['median_percent']:.1f} % median)",
                     fontsize=9)
    for k, (name, fr) in enumerate(frames.items()):
        ax = fig.add_subplot(gs[1, 4 * k:4 * k + 4])
        ax.imshow(fr)
        ax.set_title(f"ibl render: {name} probe", fontsize=9)
    for ax in fig.axes:
        ax.axis("off")
    fig.tight_layout()
    save(fig, "acquisition_probe.png")


SCENE = """# docs/acquisition.md: a probe made by pytools assemble + unwrap
[camera]
position = [0.0, 0.3, 5.0]
look_at = [0.0, 0.3, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 50.0
width = 320
height = 180

[probe]
path = "PROBE"
layout = "latlong"

[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0

[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"

[[objects]]
name = "mirror ball"
shape = "sphere"
center = [-1.0, 0.3, 0.0]
radius = 0.8
material = "mirror"

[[objects]]
name = "chalk ball"
shape = "sphere"
center = [1.0, 0.3, 0.0]
radius = 0.8
material = "chalk"
"""


def main():
    P = argparse.ArgumentParser()
    P.add_argument("--ibl", default=str(REPO / "target" / "debug" / "ibl"))
    P.add_argument("--only", default="memorial,simulated,unwrap,pipeline")
    a = P.parse_args()
    only = a.only.split(",")
    IMG.mkdir(parents=True, exist_ok=True)
    jpath = REPO / "docs" / "experiments" / "acquisition.json"
    res = json.loads(jpath.read_text()) if jpath.is_file() else {}
    t0 = time.perf_counter()
    if "memorial" in only or "simulated" in only:
        mem = memorial(res)
        sim = simulated(res)
        curves(mem, sim)
    if "unwrap" in only:
        unwrap_error(res)
    if "pipeline" in only:
        probe_pipeline(res, a.ibl)
    res["seconds"] = round(time.perf_counter() - t0, 1)
    jpath.write_text(json.dumps(res, indent=1) + "\n")
    log(f"wrote {jpath} and docs/images/acquisition_*.png ({res['seconds']} s)")


if __name__ == "__main__":
    main()
