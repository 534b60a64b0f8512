import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
ASSETS = REPO / "assets"
PROBES = ASSETS / "probes"


def need(p: Path) -> Path:
    """`p`, or the test fails: a test that cannot find its input is a failing test (every input
    is in the repository's assets/ or made by the test)."""
    if not p.is_file():
        pytest.fail(f"test input missing: {p}")
    return p


def asset(rel: str) -> Path:
    """A probe in assets/probes."""
    return need(PROBES / rel)


def model(name: str) -> Path:
    """A glTF model in assets/models."""
    return need(ASSETS / "models" / name)


def run_cli(*args, cwd=None, timeout=300):
    """Run `python -m pytools ARGS` -> CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "pytools", *map(str, args)],
                          capture_output=True, text=True, cwd=cwd, timeout=timeout)


def lum(c):
    c = np.asarray(c)
    return 0.2126 * c[..., 0] + 0.7152 * c[..., 1] + 0.0722 * c[..., 2]


def smooth_env(d):
    """A smooth, asymmetric synthetic environment (positive everywhere)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([1.2 + 0.8 * x + 0.3 * y * z, 1.0 + 0.6 * y + 0.2 * x * x,
                     0.9 + 0.5 * z - 0.2 * x * y], axis=-1)


def write_scene(path: Path, probe: str | None = None, color=None, objects=(), camera=None,
                extra="", rotation=0.0, intensity=1.0, layout=None):
    cam = dict(position=[0, 0, 4], look_at=[0, 0, 0], up=[0, 1, 0], fov_y_deg=35.0,
               width=32, height=32)
    cam.update(camera or {})

    def v(x):
        return "[" + ", ".join(repr(float(a)) for a in x) + "]" if isinstance(x, (list, tuple)) \
            else (repr(x) if not isinstance(x, str) else f'"{x}"')
    lines = ["[camera]"] + [f"{k} = {v(x)}" for k, x in cam.items()]
    lines.append("[probe]")
    if probe is not None:
        lines.append(f'path = "{probe}"')
        if layout:
            lines.append(f'layout = "{layout}"')
    else:
        lines.append(f"color = {v(list(color))}")
    lines += [f"intensity = {intensity}", f"rotation_y_deg = {rotation}"]
    lines += ['[[materials]]', 'name = "chalk"', 'diffuse = [0.8, 0.8, 0.8]',
              '[[materials]]', 'name = "mirror"', 'diffuse = [0.0, 0.0, 0.0]',
              'reflectivity = 1.0']
    for o in objects:
        lines.append("[[objects]]")
        lines += [f"{k} = {v(x)}" for k, x in o.items()]
    path.write_text("\n".join(lines) + "\n" + extra)
    return path
