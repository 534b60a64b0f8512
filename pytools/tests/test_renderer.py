"""The renderer's background against the tools' own lookup: `ibl render` a scene with only a
probe and a camera, then compare frame.exr with Probe.lookup in every pixel's view direction.

The binary: $IBL_BIN, else <repo>/target/debug/ibl. Missing: the test fails (scripts/test.sh builds it)."""
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import REPO, asset, lum, write_scene
from pytools.scene import load_scene

from pytools import io as pio


def ibl_bin() -> Path:
    p = Path(os.environ.get("IBL_BIN") or REPO / "target" / "debug" / "ibl")
    if not p.is_file() or not os.access(p, os.X_OK):
        msg = (f"renderer binary not found at {p} (build it with `cargo build`, or set IBL_BIN "
               "to its path)")
        pytest.fail(msg)
    return p


def render(scene: Path, out: Path) -> np.ndarray:
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"ibl render failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    f = out / "frame.exr"
    assert f.is_file(), f"ibl render wrote no {f}"
    return pio.read_exr(f)


@pytest.mark.parametrize("rel,layout,view", [
    ("grace.hdr", None, ([1.0, 0.3, 0.2], [0.0, 1.0, 0.0])),
    ("pisa.hdr", None, ([-0.3, 0.2, -1.0], [0.0, 1.0, 0.0])),
    ("rnl_probe.hdr", "angular", ([0.2, 0.1, -1.0], [0.0, 1.0, 0.0])),
    ("StageEnvCube.exr", None, ([0.5, -0.2, 1.0], [0.0, 1.0, 0.0])),
])
def test_background_matches_the_tools_lookup(tmp_path, rel, layout, view):
    """Against our lookup averaged over each pixel's footprint (4x4 sub-pixel rays: the
    renderer filters the probe to the pixel size, e.g. through mips). Bound: median |Δ log L|
    < 0.05 over the frame (measured 0.017-0.032), the mean luminance to 3 %, and a mirrored
    (x -> -x) lookup is at least 2x further off, so orientation and handedness are proven, not
    just the average colour."""
    p = asset(rel)
    fwd, up = view
    s = write_scene(tmp_path / "scene.toml", probe=str(p), layout=layout, rotation=30.0,
                    intensity=1.5, camera={"position": [0.0, 0.0, 0.0], "look_at": fwd,
                                           "up": up, "fov_y_deg": 60.0, "width": 64,
                                           "height": 48})
    frame = render(s, tmp_path / "out")
    sc = load_scene(s)
    assert frame.shape == (48, 64, 3)
    probe = sc.probe.load()
    d = sc.camera.rays(4)
    ours = probe.lookup(d).mean(axis=2)
    mirrored = probe.lookup(d * np.array([-1.0, 1.0, 1.0])).mean(axis=2)
    eps = 0.05 * lum(ours).mean()

    def err(x):
        return float(np.median(np.abs(np.log(lum(frame) + eps) - np.log(lum(x) + eps))))
    e, em = err(ours), err(mirrored)
    assert e < 0.05, (e, em)
    assert abs(lum(frame).mean() / lum(ours).mean() - 1) < 0.03
    assert em > 2 * e, (e, em)


def _prefiltered_scene(tmp_path, pf, diffuse):
    p = tmp_path / f"pf_{diffuse}.toml"
    p.write_text(f"""
[camera]
position = [0.0, 0.0, 4.0]
look_at = [0.0, 0.0, 0.0]
fov_y_deg = 35.0
width = 64
height = 64
[probe]
path = "{asset('pisa.hdr')}"
prefiltered = "{pf}"
[render]
diffuse = "{diffuse}"
background = false
[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"
[[objects]]
shape = "sphere"
center = [0.0, 0.0, 0.0]
radius = 1.0
segments = 128
rings = 64
material = "chalk"
""")
    return p


def test_renderer_loads_a_static_prefiltered_probe(tmp_path):
    """`pytools prefilter` → `[probe] prefiltered`: the irradiance-map diffuse matches the
    brute-force reference, and its sh.json gives the same image as the GPU's own projection."""
    pf = tmp_path / "pf"
    r = subprocess.run([sys.executable, "-m", "pytools", "prefilter", str(asset("pisa.hdr")), "--out", str(pf),
                        "--irradiance-size", "32", "--spec-size", "16", "--spec-levels", "1", "--samples", "16"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    irr_scene = _prefiltered_scene(tmp_path, pf, "irradiance-map")
    img_irr = render(irr_scene, tmp_path / "irr")
    ref = tmp_path / "ref.exr"
    r = subprocess.run([sys.executable, "-m", "pytools", "reference", str(irr_scene), "--out", str(ref),
                        "--irradiance", "exact", "--no-progress"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    ref_img, extra = pio.read_exr(ref, extra_channels=True)
    from pytools.check import erode
    mask = erode(extra["mask"] > 0.999, 1)   # off the silhouette (the renderer's sphere is tessellated)
    assert mask.sum() > 1500
    rel = np.abs(lum(img_irr) - lum(ref_img))[mask] / lum(ref_img)[mask]
    assert np.median(rel) < 0.01 and rel.max() < 0.05, (np.median(rel), rel.max())

    img_sh = render(_prefiltered_scene(tmp_path, pf, "sh"), tmp_path / "sh")
    plain = _prefiltered_scene(tmp_path, pf, "sh")
    plain.write_text(plain.read_text().replace(f'prefiltered = "{pf}"\n', ""))
    img_gpu = render(plain, tmp_path / "gpu")
    rel = np.abs(lum(img_sh) - lum(img_gpu))[mask] / lum(img_gpu)[mask]
    assert np.median(rel) < 0.01, np.median(rel)
