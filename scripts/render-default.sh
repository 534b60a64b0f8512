#!/usr/bin/env bash
# Render the default scene (assets/default.toml) into out/default/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --quiet --bin ibl -- render assets/default.toml --out out/default "$@"
echo "image: $(pwd)/out/default/frame.png"
