"""systems.disturbances: the input fault injector."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.math import RigidTransform

from drake_singular.systems.disturbances import InputFaultInjector


# ------------------------------------------------------------------ closed loop, short
def test_injector_passes_inputs_through_outside_the_window():
    inj = InputFaultInjector(start=0.1, duration=0.05)
    ctx = inj.CreateDefaultContext()
    X = RigidTransform([0.1, 0.2, 0.3])
    inj.GetInputPort("X_WE_in").FixValue(ctx, X)
    inj.GetInputPort("V_WE_in").FixValue(ctx, np.arange(6.0))
    inj.GetInputPort("A_WE_in").FixValue(ctx, np.ones(6))
    for t, faulty in ((0.0, False), (0.1, True), (0.149, True), (0.151, False)):
        ctx.SetTime(t)
        p = inj.GetOutputPort("X_WE").Eval(ctx).translation()
        v = inj.GetOutputPort("V_WE").Eval(ctx)
        a = inj.GetOutputPort("A_WE").Eval(ctx)
        assert np.all(np.isnan(p)) == faulty and np.all(np.isnan(v)) == faulty
        assert np.array_equal(a, np.ones(6))  # not corrupted by default
        if not faulty:
            assert np.array_equal(p, [0.1, 0.2, 0.3]) and np.array_equal(v, np.arange(6.0))
    with pytest.raises(ValueError, match="unknown output 'Q'"):
        InputFaultInjector(start=0.0, duration=0.1, corrupt=("Q",))
