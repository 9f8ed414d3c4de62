"""A compiled and a numpy SingularityController side by side (tests of the compiled law).

Both are given the same inputs (FixValue + Eval, no simulation) in their own Contexts;
:meth:`Pair.assert_equal` checks τ (clipped and unclipped) to 1e-9 relative and the
diagnostics to 1e-9 / 1e-12 absolute.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from hypothesis import HealthCheck
from hypothesis import strategies as st
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.laws.chang_khatib import ChangKhatibLaw

RTOL = 1e-9
SETTINGS = dict(
    derandomize=True, deadline=None, database=None, suppress_health_check=list(HealthCheck)
)
PORTS = ("singularity_measures", "singular_directions", "task_error", "actuation_clipped")
#: Every subset of the PUMA's singularities, the empty one (regular) first.
SNAP_SETS = tuple(
    c for r in range(4) for c in itertools.combinations(("elbow", "overhead", "wrist"), r)
)


def label(names) -> str:
    return "+".join(names) or "regular"


class Pair:
    """``make(law)`` → a SingularityController; law None (the default, compiled) and
    ChangKhatibLaw.from_setup (the numpy oracle)."""

    def __init__(self, make):
        self.compiled = make(None)
        self.numpy = make(ChangKhatibLaw.from_setup)
        assert getattr(self.compiled.law(), "compiled", False)
        assert not getattr(self.numpy.law(), "compiled", False)
        self.ctx = {c: c.CreateDefaultContext() for c in (self.compiled, self.numpy)}
        self.k = len(self.compiled.singularity_names())

    def evaluate(self, x, X_d, V_d, A_d, held):
        out = []
        for c, ctx in self.ctx.items():
            c.GetInputPort("estimated_state").FixValue(ctx, x)
            c.GetInputPort("X_WE_desired").FixValue(ctx, X_d)
            c.GetInputPort("V_WE_desired").FixValue(ctx, np.asarray(V_d, float))
            c.GetInputPort("A_WE_desired").FixValue(ctx, np.asarray(A_d, float))
            ctx.SetDiscreteState(0, np.asarray(held, float).reshape(-1))
            r = c.tick_result(ctx)
            out.append(
                {
                    "actuation": np.array(c.GetOutputPort("actuation").Eval(ctx)),
                    "tau_unclipped": np.array(r.tau_unclipped),
                    "held": np.array(r.held),
                    "weights": np.array(r.weights),
                    "finite": bool(r.finite),
                    **{p: np.array(c.GetOutputPort(p).Eval(ctx)) for p in PORTS},
                }
            )
        return out[0], out[1]

    def assert_equal(self, x, X_d, V_d, A_d, held):
        a, b = self.evaluate(x, X_d, V_d, A_d, held)
        for key in ("actuation", "tau_unclipped"):
            scale = max(float(np.max(np.abs(b[key]))), 1.0)
            err = float(np.max(np.abs(a[key] - b[key])))
            assert err <= RTOL * scale, (key, err / scale, a[key], b[key])
        for key in ("held", "weights", *PORTS):
            assert np.allclose(a[key], b[key], rtol=RTOL, atol=1e-12), (key, a[key], b[key])
        assert a["finite"] == b["finite"]
        return a, b


def floats(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False)


def vectors(n, lo, hi):
    return st.lists(floats(lo, hi), min_size=n, max_size=n).map(np.array)


def held_direction():
    """A unit 3-vector, or None (the singularity holds nothing yet)."""
    unit = (
        vectors(3, -1.0, 1.0)
        .filter(lambda x: np.linalg.norm(x) > 1e-3)
        .map(lambda x: x / np.linalg.norm(x))
    )
    return st.one_of(st.none(), unit)


def held_array(held) -> np.ndarray:
    return np.array([np.zeros(3) if h is None else h for h in held])


def desired(X, offset, rotation, scale):
    """X moved by ``scale``·offset (m) and turned by ``scale``·|rotation| about it."""
    norm = float(np.linalg.norm(rotation))
    angle = norm * scale
    # below 1e-12 rad no turn: a vector that small (hypothesis drew 3.8e-162) does not
    # normalize to a unit axis in floating point
    R = (
        RotationMatrix(AngleAxis(angle, rotation / norm))
        if angle > 0 and norm > 1e-12
        else RotationMatrix()
    )
    return RigidTransform(R @ X.rotation(), X.translation() + scale * offset)


def pose(controller, q):
    plant = controller.plant()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    return plant.CalcRelativeTransform(ctx, plant.world_frame(), plant.GetFrameByName("link6"))


PUMA_GIVEN = dict(
    q_raw=vectors(6, -math.pi, math.pi),
    off=st.sampled_from([0.0, 1e-9, 1e-6, 1e-3, 3e-2]).flatmap(lambda s: vectors(6, -s, s)),
    v=vectors(6, -3.0, 3.0),
    offset=vectors(3, -1.0, 1.0),
    rotation=vectors(3, -math.pi, math.pi),
    V=vectors(6, -5.0, 5.0),
    A=vectors(6, -50.0, 50.0),
    scale=st.sampled_from([0.0, 1e-3, 0.1, 1.0]),
    held=st.lists(held_direction(), min_size=3, max_size=3),
)


def puma_case(pair, model, names, q_raw, off, v, offset, rotation, V, A, scale, held):
    """A state snapped onto ``names`` (exactly) and moved off by ``off``; compared."""
    q = model.snap_to(np.asarray(q_raw, float), names) + off
    X_d = desired(pose(pair.compiled, q), offset, rotation, scale)
    return pair.assert_equal(np.r_[q, scale * v], X_d, scale * V, scale * A, held_array(held))
