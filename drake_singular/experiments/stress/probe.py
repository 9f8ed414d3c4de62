"""Random inputs: ``actuation`` by FixValue + Eval at random configurations (exact single,
double and triple singularities included), random desired motion and held directions."""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.robots import get_robot
from drake_singular.systems.controller import SingularityController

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


class ActuationProbe:
    """A PUMA SingularityController with a context, to Eval ``actuation`` at given inputs.

    ``controller_kwargs`` go to SingularityController.
    """

    def __init__(self, **controller_kwargs: Any):
        robot = get_robot("puma560")
        self.plant = robot.make_plant()
        self.frame = robot.operational_frame(self.plant)
        self.controller = SingularityController(self.plant, self.frame, **controller_kwargs)
        self.model = self.controller.singularity_model()
        self.context = self.controller.CreateDefaultContext()
        self._plant_context = self.plant.CreateDefaultContext()
        B = self.plant.MakeActuationMatrix()
        lim = self.controller.effort_limits()
        self.actuator_limits = np.array(
            [lim[int(np.argmax(np.abs(B[:, j])))] for j in range(B.shape[1])]
        )
        self.k = len(self.controller.singularity_names())

    def pose(self, q: np.ndarray) -> RigidTransform:
        """X_WE of the operational frame at q (rad)."""
        self.plant.SetPositions(self._plant_context, q)
        return self.plant.CalcRelativeTransform(
            self._plant_context, self.plant.world_frame(), self.frame
        )

    def actuation(
        self,
        q: np.ndarray,
        v: np.ndarray,
        X_WE_desired: RigidTransform,
        V_WE_desired: np.ndarray,
        A_WE_desired: np.ndarray,
        held: np.ndarray | None = None,
    ) -> np.ndarray:
        """``actuation`` (N·m) for the given inputs and held directions (k×3 or None)."""
        c, ctx = self.controller, self.context
        c.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, v])
        c.GetInputPort("X_WE_desired").FixValue(ctx, X_WE_desired)
        c.GetInputPort("V_WE_desired").FixValue(ctx, np.asarray(V_WE_desired, float))
        c.GetInputPort("A_WE_desired").FixValue(ctx, np.asarray(A_WE_desired, float))
        held = np.zeros((self.k, 3)) if held is None else np.asarray(held, float)
        ctx.SetDiscreteState(0, held.reshape(-1))  # group 0: the held directions
        return np.array(c.GetOutputPort("actuation").Eval(ctx))

    def law_was_finite(self) -> bool:
        """False if the last :meth:`actuation` needed the law's non-finite fallback
        (gravity compensation plus damping in place of a NaN/inf torque)."""
        return bool(self.controller.tick_result(self.context).finite)


def random_inputs(
    rng: np.random.Generator, probe: ActuationProbe, snap: Sequence[str] | None = None
) -> dict:
    """One random draw: q (snapped to ``snap``, default a random subset of SNAP_SETS), v,
    a desired pose up to 1 m / π rad from the current one, twist and acceleration, and
    held directions (random units, or zeros)."""
    q = rng.uniform(-math.pi, math.pi, 6)
    snap = SNAP_SETS[rng.integers(len(SNAP_SETS))] if snap is None else snap
    q = probe.model.snap_to(q, snap)
    v = rng.normal(0.0, 1.0, 6)
    X = probe.pose(q)
    axis = rng.normal(size=3)
    R = RotationMatrix(AngleAxis(rng.uniform(0, math.pi), axis / np.linalg.norm(axis)))
    X_d = RigidTransform(R @ X.rotation(), X.translation() + rng.uniform(-1.0, 1.0, 3))
    V_d = np.r_[rng.uniform(-5, 5, 3), rng.uniform(-5, 5, 3)]
    A_d = np.r_[rng.uniform(-50, 50, 3), rng.uniform(-50, 50, 3)]
    held = rng.normal(size=(probe.k, 3))
    held /= np.linalg.norm(held, axis=1, keepdims=True)
    held[rng.random(probe.k) < 0.3] = 0.0
    return {"q": q, "v": v, "X": X_d, "V": V_d, "A": A_d, "held": held, "snap": snap}


def random_actuation_checks(n: int = 200, seed: int = 1995) -> dict:
    """``actuation`` at ``n`` random draws of :func:`random_inputs`: counts and maxima
    (torque ratios |τ|/limit, dimensionless)."""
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
