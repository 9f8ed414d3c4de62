"""The long run: 60 s of repeated exits from and entries into the elbow and wrist locks."""

from __future__ import annotations

from drake_singular.experiments.stress.common import (
    NO_CRITERIA,
    Q_LOCKS,
    commanded_excursion,
    is_unbounded,
    simulate_closed_loop,
)
from drake_singular.scenarios import Scenario, Waypoint
from drake_singular.scenarios.closed_loop import build_closed_loop


def long_run_scenario(duration: float = 60.0, leg: float = 2.0, hold: float = 0.5) -> Scenario:
    """From the elbow + wrist locks (``elbow_wrist_exit``'s start): 0.15 m inward along the
    elbow direction and back out into both locks, ``leg`` s each way with ``hold`` s at
    each end, until ``duration`` (s). Every waypoint is relative to the start pose, so
    ``distance: 0`` is the start: stretched (s_e = 0) and q5 = 0.
    """
    waypoints, t, inward = [], 0.0, True
    while True:
        d = -0.15 if inward else 0.0
        if t + leg > duration + 1e-9:
            break
        waypoints.append(Waypoint(time=t + leg, along="elbow", distance=d))
        t += leg
        if t + hold <= duration + 1e-9:
            waypoints.append(Waypoint(time=t + hold, along="elbow", distance=d))
            t += hold
        inward = not inward
    return Scenario(
        name="long_run_locks",
        description="repeated exits from and entries into the elbow + wrist locks",
        q0=list(Q_LOCKS),
        snap_to=["elbow", "wrist"],
        waypoints=waypoints,
        duration=duration,
        posture="up",
        criteria=NO_CRITERIA,
    )


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else float("nan")


def long_run(duration: float = 60.0, window: float = 10.0) -> dict:
    """Runs :func:`long_run_scenario` without per-step logs (memory must stay flat);
    returns the monitor's statistics, per-window error statistics (``window`` s each),
    drift numbers (last window vs first) and RSS at 10 s and at the end (MB)."""
    scenario = long_run_scenario(duration)
    loop = build_closed_loop(scenario, log_ports=None, monitor_window=window)
    res = simulate_closed_loop(loop, checkpoints=[min(10.0, duration)])
    st = res["statistics"]
    windows = st.pop("windows")
    first, last = windows[0], windows[-1]
    excursion = commanded_excursion(loop.trajectory, duration)
    return {
        "duration_s": duration,
        "waypoints": len(scenario.waypoints),
        "completed": res["error"] is None,
        "error": res["error"],
        "wall_time_s": res["wall_time_s"],
        **st,
        "windows": windows,
        "drift": {
            "rms_position_error_last_over_first": _ratio(
                last["rms_position_error_m"], first["rms_position_error_m"]
            ),
            "max_position_error_last_over_first": _ratio(
                last["max_position_error_m"], first["max_position_error_m"]
            ),
            "rms_orientation_error_last_over_first": _ratio(
                last["rms_orientation_error_rad"], first["rms_orientation_error_rad"]
            ),
        },
        "rss_mb": res["rss_mb"],
        "commanded_excursion_m": excursion,
        "unbounded": is_unbounded(
            nonfinite=st["nonfinite_steps"] > 0,
            max_joint_speed=st["max_joint_speed_rad_s"],
            max_position_error=st["max_position_error_m"],
            excursion=excursion,
        ),
    }
