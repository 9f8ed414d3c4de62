"""The bench's pieces that are cheap to check: the bare Python OSC floor and the tick
figures' keys (the full ``drake-singular bench`` runs in CI's bench job, not here)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform

from drake_singular.experiments.bench.floor import BareOsc
from drake_singular.experiments.bench.tick import _tick_figures


def test_bare_osc_tracks_with_finite_torques(puma):
    c = BareOsc(puma.plant, puma.frame)
    ctx = c.CreateDefaultContext()
    q = np.array([0.1, -0.5, 0.3, 0.2, 0.6, -0.1])
    c.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, np.zeros(6)])
    c.GetInputPort("X_WE_desired").FixValue(ctx, RigidTransform([0.5, 0.1, 0.4]))
    c.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    c.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    tau = c.GetOutputPort("actuation").Eval(ctx)
    assert tau.shape == (6,) and np.all(np.isfinite(tau))


def test_tick_figures_report_median_p95_p99():
    us = np.arange(1.0, 101.0)
    f = _tick_figures(us, us > 90)
    assert f["controller_us_per_tick_median"] == 50.5
    assert f["controller_us_per_tick_p95"] <= f["controller_us_per_tick_p99"] <= 100.0
