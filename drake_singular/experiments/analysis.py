"""Singularity analysis of one configuration (``drake-singular analyze --q …``).

:func:`analyze_configuration` builds the robot's plant, evaluates its task Jacobian at q
and reports the rank, the singular values of the *scaled* task Jacobian (rows
``[L·ω; v]``, L the characteristic length of
:class:`~drake_singular.singularities.numeric.GenericSingularities`, so every singular
value is in m/s per rad/s) and each singularity of the robot's model (name, measure, ε,
active, type, kind, direction). The model is the one of the robot's
:class:`~drake_singular.robots.RobotSpec` (the PUMA 560's analytic
:class:`~drake_singular.singularities.Puma560Singularities` at the wrist centre, full 6-D
task; the planar 3R arm's numeric
:class:`~drake_singular.singularities.numeric.GenericSingularities` at the origin of
``ee``, task rows (ωz, vx, vy)).
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from drake_singular._json import jsonable
from drake_singular.errors import ConfigurationError
from drake_singular.robots import get_robot
from drake_singular.singularities.numeric import ROW_NAMES, GenericSingularities


def parse_q(robot: str, q: Sequence[Any]) -> np.ndarray:
    """q (rad) as a float array, checked against the robot's joint count.

    Raises:
        UnknownNameError: unknown robot.
        ConfigurationError: wrong number of values, or a value that is not a finite
            number (the message names it and its index).
    """
    joints = get_robot(robot).joint_names
    if isinstance(q, (str, bytes)) or not hasattr(q, "__len__"):
        raise ConfigurationError(f"q must be a list of {len(joints)} numbers, got {q!r}")
    values = []
    for i, x in enumerate(q):
        if isinstance(x, bool) or not isinstance(x, (numbers.Real, str)):
            raise ConfigurationError(f"q[{i}] = {x!r} is not a number")
        try:
            f = float(x)
        except ValueError:
            raise ConfigurationError(f"q[{i}] = {x!r} is not a number") from None
        if not math.isfinite(f):
            raise ConfigurationError(f"q[{i}] = {x!r} is not a finite number")
        values.append(f)
    if len(values) != len(joints):
        raise ConfigurationError(
            f"{robot} has {len(joints)} joints ({', '.join(joints)}), got {len(values)} values"
        )
    return np.array(values)


def analyze_configuration(
    robot: str, q: Sequence[Any], *, json_path: str | Path | None = None
) -> dict:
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
        UnknownNameError, ConfigurationError: see :func:`parse_q`.
    """
    spec = get_robot(robot)
    qv = parse_q(robot, q)
    plant = spec.make_plant()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, qv)
    frame = spec.operational_frame(plant)
    generic = GenericSingularities(plant, frame, task_rows=spec.task_rows)
    model = spec.make_singularity_model(plant)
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
        Path(json_path).write_text(json.dumps(jsonable(result), indent=2, allow_nan=False) + "\n")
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
