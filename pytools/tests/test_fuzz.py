"""pytools' readers under hostile input (docs/reliability.md): the CI-sized fuzz run of every
reader, and a regression test for each failure the fuzzer found."""
import json
import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pytools import fuzz
from pytools.io import ToolError, read_exr, read_hdr, write_exr
from pytools.scene import load_glb, load_scene
from pytools.sh import read_sh_json

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("parser", sorted(fuzz.PARSERS))
def test_the_ci_fuzz_run_ends_without_a_failure(parser):
    # a subprocess: a crash in a C decoder (OpenEXR) fails this test instead of killing pytest
    r = subprocess.run([sys.executable, "-m", "pytools", "fuzz", "--parsers", parser,
                        "--cases", "300", "--seed", "1"], capture_output=True, text=True,
                       cwd=ROOT, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"fuzz {parser}: 300 cases" in r.stdout


def test_the_mutations_are_deterministic_and_change_the_input():
    seed = fuzz._sh_seed(1)
    runs = [[fuzz.mutate(fuzz.Rng(fuzz.case_seed(1, c)), seed, True) for c in range(50)]
            for _ in range(2)]
    assert runs[0] == runs[1]
    assert sum(m != seed for m in runs[0]) >= 45


def test_a_reader_that_raises_anything_but_a_tool_error_is_reported(monkeypatch):
    def broken(data, tmp):
        raise IndexError("list index out of range")
    monkeypatch.setitem(fuzz.PARSERS, "sh_json",
                        fuzz.Parser("sh_json", broken, fuzz.PARSERS["sh_json"].seeds, True))
    r = fuzz.run("sh_json", 5)
    assert len(r.failures) == 5 and "IndexError" in r.failures[0]


def test_a_scene_file_that_is_not_utf8_is_one_tool_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_bytes((ROOT / "assets/default.toml").read_bytes()[:40] + b"\x80\xff\n")
    with pytest.raises(ToolError, match="not valid UTF-8"):
        load_scene(p)


def _glb(js: dict, binary: bytes = b"") -> bytes:
    j = json.dumps(js).encode()
    j += b" " * (-len(j) % 4)
    binary += b"\0" * (-len(binary) % 4)
    chunks = struct.pack("<II", len(j), 0x4E4F534A) + j
    if binary:
        chunks += struct.pack("<II", len(binary), 0x004E4942) + binary
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def _triangle_doc(nodes):
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    return {"asset": {"version": "2.0"}, "buffers": [{"byteLength": len(pos)}],
            "bufferViews": [{"buffer": 0, "byteLength": len(pos)}],
            "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
            "nodes": nodes, "scenes": [{"nodes": [0]}]}, pos


def test_a_glb_whose_json_chunk_is_not_json_is_one_tool_error(tmp_path):
    p = tmp_path / "bad.glb"
    p.write_bytes(b"glTF" + struct.pack("<II", 2, 12 + 8 + 4) + struct.pack("<II", 4, 0x4E4F534A)
                  + b"{\x80 ]")
    with pytest.raises(ToolError, match="not valid JSON"):
        load_glb(p)


def test_a_node_graph_that_doubles_each_level_is_refused_before_it_is_walked(tmp_path):
    depth = 40   # 2^40 instances: walking it would never end
    nodes = [{"children": [k + 1, k + 1]} for k in range(depth)] + [{"mesh": 0}]
    js, pos = _triangle_doc(nodes)
    p = tmp_path / "dag.glb"
    p.write_bytes(_glb(js, pos))
    with pytest.raises(ToolError, match="over the scene's limit"):
        load_glb(p)
    # the same graph without the doubling loads: the count is not a blanket refusal
    js["nodes"] = [{"children": [k + 1]} for k in range(depth)] + [{"mesh": 0}]
    p.write_bytes(_glb(js, pos))
    assert len(load_glb(p).faces) == 1


def test_a_cycle_or_an_index_past_the_array_is_one_tool_error(tmp_path):
    p = tmp_path / "bad.glb"
    for nodes, what in [([{"children": [0], "mesh": 0}], "deeper than"),
                        ([{"children": [7]}], "malformed glTF"),
                        ([{"mesh": 0, "children": [-1]}], "not a node")]:
        js, pos = _triangle_doc(nodes)
        p.write_bytes(_glb(js, pos))
        with pytest.raises(ToolError, match=what):
            load_glb(p)


def test_indices_past_the_vertices_and_nan_positions_are_refused(tmp_path):
    js, pos = _triangle_doc([{"mesh": 0}])
    idx = np.array([0, 1, 5], np.uint16).tobytes() + b"\0\0"
    js["bufferViews"].append({"buffer": 0, "byteOffset": len(pos), "byteLength": 6})
    js["accessors"].append({"bufferView": 1, "componentType": 5123, "count": 3, "type": "SCALAR"})
    js["meshes"][0]["primitives"][0]["indices"] = 1
    js["buffers"][0]["byteLength"] = len(pos) + len(idx)
    p = tmp_path / "bad.glb"
    p.write_bytes(_glb(js, pos + idx))
    with pytest.raises(ToolError, match="not triangles of its 3 vertices"):
        load_glb(p)
    nan = np.array([[0, 0, 0], [np.nan, 0, 0], [0, 1, 0]], np.float32).tobytes()
    js, _ = _triangle_doc([{"mesh": 0}])
    p.write_bytes(_glb(js, nan))
    with pytest.raises(ToolError, match="NaN or infinite"):
        load_glb(p)


def test_a_corrupt_exr_chunk_is_an_error_with_the_decoders_reason(tmp_path):
    p = tmp_path / "ok.exr"
    write_exr(p, np.ones((32, 64, 3), np.float32))
    data = bytearray(p.read_bytes())
    data[-40:-20] = b"\xff" * 20          # inside the last chunk's compressed pixels
    bad = tmp_path / "bad.exr"
    bad.write_bytes(bytes(data))
    with pytest.raises(ToolError, match=r"bad.exr: cannot read as OpenEXR: .+") as e:
        read_exr(bad)
    assert "\n" not in str(e.value)
    assert read_exr(p).shape == (32, 64, 3)


def test_special_files_directories_and_empty_paths_are_refused(tmp_path):
    fifo = tmp_path / "pipe.exr"
    os.mkfifo(fifo)
    for reader in (read_exr, read_hdr, load_glb, read_sh_json, load_scene):
        for path, what in [("/dev/zero", "not a regular file"), (str(fifo), "not a regular file"),
                           (str(tmp_path), "is a directory"), ("", "empty path")]:
            with pytest.raises(ToolError, match=what):
                reader(path)


def test_a_channel_name_with_a_newline_is_named_on_one_line(tmp_path):
    # found by the long run (exr case 12176, seed 3): the name was printed as it is
    import OpenEXR
    p = tmp_path / "odd.exr"
    chans = {"\n": np.ones((4, 4), np.float32), "G": np.ones((4, 4), np.float32)}
    with OpenEXR.File({"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage},
                      chans) as f:
        f.write(str(p))
    with pytest.raises(ToolError, match=r"has \\n, G|has G, \\n") as e:
        read_exr(p)
    assert "\n" not in str(e.value)
