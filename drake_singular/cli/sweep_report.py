"""``drake-singular sweep-report rows.jsonl``: success rates, percentiles and a figure."""

from __future__ import annotations

import argparse
from pathlib import Path

from drake_singular.cli.errors import UsageError

HELP = "success rates and metric percentiles per controller x singularity and x family, and figures"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("path", metavar="PATH", type=Path, help="JSON Lines rows of a sweep")
    parser.add_argument(
        "--markdown", metavar="OUT.md", type=Path, help="write the report here (default: print it)"
    )
    parser.add_argument(
        "--plot",
        metavar="OUT.png",
        type=Path,
        help="write the success-vs-start-distance figure here",
    )
    parser.add_argument(
        "--distributions",
        metavar="OUT.png",
        type=Path,
        help="write the figure of each bounded metric's distribution per controller here",
    )
    parser.add_argument(
        "--spec",
        metavar="SPEC",
        help="only the rows of this sweep spec's current cases (drops rows left over "
        "from an earlier version of the spec)",
    )


def run(args: argparse.Namespace) -> int:
    """Prints (or writes) the markdown report; writes the figure if asked."""
    from drake_singular.experiments.sweep import expand_cases, load_sweep_spec, read_rows
    from drake_singular.experiments.sweep.report import (
        markdown_report,
        plot_metric_distributions,
        plot_success_vs_distance,
    )

    if not args.path.is_file():
        raise UsageError(f"no such file: {args.path}")
    rows = read_rows(args.path)
    if args.spec:
        spec = load_sweep_spec(args.spec, check_controllers=False)
        ids = {c.case_id for c in expand_cases(spec)}
        rows = [r for r in rows if r.get("case_id") in ids]
    if not rows:
        raise UsageError(f"{args.path} has no rows" + (f" of {args.spec}" if args.spec else ""))
    text = markdown_report(rows, source=str(args.path))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text)
    else:
        print(text)
    if args.plot:
        plot_success_vs_distance(rows, args.plot)
    if args.distributions:
        plot_metric_distributions(rows, args.distributions)
    return 0
