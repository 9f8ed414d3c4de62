"""``drake-singular bench``: every scenario × every controller, and the cost of a tick.

Three measurements in one run (JSON and a markdown table):

1. **Scenario matrix**: :func:`~drake_singular.scenarios.run.run_scenario` for each
   scenario and controller kind (ours is ``singularity``; the baselines are those of
   :mod:`drake_singular.systems.baselines`) — the run's metrics and its pass/fail against the
   scenario's own criteria.
2. **Cost of a tick** of our controller on ``elbow_wrist_exit`` (see :func:`tick_cost`):
   µs per ``actuation`` evaluation (median, 95th percentile) replaying a run's states,
   the closed-loop realtime factor, and the wall-time ratio to the same plant
   following the same joint trajectory under Drake's C++ InverseDynamicsController.
3. **Scaling** of the generic (SVD) singularity path with the number of joints, on
   planar chains of 3, 6, 12 and 24 revolute joints (:func:`scaling`).

``--quick`` runs every controller on two scenarios (``elbow_wrist_exit``, the paper's
Fig. 4, and ``line_through_wrist``, a regular line crossing the wrist lock), the tick
cost with the minimum sizes (5,000 ticks, 3 pairs) and the scaling with 200 ticks per
chain.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

#: The scenarios and controllers of ``--quick``.
QUICK_SCENARIOS = ("elbow_wrist_exit", "line_through_wrist")
TICK_SCENARIO = "elbow_wrist_exit"
CHAIN_SIZES = (3, 6, 12, 24)


def controller_kinds() -> list[str]:
    """Ours first, then the baselines, in registration order."""
    from drake_singular.scenarios.controllers import CONTROLLERS

    return ["singularity"] + [k for k in CONTROLLERS if k != "singularity"]


# -- 1. the scenario matrix ---------------------------------------------------------------

_RUN_KEYS = (
    "max_orthogonal_error_m",
    "max_position_error_m",
    "max_orientation_error_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    "max_joint_speed_rad_s",
    "max_torque_ratio",
    "max_torque_step_ratio",
    "saturated_fraction",
    "nan",
    "singularities_entered",
    "final_active",
    "sim_time_s",
    "wall_time_s",
    "realtime_factor",
)


def _summary(result, scenario: str, controller: str) -> dict:
    m = result.metrics
    row = {"scenario": scenario, "controller": controller}
    row.update({k: m[k] for k in _RUN_KEYS})
    row["passed"] = bool(result.passed)
    row["failures"] = list(result.failures)
    return row


def run_matrix(scenarios, controllers, *, progress=None, reuse=None) -> list[dict]:
    """One row of metrics per (scenario, controller); ``reuse`` maps such a pair to an
    already computed ScenarioResult."""
    from drake_singular.scenarios.run import run_scenario

    rows = []
    for s in scenarios:
        for c in controllers:
            result = (reuse or {}).get((s, c))
            if result is None:
                result = run_scenario(s, controller=c)
            rows.append(_summary(result, s, c))
            if progress is not None:
                progress(rows[-1])
    return rows


# -- 2. the cost of a tick ------------------------------------------------------------------


def _desired_inputs(trajectory, t):
    """(X, V, A) of the PoseTrajectorySource at time t (held outside the trajectory)."""
    t0, t1 = trajectory.start_time(), trajectory.end_time()
    inside = t0 <= t <= t1
    X = trajectory.GetPose(min(max(t, t0), t1))
    V = trajectory.GetVelocity(t) if inside else np.zeros(6)
    A = trajectory.GetAcceleration(t) if inside else np.zeros(6)
    return X, np.asarray(V).reshape(6), np.asarray(A).reshape(6)


def time_actuation(controller, states, desired, *, min_ticks: int = 5000) -> np.ndarray:
    """µs per ``actuation`` evaluation of ``controller``, replaying ``states``.

    Each tick FixValue's the state and desired inputs of one logged sample (which
    invalidates the controller's tick cache), times ``actuation.Eval`` alone with
    ``time.perf_counter``, then applies the controller's periodic discrete update (the
    held Type 2 directions) as the simulator would. The sequence is replayed until
    ``min_ticks`` ticks are timed.
    """
    from pydrake.common.value import AbstractValue

    ctx = controller.CreateDefaultContext()
    ports = {
        name: controller.GetInputPort(name)
        for name in ("estimated_state", "X_WE_desired", "V_WE_desired", "A_WE_desired")
    }
    act = controller.GetOutputPort("actuation")
    has_update = ctx.num_discrete_state_groups() > 0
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
                ctx.SetDiscreteState(controller.EvalUniquePeriodicDiscreteUpdate(ctx))
            if len(out) >= min_ticks and i == len(states) - 1:
                break
    return 1e6 * np.array(out)


def _idc_wall_time(scenario, q_log, t_log, *, chunk: float = 0.05) -> float:
    """Wall time (s) of the scenario's plant following q(t) under Drake's C++
    InverseDynamicsController (same gains bandwidth as ours: k_p = 400, k_d = 40), with
    a state and an actuation logger, advanced in the same chunks as run_scenario."""
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.controllers import InverseDynamicsController
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from drake_singular.robots import add_puma560
    from drake_singular.scenarios.run import make_control_plant

    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    instance = add_puma560(plant, friction=scenario.friction)
    plant.Finalize()
    control_plant = make_control_plant(scenario.robot)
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
    first_run=None,
    progress=None,
) -> dict:
    """Cost of our controller on ``scenario``.

    - ``controller_us_per_tick_median`` / ``_p95``: :func:`time_actuation` on the
      states of a closed-loop run, in a fresh controller and context.
    - ``realtime_factor``: simulated / wall time of the closed-loop runs (median).
    - ``wall_ratio_vs_cpp_idc``: ``pairs`` alternated pairs (our closed-loop run, the
      same plant following the logged q(t) — a cubic shape-preserving
      PiecewisePolynomial fed as ``desired_state`` = [q; q̇] — under Drake's C++
      InverseDynamicsController); the median of the pairwise wall-time ratios.

    ``first_run`` (a ScenarioResult of ours on ``scenario``) is used as the first pair's
    closed-loop run. Returns the figures and the runs' raw numbers.
    """
    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.run import build_scenario_diagram, run_scenario

    sc = load_scenario(scenario)
    runs = [first_run] if first_run is not None else []
    ours_wall, idc_wall = [], []
    for i in range(pairs):
        if i >= len(runs):
            runs.append(run_scenario(sc))
        r = runs[i]
        ours_wall.append(r.metrics["wall_time_s"])
        idc_wall.append(_idc_wall_time(sc, r.log["q"], r.log["t"]))
        if progress is not None:
            progress(
                f"pair {i + 1}/{pairs}: ours {ours_wall[-1]:.2f} s, C++ IDC {idc_wall[-1]:.3f} s"
            )
    log = runs[0].log
    parts = build_scenario_diagram(sc)
    ctrl, traj = parts["controller"], parts["trajectory"]
    states = [np.r_[q, v] for q, v in zip(log["q"], log["v"], strict=True)]
    desired = [_desired_inputs(traj, t) for t in log["t"]]
    us = time_actuation(ctrl, states, desired, min_ticks=min_ticks)
    ratios = np.array(ours_wall) / np.array(idc_wall)
    # Ticks inside a singular neighbourhood run the strategy (up to 2^k blended
    # subsets); outside, plain OSC. The replay repeats the log, so does the mask.
    inside = np.any(np.abs(log["measures"]) < log["epsilons"], axis=1)
    inside = np.resize(inside, us.size)
    sim_time = float(log["t"][-1])
    return {
        "scenario": scenario,
        "controller_us_per_tick_median": float(np.median(us)),
        "controller_us_per_tick_p95": float(np.percentile(us, 95)),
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
        "realtime_factor": float(np.median([sim_time / w for w in ours_wall])),
        "wall_ratio_vs_cpp_idc": float(np.median(ratios)),
        "pairs": [
            {"ours_wall_s": float(a), "cpp_idc_wall_s": float(b), "ratio": float(a / b)}
            for a, b in zip(ours_wall, idc_wall, strict=True)
        ],
        "sim_time_s": sim_time,
        "cpp_idc_realtime_factor": float(np.median([sim_time / w for w in idc_wall])),
    }


# -- 3. scaling on planar chains ------------------------------------------------------------


def planar_chain(
    n: int, *, total_length: float = 1.5, mass: float = 1.0, effort_limit: float = 200.0
):
    """A finalized continuous MultibodyPlant of n revolute joints about z in series.

    Links are uniform 4 cm-square bars of length ``total_length``/n (m) and ``mass``
    kg, each joint actuated with |τ| ≤ ``effort_limit`` N·m; gravity (−z) is normal to
    the plane of motion. Returns (plant, the tip frame ``ee``).
    """
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import FixedOffsetFrame, RevoluteJoint, SpatialInertia

    if n < 2:
        raise ValueError(f"a planar chain needs n >= 2 joints, got {n}")
    length = total_length / n
    plant = MultibodyPlant(0.0)
    # A bar along +x from its joint: centre of mass at (length/2, 0, 0) of the body.
    M_BBo = SpatialInertia.SolidBoxWithMass(mass, length, 0.04, 0.04).Shift([-length / 2, 0.0, 0.0])
    parent = plant.world_frame()
    for i in range(n):
        body = plant.AddRigidBody(f"link{i + 1}", M_BBo)
        joint = plant.AddJoint(
            RevoluteJoint(f"joint{i + 1}", parent, body.body_frame(), [0.0, 0.0, 1.0], damping=0.0)
        )
        plant.AddJointActuator(f"motor{i + 1}", joint).set_effort_limit(effort_limit)
        parent = plant.AddFrame(
            FixedOffsetFrame(
                f"link{i + 1}_tip", body.body_frame(), RigidTransform([length, 0.0, 0.0])
            )
        )
    ee = plant.AddFrame(FixedOffsetFrame("ee", parent, RigidTransform()))
    plant.Finalize()
    return plant, ee


def scaling(sizes=CHAIN_SIZES, *, ticks: int = 1000, seed: int = 0, progress=None) -> dict:
    """µs per ``actuation`` tick of SingularityController with the generic (SVD) model
    on planar chains (:func:`planar_chain`), task rows (ωz, vx, vy).

    ``ticks`` random states (q ~ U(−1, 1) rad, v ~ N(0, 0.3²) rad/s, fixed seed), the
    desired pose 1 cm from the current one; timed as :func:`time_actuation`.
    """
    from drake_singular.singularities.numeric import GenericSingularities
    from drake_singular.systems.controller import SingularityController

    out = {}
    rng = np.random.default_rng(seed)
    for n in sizes:
        plant, ee = planar_chain(n)
        model = GenericSingularities(plant, ee, task_rows=(2, 3, 4))
        ctrl = SingularityController(plant, ee, singularities=model, task_rows=(2, 3, 4))
        ctx = plant.CreateDefaultContext()
        states, desired = [], []
        for _ in range(ticks):
            q = rng.uniform(-1.0, 1.0, n)
            v = rng.normal(0.0, 0.3, n)
            plant.SetPositions(ctx, q)
            X = plant.CalcRelativeTransform(ctx, plant.world_frame(), ee)
            from pydrake.math import RigidTransform

            states.append(np.r_[q, v])
            desired.append(
                (
                    RigidTransform(X.rotation(), X.translation() + [0.01, 0.0, 0.0]),
                    np.zeros(6),
                    np.zeros(6),
                )
            )
        us = time_actuation(ctrl, states, desired, min_ticks=ticks)
        # Sanity of what was timed: finite torques, and how often a neighbourhood was active.
        check = ctrl.CreateDefaultContext()
        active = finite = 0
        checked = list(zip(states[:50], desired[:50], strict=True))
        for x, (X, V, A) in checked:
            from pydrake.common.value import AbstractValue

            ctrl.GetInputPort("estimated_state").FixValue(check, x)
            ctrl.GetInputPort("X_WE_desired").FixValue(check, AbstractValue.Make(X))
            ctrl.GetInputPort("V_WE_desired").FixValue(check, V)
            ctrl.GetInputPort("A_WE_desired").FixValue(check, A)
            finite += bool(np.all(np.isfinite(ctrl.GetOutputPort("actuation").Eval(check))))
            active += bool(np.any(ctrl.GetOutputPort("singularity_active").Eval(check) > 0.5))
        out[str(n)] = {
            "joints": n,
            "us_per_tick_median": float(np.median(us)),
            "us_per_tick_p95": float(np.percentile(us, 95)),
            "ticks_timed": int(us.size),
            "finite_fraction": finite / len(checked),
            "active_fraction": active / len(checked),
        }
        if progress is not None:
            progress(f"planar chain n={n}: {out[str(n)]['us_per_tick_median']:.0f} µs/tick")
    return out


# -- report ------------------------------------------------------------------------------------


def _fmt(x, scale=1.0, digits=3):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "—"
    v = x * scale
    if abs(v) < 1e-6:
        return "0"  # round-off (e.g. an arm that never moves)
    return f"{v:.{digits}g}" if abs(v) < 1e4 else f"{v:.2e}"


def markdown(report: dict) -> str:
    """The report as markdown: a pass pivot, the metrics table, the tick cost, scaling."""
    rows = report["runs"]
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    by = {(r["scenario"], r["controller"]): r for r in rows}
    lines = [f"### drake-singular bench{' --quick' if report.get('quick') else ''}", ""]
    load = report.get("load_average_1_5_15_min")
    lines.append(
        f"drake {report['drake_version']}, Python {report['python']}, {report['machine']}"
        + (f" (load average {load[0]:.1f} at the end)" if load else "")
        + ". Pass = the scenario's own criteria."
    )
    lines += [
        "",
        "| scenario | " + " | ".join(controllers) + " |",
        "|---|" + "---|" * len(controllers),
    ]
    for s in scenarios:
        cells = []
        for c in controllers:
            r = by.get((s, c))
            cells.append("—" if r is None else ("**pass**" if r["passed"] else "fail"))
        lines.append(f"| {s} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "| scenario | controller | orth. err (mm) | orient. err (mrad) | "
        "final pos. err (mm) | max joint speed (rad/s) | max torque step (% limit) | "
        "saturated (% ticks) | pass |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for s in scenarios:
        for c in controllers:
            r = by.get((s, c))
            if r is None:
                continue
            lines.append(
                f"| {s} | {c} | {_fmt(r['max_orthogonal_error_m'], 1e3)} | "
                f"{_fmt(r['max_orientation_error_rad'], 1e3)} | "
                f"{_fmt(r['final_position_error_m'], 1e3)} | "
                f"{_fmt(r['max_joint_speed_rad_s'])} | {_fmt(r['max_torque_step_ratio'], 100)} | "
                f"{_fmt(r['saturated_fraction'], 100)} | "
                f"{'**pass**' if r['passed'] else 'fail' + (' (NaN)' if r['nan'] else '')} |"
            )
    tc = report.get("tick_cost")
    if tc:
        lines += [
            "",
            f"Cost of our controller on {tc['scenario']} ({tc['ticks_timed']} ticks "
            f"replayed): **{tc['controller_us_per_tick_median']:.0f} µs** per 1 kHz tick "
            f"(median; p95 {tc['controller_us_per_tick_p95']:.0f} µs; median "
            f"{tc['controller_us_per_tick_median_outside']:.0f} µs outside the singular "
            f"neighbourhoods, {tc['controller_us_per_tick_median_inside_neighbourhood']:.0f} µs "
            f"on the {100 * tc['fraction_of_ticks_inside_neighbourhood']:.0f} % of ticks inside);"
            f" closed-loop "
            f"realtime factor **{tc['realtime_factor']:.2f}** (C++ InverseDynamicsController "
            f"on the same plant and q(t): {tc['cpp_idc_realtime_factor']:.1f}); wall-time "
            f"ratio to it **{tc['wall_ratio_vs_cpp_idc']:.1f}** (median of "
            f"{len(tc['pairs'])} alternated pairs). Targets: ratio ≤ 3, realtime ≥ 10.",
        ]
    sc = report.get("scaling")
    if sc:
        lines += [
            "",
            "| planar chain joints | " + " | ".join(sc) + " |",
            "|---|" + "---:|" * len(sc),
            "| µs per tick (median), generic SVD model | "
            + " | ".join(f"{v['us_per_tick_median']:.0f}" for v in sc.values())
            + " |",
            "| p95 | " + " | ".join(f"{v['us_per_tick_p95']:.0f}" for v in sc.values()) + " |",
        ]
    return "\n".join(lines) + "\n"


def run_bench(*, quick: bool = False, scenarios=None, controllers=None, progress=None) -> dict:
    """The whole benchmark as a JSON-able dict (see the module docstring)."""
    from importlib import metadata

    from drake_singular.scenarios import list_scenarios
    from drake_singular.scenarios.run import run_scenario

    say = progress or (lambda msg: None)
    if scenarios is None:
        scenarios = list(QUICK_SCENARIOS) if quick else sorted(list_scenarios())
    if controllers is None:
        controllers = controller_kinds()
    t_start = time.perf_counter()
    reuse = {}
    first = None
    if "singularity" in controllers:
        first = run_scenario(TICK_SCENARIO)  # the tick cost's first pair, reused below
        if TICK_SCENARIO in scenarios:
            reuse[(TICK_SCENARIO, "singularity")] = first

    def row_done(r):
        say(
            f"{r['scenario']:>20s} × {r['controller']:<17s} "
            f"{'pass' if r['passed'] else 'FAIL'}  ({r['wall_time_s']:.1f} s)"
        )

    rows = run_matrix(scenarios, controllers, progress=row_done, reuse=reuse)
    report = {
        "drake_version": metadata.version("drake"),
        "python": platform.python_version(),
        "machine": f"{platform.machine()}, {_cpu_count()} cores",
        "quick": quick,
        "scenarios": list(scenarios),
        "controllers": list(controllers),
        "runs": rows,
    }
    if first is not None:
        tc = tick_cost(min_ticks=5000, pairs=3, first_run=first, progress=say)
        report["tick_cost"] = tc
        for key in (
            "controller_us_per_tick_median",
            "controller_us_per_tick_p95",
            "realtime_factor",
            "wall_ratio_vs_cpp_idc",
        ):
            report[key] = tc[key]
    report["scaling"] = scaling(ticks=200 if quick else 1000, progress=say)
    report["bench_wall_time_s"] = time.perf_counter() - t_start
    report["load_average_1_5_15_min"] = list(_load_average())
    return report


def _load_average():
    import os

    # Wall-clock figures on a shared machine depend on its load: record it.
    return os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3


def _cpu_count() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


# -- command line ------------------------------------------------------------------------------


def bench_add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="PATH", type=Path, help="write the full report as JSON")
    parser.add_argument(
        "--markdown", metavar="PATH", type=Path, help="write the tables as markdown (also printed)"
    )
    parser.add_argument(
        "--quick",
        action="store_true",
        help="every controller on %s only, minimum tick-cost sizes, 200 ticks "
        "per chain (< 3 min on 2 cores)" % ", ".join(QUICK_SCENARIOS),
    )
    parser.add_argument(
        "--scenario", action="append", metavar="NAME", help="run only this scenario (repeatable)"
    )
    parser.add_argument(
        "--controller",
        action="append",
        metavar="KIND",
        help="run only this controller kind (repeatable)",
    )


def bench_cli(args: argparse.Namespace) -> int:
    import sys

    from drake_singular.cli import UsageError
    from drake_singular.scenarios import list_scenarios

    known_s = list_scenarios()
    for s in args.scenario or []:
        if s not in known_s:
            raise UsageError(f"unknown scenario {s!r}; known: {sorted(known_s)}")
    kinds = controller_kinds()
    for c in args.controller or []:
        if c not in kinds:
            raise UsageError(f"unknown controller {c!r}; known: {kinds}")
    for path in (args.json, args.markdown):
        if path is not None and not path.parent.exists():
            raise UsageError(f"directory of {path} does not exist")

    def say(msg):
        print(msg, file=sys.stderr, flush=True)

    report = run_bench(
        quick=args.quick, scenarios=args.scenario, controllers=args.controller, progress=say
    )
    text = markdown(report)
    print(text)
    if args.json is not None:
        args.json.write_text(json.dumps(report, indent=1, default=_json_default) + "\n")
    if args.markdown is not None:
        args.markdown.write_text(text)
    return 0


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.bool_):
        return bool(x)
    raise TypeError(f"not JSON serializable: {type(x).__name__}")
