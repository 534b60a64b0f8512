#!/usr/bin/env bash
# `pytools prefilter` against Filament's cmgen on the same GGX work, alternating, wall and user
# CPU time of whole commands (docs/benchmarks.md, "`pytools prefilter` against Filament's cmgen").
# Needs cmgen (Debian `libfilament-tools`) and the `ibl` module built into .venv (docs/python.md).
# Usage: scripts/prefilter-vs-cmgen.sh [ROUNDS] [PROBE]
set -euo pipefail
cd "$(dirname "$0")/.."
rounds="${1:-3}"
probe="${2:-assets/probes/st_fagans_interior_1k.hdr}"
command -v cmgen >/dev/null || { echo "prefilter-vs-cmgen: cmgen is not installed (apt install libfilament-tools)" >&2; exit 2; }
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
timed() {   # LABEL CMD...: one line "LABEL wall_s user_s"
    local label="$1"; shift
    /usr/bin/time -f "$label %e %U" -o "$out/t" "$@" >/dev/null 2>&1 || { echo "$label failed" >&2; exit 1; }
    cat "$out/t"
}
for levels in 4 6; do
    ggx=$(python3 -c "print(','.join(f'{k/($levels-1):.6f}' for k in range($levels)))")
    for r in $(seq "$rounds"); do
        echo "# $levels levels, round $r"
        # cmgen's levels run from 128² down to --ibl-min-lod-size: 16 gives 4, 4 gives 6
        timed "cmgen_$levels" cmgen --quiet --format=exr --size=128 --ibl-samples=1024 \
            "--ibl-min-lod-size=$((128 >> (levels - 1)))" "--ibl-ld=$out/cmgen" "$probe"
        timed "pytools_gpu_$levels" .venv/bin/python -m pytools prefilter "$probe" --out "$out/gpu" \
            --spec-size 128 --spec-levels "$levels" --samples 1024 --sample-growth 1 --lobes ggx --ggx "$ggx"
    done
done
# the default folder (both ladders, 6 levels, 128 samples ×4 a mip), once each way
timed pytools_default_gpu .venv/bin/python -m pytools prefilter "$probe" --out "$out/d_gpu"
timed pytools_default_cpu .venv/bin/python -m pytools prefilter "$probe" --out "$out/d_cpu" --device cpu
