#!/usr/bin/env bash
# Install whatever is missing to build and run ibl on a fresh Debian machine:
# Mesa lavapipe (Vulkan on the CPU), the Rust build, and the Python venv at .venv.
# Idempotent: each step is skipped when its result is already there.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || need_apt+=(mesa-vulkan-drivers libvulkan1)
python3 -c 'import ensurepip, venv' >/dev/null 2>&1 || need_apt+=(python3-venv)
command -v cc >/dev/null 2>&1 || need_apt+=(build-essential)
# the desktop app (winit loads the X11 libraries at run time) and its tests under a virtual X server
command -v xvfb-run >/dev/null 2>&1 || need_apt+=(xvfb xauth)
command -v xdotool >/dev/null 2>&1 || need_apt+=(xdotool)
for lib in libX11.so.6 libX11-xcb.so.1 libxcb.so.1 libXcursor.so.1 libXrandr.so.2 libXi.so.6 libxkbcommon-x11.so.0; do
  ldconfig -p 2>/dev/null | grep -q "$lib" || { need_apt+=(libx11-6 libx11-xcb1 libxcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0); break; }
done
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup: installing ${need_apt[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}"
fi
# Optional: Mitsuba 3's fast CPU variant (llvm_ad_rgb) needs libLLVM 19 (16 aborts in
# Dr.Jit 1.5); without it pytools falls back to scalar_rgb, so a failure here is not fatal.
if ! ls /usr/lib/x86_64-linux-gnu/libLLVM.so.19* >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  { $SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libllvm19; } \
    || echo "setup: libllvm19 not installed; Mitsuba references will use scalar_rgb"
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust (rustup) first" >&2
  exit 2
fi
echo "setup: building ibl (first build compiles dependencies: several minutes on 2 cores)"
cargo build --quiet --bin ibl

if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c 'import pytools, numpy, OpenEXR' >/dev/null 2>&1; then
  echo "setup: creating the Python venv at .venv"
  python3 -m venv .venv
  .venv/bin/python -m pip install --quiet --upgrade pip
  .venv/bin/python -m pip install --quiet -e "pytools[test]"
fi
# the renderer as a Python module (`import ibl`, docs/python.md): the library without the app
# or the CLI, built by maturin into the venv (cargo's incremental build: seconds once built)
.venv/bin/python -c 'import maturin' >/dev/null 2>&1 || .venv/bin/python -m pip install --quiet "maturin>=1.5,<2"
echo "setup: building the Python module ibl"
VIRTUAL_ENV="$PWD/.venv" PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin develop --quiet -m python/Cargo.toml >/dev/null
echo "setup: ready"
