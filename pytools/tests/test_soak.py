"""The soak driver (docs/reliability.md, "Soak"): its arithmetic, and short runs of both parts
(the documented figures come from the full run: 10,000 frames and 10 minutes of the app)."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pytools import soak
from pytools.io import ToolError

ROOT = Path(__file__).resolve().parents[2]
IBL = Path(os.environ.get("IBL_BIN", ROOT / "target" / "debug" / "ibl"))


def test_growth_and_slope_are_measured_after_the_warm_up():
    r = soak.Run("x", [])
    # 100 samples: the first 10 (the warm-up) climb to 100 MiB, then flat with one 3 MiB bump
    r.samples = [[t, min(12.0 * t, 100.0)] for t in range(10)] + \
                [[t, 103.0 if t == 50 else 100.0] for t in range(10, 100)]
    r.warmup_share = 0.1
    r.summarise()
    assert r.warm_mib == 100.0 and r.growth_mib == pytest.approx(3.0)
    assert abs(r.slope_mib_per_min) < 0.1
    # a leak of 1 MiB a second shows as 60 MiB a minute
    r.samples = [[t, 50.0 + t] for t in range(100)]
    r.summarise()
    assert r.slope_mib_per_min == pytest.approx(60.0) and r.growth_mib == pytest.approx(90.0)
    # a short run's warm-up is at least its start-up ramp: a climb over the first 2 s (0.1 s
    # samples, 10 % would be 0.6 s) is warm-up, not growth
    r.samples = [[0.1 * i, min(100.0, 10.0 * i) + (0.5 if i == 40 else 0.0)] for i in range(60)]
    r.summarise()
    assert r.warmup_samples() == 21 and r.warm_mib == 100.0 and r.growth_mib == pytest.approx(0.5)
    r.samples = [[0, 1.0]]
    with pytest.raises(ToolError, match="only 1 memory samples"):
        r.summarise()


def test_a_short_soak_of_both_parts_runs_and_holds_its_memory(tmp_path):
    assert IBL.is_file(), f"renderer not built at {IBL} (scripts/test.sh builds it)"
    assert shutil.which("Xvfb") is not None, "Xvfb not installed (scripts/setup.sh installs it)"
    out = tmp_path / "soak"
    r = subprocess.run([sys.executable, "-m", "pytools", "soak", "--frames", "300", "--size", "32",
                        "--app-minutes", "0.6", "--out", str(out), "--max-growth-mib", "64",
                        "--ibl", str(IBL)], capture_output=True, text=True, cwd=ROOT,
                       timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    doc = json.loads((out / "soak.json").read_text())
    frames, app = doc["runs"]
    assert frames["name"] == "frames" and frames["returncode"] == 0
    assert len(frames["samples"]) >= 4 and frames["warm_mib"] > 10
    # the app quit by itself at the end of a pass once the stop file existed (exit 0), after
    # the 36 s asked (its 20 s warm-up, soak.APP_WARMUP_MIN_S, and as long again after it) and
    # within a couple of passes of the tour
    assert app["returncode"] == 0 and 36 <= app["seconds"] < 140, app
    assert (out / "app" / "dump" / "frame.png").is_file()   # the tour's save_dump ran
    assert (out / "soak.png").stat().st_size > 10_000
