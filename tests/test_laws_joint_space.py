"""The joint-space levels of the hierarchy (laws/joint_space.py and the law's use of
them): joint position limits at the top, the velocity-limit scaling of the command, the
null-space posture at the bottom; their checks; the compiled tick's hand-over to the
numpy law when one of them acts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _compiled import Pair
from pydrake.math import RigidTransform, RollPitchYaw

from drake_singular.errors import ConfigurationError, InputPortError
from drake_singular.kernels.joint_space import command_speed_ratio
from drake_singular.laws.chang_khatib import StrategyConfig, singularity_torques
from drake_singular.laws.joint_space import (
    DEFAULT_LIMIT_BUFFER,
    JointLimits,
    PostureTask,
    VelocityLimits,
    kept_rows_map,
    limit_weights,
    measure_rate_scale,
    soft_ratio,
    speed_bounds,
    speed_brake_torques,
    speed_guard_speeds,
    speed_scale,
)
from drake_singular.opspace import eval_opspace_terms
from drake_singular.robots import get_robot
from drake_singular.systems.controller import SingularityController, effort_limits_of

DEG = math.pi / 180


@pytest.fixture(scope="module")
def iiwa():
    spec = get_robot("iiwa14")
    plant = spec.make_plant()
    return plant, spec.operational_frame(plant)


def _terms(plant, frame, q, v):
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    return eval_opspace_terms(plant, ctx, frame), ctx


# -- the configuration objects refuse bad values, naming them ---------------------------------


def test_joint_limits_refuse_bad_values():
    with pytest.raises(ValueError, match=r"joint 1 has lower 2\.0 > upper 1\.0"):
        JointLimits([-1.0, 2.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="lower has NaN"):
        JointLimits([float("nan"), 0.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="upper must have 2 values, got 3"):
        JointLimits([-1.0, -1.0], [1.0, 1.0, 1.0])
    for bad in (0.0, -0.1, float("nan"), "5"):
        with pytest.raises(ValueError, match="JointLimits.buffer"):
            JointLimits([-1.0], [1.0], buffer=bad)
    with pytest.raises(ValueError, match="buffer 0.6 rad must be less than half of joint 0"):
        JointLimits([-0.5], [0.5], buffer=0.6)
    with pytest.raises(ValueError, match="JointLimits.kp"):
        JointLimits([-1.0], [1.0], kp=0.0)
    # a joint without limits is fine
    assert JointLimits([-np.inf], [np.inf]).size == 1


def test_velocity_limits_and_posture_refuse_bad_values(puma_plant):
    with pytest.raises(ValueError, match="limits must be > 0"):
        VelocityLimits([1.0, 0.0])
    with pytest.raises(ValueError, match="limits has NaN"):
        VelocityLimits([1.0, float("nan")])
    with pytest.raises(ValueError, match="fraction must be in"):
        VelocityLimits([1.0], fraction=1.5)
    for bad in (0.0, -40.0, float("nan")):
        with pytest.raises(ValueError, match="VelocityLimits.kd"):
            VelocityLimits([1.0], kd=bad)
    with pytest.raises(ValueError, match="VelocityLimits.guard must be True or False, got 1"):
        VelocityLimits([1.0], guard=1)
    for name in ("kp", "kd", "max_speed"):
        with pytest.raises(ValueError, match=f"PostureTask.{name}"):
            PostureTask(**{name: -1.0})
    # the PUMA's file declares no velocity limits: 3 rad/s
    assert np.array_equal(VelocityLimits.from_plant(puma_plant).limits, np.full(6, 3.0))


def test_controller_refuses_bad_joint_space_arguments(iiwa):
    plant, frame = iiwa
    with pytest.raises(ValueError, match=r"nominal_posture must have 7 values \(rad\), got 6"):
        SingularityController(plant, frame, nominal_posture=np.zeros(6))
    with pytest.raises(ValueError, match="nominal_posture has non-finite values"):
        SingularityController(plant, frame, nominal_posture=[0, 0, float("nan"), 0, 0, 0, 0])
    with pytest.raises(ValueError, match="joint_limits must have 7 values"):
        SingularityController(plant, frame, joint_limits=JointLimits([-1.0], [1.0]))
    with pytest.raises(ValueError, match="velocity_limits must have 7 values"):
        SingularityController(plant, frame, velocity_limits=VelocityLimits([1.0]))
    with pytest.raises(ValueError, match="joint_limits must be 'plant', None or a JointLimits"):
        SingularityController(plant, frame, joint_limits="soft")
    with pytest.raises(ValueError, match="posture must be 'auto', None or a PostureTask"):
        SingularityController(plant, frame, posture=3)
    assert issubclass(ConfigurationError, ValueError)


def test_defaults_follow_the_plant(iiwa, puma_plant):
    plant, frame = iiwa
    c = SingularityController(plant, frame)
    cfg = c.law().config
    assert cfg.joint_limits.buffer == DEFAULT_LIMIT_BUFFER
    assert np.array_equal(cfg.joint_limits.upper, plant.GetPositionUpperLimits())
    assert np.allclose(cfg.velocity_limits.limits[3], 75 * DEG, atol=1e-5)  # q4: 75°/s
    assert cfg.posture is not None  # redundant for the 6-D task
    assert c.HasInputPort("nominal_posture")
    puma = SingularityController(puma_plant, puma_plant.GetFrameByName("link6"))
    assert puma.law().config.posture is None  # no null space outside singularities
    assert not puma.HasInputPort("nominal_posture")
    assert getattr(puma.law(), "compiled", False)  # limits on, still the compiled tick
    off = SingularityController(plant, frame, joint_limits=None, velocity_limits=None, posture=None)
    assert off.law().config.joint_limits is None and not off.HasInputPort("nominal_posture")


# -- the pure functions -----------------------------------------------------------------------


def test_limit_weights_are_c1_and_saturate():
    lim = JointLimits([-1.0], [1.0], buffer=0.1)
    d = np.linspace(-0.02, 0.15, 3401)  # distance to the lower limit
    w = np.array([limit_weights(np.array([-1.0 + x]), lim)[0] for x in d])
    assert np.all(w[d >= 0.1] == 0.0) and np.all(w[d <= 0.05] == 1.0)
    slope = np.diff(w) / np.diff(d)
    assert np.max(np.abs(np.diff(slope))) < 0.2  # C¹: no jump in the slope (max 30/rad)
    assert np.max(np.abs(slope)) <= 1.5 / 0.05 + 1e-9  # smoothstep slope 1.5/width


def test_speed_bounds_keep_a_joint_below_its_guard_speed():
    vel = VelocityLimits([3.0], kd=40.0)  # commands scaled to 2.7 rad/s, guard at 2.85
    cap, kd = 2.85, 40.0
    assert speed_guard_speeds(vel) == pytest.approx([cap])
    v = np.linspace(-3.2, 3.2, 6401)
    lo, hi = speed_bounds(v, vel)  # the one limit broadcast over the speeds
    assert np.allclose(lo, -hi[::-1], rtol=0, atol=1e-9)  # the same bound for −q̇
    # 0 at the guard speed; above it the joint is brought back at rate kd
    assert speed_bounds(np.array([cap]), vel)[1][0] == pytest.approx(0.0, abs=1e-12)
    above = v > cap
    assert np.allclose(hi[above], kd * (cap - v[above]))
    # never below the exponential approach kd·x (x = cap − q̇) within 1.8 cap of it: the
    # guard binds later than a linear barrier would
    x = cap - v
    near = (x >= 0) & (x <= 1.8 * cap)
    assert np.all(hi[near] >= kd * x[near] - 1e-9)
    # continuous, with a finite slope at the guard speed (10 kd)
    slope = np.diff(hi) / np.diff(v)
    assert np.max(np.abs(slope)) <= 10 * kd * (1 + 1e-3)
    # a joint accelerated at the bound approaches the guard speed and does not cross it,
    # its acceleration falling at no more than the jerk kd²·cap (rad/s³)
    q_dot, dt, accels = 0.0, 1e-3, []
    for _ in range(3000):
        accels.append(speed_bounds(np.array([q_dot]), vel)[1][0])
        q_dot += dt * accels[-1]
    assert cap - 0.01 < q_dot <= cap
    assert np.max(np.abs(np.diff(accels))) / dt <= kd**2 * cap * (1 + 1e-6)


def test_speed_brake_moves_only_the_bound_joints_onto_their_bounds(iiwa):
    """The joints' own brake: a joint accelerated past its bound is brought onto it by
    torques on the bound joints alone (those it pushes past theirs join), the least change
    in the metric of A; within the bounds it changes nothing."""
    plant, _ = iiwa
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, np.array([0.3, 0.5, 0.2, -1.8, 0.1, 0.85, 0.2]))
    A = plant.CalcMassMatrix(ctx)
    b = np.zeros(7)
    vel = VelocityLimits.from_plant(plant)
    v = 0.9 * speed_guard_speeds(vel) * np.array([1, 0, 0, 0, 0, 0, -1])  # q1, q7 fast
    lo, hi = speed_bounds(v, vel)
    qdd = np.array([1.2 * hi[0], 0.0, 0.0, 0.0, 0.0, 0.0, 1.5 * lo[6]])  # both too hard
    tau = A @ qdd
    out = speed_brake_torques(A, b, tau, v, vel)
    got = np.linalg.solve(A, out - b)
    assert got[0] == pytest.approx(hi[0], rel=1e-9) and got[6] == pytest.approx(lo[6], rel=1e-9)
    assert np.all(got >= lo - 1e-9) and np.all(got <= hi + 1e-9)
    assert np.array_equal((out - tau)[1:6], np.zeros(5))  # only the bound joints' torques
    # the least change: any other change with the same two accelerations costs more
    d = out - tau
    Ainv = np.linalg.inv(A)
    rng = np.random.default_rng(2)
    for _ in range(20):
        dq = np.linalg.solve(A, d) + np.r_[0, rng.standard_normal(5), 0]
        alt = A @ dq
        assert alt @ Ainv @ alt >= d @ Ainv @ d - 1e-9
    within = A @ (0.5 * np.clip(qdd, lo, hi))
    assert np.array_equal(speed_brake_torques(A, b, within, v, vel), within)


def test_kept_rows_map_fades_to_the_projector():
    rng = np.random.default_rng(3)
    dirs = [np.r_[rng.standard_normal(3), 0, 0, 0] for _ in range(2)]
    dirs = [d / np.linalg.norm(d) for d in dirs]
    P = kept_rows_map(dirs, [1.0, 1.0])
    assert np.allclose(P @ P, P, atol=1e-12) and np.allclose(P @ dirs[0], 0, atol=1e-12)
    assert np.allclose(kept_rows_map(dirs, [0.0, 0.0]), np.eye(6))
    a, b = kept_rows_map(dirs, [0.5, 0.3]), kept_rows_map(dirs, [0.5 + 1e-7, 0.3])
    assert np.max(np.abs(a - b)) < 1e-6  # continuous in the weights


def test_speed_scale_keeps_the_joint_rates_within_the_limits(puma):
    rng = np.random.default_rng(7)
    lim = VelocityLimits(np.full(6, 3.0), fraction=0.9, damping=1e-3)
    scaled = 0
    for _ in range(200):
        q = rng.uniform(-2, 2, 6)
        J = puma.J(q)
        V = rng.standard_normal(6) * rng.uniform(0.1, 5.0)
        s = speed_scale(J, V, [], lim)
        dls = J.T @ np.linalg.solve(J @ J.T + 1e-6 * np.eye(6), V)
        rho = np.max(np.abs(dls)) / 3.0  # the unscaled rates' ratio to the limit
        qdot = s * dls
        assert np.max(np.abs(qdot)) < 2.85  # rad/s: below the guard speed, always
        if rho <= 0.9:
            assert s == 1.0  # within fraction·limit: the command is not touched
        else:
            scaled += 1
            # the largest rate is the soft ratio of the unscaled one: 0.9 at the knee
            # with slope 1, then towards 0.95 (the guard speeds, (1 + fraction)/2)
            k = soft_ratio(rho, 0.9, 0.95)
            assert np.max(np.abs(qdot)) == pytest.approx(3.0 * k, rel=1e-9)
            assert 0.9 * 3.0 < np.max(np.abs(qdot)) < 0.95 * 3.0
        # the compiled check flags exactly the ticks the scaling changes
        r = command_speed_ratio(np.asfortranarray(J), V, np.zeros((0, 6)), np.zeros(0),
                                np.full(6, 2.7), 1e-3)  # fmt: skip
        assert (r > 1.0) == (s < 1.0)
        assert r == pytest.approx(rho / 0.9, rel=1e-10)
    assert scaled > 20


def test_soft_ratio_is_c1_at_the_knee_and_bounded():
    k, c = 0.9, 0.95
    assert soft_ratio(0.5, k, c) == 0.5
    assert soft_ratio(k, k, c) == k
    h = 1e-7
    slope_right = (soft_ratio(k + h, k, c) - k) / h
    assert slope_right == pytest.approx(1.0, abs=1e-5)  # C¹: no kink where scaling starts
    rho = np.linspace(k, 50.0, 2000)
    out = np.array([soft_ratio(x, k, c) for x in rho])
    assert np.all(np.diff(out) > 0.0) and np.all(out < c)  # increasing, below the ceiling
    assert soft_ratio(1e9, k, c) == pytest.approx(c, abs=1e-9)
    assert soft_ratio(2.0, 0.9, 0.9) == 0.9  # knee = ceiling: a hard clip
    # the speed scale it gives is continuous with a continuous slope in the command
    J = np.eye(6)
    lim = VelocityLimits(np.full(6, 1.0), fraction=0.9, damping=1e-9)
    speeds = np.linspace(0.85, 0.95, 401)
    scale = np.array([speed_scale(J, np.r_[x, 0, 0, 0, 0, 0], [], lim) for x in speeds])
    slope = np.diff(scale) / np.diff(speeds)
    assert np.max(np.abs(np.diff(slope))) < 0.05  # largest change of slope between steps


def test_measure_rate_scale():
    lim = VelocityLimits(np.array([1.0, 2.0]), fraction=1.0)
    grad = np.array([0.5, 0.0])
    # rate 1 along this gradient asks q̇₀ = 1·0.5/0.25 = 2 rad/s: halved
    assert measure_rate_scale(grad, 1.0, lim) == pytest.approx(0.5)
    assert measure_rate_scale(grad, 0.1, lim) == 1.0
    assert measure_rate_scale(np.zeros(2), 5.0, lim) == 1.0


def test_measure_rate_scale_is_soft_and_the_kernels_agree():
    """Beyond ``fraction``·limit the Type 1 rate's joint rates approach the guard speeds
    C¹ (as the command's, :func:`soft_ratio`), not a clip at ``fraction``·limit; the
    numeric kernels' bound (``coupled.rate_limited``) gives the same bits."""
    from drake_singular.kernels.coupled import CFG_RATE_LIMITS, rate_limited

    limits = np.array([1.0, 2.0, 1.5])
    lim = VelocityLimits(limits, fraction=0.9)
    grad = np.array([0.5, 0.2, -0.1])
    g2 = float(grad @ grad)
    rates = np.linspace(0.4, 0.8, 4001)  # s per second; the knee is at 0.54
    out = []
    cfg = np.r_[np.zeros(CFG_RATE_LIMITS), limits, 0.9]
    for r in rates:
        k = measure_rate_scale(grad, r, lim)
        rho = float(np.max(r * np.abs(grad) / g2 / limits))  # unscaled, to the limit
        if rho <= 0.9:
            assert k == 1.0
        else:
            assert k * rho == pytest.approx(soft_ratio(rho, 0.9, 0.95), rel=1e-12)
            assert 0.9 < k * rho < 0.95  # between fraction·limit and the guard speed
        acc = 3.0 * r
        sd, sdd = rate_limited(grad, r, acc, cfg)
        assert sd == k * r and sdd == k * k * acc  # bit for bit
        out.append(k * r)
    slope = np.diff(out) / np.diff(rates)
    assert np.max(np.abs(np.diff(slope))) < 0.01  # no kink (a clip: 1 in one step)


# -- the levels in the law --------------------------------------------------------------------


def _law_tick(plant, frame, q, v, config, *, X_d=None, V_d=None, q_nominal=None):
    terms, _ = _terms(plant, frame, q, v)
    X_d = terms.X_WE if X_d is None else X_d
    V_d = np.zeros(6) if V_d is None else V_d
    return singularity_torques(
        terms, v, [], X_d, V_d, np.zeros(6), np.zeros((0, 3)), config,
        lambda *a: None, np.full(plant.num_velocities(), 1e6), q_nominal=q_nominal,
    ), terms  # fmt: skip


def test_limit_level_realizes_its_acceleration_at_the_top(iiwa):
    plant, frame = iiwa
    lim = JointLimits.from_plant(plant)
    q = np.array([0.3, 0.5, 0.2, -1.8, 0.1, 0.85, lim.upper[6] - 0.01])  # q7 1 cm·rad from it
    v = np.array([0.1, -0.2, 0.1, 0.05, 0.0, 0.1, 0.4])
    cfg = StrategyConfig(joint_limits=lim)
    r, terms = _law_tick(plant, frame, q, v, cfg)
    vdot = np.linalg.solve(terms.A, r.tau - terms.g - terms.b)
    edge = lim.upper[6] - lim.buffer
    want = lim.kp * (edge - q[6]) - lim.kd * v[6]  # rad/s²: back towards the buffer's edge
    assert vdot[6] == pytest.approx(want, rel=1e-8)
    # and the 6-D task below it is still realized (redundancy): J v̇ + J̇v = F*
    e_free = np.linalg.norm(terms.J @ vdot + terms.Jdotv - (-40.0 * terms.V_WE))
    assert e_free < 1e-6


def test_limit_level_hands_over_without_a_step(iiwa):
    plant, frame = iiwa
    lim = JointLimits.from_plant(plant)
    v = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.8])
    cfg = StrategyConfig(joint_limits=lim)
    taus = []
    for d in np.linspace(1.2 * lim.buffer, 0.3 * lim.buffer, 400):  # into the buffer
        q = np.array([0.0, 0.5, 0.0, -1.8, 0.0, 0.85, lim.upper[6] - d])
        taus.append(_law_tick(plant, frame, q, v, cfg)[0].tau)
    steps = np.abs(np.diff(np.array(taus), axis=0)) / effort_limits_of(plant)
    # 0.2 mrad apart: a step is a few 1e-4 of a limit at most (the torque is continuous)
    assert steps.max() < 2e-3


def test_speed_guard_decelerates_a_fast_joint_at_the_top(iiwa):
    """A joint above its guard speed that the tick slows more gently than at the guard's
    rate k_d gets q̈ᵢ = −k_d(q̇ᵢ − cap) at the top of the hierarchy, whatever the task
    asks; the 6-D task below it is still realized (redundancy: the hierarchy is solved
    again below the joint, the excess acceleration being well past the phase-in)."""
    plant, frame = iiwa
    vel = VelocityLimits.from_plant(plant, kd=100.0)  # faster than the task's 40/s
    q = np.array([0.3, 0.5, 0.2, -1.8, 0.1, 0.85, 0.2])
    v = np.array([0.1, -0.2, 0.1, 0.05, 0.0, 0.1, 0.0])
    cap = speed_guard_speeds(vel)[6]  # halfway between 90 % of the limit and the limit
    v[6] = -1.2 * vel.limits[6]  # moving in −q7, past its limit (pushed there)
    terms, _ = _terms(plant, frame, q, v)
    V_d = v[6] * terms.J[:, 6]  # asked to go on (scaled to the cap)
    unguarded = StrategyConfig(velocity_limits=VelocityLimits.from_plant(plant, guard=False))
    free, _ = _law_tick(plant, frame, q, v, unguarded, V_d=V_d)
    r, _ = _law_tick(plant, frame, q, v, StrategyConfig(velocity_limits=vel), V_d=V_d)
    vdot_free = np.linalg.solve(terms.A, free.tau - terms.g - terms.b)
    vdot = np.linalg.solve(terms.A, r.tau - terms.g - terms.b)
    want = -vel.kd * (v[6] + cap)  # rad/s²: > 0, slowing q7 back to −cap
    assert vdot_free[6] < want  # the task alone slows it less
    assert want > 0 and vdot[6] == pytest.approx(want, rel=1e-8)
    lo, hi = speed_bounds(v, vel)
    assert np.all(vdot >= lo - 1e-9) and np.all(vdot <= hi + 1e-9)
    # the 6-D task (the command's scaled PD) below it: realized as without the guard
    e_task = terms.J @ (vdot - vdot_free)
    assert np.linalg.norm(e_task) < 1e-6
    # within the bounds the guard is off: the tick equals the one without velocity limits
    v[6] = 0.9 * cap
    on, _ = _law_tick(plant, frame, q, v, StrategyConfig(velocity_limits=vel))
    off, _ = _law_tick(plant, frame, q, v, StrategyConfig())
    assert np.array_equal(on.tau, off.tau)


def test_speed_guard_takes_the_bound_where_the_tick_reaches_it(iiwa):
    """Swept through the speed where the tick's acceleration of a joint meets its bound,
    the guarded acceleration is min(the tick's, the bound) and the torque does not step
    there (the guard's weight used to switch a −k_d(q̇ − cap) task in over 0.15 rad/s,
    taking away up to 100 rad/s² in one or two ticks)."""
    plant, frame = iiwa
    # q7 the only joint the bounds can reach (the others' limits are far), a soft guard
    limits = [100.0] * 6 + [2.0]  # q7's cap: 1.8 rad/s
    guarded = StrategyConfig(velocity_limits=VelocityLimits(limits, kd=5.0))
    free = StrategyConfig(velocity_limits=VelocityLimits(limits, kd=5.0, guard=False))
    q = np.array([0.3, 0.5, 0.2, -1.8, 0.1, 0.85, 0.2])
    terms, _ = _terms(plant, frame, q, np.zeros(7))
    V_d = 1.5 * terms.J[:, 6]  # turn q7 alone at 1.5 rad/s
    speeds = np.linspace(1.2, 1.5, 301)
    taus, bound_side = [], []
    for v7 in speeds:
        v = np.r_[np.zeros(6), v7]
        g, t = _law_tick(plant, frame, q, v, guarded, V_d=V_d)
        u, _ = _law_tick(plant, frame, q, v, free, V_d=V_d)
        a_g = np.linalg.solve(t.A, g.tau - t.g - t.b)[6]
        a_u = np.linalg.solve(t.A, u.tau - t.g - t.b)[6]
        hi = speed_bounds(v, guarded.velocity_limits)[1][6]
        assert a_g == pytest.approx(min(a_u, hi), abs=1e-7)  # rad/s²
        taus.append(g.tau)
        bound_side.append(a_u > hi)
    switch = int(np.argmin(bound_side)) - 1  # the last bound speed
    assert bound_side[0] and not bound_side[-1] and 0 < switch < len(speeds) - 2
    steps = np.abs(np.diff(np.array(taus), axis=0)).max(axis=1)  # N·m per 1 mrad/s
    # across the switch the torque changes no more than within the regimes either side
    assert steps[switch] <= 1.05 * max(steps[switch - 1], steps[switch + 1])


def test_speed_guard_phases_in_a_second_joint_while_the_first_is_bound(iiwa):
    """Swept through the speed where a second joint (q6) reaches its bound while q7 is
    held on its own, both stay within their bounds, q7 on it, and the torque does not
    step where q6 enters (each bound joint enters by its own phase; the 6-D task below
    the two is least-squares on the iiwa's five other joints)."""
    plant, frame = iiwa
    limits = [100.0] * 5 + [2.0, 2.0]  # q6, q7 guard speeds 1.9 rad/s
    vel = VelocityLimits(limits, kd=5.0)
    guarded = StrategyConfig(velocity_limits=vel)
    q = np.array([0.3, 0.5, 0.2, -1.8, 0.1, 0.85, 0.2])
    terms, _ = _terms(plant, frame, q, np.zeros(7))
    V_d = 2.2 * terms.J[:, 6] + 1.5 * terms.J[:, 5]  # turn q7 at 2.2 rad/s, q6 at 1.5
    speeds = np.linspace(1.2, 1.5, 301)
    taus, q6_bound = [], []
    for v6 in speeds:
        v = np.r_[np.zeros(5), v6, 1.55]  # q7 past the speed where its bound binds
        g, t = _law_tick(plant, frame, q, v, guarded, V_d=V_d)
        u, _ = _law_tick(
            plant,
            frame,
            q,
            v,
            StrategyConfig(velocity_limits=VelocityLimits(limits, kd=5.0, guard=False)),
            V_d=V_d,
        )
        a_u = np.linalg.solve(t.A, u.tau - t.g - t.b)
        a_g = np.linalg.solve(t.A, g.tau - t.g - t.b)
        lo, hi = speed_bounds(v, vel)
        assert a_u[6] > hi[6] + 0.1 * 5.0 * 1.9  # q7 fully phased in all along
        assert a_g[6] == pytest.approx(hi[6], abs=1e-7)  # and held on its bound
        assert np.all(a_g <= hi + 1e-7) and np.all(a_g >= lo - 1e-7)  # rad/s²
        taus.append(g.tau)
        q6_bound.append(a_u[5] > hi[5])
    switch = int(np.argmin(q6_bound)) - 1  # the last speed where q6 crosses its bound
    assert q6_bound[0] and not q6_bound[-1] and 0 < switch < len(speeds) - 2
    steps = np.abs(np.diff(np.array(taus), axis=0)).max(axis=1)  # N·m per 1 mrad/s
    assert steps[switch] <= 1.05 * max(steps[switch - 1], steps[switch + 1])


def _sweep_case_metrics(family, **params):
    """The closed-loop metrics of our controller on the first puma_space case of
    ``family`` whose parameters match ``params``."""
    from drake_singular.experiments.sweep.sampling import expand_cases
    from drake_singular.experiments.sweep.spec import load_sweep_spec
    from drake_singular.scenarios.run import run_scenario

    spec = load_sweep_spec("puma_space")
    case = next(
        c
        for c in expand_cases(spec, controllers=["singularity"])
        if c.params["family"] == family and all(c.params[k] == v for k, v in params.items())
    )
    return run_scenario(case.scenario).metrics


def test_speed_guard_second_joint_in_a_wrist_turn_does_not_step():
    """Closed loop, a sweep turn near the wrist lock (wrist_random, sample 11, posture
    down) in which q6 reaches its guard speed and q4 follows three ticks later: when the
    guard solved the hierarchy again with both at the top from the tick q4 crossed, its
    torque stepped by 5.7 % of q4's limit; phased in joint by joint, it stays within
    the sweep's 5 %, and the speed within the limits."""
    m = _sweep_case_metrics("wrist_random", sample=11, posture="down")
    assert m["max_torque_step_ratio"] <= 0.05
    assert m["max_joint_speed_rad_s"] <= 2.86  # rad/s: the guard speed (2.85) and a tick


def test_speed_guard_below_a_bound_elbow_has_no_spike():
    """Closed loop, a sweep over-reach (elbow_overreach, sample 18, posture up) that
    brings q3 to its speed bound while the elbow's measure task, which only q3 moves,
    is on: solved below the bound q3 that task's mobility is rounding (1e-17) and its
    exact inverse gave 1e18 N·m, a tick at the torque limits on every joint (a step of
    140 % of a limit). Pseudo-inverted below a joint level, the largest step is the
    elbow's own braking (about a third of a limit), and the hand's path orthogonal to
    the lock stays within 4 mm."""
    m = _sweep_case_metrics("elbow_overreach", sample=18, posture="up")
    assert m["max_torque_step_ratio"] <= 0.5
    assert m["max_orthogonal_error_m"] <= 4e-3


def test_speed_guard_bounds_a_fast_turn_about_the_wrists_lost_axis():
    """Closed loop, the sweep's first fast turn about the wrist's lost axis (1.1 rad/s
    from the exact lock): its catch-up drove q4 and q6 to 6.8 rad/s; with the guard
    every joint stays within its 3 rad/s limit, and the position within 2 mm."""
    m = _sweep_case_metrics("wrist_about_fast", posture="up")
    assert m["max_joint_speed_rad_s"] <= 3.0
    assert m["max_orthogonal_error_m"] <= 2e-3 and m["max_position_error_m"] <= 2e-3


def test_posture_level_does_not_disturb_the_task(iiwa):
    plant, frame = iiwa
    rng = np.random.default_rng(11)
    cfg = StrategyConfig(posture=PostureTask())
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, 7)
        v = rng.standard_normal(7) * 0.3
        X_d = RigidTransform(RollPitchYaw(rng.uniform(-0.05, 0.05, 3)), [0.5, 0.1, 0.6])
        q1, q2 = (q + rng.standard_normal(7) * 0.5 for _ in range(2))
        a, terms = _law_tick(plant, frame, q, v, cfg, X_d=X_d, q_nominal=q1)
        b, _ = _law_tick(plant, frame, q, v, cfg, X_d=X_d, q_nominal=q2)
        dvdot = np.linalg.solve(terms.A, a.tau - b.tau)  # rad/s²
        assert np.linalg.norm(dvdot) > 1e-4  # the posture acts ...
        # ... only in the task's dynamically consistent null space: J A⁻¹ Δτ = 0
        assert np.linalg.norm(terms.J @ dvdot) < 1e-9 * np.linalg.norm(dvdot)


def test_velocity_limits_scale_a_fast_command(iiwa):
    plant, frame = iiwa
    vel = VelocityLimits.from_plant(plant)
    q = np.array([0.0, 0.5, 0.0, -1.8, 0.0, 0.85, 0.0])
    v = np.zeros(7)
    terms, _ = _terms(plant, frame, q, v)
    V_d = np.r_[0, 0, 0, 2.0, 0, 0]  # 2 m/s: beyond what the joints allow
    on, _ = _law_tick(plant, frame, q, v, StrategyConfig(velocity_limits=vel), V_d=V_d)
    off, _ = _law_tick(plant, frame, q, v, StrategyConfig(), V_d=V_d)
    acc = [np.linalg.solve(terms.A, r.tau - terms.g - terms.b) for r in (on, off)]
    Va = [terms.J @ a for a in acc]  # task accelerations (v = 0: J̇v = 0)
    # scaled, not clipped per joint: the same direction, smaller
    cos = Va[0] @ Va[1] / (np.linalg.norm(Va[0]) * np.linalg.norm(Va[1]))
    assert cos > 1 - 1e-9 and np.linalg.norm(Va[0]) < 0.5 * np.linalg.norm(Va[1])


# -- the controller: the nominal posture port and the compiled tick's hand-over --------------


def test_nominal_posture_port_is_checked_and_used(iiwa):
    plant, frame = iiwa
    c = SingularityController(plant, frame)
    ctx = c.CreateDefaultContext()
    q = np.array([0.0, 0.5, 0.0, -1.8, 0.0, 0.85, 0.0])
    c.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, np.zeros(7)])
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    X = plant.CalcRelativeTransform(pc, plant.world_frame(), frame)
    c.GetInputPort("X_WE_desired").FixValue(ctx, X)
    c.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    c.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    at_rest = np.array(c.GetOutputPort("actuation").Eval(ctx))  # nominal = current q
    c.GetInputPort("nominal_posture").FixValue(ctx, q + 0.2)
    moved = np.array(c.GetOutputPort("actuation").Eval(ctx))
    assert np.linalg.norm(moved - at_rest) > 1e-3
    c.GetInputPort("nominal_posture").FixValue(ctx, np.full(7, np.nan))
    with pytest.raises(InputPortError, match="nominal_posture"):
        c.GetOutputPort("actuation").Eval(ctx)


def _puma_pair(puma_plant):
    frame = puma_plant.GetFrameByName("link6")
    return Pair(lambda law: SingularityController(puma_plant, frame, law=law))


def test_compiled_tick_hands_limit_and_speed_ticks_to_the_numpy_law(puma_plant):
    pair = _puma_pair(puma_plant)
    lo = puma_plant.GetPositionLowerLimits()
    frame = puma_plant.GetFrameByName("link6")
    ctx = puma_plant.CreateDefaultContext()
    cases = 0
    for d in (0.2 * DEFAULT_LIMIT_BUFFER, 0.7 * DEFAULT_LIMIT_BUFFER, 0.99 * DEFAULT_LIMIT_BUFFER):
        q = np.array([0.0, lo[1] + d, -1.0, 0.3, 0.6, 0.1])  # joint 2 inside its buffer
        puma_plant.SetPositions(ctx, q)
        X = puma_plant.CalcRelativeTransform(ctx, puma_plant.world_frame(), frame)
        x = np.r_[q, 0.1, -0.5, 0.2, 0.0, 0.1, 0.0]
        for V in (np.zeros(6), np.r_[0, 0, 0, 3.0, 0, 0]):  # 3 m/s: scaled to the limits
            a, b = pair.assert_equal(x, X, V, np.zeros(6), np.zeros((3, 3)))
            cases += 1
    # a joint above its speed cap (the guard acts), away from every limit
    q = np.array([0.0, 0.5, -1.0, 0.3, 0.6, 0.1])
    puma_plant.SetPositions(ctx, q)
    X = puma_plant.CalcRelativeTransform(ctx, puma_plant.world_frame(), frame)
    for v4 in (2.0, 2.8, -2.95):
        x = np.r_[q, 0.1, 0.0, 0.0, v4, 0.0, 0.0]
        pair.assert_equal(x, X, np.zeros(6), np.zeros(6), np.zeros((3, 3)))
        cases += 1
    assert cases == 9


def test_compiled_estimate_weights_equal_the_numpy_ones():
    from drake_singular.kernels.joint_space import estimate_weights
    from drake_singular.laws.joint_space import estimate_weight

    m = np.linspace(-0.3, 0.3, 601)
    eps = np.full(m.shape, 0.07)
    got = estimate_weights(m, eps, np.empty(m.shape))
    want = np.array([estimate_weight(x, 0.07) for x in m])
    assert np.allclose(got, want, atol=1e-15)
    assert want[np.abs(m) <= 0.07].min() == 1.0 and want[np.abs(m) >= 0.14].max() == 0.0
