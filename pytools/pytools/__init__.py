"""Python tools for the ibl renderer: probe I/O and layouts, SH and prefiltering, references
(brute force and Mitsuba 3) and frame-dump checks. See docs/pytools.md."""

__version__ = "0.1.0"
