"""White metal `pbr` spheres against Mitsuba 3 (docs/pbr.md, "Against a path tracer"): the
renderer's split sum and 128-sample estimator against Mitsuba's roughconductor GGX at 512 spp,
Mitsuba's single scattering compensated by E_ss at each pixel's n·v. Writes
docs/experiments/pbr_vs_mitsuba.json.

    IBL_BIN=target/debug/ibl .venv/bin/python scripts/pbr_vs_mitsuba.py 0.25 0.5 1.0
"""
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "pytools"))
from pytools import brdf, glossy, ibl_cli, pbr  # noqa: E402
from pytools.reference import render_mitsuba  # noqa: E402
from pytools.scene import load_scene  # noqa: E402

L = np.array([0.2126, 0.7152, 0.0722])
# the binary named, run as a process (not the in-process module, which may be older)
IBL = ibl_cli.find(Path(os.environ.get("IBL_BIN", REPO / "target" / "debug" / "ibl")))
work = Path(tempfile.mkdtemp(prefix="ibl-mitsuba-"))
probe = glossy.reduce_latlong(REPO / glossy.HELD_OUT[0], work / "probe.exr")
out = []
for r in [float(x) for x in sys.argv[1:]]:
    folder = work / f"metal-r{r:g}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / 'scene.toml').write_text(pbr.sphere_scene_text(probe, (1, 1, 1), 1.0, r, 128))
    res = {}
    for n in (0, 128):
        res[n] = glossy.render(IBL, folder / 'scene.toml', folder / f'render{n}') if n == 0 else None
    (folder / 'scene128.toml').write_text(pbr.sphere_scene_text(probe, (1, 1, 1), 1.0, r, 128, 'specular_samples = 128'))
    res[128] = glossy.render(IBL, folder / 'scene128.toml', folder / 'render128')
    sc = load_scene(folder / 'scene.toml')
    img, var = render_mitsuba(sc, spp=512, progress=False)
    rows, cols, n, v = pbr.sphere_pixels(sc)
    nv = np.clip(np.einsum('ij,ij->i', n, v), 1e-4, 1)
    grid = np.linspace(0, 1, 65)[1:]
    comp = 1 / np.maximum(np.interp(nv, grid, brdf.single_scatter_albedo(grid, r)), 1e-3)
    mi_px = img[rows, cols].astype(np.float64) * comp[:, None]
    e = lambda a, b: np.abs(a @ L - b @ L) / np.maximum(b @ L, 1e-12)
    row = {'roughness': r, 'spp': 512,
           'split_sum_vs_mitsuba_compensated_median': float(np.median(e(res[0][rows, cols], mi_px))),
           'sampled128_vs_mitsuba_compensated_median': float(np.median(e(res[128][rows, cols], mi_px))),
           'sampled128_vs_mitsuba_compensated_signed': float(np.median((res[128][rows, cols] @ L - mi_px @ L) / (mi_px @ L))),
           'uncompensated_mitsuba_darker_by': float(np.median(1 - 1 / comp))}
    out.append(row)
    print(json.dumps(row), flush=True)
(REPO / "docs" / "experiments" / "pbr_vs_mitsuba.json").write_text(json.dumps(out, indent=1) + "\n")
