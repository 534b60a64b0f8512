"""The renderer, called from Python: the one place pytools runs `ibl`.

Renders and benchmarks go through the in-process module (`import ibl`, docs/python.md) when it
is built: no process start, adapter, shader set-up or file round trip per call, and one load
serves a render and its benchmark (`render_bench`). The command line stays for what needs a
process or another binary: `--ibl PATH` (an A/B of two builds), `PYTOOLS_VIA=cli`, and `popen`
(the soak measures a process from outside).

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


# binaries a tool was told to use (`--ibl PATH`): those run as processes, not through the module
_chosen: set = set()


def find(ibl=None) -> Path:
    """`ibl`, else $IBL_BIN, else the newer of target/release/ibl and target/debug/ibl;
    ToolError when that file does not exist. A binary named by `ibl` (a tool's --ibl) is run
    as a process: the module is this checkout's library, not that binary's."""
    if ibl:
        _chosen.add(str(Path(ibl)))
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


def module(ibl=None):
    """The `ibl` Python module when renders of binary `ibl` may go through it, else None: it is
    built, PYTOOLS_VIA is not "cli", and `ibl` is not a binary a tool was told to use."""
    if os.environ.get("PYTOOLS_VIA", "module") == "cli" or (ibl is not None and str(Path(ibl)) in _chosen):
        return None
    try:
        import ibl as mod
    except ImportError:
        return None
    return mod if hasattr(mod, "Renderer") else None


def _options(extra) -> tuple:
    """`--set K=V`, `--width W`, `--height H` of EXTRA as (sets, size); None when EXTRA holds
    anything else (the CLI takes it)."""
    sets, w, h, it = [], None, None, iter(map(str, extra))
    for a in it:
        if a == "--set":
            sets.append(next(it, ""))
        elif a in ("--width", "--height"):
            v = next(it, "")
            if not v.isdigit():
                return None
            w, h = (int(v), h) if a == "--width" else (w, int(v))
        else:
            return None
    if (w is None) != (h is None):
        return None  # one side alone: the CLI's rule for the other
    return sets, (None if w is None else (w, h))


def _renderer(mod, scene, sets, size, sub: str):
    """A module Renderer for SCENE, its errors as the CLI path words them."""
    try:
        s = mod.Scene.load(str(scene))
        return mod.Renderer(mod.Scene(s.text, s.path, list(sets)), size=size)  # sets checked as --set
    except mod.Error as exc:
        raise ToolError(f"{scene}: ibl {sub} failed: error: {exc}") from None


def render(ibl, scene, out, *extra, timeout: float | None = None) -> Path:
    """`ibl render SCENE --out OUT EXTRA…` -> OUT (frame.exr, post.exr, frame.png, frame.json):
    in process where the module serves (`module`), else the CLI."""
    mod, opts = module(ibl), _options(extra)
    if mod is None or opts is None:
        run(ibl, "render", scene, "--out", out, *extra, timeout=timeout, subject=scene)
        return Path(out)
    sets, size = opts
    with _renderer(mod, scene, sets, size, "render") as r:
        try:
            r.render().save(str(out))
        except mod.Error as exc:
            raise ToolError(f"{scene}: ibl render failed: error: {exc}") from None
    return Path(out)


def bench(ibl, scene, frames: int, json_out, *extra, timeout: float | None = None) -> dict:
    """`ibl bench SCENE --frames N --json JSON_OUT EXTRA…` -> the JSON it wrote (in process
    where the module serves)."""
    import json
    mod, opts = module(ibl), _options(extra)
    if mod is None or opts is None:
        run(ibl, "bench", scene, "--frames", frames, "--json", json_out, *extra, timeout=timeout,
            subject=scene)
        try:
            return json.loads(Path(json_out).read_text())
        except (OSError, ValueError) as exc:
            raise ToolError(f"{json_out}: unreadable bench JSON: {exc}") from None
    sets, size = opts
    with _renderer(mod, scene, sets, size, "bench") as r:
        try:
            report = r.bench(int(frames))
        except mod.Error as exc:
            raise ToolError(f"{scene}: ibl bench failed: error: {exc}") from None
    Path(json_out).write_text(json.dumps(report, indent=1))
    return report


def render_bench(ibl, scene, out, frames: int, timeout: float | None = None) -> dict:
    """`render` then `bench` of SCENE -> {"hdr": frame.exr's RGB, "display": frame.png's RGB
    in [0, 1], "frame": frame.json, "bench": the bench JSON}; OUT gets frame.json and
    bench.json. Through the module one load serves both, and the pixels never touch a file
    (the render is the renderer's first frame, as `ibl render`'s; the benchmark's frames follow
    it); through the CLI, OUT also holds the frame files the two processes wrote."""
    import json
    import numpy as np
    from . import io as pio
    out = Path(out)
    mod = module(ibl)
    if mod is None:
        render(ibl, scene, out, timeout=timeout)
        report = bench(ibl, scene, frames, out / "bench.json", timeout=timeout)
        import matplotlib.image as mpimg
        display = np.asarray(mpimg.imread(str(out / "frame.png"))[..., :3], dtype=np.float32)
        return {"hdr": pio.read_exr(out / "frame.exr"), "display": display,
                "frame": json.loads((out / "frame.json").read_text()), "bench": report}
    with _renderer(mod, scene, [], None, "render") as r:
        try:
            f = r.render()
            got = {"hdr": f.hdr, "display": f.display.astype(np.float32) / 255.0, "frame": f.info}
            got["bench"] = r.bench(int(frames))
        except mod.Error as exc:
            raise ToolError(f"{scene}: ibl render failed: error: {exc}") from None
    out.mkdir(parents=True, exist_ok=True)
    (out / "frame.json").write_text(json.dumps(got["frame"], indent=2))
    (out / "bench.json").write_text(json.dumps(got["bench"], indent=1))
    return got


def popen(ibl, *args, **kwargs) -> subprocess.Popen:
    """`ibl ARGS…` started and left running; `kwargs` go to subprocess.Popen (the soak measures
    a renderer process from outside: this one stays a process)."""
    return subprocess.Popen(argv(ibl, *args), **kwargs)
