"""DamagedHelmet at 1280x720 under the St Fagans probe: `ibl bench` at the defaults and at
`quality = "manual"` (4x MSAA) against Filament at 4x MSAA (scripts/peer_filly.py), alternating
round by round so that a slow spell of the machine hits all three (docs/benchmarks.md, "Against
Filament"). The model is not shipped (its Khronos README says it may derive from a CC BY-NC
work): pass the DamagedHelmet.glb of the Khronos glTF sample models, which replaces the scene's
own path. Needs .venv-filly and a built ibl.

    python3 scripts/peer_helmet.py MODEL.glb ROUNDS OUT.json [--ibl target/debug/ibl] [--frames 12]

Prints one line a round (the three medians and the ratios) and writes every round's medians,
passes included, to OUT.json.
"""
import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENE = "docs/images/damaged_helmet.toml"
PROBE = "assets/probes/st_fagans_interior_1k.hdr"


def ibl(binary, model, frames, extra, out):
    subprocess.run([binary, "bench", SCENE, "--set", f"objects[0].path={json.dumps(str(model))}", "--frames", str(frames), "--width", "1280", "--height", "720",
                    "--json", out] + extra, check=True, capture_output=True, cwd=ROOT)
    d = json.loads(Path(out).read_text())
    return {"frame_ms_median": d["frame_ms_median"], "cpu_ms_median": d["cpu_ms"]["median"],
            "passes": {k: v["median"] for k, v in d["passes"].items()}}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path, help="DamagedHelmet.glb")
    p.add_argument("rounds", type=int)
    p.add_argument("out", type=Path)
    p.add_argument("--ibl", default="target/debug/ibl")
    p.add_argument("--frames", type=int, default=12)
    a = p.parse_args()
    model = a.model.resolve()
    if not model.is_file():
        sys.exit(f"peer_helmet: {a.model}: no such file")
    rounds = []
    with tempfile.TemporaryDirectory() as tmp:
        js = f"{tmp}/bench.json"
        for r in range(a.rounds):
            row = {"ibl_default": ibl(a.ibl, model, a.frames, [], js),
                   "ibl_manual_msaa4": ibl(a.ibl, model, a.frames, ["--set", "render.quality=manual"], js)}
            out = subprocess.run([str(ROOT / ".venv-filly/bin/python"), "scripts/peer_filly.py", str(model), PROBE,
                                  "--frames", str(a.frames)], capture_output=True, text=True, check=True, cwd=ROOT)
            row["filament"] = json.loads(out.stdout.strip().splitlines()[-1])
            f = row["filament"]["frame_ms_median"]
            row["default_over_filament"] = row["ibl_default"]["frame_ms_median"] / f
            row["manual_over_filament"] = row["ibl_manual_msaa4"]["frame_ms_median"] / f
            print(f"round {r + 1}/{a.rounds}: defaults {row['ibl_default']['frame_ms_median']:.1f} ms, "
                  f"manual {row['ibl_manual_msaa4']['frame_ms_median']:.1f} ms, Filament {f:.1f} ms; "
                  f"defaults/Filament {row['default_over_filament']:.3f}", flush=True)
            rounds.append(row)
    summary = {k: statistics.median(r[k] for r in rounds) for k in ("default_over_filament", "manual_over_filament")}
    print("median", {k: round(v, 3) for k, v in summary.items()})
    a.out.write_text(json.dumps({
        "command": f"python3 scripts/peer_helmet.py DamagedHelmet.glb {a.rounds} {a.out} --frames {a.frames}",
        "median": summary, "rounds": rounds}, indent=1))


if __name__ == "__main__":
    main()
