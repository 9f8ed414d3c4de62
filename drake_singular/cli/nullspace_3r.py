"""``drake-singular nullspace-3r``: the paper's Figs. 1-2 (J-bar vs pseudo-inverse projector)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from drake_singular._json import jsonable
from drake_singular.cli.errors import UsageError

HELP = "paper Figs. 1-2: null-space motion of a 3R arm, J-bar vs pseudo-inverse projector"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the figures as JSON here")
    parser.add_argument(
        "--plot", type=Path, metavar="PATH", help="write the figure (PNG, PDF, …) here"
    )
    parser.add_argument(
        "--duration", type=float, default=5.0, metavar="S", help="simulated time in s (default 5)"
    )


def _check_output_path(path: Path | None, option: str) -> None:
    if path is None:
        return
    if path.is_dir():
        raise UsageError(f"{option} {path}: is a directory")
    if not path.parent.is_dir():
        raise UsageError(f"{option} {path}: directory {path.parent} does not exist")


def run(args: argparse.Namespace) -> int:
    """Runs both projectors, prints and writes the figures."""
    from drake_singular.experiments.nullspace_3r import PROJECTORS, figures, run_nullspace_3r

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"--duration must be a positive number of seconds, got {args.duration}")
    _check_output_path(args.json, "--json")
    _check_output_path(args.plot, "--plot")
    if args.plot is not None:  # import before the simulation, so a broken install fails fast
        from drake_singular.viz.plots import plot_nullspace_3r
    results = run_nullspace_3r(duration=args.duration)
    summary = figures(results)
    for projector in PROJECTORS:
        r = results[projector]
        print(
            f"{projector:>4}: max end-effector deviation {r['max_ee_deviation_m'] * 1e3:.4f} mm, "
            f"null-space swing {r['null_space_swing_rad']:.3f} rad"
        )
    print(f"ratio pinv/dyn: {summary['deviation_ratio_pinv_over_dyn']:.1f}")
    if args.json is not None:
        args.json.write_text(json.dumps(jsonable(summary), indent=2, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    if args.plot is not None:
        plot_nullspace_3r(results, args.plot)
        print(f"wrote {args.plot}")
    return 0
