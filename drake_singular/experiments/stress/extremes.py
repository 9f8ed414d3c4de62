"""Extreme commands: a target beyond reach, a target inside the base, a too-fast waypoint."""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RotationMatrix

from drake_singular.experiments.stress.common import NO_CRITERIA, scenario_case
from drake_singular.robots import get_robot
from drake_singular.scenarios import Scenario, Waypoint
from drake_singular.scenarios.run import run_scenario

#: The start of the extreme commands: ``elbow_enter``'s, s_e = 0.17 m (rad).
Q_EXTREME_START = (0.0, 0.3, -1.1, 0.0, 0.6, 0.0)


def extreme_scenarios(quick: bool = False) -> dict[str, Scenario]:
    """name → Scenario of the unreachable and too-fast commands (PUMA, criteria off).

    - ``unreachable_0.5m_beyond_reach``: the wrist centre 0.5 m beyond full stretch along
      the shoulder→wrist line (the elbow direction);
    - ``target_inside_base``: the wrist centre to (0, 0, 0.3) m, on joint 1's axis;
    - ``waypoint_1m_in_0.1s``: 1 m in 0.1 s (a joint-1 rotation of the start's wrist
      centre, the chord 1 m, so the straight line stays clear of the axis), then held.
    """
    robot = get_robot("puma560")
    plant = robot.make_plant()
    model = robot.make_singularity_model(plant)
    ctx = plant.CreateDefaultContext()
    q0 = np.array(Q_EXTREME_START)
    plant.SetPositions(ctx, q0)
    p0 = plant.CalcRelativeTransform(ctx, plant.world_frame(), robot.operational_frame(plant))
    p0 = p0.translation()
    o1 = model.shoulder_point
    beyond = model.full_reach + 0.5 - float(np.linalg.norm(p0 - o1))
    r_xy = float(np.hypot(*(p0 - o1)[:2]))
    R = RotationMatrix.MakeZRotation(2.0 * math.asin(0.5 / r_xy))
    p_fast = o1 + R @ (p0 - o1)
    d = 3.0 if quick else 4.0
    return {
        "unreachable_0.5m_beyond_reach": Scenario(
            name="unreachable_beyond_reach",
            description="wrist centre 0.5 m beyond full stretch along the shoulder-wrist line",
            q0=list(q0),
            waypoints=[Waypoint(time=2.0, along="elbow", distance=beyond)],
            duration=d,
            criteria=NO_CRITERIA,
        ),
        "target_inside_base": Scenario(
            name="target_inside_base",
            description="wrist centre to (0, 0, 0.3) m: on joint 1's axis, inside the base",
            q0=list(q0),
            waypoints=[Waypoint(time=2.0, position=[0.0, 0.0, 0.3])],
            duration=d,
            criteria=NO_CRITERIA,
        ),
        "waypoint_1m_in_0.1s": Scenario(
            name="waypoint_1m_in_0.1s",
            description="wrist centre 1 m (a joint-1 rotation) in 0.1 s, then held",
            q0=list(q0),
            waypoints=[Waypoint(time=0.1, position=[float(x) for x in p_fast])],
            duration=d + 1.0,
            criteria=NO_CRITERIA,
        ),
    }


def extreme_commands(quick: bool = False) -> dict:
    """Runs :func:`extreme_scenarios`; name → numbers (see
    :func:`~drake_singular.experiments.stress.common.scenario_case`)."""
    out = {}
    for name, scenario in extreme_scenarios(quick).items():
        case = scenario_case(run_scenario(scenario), scenario)
        case["description"] = scenario.description
        out[name] = case
    return out
