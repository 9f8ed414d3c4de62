"""Singularity analysis of one configuration: ``drake-singular analyze --q …``.

:func:`analyze_configuration` builds the robot's plant, evaluates its task Jacobian at q
and reports the rank, the singular values of the *scaled* task Jacobian (rows
``[L·ω; v]``, L the characteristic length of
:class:`~drake_singular.singularities.numeric.GenericSingularities`, so every singular value
is in m/s
per rad/s) and each singularity of the robot's model (name, measure, ε, active, type,
kind, direction):

- ``puma560``: the analytic :class:`~drake_singular.singularities.Puma560Singularities`
  at the wrist centre (origin of ``link6``), full 6-D task;
- ``planar_3r``: the numeric :class:`~drake_singular.singularities.numeric.GenericSingularities` at
  the origin of ``ee``, task rows (ωz, vx, vy).
"""

from __future__ import annotations

import argparse
import json
import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.robots import (
    PLANAR_3R_JOINT_NAMES,
    PUMA560_JOINT_NAMES,
    add_planar_3r,
    add_puma560,
)
from drake_singular.singularities import Puma560Singularities
from drake_singular.singularities.numeric import ROW_NAMES, GenericSingularities


@dataclass(frozen=True)
class _Robot:
    add: Callable
    joints: tuple
    frame: str
    task_rows: tuple
    model: str  # "analytic" or "generic"


ROBOTS = {
    "puma560": _Robot(add_puma560, PUMA560_JOINT_NAMES, "link6", (0, 1, 2, 3, 4, 5), "analytic"),
    "planar_3r": _Robot(add_planar_3r, PLANAR_3R_JOINT_NAMES, "ee", (2, 3, 4), "generic"),
}


def parse_q(robot: str, q) -> np.ndarray:
    """q as a float array, checked against the robot's joint count.

    Raises:
        ValueError: unknown robot, wrong number of values, or a value that is not a
            finite number (the message names it and its index).
    """
    spec = _robot(robot)
    if isinstance(q, (str, bytes)) or not hasattr(q, "__len__"):
        raise ValueError(f"q must be a list of {len(spec.joints)} numbers, got {q!r}")
    values = []
    for i, x in enumerate(q):
        if isinstance(x, bool) or not isinstance(x, (numbers.Real, str)):
            raise ValueError(f"q[{i}] = {x!r} is not a number")
        try:
            f = float(x)
        except ValueError:
            raise ValueError(f"q[{i}] = {x!r} is not a number") from None
        if not math.isfinite(f):
            raise ValueError(f"q[{i}] = {x!r} is not a finite number")
        values.append(f)
    if len(values) != len(spec.joints):
        raise ValueError(
            f"{robot} has {len(spec.joints)} joints ({', '.join(spec.joints)}), "
            f"got {len(values)} values"
        )
    return np.array(values)


def _robot(robot: str) -> _Robot:
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; known: {', '.join(ROBOTS)}")
    return ROBOTS[robot]


def analyze_configuration(robot: str, q, *, json_path=None) -> dict:
    """Rank, scaled singular values and singularities of ``robot`` at ``q`` (rad).

    Args:
        robot: ``"puma560"`` or ``"planar_3r"``.
        q: one joint angle per joint (rad), in joint order.
        json_path: if given, the result is also written there as JSON.

    Returns:
        A JSON-serializable dict: ``robot``, ``q``, ``frame``, ``task_rows``, ``model``,
        ``characteristic_length_m``, ``scaling`` (a sentence), ``rank``,
        ``singular_values`` (descending, m/s per rad/s), ``singularities`` (list of
        dicts: name, type, measure, epsilon, active, kind, direction, gradient).

    Raises:
        ValueError: see :func:`parse_q`.
    """
    spec = _robot(robot)
    qv = parse_q(robot, q)
    plant = MultibodyPlant(0.0)
    spec.add(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, qv)
    frame = plant.GetFrameByName(spec.frame)
    generic = GenericSingularities(plant, frame, task_rows=spec.task_rows)
    model = Puma560Singularities(plant) if spec.model == "analytic" else generic
    sv = generic.singular_values(plant, context)
    L = generic.characteristic_length
    result = {
        "robot": robot,
        "q": [float(x) for x in qv],
        "frame": spec.frame,
        "task_rows": [ROW_NAMES[i] for i in spec.task_rows],
        "model": type(model).__name__,
        "characteristic_length_m": L,
        "scaling": (
            f"singular values of the task Jacobian with rows [L*w; v], L = {L:.4f} m (the "
            "largest lever arm at the default configuration), in m/s per rad/s"
        ),
        "rank": generic.rank(plant, context),
        "singular_values": [float(x) for x in sv],
        "singularities": [s.as_dict() for s in model.analyze(plant, context, np.zeros(len(qv)))],
    }
    if json_path is not None:
        Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
    return result


def format_report(result: dict) -> str:
    """A human-readable report of :func:`analyze_configuration`'s result."""
    q = ", ".join(f"{x:.6g}" for x in result["q"])
    lines = [
        f"{result['robot']} at q = [{q}] rad; operational point: origin of "
        f"{result['frame']}; task rows {', '.join(result['task_rows'])}",
        f"rank J = {result['rank']} of {len(result['task_rows'])}",
        f"{result['scaling']}:",
        "  " + "  ".join(f"{x:.6g}" for x in result["singular_values"]),
        f"singularities ({result['model']}):",
        f"  {'name':<9} {'measure':>12} {'epsilon':>8}  active  type  {'kind':<13} "
        "direction [w; v]",
    ]
    for s in result["singularities"]:
        d = " ".join(f"{x:+.4f}" for x in s["direction"])
        lines.append(
            f"  {s['name']:<9} {s['measure']:>12.4e} {s['epsilon']:>8.3g}  "
            f"{'yes' if s['active'] else 'no':<6}  {s['type']:^4}  {s['kind']:<13} [{d}]"
        )
    return "\n".join(lines)


def analyze_add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``drake-singular analyze``."""
    parser.add_argument(
        "--q",
        required=True,
        metavar="Q1,...,Qn",
        help="joint angles in rad, comma-separated (write --q=-0.5,... if the first is negative)",
    )
    parser.add_argument(
        "--robot",
        default="puma560",
        metavar="ROBOT",
        help=f"one of {', '.join(ROBOTS)} (default puma560)",
    )
    parser.add_argument("--json", type=Path, metavar="PATH", help="also write the result as JSON")


def analyze_cli(args: argparse.Namespace) -> int:
    """``drake-singular analyze``: prints the report, optionally writes JSON."""
    from drake_singular.cli import UsageError

    values = [x.strip() for x in args.q.split(",")]
    try:
        result = analyze_configuration(args.robot, values, json_path=None)
    except ValueError as error:
        raise UsageError(str(error)) from None
    print(format_report(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0
