"""Scaling of the generic (SVD) singularity path with the number of joints."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, Frame, RevoluteJoint, SpatialInertia

from drake_singular.errors import ConfigurationError
from drake_singular.experiments.bench.tick import time_actuation
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import SingularityController

CHAIN_SIZES = (3, 6, 12, 24)
#: The task rows of a planar chain: ωz, vx, vy.
PLANAR_ROWS = (2, 3, 4)


def planar_chain(
    n: int, *, total_length: float = 1.5, mass: float = 1.0, effort_limit: float = 200.0
) -> tuple[MultibodyPlant, Frame]:
    """A finalized continuous MultibodyPlant of n revolute joints about z in series.

    Links are uniform 4 cm-square bars of length ``total_length``/n (m) and ``mass``
    kg, each joint actuated with |τ| ≤ ``effort_limit`` N·m; gravity (−z) is normal to
    the plane of motion. Returns (plant, the tip frame ``ee``).
    """
    if n < 2:
        raise ConfigurationError(f"a planar chain needs n >= 2 joints, got {n}")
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


def scaling(
    sizes: Sequence[int] = CHAIN_SIZES,
    *,
    ticks: int = 1000,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """µs per ``actuation`` tick of SingularityController with the generic (SVD) model
    on planar chains (:func:`planar_chain`), task rows (ωz, vx, vy).

    ``ticks`` random states (q ~ U(−1, 1) rad, v ~ N(0, 0.3²) rad/s, fixed seed), the
    desired pose 1 cm from the current one; timed as
    :func:`~drake_singular.experiments.bench.tick.time_actuation`.
    """
    out = {}
    rng = np.random.default_rng(seed)
    for n in sizes:
        plant, ee = planar_chain(n)
        model = GenericSingularities(plant, ee, task_rows=PLANAR_ROWS)
        ctrl = SingularityController(plant, ee, singularities=model, task_rows=PLANAR_ROWS)
        states, desired = _random_ticks(rng, plant, ee, ticks)
        us = time_actuation(ctrl, states, desired, min_ticks=ticks)
        finite, active = _sanity(ctrl, states[:50], desired[:50])
        out[str(n)] = {
            "joints": n,
            "us_per_tick_median": float(np.median(us)),
            "us_per_tick_p95": float(np.percentile(us, 95)),
            "ticks_timed": int(us.size),
            "finite_fraction": finite,
            "active_fraction": active,
        }
        if progress is not None:
            progress(f"planar chain n={n}: {out[str(n)]['us_per_tick_median']:.0f} µs/tick")
    return out


def _random_ticks(rng: np.random.Generator, plant: MultibodyPlant, ee: Frame, ticks: int):
    """``ticks`` states [q; v] and desired (X, V, A): the pose 1 cm along x from the current."""
    ctx = plant.CreateDefaultContext()
    n = plant.num_positions()
    states, desired = [], []
    for _ in range(ticks):
        q = rng.uniform(-1.0, 1.0, n)
        v = rng.normal(0.0, 0.3, n)
        plant.SetPositions(ctx, q)
        X = plant.CalcRelativeTransform(ctx, plant.world_frame(), ee)
        states.append(np.r_[q, v])
        X_d = RigidTransform(X.rotation(), X.translation() + [0.01, 0.0, 0.0])
        desired.append((X_d, np.zeros(6), np.zeros(6)))
    return states, desired


def _sanity(ctrl: SingularityController, states, desired) -> tuple[float, float]:
    """Of what was timed: the fraction of finite torques and of ticks with an active
    neighbourhood."""
    check = ctrl.CreateDefaultContext()
    active = finite = 0
    for x, (X, V, A) in zip(states, desired, strict=True):
        ctrl.GetInputPort("estimated_state").FixValue(check, x)
        ctrl.GetInputPort("X_WE_desired").FixValue(check, AbstractValue.Make(X))
        ctrl.GetInputPort("V_WE_desired").FixValue(check, V)
        ctrl.GetInputPort("A_WE_desired").FixValue(check, A)
        finite += bool(np.all(np.isfinite(ctrl.GetOutputPort("actuation").Eval(check))))
        active += bool(np.any(ctrl.GetOutputPort("singularity_active").Eval(check) > 0.5))
    return finite / len(states), active / len(states)
