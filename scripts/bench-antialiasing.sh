#!/usr/bin/env bash
# Benchmark of the accuracy knobs (docs/antialiasing.md) on assets/default.toml at 1280x720
# (docs/benchmarks.md, "Anti-aliasing and filtering"): MSAA 1/2/4/8 (the adapter may lower a
# request; frame.json and the JSON say what ran), supersampling 2/3/4, reflection taps 1/4, exact
# vs mesh spheres, and the old defaults ("old": msaa 1, one tap, mesh spheres, the width/4 cube).
# Writes docs/bench/aa_*.json.
set -euo pipefail
cd "$(dirname "$0")/.."
ibl=${IBL_BIN:-target/debug/ibl}
tmp=$(mktemp -d)
frames=${FRAMES:-40}
variant() { # name, [render] lines, extra sed on objects
  local name=$1 render=$2
  sed -e "s|path = \"probes/|path = \"$(pwd)/assets/probes/|" assets/default.toml > "$tmp/$name.toml"
  printf '\n[render]\n%b\n' "$render" >> "$tmp/$name.toml"
  [ -n "${3:-}" ] && sed -i "$3" "$tmp/$name.toml"
  echo "bench $name" >&2
  "$ibl" bench "$tmp/$name.toml" --frames "$frames" --width 1280 --height 720 --json "docs/bench/aa_$name.json" >/dev/null
}
variant old "msaa = 1\nreflection_taps = 1" 's/^shape = "sphere"/shape = "sphere"\nexact = false/; s/^\[probe\]/[probe]\ncube_size = 256/'
variant msaa1 "msaa = 1"
variant msaa2 "msaa = 2"
variant msaa4 "msaa = 4"
variant msaa8 "msaa = 8"
variant taps1 "reflection_taps = 1"
variant mesh "" 's/^shape = "sphere"/shape = "sphere"\nexact = false/'
FRAMES=${SS_FRAMES:-20}
frames=$FRAMES
variant ss2 "msaa = 1\nsupersample = 2"
variant ss3 "msaa = 1\nsupersample = 3"
variant ss4 "msaa = 1\nsupersample = 4"
