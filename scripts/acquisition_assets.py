"""Write assets/exposures/memorial/: Debevec's memorial sequence decimated 4x for the tests.

Every 4th pixel of every 4th row (no filtering: each kept pixel keeps its scanned code, and the
pure-blue border mask survives), the 16 frames re-encoded as lossless PNG, memorial.hdr
decimated the same way (RGBE re-encoded exactly), the shooting list and Debevec's README.txt
byte for byte. Source: ../shared/assets/exposures/memorial (see assets/CREDITS.md).

    .venv/bin/python scripts/acquisition_assets.py
"""
import shutil
import sys
from pathlib import Path

import numpy as np
from PIL import Image

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "pytools"))
from pytools.io import _float_to_rgbe, _rgbe_to_float, read_hdr, write_hdr  # noqa: E402

SRC = REPO / ".." / "shared" / "assets" / "exposures" / "memorial"
DST = REPO / "assets" / "exposures" / "memorial"
# a maintainer's script: it makes the shipped copies from the development material, which no
# test or README command needs (they read assets/ only)
if not SRC.is_dir():
    sys.exit(f"{SRC}: not found (this script needs the development assets beside the clone)")
K = 4

DST.mkdir(parents=True, exist_ok=True)
for name in ("memorial.hdr_image_list.txt", "README.txt"):
    shutil.copyfile(SRC / name, DST / name)
for png in sorted(SRC.glob("memorial00*.png")):
    a = np.asarray(Image.open(png).convert("RGB"))[::K, ::K]
    Image.fromarray(np.ascontiguousarray(a)).save(DST / png.name, optimize=True)
ref = read_hdr(SRC / "memorial.hdr")[::K, ::K]
assert np.array_equal(_rgbe_to_float(_float_to_rgbe(ref)), ref), "RGBE re-encoding not exact"
write_hdr(DST / "memorial.hdr", ref)
print(f"wrote {DST}: {ref.shape[1]}x{ref.shape[0]}, "
      f"{sum(p.stat().st_size for p in DST.iterdir()) / 1e6:.2f} MB")
