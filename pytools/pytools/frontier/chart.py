"""The charts (frontier.png: time against the objects' median error per scene, the Pareto
front, the defaults and the auto points; frontier_edges.png: the same against the edge term,
the median over silhouette pixels; frontier_seen.png: against the larger of the two, the
measure the budgets are stated in, with the budgets) and the markdown table the command
prints."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np


# measure -> (the point's error, the reference's noise in it, the y axis's label)
MEASURES = {
    "objects": (lambda p: p["errors"]["objects"]["median_rel"],
                lambda p: p["reference"].get("noise_median_rel"), "objects' median relative error"),
    "edges": (lambda p: (p["errors"].get("edges") or {}).get("median_rel"),
              lambda p: p["reference"].get("noise_edges_median_rel"),
              "silhouette pixels' median relative error"),
    # the measure the budget is stated in (src/quality.rs `Model::error`)
    "seen": (lambda p: _seen(p["errors"]["objects"]["median_rel"], (p["errors"].get("edges") or {}).get("median_rel")),
             lambda p: _seen(p["reference"].get("noise_median_rel"), p["reference"].get("noise_edges_median_rel")),
             "max(objects' median, silhouettes' median)"),
}
TITLES = {"objects": "", "edges": "Edges: ", "seen": "The budget's measure: "}


def _seen(objects, edges):
    """The larger of the two medians (None where either is unmeasured)."""
    return None if objects is None or edges is None else max(objects, edges)


def _log_ticks(ax, fmt_x, fmt_y) -> None:
    """Labelled ticks at 1, 2, 3, 5 x 10^k on both log axes (a frontier spans less than a
    decade of time, where the default locator labels one tick)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter
    for axis, fmt in ((ax.xaxis, fmt_x), (ax.yaxis, fmt_y)):
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 3.0, 5.0)))
        axis.set_major_formatter(FuncFormatter(lambda v, _p, f=fmt: f(v)))
        axis.set_minor_locator(LogLocator(base=10, subs=tuple(range(1, 10))))
        axis.set_minor_formatter(NullFormatter())


def plot(res: dict, path: Path, measure: str = "objects") -> None:
    """Time (x, ms, log) against the `measure`'s error (y, log; MEASURES), one panel per
    scene: every point, the Pareto front as a step line with its points named, the defaults
    as a star, the auto points as diamonds named by budget, each budget a dotted line on the
    chart of the measure it is stated in ("seen": the larger of the two medians)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    from ..check import save_figure
    from .measure import pareto
    _err, _noise, ylabel = MEASURES[measure]
    on_front = {id(p): f for p, f in zip(res["points"], pareto(res["points"], err=_err))}
    scenes = list(dict.fromkeys(p["scene"] for p in res["points"])) or ["(no points)"]
    ncol = min(3, len(scenes))
    nrow = math.ceil(len(scenes) / ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.6 * ncol, 4.4 * nrow + 0.9), squeeze=False)
    for ax in axes.flat[len(scenes):]:
        ax.axis("off")
    budgets = res.get("budgets", []) if measure == "seen" else []
    for ax, sc in zip(axes.flat, scenes):
        pts = [p for p in res["points"] if p["scene"] == sc and _err(p) and p["frame_ms"]]
        ax.set_title(f"{sc} ({pts[0]['role']})" if pts else sc, fontsize=10)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("frame time (ms, ibl bench median)", fontsize=8)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, which="major", alpha=0.3)
        ax.grid(True, which="minor", alpha=0.1)
        ax.tick_params(labelsize=7)
        if not pts:
            continue
        x = np.array([p["frame_ms"] for p in pts])
        y = np.array([_err(p) for p in pts])
        ax.scatter(x, y, s=16, c="0.6", zorder=2)
        front = sorted((p for p in pts if on_front[id(p)]), key=lambda p: p["frame_ms"])
        fx, fy = [p["frame_ms"] for p in front], [_err(p) for p in front]
        if front:
            ax.plot(fx + [x.max() * 1.2], fy + [fy[-1]], drawstyle="steps-post", c="tab:blue",
                    lw=1.3, zorder=3)
            ax.scatter(fx, fy, s=26, c="tab:blue", zorder=4)
        for i, p in enumerate(q for q in front if q["kind"] not in ("defaults", "auto")):
            ax.annotate(p["point"], (p["frame_ms"], _err(p)), xytext=(4, 4 if i % 2 else -9),
                        textcoords="offset points", fontsize=6.5, color="tab:blue")
        for p in pts:
            if p["kind"] == "defaults":
                ax.scatter([p["frame_ms"]], [_err(p)], marker="*", s=170, c="gold",
                           edgecolors="k", linewidths=0.6, zorder=5)
                ax.annotate("defaults", (p["frame_ms"], _err(p)), xytext=(6, 5),
                            textcoords="offset points", fontsize=6.5)
        # auto points: budgets that landed (nearly) on the same point share one label
        groups = []
        for p in (q for q in pts if q["kind"] == "auto"):
            ax.scatter([p["frame_ms"]], [_err(p)], marker="D", s=46, c="tab:red",
                       edgecolors="k", linewidths=0.5, zorder=6)
            g = next((g for g in groups if abs(math.log(g[0] / p["frame_ms"])) < 0.1
                      and abs(math.log(g[1] / _err(p))) < 0.1), None)
            if g is None:
                groups.append(g := [p["frame_ms"], _err(p), []])
            g[2].append(f"{100 * p['budget']:g} %")
        for i, (x0, y0, labels) in enumerate(groups):
            ax.annotate("auto @ " + ", ".join(labels), (x0, y0), xytext=(6, -12 if i % 2 == 0
                                                                         else 6),
                        textcoords="offset points", fontsize=7, color="tab:red")
        nz = _noise(pts[0])
        if nz:
            ax.axhspan(nz / 1e3, nz, color="0.85", alpha=0.5, zorder=0, lw=0)
            ax.annotate("reference noise", (0.01, nz), xycoords=("axes fraction", "data"),
                        xytext=(0, -9), textcoords="offset points", fontsize=6.5, color="0.4")
        for b in budgets:
            ax.axhline(b, ls=":", c="tab:red", lw=0.9, zorder=1)
            ax.annotate(f"budget {100 * b:g} %", (0.99, b), xycoords=("axes fraction", "data"),
                        xytext=(0, 2), textcoords="offset points", fontsize=6.5,
                        color="tab:red", ha="right")
        lo = min([y.min()] + budgets + ([nz] if nz else [])) / 1.4
        hi = max([y.max()] + budgets) * 1.4
        ax.set_ylim(lo, hi)
        ax.set_xlim(x.min() / 1.25, x.max() * 1.3)
        _log_ticks(ax, lambda v: f"{v:.3g}", lambda v: f"{100 * v:.3g} %")
    handles = [Line2D([], [], ls="", marker="o", c="0.6", label="grid point"),
               Line2D([], [], c="tab:blue", marker="o", label="Pareto front (named)"),
               Line2D([], [], ls="", marker="*", ms=12, mfc="gold", mec="k", label="defaults"),
               Line2D([], [], ls="", marker="D", mfc="tab:red", mec="k",
                      label='render.quality = "auto" (error_budget)'),
               Line2D([], [], ls=":", c="tab:red", label="error budget"),
               Line2D([], [], lw=6, c="0.85", label="below the reference's own noise")]
    ad = (res.get("adapter") or {}).get("name", "?")
    fig.suptitle(TITLES[measure] + f"Speed against accuracy: suite {res.get('suite_name', '')!r} on {ad}; "
                 f"Mitsuba 3 reference {res.get('spp')} spp; ibl bench {res.get('frames')} "
                 "frames", fontsize=10, y=0.995)
    fig.legend(handles=handles, loc="upper center", ncol=6, fontsize=7.5, frameon=False,
               bbox_to_anchor=(0.5, 1 - 0.3 / fig.get_figheight()))
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.75 / fig.get_figheight()))
    save_figure(fig, path, dpi=110)


def table(res: dict) -> str:
    rows = ["| scene | point | frame ms | objects median | edges median | FLIP | front |",
            "|---|---|---|---|---|---|---|"]
    for p in res["points"]:
        e = p["errors"]["objects"]["median_rel"]
        g = MEASURES["edges"][0](p)
        f = p["errors"]["flip_mean"]
        rows.append(f"| {p['scene']} | {p['point']} | {p['frame_ms']:.1f} | "
                    f"{'–' if e is None else f'{100 * e:.2f} %'} | "
                    f"{'–' if g is None else f'{100 * g:.1f} %'} | "
                    f"{'–' if f is None else f'{f:.4f}'} | {'●' if p['pareto'] else ''} |")
    return "\n".join(rows)
