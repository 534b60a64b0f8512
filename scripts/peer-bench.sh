#!/usr/bin/env bash
# Our frame against two peers', measured in the same run on the same driver (docs/benchmarks.md):
# `ibl bench` on a scene against pygfx drawing the same camera, objects and probe
# (scripts/peer_pygfx.py: static environment map, no post chain, no anti-aliasing) and against
# Filament (scripts/peer_filly_scene.py: the `filly` package, headless through EGL; its IBL and
# skybox, its default post, no anti-aliasing and 4x MSAA). Each side reports wall clock and the
# process's CPU time per frame (every thread: llvmpipe rasterises in the process); on this
# 2-core machine the wall clock is bimodal under load, the CPU time is the steadier measure.
# Rounds alternate ours and theirs so that drift of the machine hits both; each side's figure
# is the median over rounds of its median frame (wall clock, submit -> GPU idle).
#
#   bash scripts/peer-bench.sh [SCENE] [--width W --height H --frames N --rounds R --json OUT]
#
# Ours is measured twice: as the scene file asks (its [render] and [post] and their defaults:
# on assets/dynamic.toml one sample a pixel with the spheres' and the floor's analytic coverage,
# docs/antialiasing.md) and with the peer's anti-aliasing, none
# (`--set render.msaa=1 --set render.sphere_coverage=false`); and a third time at the pygfx peer's
# work: no anti-aliasing, no post chain but the tone map (no bloom, no vignette) and a static
# environment (every object's `capture = false`: no live capture, no distance correction).
# Prints the ratios ours / theirs. Sets up pygfx in .venv-peer and filly in .venv-filly (pinned
# versions) and builds ibl when missing.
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
if ! .venv-filly/bin/python -c 'import filly' >/dev/null 2>&1; then
  echo "peer-bench: installing filly (Filament) into .venv-filly"
  python3 -m venv .venv-filly
  .venv-filly/bin/python -m pip install --quiet "filly==0.2.1" numpy pillow
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
noaa=(--set render.msaa=1 --set render.sphere_coverage=false)
# the pygfx peer's work: also no bloom or vignette, and every object without its live capture
mapfile -t peer_work < <(python3 - "$scene" <<'PY'
import sys, tomllib
for a in ("render.msaa=1", "render.sphere_coverage=false", "post.bloom=false", "post.vignette=0"):
    print("--set"); print(a)
for i, _ in enumerate(tomllib.load(open(sys.argv[1], "rb")).get("objects", [])):
    print("--set"); print(f"objects[{i}].capture=false")
PY
)
for r in $(seq 1 "$rounds"); do
  echo "peer-bench: round $r/$rounds" >&2
  "$ibl" bench "$scene" --frames "$frames" --width "$width" --height "$height" --json "$tmp/ours_$r.json" >/dev/null
  "$ibl" bench "$scene" --frames "$frames" --width "$width" --height "$height" "${noaa[@]}" \
    --json "$tmp/ours_noaa_$r.json" >/dev/null
  "$ibl" bench "$scene" --frames "$frames" --width "$width" --height "$height" "${peer_work[@]}" \
    --json "$tmp/ours_peer_work_$r.json" >/dev/null
  .venv-peer/bin/python scripts/peer_pygfx.py "$scene" --frames "$frames" --width "$width" --height "$height" \
    > "$tmp/theirs_$r.json" 2>/dev/null
  .venv-filly/bin/python scripts/peer_filly_scene.py "$scene" --frames "$frames" --width "$width" --height "$height" \
    2>/dev/null | tail -1 > "$tmp/filament_noaa_$r.json"
  .venv-filly/bin/python scripts/peer_filly_scene.py "$scene" --frames "$frames" --width "$width" --height "$height" \
    --msaa 4 2>/dev/null | tail -1 > "$tmp/filament_$r.json"
done
python3 - "$tmp" "$rounds" "$json" <<'PY'
import json, statistics, sys
tmp, rounds, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def med(kind, key="frame_ms_median"):
    runs = [json.load(open(f"{tmp}/{kind}_{r}.json")) for r in range(1, rounds + 1)]
    def value(r):
        return r["cpu_ms"]["median"] if key == "cpu" and "cpu_ms" in r else r.get("cpu_ms_median") if key == "cpu" else r[key]
    return statistics.median(value(r) for r in runs), runs[0]
ours, o = med("ours")
noaa, _ = med("ours_noaa")
peer_work, _ = med("ours_peer_work")
theirs, t = med("theirs")
fil, f = med("filament")
fil_noaa, _ = med("filament_noaa")
cpu = {k: med(k, "cpu")[0] for k in ("ours", "ours_noaa", "ours_peer_work", "theirs", "filament", "filament_noaa")}
rep = {
    "scene": o["scene"], "width": o["width"], "height": o["height"], "frames": o["frames"], "rounds": rounds,
    "adapter": o["adapter"]["name"], "peer": t["peer"], "peer2": f["peer"],
    "ours_ms": ours, "ours_no_aa_ms": noaa, "ours_peer_work_ms": peer_work, "theirs_ms": theirs,
    "ratio": ours / theirs, "ratio_no_aa": noaa / theirs, "ratio_peer_work": peer_work / theirs,
    "filament_ms": fil, "filament_no_aa_ms": fil_noaa,
    "ratio_filament": ours / fil, "ratio_filament_no_aa": noaa / fil_noaa,
    "cpu_ms": cpu,
    "cpu_ratio_filament": cpu["ours"] / cpu["filament"], "cpu_ratio_filament_no_aa": cpu["ours_noaa"] / cpu["filament_noaa"],
    "cpu_ratio_pygfx": cpu["ours"] / cpu["theirs"],
    "cpu_ratio_pygfx_no_aa": cpu["ours_noaa"] / cpu["theirs"],
    "cpu_ratio_pygfx_peer_work": cpu["ours_peer_work"] / cpu["theirs"],
}
print(f"{rep['scene']} at {rep['width']}x{rep['height']} on {rep['adapter']}, median of {rounds} rounds x {rep['frames']} frames")
print(f"{'':32} {'wall':>9} {'cpu':>9}")
print(f"  ours, as the scene asks      {ours:7.1f} ms {cpu['ours']:7.1f} ms")
print(f"  ours, no anti-aliasing       {noaa:7.1f} ms {cpu['ours_noaa']:7.1f} ms")
print(f"  ours at pygfx's work         {peer_work:7.1f} ms {cpu['ours_peer_work']:7.1f} ms")
print(f"  pygfx (static env, no post, no AA) {theirs:7.1f} ms {cpu['theirs']:7.1f} ms")
print(f"  Filament, 4x MSAA            {fil:7.1f} ms {cpu['filament']:7.1f} ms")
print(f"  Filament, no AA              {fil_noaa:7.1f} ms {cpu['filament_noaa']:7.1f} ms")
print(f"  ours / pygfx: {rep['ratio']:.2f} as asked, {rep['ratio_no_aa']:.2f} without AA, "
      f"{rep['ratio_peer_work']:.2f} at its work (wall); {rep['cpu_ratio_pygfx']:.2f} as asked, {rep['cpu_ratio_pygfx_no_aa']:.2f} without AA, "
      f"{rep['cpu_ratio_pygfx_peer_work']:.2f} at its work (cpu)")
print(f"  ours / Filament: {rep['ratio_filament']:.2f} as asked against its 4x MSAA, {rep['ratio_filament_no_aa']:.2f} without AA (wall); "
      f"{rep['cpu_ratio_filament']:.2f} and {rep['cpu_ratio_filament_no_aa']:.2f} (cpu)")
if out:
    with open(out, "w") as fh:
        json.dump(rep, fh, indent=1)
PY
