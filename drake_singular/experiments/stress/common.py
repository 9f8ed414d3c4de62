"""What every stress run shares: the boundedness rule, memory readings, the simulation loop."""

from __future__ import annotations

import resource
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from drake_singular.scenarios import Criteria, Scenario
from drake_singular.scenarios.closed_loop import ClosedLoop
from drake_singular.scenarios.run import ScenarioResult

#: A joint faster than this (rad/s) counts as unbounded (the PUMA's joints do ≲ 4 rad/s).
MAX_JOINT_SPEED_RAD_S = 20.0
#: Position error allowed beyond the commanded excursion before a run counts as unbounded (m).
POSITION_ERROR_MARGIN_M = 0.5
#: A regular start pose of the PUMA (the one of ``line_through_wrist``), rad.
Q_REGULAR = (0.0, 0.3, -1.2, 0.0, 0.2, 0.0)
#: The start of ``elbow_wrist_exit``: snapped to the elbow and wrist locks.
Q_LOCKS = (0.0, 0.3, -1.5238184104468135, 0.0, 0.0, 0.0)
#: Acceptance criteria switched off: the stress runs report their numbers instead.
NO_CRITERIA = Criteria(
    max_orthogonal_error_m=None,
    max_orientation_error_rad=None,
    final_position_error_m=None,
    final_orientation_error_rad=None,
    max_joint_speed_rad_s=None,
    max_torque_ratio=None,
    max_torque_step_ratio=None,
)


def rss_mb() -> dict:
    """Resident memory of this process (MB): current (VmRSS) and peak (VmHWM).

    Falls back to ``getrusage`` (peak only) where ``/proc`` is not available.
    """
    out = {}
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            key, _, val = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out["current" if key == "VmRSS" else "peak"] = int(val.split()[0]) / 1024.0
    except OSError:
        pass
    if "peak" not in out:
        out["peak"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    out.setdefault("current", float("nan"))
    return out


def is_unbounded(
    *, nonfinite: bool, max_joint_speed: float, max_position_error: float, excursion: float
) -> bool:
    """A run is unbounded if any logged value is non-finite, a joint speed exceeds
    :data:`MAX_JOINT_SPEED_RAD_S` (rad/s), or the position error (m) exceeds the
    commanded excursion (m, the error of an arm that does not move at all) by more than
    :data:`POSITION_ERROR_MARGIN_M`."""
    return bool(
        nonfinite
        or not max_joint_speed <= MAX_JOINT_SPEED_RAD_S
        or not max_position_error <= excursion + POSITION_ERROR_MARGIN_M
    )


def commanded_excursion(trajectory: Any, t_end: float, step: float = 0.01) -> float:
    """max over t of |p_d(t) − p_d(0)| (m): the position error of an arm that stays put."""
    p0 = trajectory.GetPose(trajectory.start_time()).translation()
    ts = np.arange(trajectory.start_time(), min(t_end, trajectory.end_time()) + step, step)
    return max(float(np.linalg.norm(trajectory.GetPose(t).translation() - p0)) for t in ts)


def simulate_closed_loop(
    loop: ClosedLoop, *, checkpoints: Iterable[float] = (), chunk: float = 0.05
) -> dict:
    """Runs ``loop`` (from :func:`~drake_singular.scenarios.closed_loop.build_closed_loop`,
    with a monitor) to its scenario's duration, in ``chunk``-s steps.

    Returns a dict with the monitor's ``statistics``, the ``log`` (if logged: ``t``,
    ``q``, ``v``, ``tau``, ``task_error``, ``input_fault``, ``measures``), ``wall_time_s``,
    ``sim_time_s``, ``rss_mb`` at each time of ``checkpoints`` (s) and at the end, and
    ``error`` (the message of an exception that stopped the run, else None).
    """
    duration = loop.scenario.duration
    simulator = loop.make_simulator()
    root = simulator.get_mutable_context()
    pending = sorted(checkpoints)
    rss = {}
    error = None
    wall0 = time.perf_counter()
    t, k = 0.0, 0
    try:
        while t < duration - 1e-12:
            # Chunk ends on the control grid: a sum of 0.05's drifts off it, and an
            # AdvanceTo that ends 1e-14 s before a step evaluates the outputs there.
            k += 1
            t = min(round(k * chunk, 9), duration)
            simulator.AdvanceTo(t)
            while pending and t >= pending[0] - 1e-9:
                rss[f"{pending.pop(0):g}"] = rss_mb()
    except Exception as e:  # noqa: BLE001 — recorded and reported
        error = f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - wall0
    rss["end"] = rss_mb()
    return {
        "statistics": loop.monitor.statistics(root) if loop.monitor is not None else None,
        "wall_time_s": wall,
        "sim_time_s": root.get_time(),
        "rss_mb": rss,
        "error": error,
        "log": _stress_log(loop, root) if loop.loggers else None,
    }


def _stress_log(loop: ClosedLoop, root) -> dict:
    logs = {name: lg.FindLog(root) for name, lg in loop.loggers.items()}
    # A run stopped by an exception can leave the logs one sample apart: truncate.
    n = min(lg.num_samples() for lg in logs.values())
    x = logs["state"].data().T[:n]
    nq = loop.plant.num_positions()
    return {
        "t": logs["state"].sample_times()[:n],
        "q": x[:, :nq],
        "v": x[:, nq:],
        "tau": logs["actuation"].data().T[:n],
        "task_error": logs["task_error"].data().T[:n],
        "input_fault": logs["input_fault"].data()[0, :n],
        "measures": logs["singularity_measures"].data().T[:n],
    }


#: The metrics of a run_scenario result a stress case reports.
CASE_METRICS = (
    "max_position_error_m",
    "max_orthogonal_error_m",
    "max_orientation_error_rad",
    "final_position_error_m",
    "final_orientation_error_rad",
    "max_joint_speed_rad_s",
    "max_torque_ratio",
    "max_torque_step_ratio",
    "saturated_fraction",
    "final_measures",
    "final_active",
    "sim_time_s",
    "wall_time_s",
)


def scenario_case(result: ScenarioResult, scenario: Scenario | None = None) -> dict:
    """Per-case numbers of a run_scenario result, with the boundedness verdict.

    Also ``final_abs_elbow_measure_max_m``: max |s_e| (m) over the last 0.5 s, when the
    model has an elbow (the arm at the boundary: ~0).
    """
    del scenario  # the result's own metrics name it
    m, log = result.metrics, result.log
    p_d = log["p_WE_desired"]
    excursion = float(np.max(np.linalg.norm(p_d - p_d[0], axis=1))) if len(p_d) else 0.0
    values = np.c_[log["tau"], log["q"], log["v"]]
    out = {k: m[k] for k in CASE_METRICS if k in m}
    out["nonfinite_steps"] = int(np.sum(~np.all(np.isfinite(values), axis=1)))
    out["commanded_excursion_m"] = excursion
    out["unbounded"] = is_unbounded(
        nonfinite=not bool(np.all(np.isfinite(values))) or bool(m.get("nan")),
        max_joint_speed=m["max_joint_speed_rad_s"],
        max_position_error=m["max_position_error_m"],
        excursion=excursion,
    )
    t = log["t"]
    names = [str(n) for n in log["measure_names"]]
    if "elbow" in names and len(t):
        s_e = log["measures"][t >= t[-1] - 0.5, names.index("elbow")]
        out["final_abs_elbow_measure_max_m"] = float(np.max(np.abs(s_e)))
    return out
