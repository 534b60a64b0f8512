"""A seeded mutation fuzzer over pytools' own readers (docs/reliability.md), the Python side
of tests/fuzz.rs: the same xorshift64* generator, case seeds and mutations, the shipped assets
as the seed corpus. A case passes when the reader returns, or raises ToolError (the one-line
error the CLI prints), within the time limit; any other exception, MemoryError included, is a
failure and is reported with the case number to replay it.

Readers: `exr` (io.read_exr, the EXR subset pytools reads), `hdr` (io._parse_hdr), `sh_json`
(sh.read_sh_json), `scene` (scene.load_scene, glTF imports included) and `glb`
(scene.load_glb). Beyond file contents: `args` (the argument lists of `assemble` and
`unwrap`, one argument a line, mutated as text and run through the command line in-process:
exit 0, or 2 with one line) and `special` (devices, /proc files, a pipe, a folder, links, as
each reader's input: every one refused with one line, at once)."""
from __future__ import annotations

import os
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

from . import cli
from .io import ToolError

MASK = (1 << 64) - 1
EXTREMES = [0, 1, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF, 0x0001_0000]
TEXT_NUMBERS = [b"99999999999999999999", b"-1", b"0", b"1e30", b"4096", b"nan", b"0.5"]
ROOT = Path(__file__).resolve().parents[2]
ASSETS = ROOT / "assets"


class Rng:
    """xorshift64*, as tests/fuzz.rs."""

    def __init__(self, seed: int):
        self.s = seed & MASK

    def next(self) -> int:
        s = self.s
        s ^= s >> 12
        s = (s ^ (s << 25)) & MASK
        s ^= s >> 27
        self.s = s
        return (s * 0x2545F4914F6CDD1D) & MASK

    def below(self, n: int) -> int:
        return self.next() % max(n, 1)


def mutate(rng: Rng, seed: bytes, text: bool) -> bytes:
    """One mutation of `seed`: 1-3 edits, each of one kind (tests/fuzz.rs `mutate`)."""
    b = bytearray(seed)
    for _ in range(1 + rng.below(3)):
        n = max(len(b), 1)
        kind = rng.below(9 if text else 7)
        if kind == 0:
            i = rng.below(n)
            if i < len(b):
                b[i] ^= 1 << rng.below(8)
        elif kind == 1:
            i = rng.below(n)
            if i < len(b):
                b[i] = rng.next() & 0xFF
        elif kind == 2:
            del b[rng.below(n):]
        elif kind == 3:
            i, k = rng.below(n), 1 + rng.below(16)
            junk = bytes(rng.next() & 0xFF for _ in range(k))
            i = min(i, len(b))
            b[i:i] = junk
        elif kind == 4:
            i, k = rng.below(n), 1 + rng.below(64)
            end = min(i + k, len(b))
            del b[min(i, end):end]
        elif kind in (5, 6):
            # a 32-bit field (a header length, a count, an offset) set to an extreme value
            i = rng.below(min(n, 256)) & ~3
            v = EXTREMES[rng.below(len(EXTREMES))].to_bytes(4, "little")
            for k, x in enumerate(v):
                if i + k < len(b):
                    b[i + k] = x
        elif kind == 7:
            digits = [i for i, c in enumerate(b) if 48 <= c <= 57]
            if digits:
                i = digits[rng.below(len(digits))]
                b[i:i + 1] = TEXT_NUMBERS[rng.below(len(TEXT_NUMBERS))]
        else:
            lines = [i for i, c in enumerate(b) if c == 10]
            if len(lines) > 2:
                k = rng.below(len(lines) - 1)
                s, e = lines[k] + 1, lines[k + 1] + 1
                line = bytes(b[s:e])
                if rng.below(2) == 0:
                    del b[s:e]
                else:
                    b[e:e] = line
    return bytes(b)


def case_seed(base: int, case: int) -> int:
    """The generator seed of case `case` of run `base` (tests/fuzz.rs)."""
    return ((base * 0x9E3779B97F4A7C15) ^ ((case + 1) * 0xBF58476D1CE4E5B9)) & MASK | 1


# --------------------------------------------------------------------------------------------
# readers: each takes the mutated bytes and a scratch folder, returns nothing or raises
# --------------------------------------------------------------------------------------------

def _exr(data: bytes, tmp: Path):
    from .io import read_exr
    p = tmp / "case.exr"
    p.write_bytes(data)
    read_exr(p)


def _hdr(data: bytes, tmp: Path):
    from .io import _parse_hdr
    _parse_hdr(data, tmp / "case.hdr")


def _sh_json(data: bytes, tmp: Path):
    from .sh import read_sh_json
    p = tmp / "sh.json"
    p.write_bytes(data)
    read_sh_json(p)


def _glb(data: bytes, tmp: Path):
    from .scene import load_glb
    p = tmp / "case.glb"
    p.write_bytes(data)
    load_glb(p)


def _scene(data: bytes, tmp: Path):
    from .scene import load_scene
    p = tmp / "case.toml"   # beside links to assets/*: the seeds' relative paths resolve
    p.write_bytes(data)
    load_scene(p)


def _sh_seed(indent) -> bytes:
    """A 9-coefficient sh.json, one number a line (indent 1) or all on one line."""
    import json
    coeffs = [[0.5 + 0.1 * i, 0.4, 0.3 - 0.01 * i] for i in range(9)]
    return (json.dumps({"order": 2, "coefficients": coeffs}, indent=indent) + "\n").encode()


def _args(data: bytes, tmp: Path):
    """One command line (one argument a line; BALL, E0-E2 and OUT stand for small files in
    `tmp`) through `python -m pytools`, in-process: 0 is accepted; 2 with one line on stderr is
    a refusal (ToolError); an unexpected exception behind that line, or more lines, fail."""
    import contextlib
    import io as _io
    import numpy as np
    from . import __main__ as entry
    from .io import write_image
    ball = tmp / "ball.exr"
    if not ball.exists():
        write_image(ball, np.ones((16, 16, 3), np.float32))
        from PIL import Image
        for k in range(3):
            Image.fromarray(np.full((8, 8, 3), 40 + 80 * k, np.uint8)).save(tmp / f"e{k}.png")
    names = {"BALL": str(ball), "OUT": str(tmp / "out.exr"),
             **{f"E{k}": str(tmp / f"e{k}.png") for k in range(3)}}
    argv = [names.get(a, a) for a in data.decode("utf-8", errors="replace").split("\n") if a != ""]
    err = _io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(_io.StringIO()):
        try:
            code = entry.main(argv)
        except SystemExit as exc:   # argparse
            code = exc.code if isinstance(exc.code, int) else 2
    text = err.getvalue().strip()
    if code == 0:
        return
    if code != 2 or "\n" in text or "PYTOOLS_DEBUG" in text:
        raise RuntimeError(f"exit {code}: {text[:300]}")
    raise ToolError(text)


SPECIAL = ["/dev/zero", "/dev/urandom", "/dev/null", "/proc/self/pagemap", "/proc/self/status",
           "FIFO", "FOLDER", "EMPTY", "LINK_ZERO", "LINK_PROC"]


def _special(data: bytes, tmp: Path):
    """A special file (picked by the case's bytes) as the input of one reader (picked too):
    read_input, read_image, load_scene, load_glb, a shooting list, a probe path in a scene."""
    made = {"FIFO": tmp / "pipe", "FOLDER": tmp / "folder", "EMPTY": tmp / "empty",
            "LINK_ZERO": tmp / "link-zero", "LINK_PROC": tmp / "link-proc"}
    if not made["FOLDER"].exists():
        os.mkfifo(made["FIFO"])
        made["FOLDER"].mkdir()
        made["EMPTY"].write_bytes(b"")
        os.symlink("/dev/zero", made["LINK_ZERO"])
        os.symlink("/proc/self/pagemap", made["LINK_PROC"])
    name = SPECIAL[sum(data) % len(SPECIAL)]
    target = made.get(name, Path(name))
    if not target.exists() and not target.is_symlink():
        raise ToolError(f"{target}: not on this machine")
    slot = len(data) % 5
    if name == "EMPTY" and slot in (0, 2):
        return   # an empty regular file is valid bytes and a valid scene (every key defaulted)
    from . import io as pio
    from .acquisition import parse_exposure_list
    from .scene import load_glb, load_scene
    if slot == 0:
        pio.read_input(target)
    elif slot == 1:
        pio.read_image(target)
    elif slot == 2:
        load_scene(target)
    elif slot == 3:
        load_glb(target)
    else:
        parse_exposure_list(target)
    raise RuntimeError(f"{target} was accepted by reader {slot}")


@dataclass
class Parser:
    name: str
    read: object
    seeds: list = field(default_factory=list)   # callables giving bytes
    text: bool = False
    min_share: float = 0.02   # of the cases accepted (0: every case is meant to be refused)


PARSERS = {
    "exr": Parser("exr", _exr, [lambda: (ASSETS / "references/occlusion/reference.exr").read_bytes(),
                                lambda: _small_exr(half=False), lambda: _small_exr(half=True),
                                lambda: _small_exr(half=False, compressed=False)]),
    "hdr": Parser("hdr", _hdr, [lambda: _small_hdr()]),
    "sh_json": Parser("sh_json", _sh_json, [lambda: _sh_seed(1), lambda: _sh_seed(None)],
                       text=True),
    "glb": Parser("glb", _glb, [lambda: (ASSETS / "models/Box.glb").read_bytes(),
                                lambda: (ASSETS / "models/IridescenceSuzanne.glb").read_bytes()]),
    "scene": Parser("scene", _scene, [lambda n=n: (ASSETS / n).read_bytes() for n in
                                      ("default.toml", "dynamic.toml", "shading.toml",
                                       "occlusion.toml", "glossy.toml")], text=True),
    "args": Parser("args", _args, [
        lambda: b"unwrap\nBALL\n--out\nOUT\n--size\n16\n--supersample\n1\n--distance\n3\n",
        lambda: b"unwrap\nBALL\n--out\nOUT\n--size\n8\n--second\nBALL\n--second-yaw-deg\n90\n",
        lambda: b"assemble\nE0\nE1\nE2\n--times\n1\n0.5\n0.25\n--out\nOUT\n--samples\n64\n"],
        text=True),
    "special": Parser("special", _special, [lambda: b"0", lambda: b"\x01\x02\x03"],
                      min_share=0.0),
}


def _gradient():
    import numpy as np
    y, x = np.mgrid[0:32, 0:64].astype(np.float32)
    img = np.stack([x / 64, y / 32, 0.5 + 0 * x], -1)
    img[10:12, 20:22] = 500.0
    return img


def _small_exr(half: bool, compressed: bool = True) -> bytes:
    """A 64x32 EXR (float or half), ZIP-compressed as pytools writes them, or not compressed (a
    flipped pixel byte then still decodes: the mutations reach past the decompressor)."""
    import OpenEXR
    import numpy as np
    img = _gradient().astype(np.float16 if half else np.float32)
    chans = {c: np.ascontiguousarray(img[..., i]) for i, c in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION if compressed else OpenEXR.NO_COMPRESSION,
              "type": OpenEXR.scanlineimage}
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "seed.exr"
        with OpenEXR.File(header, chans) as f:
            f.write(str(p))
        return p.read_bytes()


def _small_hdr() -> bytes:
    """A 64x32 RLE-encoded .hdr (the shipped probes are megabytes; the decoder's paths are the
    same): written by pytools' own writer from a smooth gradient with a bright spot."""
    from .io import write_hdr
    img = _gradient()
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "seed.hdr"
        write_hdr(p, img)
        return p.read_bytes()


@dataclass
class Result:
    parser: str
    cases: int
    accepted: int
    seconds: float
    failures: list


def run(parser: str, cases: int, base: int = 1, limit_s: float = 20.0, log=None) -> Result:
    """`cases` mutated inputs through one reader; see the module's docstring."""
    p = PARSERS[parser]
    seeds = [s() for s in p.seeds]
    accepted, failures = 0, []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix=f"pytools-fuzz-{parser}-") as d:
        tmp = Path(d)
        for entry in ASSETS.iterdir():
            (tmp / entry.name).symlink_to(entry)
        for case in range(cases):
            rng = Rng(case_seed(base, case))
            data = mutate(rng, seeds[rng.below(len(seeds))], p.text)
            t = time.perf_counter()
            try:
                p.read(data, tmp)
                accepted += 1
            except ToolError as exc:
                msg = str(exc)
                if "\n" in msg.strip():
                    failures.append(f"{parser} case {case} (seed {base}): a multi-line error: {msg!r}")
            except Exception as exc:   # noqa: BLE001 -- every other exception is the finding
                where = traceback.extract_tb(exc.__traceback__)[-1]
                failures.append(f"{parser} case {case} (seed {base}): {type(exc).__name__}: "
                                f"{str(exc)[:200]} at {Path(where.filename).name}:{where.lineno}")
            took = time.perf_counter() - t
            if took > limit_s:
                failures.append(f"{parser} case {case} (seed {base}): took {took:.1f} s")
            if log and (case + 1) % max(cases // 10, 1) == 0:
                log(f"fuzz {parser}: {case + 1}/{cases}")
    return Result(parser, cases, accepted, time.perf_counter() - t0, failures)


def main(parsers, cases: int, base: int, log=None) -> int:
    """Run every parser named; print one line per parser and every failure. Exit 1 on any
    failure or when under 2 % of the cases are accepted (such a run never gets past the first
    check)."""
    bad = False
    for name in parsers:
        if name not in PARSERS:
            raise ToolError(f"unknown parser {name!r} (one of {', '.join(PARSERS)})")
        r = run(name, cases, base, log=log)
        share = r.accepted / max(r.cases, 1)
        print(f"fuzz {name}: {r.cases} cases in {r.seconds:.1f} s, {r.accepted} accepted "
              f"({100 * share:.1f} %), {len(r.failures)} failures", flush=True)
        for f in r.failures[:50]:
            print("  " + f, flush=True)
        if r.failures or share < PARSERS[name].min_share:
            bad = True
    return 1 if bad else 0


# ---- the command line: python -m pytools (docs/pytools.md, "Commands") ----

def cmd_fuzz(a):
    names = a.parsers.split(",") if a.parsers else list(PARSERS)
    return main(names, a.cases, a.seed, log=cli.log_err if a.progress else None)


def add_arguments(sub):
    """The fuzz subcommand of `python -m pytools`."""
    s = sub.add_parser("fuzz", help="a seeded mutation fuzzer over pytools' own readers (exr, "
                       "hdr, sh_json, glb, scene; docs/reliability.md): exit 1 on any failure")
    s.add_argument("--parsers", default=None, help="comma-separated subset (default: all)")
    s.add_argument("--cases", type=int, default=300, help="cases per parser (300, the CI run)")
    s.add_argument("--seed", type=int, default=1, help="run seed (1)")
    s.add_argument("--progress", action="store_true", help="a line every tenth of the run")
    s.set_defaults(fn=cmd_fuzz)


if __name__ == "__main__":   # python -m pytools.fuzz exr,hdr 300 1
    names = sys.argv[1].split(",") if len(sys.argv) > 1 else list(PARSERS)
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 300
    s = int(sys.argv[3]) if len(sys.argv) > 3 else int(os.environ.get("IBL_FUZZ_SEED", "1"))
    sys.exit(main(names, n, s))
