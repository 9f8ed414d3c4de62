"""Stress and fault tests of the singularity controller (issue 7), and ``drake-singular stress``.

What runs (on the PUMA 560, closed loop, unless said otherwise):

- **input faults** (:mod:`.faults`): an InputFaultInjector between the trajectory source
  and the controller makes ``X_WE_desired`` and ``V_WE_desired`` NaN for 50 ms, once
  with ``on_invalid_input="hold"`` (the run must complete, ``input_fault`` = 1 during
  the fault, torques finite and within limits, tracking recovered after) and once
  with ``"raise"`` (the run must stop with a ValueError naming the port);
- **extreme commands** (:mod:`.extremes`): a target 0.5 m beyond full stretch along the
  shoulder→wrist line, a wrist-centre target on joint 1's axis inside the base, and a
  1 m waypoint in 0.1 s (≈ 10× the speed the arm can follow);
- **model error and faults** (:func:`fault_variants`): joint friction, an unknown
  1 kg payload, sensor noise and halved torque limits, each a variant of a built-in
  scenario run through :func:`~drake_singular.scenarios.run.run_scenario` — PUMA
  scenarios and the 7-DoF iiwa 14's ``iiwa_wrist_line``;
- **long run** (:mod:`.long_run`): 60 s of repeated entries into and exits out of the
  elbow and wrist locks, with error statistics per 10 s window and the process's
  resident memory at 10 s and at the end;
- **random inputs** (:mod:`.probe`): ``actuation`` by FixValue + Eval at random
  configurations (exact single, double and triple singularities included), random
  desired motion and random held Type 2 directions.

A run is **unbounded** (:func:`is_unbounded`) if any logged value is non-finite, a joint
speed exceeds :data:`MAX_JOINT_SPEED_RAD_S`, or the position error exceeds the commanded
excursion (max |p_d(t) − p_d(0)|, the error of an arm that does not move at all) by more
than :data:`POSITION_ERROR_MARGIN_M`.
"""

from drake_singular.experiments.stress.common import (
    MAX_JOINT_SPEED_RAD_S,
    NO_CRITERIA,
    POSITION_ERROR_MARGIN_M,
    Q_LOCKS,
    Q_REGULAR,
    commanded_excursion,
    is_unbounded,
    rss_mb,
    scenario_case,
    simulate_closed_loop,
)
from drake_singular.experiments.stress.extremes import extreme_commands, extreme_scenarios
from drake_singular.experiments.stress.faults import (
    FAULT_VARIANTS,
    fault_scenario,
    fault_variants,
    input_fault_run,
)
from drake_singular.experiments.stress.long_run import long_run, long_run_scenario
from drake_singular.experiments.stress.probe import (
    SNAP_SETS,
    ActuationProbe,
    random_actuation_checks,
    random_inputs,
)
from drake_singular.experiments.stress.report import REDUNDANT_ARM_SCENARIO, run_stress

__all__ = [
    "FAULT_VARIANTS",
    "MAX_JOINT_SPEED_RAD_S",
    "NO_CRITERIA",
    "POSITION_ERROR_MARGIN_M",
    "Q_LOCKS",
    "Q_REGULAR",
    "REDUNDANT_ARM_SCENARIO",
    "SNAP_SETS",
    "ActuationProbe",
    "commanded_excursion",
    "extreme_commands",
    "extreme_scenarios",
    "fault_scenario",
    "fault_variants",
    "input_fault_run",
    "is_unbounded",
    "long_run",
    "long_run_scenario",
    "random_actuation_checks",
    "random_inputs",
    "rss_mb",
    "run_stress",
    "scenario_case",
    "simulate_closed_loop",
]
