"""Filament (through the `filly` package, headless EGL on llvmpipe) drawing DamagedHelmet as
`docs/images/damaged_helmet.toml` frames it: the same camera, 1280×720, 4× MSAA, under the
St Fagans probe as its image-based light. One line of JSON: the median wall-clock frame
(render + finish, so that each frame is complete, as `ibl bench` waits for each).

    python3 -m venv .venv-filly && .venv-filly/bin/pip install filly
    .venv-filly/bin/python scripts/peer_filly.py MODEL.glb PROBE.hdr [--frames N]
"""
import argparse
import json
import time

import filly
import numpy as np


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model")
    p.add_argument("probe")
    p.add_argument("--width", type=int, default=1280)
    p.add_argument("--height", type=int, default=720)
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--msaa", type=int, default=4)
    a = p.parse_args()
    with filly.Renderer() as r:
        scene = r.create_scene()
        scene.load(a.model)
        scene.environment = r.load_environment(a.probe)
        scene.msaa = a.msaa
        cam = r.create_camera()
        cam.set_perspective(fov_y_deg=38.0)
        cam.position = (2.4, 0.5, 1.9)
        cam.look_at((0.0, 0.0, 0.0))
        scene.camera = cam
        target = r.create_render_target(width=a.width, height=a.height)
        for _ in range(3):
            r.render(scene, target)
        r.finish()
        times = []
        for _ in range(a.frames):
            t = time.perf_counter()
            r.render(scene, target)
            r.finish()
            times.append((time.perf_counter() - t) * 1e3)
        print(json.dumps({"peer": "filament (filly %s)" % getattr(filly, "__version__", "?"), "msaa": scene.msaa,
                          "frame_ms_median": float(np.median(times)), "frame_ms_p10": float(np.percentile(times, 10)),
                          "frame_ms_p90": float(np.percentile(times, 90)), "frames": a.frames}))


if __name__ == "__main__":
    main()
