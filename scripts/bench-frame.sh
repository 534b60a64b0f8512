#!/usr/bin/env bash
# Where the frame time of assets/dynamic.toml goes (docs/benchmarks.md, "Frame time"): the scene
# as shipped, then with one part of the frame removed at a time, each `ibl bench` at 1280x720.
# The differences between rows are wall-clock costs, which on lavapipe are more trustworthy than
# the per-pass timestamps (it rasterises a render pass when a later pass needs its output, so
# part of a pass's time lands in the next one's).
#
#   bash scripts/bench-frame.sh [OUT_DIR]      (JSON per variant; default docs/bench)
#
# IBL_BIN picks the binary (default target/debug/ibl), e.g. one built from an older commit;
# BEFORE=1 skips the variants that need keys an older binary does not know.
set -euo pipefail
cd "$(dirname "$0")/.."
ibl=${IBL_BIN:-target/debug/ibl}
out=${1:-docs/bench}
frames=${FRAMES:-30}
[ -x "$ibl" ] || bash scripts/setup.sh
mkdir -p "$out"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
variant() { # name, [render] lines, [post] lines, extra sed on the scene
  local name=$1 render=$2 post=$3
  sed -e "s|path = \"probes/|path = \"$(pwd)/assets/probes/|" assets/dynamic.toml > "$tmp/$name.toml"
  [ -n "${4:-}" ] && sed -i "$4" "$tmp/$name.toml"
  [ -n "$render" ] && printf '\n[render]\n%b\n' "$render" >> "$tmp/$name.toml"
  [ -n "$post" ] && printf '\n[post]\n%b\n' "$post" >> "$tmp/$name.toml"
  echo "bench-frame: $name" >&2
  "$ibl" bench "$tmp/$name.toml" --frames "$frames" --width 1280 --height 720 --json "$out/frame_$name.json" >/dev/null
}
variant as_shipped "" ""
variant no_aa "msaa = 1" ""
[ -z "${BEFORE:-}" ] && variant no_aa_bloom_half "msaa = 1" "bloom_start_level = 1"
variant no_aa_no_bloom "msaa = 1" "bloom = false"
variant no_aa_final_only "msaa = 1" "bloom = false\nvignette = 0.0\ntonemap = \"linear\""
variant no_aa_no_capture "msaa = 1" "" 's/^capture_update = "every_frame"/capture = false/'
variant no_aa_background_only "msaa = 1" "" '/^\[\[objects\]\]/,/^\[\[lights\]\]/{/^\[\[lights\]\]/!d}'
python3 - "$out" <<'PY'
import json, sys, glob, os
rows = []
for f in sorted(glob.glob(os.path.join(sys.argv[1], "frame_*.json"))):
    d = json.load(open(f))
    p = {k: v["median"] for k, v in d["passes"].items()}
    u = (d.get("unaccounted_ms") or {}).get("median")
    rows.append((os.path.basename(f)[6:-5], d["frame_ms"]["median"], p, u))
for name, frame, p, u in rows:
    passes = ", ".join(f"{k} {v:.1f}" for k, v in p.items())
    print(f"{name:24s} frame {frame:6.1f} ms   unaccounted {u if u is not None else float('nan'):5.1f}   {passes}")
PY
