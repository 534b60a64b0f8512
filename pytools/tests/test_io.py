"""I/O: RGBE (flat + RLE) and EXR round trips, and clear one-line errors for bad files."""
import numpy as np
import pytest
from conftest import asset, run_cli

from pytools import io as pio


def test_hdr_roundtrip_within_rgbe_precision(tmp_path):
    rng = np.random.default_rng(0)
    img = (rng.random((9, 13, 3)) * np.logspace(-3, 4, 13)[None, :, None]).astype(np.float32)
    img[0, 0] = 0
    pio.write_hdr(tmp_path / "a.hdr", img)
    back = pio.read_hdr(tmp_path / "a.hdr")
    assert back.shape == img.shape
    # RGBE keeps 8 mantissa bits of the largest channel: error < 2^-8 of the pixel max
    err = np.abs(back - img).max(axis=-1) / np.maximum(img.max(axis=-1), 1e-30)
    assert err.max() < 1 / 128
    assert back[0, 0].max() == 0


def test_rle_probe_reads_and_is_stable_on_rewrite(tmp_path):
    p = asset("grace.hdr")
    img = pio.read_image(p)
    assert img.shape == (128, 256, 3) and np.isfinite(img).all() and img.max() > 1000
    pio.write_hdr(tmp_path / "g.hdr", img)       # flat RGBE: lossless for RGBE-origin data
    assert np.array_equal(pio.read_hdr(tmp_path / "g.hdr"), img)


def test_tolerant_header_and_odd_lines():
    # st_fagans repeats '#?RADIANCE' on line 2, rooitou has a PRIMARIES line
    for rel in ("st_fagans_interior_1k.hdr", "rooitou_park_1k.hdr"):
        img = pio.read_image(asset(rel))
        assert img.shape == (512, 1024, 3)


def test_exr_roundtrip_and_half_tiled_input(tmp_path):
    rng = np.random.default_rng(1)
    img = rng.random((7, 5, 3)).astype(np.float32) * 100
    pio.write_exr(tmp_path / "a.exr", img, extra={"mask": np.ones((7, 5))})
    back, extra = pio.read_exr(tmp_path / "a.exr", extra_channels=True)
    assert np.array_equal(back, img) and "mask" in extra
    stage, hdr = pio.read_exr(asset("StageEnvLatLong.exr"), with_header=True)
    assert stage.shape == (500, 1000, 3) and stage.dtype == np.float32
    assert "latlong" in str(hdr["envmap"]).lower()


@pytest.mark.parametrize("content,name,needle", [
    (b"hello world", "bad.hdr", "not a Radiance"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_xyze\n\n-Y 2 +X 2\n" + bytes(16), "xyze.hdr",
     "unsupported .hdr pixel format"),
    (b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 16\n\x02\x02\x00\x10\x85", "trunc.hdr",
     "RLE"),
    (b"#?RADIANCE\n\n+X 4 -Y 4\n", "rot.hdr", "unsupported .hdr resolution"),
    (b"\x76\x2f\x31\x01garbage", "bad.exr", "cannot read as OpenEXR"),
    (b"P6 1 1 255\n\0\0\0", "x.ppm", "unsupported image format"),
])
def test_malformed_files_give_one_line_error_exit_2(tmp_path, content, name, needle):
    f = tmp_path / name
    f.write_bytes(content)
    r = run_cli("info", f)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert str(f) in lines[0] and needle in lines[0]
    assert "Traceback" not in r.stderr


def test_missing_file_and_bad_layout_errors(tmp_path):
    r = run_cli("convert", tmp_path / "nope.hdr", "--to", "cube", "--size", "8",
                tmp_path / "o.exr")
    assert r.returncode == 2 and "nope.hdr" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    img = np.ones((10, 7, 3), np.float32)
    pio.write_hdr(tmp_path / "odd.hdr", img)
    r = run_cli("info", tmp_path / "odd.hdr")
    assert r.returncode == 2 and "odd.hdr" in r.stderr and "layout" in r.stderr
    r = run_cli("info", tmp_path / "odd.hdr", "--layout", "spiral")
    assert r.returncode == 2 and "spiral" in r.stderr


def test_every_subcommand_has_help():
    r = run_cli("--help")
    assert r.returncode == 0
    for cmd in ("info", "convert", "lookup", "sh", "prefilter", "reference", "check",
                "irradiance-error"):
        h = run_cli(cmd, "--help")
        assert h.returncode == 0 and "usage" in h.stdout, cmd
