"""``drake-singular sweep SPEC --out rows.jsonl``: a sweep spec's cases, one JSON row each."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from drake_singular.cli.errors import UsageError
from drake_singular.errors import DrakeSingularError

HELP = (
    "run a sweep spec's randomized cases in parallel (local processes or Dask); "
    "one JSON row per case"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "spec",
        metavar="SPEC",
        help="built-in sweep name (puma_space: the full one; puma_all: the small one) "
        "or a sweep YAML file",
    )
    parser.add_argument(
        "--out",
        type=Path,
        metavar="PATH",
        help="JSON Lines output, one row per case; rerunning resumes it "
        "(required unless --dry-run)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: CPU count; 0 = in this process)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (tcp://HOST:PORT)",
    )
    parser.add_argument(
        "--limit", type=int, default=None, metavar="N", help="only the first N cases of the spec"
    )
    parser.add_argument(
        "--controllers", metavar="A,B,...", help="compare these controllers instead of the spec's"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="per-case wall-time limit (default: the spec's timeout_s)",
    )
    parser.add_argument(
        "--retry-errors",
        action="store_true",
        help="re-run the cases whose rows in --out have an error",
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="list the cases (id, family, controller, start, motion) and exit",
    )
    parser.add_argument(
        "--strict",
        action="store_true",
        help="exit 1 when a case misses its criteria too (default: only when a case errored)",
    )
    parser.add_argument(
        "--quiet", action="store_true", help="no progress bar; the summary only if a case errored"
    )


def _check_options(args: argparse.Namespace) -> None:
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers must be >= 0, got {args.workers}")
    if args.limit is not None and args.limit < 0:
        raise UsageError(f"--limit must be >= 0, got {args.limit}")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout must be > 0, got {args.timeout}")
    if args.out is None and not args.dry_run:
        raise UsageError("--out PATH is required (the JSON Lines file of rows)")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers is for local processes; the Dask cluster has its own")


def _controllers(text: str | None) -> list[str] | None:
    from drake_singular.experiments.sweep import known_controllers

    if not text:
        return None
    controllers = [c.strip() for c in text.split(",") if c.strip()]
    unknown = [c for c in controllers if c not in known_controllers()]
    if unknown:
        raise UsageError(f"--controllers: unknown {unknown}; known: {known_controllers()}")
    return controllers


def _print_dry_run(cases) -> None:
    for c in cases:
        p = c.params
        head = f"{c.index:5d} {c.case_id} {p['family']:<16} {c.controller:<17} "
        if p["motion_kind"] == "joint_line":
            start = "at" if p["start_exact"] else f"f={p['start_fraction']:+.2f}"
            print(
                f"{head}{p['singularity']:<8} {start:<10} joint_line "
                f"h={p['line_half_width_rad']:.3f} rad {p['robot']} ({p['singularity_model']}) "
                f"T={p['duration']:g}"
            )
            continue
        start = "at" if p["start_exact"] else f"s0={p['start_measure']:+.4f}"
        locks = "".join(f"+{n}" for n in p.get("also_at", []))
        kind = p["motion_kind"] + (f"/{p['motion_type']}" if "motion_type" in p else "")
        speed = f" v={p['motion_speed']:.3g}" if p.get("motion_speed_requested") else ""
        print(
            f"{head}{p['singularity'] + locks:<8} {start:<10} {kind} "
            f"{p['motion_distance']:+.3f} theta={p['motion_angle_deg']:4.1f}{speed} "
            f"T={p['duration']:g} {p['posture']}"
        )


#: Exit code when a case of the sweep ended in an error (or, with --strict, missed its
#: criteria); the rows are written all the same.
EXIT_CASES_FAILED = 1


def run(args: argparse.Namespace) -> int:
    """Runs (or with ``--dry-run`` lists) the cases.

    Exit code 0 when every requested case has a row without an error (criteria misses
    count only with ``--strict``), :data:`EXIT_CASES_FAILED` otherwise — counting the rows
    already in ``--out`` that a resumed run skipped.
    """
    from drake_singular.experiments.sweep import expand_cases, load_sweep_spec, read_rows

    _check_options(args)
    controllers = _controllers(args.controllers)
    spec = load_sweep_spec(args.spec, check_controllers=controllers is None)
    cases = expand_cases(spec, controllers=controllers)
    if args.limit is not None:
        cases = cases[: args.limit]
    if args.dry_run:
        _print_dry_run(cases)
        return 0
    try:
        existing = {r["case_id"] for r in read_rows(args.out)}
    except (DrakeSingularError, KeyError) as e:
        raise UsageError(f"--out {args.out}: not a file of sweep rows ({e})") from None
    if not args.quiet:
        before = len(existing & {c.case_id for c in cases})
        print(
            f"sweep {spec.name}: {len(cases)} cases, {before} already in {args.out}; "
            f"running on {_where(args)}",
            file=sys.stderr,
        )
    return _run(args, cases, spec)


def _where(args: argparse.Namespace) -> str:
    if args.scheduler:
        return f"Dask scheduler {args.scheduler}"
    if args.workers == 0:
        return "this process"
    return f"{args.workers or os.cpu_count()} local worker processes"


def _run(args: argparse.Namespace, cases, spec) -> int:
    from drake_singular.experiments.sweep import read_rows, run_sweep

    s = run_sweep(
        cases,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        timeout_s=args.timeout if args.timeout is not None else spec.timeout_s,
        retry_errors=args.retry_errors,
        quiet=args.quiet,
    )
    wanted = {c.case_id for c in cases}
    rows = [r for r in read_rows(args.out) if r.get("case_id") in wanted]
    errors = sum(1 for r in rows if r.get("error"))
    missed = sum(1 for r in rows if not r.get("error") and not r.get("passed"))
    failing = errors + (missed if args.strict else 0)
    if not args.quiet or failing:
        print(
            f"{s.ran} cases run ({s.skipped} skipped): {s.passed} passed, {s.failed} failed "
            f"criteria, {s.errors} errors; {s.elapsed_s:.1f} s, "
            f"{s.cases_per_minute:.1f} cases/min; rows in {args.out}",
            file=sys.stderr if failing else sys.stdout,
        )
    if failing:
        what = f"{errors} of {len(rows)} cases ended in an error"
        if args.strict:
            what += f", {missed} missed their criteria"
        print(f"drake-singular sweep: {what} (see the rows' error fields)", file=sys.stderr)
        return EXIT_CASES_FAILED
    return 0
