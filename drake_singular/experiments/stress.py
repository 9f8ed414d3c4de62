"""Stress and fault tests of the singularity controller (issue 7), and ``drake-singular stress``.

What runs (all on the PUMA 560, closed loop unless said otherwise):

- **input faults**: an :class:`InputFaultInjector` between the trajectory source and
  the controller makes ``X_WE_desired`` and ``V_WE_desired`` NaN for 50 ms, once
  with ``on_invalid_input="hold"`` (the run must complete, ``input_fault`` = 1 during
  the fault, torques finite and within limits, tracking recovered after) and once
  with ``"raise"`` (the run must stop with a ValueError naming the port);
- **extreme commands**: a target 0.5 m beyond full stretch along the shoulder→wrist
  line, a wrist-centre target on joint 1's axis inside the base, and a 1 m waypoint
  in 0.1 s (≈ 10× the speed the arm can follow);
- **model error and faults** (:func:`fault_variants`): joint friction, an unknown
  1 kg payload, sensor noise and halved torque limits, each a variant of a built-in
  scenario run through :func:`~drake_singular.scenarios.run.run_scenario`;
- **long run** (:func:`long_run`): 60 s of repeated entries into and exits out of the
  elbow and wrist locks, with error statistics per 10 s window and the process's
  resident memory at 10 s and at the end;
- **random inputs** (:func:`random_actuation_checks`): ``actuation`` by FixValue +
  Eval at random configurations (exact single, double and triple singularities
  included), random desired motion and random held Type 2 directions.

A run is **unbounded** if any logged value is non-finite, a joint speed exceeds
:data:`MAX_JOINT_SPEED_RAD_S`, or the position error exceeds the commanded excursion
(max |p_d(t) − p_d(0)|, the error of an arm that does not move at all) by more than
:data:`POSITION_ERROR_MARGIN_M`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import resource
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from drake_singular.robots import add_puma560
from drake_singular.scenarios import Criteria, Scenario, Waypoint, load_scenario
from drake_singular.scenarios.controllers import make_singularity_controller
from drake_singular.scenarios.run import (
    build_trajectory,
    check_criteria,
    make_control_plant,
    operational_frame,
    run_scenario,
    snap_to_singularities,
)
from drake_singular.singularities import Puma560Singularities
from drake_singular.systems.controller import (
    SingularityController,
    effort_limits_of,
)
from drake_singular.systems.disturbances import InputFaultInjector
from drake_singular.systems.trajectory import PoseTrajectorySource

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

#: Model error and faults of the simulated plant (Scenario fields), by variant name.
FAULT_VARIANTS = {
    "nominal": {},
    "friction": {"friction": True},
    "payload_1kg": {"payload_kg": 1.0},
    "sensor_noise": {"q_noise_rad": 1e-4, "v_noise_rad_s": 1e-2},
    "torque_limits_halved": {"torque_limit_scale": 0.5},
}


# -- memory -----------------------------------------------------------------------------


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


# -- systems ----------------------------------------------------------------------------


class RunMonitor(LeafSystem):
    """Running statistics of a closed-loop run, kept in discrete state (no growing log).

    .. pydrake_system::

        name: RunMonitor
        input_ports:
        - estimated_state
        - actuation
        - task_error
        - input_fault

    Every ``period`` s it reads the inputs and updates: the number of steps, of steps
    with a non-finite input, of steps with ``input_fault`` set; the maxima of
    |τⱼ|/limitⱼ, of the torque step |Δτⱼ|/limitⱼ, of |vⱼ| (rad/s), of the position
    and orientation error (m, rad); and per window of ``window`` s the maximum and
    the sum of squares of both errors. Read them with :meth:`statistics`.

    Args:
        nq, nv, nu: sizes of q, v and the actuation.
        actuator_limits: |τ| limits (N·m) in actuation order.
        period: update period (s), the control period.
        window: length of the error-statistics windows (s).
        duration: the run's length (s), for the number of windows.
    """

    _SCALARS = (
        "steps",
        "nonfinite_steps",
        "fault_steps",
        "max_torque_ratio",
        "max_torque_step_ratio",
        "max_joint_speed_rad_s",
        "max_position_error_m",
        "max_orientation_error_rad",
    )
    _PER_WINDOW = (
        "max_position_error_m",
        "sum_sq_position_error",
        "max_orientation_error_rad",
        "sum_sq_orientation_error",
        "steps",
    )

    def __init__(self, *, nq, nv, nu, actuator_limits, period, window, duration):
        super().__init__()
        self._nq, self._nv, self._nu = nq, nv, nu
        self._lim = np.asarray(actuator_limits, float)
        self._window = float(window)
        self._nw = max(1, int(math.ceil(duration / window - 1e-9)))
        self._s = len(self._SCALARS)
        size = self._s + nu + 1 + self._nw * len(self._PER_WINDOW)
        self._x = self.DeclareVectorInputPort("estimated_state", nq + nv)
        self._u = self.DeclareVectorInputPort("actuation", nu)
        self._e = self.DeclareVectorInputPort("task_error", 6)
        self._f = self.DeclareVectorInputPort("input_fault", 1)
        self._state = self.DeclareDiscreteState(size)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._Update)

    def _Update(self, context, discrete_state):
        d = context.get_discrete_state(self._state).get_value().copy()
        x = self._x.Eval(context)
        u = self._u.Eval(context)
        e = self._e.Eval(context)
        fault = self._f.Eval(context)[0] > 0.5
        S, nu = self._s, self._nu
        finite = bool(np.all(np.isfinite(x)) and np.all(np.isfinite(u)) and np.all(np.isfinite(e)))
        e_p = float(np.linalg.norm(e[3:]))
        e_R = float(np.linalg.norm(e[:3]))
        d[0] += 1
        d[1] += 0 if finite else 1
        d[2] += 1 if fault else 0
        d[3] = max(d[3], float(np.max(np.abs(u) / self._lim)))
        if d[S + nu] > 0:  # a previous τ exists
            d[4] = max(d[4], float(np.max(np.abs(u - d[S : S + nu]) / self._lim)))
        d[S : S + nu] = u
        d[S + nu] = 1.0
        d[5] = max(d[5], float(np.max(np.abs(x[self._nq :]))))
        d[6] = max(d[6], e_p)
        d[7] = max(d[7], e_R)
        if not finite:  # max() ignores NaN; the count above records it
            d[3:8] = np.where(np.isfinite(d[3:8]), d[3:8], np.inf)
        w = min(int(context.get_time() / self._window), self._nw - 1)
        base = S + nu + 1 + w * len(self._PER_WINDOW)
        d[base] = max(d[base], e_p)
        d[base + 1] += e_p**2
        d[base + 2] = max(d[base + 2], e_R)
        d[base + 3] += e_R**2
        d[base + 4] += 1
        discrete_state.get_mutable_vector(self._state).SetFromVector(d)

    def statistics(self, root_context) -> dict:
        """The statistics in the diagram's ``root_context``."""
        d = self.GetMyContextFromRoot(root_context).get_discrete_state(self._state).get_value()
        out = {k: float(d[i]) for i, k in enumerate(self._SCALARS)}
        for k in ("steps", "nonfinite_steps", "fault_steps"):
            out[k] = int(out[k])
        windows = []
        base = self._s + self._nu + 1
        m = len(self._PER_WINDOW)
        for w in range(self._nw):
            mx_p, ss_p, mx_R, ss_R, n = d[base + w * m : base + (w + 1) * m]
            n = max(int(n), 1)
            windows.append(
                {
                    "start_s": w * self._window,
                    "end_s": (w + 1) * self._window,
                    "max_position_error_m": float(mx_p),
                    "rms_position_error_m": math.sqrt(ss_p / n),
                    "max_orientation_error_rad": float(mx_R),
                    "rms_orientation_error_rad": math.sqrt(ss_R / n),
                }
            )
        out["windows"] = windows
        return out


# -- closed loop ------------------------------------------------------------------------


def build_closed_loop(
    scenario: Scenario,
    *,
    on_invalid_input: str = "raise",
    fault: dict | None = None,
    log: bool = True,
    window: float = 10.0,
) -> dict:
    """PUMA plant + SingularityController + trajectory source (+ fault injector) + monitor.

    Like :func:`~drake_singular.scenarios.run.build_scenario_diagram` for a nominal
    PUMA scenario (no friction, payload or noise), plus: the controller's
    ``on_invalid_input`` mode; an optional :class:`InputFaultInjector` built from
    ``fault`` (its keyword arguments); a :class:`RunMonitor`; and, if ``log``,
    per-step logs of the state, ``actuation``, ``task_error`` and ``input_fault``.
    """
    scenario = load_scenario(scenario)
    if scenario.robot != "puma560":
        raise ValueError(f"build_closed_loop: PUMA 560 scenarios only, got {scenario.robot!r}")
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    plant.set_name("plant")
    add_puma560(plant)
    plant.Finalize()
    control_plant = make_control_plant("puma560")
    frame = operational_frame(control_plant, "puma560")
    q0 = snap_to_singularities(control_plant, scenario.q0, scenario.snap_to)
    trajectory = build_trajectory(scenario, control_plant, q0)
    controller = builder.AddSystem(
        make_singularity_controller(
            control_plant,
            frame,
            scenario,
            effort_limits_of(control_plant) * scenario.torque_limit_scale,
            on_invalid_input=on_invalid_input,
        )
    )
    controller.set_name("singularity_controller")
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    source.set_name("trajectory")
    desired = {n: source.GetOutputPort(n) for n in ("X_WE", "V_WE", "A_WE")}
    if fault is not None:
        injector = builder.AddSystem(InputFaultInjector(**fault))
        injector.set_name("input_fault_injector")
        for n in desired:
            builder.Connect(desired[n], injector.GetInputPort(f"{n}_in"))
        desired = {n: injector.GetOutputPort(n) for n in desired}
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    for n, port in desired.items():
        builder.Connect(port, controller.GetInputPort(f"{n}_desired"))
    B = control_plant.MakeActuationMatrix()
    lim = controller.effort_limits()
    lim_u = np.array([lim[int(np.argmax(np.abs(B[:, j])))] for j in range(B.shape[1])])
    monitor = builder.AddSystem(
        RunMonitor(
            nq=plant.num_positions(),
            nv=plant.num_velocities(),
            nu=B.shape[1],
            actuator_limits=lim_u,
            period=scenario.time_step,
            window=window,
            duration=scenario.duration,
        )
    )
    monitor.set_name("run_monitor")
    builder.Connect(plant.get_state_output_port(), monitor.GetInputPort("estimated_state"))
    for n in ("actuation", "task_error", "input_fault"):
        builder.Connect(controller.GetOutputPort(n), monitor.GetInputPort(n))
    loggers = {}
    if log:
        loggers["state"] = LogVectorOutput(plant.get_state_output_port(), builder, 0.0)
        for n in ("actuation", "task_error", "input_fault", "singularity_measures"):
            loggers[n] = LogVectorOutput(controller.GetOutputPort(n), builder, 0.0)
        for n, lg in loggers.items():
            lg.set_name(f"log_{n}")
    diagram = builder.Build()
    diagram.set_name(f"stress_{scenario.name}")
    return {
        "diagram": diagram,
        "plant": plant,
        "controller": controller,
        "monitor": monitor,
        "trajectory": trajectory,
        "loggers": loggers,
        "q0": q0,
        "limits": lim_u,
        "scenario": scenario,
    }


def simulate_closed_loop(parts: dict, *, checkpoints=(), chunk: float = 0.05) -> dict:
    """Runs ``parts`` (from :func:`build_closed_loop`) to the scenario's duration.

    Returns a dict with the monitor's ``statistics``, the ``log`` (if logged: ``t``,
    ``q``, ``v``, ``tau``, ``task_error``, ``input_fault``, ``measures``), ``wall_time_s``,
    ``rss_mb`` at each time of ``checkpoints`` (s) and at the end, and ``error`` (the
    message of an exception that stopped the run, else None).
    """
    scenario = parts["scenario"]
    simulator = Simulator(parts["diagram"])
    root = simulator.get_mutable_context()
    plant = parts["plant"]
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), parts["q0"])
    simulator.Initialize()
    pending = sorted(checkpoints)
    rss = {}
    error = None
    wall0 = time.perf_counter()
    t, k = 0.0, 0
    try:
        while t < scenario.duration - 1e-12:
            # Chunk ends on the control grid: a sum of 0.05's drifts off it, and an
            # AdvanceTo that ends 1e-14 s before a step evaluates the outputs there.
            k += 1
            t = min(round(k * chunk, 9), scenario.duration)
            simulator.AdvanceTo(t)
            while pending and t >= pending[0] - 1e-9:
                rss[f"{pending.pop(0):g}"] = rss_mb()
    except Exception as e:  # noqa: BLE001 — recorded and reported
        error = f"{type(e).__name__}: {e}"
    wall = time.perf_counter() - wall0
    rss["end"] = rss_mb()
    out = {
        "statistics": parts["monitor"].statistics(root),
        "wall_time_s": wall,
        "sim_time_s": root.get_time(),
        "rss_mb": rss,
        "error": error,
        "log": None,
    }
    if parts["loggers"]:
        logs = {name: lg.FindLog(root) for name, lg in parts["loggers"].items()}
        # A run stopped by an exception can leave the logs one sample apart: truncate.
        n = min(lg.num_samples() for lg in logs.values())
        x = logs["state"].data().T[:n]
        nq = plant.num_positions()
        out["log"] = {
            "t": logs["state"].sample_times()[:n],
            "q": x[:, :nq],
            "v": x[:, nq:],
            "tau": logs["actuation"].data().T[:n],
            "task_error": logs["task_error"].data().T[:n],
            "input_fault": logs["input_fault"].data()[0, :n],
            "measures": logs["singularity_measures"].data().T[:n],
        }
    return out


def commanded_excursion(trajectory, t_end: float, step: float = 0.01) -> float:
    """max over t of |p_d(t) − p_d(0)| (m): the position error of an arm that stays put."""
    p0 = trajectory.GetPose(trajectory.start_time()).translation()
    ts = np.arange(trajectory.start_time(), min(t_end, trajectory.end_time()) + step, step)
    return max(float(np.linalg.norm(trajectory.GetPose(t).translation() - p0)) for t in ts)


def is_unbounded(
    *, nonfinite: bool, max_joint_speed: float, max_position_error: float, excursion: float
) -> bool:
    """The definition in the module docstring."""
    return bool(
        nonfinite
        or not max_joint_speed <= MAX_JOINT_SPEED_RAD_S
        or not max_position_error <= excursion + POSITION_ERROR_MARGIN_M
    )


# -- 2. input faults ------------------------------------------------------------------


def fault_scenario(duration: float = 1.2) -> Scenario:
    """A short PUMA move (5 cm back, 5 cm up in 1 s from a regular pose) to inject into."""
    return Scenario(
        name="input_fault",
        description="short line; desired inputs NaN for 50 ms",
        q0=list(Q_REGULAR),
        waypoints=[Waypoint(time=min(1.0, duration), offset=[-0.05, 0.0, 0.05])],
        duration=duration,
        criteria=NO_CRITERIA,
    )


def input_fault_run(
    *,
    mode: str = "hold",
    start: float = 0.3,
    duration: float = 0.05,
    corrupt=("X_WE", "V_WE"),
    value: float = float("nan"),
    run_duration: float = 1.2,
) -> dict:
    """Injects a fault into the desired inputs of a short run; returns its numbers.

    Keys: ``mode``, ``completed``, ``error`` (the exception that stopped the run, if
    any), ``fault_steps`` and ``fault_steps_expected``, ``input_fault_during`` (min
    of ``input_fault`` over the window), ``input_fault_outside`` (max outside),
    ``max_torque_ratio``, ``nonfinite_steps``, the position error before the fault,
    its peak after it, the time to get back within 1 mm, the final error, and
    ``unbounded``.
    """
    scenario = fault_scenario(run_duration)
    parts = build_closed_loop(
        scenario,
        on_invalid_input=mode,
        fault={"start": start, "duration": duration, "corrupt": corrupt, "value": value},
    )
    res = simulate_closed_loop(parts)
    st = res["statistics"]
    out = {
        "mode": mode,
        "fault_window_s": [start, start + duration],
        "corrupted_ports": [f"{n}_desired" for n in corrupt],
        "completed": res["error"] is None,
        "error": res["error"],
        "sim_time_s": res["sim_time_s"],
        "wall_time_s": res["wall_time_s"],
        "fault_steps": st["fault_steps"],
        "fault_steps_expected": int(round(duration / scenario.time_step)),
        "nonfinite_steps": st["nonfinite_steps"],
        "max_torque_ratio": st["max_torque_ratio"],
        "max_joint_speed_rad_s": st["max_joint_speed_rad_s"],
        "max_position_error_m": st["max_position_error_m"],
    }
    lg = res["log"]
    if lg is not None and len(lg["t"]):
        t, e_p = lg["t"], np.linalg.norm(lg["task_error"][:, 3:], axis=1)
        inside = (t >= start) & (t < start + duration)
        after = t >= start + duration
        out["input_fault_during"] = (
            float(np.min(lg["input_fault"][inside])) if inside.any() else None
        )
        out["input_fault_outside"] = float(np.max(lg["input_fault"][~inside]))
        out["position_error_before_m"] = float(np.max(e_p[t < start])) if (t < start).any() else 0.0
        if after.any():
            # During the fault task_error is zeroed by the hold; judge from the end of it.
            e_after = e_p[after]
            out["peak_position_error_after_m"] = float(np.max(e_after))
            # Time from the end of the fault until the error stays below 1 mm (None: never).
            bad = np.nonzero(e_after > 1e-3)[0]
            if not bad.size:
                out["recovery_time_s"] = 0.0
            elif bad[-1] == e_after.size - 1:
                out["recovery_time_s"] = None
            else:
                out["recovery_time_s"] = float(t[after][bad[-1] + 1] - (start + duration))
            out["final_position_error_m"] = float(e_p[-1])
        out["tau_finite"] = bool(np.all(np.isfinite(lg["tau"])))
    excursion = commanded_excursion(parts["trajectory"], scenario.duration)
    out["unbounded"] = is_unbounded(
        nonfinite=st["nonfinite_steps"] > 0,
        max_joint_speed=st["max_joint_speed_rad_s"],
        max_position_error=st["max_position_error_m"],
        excursion=excursion,
    )
    return out


# -- 3. extreme commands ----------------------------------------------------------------


def _puma_geometry():
    plant = make_control_plant("puma560")
    model = Puma560Singularities(plant)
    reach = math.hypot(model.a2 + model.l3, model.d3)
    ctx = plant.CreateDefaultContext()
    return plant, model, reach, ctx


def extreme_scenarios(quick: bool = False) -> dict:
    """name → Scenario of the unreachable and too-fast commands (PUMA, criteria off)."""
    plant, model, reach, ctx = _puma_geometry()
    q0 = np.array([0.0, 0.3, -1.1, 0.0, 0.6, 0.0])  # elbow_enter's start, s_e = 0.17 m
    plant.SetPositions(ctx, q0)
    p0 = plant.CalcRelativeTransform(ctx, plant.world_frame(), operational_frame(plant, "puma560"))
    p0 = p0.translation()
    o1 = model._o1
    beyond = reach + 0.5 - float(np.linalg.norm(p0 - o1))  # along the shoulder→wrist line
    # 1 m in 0.1 s: rotate p0 about joint 1's axis until the chord is 1 m (same reach,
    # the straight line between stays clear of the axis).
    r_xy = float(np.hypot(*(p0 - o1)[:2]))
    angle = 2.0 * math.asin(0.5 / r_xy)
    R = RotationMatrix.MakeZRotation(angle)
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


def _scenario_case(result, scenario) -> dict:
    """Per-case numbers of a run_scenario result, with the boundedness verdict."""
    m, log = result.metrics, result.log
    p_d = log["p_WE_desired"]
    excursion = float(np.max(np.linalg.norm(p_d - p_d[0], axis=1))) if len(p_d) else 0.0
    finite = bool(
        np.all(np.isfinite(log["tau"]))
        and np.all(np.isfinite(log["q"]))
        and np.all(np.isfinite(log["v"]))
    )
    values = np.c_[log["tau"], log["q"], log["v"]]
    nonfinite_steps = int(np.sum(~np.all(np.isfinite(values), axis=1)))
    keys = (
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
    out = {k: m[k] for k in keys if k in m}
    out["nonfinite_steps"] = nonfinite_steps
    out["commanded_excursion_m"] = excursion
    out["unbounded"] = is_unbounded(
        nonfinite=not finite or bool(m.get("nan")),
        max_joint_speed=m["max_joint_speed_rad_s"],
        max_position_error=m["max_position_error_m"],
        excursion=excursion,
    )
    # The elbow measure over the last 0.5 s (the arm at the boundary: ~0).
    t = log["t"]
    names = [str(n) for n in log["measure_names"]]
    if "elbow" in names and len(t):
        s_e = log["measures"][t >= t[-1] - 0.5, names.index("elbow")]
        out["final_abs_elbow_measure_max_m"] = float(np.max(np.abs(s_e)))
    return out


def extreme_commands(quick: bool = False) -> dict:
    """Runs :func:`extreme_scenarios`; name → numbers (see :func:`_scenario_case`)."""
    out = {}
    for name, scenario in extreme_scenarios(quick).items():
        r = run_scenario(scenario)
        case = _scenario_case(r, scenario)
        case["description"] = scenario.description
        out[name] = case
    return out


# -- 4. model error and faults ------------------------------------------------------------


def fault_variants(
    scenarios=("elbow_wrist_exit", "line_through_wrist"), variants=tuple(FAULT_VARIANTS)
) -> dict:
    """scenario → variant → numbers, each variant a Scenario with the fields of
    :data:`FAULT_VARIANTS` changed (the simulated plant only; the controller keeps the
    nominal model)."""
    out = {}
    for sname in scenarios:
        base = load_scenario(sname)
        out[sname] = {}
        for vname in variants:
            scenario = dataclasses.replace(
                base, name=f"{sname}+{vname}", criteria=NO_CRITERIA, **FAULT_VARIANTS[vname]
            )
            r = run_scenario(scenario)
            case = _scenario_case(r, scenario)
            case["variant"] = FAULT_VARIANTS[vname]
            # Against the scenario's own criteria, for reference.
            case["fails_scenario_criteria"] = run_failures(r.metrics, base)
            out[sname][vname] = case
    return out


def run_failures(metrics: dict, scenario: Scenario) -> list:
    return check_criteria(metrics, scenario)[1]


# -- 5. long run --------------------------------------------------------------------------


def long_run_scenario(duration: float = 60.0, leg: float = 2.0, hold: float = 0.5) -> Scenario:
    """From the elbow + wrist locks (``elbow_wrist_exit``'s start): 0.15 m inward along the
    elbow direction and back out into both locks, ``leg`` s each way with ``hold`` s at
    each end, until ``duration``. Every waypoint is relative to the start pose, so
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


def long_run(duration: float = 60.0, window: float = 10.0) -> dict:
    """Runs :func:`long_run_scenario` without per-step logs (memory must stay flat);
    returns the monitor's statistics, per-window error statistics, drift numbers
    (last window vs first) and RSS at 10 s and at the end."""
    scenario = long_run_scenario(duration)
    parts = build_closed_loop(scenario, log=False, window=window)
    res = simulate_closed_loop(parts, checkpoints=[min(10.0, duration)])
    st = res["statistics"]
    windows = st.pop("windows")
    first, last = windows[0], windows[-1]

    def ratio(a, b):
        return a / b if b > 0 else float("nan")

    out = {
        "duration_s": duration,
        "waypoints": len(scenario.waypoints),
        "completed": res["error"] is None,
        "error": res["error"],
        "wall_time_s": res["wall_time_s"],
        **st,
        "windows": windows,
        "drift": {
            "rms_position_error_last_over_first": ratio(
                last["rms_position_error_m"], first["rms_position_error_m"]
            ),
            "max_position_error_last_over_first": ratio(
                last["max_position_error_m"], first["max_position_error_m"]
            ),
            "rms_orientation_error_last_over_first": ratio(
                last["rms_orientation_error_rad"], first["rms_orientation_error_rad"]
            ),
        },
        "rss_mb": res["rss_mb"],
    }
    excursion = commanded_excursion(parts["trajectory"], duration)
    out["commanded_excursion_m"] = excursion
    out["unbounded"] = is_unbounded(
        nonfinite=st["nonfinite_steps"] > 0,
        max_joint_speed=st["max_joint_speed_rad_s"],
        max_position_error=st["max_position_error_m"],
        excursion=excursion,
    )
    return out


# -- 6. random inputs (FixValue + Eval) -----------------------------------------------------


class ActuationProbe:
    """A PUMA SingularityController with a context, to Eval ``actuation`` at given inputs."""

    def __init__(self, **controller_kwargs):
        self.plant = make_control_plant("puma560")
        self.frame = operational_frame(self.plant, "puma560")
        self.controller = SingularityController(self.plant, self.frame, **controller_kwargs)
        self.context = self.controller.CreateDefaultContext()
        self._plant_context = self.plant.CreateDefaultContext()
        B = self.plant.MakeActuationMatrix()
        lim = self.controller.effort_limits()
        self.actuator_limits = np.array(
            [lim[int(np.argmax(np.abs(B[:, j])))] for j in range(B.shape[1])]
        )
        self.k = len(self.controller.singularity_names())

    def pose(self, q) -> RigidTransform:
        """X_WE of the operational frame at q."""
        self.plant.SetPositions(self._plant_context, q)
        return self.plant.CalcRelativeTransform(
            self._plant_context, self.plant.world_frame(), self.frame
        )

    def actuation(self, q, v, X_WE_desired, V_WE_desired, A_WE_desired, held=None) -> np.ndarray:
        """``actuation`` (N·m) for the given inputs and held directions (k×3 or None)."""
        c, ctx = self.controller, self.context
        c.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, v])
        c.GetInputPort("X_WE_desired").FixValue(ctx, X_WE_desired)
        c.GetInputPort("V_WE_desired").FixValue(ctx, np.asarray(V_WE_desired, float))
        c.GetInputPort("A_WE_desired").FixValue(ctx, np.asarray(A_WE_desired, float))
        held = np.zeros((self.k, 3)) if held is None else np.asarray(held, float)
        ctx.SetDiscreteState(held.reshape(-1))
        return np.array(c.GetOutputPort("actuation").Eval(ctx))

    def law_was_finite(self) -> bool:
        """False if the last :meth:`actuation` needed the strategy's non-finite fallback
        (gravity compensation plus damping in place of a NaN/inf torque)."""
        return bool(self.controller._result(self.context).finite)


def snap_exactly(plant, q, names) -> np.ndarray:
    """:func:`~drake_singular.scenarios.run.snap_to_singularities`, made exact for the overhead.

    ``snap_to_singularities`` finds s_o(q2) = 0 by Newton from q2, which can stall on a
    non-root (e.g. q = 0 with the elbow stretched: |s_o| = 0.48 m after 50 steps). With
    q3 fixed, s_o = C cos q2 + S sin q2 (C = a2 + a3 c3 − d4 s3, S = −a3 s3 − d4 c3), so
    the root nearest q2 is closed-form. The elbow and the wrist are snapped first (the
    overhead measure depends on q3).
    """
    names = tuple(names)
    q = snap_to_singularities(plant, q, [n for n in names if n != "overhead"])
    if "overhead" in names:
        m = Puma560Singularities(plant)
        c3, s3 = math.cos(q[2]), math.sin(q[2])
        C = m.a2 + m.a3 * c3 - m.d4 * s3
        S = -m.a3 * s3 - m.d4 * c3
        phi = math.atan2(S, C)
        roots = [phi + math.pi / 2 + k * math.pi for k in range(-3, 4)]
        q[1] = min(roots, key=lambda r: abs(r - q[1]))
    return q


#: Subsets of the PUMA's singularities to snap random configurations to.
SNAP_SETS = (
    (),
    ("elbow",),
    ("overhead",),
    ("wrist",),
    ("elbow", "overhead"),
    ("elbow", "wrist"),
    ("overhead", "wrist"),
    ("elbow", "overhead", "wrist"),
)


def random_inputs(rng: np.random.Generator, probe: ActuationProbe, snap=None) -> dict:
    """One random draw: q (snapped to ``snap``, default a random subset of SNAP_SETS), v,
    a desired pose up to 1 m / π rad from the current one, twist and acceleration, and
    held directions (random units, or zeros)."""
    q = rng.uniform(-math.pi, math.pi, 6)
    snap = SNAP_SETS[rng.integers(len(SNAP_SETS))] if snap is None else snap
    q = snap_exactly(probe.plant, q, snap)
    v = rng.normal(0.0, 1.0, 6)
    X = probe.pose(q)
    axis = rng.normal(size=3)
    from pydrake.common.eigen_geometry import AngleAxis

    R = RotationMatrix(AngleAxis(rng.uniform(0, math.pi), axis / np.linalg.norm(axis)))
    X_d = RigidTransform(R @ X.rotation(), X.translation() + rng.uniform(-1.0, 1.0, 3))
    V_d = np.r_[rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)]
    A_d = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-50, 50, 3)]
    held = rng.normal(size=(probe.k, 3))
    held /= np.linalg.norm(held, axis=1, keepdims=True)
    held[rng.random(probe.k) < 0.3] = 0.0
    return {"q": q, "v": v, "X": X_d, "V": V_d, "A": A_d, "held": held, "snap": snap}


def random_actuation_checks(n: int = 200, seed: int = 1995) -> dict:
    """``actuation`` at ``n`` random draws of :func:`random_inputs`: counts and maxima."""
    probe = ActuationProbe()
    rng = np.random.default_rng(seed)
    counts = {"+".join(s) or "regular": 0 for s in SNAP_SETS}
    nonfinite, over, worst, fallback = 0, 0, 0.0, 0
    wall0 = time.perf_counter()
    for _ in range(n):
        d = random_inputs(rng, probe)
        tau = probe.actuation(d["q"], d["v"], d["X"], d["V"], d["A"], d["held"])
        counts["+".join(d["snap"]) or "regular"] += 1
        fallback += not probe.law_was_finite()
        if not np.all(np.isfinite(tau)):
            nonfinite += 1
            continue
        r = float(np.max(np.abs(tau) / probe.actuator_limits))
        worst = max(worst, r)
        over += r > 1.0 + 1e-12
    return {
        "examples": n,
        "seed": seed,
        "by_singularity_set": counts,
        "nonfinite_count": nonfinite,
        "over_limit_count": over,
        "max_torque_ratio": worst,
        "nonfinite_fallback_count": fallback,
        "wall_time_s": time.perf_counter() - wall0,
    }


# -- the report ---------------------------------------------------------------------------


def run_stress(*, quick: bool = False, progress=None) -> dict:
    """Runs everything above; returns the report (see ``drake-singular stress --help``)."""

    def say(msg):
        if progress is not None:
            progress(msg)

    t0 = time.perf_counter()
    cases = {}
    say("long run")
    cases["long_run"] = long_run(duration=6.0 if quick else 60.0, window=2.0 if quick else 10.0)
    say("input faults")
    cases["input_fault_hold"] = input_fault_run(mode="hold")
    cases["input_fault_raise"] = input_fault_run(mode="raise")
    say("extreme commands")
    for name, case in extreme_commands(quick).items():
        cases[f"extreme/{name}"] = case
    say("model error and faults")
    variants = fault_variants(
        ("elbow_wrist_exit",) if quick else ("elbow_wrist_exit", "line_through_wrist")
    )
    for sname, by_variant in variants.items():
        for vname, case in by_variant.items():
            cases[f"variant/{sname}/{vname}"] = case
    say("random inputs")
    props = random_actuation_checks(50 if quick else 200)

    nan_count = props["nonfinite_count"]
    max_ratio = props["max_torque_ratio"]
    unbounded = 0
    for name, case in cases.items():
        if name == "input_fault_raise":
            continue  # stopped on purpose at the fault
        nan_count += int(case.get("nonfinite_steps", 0))
        max_ratio = max(max_ratio, float(case.get("max_torque_ratio", 0.0)))
        unbounded += bool(case.get("unbounded"))
    raise_case = cases["input_fault_raise"]
    raise_ok = (
        not raise_case["completed"]
        and raise_case["error"] is not None
        and any(f"{p!r}" in raise_case["error"] for p in ("X_WE_desired", "V_WE_desired"))
    )
    return {
        "quick": quick,
        "cases": len(cases) + 1,
        "nan_count": nan_count,
        "max_torque_ratio": max_ratio,
        "unbounded_count": unbounded,
        "unbounded_definition": (
            f"non-finite value, or joint speed > {MAX_JOINT_SPEED_RAD_S} rad/s, or position "
            f"error > commanded excursion + {POSITION_ERROR_MARGIN_M} m"
        ),
        "raise_mode_names_port": raise_ok,
        "peak_rss_mb": rss_mb()["peak"],
        "wall_time_s": time.perf_counter() - t0,
        "random_inputs": props,
        "per_case": cases,
    }


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        return float(x) if math.isfinite(x) else str(float(x))
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x


def stress_add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", metavar="PATH", help="write the report as JSON to PATH")
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a 6 s long run, one scenario for the fault variants, 50 random inputs",
    )


def stress_cli(args: argparse.Namespace) -> int:
    """Prints the summary; exit code 1 if anything was non-finite or unbounded."""
    report = _jsonable(
        run_stress(quick=args.quick, progress=lambda m: print(f"stress: {m} ...", file=sys.stderr))
    )
    text = json.dumps(report, indent=2)
    if args.json:
        Path(args.json).write_text(text + "\n")
    summary = {
        k: report[k]
        for k in (
            "cases",
            "nan_count",
            "max_torque_ratio",
            "unbounded_count",
            "raise_mode_names_port",
            "peak_rss_mb",
            "wall_time_s",
        )
    }
    print(json.dumps(summary, indent=2))
    ok = (
        report["nan_count"] == 0
        and report["unbounded_count"] == 0
        and report["raise_mode_names_port"]
    )
    return 0 if ok else 1
