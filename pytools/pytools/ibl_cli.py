"""The renderer's command line, called from Python: the one place pytools runs `ibl`.

- `find(ibl=None)`: the binary: `ibl` (a tool's --ibl), else $IBL_BIN, else the newer of
  target/release/ibl and target/debug/ibl (docs/pytools.md, "Commands").
- `run(ibl, SUB, *args)`: run `ibl SUB ARGS…`, output captured as text; a non-zero exit raises
  ToolError with the renderer's own message (its errors are one line on stderr, like ours),
  naming the subcommand: "SCENE: ibl render failed: error: SCENE: …". `check=False` leaves the
  exit status to the caller.
- `render(ibl, scene, out, *extra)`, `bench(ibl, scene, frames, json_out, *extra)`: the two
  subcommands the tools measure with.
- `popen(ibl, SUB, *args, **kw)`: a renderer process left running (soak samples its memory).

A renderer that cannot be started or that runs past `timeout` is a ToolError too, so a tool
reports it as one line and exit code 2 like any other bad input."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

from .errors import ToolError

REPO = Path(__file__).resolve().parents[2]


def find(ibl=None) -> Path:
    """`ibl`, else $IBL_BIN, else the newer of target/release/ibl and target/debug/ibl;
    ToolError when that file does not exist."""
    if ibl or os.environ.get("IBL_BIN"):
        p = Path(ibl or os.environ["IBL_BIN"])
    else:
        target = REPO / "target"
        built = [b for b in (target / "release" / "ibl", target / "debug" / "ibl") if b.is_file()]
        p = max(built, key=lambda b: b.stat().st_mtime) if built else target / "debug" / "ibl"
    if not p.is_file():
        raise ToolError(f"{p}: renderer binary not found (cargo build, or --ibl PATH)")
    return p


def argv(ibl, *args) -> list:
    """The command line `ibl ARGS…` as strings (paths and numbers welcome)."""
    return [str(ibl), *map(str, args)]


def failure(r: subprocess.CompletedProcess) -> str:
    """What the renderer said when it failed: its stderr, else its stdout, else the status."""
    text = (r.stderr or "").strip() or (r.stdout or "").strip()
    if text:
        return text
    rc = r.returncode
    return f"killed by signal {-rc}" if rc < 0 else f"exit status {rc}"


def run(ibl, *args, timeout: float | None = None, check: bool = True,
        subject=None) -> subprocess.CompletedProcess:
    """Run `ibl ARGS…` (ARGS[0] the subcommand), stdout and stderr captured as text.

    check: a non-zero exit raises ToolError "[SUBJECT: ]ibl SUB failed: MESSAGE" (SUBJECT: the
    file the call is about, usually the scene, first as in every pytools error); with
    check=False the CompletedProcess comes back whatever the exit status."""
    sub = str(args[0]) if args else ""
    head = f"{subject}: " if subject is not None else ""
    try:
        r = subprocess.run(argv(ibl, *args), capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        raise ToolError(f"{head}ibl {sub} did not finish in {timeout:g} s") from None
    except OSError as exc:
        raise ToolError(f"{ibl}: cannot run the renderer: {exc.strerror or exc}") from None
    if check and r.returncode != 0:
        raise ToolError(f"{head}ibl {sub} failed: {failure(r)}")
    return r


def render(ibl, scene, out, *extra, timeout: float | None = None) -> Path:
    """`ibl render SCENE --out OUT EXTRA…` -> OUT (frame.exr, frame.png, frame.json)."""
    run(ibl, "render", scene, "--out", out, *extra, timeout=timeout, subject=scene)
    return Path(out)


def bench(ibl, scene, frames: int, json_out, *extra, timeout: float | None = None) -> dict:
    """`ibl bench SCENE --frames N --json JSON_OUT EXTRA…` -> the JSON it wrote."""
    import json
    run(ibl, "bench", scene, "--frames", frames, "--json", json_out, *extra, timeout=timeout,
        subject=scene)
    try:
        return json.loads(Path(json_out).read_text())
    except (OSError, ValueError) as exc:
        raise ToolError(f"{json_out}: unreadable bench JSON: {exc}") from None


def popen(ibl, *args, **kwargs) -> subprocess.Popen:
    """`ibl ARGS…` started and left running; `kwargs` go to subprocess.Popen."""
    return subprocess.Popen(argv(ibl, *args), **kwargs)
