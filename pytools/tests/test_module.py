"""The renderer in process (`import ibl`, python/, docs/python.md) against the CLI it wraps: the
same bits for every shipped scene, the CLI's messages for bad scenes, memory that does not grow
over 1,000 frames, and two renderers in one process."""
import json
import os
import subprocess
import sys
from pathlib import Path

import ibl
import numpy as np
import pytest
import tomllib

from conftest import ASSETS, REPO
from pytools import io

IBL = os.environ.get("IBL_BIN", str(REPO / "target" / "debug" / "ibl"))
SIZE = (96, 54)
SCENES = sorted(p.name for p in ASSETS.glob("*.toml"))

# frame.json keys that are measurements of this run, not of the frame
TIMINGS = {"timing", "passes", "setup_passes", "frame_ms", "total_ms", "gpu_ms", "wall_ms", "timing_source"}


def cli(*args):
    return subprocess.run([IBL, *map(str, args)], capture_output=True, text=True, timeout=600)


def without_timings(v):
    if isinstance(v, dict):
        return {k: without_timings(x) for k, x in v.items() if k not in TIMINGS and not k.endswith("_ms")}
    if isinstance(v, list):
        return [without_timings(x) for x in v]
    return v


def drop_bake_run(report):
    """Leave out of a bake report what says how this run came by it (baked, cached, rebuilt)."""
    if isinstance(report, dict):
        for k in ("source", "seconds", "cache_rejected"):
            report.pop(k, None)
        for v in report.values():
            drop_bake_run(v)


def test_the_shipped_scenes_are_listed():
    assert len(SCENES) >= 6 and "default.toml" in SCENES


@pytest.mark.parametrize("name", SCENES)
def test_the_module_writes_what_the_cli_writes(name, tmp_path):
    scene = ASSETS / name
    r = cli("render", scene, "--out", tmp_path / "cli", "--width", SIZE[0], "--height", SIZE[1])
    assert r.returncode == 0, r.stderr
    with ibl.Renderer(ibl.Scene.load(scene), size=SIZE) as renderer:
        frame = renderer.render()
        frame.save(tmp_path / "module")
    for f in ("frame.exr", "post.exr", "frame.png"):
        a, b = (tmp_path / "cli" / f).read_bytes(), (tmp_path / "module" / f).read_bytes()
        assert a == b, f"{name}: {f} differs"
    ja = json.loads((tmp_path / "cli" / "frame.json").read_text())
    jb = json.loads((tmp_path / "module" / "frame.json").read_text())
    # a bake the CLI made is a cache the module finds: the same visibility, another source
    for j in (ja, jb):
        for k in ("occlusion", "local_light"):
            drop_bake_run(j.get(k))
    assert without_timings(ja) == without_timings(jb)
    passes = [[p["pass"] for p in j["timing"]["frame_passes"]] for j in (ja, jb)]
    assert passes[0] == passes[1]
    # the arrays are the files' pixels
    assert frame.hdr.shape == (SIZE[1], SIZE[0], 3) and frame.hdr.dtype == np.float32
    np.testing.assert_array_equal(frame.hdr, io.read_exr(tmp_path / "cli" / "frame.exr"))
    np.testing.assert_array_equal(frame.post, io.read_exr(tmp_path / "cli" / "post.exr"))
    srgb = np.where(frame.post <= 0.0031308, 12.92 * frame.post, 1.055 * np.clip(frame.post, 0, 1) ** (1 / 2.4) - 0.055)
    assert frame.display.dtype == np.uint8
    assert np.abs(frame.display - np.round(255 * np.clip(srgb, 0, 1))).max() <= 1


def error_cases():
    cases = tomllib.loads((REPO / "tests" / "scene_cases" / "errors.toml").read_text())["case"]
    return [pytest.param(c, id=c["name"]) for c in cases]


@pytest.mark.parametrize("case", error_cases())
def test_a_bad_scene_raises_the_cli_message(case, tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(case["scene"])
    r = cli("check", path)
    assert r.returncode != 0
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    with pytest.raises(ibl.Error) as e:
        ibl.Renderer(ibl.Scene.load(path), size=(8, 8))
    assert str(e.value) == line[len("error: "):]
    assert "\n" not in str(e.value)


def test_missing_files_and_bad_values_raise_one_line_errors(tmp_path):
    with pytest.raises(ibl.Error, match="nope.toml"):
        ibl.Scene.load(tmp_path / "nope.toml")
    scene = ibl.Scene.load(ASSETS / "default.toml")
    with pytest.raises(ibl.Error, match="msaa"):
        scene.set("render.msaa", 3)
    assert "msaa" not in " ".join(scene.sets), "a refused override is not kept"
    with pytest.raises(ibl.Error, match="size"):
        ibl.Renderer(scene, size=(0, 10))
    with pytest.raises(ibl.Error, match="not a scene table"):
        ibl.Scene.from_dict([1, 2])  # type: ignore[arg-type]


def small_scene(colour):
    return ibl.Scene.from_dict({
        "camera": {"position": [0.0, 0.0, 4.0], "look_at": [0.0, 0.0, 0.0], "fov_y_deg": 35.0,
                   "width": 32, "height": 32},
        "probe": {"color": colour},
        "render": {"msaa": 1},
        "post": {"bloom": False},
        "materials": [{"name": "chalk", "diffuse": [0.8, 0.8, 0.8]}],
        "objects": [{"shape": "sphere", "radius": 1.0, "material": "chalk"}],
    })


def test_two_renderers_in_one_process_keep_their_own_scenes():
    with ibl.Renderer(small_scene([1.0, 0.2, 0.2])) as red, ibl.Renderer(small_scene([0.2, 0.2, 1.0])) as blue:
        for _ in range(3):
            r, b = red.render().hdr[16, 16], blue.render().hdr[16, 16]
            assert r[0] > 2 * r[2] and b[2] > 2 * b[0], (r, b)


def test_overrides_and_updates_change_the_frame():
    scene = small_scene([1.0, 1.0, 1.0])
    with ibl.Renderer(scene) as r:
        before = r.render(0).hdr[16, 16].copy()
        r.update("probe.intensity", 2.0)
        after = r.render(0).hdr[16, 16]
        np.testing.assert_allclose(after, 2 * before, rtol=1e-3)
        hdr = r.render(0)
        r.update("post.ev", 2.0)  # the post chain alone: the HDR frame stays, the display brightens
        brighter = r.render(0)
        np.testing.assert_array_equal(brighter.hdr, hdr.hdr)
        assert brighter.post[16, 16].mean() > 1.2 * hdr.post[16, 16].mean()  # (tone mapped)
        assert "ev = 2.0" in r.scene.to_toml()
        r.update({"post.ev": 0.0, "probe.intensity": 1.0})  # several keys, one reload
        np.testing.assert_allclose(r.render(0).hdr[16, 16], before, rtol=1e-3)
    assert "intensity = 2.0" in scene.set("probe.intensity", 2.0).to_toml()


def _same_frame(a, b, what):
    np.testing.assert_array_equal(a.hdr, b.hdr, err_msg=what)
    np.testing.assert_array_equal(a.display, b.display, err_msg=what)
    def strip(info):  # less the timings, and whether a bake was traced or read back
        info = {k: v for k, v in info.items() if k != "timing"}
        bake = json.loads(json.dumps(info.get("occlusion")))
        for report in [bake, (bake or {}).get("local_light")]:
            for k in ["source", "seconds"]:
                (report or {}).pop(k, None)
        return {**info, "occlusion": bake}
    assert strip(a.info) == strip(b.info), what


def test_an_update_renders_as_a_new_renderer_of_the_changed_scene():
    # pbr spheres that see each other through their captures (whose history an update must
    # forget), and the animated scene a few frames in: after each update the next frame is
    # what a new Renderer of the changed scene renders first, bit for bit, whether the change
    # was taken in place or rebuilt
    for path, frames_before in [(ASSETS / "frontier/pbr_pair.toml", 2), (ASSETS / "dynamic.toml", 5)]:
        scene = ibl.Scene.load(path)
        with ibl.Renderer(scene, size=(48, 32)) as r:
            for _ in range(frames_before):
                r.render()
            for change, how in [({"materials[0].base_color": [0.9, 0.3, 0.2]}, "in place"),
                                ({"camera.fov_y_deg": 50.0, "post.ev": 1.0}, "in place"),
                                ({"render.msaa": 1}, "rebuilt"),
                                ({"probe.intensity": 1.5}, "rebuilt")]:
                r.update(change)
                assert r.last_update == how, (path.name, change, r.last_update)
                got = r.render()
                with ibl.Renderer(r.scene, size=(48, 32)) as fresh:
                    _same_frame(got, fresh.render(), f"{path.name} {change}")
                r.render()


def rss_mib():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise AssertionError("no VmRSS")


def test_a_thousand_frames_do_not_grow_the_process():
    # the soak's rule (docs/reliability.md, "Soak"): after a 10 % warm-up, the resident set may
    # grow by at most 16 MiB; the dynamic scene (moving balls, a live capture), read back
    with ibl.Renderer(ibl.Scene.load(ASSETS / "dynamic.toml"), size=(64, 64)) as r:
        samples = []
        for i, frame in enumerate(r.frames(1000)):
            assert frame.hdr.shape == (64, 64, 3)
            if i % 20 == 0:
                samples.append(rss_mib())
    warm = samples[len(samples) // 10]
    growth = max(samples[len(samples) // 10:]) - warm
    assert growth <= 16, f"RSS grew {growth:.1f} MiB after warm-up: {samples}"


def test_bake_and_schema_answer_as_the_cli():
    schema = ibl.schema()
    r = cli("schema")
    assert schema == json.loads(r.stdout)
    report = ibl.bake(ibl.Scene.load(ASSETS / "occlusion.toml"))
    assert report["vertices"] > 0 and 0 < report["mean_visibility"] <= 1


def test_the_example_runs_and_the_docs_show_it(tmp_path):
    example = REPO / "examples" / "python" / "sweep.py"
    docs = (REPO / "docs" / "python.md").read_text()
    assert example.read_text() in docs, "docs/python.md shows another version of the example"
    r = subprocess.run([sys.executable, str(example), "--out", str(tmp_path / "sweep.png"),
                        "--size", "64", "36", "--frames", "2"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "sweep.png").stat().st_size > 1000
    errors = [float(l.split("error ")[1].split(" %")[0]) for l in r.stdout.splitlines() if "median error" in l]
    assert len(errors) == 6 and errors[0] > errors[-1], r.stdout


def test_stages_are_the_clis_dump_stages(tmp_path):
    scene = ASSETS / "default.toml"
    r = cli("render", scene, "--out", tmp_path / "cli", "--width", 64, "--height", 36, "--dump-stages")
    assert r.returncode == 0, r.stderr
    with ibl.Renderer(ibl.Scene.load(scene), size=(64, 36), stages=True) as renderer:
        frame = renderer.render()
        frame.save(tmp_path / "module")
    stages = frame.stages
    assert stages and all(a.dtype == np.float32 and a.shape[2] == 4 for a in stages.values())
    cli_files = sorted(p.name for p in (tmp_path / "cli").iterdir())
    assert cli_files == sorted(p.name for p in (tmp_path / "module").iterdir())
    for name in cli_files:
        if name.endswith(".exr"):
            assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "module" / name).read_bytes(), name


def load_cases(tmp_path):
    """tests/cli.rs's bad inputs that pass the parser and fail at load: (name, scene file)."""
    pisa = ASSETS / "probes" / "pisa.hdr"
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(pisa.read_bytes()[: pisa.stat().st_size // 3])
    garbage = tmp_path / "garbage.exr"
    garbage.write_bytes(bytes([0x76, 0x2F, 0x31, 0x01, 2, 0, 0, 0]) + bytes((i * 2654435761 >> 24) & 255 for i in range(4000)))
    (tmp_path / "mask.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    base = ('[camera]\nposition = [0.0, 0.0, 4.0]\nlook_at = [0.0, 0.0, 0.0]\nfov_y_deg = 35.0\n'
            'width = {w}\nheight = {h}\n[probe]\npath = "{probe}"\n{probe_extra}\n'
            '[[materials]]\nname = "m"\n[[objects]]\nshape = "sphere"\nradius = 1.0\nmaterial = "m"\n{extra}')
    cases = {
        "missing probe": dict(probe="does_not_exist.hdr"),
        "truncated probe": dict(probe=cut),
        "garbage exr": dict(probe=garbage),
        "wrong layout": dict(probe=pisa, probe_extra='layout = "cross"'),
        "ambiguous square probe": dict(probe=ASSETS / "probes" / "rnl_probe.hdr"),
        "missing prefiltered folder": dict(probe=pisa, probe_extra='prefiltered = "no_such_folder"'),
        "broken vignette image": dict(probe=pisa, extra='[post]\nvignette_image = "mask.png"\n'),
        "absurd image size": dict(probe=pisa, w=16000, h=16000),
    }
    out = []
    for name, c in cases.items():
        path = tmp_path / (name.replace(" ", "_") + ".toml")
        path.write_text(base.format(**{"w": 96, "h": 64, "probe_extra": "", "extra": "", **c}))
        out.append((name, path))
    return out


def test_load_errors_raise_the_cli_message(tmp_path):
    for name, path in load_cases(tmp_path):
        r = cli("render", path, "--out", tmp_path / "out")
        assert r.returncode != 0, name
        line = r.stderr.strip().splitlines()[-1]
        assert line.startswith("error: "), (name, r.stderr)
        with pytest.raises(ibl.Error) as e:
            ibl.Renderer(ibl.Scene.load(path)).render()
        assert str(e.value) == line[len("error: "):], name
    assert not (tmp_path / "out" / "frame.exr").exists()
