"""What the subcommands' definitions share (each tool module defines its own subcommands in
`add_arguments(sub)`; __main__.py holds the table of them): their progress lines."""
from __future__ import annotations

import sys


def log(*a):
    """A progress line on stdout, flushed (a long run shows where it is)."""
    print(*a, flush=True)


def log_err(*a):
    """A progress line on stderr, for the commands whose stdout is their result."""
    print(*a, file=sys.stderr, flush=True)
