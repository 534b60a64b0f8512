"""Write the test probes and model that assets/ ships beside the scenes' own (assets/CREDITS.md).

From ../shared/assets (development material, not a dependency of the tests):
- probes/StageEnvLatLong.exr, probes/StageEnvCube.exr (ILM, BSD-3-Clause) and
  models/MetalRoughSpheresNoTextures.glb (Khronos, CC BY 4.0): byte for byte, because the tests
  read them as published (tiled, mip-mapped half EXR; a real glTF binary);
- probes/rnl_probe.hdr (angular, 900x900) and probes/rnl_cross.hdr (vertical cross, 768x1024),
  Debevec's Eucalyptus Grove: decimated 2x by the mean of each 2x2 block (450x450 and 384x512,
  cross faces 128²), written as flat RGBE. The pair stays one capture in two layouts, which is
  what the tests compare.

    .venv/bin/python scripts/test_assets.py
"""
import shutil
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "pytools"))
from pytools.io import read_hdr, write_hdr  # noqa: E402

SRC = REPO / ".." / "shared" / "assets"
DST = REPO / "assets"
# a maintainer's script: it makes the shipped copies from the development material, which no
# test or README command needs (they read assets/ only)
if not SRC.is_dir():
    sys.exit(f"{SRC}: not found (this script needs the development assets beside the clone)")

for src, dst in [("probes/latlong/StageEnvLatLong.exr", "probes/StageEnvLatLong.exr"),
                 ("probes/cube_faces/StageEnvCube.exr", "probes/StageEnvCube.exr"),
                 ("models/MetalRoughSpheresNoTextures.glb", "models/MetalRoughSpheresNoTextures.glb")]:
    shutil.copyfile(SRC / src, DST / dst)
    print(f"copied {dst}")
for src, dst in [("probes/angular/rnl_probe.hdr", "probes/rnl_probe.hdr"),
                 ("probes/cross/rnl_cross.hdr", "probes/rnl_cross.hdr")]:
    img = read_hdr(SRC / src).astype(np.float64)
    h, w = img.shape[:2]
    small = img.reshape(h // 2, 2, w // 2, 2, 3).mean(axis=(1, 3)).astype(np.float32)
    write_hdr(DST / dst, small)
    print(f"wrote {dst}: {w}x{h} -> {small.shape[1]}x{small.shape[0]}")
