"""The contact sheet of docs/gltf.md: every Khronos sample model of ../shared/assets/gltf-samples
rendered by ibl beside the Khronos sample viewer's own screenshot of it.

Needs the development assets (../shared/assets, not shipped). Each model is framed from its
bounds (frame.json `gltf.bounds` of a first, tiny render): the bounding sphere seen from the
front (+Z), a little above, under the St Fagans probe at the renderer's defaults.

    .venv/bin/python scripts/gltf_contact_sheet.py [--ibl target/debug/ibl]
"""
import argparse
import json
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from PIL import Image, ImageDraw

REPO = Path(__file__).resolve().parents[1]
SAMPLES = REPO.parent / "shared" / "assets" / "gltf-samples"
PROBE = REPO / "assets" / "probes" / "st_fagans_interior_1k.hdr"
CELL = 192
FOV = 35.0


def model_file(folder: Path):
    for sub in ("glTF-Binary", "glTF"):
        files = sorted((folder / sub).glob("*.gl*")) if (folder / sub).is_dir() else []
        if files:
            return files[0]
    return None


def scene_text(model: Path, position, look_at, near, far, size) -> str:
    return f"""[camera]
position = {list(position)}
look_at = {list(look_at)}
fov_y_deg = {FOV}
width = {size}
height = {size}
near = {near}
far = {far}

[probe]
path = "{PROBE}"

[[objects]]
shape = "gltf"
path = "{model}"
"""


def render(ibl: str, scene: str, out: Path):
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.toml").write_text(scene)
    t = time.perf_counter()
    r = subprocess.run([ibl, "render", str(out / "scene.toml"), "--out", str(out)], capture_output=True, text=True)
    warnings = [l for l in r.stderr.splitlines() if l.startswith("warning:")]
    if r.returncode != 0:
        return None, warnings + [l for l in r.stderr.splitlines() if l.startswith("error")], time.perf_counter() - t
    return json.loads((out / "frame.json").read_text()), warnings, time.perf_counter() - t


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ibl", default=str(REPO / "target" / "debug" / "ibl"))
    p.add_argument("--out", default=str(REPO / "docs" / "images" / "gltf_contact_sheet.png"))
    p.add_argument("--json", default=str(REPO / "docs" / "experiments" / "gltf_contact_sheet.json"))
    a = p.parse_args()
    if not SAMPLES.is_dir():
        sys.exit(f"error: {SAMPLES}: the development assets are not beside the repository")
    folders = sorted(f for f in SAMPLES.iterdir() if f.is_dir() and model_file(f))
    rows, cells = [], []
    work = Path(tempfile.mkdtemp(prefix="ibl-contact-"))
    for i, f in enumerate(folders):
        model = model_file(f)
        first, _, _ = render(a.ibl, scene_text(model, [0, 0, 10], [0, 0, 0], 0.01, 1e6, 32), work / f.name / "bounds")
        if first is None or not first.get("gltf"):
            lo, hi = [-1, -1, -1], [1, 1, 1]
        else:
            lo, hi = first["gltf"][0]["bounds"]
        c = [(l + h) / 2 for l, h in zip(lo, hi)]
        r = max(1e-6, 0.5 * math.dist(lo, hi))
        d = r / math.sin(math.radians(FOV / 2)) * 1.05
        view = [0.0, 0.25, 1.0]
        n = math.hypot(*view)
        eye = [c[k] + d * view[k] / n for k in range(3)]
        info, warnings, secs = render(a.ibl, scene_text(model, eye, c, max(d - 2 * r, d * 1e-4), d + 2 * r, CELL),
                                      work / f.name / "frame")
        ours = Image.open(work / f.name / "frame" / "frame.png").convert("RGB") if info else Image.new("RGB", (CELL, CELL))
        shots = sorted((f / "screenshot").glob("screenshot*.*"))
        theirs = Image.open(shots[0]).convert("RGB") if shots else Image.new("RGB", (CELL, CELL))
        theirs.thumbnail((CELL, CELL))
        cells.append((f.name, ours, theirs))
        rows.append({"model": f.name, "file": str(model.relative_to(SAMPLES)), "ok": info is not None,
                     "warnings": warnings, "seconds": round(secs, 2),
                     "report": info["gltf"][0] if info and info.get("gltf") else None})
        print(f"[{i + 1}/{len(folders)}] {f.name}: {'ok' if info else 'failed'} {secs:.1f} s"
              + (f" ({'; '.join(warnings)})" if warnings else ""), file=sys.stderr, flush=True)
    per_row = 4
    label = 16
    sheet = Image.new("RGB", (per_row * 2 * CELL, math.ceil(len(cells) / per_row) * (CELL + label)), "white")
    draw = ImageDraw.Draw(sheet)
    for k, (name, ours, theirs) in enumerate(cells):
        x, y = (k % per_row) * 2 * CELL, (k // per_row) * (CELL + label)
        sheet.paste(ours, (x, y + label))
        sheet.paste(theirs, (x + CELL + (CELL - theirs.width) // 2, y + label + (CELL - theirs.height) // 2))
        draw.text((x + 4, y + 2), f"{name}: ibl | Khronos", fill="black")
    sheet.save(a.out)
    Path(a.json).write_text(json.dumps(rows, indent=1) + "\n")
    print(f"wrote {a.out} and {a.json}", file=sys.stderr)


if __name__ == "__main__":
    main()
