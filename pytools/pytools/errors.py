"""The one error type of pytools: every failure the command line reports as one line."""


class ToolError(Exception):
    """An error the command line reports as one line on stderr (exit code 2)."""
