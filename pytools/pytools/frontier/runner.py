"""Running a suite: plan which points apply to which scene, render and time each point with
the renderer (`ibl render` and `ibl bench`, in process through the `ibl` module where it is
built: pytools/pytools/ibl_cli.py), compare it with the scene's cached Mitsuba 3
reference, and write OUT/frontier.json and OUT/frontier.png; the `frontier` subcommand."""
from __future__ import annotations

import json
import os
import re
import time
import tomllib
from pathlib import Path

import numpy as np

from .. import cli, ibl_cli
from ..errors import ToolError
from ..experiments import cached_reference_objects
from .chart import plot, table
from .measure import pareto, point_errors, reference_noise
from .scenes import (absolute_paths, apply_sets, object_kinds, reference_data, scene_files,
                     toml_text)
from .suite import MANUAL, load_suite, select

QUICK_SPP, QUICK_FRAMES = 32, 5
DEFAULT_SPP, DEFAULT_FRAMES = 256, 20

METRIC = ("relative luminance error |L - L_ref| / max(L_ref, 1e-3) per pixel, L = 0.2126 R + "
          "0.7152 G + 0.0722 B of the renderer's linear frame.exr (before post) and of the "
          "Mitsuba 3 reference; median (the headline, 'error' in the chart), mean and p90")
MASKS = {
    "objects": "pixels where any of the 4x4 stratified sub-pixel rays of the reference's "
               "coverage (experiments.coverage, reference.cast) hits an object: coverage > 0, "
               "so silhouette pixels count; every object, ground planes included",
    "per_object": "per [[objects]] entry (by name, else objects[K]): its own coverage > 0",
    "background": "coverage == 0: no sub-pixel ray hits an object",
    "edges": "silhouette pixels: the coverage of any object, or of all together, strictly "
             "between 0 and 1 (measure.edge_mask); the median there is the edge term",
}
FLIP_NOTE = ("mean LDR-FLIP (flip_evaluator) of the renderer's frame.png (post-chain output) "
             "against the reference through pytools.post.run_chain with the point's [post] "
             "settings: flip_mean over the whole frame, flip_objects over the objects mask")
TIME_NOTE = ("ibl bench SCENE --frames N: median wall-clock frame time (submit to GPU idle) "
             "and per-pass medians (GPU timestamps where the adapter has them)")


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_") or "point"


def _ibl_info(ibl: Path) -> dict:
    st = ibl.stat()
    return {"path": str(ibl), "modified": time.strftime("%Y-%m-%dT%H:%M:%S",
                                                        time.localtime(st.st_mtime))}


def _auto_rejected(msg: str) -> bool:
    m = msg.lower()
    return "quality" in m or "error_budget" in m


def run(suite_path, out, ibl: Path, quick: bool = False, spp: int | None = None,
        frames: int | None = None, scenes=None, max_depth: int = 8, variant: str | None = None,
        log=print, point_names=None) -> dict:
    """Measure the suite; write out/frontier.json and out/frontier.png; return the result."""
    from ..post import run_chain, scene_post_table
    from ..reference import choose_variant
    t_all = time.perf_counter()
    suite = load_suite(suite_path)
    out = Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    spp = spp or (QUICK_SPP if quick else DEFAULT_SPP)
    frames = frames or (QUICK_FRAMES if quick else DEFAULT_FRAMES)
    if spp < 1 or frames < 1:
        raise ToolError(f"--spp and --frames must be positive (got {spp}, {frames})")
    chosen, points = select(suite, quick, scenes)
    if point_names:
        names = [p.name for p in suite.points]
        for n in point_names:
            if n not in names:
                raise ToolError(f"{suite.path}: --points: no point named {n!r} ({', '.join(names)})")
        points = [p for p in points if p.name in point_names]
    var = choose_variant(variant)
    absent = []
    for sc in list(chosen):
        miss = sc.missing_files()
        if miss and sc.optional:
            chosen.remove(sc)
            absent.append({"scene": sc.name, "point": "*",
                           "reason": f"optional scene: {', '.join(miss)} not found"})
            if log:
                log(f"skipping {sc.name}: {', '.join(miss)} not found (an optional scene)")
        elif miss:
            raise ToolError(f"{sc.path}: {', '.join(miss)} not found")

    # plan: which points apply to which scene (a point whose keys all select nothing is
    # the defaults again: skipped)
    plan, skipped, warnings = [], absent, []
    info = {}
    for sc in chosen:
        data = tomllib.loads(sc.path.read_text())
        kinds = object_kinds(sc.path)
        info[sc.name] = (data, kinds)
        for p in points:
            if p.kind in ("defaults", "auto"):
                plan.append((sc, p))
                continue
            dummy = {"probe": {"cube_size": 64}, "captures": [{"object": k, "resolution": 64}
                                                              for k in range(len(kinds))]}
            _, applied, _ = apply_sets(data, p.sets, kinds, dummy)
            if set(applied) - set(MANUAL):
                plan.append((sc, p))
            else:
                skipped.append({"scene": sc.name, "point": p.name,
                                "reason": "no object of the scene is a target of its keys"})
    n_total = len(plan)
    res = {"suite": str(suite.path), "suite_name": suite.name, "ibl": _ibl_info(ibl),
           "adapter": None, "spp": spp, "max_depth": max_depth, "mitsuba_variant": var,
           "frames": frames, "quick": quick, "metric": METRIC, "masks": MASKS,
           "flip": FLIP_NOTE, "time": TIME_NOTE, "budgets": suite.budgets,
           "not_yet_in_renderer": suite.not_yet, "seconds": None, "skipped": skipped,
           "warnings": warnings, "references": {}, "auto": [], "points": [],
           # other work on the machine skews the times: the load averages say whether there was
           "machine": {"cpus": os.cpu_count(), "loadavg_start": list(os.getloadavg()),
                       "loadavg_end": None}}
    auto_ok = True
    k = 0
    for sc in chosen:
        data, kinds = info[sc.name]
        names = [o["name"] for o in kinds]
        base = absolute_paths(data, sc.path.parent)
        probe, files = scene_files(base)
        sdir = out / "scenes" / sc.name
        sdir.mkdir(parents=True, exist_ok=True)
        if log:
            log(f"{sc.name} ({sc.role}): {sc.path}")
        ref_text = toml_text(reference_data(base))
        ref, mask, per, rinfo, noise = cached_reference_objects(
            ref_text, probe, out / "refs", spp, max_depth, var, log=log, files=files)
        ref_path = out / "refs" / f"{rinfo['key']}.exr"
        rnoise = reference_noise(ref, noise, mask, per, names)
        res["references"][sc.name] = {"key": rinfo["key"], "path": str(ref_path),
                                      "seconds": rinfo["seconds"],
                                      "cached": rinfo["cached"], "noise": rnoise}
        ref_cached = rinfo["cached"]
        ref_pngs = {}
        defaults_frame = None
        for sc2, p in plan:
            if sc2 is not sc:
                continue
            k += 1
            if p.kind == "auto" and not auto_ok:
                skipped.append({"scene": sc.name, "point": p.name,
                                "reason": "the renderer rejects render.quality"})
                continue
            d, applied, unused = apply_sets(base, p.sets, kinds, defaults_frame)
            slug = _slug(p.name)
            spath = sdir / f"{slug}.toml"
            spath.write_text(toml_text(d))
            rdir = out / "runs" / sc.name / slug
            try:
                got = ibl_cli.render_bench(ibl, spath, rdir, frames, timeout=900)
                img, bench = got["hdr"], got["bench"]
            except ToolError as exc:
                if p.kind == "auto" and _auto_rejected(str(exc)):
                    auto_ok = False
                    msg = f"render.quality / error_budget rejected by {ibl}: {exc}"
                    warnings.append(msg)
                    if log:
                        log(f"[{k}/{n_total}] {sc.name} {p.name}: WARNING: skipped ({exc})")
                    skipped.append({"scene": sc.name, "point": p.name,
                                    "reason": "the renderer rejects render.quality"})
                    continue
                raise ToolError(f"{suite.path}: scene {sc.name!r}, point {p.name!r}: {exc}") from None
            frame = got["frame"]
            if p.kind == "defaults":
                defaults_frame = frame
            if res["adapter"] is None:
                res["adapter"] = bench.get("adapter", frame.get("adapter"))
                res["ibl"]["version"] = frame.get("ibl_version")
            post_table, _ = scene_post_table(spath)
            pkey = json.dumps(post_table, sort_keys=True)
            if pkey not in ref_pngs:
                ref_pngs[pkey] = run_chain(ref, post_table)["png"].astype(np.float32) / 255.0
            errors = point_errors(img, ref, mask, per, names, got["display"], ref_pngs[pkey])
            rec = {"scene": sc.name, "role": sc.role, "point": p.name, "kind": p.kind,
                   "budget": p.budget, "sets": p.sets, "applied": applied,
                   "not_applied": unused, "scene_file": str(spath), "run": str(rdir),
                   **_measured(frame, bench), "errors": errors,
                   "reference": {"key": rinfo["key"], "spp": spp, "path": str(ref_path),
                                 "seconds": rinfo["seconds"], "cached": ref_cached,
                                 "noise_median_rel": (rnoise or {}).get("objects"),
                                 "noise_edges_median_rel": (rnoise or {}).get("edges")},
                   "pareto": False}
            if "quality" in frame:
                rec["quality"] = frame["quality"]
            ref_cached = True
            res["points"].append(rec)
            if log:
                med = errors["objects"]["median_rel"]
                edge = errors["edges"]["median_rel"]
                log(f"[{k}/{n_total}] {sc.name} {p.name}: {rec['frame_ms']:.1f} ms, "
                    f"{'–' if med is None else f'{100 * med:.2f} %'}, edges "
                    f"{'–' if edge is None else f'{100 * edge:.1f} %'}")
        _finish(res, out, t_all, plot_it=False)
    _finish(res, out, t_all, plot_it=True)
    return res


def _measured(frame: dict, bench: dict) -> dict:
    """A point's effective settings (frame.json) and times (bench JSON)."""
    return {
        "settings": {"settings": frame.get("settings", {}),
                     "antialiasing": frame.get("antialiasing"),
                     "probe.cube_size": (frame.get("probe") or {}).get("cube_size"),
                     "captures": frame.get("captures", [])},
        "frame_ms": bench.get("frame_ms_median"),
        "frame_ms_p10_p90": [(bench.get("frame_ms") or {}).get("p10"),
                             (bench.get("frame_ms") or {}).get("p90")],
        "timing_source": bench.get("timing_source"),
        "passes": {n: v.get("median") for n, v in (bench.get("passes") or {}).items()},
        "bench": {k: v for k, v in bench.items()
                  if k not in ("scene", "adapter", "passes", "frame_ms", "frame_ms_median")},
    }


def auto_summary(points: list) -> list:
    """Per auto point: its error against its budget and its time against the defaults."""
    dflt = {p["scene"]: p for p in points if p["kind"] == "defaults"}
    out = []
    for p in points:
        if p["kind"] != "auto":
            continue
        e = p["errors"]["objects"]["median_rel"]
        d = dflt.get(p["scene"])
        out.append({"scene": p["scene"], "role": p["role"], "point": p["point"],
                    "budget": p["budget"], "median_rel": e,
                    "within_budget": None if e is None else bool(e <= p["budget"]),
                    "frame_ms": p["frame_ms"],
                    "defaults_frame_ms": d["frame_ms"] if d else None,
                    "defaults_median_rel": d["errors"]["objects"]["median_rel"] if d else None})
    return out


def _finish(res: dict, out: Path, t0: float, plot_it: bool) -> None:
    for p, f in zip(res["points"], pareto(res["points"])):
        p["pareto"] = f
    res["auto"] = auto_summary(res["points"])
    res["seconds"] = round(time.perf_counter() - t0, 1)
    res["machine"]["loadavg_end"] = list(os.getloadavg())
    tmp = out / "frontier.json.tmp"
    tmp.write_text(json.dumps(res, indent=1))
    os.replace(tmp, out / "frontier.json")
    if plot_it:
        plot(res, out / "frontier.png")
        plot(res, out / "frontier_edges.png", measure="edges")
        plot(res, out / "frontier_seen.png", measure="seen")


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_frontier(a):
    scenes = [s.strip() for s in a.scenes.split(",") if s.strip()] if a.scenes else None
    res = run(Path(a.suite), Path(a.out), ibl_cli.find(a.ibl), quick=a.quick, spp=a.spp,
              frames=a.frames, scenes=scenes, max_depth=a.max_depth, variant=a.variant, log=cli.log,
              point_names=[x.strip() for x in a.points.split(",") if x.strip()] if a.points else None)
    print(table(res))
    for w in res["warnings"]:
        print(f"warning: {w}")
    print(f"wrote {Path(a.out) / 'frontier.json'} and frontier.png ({len(res['points'])} points, "
          f"{len(res['skipped'])} skipped, {res['seconds']:.0f} s)")
    return 0


def add_arguments(sub):
    """The frontier subcommand of `python -m pytools`."""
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
    s.add_argument("--points", default=None, help="comma-separated subset of the grid's points "
                   "(e.g. 'defaults,auto@1%%,auto@5%%': the auto points again after a refit)")
    s.add_argument("--max-depth", type=int, default=8, help="Mitsuba path depth (8)")
    s.add_argument("--variant", default=None, help="Mitsuba variant (default: llvm_ad_rgb if it "
                   "works here, else scalar_rgb)")
    s.set_defaults(fn=cmd_frontier)
