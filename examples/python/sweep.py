"""A mirror and a chalk sphere under a probe, the cube map's size swept: error against frame time.

    .venv/bin/python examples/python/sweep.py --out out/sweep.png

The error is the mirror's median relative luminance error (its pixels: the image's left half)
against the same scene at the finest cube (2048² a face); the time is `ibl bench`'s median frame.
"""
import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import ibl

REPO = Path(__file__).resolve().parents[2]


def scene() -> ibl.Scene:
    return ibl.Scene.from_dict({
        "camera": {"position": [0.0, 0.4, 6.0], "look_at": [0.0, 0.0, 0.0], "fov_y_deg": 30.0},
        "probe": {"path": "assets/probes/pisa.hdr"},
        "render": {"background": False},  # black around the spheres: their pixels are y > 0
        "materials": [
            {"name": "mirror", "diffuse": [0.0, 0.0, 0.0], "reflectivity": 1.0},
            {"name": "chalk", "diffuse": [0.8, 0.8, 0.8]},
        ],
        "objects": [
            {"shape": "sphere", "radius": 1.0, "center": [-1.2, 0.0, 0.0], "material": "mirror"},
            {"shape": "sphere", "radius": 1.0, "center": [1.2, 0.0, 0.0], "material": "chalk"},
        ],
    }, base_dir=REPO)


def luminance(rgb: np.ndarray) -> np.ndarray:
    return rgb @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("out/sweep.png"))
    p.add_argument("--size", type=int, nargs=2, default=[480, 270])
    p.add_argument("--frames", type=int, default=10)
    a = p.parse_args()
    size = tuple(a.size)
    with ibl.Renderer(scene().set("probe.cube_size", 2048), size=size) as r:
        reference = luminance(r.render().hdr)
    mirror = reference > 0
    mirror[:, size[0] // 2:] = False
    rows = []
    for cube in [16, 32, 64, 128, 256, 512]:
        with ibl.Renderer(scene().set("probe.cube_size", cube), size=size) as r:
            y = luminance(r.render().hdr)
            ms = r.bench(frames=a.frames)["frame_ms_median"]
        error = np.median(np.abs(y[mirror] - reference[mirror]) / np.maximum(reference[mirror], 1e-3))
        rows.append((cube, ms, 100 * error))
        print(f"cube {cube:4d}²: {ms:6.1f} ms a frame, median error {100 * error:.2f} %")
    cube, ms, err = zip(*rows)
    fig, ax = plt.subplots(figsize=(5, 3.5))
    ax.plot(ms, err, "o-")
    for c, x, e in rows:
        ax.annotate(f"{c}²", (x, e), textcoords="offset points", xytext=(4, 4), fontsize=8)
    ax.set_xlabel("frame time (ms, median)")
    ax.set_ylabel("mirror: median relative error (%)")
    ax.set_yscale("log")
    ax.set_title("cube size: error against time")
    fig.tight_layout()
    a.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=120)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
