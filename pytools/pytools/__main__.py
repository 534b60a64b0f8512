"""Command line: python -m pytools SUBCOMMAND … (also the `pytools` console script).

Each tool module defines its own subcommands next to its code: `add_arguments(sub)` adds them
to the subparsers `sub`, each with `set_defaults(fn=cmd_…)`. This file is the table of those
modules, in the order `--help` lists the subcommands, and the one error handling of every
command (docs/pytools.md, "Commands": one line on stderr, exit code 2)."""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from .io import ToolError

# (module, the subcommands its add_arguments defines): the order is --help's. A command imports
# only its own module (the whole table costs a third of a second of imports).
COMMANDS = (
    ("probe", ("info", "convert", "lookup")),
    ("sh", ("sh",)),
    ("post", ("post",)),
    ("prefilter", ("irradiance-error", "prefilter")),
    ("reference", ("reference",)),
    ("check", ("check",)),
    ("experiments", ("experiment-captures", "experiment-accuracy")),
    ("reflections", ("experiment-reflections",)),
    ("stability", ("experiment-stability",)),
    ("occlusion", ("occlusion-reference", "occlusion-figure", "occlusion-accuracy")),
    ("glossy", ("glossy-accuracy", "glossy-capture-sizes")),
    ("pbr", ("pbr-accuracy",)),
    ("soak", ("soak",)),
    ("fuzz", ("fuzz",)),
    ("frontier", ("frontier",)),
    ("quality_fit", ("frontier-fit",)),
    ("acquisition", ("assemble",)),
    ("unwrap", ("unwrap",)),
)


class OneLineParser(argparse.ArgumentParser):
    """A usage error is one line and exit 2, as every other error (argparse prints the usage
    too, 2-7 lines); --help is unchanged. Subcommand parsers are made of the same class."""

    def error(self, message):
        line = " ".join(message.split())
        self.exit(2, f"{self.prog}: error: {line} ({self.prog} --help lists the arguments)\n")


def build_parser(only: str | None = None):
    """The parser of every subcommand, or of `only`'s module alone."""
    P = OneLineParser(
        prog="pytools", description="Tools for the ibl renderer: probe conversion, "
        "prefiltering, references and frame-dump checks. Errors: one line on stderr, exit 2.")
    sub = P.add_subparsers(dest="cmd", metavar="SUBCOMMAND", required=True)
    for name, names in COMMANDS:
        if only is not None and only not in names:
            continue
        module = importlib.import_module(f".{name}", __package__)
        before = len(sub.choices)
        module.add_arguments(sub)
        # the table also says which module owns which subcommand: keep that true
        added = tuple(sub.choices)[before:]
        assert added == names, f"{module.__name__}.add_arguments added {added}, not {names}"
    return P


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else list(map(str, argv))
    known = {n for _, names in COMMANDS for n in names}
    P = build_parser(args[0] if args and args[0] in known else None)
    a = P.parse_args(args)
    try:
        return a.fn(a)
    except ToolError as exc:
        line = " ".join(str(exc).split())   # one line, whatever a file's names held
        print(f"pytools {a.cmd}: error: {line}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"pytools {a.cmd}: error: out of memory", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"pytools {a.cmd}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an unexpected failure: still one line, unless debugging
        if os.environ.get("PYTOOLS_DEBUG"):
            raise
        where = getattr(exc, "filename", None)
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        print(f"pytools {a.cmd}: error: {where + ': ' if where else ''}"
              f"{type(exc).__name__}: {msg} (PYTOOLS_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
