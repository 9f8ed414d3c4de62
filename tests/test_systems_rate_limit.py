"""The controller's output stage: the torque-rate bound (``torque_rate_limit``).

The actuation moves from the last applied tick's towards the law's by one factor for all
joints, at most rate·limit·period per joint and tick (drake_singular.laws.rate). Checked:
the kernel against the readable reference bit for bit; the blend stays within the effort
limits; the system bounds a step of the law's torque and reaches it; bad arguments are
refused naming the value; and a sweep case whose law steps by 40 % of a limit in one tick
passes every criterion with the bound and not without it.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from _sweep_cases import sweep_case
from pydrake.math import RigidTransform

from drake_singular.errors import ConfigurationError
from drake_singular.kernels.rate import limit_rate
from drake_singular.laws.rate import DEFAULT_TORQUE_RATE, max_torque_steps, rate_limited
from drake_singular.scenarios.run import run_scenario
from drake_singular.systems.controller import SingularityController

LIMITS = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])  # N·m, the PUMA's
Q = np.array([0.3, 0.5, -1.0, 0.2, 0.7, 0.1])


def test_kernel_equals_the_reference_bit_for_bit():
    rng = np.random.default_rng(7)
    steps = max_torque_steps(DEFAULT_TORQUE_RATE, LIMITS, 1e-3)
    np.testing.assert_allclose(steps, 0.04 * LIMITS, rtol=1e-15)  # 4 % of a limit per ms
    bounded = 0
    for _ in range(2000):
        prev = rng.uniform(-1, 1, 6) * LIMITS
        tau = prev + rng.normal(0, 1, 6) * steps * rng.choice([0.3, 1.0, 10.0])
        ref = rate_limited(tau, prev, steps)
        out = tau.copy()
        s = limit_rate(out, np.r_[1.0, prev], steps)
        assert np.array_equal(out, ref)
        assert np.all(np.abs(out - prev) <= steps * (1 + 1e-12))
        if s < 1.0:
            bounded += 1
            # one factor for every joint: the change keeps its direction
            np.testing.assert_allclose(out - prev, s * (tau - prev), rtol=1e-12, atol=1e-12)
    assert bounded > 500
    out = np.full(6, 5.0)
    assert limit_rate(out, np.zeros(7), steps) == 1.0 and np.all(out == 5.0)  # no tick yet


def test_the_blend_of_two_commands_within_the_limits_is_within_them():
    rng = np.random.default_rng(3)
    steps = max_torque_steps(DEFAULT_TORQUE_RATE, LIMITS, 1e-3)
    for _ in range(500):
        prev, tau = rng.uniform(-1, 1, (2, 6)) * LIMITS
        out = rate_limited(tau, prev, steps)
        assert np.all(np.isfinite(out)) and np.all(np.abs(out) <= LIMITS)
    # a joint without an effort limit (inf) is not bounded, and makes no NaN
    inf_steps = max_torque_steps(DEFAULT_TORQUE_RATE, np.r_[LIMITS[:5], np.inf], 1e-3)
    out = rate_limited(np.r_[np.zeros(5), 1e6], np.zeros(6), inf_steps)
    assert out[5] == 1e6


def _ticked(ctrl, plant, X_d):
    """The controller's context after one applied tick at Q (the forced update stores
    its τ), with the desired pose then set to ``X_d``; returns (τ of the first tick, ctx)."""
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, np.r_[Q, np.zeros(6)])
    ctx_p = plant.CreateDefaultContext()
    plant.SetPositions(ctx_p, Q)
    X0 = plant.CalcRelativeTransform(ctx_p, plant.world_frame(), plant.GetFrameByName("link6"))
    ctrl.GetInputPort("X_WE_desired").FixValue(ctx, X0)
    ctrl.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    ctrl.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    tau0 = ctrl.GetOutputPort("actuation").Eval(ctx).copy()
    _apply_tick(ctrl, ctx)
    ctrl.GetInputPort("X_WE_desired").FixValue(ctx, X_d)
    return tau0, ctx


def _apply_tick(ctrl, ctx):
    """The periodic update by hand: the tick's τ becomes the rate bound's reference."""
    scratch = ctrl.CreateDefaultContext()
    scratch.SetDiscreteState(ctx.get_discrete_state())
    ctrl.CalcForcedUnrestrictedUpdate(ctx, scratch.get_mutable_state())
    ctx.SetDiscreteState(scratch.get_discrete_state())


@pytest.mark.parametrize("numpy_law", [False, True])
def test_a_step_of_the_law_is_bounded_and_then_reached(puma_plant, numpy_law):
    from drake_singular.laws.chang_khatib import ChangKhatibLaw

    kw = {"law": ChangKhatibLaw.from_setup} if numpy_law else {}
    E = puma_plant.GetFrameByName("link6")
    ctx_p = puma_plant.CreateDefaultContext()
    puma_plant.SetPositions(ctx_p, Q)
    X0 = puma_plant.CalcRelativeTransform(ctx_p, puma_plant.world_frame(), E)
    X_d = RigidTransform(X0.rotation(), X0.translation() + [0.0, 0.0, 0.03])  # 3 cm up
    free = SingularityController(puma_plant, E, torque_rate_limit=None, **kw)
    bounded = SingularityController(puma_plant, E, **kw)
    tau0, ctx_free = _ticked(free, puma_plant, X_d)
    tau0_b, ctx_b = _ticked(bounded, puma_plant, X_d)
    np.testing.assert_array_equal(tau0, tau0_b)  # the first tick is not bounded
    law_tau = free.GetOutputPort("actuation").Eval(ctx_free).copy()
    step = 0.04 * LIMITS  # N·m per 1 ms tick
    assert np.max(np.abs(law_tau - tau0) / step) > 3.0  # the law steps by > 12 % of a limit
    out = bounded.GetOutputPort("actuation").Eval(ctx_b).copy()
    assert np.all(np.abs(out - tau0) <= step * (1 + 1e-12))
    s = np.max(np.abs(out - tau0) / step)
    assert math.isclose(s, 1.0, rel_tol=1e-12)  # the bound is used in full, not more
    np.testing.assert_allclose(out - tau0, (law_tau - tau0) / np.max(np.abs(law_tau - tau0) / step))
    # with the applied τ as the reference, tick after tick the output reaches the law's
    for _ in range(40):
        _apply_tick(bounded, ctx_b)
        out = bounded.GetOutputPort("actuation").Eval(ctx_b).copy()
    np.testing.assert_allclose(out, law_tau, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("bad", [0.0, -40.0, math.nan, math.inf, "fast"])
def test_a_bad_rate_is_refused_naming_the_value(puma_plant, bad):
    with pytest.raises(ConfigurationError, match="torque_rate_limit") as info:
        SingularityController(puma_plant, puma_plant.GetFrameByName("link6"), torque_rate_limit=bad)
    assert repr(bad) in str(info.value)


def test_a_scenario_refuses_a_bad_rate():
    from drake_singular.errors import ScenarioError
    from drake_singular.scenarios import load_scenario

    scenario = dataclasses.replace(load_scenario("line_through_wrist"), torque_rate_limit=-1.0)
    with pytest.raises(ScenarioError, match="torque_rate_limit"):
        scenario.validate()


def test_a_wrist_turn_whose_law_steps_passes_with_the_bound_and_not_without():
    # wrist_random sample with a 40 % step of the unbounded law in one tick (a joint-speed
    # guard engaging in the turn about the lost axis)
    case = sweep_case("wrist_random", 17, "up")
    bounded = run_scenario(case.scenario)
    assert bounded.passed, bounded.failures
    m = bounded.metrics
    assert m["max_torque_step_ratio"] <= 0.04 + 1e-9  # of a limit per tick
    assert m["max_joint_speed_rad_s"] <= 3.0  # rad/s
    assert m["max_orthogonal_error_m"] <= 2e-3  # m
    assert m["final_orientation_error_rad"] <= 5e-3  # rad
    free = run_scenario(dataclasses.replace(case.scenario, torque_rate_limit=None))
    assert free.metrics["max_torque_step_ratio"] > 0.05
    assert not free.passed


@pytest.mark.parametrize("numpy_law", [False, True], ids=["compiled", "numpy"])
def test_any_sequence_of_inputs_changes_the_torque_within_the_bound(numpy_law):
    """Random sequences of ticks anywhere (snapped onto every lock combination, desired poses
    up to 1 m and π away, twists to 5 m/s, accelerations to 50 m/s², held directions random),
    each applied by the periodic update: every output is finite, within the effort limits,
    and moves from the one applied before by at most the bound."""
    from drake_singular.experiments.stress.probe import ActuationProbe, random_inputs
    from drake_singular.laws.chang_khatib import ChangKhatibLaw

    kw = {"law": ChangKhatibLaw.from_setup} if numpy_law else {}
    probe = ActuationProbe(**kw)
    ctrl = probe.controller
    limits = ctrl.effort_limits()
    steps = max_torque_steps(DEFAULT_TORQUE_RATE, limits, 1e-3)
    rng = np.random.default_rng(13)
    bounded = 0
    for _ in range(8):  # sequences
        ctx = ctrl.CreateDefaultContext()
        prev = None
        for _ in range(6):  # ticks
            d = random_inputs(rng, probe)
            ctrl.GetInputPort("estimated_state").FixValue(ctx, np.r_[d["q"], d["v"]])
            ctrl.GetInputPort("X_WE_desired").FixValue(ctx, d["X"])
            ctrl.GetInputPort("V_WE_desired").FixValue(ctx, d["V"])
            ctrl.GetInputPort("A_WE_desired").FixValue(ctx, d["A"])
            ctx.SetDiscreteState(0, d["held"].reshape(-1))  # group 0: the held directions
            tau = ctrl.GetOutputPort("actuation").Eval(ctx).copy()
            assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limits * (1 + 1e-12))
            if prev is not None:
                assert np.all(np.abs(tau - prev) <= steps * (1 + 1e-9)), (tau - prev) / steps
                bounded += bool(np.any(np.abs(tau - prev) >= steps * (1 - 1e-9)))
            _apply_tick(ctrl, ctx)
            prev = tau
    assert bounded >= 20  # random ticks jump: the bound acts on most of them
