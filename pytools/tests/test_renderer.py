"""The renderer's background against the tools' own lookup: `ibl render` a scene with only a
probe and a camera, then compare frame.exr with Probe.lookup in every pixel's view direction.

The binary: $IBL_BIN, else <repo>/target/debug/ibl. Missing: FAIL when $CI is set, else skip."""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from pytools import io as pio
from pytools.scene import load_scene
from conftest import REPO, asset, lum, write_scene


def ibl_bin() -> Path:
    p = Path(os.environ.get("IBL_BIN") or REPO / "target" / "debug" / "ibl")
    if not p.is_file() or not os.access(p, os.X_OK):
        msg = (f"renderer binary not found at {p} (build it with `cargo build`, or set IBL_BIN "
               "to its path)")
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return p


def render(scene: Path, out: Path) -> np.ndarray:
    r = subprocess.run([str(ibl_bin()), "render", str(scene), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"ibl render failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    f = out / "frame.exr"
    assert f.is_file(), f"ibl render wrote no {f}"
    return pio.read_exr(f)


@pytest.mark.parametrize("rel,layout,view", [
    ("latlong/grace.hdr", None, ([1.0, 0.3, 0.2], [0.0, 1.0, 0.0])),
    ("latlong/pisa.hdr", None, ([-0.3, 0.2, -1.0], [0.0, 1.0, 0.0])),
    ("angular/rnl_probe.hdr", "angular", ([0.2, 0.1, -1.0], [0.0, 1.0, 0.0])),
    ("cube_faces/StageEnvCube.exr", None, ([0.5, -0.2, 1.0], [0.0, 1.0, 0.0])),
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
