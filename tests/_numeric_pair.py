"""A compiled and a numpy SingularityController with the numeric model, side by side.

Like ``_compiled.Pair`` but for controllers with several discrete-state groups (the held
directions, the remembered sides of the unsigned measures, the start posture of a
redundant arm): :meth:`NumericPair.evaluate` sets each group, evaluates both ticks and
counts the ticks the compiled law handed to the numpy one (``oracle_ticks``).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.laws.chang_khatib import ChangKhatibLaw
from drake_singular.laws.compiled_numeric import CompiledNumericLaw
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import SingularityController

RTOL = 1e-9


class NumericPair:
    """``make(law)`` → a SingularityController; None (compiled) and the numpy oracle."""

    def __init__(self, make):
        self.compiled = make(None)
        self.numpy = make(ChangKhatibLaw.from_setup)
        assert type(self.compiled.law()) is CompiledNumericLaw
        assert type(self.numpy.law()) is ChangKhatibLaw
        self.ctx = {c: c.CreateDefaultContext() for c in (self.compiled, self.numpy)}
        self.k = len(self.compiled.singularity_names())
        self.n = self.compiled.plant().num_velocities()
        self.oracle_ticks = 0
        self.ticks = 0
        law = self.compiled.law()
        tick = law.tick_into

        def counting(*args):
            used = tick(*args)
            self.oracle_ticks += bool(used)
            return used

        law.tick_into = counting  # type: ignore[method-assign]

    @classmethod
    def for_arm(cls, plant, frame, task_rows=None, **kwargs) -> NumericPair:
        model = GenericSingularities(plant, frame, task_rows=task_rows)
        if task_rows is not None:
            kwargs["task_rows"] = task_rows
        return cls(
            lambda law: SingularityController(plant, frame, law=law, singularities=model, **kwargs)
        )

    def evaluate(self, x, X_d, V_d, A_d, held, sides=None, q_nominal=None):
        out = []
        self.ticks += 1
        for c, ctx in self.ctx.items():
            c.GetInputPort("estimated_state").FixValue(ctx, np.asarray(x, float))
            c.GetInputPort("X_WE_desired").FixValue(ctx, X_d)
            c.GetInputPort("V_WE_desired").FixValue(ctx, np.asarray(V_d, float))
            c.GetInputPort("A_WE_desired").FixValue(ctx, np.asarray(A_d, float))
            ctx.SetDiscreteState(c._held_index, np.asarray(held, float).reshape(-1))
            if c._sides_index is not None:
                s = np.zeros((self.k, self.n)) if sides is None else sides
                ctx.SetDiscreteState(c._sides_index, np.asarray(s, float).reshape(-1))
            if c._nominal_port is not None and q_nominal is not None:
                ctx.SetDiscreteState(c._start_index, np.r_[1.0, q_nominal])
            r = c.tick_result(ctx)
            out.append(
                {
                    "actuation": np.array(c.GetOutputPort("actuation").Eval(ctx)),
                    "tau_unclipped": np.array(r.tau_unclipped),
                    "held": np.array(r.held),
                    "weights": np.array(r.weights),
                    "measures": np.array(r.measures),
                    "directions": np.array(r.directions),
                    "task_error": np.array(r.task_error),
                    "finite": bool(r.finite),
                }
            )
        return out[0], out[1]

    def sides_after(self) -> np.ndarray | None:
        """The compiled tick's new sides (what the next update stores), if valid."""
        buf = self.compiled._compiled.buffers(self.ctx[self.compiled])
        return buf.sides.copy() if buf.sides_valid else None

    def assert_equal(self, x, X_d, V_d, A_d, held, sides=None, q_nominal=None):
        a, b = self.evaluate(x, X_d, V_d, A_d, held, sides, q_nominal)
        for key in ("actuation", "tau_unclipped"):
            scale = max(float(np.max(np.abs(b[key]))), 1.0)
            err = float(np.max(np.abs(a[key] - b[key])))
            assert err <= RTOL * scale, (key, err / scale, a[key], b[key])
        for key in ("held", "weights", "measures", "directions", "task_error"):
            assert np.allclose(a[key], b[key], rtol=RTOL, atol=1e-12), (key, a[key], b[key])
        assert a["finite"] == b["finite"]
        return a, b


def random_case(pair, plant, frame, q, rng, *, moving=True):
    """Random inputs at q: v, a desired pose near the current one, twist, acceleration,
    held directions, sides and a nominal posture (SI units, W)."""
    n = plant.num_velocities()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    X = plant.CalcRelativeTransform(ctx, plant.world_frame(), frame)
    w = rng.normal(0.0, 0.005, 3)
    R = RotationMatrix.MakeXRotation(w[0]) @ RotationMatrix.MakeYRotation(w[1])
    X_d = RigidTransform(R @ X.rotation(), X.translation() + rng.normal(0.0, 0.003, 3))
    v = rng.normal(0.0, 0.4, n) if moving else np.zeros(n)
    V_d = rng.normal(0.0, 0.03, 6)
    A_d = rng.normal(0.0, 0.1, 6)
    k = pair.k
    held = rng.normal(size=(k, 3)) if rng.random() < 0.4 else np.zeros((k, 3))
    sides = rng.normal(size=(k, n)) if rng.random() < 0.5 else np.zeros((k, n))
    return np.r_[q, v], X_d, V_d, A_d, held, sides, q + rng.normal(0.0, 0.1, n)
