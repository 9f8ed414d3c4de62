"""A UR5e-like arm (tests/data/ur5e_like.urdf) and a closed loop that follows a joint-space
line through one of its singularities, as a user would run it: the arm loaded from its
URDF, ``SingularityController`` with its default (numeric) model at the flange ``tool0``,
the desired pose, twist and acceleration the forward kinematics of the joint path.

Used by tests/test_numeric_shoulder.py and benchmarks/bench_ur5e_crossings.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

URDF = Path(__file__).resolve().parent / "data" / "ur5e_like.urdf"

#: The published UR5e standard DH lengths (m) the model file is written from.
D1, A2, A3, D4, D5, D6 = 0.1625, -0.425, -0.3922, 0.1333, 0.0997, 0.0996
MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # kg, links 1 … 6
EFFORT_LIMITS = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)  # N·m
JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
TIME_STEP = 1e-3


def make_ur5e(time_step: float = 0.0) -> MultibodyPlant:
    """The arm alone, base welded at the world origin, finalized."""
    plant = MultibodyPlant(time_step)
    Parser(plant).AddModels(str(URDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base_link"), RigidTransform())
    plant.Finalize()
    return plant


# --------------------------------------------------------------- the singular factors
def shoulder_factor(q) -> float:
    """r = a2 c2 + a3 c23 + d5 s234 (m): the wrist point's (axes 5 ∩ 6) coordinate in the
    arm plane away from the plane of axes 1 and 2. det J = a2 a3 s3 s5 r (up to sign);
    r = 0 is the shoulder singularity (the wrist point is then at distance |d4| from
    axis 1, on the line of axis 2's direction through axis 1: the shoulder offset)."""
    return A2 * math.cos(q[1]) + A3 * math.cos(q[1] + q[2]) + D5 * math.sin(q[1] + q[2] + q[3])


def elbow_factor(q) -> float:
    """sin q3: the elbow lock (upper arm and forearm aligned)."""
    return math.sin(q[2])


def wrist_factor(q) -> float:
    """sin q5: the wrist lock (axes 4 and 6 parallel)."""
    return math.sin(q[4])


# -------------------------------------------------------------- the joint-space line
def min_jerk(tau: float) -> tuple[float, float, float]:
    """s, ds/dτ, d²s/dτ² of the minimum-jerk scaling on τ ∈ [0, 1] (clamped)."""
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return 1.0, 0.0, 0.0
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau)
    return s, ds, dds


@dataclass(frozen=True)
class JointLine:
    """q(t) = q_a + s((t − t0)/T)(q_b − q_a), minimum-jerk s; at rest before and after."""

    q_a: np.ndarray
    q_b: np.ndarray
    t0: float = 0.2
    T: float = 2.0

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s, ds, dds = min_jerk((t - self.t0) / self.T)
        dq = self.q_b - self.q_a
        return self.q_a + s * dq, ds / self.T * dq, dds / self.T**2 * dq


class JointLinePoseSource(LeafSystem):
    """X_WE, V_WE = J q̇, A_WE = J q̈ + J̇ q̇ of point Ep of ``frame`` along a JointLine,
    evaluated on a plant of its own (the forward kinematics of the path, exact)."""

    def __init__(self, plant: MultibodyPlant, frame_name: str, line: JointLine):
        super().__init__()
        self._plant, self._line = plant, line
        self._frame = plant.GetFrameByName(frame_name)
        self._ctx = plant.CreateDefaultContext()
        deps = {self.time_ticket()}
        self.DeclareAbstractOutputPort(
            "X_WE",
            lambda: AbstractValue.Make(RigidTransform()),
            self._X,
            prerequisites_of_calc=deps,
        )
        self.DeclareVectorOutputPort("V_WE", 6, self._V, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("A_WE", 6, self._A, prerequisites_of_calc=deps)

    def _at(self, t: float):
        q, qd, qdd = self._line(t)
        self._plant.SetPositions(self._ctx, q)
        self._plant.SetVelocities(self._ctx, qd)
        return q, qd, qdd

    def _J(self) -> np.ndarray:
        W = self._plant.world_frame()
        return self._plant.CalcJacobianSpatialVelocity(
            self._ctx, JacobianWrtVariable.kV, self._frame, np.zeros(3), W, W
        )

    def _X(self, context, value) -> None:
        self._at(context.get_time())
        value.set_value(self._frame.CalcPoseInWorld(self._ctx))

    def _V(self, context, out: BasicVector) -> None:
        _, qd, _ = self._at(context.get_time())
        out.SetFromVector(self._J() @ qd)

    def _A(self, context, out: BasicVector) -> None:
        _, _, qdd = self._at(context.get_time())
        W = self._plant.world_frame()
        bias = self._plant.CalcBiasSpatialAcceleration(
            self._ctx, JacobianWrtVariable.kV, self._frame, np.zeros(3), W, W
        ).get_coeffs()
        out.SetFromVector(self._J() @ qdd + bias)


# ------------------------------------------------------------------ the closed loop
def run_line(line: JointLine, controller: str = "singularity", duration: float | None = None,
             frame: str = "tool0", model=None, **controller_kwargs) -> dict:  # fmt: skip
    """Simulates the arm (discrete plant, 1 ms, gravity) from q_a along ``line`` with
    ``controller`` (``"singularity"``: SingularityController, its default model;
    ``"osc_pinv"``: PinvOsc) and returns the log and the metrics (SI units).
    ``model(control_plant, frame) -> SingularityModel`` replaces the default model."""
    from drake_singular.systems.controller import SingularityController
    from drake_singular.systems.osc import PinvOsc

    builder = DiagramBuilder()
    plant = builder.AddSystem(make_ur5e(TIME_STEP))
    control_plant = make_ur5e()
    frame_E = control_plant.GetFrameByName(frame)
    cls = {"singularity": SingularityController, "osc_pinv": PinvOsc}[controller]
    if model is not None:
        controller_kwargs["singularities"] = model(control_plant, frame_E)
    ctrl = builder.AddSystem(
        cls(control_plant, frame_E, control_period=TIME_STEP, **controller_kwargs)
    )
    source = builder.AddSystem(JointLinePoseSource(make_ur5e(), frame, line))
    for name in ("X_WE", "V_WE", "A_WE"):
        builder.Connect(source.GetOutputPort(name), ctrl.GetInputPort(f"{name}_desired"))
    builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("estimated_state"))
    builder.Connect(ctrl.GetOutputPort("actuation"), plant.get_actuation_input_port())
    logs = {"state": LogVectorOutput(plant.get_state_output_port(), builder, TIME_STEP)}
    ports = ("actuation", "task_error", "singularity_measures", "singularity_active")
    for port in ports + ("singular_directions",):
        logs[port] = LogVectorOutput(ctrl.GetOutputPort(port), builder, TIME_STEP)
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), line.q_a)
    sim.Initialize()
    sim.AdvanceTo(duration if duration is not None else line.t0 + line.T + 0.5)
    data = {k: lg.FindLog(root).data().T for k, lg in logs.items()}
    t = logs["state"].FindLog(root).sample_times()
    n = plant.num_positions()
    log = {
        "t": t,
        "q": data["state"][:, :n],
        "v": data["state"][:, n:],
        "tau": data["actuation"],
        "task_error": data["task_error"],
        "measures": data["singularity_measures"],
        "active": data["singularity_active"],
        "directions": data["singular_directions"].reshape(len(t), -1, 6),
        "names": ctrl.singularity_names(),
        "epsilons": ctrl.epsilons(),
    }
    return {"log": log, "metrics": line_metrics(log, np.array(EFFORT_LIMITS))}


def line_metrics(log: dict, limits: np.ndarray) -> dict:
    """max joint speed (rad/s), max per-tick torque step / limit (the first tick's step
    from the zero initial output skipped, as the scenario metrics do), max position
    error (m), max position error orthogonal to the active translational singular
    directions (m, as the scenario metrics) and max orientation error (rad) of the run."""
    tau, e = log["tau"], log["task_error"]
    orth = np.linalg.norm(e[:, 3:], axis=1)
    for i in range(len(e)):
        dirs = [
            d[3:]
            for d, a in zip(log["directions"][i], log["active"][i], strict=True)
            if a > 0.5 and np.linalg.norm(d[3:]) > 0.5
        ]
        if dirs:
            Q, _ = np.linalg.qr(np.array(dirs).T)
            orth[i] = np.linalg.norm(e[i, 3:] - Q @ (Q.T @ e[i, 3:]))
    steps = np.abs(np.diff(tau, axis=0))[1:] / limits
    k = np.unravel_index(np.argmax(steps), steps.shape)
    return {
        "max_joint_speed_rad_s": float(np.abs(log["v"]).max()),
        "max_torque_step_ratio": float(steps.max()),
        "torque_step_time_s": float(log["t"][k[0] + 2]),
        "torque_step_joint": int(k[1]),
        "max_position_error_m": float(np.linalg.norm(e[:, 3:], axis=1).max()),
        "max_orthogonal_error_m": float(orth.max()),
        "max_orientation_error_rad": float(np.linalg.norm(e[:, :3], axis=1).max()),
        "final_position_error_m": float(np.linalg.norm(e[-1, 3:])),
    }


# ------------------------------------------------------------------- the crossings
def _line_through(q_star, delta) -> JointLine:
    q_star, delta = np.asarray(q_star, float), np.asarray(delta, float)
    return JointLine(q_a=q_star - delta, q_b=q_star + delta)


def shoulder_q2(q1: float, q3: float, q4: float, q5: float, q6: float) -> float:
    """The q2 in (−2.8, −1.6) rad with shoulder_factor = 0 (bisection)."""
    lo, hi = -2.8, -1.6
    f = lambda x: shoulder_factor((q1, x, q3, q4, q5, q6))  # noqa: E731
    assert f(lo) * f(hi) < 0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(lo) * f(mid) > 0 else (lo, mid)
    return 0.5 * (lo + hi)


#: A start, a crossing and an end: the shoulder singularity (r = 0) at mid-path with
#: the elbow (q3 ≈ 1.6 rad) and the wrist (q5 ≈ 1.3 rad) far from their locks.
SHOULDER_Q_STAR = (0.2, shoulder_q2(0.2, 1.6, -1.9, 1.3, 0.3), 1.6, -1.9, 1.3, 0.3)
SHOULDER_LINE = _line_through(SHOULDER_Q_STAR, (0.15, 0.25, -0.1, 0.1, 0.05, 0.1))
#: The elbow (q3 = 0) and the wrist (q5 = 0) crossed the same way, from a regular pose.
ELBOW_LINE = _line_through((0.2, -1.2, 0.0, -1.9, 1.3, 0.3), (0.1, 0.1, 0.25, 0.1, 0.05, 0.1))
WRIST_LINE = _line_through((0.2, -1.2, 1.6, -1.9, 0.0, 0.3), (0.1, 0.1, -0.1, 0.1, 0.25, 0.1))
