"""Command line of drake-singular: ``drake-singular <command> [options]``.

One module per command (:mod:`.run` for ``run`` and ``list``, :mod:`.analyze`,
:mod:`.bench`, :mod:`.stress`, :mod:`.sweep`, :mod:`.sweep_report`,
:mod:`.nullspace_3r`), each with a help line, a function that adds the command's options
to its ``argparse`` sub-parser and a function that runs it from the parsed
``argparse.Namespace`` and returns the exit code. :data:`SUBCOMMANDS` lists them,
explicitly; to add a command, write its module and add an entry.

This package is the only one that parses arguments or maps errors to exit codes: a
command's bad options (:class:`UsageError`), every error of the library
(:class:`~drake_singular.errors.DrakeSingularError`: a bad scenario, an unknown name, a
bad value) and an ``OSError`` (a file that cannot be read or written) are printed as
``drake-singular <command>: error: <message>`` on stderr, exit code 2, like argparse does
for bad options.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from dataclasses import dataclass

import drake_singular
from drake_singular.cli import analyze, bench, nullspace_3r, stress, sweep, sweep_report
from drake_singular.cli import run as run_cmd
from drake_singular.cli.errors import UsageError
from drake_singular.errors import DrakeSingularError

__all__ = ["EXIT_USAGE", "PROG", "SUBCOMMANDS", "Subcommand", "UsageError", "build_parser", "main"]

PROG = "drake-singular"
EXIT_USAGE = 2


@dataclass(frozen=True)
class Subcommand:
    """A command: its help line, its options and what runs it (returns the exit code)."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


SUBCOMMANDS: dict[str, Subcommand] = {
    "run": Subcommand(run_cmd.RUN_HELP, run_cmd.add_run_arguments, run_cmd.run_command),
    "list": Subcommand(run_cmd.LIST_HELP, run_cmd.add_list_arguments, run_cmd.list_command),
    "nullspace-3r": Subcommand(nullspace_3r.HELP, nullspace_3r.add_arguments, nullspace_3r.run),
    "analyze": Subcommand(analyze.HELP, analyze.add_arguments, analyze.run),
    "sweep": Subcommand(sweep.HELP, sweep.add_arguments, sweep.run),
    "sweep-report": Subcommand(sweep_report.HELP, sweep_report.add_arguments, sweep_report.run),
    "bench": Subcommand(bench.HELP, bench.add_arguments, bench.run),
    "stress": Subcommand(stress.HELP, stress.add_arguments, stress.run),
}


def build_parser() -> argparse.ArgumentParser:
    """The ``drake-singular`` parser with one sub-parser per entry of :data:`SUBCOMMANDS`."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description=(
            "Operational-space control at kinematic singularities (Chang & Khatib 1995), on Drake."
        ),
    )
    parser.add_argument(
        "--version", action="version", version=f"{PROG} {drake_singular.__version__}"
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, subcommand in SUBCOMMANDS.items():
        sub = commands.add_parser(name, help=subcommand.help, description=subcommand.help)
        subcommand.add_arguments(sub)
        sub.set_defaults(_run=subcommand.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Runs the command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:  # --help, --version, or an argparse usage error
        return exit_.code if isinstance(exit_.code, int) else EXIT_USAGE
    try:
        return int(args._run(args))
    except (UsageError, DrakeSingularError, OSError) as error:
        # OSError: e.g. a missing scenario file, an output file that cannot be written.
        print(f"{PROG} {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
