#!/usr/bin/env bash
# Run every test: Rust (unit + integration, on lavapipe) and Python (pytools).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --quiet
# the library as another program embeds it: without the app and the CLI (no winit, egui, clap),
# rendering into the program's own texture (examples/offscreen; its test also ran above)
cargo build --quiet --no-default-features --example offscreen
out="$(mktemp -d)"
target/debug/examples/offscreen assets/default.toml "$out/offscreen.png"
rm -rf "$out"
IBL_BIN="$(pwd)/target/debug/ibl" .venv/bin/python -m pytest -q pytools/tests
