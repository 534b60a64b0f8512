"""Frame time of the shipped default (`quality = "auto"` at the default budget) against the
manual defaults, scene by scene, interleaved so a slow spell of the machine hits both alike.

    .venv/bin/python scripts/default_vs_manual.py OUT/frontier ROUNDS JSON_OUT [IBL]

OUT/frontier is a `pytools frontier` run with the `defaults` and `auto@20%` points (its scenes/
folder holds the scene files it rendered). Each round runs `ibl bench --frames 20` on every
scene's two files in turn; the result is the median of the rounds' medians (docs/frontier.md,
"The default")."""
import json
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pytools"))
from pytools import ibl_cli  # noqa: E402

POINTS = ("defaults", "auto_20")


def main(argv):
    if len(argv) < 3:
        print(__doc__, file=sys.stderr)
        return 2
    root, rounds, out = Path(argv[0]) / "scenes", int(argv[1]), Path(argv[2])
    ibl = ibl_cli.find(argv[3] if len(argv) > 3 else None)
    scenes = sorted(p.name for p in root.iterdir() if all((p / f"{n}.toml").exists() for n in POINTS))
    if not scenes:
        print(f"{root}: no scene with {' and '.join(POINTS)} points", file=sys.stderr)
        return 2
    raw = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for sc in scenes:
                for name in POINTS:
                    b = ibl_cli.bench(ibl, root / sc / f"{name}.toml", 20, Path(tmp) / "b.json", timeout=600)
                    raw.setdefault(sc, {}).setdefault(name, []).append(b["frame_ms_median"])
                print(f"round {r + 1}/{rounds} {sc}: " + ", ".join(f"{k} {v[-1]:.1f} ms" for k, v in raw[sc].items()),
                      flush=True)
    med = {sc: {k: statistics.median(v) for k, v in d.items()} for sc, d in raw.items()}
    out.write_text(json.dumps({"rounds": rounds, "frames": 20, "ibl": str(ibl), "raw_ms": raw, "median_ms": med},
                              indent=1) + "\n")
    for sc, d in med.items():
        print(f"{sc}: manual {d['defaults']:.1f} ms, default (auto) {d['auto_20']:.1f} ms, "
              f"ratio {d['auto_20'] / d['defaults']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
