"""Running a scenario: the simulation of its closed loop, the metrics, criteria and log.

:func:`run_scenario` builds the scenario's closed loop
(:func:`~drake_singular.scenarios.closed_loop.build_closed_loop`), simulates it and
returns a :class:`ScenarioResult`: the log (:func:`collect_log`), the metrics
(:func:`compute_metrics`, SI units) and the verdict against the scenario's criteria
(:func:`check_criteria`).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context, EventStatus

from drake_singular.laws.joint_space import VelocityLimits
from drake_singular.robots import elbow_posture_sign, get_robot
from drake_singular.scenarios.closed_loop import ClosedLoop, build_closed_loop
from drake_singular.scenarios.schema import Scenario, load_scenario

Progress = Callable[[float, float], None]


@dataclass
class ScenarioResult:
    """A run's metrics (SI units), its log (arrays, see :func:`collect_log`) and verdict."""

    metrics: dict
    log: dict
    passed: bool
    failures: list


def run_scenario(
    scenario: Scenario | str | Path,
    *,
    controller: str = "singularity",
    posture: str | None = None,
    progress: Progress | None = None,
) -> ScenarioResult:
    """Simulates a scenario (name, YAML path or Scenario) and returns metrics and log.

    Args:
        scenario: built-in name, path of a YAML file, or a Scenario.
        controller: a key of :data:`~drake_singular.scenarios.controllers.CONTROLLERS`.
        posture: overrides the scenario's posture (``up``/``down``).
        progress: optional callable(sim_time_s, duration_s) called about 20 times a
            simulated second.

    A run whose plant state becomes non-finite (a diverging baseline) stops there and
    is reported with ``metrics["nan"] = True``, not raised.
    """
    scenario = load_scenario(scenario)
    if posture is not None:
        scenario = dataclasses.replace(scenario, posture=posture)
        scenario.validate()
    loop = build_closed_loop(scenario, controller=controller)
    simulator = loop.make_simulator()
    if progress is not None:
        # A monitor, not chunked AdvanceTo calls: each AdvanceTo end publishes again,
        # which would log a second sample at the same time.
        simulator.set_monitor(_progress_monitor(progress, scenario.duration))
    wall0 = time.perf_counter()
    nan_abort = False
    try:
        simulator.AdvanceTo(scenario.duration)
    except RuntimeError as e:
        # A diverging baseline can drive the plant to NaN; record, don't crash.
        nan_abort = "nan" in str(e).lower() or "finite" in str(e).lower()
        if not nan_abort:
            raise
    wall = time.perf_counter() - wall0
    log = collect_log(loop, simulator.get_context())
    metrics = compute_metrics(log, scenario)
    metrics["sim_time_s"] = float(log["t"][-1]) if len(log["t"]) else 0.0
    metrics["wall_time_s"] = wall
    metrics["realtime_factor"] = metrics["sim_time_s"] / wall if wall > 0 else float("nan")
    if nan_abort:
        metrics["nan"] = True
    passed, failures = check_criteria(metrics, scenario)
    metrics["passed"] = passed
    metrics["failures"] = failures
    return ScenarioResult(metrics=metrics, log=log, passed=passed, failures=failures)


def _progress_monitor(progress: Progress, duration: float):
    last = [-1.0]

    def monitor(context: Context) -> EventStatus:
        t = context.get_time()
        if t - last[0] >= 0.05 or t >= duration:
            last[0] = t
            progress(t, duration)
        return EventStatus.Succeeded()

    return monitor


def collect_log(loop: ClosedLoop, root: Context) -> dict:
    """The log of a run of ``loop`` (root context ``root``): arrays over the N samples.

    Keys: ``t`` (s); ``q``, ``v`` (rad, rad/s); ``tau`` (N·m, per velocity); the
    operational point's ``p_WE``/``R_WE`` and desired ``p_WE_desired``/``R_WE_desired``
    (m, rotation matrices, W); ``measures``, ``active`` (N×k), ``directions`` (N×k×6),
    ``task_error`` (N×6), ``clipped`` (N×n, 1 where clipped); ``measure_names``,
    ``epsilons``, ``effort_limits``; ``position_lower``/``position_upper`` (rad) and
    ``velocity_limits`` (rad/s) of the control plant (3 rad/s where it has none);
    ``q_nominal`` (rad) and ``posture_null_error`` (N, rad: the part of q_nominal − q in
    the null space of the task Jacobian; zeros for an arm without redundancy); and the
    strings ``robot``, ``scenario``, ``controller``, ``posture``. Controller outputs are
    aligned to the state samples.
    """
    cp, ctrl, scenario = loop.control_plant, loop.controller, loop.scenario
    logs = {k: lg.FindLog(root) for k, lg in loop.loggers.items()}
    t = logs["state"].sample_times()
    x = logs["state"].data().T
    nq = cp.num_positions()
    q, v = x[:, :nq], x[:, nq:]

    def aligned(name):
        lg = logs[name]
        idx = np.clip(np.searchsorted(lg.sample_times(), t - 1e-9), 0, lg.num_samples() - 1)
        return lg.data().T[idx]

    B = cp.MakeActuationMatrix()
    p_WE, R_WE, p_d, R_d = _poses(loop, q, t)
    k = len(ctrl.singularity_names())
    q_nominal = np.array(scenario.nominal_posture or (q[0] if len(q) else []), dtype=float)
    return {
        "position_lower": np.asarray(cp.GetPositionLowerLimits(), dtype=float),
        "position_upper": np.asarray(cp.GetPositionUpperLimits(), dtype=float),
        "velocity_limits": VelocityLimits.from_plant(cp).limits,
        "q_nominal": q_nominal,
        "posture_null_error": _posture_null_error(loop, q, q_nominal),
        "t": t,
        "q": q,
        "v": v,
        "tau": aligned("actuation") @ B.T,
        "p_WE_desired": p_d,
        "R_WE_desired": R_d,
        "p_WE": p_WE,
        "R_WE": R_WE,
        "measures": aligned("singularity_measures"),
        "active": aligned("singularity_active"),
        "directions": aligned("singular_directions").reshape(len(t), k, 6),
        "task_error": aligned("task_error"),
        "clipped": aligned("actuation_clipped") @ B.T,
        "measure_names": np.array(ctrl.singularity_names()),
        "epsilons": ctrl.epsilons(),
        "effort_limits": loop.effort_limits,
        "robot": np.array(scenario.robot),
        "scenario": np.array(scenario.name),
        "controller": np.array(loop.controller_kind),
        "posture": np.array(scenario.posture),
    }


def _posture_null_error(loop: ClosedLoop, q: np.ndarray, q_nominal: np.ndarray) -> np.ndarray:
    """‖(I − J⁺J)(q_nominal − q)‖ (rad) at each sample, J the controlled rows of the
    operational point's Jacobian; zeros where the arm has no redundancy for its task."""
    cp, frame = loop.control_plant, loop.frame
    rows = list(get_robot(loop.scenario.robot).task_rows)
    out = np.zeros(len(q))
    if cp.num_velocities() <= len(rows) or cp.num_positions() != cp.num_velocities():
        return out
    ctx = cp.CreateDefaultContext()
    W = cp.world_frame()
    for i in range(len(q)):
        cp.SetPositions(ctx, q[i])
        J = cp.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W)
        J = J[rows]
        d = q_nominal - q[i]
        out[i] = float(np.linalg.norm(d - np.linalg.pinv(J) @ (J @ d)))
    return out


def _poses(loop: ClosedLoop, q: np.ndarray, t: np.ndarray):
    """(p_WE, R_WE, p_WE_desired, R_WE_desired) at each sample (m, rotation matrices)."""
    cp, traj, frame = loop.control_plant, loop.trajectory, loop.frame
    ctx = cp.CreateDefaultContext()
    N = len(t)
    p_WE, R_WE = np.zeros((N, 3)), np.zeros((N, 3, 3))
    p_d, R_d = np.zeros((N, 3)), np.zeros((N, 3, 3))
    t_end = traj.end_time()
    for i in range(N):
        cp.SetPositions(ctx, q[i])
        X = cp.CalcRelativeTransform(ctx, cp.world_frame(), frame)
        p_WE[i] = X.translation()
        R_WE[i] = X.rotation().matrix()
        Xd = traj.GetPose(min(t[i], t_end))
        p_d[i] = Xd.translation()
        R_d[i] = Xd.rotation().matrix()
    return p_WE, R_WE, p_d, R_d


def compute_metrics(log: dict, scenario: Scenario | None = None) -> dict:
    """The metrics of a run (SI units) from its log."""
    e = log["task_error"]
    lim = np.asarray(log["effort_limits"], float)
    tau, v = log["tau"], log["v"]
    names = [str(n) for n in log["measure_names"]]
    finite = bool(np.all(np.isfinite(tau)) and np.all(np.isfinite(log["q"])))
    e_p, e_R = e[:, 3:], e[:, :3]
    # Position error with the components along active translational directions removed.
    orth = np.linalg.norm(e_p, axis=1)
    for i in range(len(e_p)):
        dirs = [
            log["directions"][i, j, 3:]
            for j in range(len(names))
            if log["active"][i, j] > 0.5 and np.linalg.norm(log["directions"][i, j, 3:]) > 0.5
        ]
        if dirs:
            Q, _ = np.linalg.qr(np.array(dirs).T)
            r = e_p[i] - Q @ (Q.T @ e_p[i])
            orth[i] = np.linalg.norm(r)
    ratio = np.abs(tau) / lim
    q = log["q"]
    dist = np.minimum(q - log["position_lower"], log["position_upper"] - q)
    finite_limits = np.isfinite(dist).any(axis=0)
    null_err = np.asarray(log["posture_null_error"], float)
    steps = np.abs(np.diff(tau, axis=0))[1:] / lim if len(tau) > 2 else np.zeros((1, len(lim)))
    m = {
        "max_position_error_m": float(np.nanmax(np.linalg.norm(e_p, axis=1))),
        "max_orthogonal_error_m": float(np.nanmax(orth)),
        "max_orientation_error_rad": float(np.nanmax(np.linalg.norm(e_R, axis=1))),
        "final_position_error_m": float(np.linalg.norm(e_p[-1])),
        "final_orientation_error_rad": float(np.linalg.norm(e_R[-1])),
        "max_joint_speed_rad_s": float(np.nanmax(np.abs(v))),
        "max_torque_ratio": float(np.nanmax(ratio)),
        "max_torque_step_ratio": float(np.nanmax(steps)) if steps.size else 0.0,
        "saturated_fraction": float(np.mean(np.any(log["clipped"] > 0.5, axis=1))),
        "min_limit_distance_rad": (
            float(np.nanmin(dist[:, finite_limits])) if finite_limits.any() else float("inf")
        ),
        "max_joint_speed_ratio": float(np.nanmax(np.abs(v) / log["velocity_limits"])),
        "max_posture_null_error_rad": float(np.nanmax(null_err)) if null_err.size else 0.0,
        "final_posture_null_error_rad": float(null_err[-1]) if null_err.size else 0.0,
        "nan": not finite,
        "singularities_entered": [
            n for j, n in enumerate(names) if np.any(log["active"][:, j] > 0.5)
        ],
        "final_measures": {n: float(log["measures"][-1, j]) for j, n in enumerate(names)},
        "final_active": [n for j, n in enumerate(names) if log["active"][-1, j] > 0.5],
    }
    if scenario is not None:
        m["scenario"] = scenario.name
        m["posture"] = scenario.posture
    m["controller"] = str(log["controller"])
    return m


def check_criteria(metrics: dict, scenario: Scenario) -> tuple[bool, list]:
    """(passed, failures): each failure names the metric, its value and the bound."""
    c = scenario.criteria
    failures = []
    for key in (
        "max_orthogonal_error_m",
        "max_orientation_error_rad",
        "final_position_error_m",
        "final_orientation_error_rad",
        "max_joint_speed_rad_s",
        "max_torque_ratio",
        "max_torque_step_ratio",
        "max_joint_speed_ratio",
    ):
        bound = getattr(c, key)
        if bound is not None and not metrics[key] <= bound:
            failures.append(f"{key} = {metrics[key]:.4g} > {bound:.4g}")
    bound = c.min_limit_distance_rad
    if bound is not None and not metrics["min_limit_distance_rad"] >= bound:
        failures.append(
            f"min_limit_distance_rad = {metrics['min_limit_distance_rad']:.4g} < {bound:.4g}"
        )
    if metrics["nan"]:
        failures.append("nan: the run produced non-finite values")
    if c.leave_all and metrics["final_active"]:
        failures.append(f"still inside the neighbourhood of {metrics['final_active']} at the end")
    for name, bound in c.final_abs_measure.items():
        val = metrics["final_measures"].get(name, float("nan"))
        if not abs(val) <= bound:
            failures.append(f"final |s_{name}| = {abs(val):.4g} > {bound:.4g}")
    for name in c.final_sign_matches_posture:
        want = elbow_posture_sign(scenario.posture)
        val = metrics["final_measures"].get(name, 0.0)
        if not np.sign(val) == want:
            failures.append(
                f"final s_{name} = {val:.4g} has the wrong sign for posture {scenario.posture!r}"
            )
    return (not failures), failures


def save_log(log: dict, path: str | Path) -> None:
    """Writes ``log`` (arrays) to ``path`` as a compressed ``.npz``."""
    np.savez_compressed(path, **log)
