"""The law's use of a singularity's ``coupling`` and ``hold_jacobian`` (numeric model,
offset wrist), one tick at a time: the demand along a direction, its F* fade and the
Type 2 hold read the lost coordinate ``axis·x[own] + coupling·x[other]``; without the
two fields (the analytic models) the law is unchanged (tests/test_kernels_oracle.py keeps
it equal to the compiled tick)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from _ur5e import SHOULDER_LINE, make_ur5e

from drake_singular.laws import chang_khatib as ck
from drake_singular.laws.chang_khatib import ControllerGains, StrategyConfig
from drake_singular.laws.targets import lost_rate, type1_rate_targets
from drake_singular.laws.tracking import per_row
from drake_singular.singularities import ROTATIONAL, TRANSLATIONAL, Singularity
from drake_singular.singularities.numeric import GenericSingularities

GAINS = ControllerGains()
CONFIG = StrategyConfig(gains=GAINS, dt=1e-3)


def _sing(kind, axis, coupling=None, **kw):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    direction = np.r_[axis, np.zeros(3)] if kind == ROTATIONAL else np.r_[np.zeros(3), axis]
    base = dict(
        name="s", type=1, measure=0.01, gradient=np.array([1.0, 0.0, 0.0]), epsilon=0.07,
        direction=direction, kind=kind, direction_jacobian=np.zeros((3, 3)), reach_sign=1.0,
    )  # fmt: skip
    base.update(kw)
    return Singularity(coupling=None if coupling is None else np.asarray(coupling, float), **base)


@pytest.mark.parametrize("kind", [ROTATIONAL, TRANSLATIONAL])
def test_lost_rate_is_the_block_component_plus_the_coupling(kind):
    x = np.array([0.3, -0.2, 0.5, 0.1, 0.4, -0.6])
    own, other = (x[:3], x[3:]) if kind == ROTATIONAL else (x[3:], x[:3])
    s = _sing(kind, [0.0, 0.6, 0.8])
    assert lost_rate(s, x) == pytest.approx(own @ [0.0, 0.6, 0.8])
    k = np.array([2.0, -1.0, 0.5])
    assert lost_rate(dataclasses.replace(s, coupling=k), x) == pytest.approx(
        own @ [0.0, 0.6, 0.8] + other @ k
    )


def test_type1_rate_target_reads_its_own_block_even_with_a_coupling():
    """The Type 1 exit rate reads the direction's own block, coupling or not: the lost
    coordinate's rate would multiply the position catch-up by the coupling (up to 9/m) in
    the exit decision (a limit cycle on the iiwa's elbow lines; BUILD_NOTES)."""
    V_d = np.array([0.0, 0.0, 0.3, 0.0, -0.03, 0.0])  # ω_z 0.3 rad/s, v_y −0.03 m/s
    k = np.array([0.0, 10.0, 0.0])  # 1/m: the force line 0.1 m away
    s = _sing(ROTATIONAL, [0.0, 0.0, 1.0])
    assert lost_rate(dataclasses.replace(s, coupling=k), V_d) == pytest.approx(0.0)
    z = np.zeros(6)
    plain = type1_rate_targets(s, V_d, z, GAINS, 1e-3)
    coupled = type1_rate_targets(dataclasses.replace(s, coupling=k), V_d, z, GAINS, 1e-3)
    assert plain == coupled and plain[1] > 0.0


@pytest.fixture(scope="module")
def ur_shoulder():
    """The UR-like arm at the flange, 10 ms before the shoulder lock on the test path:
    (plant, context, the rot0 singularity, the path's twist J q̇ there)."""
    plant = make_ur5e()
    model = GenericSingularities(plant, plant.GetFrameByName("tool0"))
    q, qd, _ = SHOULDER_LINE(1.19)
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, qd)
    s = {x.name: x for x in model.analyze(plant, ctx, qd)}["rot0"]
    from drake_singular.opspace import eval_opspace_terms

    terms = eval_opspace_terms(plant, ctx, plant.GetFrameByName("tool0"))
    return plant, ctx, s, terms, qd


def test_a_feasible_crossing_does_not_turn_or_withhold(ur_shoulder):
    _, _, s, terms, qd = ur_shoulder
    assert s.type == 2 and s.coupling is not None and s.active
    V_d = terms.V_WE  # the path's own twist: feasible
    assert abs(lost_rate(s, V_d)) < 0.03 * abs(s.axis @ V_d[:3])
    held = s.axis.copy()
    task, target, alpha, _ = ck._type2_task(s, held, qd, V_d, CONFIG)
    assert alpha == 0.0 and np.allclose(target, held)
    # read on the block alone, the same twist turns c and withholds motion
    plain = dataclasses.replace(s, coupling=None)
    _, _, alpha_plain, _ = ck._type2_task(plain, held, qd, V_d, CONFIG)
    assert alpha_plain > 0.5


def test_the_type2_task_holds_against_internal_motion_only(ur_shoulder):
    _, _, s, _, qd = ur_shoulder
    task, _, _, _ = ck._type2_task(s, s.axis.copy(), qd, np.zeros(6), CONFIG)
    np.testing.assert_array_equal(task.J, s.hold_jacobian)
    # damping on the internal rate: the path turns c at ~1 rad/s, almost none of it internal
    assert np.linalg.norm(s.direction_jacobian @ qd) > 0.5
    np.testing.assert_allclose(task.xdd, -GAINS.kd_direction * (s.hold_jacobian @ qd))
    without = dataclasses.replace(s, hold_jacobian=None)
    task2, _, _, _ = ck._type2_task(without, s.axis.copy(), qd, np.zeros(6), CONFIG)
    np.testing.assert_array_equal(task2.J, s.direction_jacobian)


@pytest.mark.parametrize("weight", [0.3, 1.0])
def test_the_fade_scales_the_lost_coordinate_of_f_star(ur_shoulder, weight):
    """Only the lost coordinate's part of F* (damping excluded) is faded, by the weight:
    c's component that the coupling makes reachable stays."""
    _, _, s, terms, _ = ur_shoulder
    Fstar = np.array([0.4, -0.3, 1.2, 0.05, -0.2, 0.1])
    Kd = per_row(GAINS.kd_orientation, GAINS.kd_position)
    V = terms.V_WE
    fade = np.zeros(6)
    ck._fade_type2(s, weight, 0.0, None, Fstar, V, Kd, fade)
    before = lost_rate(s, Fstar + Kd * V)
    after = lost_rate(s, Fstar + fade + Kd * V)
    assert after == pytest.approx((1.0 - weight) * before, abs=1e-12)
    assert np.all(fade[3:] == 0.0) and np.allclose(np.cross(fade[:3], s.axis), 0.0)
