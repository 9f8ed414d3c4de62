"""The cost of a tick of our controller, and the wall-time ratio to Drake's C++
InverseDynamicsController on the same plant and joint trajectory."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_singular.experiments.bench.floor import floor_wall_time
from drake_singular.robots import get_robot
from drake_singular.scenarios import Scenario, load_scenario
from drake_singular.scenarios.closed_loop import build_closed_loop
from drake_singular.scenarios.run import ScenarioResult, run_scenario
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import SingularityController
from drake_singular.systems.ports import INPUT_NAMES

TICK_SCENARIO = "elbow_wrist_exit"


def _desired_inputs(trajectory, t: float):
    """(X, V, A) of the PoseTrajectorySource at time t (held outside the trajectory)."""
    t0, t1 = trajectory.start_time(), trajectory.end_time()
    inside = t0 <= t <= t1
    X = trajectory.GetPose(min(max(t, t0), t1))
    V = trajectory.GetVelocity(t) if inside else np.zeros(6)
    A = trajectory.GetAcceleration(t) if inside else np.zeros(6)
    return X, np.asarray(V).reshape(6), np.asarray(A).reshape(6)


def time_actuation(
    controller: LeafSystem, states: Sequence, desired: Sequence, *, min_ticks: int = 5000
) -> np.ndarray:
    """µs per ``actuation`` evaluation of ``controller``, replaying ``states``.

    Each tick FixValue's the state and desired inputs of one logged sample (which
    invalidates the controller's tick cache), times ``actuation.Eval`` alone with
    ``time.perf_counter``, then applies the controller's update of the held Type 2
    directions (the forced twin of its periodic unrestricted update) as the simulator
    would. The sequence is replayed until ``min_ticks`` ticks are timed. ``desired``
    holds (X_WE, V_WE, A_WE) per state.
    """
    ctx = controller.CreateDefaultContext()
    ports = {name: controller.GetInputPort(name) for name in INPUT_NAMES}
    act = controller.GetOutputPort("actuation")
    has_update = ctx.num_discrete_state_groups() > 0
    scratch = controller.CreateDefaultContext()  # its State receives the update
    Xs = [AbstractValue.Make(X) for X, _, _ in desired]
    out = []
    clock = time.perf_counter
    while len(out) < min_ticks:
        for i, x in enumerate(states):
            ports["estimated_state"].FixValue(ctx, x)
            ports["X_WE_desired"].FixValue(ctx, Xs[i])
            ports["V_WE_desired"].FixValue(ctx, desired[i][1])
            ports["A_WE_desired"].FixValue(ctx, desired[i][2])
            t0 = clock()
            act.Eval(ctx)
            out.append(clock() - t0)
            if has_update:
                scratch.SetDiscreteState(ctx.get_discrete_state())
                controller.CalcForcedUnrestrictedUpdate(ctx, scratch.get_mutable_state())
                ctx.SetDiscreteState(scratch.get_discrete_state())
            if len(out) >= min_ticks and i == len(states) - 1:
                break
    return 1e6 * np.array(out)


def _idc_wall_time(scenario: Scenario, q_log, t_log, *, chunk: float = 0.05) -> float:
    """Wall time (s) of the scenario's plant following q(t) under Drake's C++
    InverseDynamicsController (same gains bandwidth as ours: k_p = 400, k_d = 40), with
    a state and an actuation logger, advanced in ``chunk``-s steps."""
    robot = get_robot(scenario.robot)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    instance = robot.add(plant, friction=scenario.friction)
    plant.Finalize()
    control_plant = robot.make_plant()
    n = control_plant.num_velocities()
    idc = builder.AddSystem(
        InverseDynamicsController(
            robot=control_plant,
            kp=np.full(n, 400.0),
            ki=np.zeros(n),
            kd=np.full(n, 40.0),
            has_reference_acceleration=False,
        )
    )
    traj = PiecewisePolynomial.CubicShapePreserving(t_log, q_log.T, zero_end_point_derivatives=True)
    source = builder.AddSystem(TrajectorySource(traj, output_derivative_order=1))
    builder.Connect(plant.get_state_output_port(instance), idc.GetInputPort("estimated_state"))
    builder.Connect(source.get_output_port(), idc.GetInputPort("desired_state"))
    builder.Connect(idc.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))
    LogVectorOutput(plant.get_state_output_port(instance), builder, 0.0)
    LogVectorOutput(idc.GetOutputPort("actuation"), builder, 0.0)
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), instance, q_log[0])
    sim.Initialize()
    duration = float(t_log[-1])
    wall0 = time.perf_counter()
    t = 0.0
    while t < duration - 1e-12:
        t = min(t + chunk, duration)
        sim.AdvanceTo(t)
    return time.perf_counter() - wall0


def tick_cost(
    *,
    scenario: str = TICK_SCENARIO,
    min_ticks: int = 5000,
    pairs: int = 3,
    first_run: ScenarioResult | None = None,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Cost of our controller on ``scenario``.

    - ``controller_us_per_tick_median`` / ``_p95``: :func:`time_actuation` on the
      states of a closed-loop run, in a fresh controller and context.
    - ``realtime_factor``: simulated / wall time of the closed-loop runs (median).
    - ``wall_ratio_vs_cpp_idc``: ``pairs`` alternated pairs (our closed-loop run, the
      same plant following the logged q(t) — a cubic shape-preserving
      PiecewisePolynomial fed as ``desired_state`` = [q; q̇] — under Drake's C++
      InverseDynamicsController); the median of the pairwise wall-time ratios.
    - ``python_floor_ratio_vs_cpp_idc``: the same for the bare Python OSC LeafSystem of
      :mod:`.floor` following the scenario's pose trajectory, timed within each pair.
    - ``numeric_6dof_us_per_tick_median``: :func:`time_actuation` of the controller with
      the numeric (SVD) model on the same plant and states (PUMA: its six rows).

    ``first_run`` (a ScenarioResult of ours on ``scenario``) is used as the first pair's
    closed-loop run. Returns the figures and the runs' raw numbers.
    """
    sc = load_scenario(scenario)
    loop = build_closed_loop(sc)
    runs = [first_run] if first_run is not None else []
    ours_wall, idc_wall, floor_wall = [], [], []
    for i in range(pairs):
        if i >= len(runs):
            runs.append(run_scenario(sc))
        r = runs[i]
        ours_wall.append(r.metrics["wall_time_s"])
        idc_wall.append(_idc_wall_time(sc, r.log["q"], r.log["t"]))
        floor_wall.append(floor_wall_time(sc, loop.q0, loop.trajectory))
        if progress is not None:
            progress(
                f"pair {i + 1}/{pairs}: ours {ours_wall[-1]:.2f} s, C++ IDC "
                f"{idc_wall[-1]:.3f} s, Python floor {floor_wall[-1]:.3f} s"
            )
    log = runs[0].log
    states = [np.r_[q, v] for q, v in zip(log["q"], log["v"], strict=True)]
    desired = [_desired_inputs(loop.trajectory, t) for t in log["t"]]
    us = time_actuation(loop.controller, states, desired, min_ticks=min_ticks)
    # Ticks inside a singular neighbourhood run the strategy (up to 2^k blended
    # subsets); outside, plain OSC. The replay repeats the log, so does the mask.
    inside = np.resize(np.any(np.abs(log["measures"]) < log["epsilons"], axis=1), us.size)
    sim_time = float(log["t"][-1])
    us_numeric = _numeric_ticks(loop, states, desired, min_ticks=max(min_ticks // 5, 500))
    return {
        "scenario": scenario,
        **_tick_figures(us, inside),
        "numeric_6dof_us_per_tick_median": float(np.median(us_numeric)),
        "numeric_6dof_us_per_tick_p95": float(np.percentile(us_numeric, 95)),
        "python_floor_ratio_vs_cpp_idc": float(
            np.median(np.array(floor_wall) / np.array(idc_wall))
        ),
        "realtime_factor": float(np.median([sim_time / w for w in ours_wall])),
        "wall_ratio_vs_cpp_idc": float(np.median(np.array(ours_wall) / np.array(idc_wall))),
        "pairs": [
            {
                "ours_wall_s": float(a),
                "cpp_idc_wall_s": float(b),
                "python_floor_wall_s": float(c),
                "ratio": float(a / b),
            }
            for a, b, c in zip(ours_wall, idc_wall, floor_wall, strict=True)
        ],
        "sim_time_s": sim_time,
        "cpp_idc_realtime_factor": float(np.median([sim_time / w for w in idc_wall])),
    }


def _numeric_ticks(loop: Any, states: Sequence, desired: Sequence, *, min_ticks: int):
    """µs per tick of the controller with the numeric (SVD) model on ``loop``'s plant."""
    numeric = SingularityController(
        loop.control_plant,
        loop.frame,
        singularities=GenericSingularities(loop.control_plant, loop.frame),
        effort_limits=loop.effort_limits,
    )
    return time_actuation(numeric, states, desired, min_ticks=min_ticks)


def _tick_figures(us: np.ndarray, inside: np.ndarray) -> dict:
    """Median, p95 and percentiles of µs per tick, inside and outside the neighbourhoods."""
    return {
        "controller_us_per_tick_median": float(np.median(us)),
        "controller_us_per_tick_p95": float(np.percentile(us, 95)),
        "controller_us_per_tick_p99": float(np.percentile(us, 99)),
        "controller_us_per_tick_percentiles": {
            str(p): float(np.percentile(us, p)) for p in (10, 50, 90, 95, 99)
        },
        "controller_us_per_tick_median_inside_neighbourhood": (
            float(np.median(us[inside])) if inside.any() else None
        ),
        "controller_us_per_tick_median_outside": (
            float(np.median(us[~inside])) if (~inside).any() else None
        ),
        "fraction_of_ticks_inside_neighbourhood": float(np.mean(inside)),
        "ticks_timed": int(us.size),
    }
