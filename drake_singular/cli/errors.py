"""The command line's own error: bad options, reported like argparse's (exit code 2)."""

from __future__ import annotations


class UsageError(Exception):
    """Bad user input to a command: reported on stderr, exit code 2, no traceback."""
