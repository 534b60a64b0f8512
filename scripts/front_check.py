"""Is the default on each scene's front? For every scene of a `pytools frontier` run: the
point POINT (default `auto@20%`, the shipped default) against every other point in the
budget's measure (the larger of the objects' median and the edge term, src/quality.rs
`Model::error`) and frame time: the points that are as accurate and faster, with their
settings, so that a domination by the same work (timing noise) can be told from one by other
settings (docs/frontier.md, "The default").

    .venv/bin/python scripts/front_check.py OUT/frontier.json [POINT]"""
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pytools"))
from pytools.frontier.chart import MEASURES  # noqa: E402

KNOBS = ("msaa", "supersample", "reflection_taps", "resolution_scale", "exact_spheres", "cube_step",
         "capture_step")


def main(argv):
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    res = json.loads(Path(argv[0]).read_text())
    name = argv[1] if len(argv) > 1 else "auto@20%"
    seen = MEASURES["seen"][0]
    pts = [p for p in res["points"] if seen(p) is not None and p.get("frame_ms")]
    chosen = lambda p: {k: p["quality"]["chosen"][k] for k in KNOBS}   # noqa: E731
    for sc in dict.fromkeys(p["scene"] for p in pts):
        mine = [p for p in pts if p["scene"] == sc]
        d = next((p for p in mine if p["point"] == name), None)
        if d is None:
            print(f"{sc}: no {name} point")
            continue
        dom = sorted((p for p in mine if p is not d and seen(p) <= seen(d) and p["frame_ms"] < d["frame_ms"]),
                     key=lambda p: p["frame_ms"])
        print(f"{sc}: {name} {100 * seen(d):.1f} % at {d['frame_ms']:.1f} ms; "
              + ("on the front" if not dom else f"{len(dom)} point(s) as accurate and faster:"))
        for p in dom:
            same = "the same settings" if chosen(p) == chosen(d) else ", ".join(
                f"{k} {chosen(p)[k]}" for k in KNOBS if chosen(p)[k] != chosen(d)[k])
            print(f"    {p['point']}: {100 * seen(p):.1f} % at {p['frame_ms']:.1f} ms ({same}"
                  f"{'' if same == 'the same settings' else ' differ'}; it sets {', '.join(p.get('applied') or {}) or 'nothing'})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
