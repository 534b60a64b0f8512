#!/usr/bin/env bash
# Analytic coverage against 4x MSAA on scenes of exact spheres (docs/benchmarks.md, "Analytic
# coverage"): `ibl bench` at 1280x720, the variants alternating within each round; one line per
# run: scene, variant, median frame ms (wall clock), median CPU ms a frame (every thread).
# Usage: scripts/bench-coverage.sh [ROUNDS] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
ibl=${IBL_BIN:-target/debug/ibl}
rounds=${1:-3}
frames=${2:-20}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for r in $(seq "$rounds"); do
  for scene in assets/frontier/mirror_sphere.toml assets/frontier/pbr_pair.toml; do
    for variant in "msaa4:--set render.msaa=4" "coverage:" "one_ray:--set render.msaa=1 --set render.sphere_coverage=false"; do
      name=${variant%%:*}
      # shellcheck disable=SC2086
      "$ibl" bench "$scene" --frames "$frames" --width 1280 --height 720 ${variant#*:} --json "$tmp/b.json" >/dev/null
      python3 -c "import json,sys; d=json.load(open('$tmp/b.json')); print('$r', '$(basename "$scene" .toml)', '$name', round(d['frame_ms_median'], 1), round(d['cpu_ms']['median'], 1))"
    done
  done
done
