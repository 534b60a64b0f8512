"""The mirror-ring benchmark (docs/benchmarks.md, "Captures that grow with the scene"): n mirror
spheres in a ring around a chalk sphere that orbits inside it, on a ground plane, 640x360 at the
renderer's defaults; `ibl bench` per n, median frame time. Usage:

    .venv/bin/python scripts/mirror_ring.py [--ibl target/debug/ibl] [--frames 20] [--out out/mirror_ring]
"""
import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def scene(n: int) -> str:
    out = [f"""[camera]
position = [0.0, 4.0, 7.5]
look_at = [0.0, 0.3, 0.0]
fov_y_deg = 40.0
width = 640
height = 360

[probe]
path = "{REPO / 'assets' / 'probes' / 'st_fagans_interior_1k.hdr'}"

[[materials]]
name = "mirror"
diffuse = [0.0, 0.0, 0.0]
reflectivity = 1.0

[[materials]]
name = "chalk"
diffuse = [0.8, 0.8, 0.8]
lighting = "lambert"

[[objects]]
name = "ground"
shape = "plane"
center = [0.0, 0.0, 0.0]
normal = [0.0, 1.0, 0.0]
size = 12.0
material = "chalk"

[[objects]]
name = "orbiter"
shape = "sphere"
center = [1.2, 0.4, 0.0]
radius = 0.4
material = "chalk"
animation = {{ kind = "orbit", center = [0.0, 0.4, 0.0], axis = [0.0, 1.0, 0.0], period_s = 6.0 }}
"""]
    for k in range(n):
        a = 2 * math.pi * k / n
        out.append(f"""
[[objects]]
name = "mirror{k}"
shape = "sphere"
center = [{3.0 * math.cos(a):.4f}, 0.5, {3.0 * math.sin(a):.4f}]
radius = 0.5
material = "mirror"
""")
    return "".join(out)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--ibl", default=str(REPO / "target" / "debug" / "ibl"))
    p.add_argument("--frames", type=int, default=20)
    p.add_argument("--out", default=str(REPO / "out" / "mirror_ring"))
    p.add_argument("--counts", default="1,2,4,8,16")
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for n in (int(x) for x in a.counts.split(",")):
        path = out / f"ring{n}.toml"
        path.write_text(scene(n))
        js = out / f"ring{n}.json"
        r = subprocess.run([a.ibl, "bench", str(path), "--frames", str(a.frames), "--json", str(js)],
                           capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"ibl bench {path}: {r.stderr.strip()}")
        j = json.loads(js.read_text())
        ms = j["frame_ms"]["median"]
        passes = {k: v["median"] for k, v in j.get("passes", {}).items()} if isinstance(j.get("passes"), dict) else {}
        faces = (j.get("capture_faces_rendered"), j.get("capture_faces_kept"))
        rows.append({"mirrors": n, "frame_ms": ms, "capture_faces_ms": passes.get("capture_faces"),
                     "faces_rendered_kept": faces})
        cf = passes.get("capture_faces") or 0.0
        print(f"{n:2d} mirrors: {ms:7.1f} ms a frame (capture faces {cf:.1f} ms; faces rendered, kept: {faces})",
              flush=True)
    (out / "results.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
