"""Command line: python -m pytools SUBCOMMAND … (also the `pytools` console script)."""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from .io import ToolError


def _floats(s):
    try:
        return [float(x) for x in s.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {s!r}") from None


def _log(*a):
    print(*a, flush=True)


def cmd_info(a):
    from .probe import load_probe
    p = load_probe(a.probe, a.layout)
    d, om, rad = p.texels()
    lum = 0.2126 * rad[:, 0] + 0.7152 * rad[:, 1] + 0.0722 * rad[:, 2]
    print(json.dumps({"path": str(a.probe), "layout": p.name, "width": p.layout.W,
                      "height": p.layout.H, "texels": len(om),
                      "solid_angle_sum_over_4pi": float(om.sum() / (4 * 3.141592653589793)),
                      "max_luminance": float(lum.max()),
                      "mean_radiance": [float(x) for x in (rad * om[:, None]).sum(0) / om.sum()]},
                     indent=1))
    return 0


def cmd_convert(a):
    from .probe import convert, load_probe, save_probe_image
    p = load_probe(a.probe, a.layout)
    t = time.perf_counter()
    img, lay = convert(p, a.to, a.size, supersample=a.supersample)
    save_probe_image(a.out, img, lay.name)
    _log(f"wrote {a.out}: {p.name} {p.layout.W}x{p.layout.H} -> {lay.name} {lay.W}x{lay.H} "
         f"({time.perf_counter() - t:.2f} s)")
    return 0


def cmd_lookup(a):
    import numpy as np

    from .layouts import normalize
    from .probe import load_probe
    p = load_probe(a.probe, a.layout)
    d = normalize(np.asarray(a.direction, dtype=np.float64))
    print(json.dumps([float(x) for x in p.lookup(d, a.filter)]))
    return 0


def cmd_sh(a):
    from . import sh as shm
    from .probe import load_probe
    p = load_probe(a.probe, a.layout)
    c = shm.project_probe(p, a.sh_order)
    j = shm.sh_json(c, source={"path": str(a.probe), "layout": p.name})
    text = json.dumps(j, indent=1)
    if a.out:
        Path(a.out).write_text(text)
        _log(f"wrote {a.out}")
    else:
        print(text)
    return 0


def cmd_prefilter(a):
    from .prefilter import run_prefilter
    from .probe import load_probe
    p = load_probe(a.probe, a.layout)
    m = run_prefilter(p, a.out, sh_order=a.sh_order, window=a.window,
                      irradiance_size=a.irradiance_size, spec_size=a.spec_size,
                      spec_levels=a.spec_levels, samples=a.samples, base_size=a.base_size,
                      phong=a.phong, ggx=a.ggx, lod_bias=a.lod_bias, log=_log)
    _log(f"wrote {a.out}/manifest.json; timings (s): " +
         ", ".join(f"{k} {v:.2f}" for k, v in m["timings_s"].items()))
    return 0


def cmd_reference(a):
    from .reference import run_reference
    run_reference(a.scene, a.out, method=a.method, aa=a.aa, irradiance=a.irradiance,
                  spp=a.spp, max_depth=a.max_depth, variant=a.variant, passes=a.passes,
                  progress=not a.no_progress, log=_log)
    return 0


def cmd_check(a):
    from .check import run_check
    th = {"rel_mean": a.max_rel_mean, "rmse": a.max_rmse, "rel_mse": a.max_rel_mse,
          "smape": a.max_smape, "flip": a.max_flip, "rel_max": a.max_rel_max}
    _, ok = run_check(a.dump, a.ref, mask=a.mask, erode_px=a.erode, scene=a.scene,
                      json_out=a.json, png_out=a.png, exposure=a.exposure, thresholds=th,
                      log=_log)
    return 0 if ok else 1


def cmd_post(a):
    from .post import run_post
    run_post(a.frame, a.out, scene=a.scene, prev_adapted=a.prev_adapted, fps=a.fps, log=_log)
    return 0


def cmd_irradiance_error(a):
    from .prefilter import sh_irradiance_error
    from .probe import load_probe
    rows = []
    print("| probe | SH order | window | MSE R | MSE G | MSE B | mean | relative MSE |")
    print("|---|---|---|---|---|---|---|---|")
    for p in a.probes:
        r = sh_irradiance_error(load_probe(p, a.layout), a.sh_order, a.window,
                                (2 * a.grid, a.grid))
        r["probe"] = str(p)
        rows.append(r)
        m = r["mse_per_channel"]
        print(f"| {Path(p).name} | {a.sh_order} | {r['window']} | {m[0]:.3g} | {m[1]:.3g} | "
              f"{m[2]:.3g} | {r['mse_mean']:.3g} | {r['relative_mse']:.3g} |", flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(rows, indent=1))
    return 0


def _ibl_bin(a) -> Path:
    """--ibl, else $IBL_BIN, else the newer of target/release/ibl and target/debug/ibl."""
    if a.ibl or os.environ.get("IBL_BIN"):
        ibl = Path(a.ibl or os.environ["IBL_BIN"])
    else:
        target = Path(__file__).resolve().parents[2] / "target"
        built = [p for p in (target / "release" / "ibl", target / "debug" / "ibl") if p.is_file()]
        ibl = max(built, key=lambda p: p.stat().st_mtime) if built else target / "debug" / "ibl"
    if not ibl.is_file():
        raise ToolError(f"{ibl}: renderer binary not found (cargo build, or --ibl PATH)")
    return ibl


def cmd_experiment_captures(a):
    from .experiments import captures
    res = captures(_ibl_bin(a), Path(a.probe), Path(a.out), a.width, a.height, a.spp,
                   a.capture_resolution)
    print(json.dumps(res, indent=1))
    return 0


def cmd_experiment_stability(a):
    from .stability import SECTIONS
    names = [n.strip() for n in a.sections.split(",") if n.strip()]
    for n in names:
        if n not in SECTIONS:
            raise ToolError(f"--sections: unknown section {n!r} (known: {', '.join(SECTIONS)})")
    for n in names:
        SECTIONS[n](_ibl_bin(a), Path(a.out), log=_log)
        print(f"wrote {Path(a.out) / (n + '.json')} and {Path(a.out) / (n + '.png')}")
    return 0


def cmd_experiment_accuracy(a):
    from .experiments import accuracy, accuracy_table, parse_sets
    sets = parse_sets(a.set)
    scenes = [s.strip() for s in a.scenes.split(",") if s.strip()]
    probes = {k: Path(v) for k, v in (("mirror", a.mirror_probe), ("dynamic", a.dynamic_probe))
              if v}
    res = accuracy(_ibl_bin(a), Path(a.out), sets, spp=a.spp, max_depth=a.max_depth,
                   variant=a.variant, scenes=scenes, probes=probes, log=_log)
    print(f"settings: {' '.join(res['sets']) or '(binary defaults)'}; Mitsuba {res['spp']} spp, "
          f"{res['mitsuba_variant']}, box filter; metric: median/mean/p90 relative luminance "
          "error")
    print(accuracy_table(res))
    print(f"wrote {Path(a.out) / 'accuracy.json'} ({res['seconds']:.1f} s)")
    return 0


def cmd_occlusion_reference(a):
    from .occlusion import make_reference
    info = make_reference(a.scene, a.out, spp=a.spp, width=a.width, height=a.height, log=_log)
    _log(json.dumps(info))
    return 0


def cmd_occlusion_figure(a):
    from .occlusion import figure
    err = figure(a.scene, a.reference, a.out, a.ibl, a.work)
    _log(json.dumps(err))
    return 0


def cmd_occlusion_accuracy(a):
    from .occlusion import full_scene_errors
    r = full_scene_errors(a.scene, a.work, a.ibl, spp=a.spp, log=_log)
    _log(json.dumps(r))
    return 0


def cmd_glossy_accuracy(a):
    from . import glossy as G
    shininess = [float(x) for x in a.shininess.split(",")]
    work = Path(a.work)
    rows = G.accuracy(_ibl_bin(a), work, shininess=shininess, size=a.size, log=_log)
    sun = G.sun_probe(work / "probes" / "sun.exr")
    for keys, tag in (("", ""), ("dominant_light = false", "-through-the-prefilter")):
        for n in shininess:
            r = G.compare(_ibl_bin(a), sun, n, work, a.size, render_keys=keys, tag=tag)
            r["light"] = "through the prefilter" if keys else "taken out, its own lobe"
            _log(f"sun 1e5 n={n:g} ({r['light']}): median {100 * r['median']:.2f} %, "
                 f"p99 {100 * r['p99']:.2f} %, max {100 * r['max']:.1f} %")
            rows.append(r)
    text = json.dumps(rows, indent=1)
    (work / "accuracy.json").write_text(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


def cmd_frontier(a):
    from .frontier import run, table
    scenes = [s.strip() for s in a.scenes.split(",") if s.strip()] if a.scenes else None
    res = run(Path(a.suite), Path(a.out), _ibl_bin(a), quick=a.quick, spp=a.spp,
              frames=a.frames, scenes=scenes, max_depth=a.max_depth, variant=a.variant, log=_log)
    print(table(res))
    for w in res["warnings"]:
        print(f"warning: {w}")
    print(f"wrote {Path(a.out) / 'frontier.json'} and frontier.png ({len(res['points'])} points, "
          f"{len(res['skipped'])} skipped, {res['seconds']:.0f} s)")
    return 0


def cmd_frontier_fit(a):
    import json

    from .quality_fit import check_twins, fit, heldout_check
    try:
        fr = json.loads(Path(a.frontier).read_text())
    except OSError as exc:
        raise ToolError(f"{a.frontier}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise ToolError(f"{a.frontier}: not JSON: {exc}") from None
    n = check_twins(fr)
    print(f"{n} points rendered with the current model file: the renderer's predictions equal "
          "the Python twins'" if n else "no point was rendered with the current model file: "
          "twins not compared")
    model = fit(fr, source=a.source or f"{a.frontier} (fit scenes), pytools frontier-fit")
    fq = model["fit_quality"]
    print(f"fitted to {fq['points']} points of {', '.join(fq['scenes'])}: frame time median "
          f"|rel| {100 * fq['cost_median_abs_rel']:.1f} %, error median |log2| "
          f"{fq['error_median_abs_log2']:.2f}")
    for part in ("mirror", "diffuse", "cost"):
        print(f"  {part}: " + ", ".join(f"{k} {v:.4g}" for k, v in model[part].items()))
    if a.rebench:
        from .quality_fit import rebench
        rebench(fr, _ibl_bin(a), rounds=a.rebench, log=_log)
    check = heldout_check(fr)
    for scene, rec in check.items():
        print(f"  held out {scene}: " + "; ".join(
            f"{k}: measured {100 * v['measured']:.2f} % at {v['frame_ms']:.1f} ms"
            for k, v in rec.items() if isinstance(v, dict) and v["measured"] is not None))
        if "time_ratio_loose_over_tight" in rec:
            print(f"    5 % / 1 % frame time: {rec['time_ratio_loose_over_tight']:.2f}")
    if a.heldout_out:
        Path(a.heldout_out).write_text(json.dumps(check, indent=1) + "\n")
        print(f"wrote {a.heldout_out}")
    if a.out:
        Path(a.out).write_text(json.dumps(model, indent=1) + "\n")
        print(f"wrote {a.out} (rebuild the renderer to embed it)")
    return 0


def _log_err(*a):
    print(*a, file=sys.stderr, flush=True)


def _exposure_time(s):
    """Seconds, or a fraction such as 1/250."""
    try:
        if "/" in s:
            n, d = s.split("/", 1)
            v = float(n) / float(d)
        else:
            v = float(s)
    except (ValueError, ZeroDivisionError):
        raise argparse.ArgumentTypeError(f"expected an exposure time in seconds (0.004 or "
                                         f"1/250), got {s!r}") from None
    return v


def _rgb8(s):
    try:
        v = [int(x) for x in s.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(0 <= x <= 255 for x in v):
        raise argparse.ArgumentTypeError(f"expected R,G,B codes 0-255, got {s!r}")
    return v


def _check_hdr_out(path):
    """Fail before the work, not after it, on an output name we cannot write."""
    if Path(path).suffix.lower() not in (".exr", ".hdr", ".pic", ".rgbe"):
        raise ToolError(f"{path}: unsupported output format {Path(path).suffix or '(none)'} "
                        "(expected .exr or .hdr)")


def cmd_assemble(a):
    from .acquisition import assemble_files, parse_exposure_list
    _check_hdr_out(a.out)
    if a.list:
        if a.images or a.times:
            raise ToolError("give either --list FILE or IMG... --times T..., not both")
        paths, times = parse_exposure_list(a.list)
    else:
        if not a.images:
            raise ToolError("no images: give IMG... --times T... or --list FILE")
        if a.times is None:
            raise ToolError(f"{len(a.images)} image{'s' * (len(a.images) != 1)} but no --times "
                            "(one exposure time each)")
        paths, times = a.images, a.times
    t0 = time.perf_counter()
    res = assemble_files(paths, times, out=a.out, mask_color=a.mask_color, align=a.align,
                         max_shift=a.max_shift, method=a.response, n_samples=a.samples,
                         lam=a.smoothness, weighting=a.weighting, response_out=a.response_out,
                         plot=a.plot, log=_log_err)
    rad = res["radiance"]
    _log_err(f"{a.out}: {rad.shape[1]}x{rad.shape[0]}, peak {float(rad.max()):.4g}, "
             f"{time.perf_counter() - t0:.1f} s")
    return 0


def cmd_unwrap(a):
    from .io import read_image
    from .probe import save_probe_image
    from .unwrap import BallView, find_ball, unwrap
    _check_hdr_out(a.out)

    def view(path, yaw):
        img = read_image(path)
        cx = cy = r = None
        if a.find_ball:
            cx, cy, r = find_ball(img, log=_log_err)
        elif img.shape[0] != img.shape[1]:
            raise ToolError(f"{path}: {img.shape[1]}x{img.shape[0]} is not a square crop of the "
                            "ball (crop it, or pass --find-ball)")
        return BallView(img, cx, cy, r, yaw_deg=yaw, photo=not a.sphere_map,
                        distance=a.distance)
    views = [view(a.ball, 0.0)]
    if a.second:
        views.append(view(a.second, a.second_yaw_deg))
    elif a.second_yaw_deg:
        raise ToolError("--second-yaw-deg without --second")
    t0 = time.perf_counter()
    out = unwrap(views, size=a.size, supersample=a.supersample, blob_deg=a.blob_deg)
    save_probe_image(a.out, out, "latlong")      # EXR: envmap = latlong, ibl_layout
    _log_err(f"wrote {a.out}: lat-long {out.shape[1]}x{out.shape[0]} from {len(views)} "
             f"view{'s' if len(views) > 1 else ''} ({time.perf_counter() - t0:.1f} s)")
    return 0


def cmd_soak(a):
    from . import soak
    ibl = _ibl_bin(a)
    root = Path(__file__).resolve().parents[2]
    out = Path(a.out)
    runs = []
    if a.frames > 0:
        _log_err(f"soak frames: {a.frames} frames of {a.scene} at {a.size}x{a.size}")
        r = soak.frames(ibl, Path(a.scene), a.frames, a.size, log=_log_err)
        _log_err(f"soak frames: {r.seconds:.0f} s, warm {r.warm_mib:.1f} MiB, growth after "
                 f"warm-up {r.growth_mib:.1f} MiB, slope {r.slope_mib_per_min:+.3f} MiB/min")
        runs.append(r)
    if a.app_minutes > 0:
        _log_err(f"soak app: {a.app_minutes} min of {a.script} under Xvfb")
        r = soak.app(ibl, Path(a.scene), Path(a.script), 60.0 * a.app_minutes, out / "app",
                     log=_log_err)
        _log_err(f"soak app: {r.seconds:.0f} s, warm {r.warm_mib:.1f} MiB, growth after "
                 f"warm-up {r.growth_mib:.1f} MiB, slope {r.slope_mib_per_min:+.3f} MiB/min")
        runs.append(r)
    if not runs:
        raise ToolError("nothing to run: --frames 0 and --app-minutes 0")
    path = soak.write(runs, out, {"scene": a.scene, "frames": a.frames, "size": a.size,
                                  "app_minutes": a.app_minutes, "script": a.script,
                                  "ibl": str(ibl.relative_to(root) if ibl.is_relative_to(root)
                                             else ibl)})
    print(f"wrote {path} and {out / 'soak.png'}")
    bad = [r for r in runs if r.growth_mib > a.max_growth_mib]
    for r in bad:
        _log_err(f"soak {r.name}: RSS grew {r.growth_mib:.1f} MiB after warm-up, over "
                 f"--max-growth-mib {a.max_growth_mib}")
    return 1 if bad else 0


def cmd_fuzz(a):
    from . import fuzz
    names = a.parsers.split(",") if a.parsers else list(fuzz.PARSERS)
    return fuzz.main(names, a.cases, a.seed, log=_log_err if a.progress else None)


def build_parser():
    P = argparse.ArgumentParser(
        prog="pytools", description="Tools for the ibl renderer: probe conversion, "
        "prefiltering, references and frame-dump checks. Errors: one line on stderr, exit 2.")
    sub = P.add_subparsers(dest="cmd", metavar="SUBCOMMAND", required=True)
    LAY = ("probe layout (latlong, angular, sphere, cube, exr_cube, vcross, hcross, faces); "
           "guessed from the EXR envmap attribute or the aspect ratio when omitted")

    s = sub.add_parser("info", help="print a probe's layout, size and statistics")
    s.add_argument("probe")
    s.add_argument("--layout", help=LAY)
    s.set_defaults(fn=cmd_info)

    s = sub.add_parser("convert", help="resample a probe to another layout/size "
                       "(solid-angle-aware: area-weighted box filter when shrinking, "
                       "supersampled bilinear when enlarging)")
    s.add_argument("probe", help="input probe (.hdr or .exr)")
    s.add_argument("--to", required=True, help="output layout")
    s.add_argument("--size", type=int, required=True,
                   help="face size N (cube layouts, N x N faces), height (latlong, 2N x N) or "
                        "edge (angular/sphere, N x N)")
    s.add_argument("--layout", help=LAY)
    s.add_argument("--supersample", type=int, default=4,
                   help="k x k samples per output texel when enlarging (default 4)")
    s.add_argument("out", help="output file (.exr or .hdr; 'faces': OUT with {face} or "
                               "OUT_px.ext …)")
    s.set_defaults(fn=cmd_convert)

    s = sub.add_parser("lookup", help="radiance of a probe in one direction (bilinear)")
    s.add_argument("probe")
    s.add_argument("direction", type=float, nargs=3, metavar="XYZ",
                   help="direction x y z (normalised here)")
    s.add_argument("--layout", help=LAY)
    s.add_argument("--filter", choices=("bilinear", "nearest"), default="bilinear")
    s.set_defaults(fn=cmd_lookup)

    s = sub.add_parser("sh", help="SH projection of a probe's radiance (prints sh.json)")
    s.add_argument("probe")
    s.add_argument("--sh-order", type=int, default=2)
    s.add_argument("--layout", help=LAY)
    s.add_argument("--out", help="write the JSON here instead of stdout")
    s.set_defaults(fn=cmd_sh)

    s = sub.add_parser("post", help="apply the post chain of docs/post.md in numpy to an HDR "
                       "frame: stage_*.exr, post.exr, frame.png, post.json")
    s.add_argument("frame", help="HDR frame (EXR or .hdr), e.g. the renderer's frame.exr")
    s.add_argument("--scene", help="scene TOML whose [post] table is used (default: the doc's "
                                   "defaults)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--prev-adapted", type=float, default=None,
                   help="adapted luminance of the previous frame of a sequence (default: none, "
                        "the first frame)")
    s.add_argument("--fps", type=float, default=None,
                   help="frame rate for the adaptation (default: the scene's [animation] fps, "
                        "else 30)")
    s.set_defaults(fn=cmd_post)

    s = sub.add_parser("irradiance-error", help="MSE of E/π per channel of the SH irradiance "
                       "against the brute-force convolution over a lat-long grid "
                       "(markdown table)")
    s.add_argument("probes", nargs="+")
    s.add_argument("--sh-order", type=int, default=2)
    s.add_argument("--window", choices=("none", "hann", "lanczos", "auto"), default="none")
    s.add_argument("--grid", type=int, default=128,
                   help="grid height H (the grid is 2H x H texel centres; default 128)")
    s.add_argument("--layout", help=LAY)
    s.add_argument("--json", help="also write the rows as JSON")
    s.set_defaults(fn=cmd_irradiance_error)

    s = sub.add_parser("prefilter", help="write a static prefiltered probe folder: sh.json, "
                       "irradiance.exr (brute force), specular Phong/GGX mips, manifest.json")
    s.add_argument("probe")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--layout", help=LAY)
    s.add_argument("--sh-order", type=int, default=2, help="SH order (default 2: 9 coefficients)")
    s.add_argument("--window", choices=("none", "hann", "lanczos", "auto"), default="none",
                   help="SH windowing; hann/lanczos use width order+1; auto: the weakest Hann "
                        "window that keeps the SH irradiance non-negative everywhere")
    s.add_argument("--irradiance-size", type=int, default=32,
                   help="face size of the brute-force irradiance cube, 8..64 (default 32)")
    s.add_argument("--spec-size", type=int, default=128, help="face size of specular mip 0")
    s.add_argument("--spec-levels", type=int, default=6, help="number of specular mips")
    s.add_argument("--lod-bias", type=float, default=None,
                   help="source mips added to Colbert & Křivánek's level (default 0, the "
                        "renderer's; they use 1)")
    s.add_argument("--samples", type=int, default=128,
                   help="importance samples per texel at mips 0-1 (x4 per further mip, max 4096)")
    s.add_argument("--base-size", type=int, default=None,
                   help="face size of the radiance cube the specular filters sample "
                        "(default: matched to the probe's resolution, max 512)")
    s.add_argument("--phong", type=_floats, default=None,
                   help="Phong shininess per mip, comma-separated (default 4^(levels-k))")
    s.add_argument("--ggx", type=_floats, default=None,
                   help="GGX roughness per mip, comma-separated (default k/(levels-1))")
    s.set_defaults(fn=cmd_prefilter)

    s = sub.add_parser("reference", help="reference image of a renderer TOML scene "
                       "(brute force or Mitsuba 3)")
    s.add_argument("scene")
    s.add_argument("--out", required=True, help="output EXR (R, G, B, mask)")
    s.add_argument("--method", choices=("bruteforce", "mitsuba"), default="bruteforce")
    s.add_argument("--aa", type=int, default=1,
                   help="bruteforce: aa x aa stratified samples per pixel (default 1: centre)")
    s.add_argument("--irradiance", default="auto",
                   help="bruteforce: 'exact' (brute-force E for every distinct pixel normal), "
                        "'cube:N' (bilinear in an N² brute-force irradiance cube) or 'auto' "
                        "(exact up to 40000 distinct normals, else cube:64; default)")
    s.add_argument("--spp", type=int, default=64, help="mitsuba: samples per pixel")
    s.add_argument("--max-depth", type=int, default=8,
                   help="mitsuba: path depth (default 8; 2 = direct lighting only, closest to "
                        "the renderer's model; -1 = unlimited)")
    s.add_argument("--variant", default=None,
                   help="mitsuba variant (default: llvm_ad_rgb if it works here, else "
                        "scalar_rgb)")
    s.add_argument("--passes", type=int, default=None, help="mitsuba: passes (progress bar)")
    s.add_argument("--no-progress", action="store_true")
    s.set_defaults(fn=cmd_reference)

    s = sub.add_parser("check", help="compare a frame dump with a reference over the object "
                       "pixels; exit 1 when over a threshold")
    s.add_argument("dump", help="renderer frame (EXR)")
    s.add_argument("ref", help="reference (EXR)")
    s.add_argument("--mask", default="auto",
                   help="auto (the reference's mask channel, else --scene background "
                        "difference), none, or a file (exr/png/npy/json)")
    s.add_argument("--erode", type=int, default=2, help="erode the mask by this many pixels")
    s.add_argument("--scene", help="scene TOML for the auto mask when the reference has no "
                                   "mask channel")
    s.add_argument("--json", help="metrics JSON (default DUMP.check.json)")
    s.add_argument("--png", help="false-colour error PNG (default DUMP.error.png)")
    s.add_argument("--exposure", type=float, default=None,
                   help="tone-mapping exposure for FLIP (default: object median -> 0.18)")
    for k, h in (("rel-mean", "mean relative error"), ("rmse", "RMSE"),
                 ("rel-mse", "relative MSE"), ("smape", "sMAPE"), ("flip", "mean FLIP"),
                 ("rel-max", "max relative error")):
        s.add_argument(f"--max-{k}", type=float, default=None, help=f"threshold on the {h}")
    s.set_defaults(fn=cmd_check)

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

    s = sub.add_parser("experiment-stability", help="where methods fail (docs/stability.md): each "
                       "section puts a technique where it breaks and charts it with and without "
                       "the renderer's mitigation (SECTION.json, SECTION.png)")
    s.add_argument("--out", required=True, help="output folder")
    s.add_argument("--sections", default="sun", help="comma-separated: sun, layouts, shading")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN or target/debug/ibl)")
    s.set_defaults(fn=cmd_experiment_stability)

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

    s = sub.add_parser("glossy-accuracy", help="glossy spheres (reflection_shininess) under the "
                       "held-out probes and a 1e5 sun against a brute-force convolution over every "
                       "probe texel: median / p90 / p99 relative luminance error")
    s.add_argument("--work", default="out/glossy-accuracy")
    s.add_argument("--shininess", default="4,8,64,1024", help="comma-separated n values")
    s.add_argument("--size", type=int, default=128, help="image edge in pixels")
    s.add_argument("--json", help="also write the rows here")
    s.add_argument("--ibl", default=None)
    s.set_defaults(fn=cmd_glossy_accuracy)

    s = sub.add_parser("soak", help="the renderer's memory over a long run (docs/reliability.md): "
                       "N frames through ibl bench --read-back, then the desktop app under Xvfb "
                       "driven by a repeating script; soak.json and soak.png in --out; exit 1 when "
                       "RSS grows past --max-growth-mib after the warm-up")
    s.add_argument("--scene", default="assets/dynamic.toml")
    s.add_argument("--frames", type=int, default=10000, help="frames of the bench run (0: none)")
    s.add_argument("--size", type=int, default=64, help="frame width and height (64)")
    s.add_argument("--app-minutes", type=float, default=10.0, help="minutes of the app (0: none)")
    s.add_argument("--script", default="assets/scripts/tour.toml")
    s.add_argument("--max-growth-mib", type=float, default=16.0)
    s.add_argument("--out", default="out/soak")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN, else the newer build)")
    s.set_defaults(fn=cmd_soak)

    s = sub.add_parser("fuzz", help="a seeded mutation fuzzer over pytools' own readers (exr, "
                       "hdr, sh_json, glb, scene; docs/reliability.md): exit 1 on any failure")
    s.add_argument("--parsers", default=None, help="comma-separated subset (default: all)")
    s.add_argument("--cases", type=int, default=300, help="cases per parser (300, the CI run)")
    s.add_argument("--seed", type=int, default=1, help="run seed (1)")
    s.add_argument("--progress", action="store_true", help="a line every tenth of the run")
    s.set_defaults(fn=cmd_fuzz)

    s = sub.add_parser("frontier", help="speed against accuracy: every scene of a suite at every "
                       "point of a settings grid, timed by ibl bench and compared with cached "
                       "Mitsuba 3 references (frontier.json, frontier.png)")
    s.add_argument("--suite", required=True, help="suite folder holding suite.toml (e.g. "
                   "assets/frontier), or the file")
    s.add_argument("--out", required=True, help="output folder (references cached in OUT/refs)")
    s.add_argument("--quick", action="store_true", help="the suite's [quick] subset (fit scenes, "
                   "a few points) at 32 spp and 5 frames")
    s.add_argument("--ibl", help="renderer binary (default $IBL_BIN, else the newer of "
                   "target/release/ibl and target/debug/ibl)")
    s.add_argument("--spp", type=int, default=None, help="Mitsuba samples per pixel "
                   "(default 256; --quick 32)")
    s.add_argument("--frames", type=int, default=None, help="ibl bench frames per point "
                   "(default 20; --quick 5)")
    s.add_argument("--scenes", default=None, help="comma-separated subset of the suite's scenes")
    s.add_argument("--max-depth", type=int, default=8, help="Mitsuba path depth (8)")
    s.add_argument("--variant", default=None, help="Mitsuba variant (default: llvm_ad_rgb if it "
                   "works here, else scalar_rgb)")
    s.set_defaults(fn=cmd_frontier)

    s = sub.add_parser("frontier-fit", help="fit the models of [render] quality = \"auto\" to a "
                       "frontier.json (its fit scenes) and write assets/frontier/model.json")
    s.add_argument("frontier", help="frontier.json of `pytools frontier`")
    s.add_argument("--out", help="model file to write (e.g. assets/frontier/model.json)")
    s.add_argument("--source", help="text for the model's fitted_from")
    s.add_argument("--rebench", type=int, default=0, metavar="ROUNDS", help="time the held-out "
                   "auto points again: ROUNDS interleaved rounds of ibl bench --frames 40")
    s.add_argument("--heldout-out", help="write the held-out check (JSON) here")
    s.add_argument("--ibl", help="renderer binary for --rebench (default $IBL_BIN or "
                   "target/debug/ibl)")
    s.set_defaults(fn=cmd_frontier_fit)

    s = sub.add_parser("assemble", help="bracketed LDR exposures -> HDR radiance map: response "
                       "recovery (Debevec & Malik, Robertson) and a noise-weighted merge "
                       "(docs/acquisition.md)")
    s.add_argument("images", nargs="*", metavar="IMG", help="8-bit exposures (PNG, JPEG, TIFF)")
    s.add_argument("--times", nargs="+", type=_exposure_time, metavar="T",
                   help="exposure time of each image in seconds (0.004 or 1/250)")
    s.add_argument("--list", help="shooting list instead of IMG/--times: 'FILE 1/SHUTTER "
                   "[F-STOP [GAIN_DB [ND]]]' per line, # comments (HDRShop's "
                   "*.hdr_image_list.txt); files relative to the list")
    s.add_argument("--out", required=True, help="output radiance map (.exr float, or .hdr)")
    s.add_argument("--response", choices=("robertson", "debevec"), default="robertson",
                   help="response recovery: debevec (Debevec & Malik on chosen sample "
                        "pixels) or robertson (that, refined by Robertson's alternation over "
                        "many pixels; default)")
    s.add_argument("--samples", type=int, default=256,
                   help="Debevec & Malik sample pixels per channel (default 256)")
    s.add_argument("--smoothness", type=float, default=160.0,
                   help="Debevec & Malik's lambda (default 160)")
    s.add_argument("--weighting", choices=("noise", "hat"), default="noise",
                   help="merge weights: noise (t^2 / measured variance per code, clipped codes "
                        "excluded; default) or hat (the paper's hat weight, in ln E)")
    s.add_argument("--mask-color", type=_rgb8, metavar="R,G,B",
                   help="ignore pixels of exactly this colour in each frame (the memorial "
                        "scans' borders: 0,0,255)")
    s.add_argument("--align", action="store_true",
                   help="align frames to the middle exposure first (integer shifts, median "
                        "threshold bitmaps)")
    s.add_argument("--max-shift", type=int, default=32, help="--align: largest shift in pixels")
    s.add_argument("--response-out", metavar="JSON", help="write the recovered curves g(z)")
    s.add_argument("--plot", metavar="PNG", help="draw the recovered curves")
    s.set_defaults(fn=cmd_assemble)

    s = sub.add_parser("unwrap", help="mirror-ball photo(s) -> lat-long probe; a second view "
                       "removes the camera and the singular direction (docs/acquisition.md)")
    s.add_argument("ball", help="HDR photo of the ball (.hdr/.exr): a square crop with the ball "
                                "touching the edges, or any photo with --find-ball")
    s.add_argument("--out", required=True, help="output lat-long (.exr or .hdr)")
    s.add_argument("--size", type=int, default=256, help="lat-long height H (2H x H; "
                   "default 256)")
    s.add_argument("--find-ball", action="store_true",
                   help="locate the ball's circle in the photo (Hough vote on edges)")
    s.add_argument("--second", metavar="BALL2", help="a second photo of the ball")
    s.add_argument("--second-yaw-deg", type=float, default=0.0,
                   help="how far the camera walked around the ball for --second, degrees "
                        "counter-clockwise seen from above (90 is ideal)")
    s.add_argument("--blob-deg", type=float, default=30.0,
                   help="half-angle of the camera/photographer cone at each ball's centre "
                        "that the merge leaves to the other view (default 30)")
    s.add_argument("--distance", type=float, default=None,
                   help="camera distance in ball radii: corrects the perspective (default: "
                        "orthographic, the sphere-map formula)")
    s.add_argument("--sphere-map", action="store_true",
                   help="the input is already a sphere map in the conventions.md orientation "
                        "(not a photo, which is mirrored)")
    s.add_argument("--supersample", type=int, default=2,
                   help="k x k samples per output texel (default 2)")
    s.set_defaults(fn=cmd_unwrap)
    return P


def main(argv=None) -> int:
    P = build_parser()
    a = P.parse_args(argv)
    try:
        return a.fn(a)
    except ToolError as exc:
        line = " ".join(str(exc).split())   # one line, whatever a file's names held
        print(f"pytools {a.cmd}: error: {line}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"pytools {a.cmd}: error: out of memory", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pytools {a.cmd}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an unexpected failure: still one line, unless debugging
        if os.environ.get("PYTOOLS_DEBUG"):
            raise
        where = getattr(exc, "filename", None)
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(f"pytools {a.cmd}: error: {where + ': ' if where else ''}"
              f"{type(exc).__name__}: {msg} (PYTOOLS_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
