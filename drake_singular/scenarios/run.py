"""Running scenarios: the Drake Diagram, the simulation, the metrics and the log."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput
from pydrake.trajectories import PiecewisePose

from drake_singular.robots import add_planar_3r, add_puma560, elbow_posture_sign
from drake_singular.scenarios import Scenario, load_scenario
from drake_singular.scenarios.controllers import CONTROLLERS
from drake_singular.singularities import ROTATIONAL, Puma560Singularities
from drake_singular.systems.controller import effort_limits_of
from drake_singular.systems.disturbances import StateNoise
from drake_singular.systems.trajectory import PoseTrajectorySource, smooth_pose_trajectory

# -- robots ------------------------------------------------------------------------------


def make_control_plant(robot: str) -> MultibodyPlant:
    """The controller's model: a continuous, frictionless, finalized plant of the arm."""
    plant = MultibodyPlant(0.0)
    _add_robot(plant, robot, friction=False)
    plant.Finalize()
    return plant


def _add_robot(plant, robot, friction=False):
    if robot == "puma560":
        return add_puma560(plant, friction=friction)
    if robot == "planar_3r":
        return add_planar_3r(plant)
    raise ValueError(f"unknown robot {robot!r}; known: ['puma560', 'planar_3r']")


def operational_frame(plant: MultibodyPlant, robot: str):
    """The operational frame: the PUMA's wrist centre (link6 origin), the 3R's tip."""
    return plant.GetFrameByName("link6" if robot == "puma560" else "ee")


def snap_to_singularities(plant, q0, names) -> np.ndarray:
    """Moves q0 to the nearest configuration where the named PUMA measures are 0
    (:meth:`~drake_singular.singularities.Puma560Singularities.snap_to`)."""
    q = np.array(q0, dtype=float)
    if not names:
        return q
    return Puma560Singularities(plant).snap_to(q, names)


# -- trajectories -----------------------------------------------------------------------


def build_trajectory(scenario: Scenario, control_plant, q0) -> PiecewisePose:
    """The desired pose trajectory of the operational point from the waypoints."""
    ctx = control_plant.CreateDefaultContext()
    control_plant.SetPositions(ctx, q0)
    frame = operational_frame(control_plant, scenario.robot)
    X0 = control_plant.CalcRelativeTransform(ctx, control_plant.world_frame(), frame)
    sings = {}
    model = None
    if scenario.robot == "puma560":
        model = Puma560Singularities(control_plant)
        sings = {s.name: s for s in model.analyze(control_plant, ctx, np.zeros(6))}
    times, poses = [0.0], [X0]
    for i, w in enumerate(scenario.waypoints):
        p = X0.translation() + np.asarray(w.offset, float)
        R = X0.rotation()
        if w.along is not None:
            if w.along not in sings or sings[w.along].kind == ROTATIONAL:
                raise ValueError(
                    f"waypoints[{i}].along: {w.along!r} is not a translational singularity "
                    f"of {scenario.robot}; known: "
                    f"{[k for k, s in sings.items() if s.kind != 'rotational']}"
                )
            u = sings[w.along].axis
            distance = w.distance
            if w.until_singular:
                if w.along != "elbow":
                    raise ValueError(f"waypoints[{i}].until_singular is supported for 'elbow' only")
                o1 = model._o1
                reach = math.sqrt((model.a2 + model.l3) ** 2 + model.d3**2)
                distance = reach - float(np.linalg.norm(X0.translation() - o1))
            p = p + distance * u
        if w.rotate_about is not None or w.axis is not None:
            if w.axis is not None:
                axis = np.asarray(w.axis, float)
                axis = axis / np.linalg.norm(axis)
            else:
                if w.rotate_about not in sings or sings[w.rotate_about].kind != ROTATIONAL:
                    raise ValueError(
                        f"waypoints[{i}].rotate_about: {w.rotate_about!r} is not a rotational "
                        f"singularity of {scenario.robot}"
                    )
                axis = sings[w.rotate_about].axis
            from pydrake.common.eigen_geometry import AngleAxis

            R = RotationMatrix(AngleAxis(w.angle, axis)) @ R
        if w.position is not None:
            p = np.asarray(w.position, float)
        if w.rpy is not None:
            R = RotationMatrix(RollPitchYaw(w.rpy))
        times.append(w.time)
        poses.append(RigidTransform(R, p))
    if len(poses) == 1:
        times.append(scenario.duration)
        poses.append(X0)
    return smooth_pose_trajectory(times, poses)


# -- systems used by scenarios ---------------------------------------------------------


# -- running -----------------------------------------------------------------------------


@dataclass
class ScenarioResult:
    metrics: dict
    log: dict
    passed: bool
    failures: list


def build_scenario_diagram(scenario: Scenario, controller: str = "singularity"):
    """Builds plant + controller + trajectory source + loggers for ``scenario``.

    Returns a dict with the diagram and its parts.
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; known: {sorted(CONTROLLERS)}")
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(scenario.time_step))
    plant.set_name("plant")
    instance = _add_robot(plant, scenario.robot, friction=scenario.friction)
    if scenario.payload_kg > 0:
        flange = plant.GetBodyByName("link6" if scenario.robot == "puma560" else "ee")
        # A 1 kg class payload: a 5 cm-radius solid sphere 5 cm beyond the wrist centre.
        body = plant.AddRigidBody(
            "payload",
            instance,
            SpatialInertia(scenario.payload_kg, np.zeros(3), UnitInertia.SolidSphere(0.05)),
        )
        plant.WeldFrames(flange.body_frame(), body.body_frame(), RigidTransform([0, 0, 0.05]))
    plant.Finalize()
    control_plant = make_control_plant(scenario.robot)
    frame = operational_frame(control_plant, scenario.robot)
    q0 = (
        snap_to_singularities(control_plant, scenario.q0, scenario.snap_to)
        if (scenario.robot == "puma560")
        else np.asarray(scenario.q0, float)
    )
    trajectory = build_trajectory(scenario, control_plant, q0)
    limits = effort_limits_of(control_plant) * scenario.torque_limit_scale
    ctrl = builder.AddSystem(CONTROLLERS[controller](control_plant, frame, scenario, limits))
    ctrl.set_name(f"{controller}_controller")
    source = builder.AddSystem(PoseTrajectorySource(trajectory))
    source.set_name("trajectory")
    state_port = plant.get_state_output_port(instance)
    if scenario.q_noise_rad > 0 or scenario.v_noise_rad_s > 0:
        noise = builder.AddSystem(
            StateNoise(
                plant.num_positions(),
                plant.num_velocities(),
                scenario.q_noise_rad,
                scenario.v_noise_rad_s,
                scenario.time_step,
                scenario.seed,
            )
        )
        noise.set_name("sensor_noise")
        builder.Connect(state_port, noise.get_input_port(0))
        state_port = noise.GetOutputPort("noisy_state")
    builder.Connect(state_port, ctrl.GetInputPort("estimated_state"))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port(instance))
    builder.Connect(source.GetOutputPort("X_WE"), ctrl.GetInputPort("X_WE_desired"))
    builder.Connect(source.GetOutputPort("V_WE"), ctrl.GetInputPort("V_WE_desired"))
    builder.Connect(source.GetOutputPort("A_WE"), ctrl.GetInputPort("A_WE_desired"))
    loggers = {"state": LogVectorOutput(plant.get_state_output_port(instance), builder, 0.0)}
    for port in (
        "actuation",
        "singularity_measures",
        "singularity_active",
        "singular_directions",
        "task_error",
        "actuation_clipped",
    ):
        loggers[port] = LogVectorOutput(ctrl.GetOutputPort(port), builder, 0.0)
    for lg_name, lg in loggers.items():
        lg.set_name(f"log_{lg_name}")
    diagram = builder.Build()
    diagram.set_name(f"scenario_{scenario.name}")
    return {
        "diagram": diagram,
        "plant": plant,
        "control_plant": control_plant,
        "controller": ctrl,
        "source": source,
        "trajectory": trajectory,
        "loggers": loggers,
        "q0": q0,
        "instance": instance,
        "limits": limits,
        "frame": frame,
    }


def run_scenario(
    scenario,
    *,
    controller: str = "singularity",
    posture: str | None = None,
    progress=None,
) -> ScenarioResult:
    """Simulates a scenario (name, YAML path or Scenario) and returns metrics and log.

    Args:
        scenario: built-in name, path of a YAML file, or a Scenario.
        controller: a key of CONTROLLERS.
        posture: overrides the scenario's posture (``up``/``down``).
        progress: optional callable(sim_time_s, duration_s) called about 20 times a
            simulated second.
    """
    scenario = load_scenario(scenario)
    if posture is not None:
        scenario = _replace(scenario, posture=posture)
        scenario.validate()
    parts = build_scenario_diagram(scenario, controller)
    diagram, plant = parts["diagram"], parts["plant"]
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), parts["instance"], parts["q0"])
    simulator.Initialize()
    if progress is not None:
        from pydrake.systems.framework import EventStatus

        last = [-1.0]

        def monitor(context):
            t = context.get_time()
            if t - last[0] >= 0.05 or t >= scenario.duration:
                last[0] = t
                progress(t, scenario.duration)
            return EventStatus.Succeeded()

        # A monitor, not chunked AdvanceTo calls: each AdvanceTo end publishes again,
        # which would log a second sample at the same time.
        simulator.set_monitor(monitor)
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
    log = _collect_log(scenario, parts, root, controller)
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


def _replace(scenario, **kw):
    import dataclasses

    return dataclasses.replace(scenario, **kw)


def _collect_log(scenario, parts, root, controller_name) -> dict:
    cp = parts["control_plant"]
    ctrl = parts["controller"]
    logs = {k: lg.FindLog(root) for k, lg in parts["loggers"].items()}
    t = logs["state"].sample_times()
    x = logs["state"].data().T
    nq = cp.num_positions()
    q, v = x[:, :nq], x[:, nq:]

    def aligned(name):
        lg = logs[name]
        d = lg.data().T
        ts = lg.sample_times()
        idx = np.clip(np.searchsorted(ts, t - 1e-9), 0, len(ts) - 1)
        return d[idx]

    B = cp.MakeActuationMatrix()
    tau = aligned("actuation") @ B.T
    traj = parts["trajectory"]
    ctx = cp.CreateDefaultContext()
    frame = parts["frame"]
    N = len(t)
    p_WE = np.zeros((N, 3))
    R_WE = np.zeros((N, 3, 3))
    p_d = np.zeros((N, 3))
    R_d = np.zeros((N, 3, 3))
    t_end = traj.end_time()
    for i in range(N):
        cp.SetPositions(ctx, q[i])
        X = cp.CalcRelativeTransform(ctx, cp.world_frame(), frame)
        p_WE[i] = X.translation()
        R_WE[i] = X.rotation().matrix()
        Xd = traj.GetPose(min(t[i], t_end))
        p_d[i] = Xd.translation()
        R_d[i] = Xd.rotation().matrix()
    k = len(ctrl.singularity_names())
    return {
        "t": t,
        "q": q,
        "v": v,
        "tau": tau,
        "p_WE_desired": p_d,
        "R_WE_desired": R_d,
        "p_WE": p_WE,
        "R_WE": R_WE,
        "measures": aligned("singularity_measures"),
        "active": aligned("singularity_active"),
        "directions": aligned("singular_directions").reshape(N, k, 6),
        "task_error": aligned("task_error"),
        "clipped": aligned("actuation_clipped") @ B.T,
        "measure_names": np.array(ctrl.singularity_names()),
        "epsilons": ctrl.epsilons(),
        "effort_limits": parts["limits"],
        "robot": np.array(scenario.robot),
        "scenario": np.array(scenario.name),
        "controller": np.array(controller_name),
        "posture": np.array(scenario.posture),
    }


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
    ):
        bound = getattr(c, key)
        if bound is not None and not metrics[key] <= bound:
            failures.append(f"{key} = {metrics[key]:.4g} > {bound:.4g}")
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


def save_log(log: dict, path) -> None:
    np.savez_compressed(path, **log)
