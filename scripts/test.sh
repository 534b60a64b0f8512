#!/usr/bin/env bash
# Run every test: Rust (unit + integration, on lavapipe) and Python (pytools).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo test --quiet
IBL_BIN="$(pwd)/target/debug/ibl" .venv/bin/python -m pytest -q pytools/tests
