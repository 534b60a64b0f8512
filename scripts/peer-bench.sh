#!/usr/bin/env bash
# Our frame against a peer's, measured in the same run on the same driver (docs/benchmarks.md):
# `ibl bench` on a scene against pygfx drawing the same camera, objects and probe
# (scripts/peer_pygfx.py: static environment map, no post chain, no anti-aliasing).
# Rounds alternate ours and theirs so that drift of the machine hits both; each side's figure
# is the median over rounds of its median frame (wall clock, submit -> GPU idle).
#
#   bash scripts/peer-bench.sh [SCENE] [--width W --height H --frames N --rounds R --json OUT]
#
# Ours is measured twice: as the scene file asks (its [render] and [post] and their defaults:
# on assets/dynamic.toml that is 4x MSAA) and with the peer's anti-aliasing
# (`--set render.msaa=1`). Prints both ratios ours / theirs. Sets up pygfx in .venv-peer
# (pinned versions) and builds ibl when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
scene=assets/dynamic.toml
width=1280 height=720 frames=30 rounds=3 json=""
while [ $# -gt 0 ]; do
  case $1 in
    --width) width=$2; shift 2 ;;
    --height) height=$2; shift 2 ;;
    --frames) frames=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --json) json=$2; shift 2 ;;
    -*) echo "peer-bench: unknown option $1" >&2; exit 2 ;;
    *) scene=$1; shift ;;
  esac
done
[ -f "$scene" ] || { echo "peer-bench: $scene: no such file" >&2; exit 2; }
ibl=${IBL_BIN:-target/debug/ibl}
[ -x "$ibl" ] || bash scripts/setup.sh
if ! .venv-peer/bin/python -c 'import pygfx' >/dev/null 2>&1; then
  echo "peer-bench: installing pygfx into .venv-peer"
  python3 -m venv .venv-peer
  .venv-peer/bin/python -m pip install --quiet "pygfx==0.17.0" "wgpu==0.32.0" "rendercanvas==2.7.2" numpy imageio
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in $(seq 1 "$rounds"); do
  echo "peer-bench: round $r/$rounds" >&2
  "$ibl" bench "$scene" --frames "$frames" --width "$width" --height "$height" --json "$tmp/ours_$r.json" >/dev/null
  "$ibl" bench "$scene" --frames "$frames" --width "$width" --height "$height" --set render.msaa=1 \
    --json "$tmp/ours_noaa_$r.json" >/dev/null
  .venv-peer/bin/python scripts/peer_pygfx.py "$scene" --frames "$frames" --width "$width" --height "$height" \
    > "$tmp/theirs_$r.json" 2>/dev/null
done
python3 - "$tmp" "$rounds" "$json" <<'PY'
import json, statistics, sys
tmp, rounds, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def med(kind):
    runs = [json.load(open(f"{tmp}/{kind}_{r}.json")) for r in range(1, rounds + 1)]
    return statistics.median(r["frame_ms_median"] for r in runs), runs[0]
ours, o = med("ours")
noaa, _ = med("ours_noaa")
theirs, t = med("theirs")
rep = {
    "scene": o["scene"], "width": o["width"], "height": o["height"], "frames": o["frames"], "rounds": rounds,
    "adapter": o["adapter"]["name"], "peer": t["peer"],
    "ours_ms": ours, "ours_no_aa_ms": noaa, "theirs_ms": theirs,
    "ratio": ours / theirs, "ratio_no_aa": noaa / theirs,
}
print(f"{rep['scene']} at {rep['width']}x{rep['height']} on {rep['adapter']}, median of {rounds} rounds x {rep['frames']} frames")
print(f"  ours, as the scene asks      {ours:7.1f} ms   ours / theirs = {rep['ratio']:.2f}")
print(f"  ours, no anti-aliasing       {noaa:7.1f} ms   ours / theirs = {rep['ratio_no_aa']:.2f}")
print(f"  theirs ({rep['peer']}, static env, no post, no AA) {theirs:7.1f} ms")
if out:
    with open(out, "w") as f:
        json.dump(rep, f, indent=1)
PY
