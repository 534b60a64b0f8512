"""The peer of `ibl bench`: pygfx drawing the same scene as an ibl scene file, on the same driver.

Run by scripts/peer-bench.sh in its own venv (.venv-peer: pygfx, wgpu-py, numpy). It reads the
scene's camera, spheres, planes and point lights, and its probe (a lat-long .hdr, read and
resampled to a cube with pytools' numpy code, so the peer sees the same radiance), and draws
them with pygfx: every object a MeshStandardMaterial lit by the probe's cube as `env_map`
(metalness 1, roughness 0 for a mirror), the probe as a skybox background, no post chain, no
anti-aliasing (pixel_scale 1, ppaa "none"), into an offscreen rgba8 texture. A frame's time is
the wall clock of `renderer.render()` and a blocking device poll (submit → GPU idle, no
readback), the same measure as `ibl bench`'s "frame". Prints one JSON object on stdout.

Usage: python scripts/peer_pygfx.py SCENE.toml --width W --height H --frames N [--png OUT]
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "pytools"))
from pytools import io as pio  # noqa: E402  (numpy only)
from pytools import layouts  # noqa: E402

import pygfx as gfx  # noqa: E402


def probe_cube(path: Path, n: int) -> np.ndarray:
    """The lat-long probe resampled (bilinear) to six n×n faces, float32 RGBA, +X −X +Y −Y +Z −Z."""
    img = pio.read_image(path)
    lay = layouts.make_layout("latlong", img.shape[1], img.shape[0])
    c = (np.arange(n) + 0.5) / n
    u, v = np.meshgrid(c, c)
    faces = []
    for f in range(6):
        d = layouts.cube_face_uv_to_dir(np.full_like(u, f, dtype=int), u, v)
        faces.append(layouts.sample_image(img, lay, d, filter="bilinear").reshape(n, n, 3))
    rgb = np.stack(faces).astype(np.float32)
    return np.concatenate([rgb, np.ones(rgb.shape[:-1] + (1,), np.float32)], axis=-1)


def build(scene_path: Path, width: int, height: int, cube: int):
    s = tomllib.loads(scene_path.read_text())
    base = scene_path.parent
    tex = gfx.Texture(probe_cube(base / s["probe"]["path"], cube), dim=2,
                      size=(cube, cube, 6), generate_mipmaps=True)
    scene = gfx.Scene()
    scene.add(gfx.Background(None, gfx.BackgroundSkyboxMaterial(map=tex)))
    mats = {m["name"]: m for m in s.get("materials", [])}
    for o in s.get("objects", []):
        m = mats[o["material"]]
        mirror = m.get("reflectivity", 0.0) >= 0.5
        mat = gfx.MeshStandardMaterial(
            color=(1, 1, 1) if mirror else tuple(m.get("diffuse", [0.8] * 3)),
            metalness=1.0 if mirror else 0.0,
            roughness=0.0 if mirror else (0.35 if m.get("shininess") else 1.0),
            env_map=tex)
        if o["shape"] == "sphere":
            geo = gfx.sphere_geometry(o["radius"], 64, 32)
            mesh = gfx.Mesh(geo, mat)
            mesh.local.position = o["center"]
        elif o["shape"] == "plane":
            geo = gfx.plane_geometry(o["size"], o["size"])
            mesh = gfx.Mesh(geo, mat)
            mesh.local.position = o["center"]
            mesh.local.euler_x = -np.pi / 2  # plane_geometry faces +Z; the scene's floors face +Y
        else:
            raise SystemExit(f"{scene_path}: the peer draws spheres and planes only, not {o['shape']!r}")
        scene.add(mesh)
    for li in s.get("lights", []):
        if li["kind"] == "point":
            light = gfx.PointLight(color=tuple(li["color"]), intensity=1.0, decay=0)
            light.local.position = li["position"]
            scene.add(light)
    cam = s["camera"]
    camera = gfx.PerspectiveCamera(cam["fov_y_deg"], width / height)
    camera.local.position = cam["position"]
    camera.look_at(cam["look_at"])
    target = gfx.Texture(dim=2, size=(width, height, 1), format="rgba8unorm")
    renderer = gfx.WgpuRenderer(target, pixel_scale=1, ppaa="none")
    return scene, camera, renderer, target


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", type=Path)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--cube", type=int, default=512, help="env-map face size (the renderer's rule for a 1k probe is 512)")
    ap.add_argument("--png", type=Path, help="also write the last frame here")
    a = ap.parse_args()
    scene, camera, renderer, target = build(a.scene, a.width, a.height, a.cube)
    device = gfx.renderers.wgpu.get_shared().device
    for _ in range(2):  # warm-up: pipelines compile on first use
        renderer.render(scene, camera)
        device._poll_wait()
    times, cpu = [], []
    for i in range(a.frames):
        t0, c0 = time.perf_counter(), time.process_time()
        renderer.render(scene, camera)
        device._poll_wait()
        times.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)  # the process's, every thread
        print(f"\rpygfx frame {i + 1}/{a.frames}", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    if a.png:
        import imageio.v3 as iio
        img = renderer.snapshot()
        iio.imwrite(a.png, np.asarray(img)[..., :3])
    info = device.adapter.info
    print(json.dumps({
        "peer": f"pygfx {gfx.__version__}", "scene": str(a.scene), "width": a.width, "height": a.height,
        "frames": a.frames, "adapter": info.get("device", ""), "frame_ms_median": statistics.median(times),
        "cpu_ms_median": statistics.median(cpu), "frame_ms": sorted(times)}))


if __name__ == "__main__":
    main()
