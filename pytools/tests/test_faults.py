"""Faults around the inputs of pytools (docs/reliability.md, "pytools"): special and synthetic
files, bracket and argument bounds, outputs checked before the work, one-line usage errors.
Each case ends in exit 2 and one stderr line naming what is wrong, in bounded time."""
import os
from pathlib import Path

import numpy as np
import pytest
from conftest import run_cli

from pytools import io as pio
from pytools.io import ToolError


def one_line_error(r, needle):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert needle in lines[0], lines[0]
    assert "Traceback" not in r.stderr
    return lines[0]


def png(path: Path, w=8, h=8, value=128):
    from PIL import Image
    Image.fromarray(np.full((h, w, 3), value, np.uint8)).save(path)
    return path


def test_a_file_whose_size_is_a_lie_is_refused_after_one_byte():
    """/proc files report 0 bytes and hold more: refused, not read until memory runs out."""
    lie = Path("/proc/self/status")
    if not lie.exists():
        pytest.skip("no /proc")
    with pytest.raises(ToolError, match="holds more than the 0 bytes its size says"):
        pio.read_input(lie)


def test_a_shooting_list_that_is_a_device_a_pipe_or_huge_is_refused(tmp_path):
    fifo = tmp_path / "list.fifo"
    os.mkfifo(fifo)
    for lst, needle in [("/dev/zero", "not a regular file"), (fifo, "not a regular file"),
                        ("/proc/self/status", "holds more than")]:
        r = run_cli("assemble", "--list", lst, "--out", tmp_path / "o.exr", timeout=20)
        one_line_error(r, needle)
    # a list of more exposures than a bracket has
    img = png(tmp_path / "a.png")
    long = tmp_path / "long.txt"
    long.write_text("".join(f"{img.name} {k + 1}\n" for k in range(10_000)))
    one_line_error(run_cli("assemble", "--list", long, "--out", tmp_path / "o.exr", timeout=20),
                   "more than 64 exposures")
    assert not (tmp_path / "o.exr").exists()


def test_a_bracket_over_the_pixel_budget_is_refused_from_its_headers(tmp_path):
    """Three small PNGs that decode to 10000 x 10000 each: refused before any is decoded."""
    from PIL import Image
    paths = []
    for k in range(3):
        p = tmp_path / f"big{k}.png"
        Image.new("L", (10000, 10000), 100 + 40 * k).save(p, optimize=True)
        paths.append(p)
    assert max(p.stat().st_size for p in paths) < 1 << 20
    r = run_cli("assemble", *paths, "--times", "1", "0.5", "0.25", "--out", tmp_path / "o.exr",
                timeout=60)
    one_line_error(r, "over the budget of 67108864")


@pytest.mark.parametrize("args,needle", [
    (["--samples", "10000000"], "--samples 10000000: expected 1 to 4096"),
    (["--smoothness", "nan"], "--smoothness nan"),
    (["--response-out", "FILE/x.json"], "is not a folder"),
    (["--response-out", "curves.txt"], "unsupported --response-out format"),
    (["--plot", "DIR"], "is a folder or special file"),
])
def test_assemble_checks_every_argument_and_output_before_the_work(tmp_path, args, needle):
    imgs = [png(tmp_path / f"e{k}.png", value=60 + 60 * k) for k in range(3)]
    (tmp_path / "DIR.png").mkdir()
    (tmp_path / "FILE").write_text("a file")
    args = [str(tmp_path / "DIR.png") if x == "DIR" else x for x in args]
    r = run_cli("assemble", *imgs, "--times", "1", "0.5", "0.25", "--out", tmp_path / "o.exr",
                *args, cwd=tmp_path, timeout=60)
    one_line_error(r, needle)
    assert not (tmp_path / "o.exr").exists(), "the output was written before the argument failed"


@pytest.mark.parametrize("times,needle", [("1/0", "expected an exposure time"),
                                          ("inf", "finite exposure time"),
                                          ("-1", "finite exposure time")])
def test_exposure_times_are_finite_and_positive(tmp_path, times, needle):
    img = png(tmp_path / "e.png")
    r = run_cli("assemble", img, "--times", times, "--out", tmp_path / "o.exr", timeout=20)
    line = one_line_error(r, needle)
    assert "--help lists the arguments" in line   # the argparse error, on one line


@pytest.mark.parametrize("args,needle", [
    (["--size", "20000"], "--size 20000: expected 8 to 4096"),
    (["--supersample", "1000"], "--supersample 1000: expected 1 to 8"),
    (["--distance", "nan"], "--distance nan"),
    (["--distance", "inf"], "--distance inf"),
    (["--second-yaw-deg", "nan"], "--second-yaw-deg nan"),
    (["--blob-deg", "0"], "--blob-deg 0.0"),
    (["--size", "4096", "--second", "BALL"], "over the budget of 67108864"),
])
def test_unwrap_numbers_are_checked_before_the_work(tmp_path, args, needle):
    ball = tmp_path / "ball.exr"
    pio.write_image(ball, np.ones((16, 16, 3), np.float32))
    args = [str(ball) if x == "BALL" else x for x in args]
    r = run_cli("unwrap", ball, "--out", tmp_path / "o.exr", *args, timeout=30)
    one_line_error(r, needle)
    assert not (tmp_path / "o.exr").exists()


def test_a_path_with_a_nul_byte_is_a_tool_error():
    """(argv cannot hold one; a script calling pytools can) — it was a ValueError."""
    for call in (lambda: pio.require_file("a\0b.exr"), lambda: pio.check_output("a\0b.exr"),
                 lambda: pio.read_input("a\0b")):
        with pytest.raises(ToolError, match="a path with a NUL byte"):
            call()


def test_an_output_under_a_special_folder_is_refused(tmp_path):
    ball = tmp_path / "ball.exr"
    pio.write_image(ball, np.ones((16, 16, 3), np.float32))
    for out in ["/dev/ibl-test.exr", "/proc/ibl-test.exr"]:
        one_line_error(run_cli("unwrap", ball, "--out", out, timeout=30), "a special folder")
        assert not Path(out).exists()


def test_usage_errors_are_one_line():
    for args, needle in [(["nonsense"], "invalid choice"),
                         (["unwrap"], "required"),
                         (["unwrap", "b.exr", "--out", "o.exr", "--size", "x"], "invalid int value")]:
        one_line_error(run_cli(*args, timeout=20), needle)
