"""The second peer of `ibl bench`: Filament (the `filly` package, headless through EGL on the
same llvmpipe) drawing the same scene as an ibl scene file.

Run by scripts/peer-bench.sh in its own venv (.venv-filly: filly, numpy). It reads the scene's
camera, spheres, planes and point lights and its probe (Filament loads the .hdr itself as its
image-based light, and shows it as the skybox), and builds each sphere (64 × 32, as ours) and
plane as a Filament mesh with a standard material: a mirror as metal of roughness 0, a Phong
material as a dielectric of roughness sqrt(2 / (shininess + 2)), Lambert as roughness 1.
Filament's defaults otherwise (its tone mapping; no bloom), with `--msaa` samples. A frame's
time is the wall clock of `render()` + `finish()` (submit → GPU idle, no readback), and its CPU
time the process's (every thread: llvmpipe rasterises in the process). One JSON object on stdout.

Usage: python scripts/peer_filly_scene.py SCENE.toml --width W --height H --frames N [--msaa 4]
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import time
import tomllib
from pathlib import Path

import filly
import numpy as np


def material(m: dict) -> dict:
    if m.get("reflectivity", 0.0) > 0.5 and max(m.get("diffuse", [0.8] * 3)) < 0.05:
        return {"base_color": [1.0, 1.0, 1.0, 1.0], "metallic": 1.0, "roughness": 0.0}
    base = list(m.get("base_color", m.get("diffuse", [0.8, 0.8, 0.8])))[:3]
    if m.get("lighting") == "pbr":
        return {"base_color": base + [1.0], "metallic": m.get("metallic", 0.0), "roughness": m.get("roughness", 0.5)}
    rough = 1.0 if m.get("lighting") == "lambert" else math.sqrt(2.0 / (m.get("shininess", 32.0) + 2.0))
    return {"base_color": base + [1.0], "metallic": 0.0, "roughness": rough}


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene", type=Path)
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--frames", type=int, default=30)
    p.add_argument("--msaa", type=int, default=1)
    p.add_argument("--png", type=Path, help="also write the last frame here (to look at)")
    a = p.parse_args()
    s = tomllib.loads(a.scene.read_text())
    base = a.scene.parent
    mats = {m["name"]: material(m) for m in s.get("materials", [])}
    with filly.Renderer() as r:
        scene = r.create_scene()
        scene.environment = r.load_environment(str(base / s["probe"]["path"]))
        scene.msaa = a.msaa
        scene.environment_visible = True  # the probe as the background, as ours draws it
        for o in s.get("objects", []):
            m = mats.get(o.get("material"), material({}))
            if o["shape"] == "sphere":
                mesh = filly.shapes.uv_sphere(o.get("radius", 1.0), segments=64, rings=32)
                model = scene.create_mesh(**mesh, **m)
                model.position = tuple(o.get("center", [0.0, 0.0, 0.0]))
            elif o["shape"] == "plane":
                size = o.get("size", 10.0)
                model = scene.create_mesh(**filly.shapes.plane(size, size), **m)
                model.rotation_euler_deg = (-90.0, 0.0, 0.0)  # XY facing +Z -> XZ facing +Y
                model.position = tuple(o.get("center", [0.0, 0.0, 0.0]))
        for light in s.get("lights", []):
            if light.get("kind") == "point":
                c = light.get("color", [1.0, 1.0, 1.0])
                peak = max(max(c), 1e-6)  # Filament: a colour in [0, 1] times an intensity
                scene.add_point_light(position=light["position"], color=[x / peak for x in c],
                                      intensity=50000.0 * peak, range=20.0)
        cam = r.create_camera()
        c = s["camera"]
        cam.set_perspective(fov_y_deg=c.get("fov_y_deg", 45.0))
        cam.position = tuple(c["position"])
        cam.look_at(tuple(c.get("look_at", [0.0, 0.0, 0.0])))
        scene.camera = cam
        target = r.create_render_target(width=a.width, height=a.height)
        for _ in range(3):
            r.render(scene, target)
        r.finish()
        wall, cpu = [], []
        for _ in range(a.frames):
            t, c0 = time.perf_counter(), time.process_time()
            r.render(scene, target)
            r.finish()
            wall.append((time.perf_counter() - t) * 1e3)
            cpu.append((time.process_time() - c0) * 1e3)
        if a.png:
            from PIL import Image
            px = np.asarray(target.read())
            Image.fromarray(px[..., :3].astype(np.uint8)).save(a.png)
    print(json.dumps({"peer": f"filament (filly {getattr(filly, '__version__', '?')})", "msaa": a.msaa,
                      "frame_ms_median": statistics.median(wall), "cpu_ms_median": statistics.median(cpu),
                      "frame_ms_p10_p90": [float(np.percentile(wall, 10)), float(np.percentile(wall, 90))],
                      "frames": a.frames}))


if __name__ == "__main__":
    main()
