"""pytools.ibl_cli, the one way pytools runs the renderer: its failures are ToolErrors carrying
the renderer's own message and naming the subcommand; its successes give the output back.

The binary: $IBL_BIN, else <repo>/target/debug/ibl (test_renderer.ibl_bin)."""
import json
import re
from pathlib import Path

import pytest
from test_renderer import REPO, ibl_bin

from pytools import ibl_cli
from pytools.io import ToolError


def test_a_failing_subcommand_raises_the_renderers_message(tmp_path):
    missing = tmp_path / "nowhere.toml"
    with pytest.raises(ToolError) as ei:
        ibl_cli.render(ibl_bin(), missing, tmp_path / "out", timeout=120)
    msg = str(ei.value)
    # names the scene, then the subcommand, then what the renderer said on stderr
    assert msg.startswith(f"{missing}: ibl render failed: "), msg
    assert "no such file" in msg and msg.count(str(missing)) == 2, msg
    with pytest.raises(ToolError, match=r"ibl bench failed: .*no such file"):
        ibl_cli.bench(ibl_bin(), missing, 2, tmp_path / "bench.json", timeout=120)


def test_check_false_leaves_the_exit_status_to_the_caller(tmp_path):
    r = ibl_cli.run(ibl_bin(), "check", tmp_path / "nowhere.toml", check=False, timeout=120)
    assert r.returncode != 0 and "no such file" in r.stderr


def test_a_good_call_returns_its_stdout():
    r = ibl_cli.run(ibl_bin(), "schema", timeout=120)
    assert r.returncode == 0
    schema = json.loads(r.stdout)
    assert "ibl schema" in schema["generated_by"], schema.get("generated_by")


def test_find_takes_the_given_binary_else_fails_in_one_line(tmp_path, monkeypatch):
    assert ibl_cli.find(ibl_bin()) == Path(ibl_bin())
    monkeypatch.setenv("IBL_BIN", str(ibl_bin()))
    assert ibl_cli.find() == Path(ibl_bin())
    with pytest.raises(ToolError, match="renderer binary not found"):
        ibl_cli.find(tmp_path / "no-ibl")


def test_a_renderer_that_cannot_start_or_hangs_is_a_tool_error(tmp_path):
    not_exec = tmp_path / "ibl"
    not_exec.write_text("not a program\n")
    with pytest.raises(ToolError, match="cannot run the renderer"):
        ibl_cli.run(not_exec, "schema")
    slow = tmp_path / "slow-ibl"
    slow.write_text("#!/bin/sh\nexec sleep 30\n")   # exec: the timeout kills the sleep itself
    slow.chmod(0o755)
    with pytest.raises(ToolError, match=r"ibl render did not finish in 0\.5 s"):
        ibl_cli.run(slow, "render", "x.toml", timeout=0.5)


def test_no_tool_runs_the_renderer_by_hand():
    """Every call of the binary goes through ibl_cli (one error convention, one lookup)."""
    by_hand = re.compile(r"(subprocess\.(run|Popen|call|check_output)\(\s*\[\s*str\(ibl\)"
                         r"|\[\s*str\(ibl\)\s*,)")
    src = REPO / "pytools" / "pytools"
    offenders = [str(p.relative_to(src)) for p in sorted(src.rglob("*.py"))
                 if p.name != "ibl_cli.py" and by_hand.search(p.read_text())]
    assert not offenders, offenders
