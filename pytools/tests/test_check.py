"""check: metrics over the (eroded) object mask, JSON + PNG outputs, thresholds -> exit code."""
import json

import numpy as np
from conftest import run_cli, write_scene
from pytools.check import erode, metrics

from pytools import io as pio

SPHERE = {"shape": "sphere", "center": [0.0, 0.0, 0.0], "radius": 1.0, "material": "chalk"}


def test_metrics_definitions():
    r = np.ones((4, 4, 3), np.float32)
    d = r.copy()
    d[0, 0] = 2.0
    m = np.ones((4, 4), bool)
    x = metrics(d, r, m)
    assert np.isclose(x["rmse"], np.sqrt(3 / 48))
    assert np.isclose(x["rel_mean"], (3 * 1 / 1.001) / 48)
    assert np.isclose(x["rel_max"], 1 / 1.001)
    assert np.isclose(x["rel_mse"], 3 / 1.01 / 48)
    assert np.isclose(x["smape"], 3 * 2 / 3.001 / 48)


def test_erode():
    m = np.zeros((9, 9), bool)
    m[2:7, 2:7] = True
    assert erode(m, 1).sum() == 9 and erode(m, 2).sum() == 1 and erode(m, 0).sum() == 25


def test_check_cli_auto_mask_thresholds_and_outputs(tmp_path):
    s = write_scene(tmp_path / "s.toml", color=[0.5, 0.6, 0.7], objects=[SPHERE],
                    camera={"width": 40, "height": 40})
    assert run_cli("reference", s, "--out", tmp_path / "ref.exr").returncode == 0
    ref, extra = pio.read_exr(tmp_path / "ref.exr", extra_channels=True)
    dump = ref.copy()
    dump[~(extra["mask"] > 0)] = 100.0          # the background is never compared
    pio.write_exr(tmp_path / "same.exr", dump)
    r = run_cli("check", tmp_path / "same.exr", tmp_path / "ref.exr", "--max-rel-mean", "1e-6")
    assert r.returncode == 0, r.stdout + r.stderr
    j = json.loads((tmp_path / "same.check.json").read_text())
    assert j["rmse"] == 0 and j["rel_mean"] == 0 and j["pass"] and j["flip"] < 1e-6
    assert j["pixels"] < (extra["mask"] > 0).sum()   # eroded: silhouette excluded
    assert (tmp_path / "same.error.png").stat().st_size > 1000
    # 10 % brighter -> rel_mean 0.1 -> fails a 5 % threshold, exit 1
    pio.write_exr(tmp_path / "bright.exr", ref * 1.1)
    r = run_cli("check", tmp_path / "bright.exr", tmp_path / "ref.exr", "--max-rel-mean", "0.05",
                "--json", tmp_path / "b.json", "--png", tmp_path / "b.png")
    assert r.returncode == 1 and "FAIL" in r.stdout
    j = json.loads((tmp_path / "b.json").read_text())
    assert abs(j["rel_mean"] - 0.1) < 0.002 and not j["pass"] and j["flip"] > 0
    assert (tmp_path / "b.png").is_file()
    # same with the scene's background as the mask source (a reference without mask channel)
    pio.write_exr(tmp_path / "ref_nomask.exr", ref)
    r = run_cli("check", tmp_path / "bright.exr", tmp_path / "ref_nomask.exr", "--scene", s,
                "--max-rel-mean", "0.2")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "bare background" in r.stdout


def test_check_size_mismatch_is_a_clear_error(tmp_path):
    pio.write_exr(tmp_path / "a.exr", np.ones((4, 4, 3)))
    pio.write_exr(tmp_path / "b.exr", np.ones((5, 4, 3)))
    r = run_cli("check", tmp_path / "a.exr", tmp_path / "b.exr")
    assert r.returncode == 2 and "a.exr" in r.stderr and len(r.stderr.strip().splitlines()) == 1
