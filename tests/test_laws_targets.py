"""laws.targets: the hand-over weight ``blend_weight`` and the Type 2 direction target
``type2_target`` (Chang & Khatib 1995, §4.1), as functions of their arguments."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from drake_singular.laws.targets import blend_weight, type2_target

EPS, BETA = 0.04, 0.5  # m, the PUMA elbow's ε and the default β
H = 1e-7  # m, step of the difference quotients


# ------------------------------------------------------------------------ blend_weight
@pytest.mark.parametrize("s", [EPS, 1.5 * EPS, 1.0, -EPS, -2.0 * EPS])
def test_blend_weight_is_0_outside_the_neighbourhood(s):
    assert blend_weight(s, EPS, BETA) == 0.0


@pytest.mark.parametrize("s", [0.0, BETA * EPS, -BETA * EPS, 0.3 * BETA * EPS, -1e-12])
def test_blend_weight_is_1_inside_the_core(s):
    assert blend_weight(s, EPS, BETA) == 1.0


def test_blend_weight_is_c1_at_both_ends():
    def w(s):
        return blend_weight(s, EPS, BETA)

    for end, value in ((EPS, 0.0), (BETA * EPS, 1.0)):
        # continuous: the value next to the end tends to the value at it (w − w_end = O(h²))
        for side in (-1.0, 1.0):
            assert abs(w(end + side * H) - value) <= 3.0 * (H / ((1 - BETA) * EPS)) ** 2
        # the one-sided slopes both vanish at the end (the smoothstep starts flat): the
        # difference quotients are O(h), 3h/((1 − β)ε)², 1e-5 of the largest slope
        bound = 3.0 * (1 + 1e-6) * H / ((1 - BETA) * EPS) ** 2
        left = (w(end) - w(end - H)) / H
        right = (w(end + H) - w(end)) / H
        assert abs(left) <= bound and abs(right) <= bound
    # between: the smoothstep's slope, largest (1.5 / ((1 − β) ε)) in the middle
    mid = 0.5 * (1 + BETA) * EPS
    assert w(mid) == pytest.approx(0.5, abs=1e-15)
    slope = (w(mid + H) - w(mid - H)) / (2 * H)
    assert slope == pytest.approx(-1.5 / ((1 - BETA) * EPS), rel=1e-6)


def test_blend_weight_is_monotone_and_symmetric():
    s = np.linspace(0.0, 1.2 * EPS, 2001)
    w = np.array([blend_weight(x, EPS, BETA) for x in s])
    assert np.all(np.diff(w) <= 0.0)  # non-increasing in |s|
    assert np.all((w >= 0.0) & (w <= 1.0))
    for x in s:
        assert blend_weight(-x, EPS, BETA) == blend_weight(x, EPS, BETA)


# ------------------------------------------------------------------------ type2_target
TURN_SPEED = 0.05  # rad/s (or m/s): the gate is open above 2× this demand
MAX_STEP = 2e-3  # rad per call (max_turn_rate · dt)


def _unit(x):
    x = np.asarray(x, float)
    return x / np.linalg.norm(x)


def _angle(a, b):
    return math.atan2(np.linalg.norm(np.cross(a, b)), float(a @ b))


@pytest.fixture(scope="module")
def wrist(puma, configs):
    """The PUMA's wrist singularity (Type 2, rotational) at its exact lock."""
    q = configs["wrist"][0]
    s = {x.name: x for x in puma.model.analyze(puma.plant, puma.set(q), np.zeros(6))}
    assert s["wrist"].type == 2 and s["wrist"].turn_axis is not None
    return s["wrist"]


def _held_near(c, angle=0.1):
    """A unit vector ``angle`` rad from c."""
    other = np.cross(c, [1.0, 0.0, 0.0] if abs(c[0]) < 0.9 else [0.0, 1.0, 0.0])
    return math.cos(angle) * c + math.sin(angle) * _unit(other)


@pytest.mark.parametrize("without_turn_axis", [False, True])
def test_type2_holds_the_held_direction_without_demand(wrist, without_turn_axis):
    s = dataclasses.replace(wrist, turn_axis=None) if without_turn_axis else wrist
    held = _held_near(s.axis)
    for demand in (np.zeros(3), 0.9 * TURN_SPEED * _unit([1.0, 2.0, 3.0])):  # below the gate
        target, alpha, d_perp = type2_target(s, held, demand, TURN_SPEED, MAX_STEP)
        np.testing.assert_array_equal(target, held)
        assert alpha == 0.0 and d_perp is None
    # the held direction is taken on the side of c; with none held yet, c itself
    target, _, _ = type2_target(s, -held, np.zeros(3), TURN_SPEED, MAX_STEP)
    np.testing.assert_array_equal(target, held)
    target, _, _ = type2_target(s, np.zeros(3), np.zeros(3), TURN_SPEED, MAX_STEP)
    np.testing.assert_array_equal(target, s.axis)


@pytest.mark.parametrize("without_turn_axis", [False, True])
def test_type2_turns_perpendicular_to_a_demand_above_the_gate(wrist, without_turn_axis):
    s = dataclasses.replace(wrist, turn_axis=None) if without_turn_axis else wrist
    c = s.axis
    # a demand of 3× the turn speed, mostly along c (|cos| = 0.8 > 0.2: fully turning)
    d = _unit(0.8 * c + 0.6 * _unit(np.cross(c, [0.3, -0.5, 0.8])))
    demand = 3.0 * TURN_SPEED * d
    held = _held_near(c, 0.05)
    for _ in range(2000):
        target, alpha, d_perp = type2_target(s, held, demand, TURN_SPEED, MAX_STEP)
        assert alpha == 1.0
        assert _angle(held, target) <= MAX_STEP * (1 + 1e-9)
        held = target
    assert abs(held @ d) < 1e-9  # ⟂ the demanded motion: the demand is no longer blocked
    np.testing.assert_allclose(d_perp, _unit(d - (d @ c) * c), atol=1e-12)


def test_type2_never_steps_more_than_max_step_and_stays_unit(wrist):
    rng = np.random.default_rng(1995)
    c = wrist.axis
    for _ in range(500):
        held = _unit(rng.normal(size=3))
        if held @ c < 0:
            held = -held
        demand = rng.normal(size=3) * rng.uniform(0.0, 5.0 * TURN_SPEED)
        step = rng.uniform(1e-4, 0.5)
        for s in (wrist, dataclasses.replace(wrist, turn_axis=None)):
            target, alpha, _ = type2_target(s, held, demand, TURN_SPEED, step)
            assert np.all(np.isfinite(target)) and 0.0 <= alpha <= 1.0
            assert np.linalg.norm(target) == pytest.approx(1.0, abs=1e-12)
            assert _angle(held, target) <= step * (1 + 1e-9)


def test_type2_gate_is_a_smoothstep_in_the_demand(wrist):
    c = wrist.axis
    d = _unit(0.8 * c + 0.6 * _unit(np.cross(c, [0.3, -0.5, 0.8])))
    held = _held_near(c)
    scale = np.linspace(0.0, 3.0, 3001) * TURN_SPEED  # |demand|
    alpha = np.array([type2_target(wrist, held, k * d, TURN_SPEED, MAX_STEP)[1] for k in scale])
    x = np.clip(scale / TURN_SPEED - 1.0, 0.0, 1.0)
    np.testing.assert_allclose(alpha, x * x * (3 - 2 * x), rtol=0, atol=1e-12)
    assert np.all(alpha[scale <= TURN_SPEED] == 0.0) and np.all(
        alpha[scale >= 2 * TURN_SPEED] == 1.0
    )
    assert np.all(np.diff(alpha) >= 0.0)
    # C¹: no step in value, slope bounded by the smoothstep's 1.5 / turn_speed
    dk = scale[1] - scale[0]
    assert np.max(np.abs(np.diff(alpha))) <= 1.5 / TURN_SPEED * dk * (1 + 1e-9)


def _elbow_like(measure: float):
    from drake_singular.singularities import TRANSLATIONAL, Singularity

    return Singularity(
        name="elbow", type=1, measure=measure, gradient=np.array([0.0, 0.4, 0.1, 0, 0, 0]),
        epsilon=0.04, direction=np.r_[0, 0, 0, 1.0, 0, 0], kind=TRANSLATIONAL, measure_bias=0.0,
    )  # fmt: skip


def test_a_mapped_target_crossing_the_reach_sphere_fades_its_feedforward_in_time():
    """The elbow's map s_d = √(k·d) (d: distance to the reach sphere) for a desired point
    that reaches the sphere at speed v: in the last ticks s_d drops by millimetres, and
    beyond the sphere the map gives (0, 0, 0). The feedforward (ṡ_d, s̈_d) fades with the
    time to the lock, |s_d|/|ṡ_d|, so it changes by a few % of its clip per tick instead of
    dropping from the clip to 0 at once."""
    from drake_singular.laws.targets import signed_type1_target
    from drake_singular.laws.tracking import ControllerGains

    gains, k, v, dt = ControllerGains(), 0.1, 0.28, 1e-3  # m, m/s, s
    t_cross = 0.02
    out = []
    for t in np.arange(0.0, 0.03, dt):
        d = v * (t_cross - t)
        if d <= 0.0:
            tgt = (0.0, 0.0, 0.0)
        else:
            s = math.sqrt(k * d)
            tgt = (s, -k * v / (2 * s), -((k * v) ** 2) / (4 * s**3))
        out.append(signed_type1_target(_elbow_like(-0.012), tgt, gains, {}, mapped=True))
    ff = np.array([(o[1], o[2]) for o in out])
    cmd = gains.kd_measure * ff[:, 0] + ff[:, 1]  # the feedforward part of the task's s̈
    steps = np.abs(np.diff(cmd))
    unfaded = [signed_type1_target(_elbow_like(-0.012), (0.0059, -3.26, -2170.0), gains, {})]
    clip = gains.kd_measure * abs(unfaded[0][1]) + abs(unfaded[0][2])
    assert steps.max() < 0.25 * clip  # 1/s²: no drop from the clip to 0 in one tick
    assert abs(cmd[-1]) == 0.0 and abs(cmd[0]) > 0.5 * clip  # full far away, 0 beyond


def test_only_a_mapped_target_approaching_the_lock_is_time_faded():
    from drake_singular.laws.targets import signed_type1_target
    from drake_singular.laws.tracking import ControllerGains

    gains = ControllerGains()
    approach = (0.006, -0.5, -20.0)  # 12 ms from the lock
    a = signed_type1_target(_elbow_like(0.008), approach, gains, {}, mapped=False)
    b = signed_type1_target(_elbow_like(0.008), approach, gains, {}, mapped=True)
    assert abs(b[1]) == pytest.approx(abs(a[1]) * 0.5 * gains.kd_measure * 0.006 / 0.5)
    leave = (0.03, 0.05, 2.0)  # far enough out that the leaving bound does not act
    c = signed_type1_target(_elbow_like(0.008), leave, gains, {}, mapped=False)
    d = signed_type1_target(_elbow_like(0.008), leave, gains, {}, mapped=True)
    assert c == d  # leaving: not faded (it tripled exact-start exits' tracking error)


def test_a_mapped_target_leaves_the_lock_no_faster_than_from_rest():
    """Leaving, a mapped target's ṡ_d is at most √(2 a_max |s_d|) (a_max = max_measure_accel
    |∇s|, m/s²): a target back in reach at speed (s_d ∝ √(distance), its rate unbounded at
    the lock) starts ṡ_d at a third of the clip and raises it by less than 8 % of it a
    tick, where the map's clipped rate went from 0 to the clip at once; rate control is not
    bounded."""
    from drake_singular.laws.targets import signed_type1_target
    from drake_singular.laws.tracking import ControllerGains

    gains, k, v, dt = ControllerGains(), 0.1, 0.28, 1e-3  # m, m/s, s
    s_el = _elbow_like(0.0)
    a_max = gains.max_measure_accel * float(np.linalg.norm(s_el.gradient))
    clip = gains.max_measure_rate * float(np.linalg.norm(s_el.gradient))
    rates = [0.0]
    for t in np.arange(dt, 0.1, dt):  # back in reach at t = 0, leaving at v
        s = math.sqrt(k * v * t)
        tgt = (s, k * v / (2 * s), -((k * v) ** 2) / (4 * s**3))
        out = signed_type1_target(_elbow_like(0.0), tgt, gains, {}, mapped=True)
        assert 0.0 < out[1] <= math.sqrt(2.0 * a_max * s) + 1e-15
        rates.append(out[1])
        free = signed_type1_target(_elbow_like(0.0), tgt, gains, {}, mapped=False)
        assert free[1] == pytest.approx(min(tgt[1], clip), rel=1e-12)
    # the first tick out: s_d is already √(k v dt) = 5.3 mm (the map's own step); the rate
    # it may have there is 36 % of the clip, which the map's clipped rate (2.6 m/s) took
    first = signed_type1_target(_elbow_like(0.0), (rates[1], 10.0, 0.0), gains, {})
    assert first[1] == pytest.approx(clip)
    assert rates[1] < 0.4 * clip
    steps = np.diff(rates[1:])  # then ∝ t^(-3/4) dt while bounded: 7 % of the clip, shrinking
    assert np.max(np.abs(steps)) == abs(steps[0]) < 0.08 * clip


# -------------------------------------------------------------------- induced_rotation
EPS_WRIST = 0.1  # the PUMA wrist's ε (its measure is sin q5)


def test_induced_rotation_counts_the_joints_that_rotate_the_hand_along_c():
    """Σ wⱼ ẑⱼ q̇ⱼ: a joint whose axis leans out of the plane ⟂ c by no more than the
    measure adds nothing, one leaning ε further its whole rotation, a zero column (a
    prismatic joint) nothing; wⱼ is C¹ in the lean."""
    from drake_singular.laws.targets import induced_rotation

    lean = 0.07  # |measure|: the wrist's own axes lean out so far
    c = np.array([0.0, 0.0, 1.0])
    perp = np.array([0.6, 0.8, 0.0])  # ⟂ c
    own = np.array([math.sqrt(1 - lean**2), 0.0, lean])  # the wrist's own, |cos| = lean
    tilted = np.array([0.0, math.sqrt(1 - 0.3**2), 0.3])  # |cos| = 0.3 ≥ lean + ε
    J_w = np.column_stack([perp, own, 2.0 * tilted, np.zeros(3)])  # norms 1, 1, 2, 0
    v = np.array([1.5, 2.5, -0.7, 4.0])  # rad/s (m/s for the prismatic fourth)
    got = induced_rotation(c, J_w, v, lean, EPS_WRIST)
    np.testing.assert_allclose(got, -0.7 * 2.0 * tilted, rtol=0, atol=1e-15)
    rest = induced_rotation(c, J_w[:, [0, 1, 3]], v[[0, 1, 3]], lean, EPS_WRIST)
    assert np.linalg.norm(rest) < 1e-15

    def weight(cos):  # the share of a unit axis at |c·ẑ| = cos
        axis = np.array([math.sqrt(1 - cos**2), 0.0, cos])
        return induced_rotation(c, axis.reshape(3, 1), np.ones(1), lean, EPS_WRIST)[2] / cos

    h = 1e-7
    for edge, value in ((lean, 0.0), (lean + EPS_WRIST, 1.0)):
        for side in (-1.0, 1.0):  # continuous, and flat at both ends (O(h²) away)
            assert abs(weight(edge + side * h) - value) <= 3.0 * (h / EPS_WRIST) ** 2 + 1e-12
    assert weight(lean + 0.5 * EPS_WRIST) == pytest.approx(0.5, abs=1e-12)


def test_near_the_wrist_lock_the_induced_rotation_is_the_arms(puma):
    """PUMA with |q5| < ε: the wrist's axes lean out of the plane ⟂ its lost direction c
    by |sin q5|, its measure, so its own rates induce nothing; the arm's induce the hand
    rotation they give (the part along c the wrist cannot take back without turning c)."""
    from drake_singular.laws.targets import induced_rotation
    from drake_singular.opspace import eval_opspace_terms

    rng = np.random.default_rng(3)
    full = 0
    for q5 in (0.0, 0.05, -0.09):
        for _ in range(6):
            q = rng.uniform(-1.0, 1.0, 6)
            q[4] = q5
            ctx = puma.context(q, np.zeros(6))
            J = eval_opspace_terms(puma.plant, ctx, puma.frame).J
            wrist = {s.name: s for s in puma.model.analyze(puma.plant, ctx, np.zeros(6))}["wrist"]
            c, lean, eps = wrist.axis, abs(wrist.measure), wrist.epsilon
            assert lean == pytest.approx(abs(math.sin(q5)), abs=1e-12)
            assert np.max(np.abs(c @ J[:3, 3:])) <= lean + 1e-12
            wrist_only = np.r_[np.zeros(3), rng.standard_normal(3)]
            assert np.linalg.norm(induced_rotation(c, J[:3], wrist_only, lean, eps)) < 1e-9
            v = np.r_[rng.standard_normal(3), np.zeros(3)]
            if np.min(np.abs(c @ J[:3, :3])) >= lean + eps:  # every arm axis counts fully
                got = induced_rotation(c, J[:3], v, lean, eps)
                np.testing.assert_allclose(got, J[:3] @ v, rtol=0, atol=1e-12)
                full += 1
    assert full >= 4


def test_a_mapped_target_starting_to_move_raises_its_acceleration_at_bounded_jerk():
    """Near the lock the map's s̈_d = k a / (2 s) (+ a v² term) has a gain k/(2s) on the
    desired point's acceleration a: a min-jerk start towards the lock from 16 mm inside
    (a = 60 d t/T³) took s̈_d to its clip in the first tick. Bounded by √(a_max k_d |ṡ_d|),
    it rises as √t from 0, by 12 % of the clip or less a tick (unbounded: 72 % in the first);
    rate control is not bounded."""
    from drake_singular.laws.targets import signed_type1_target
    from drake_singular.laws.tracking import ControllerGains

    gains, k, s0, d, T, dt = ControllerGains(), 1.7, 0.0158, 0.2, 0.48, 1e-3
    el = _elbow_like(s0)
    a_max = gains.max_measure_accel * float(np.linalg.norm(el.gradient))
    acc, free_acc = [0.0], [0.0]
    for t in np.arange(dt, 0.02, dt):
        v, a = 30 * d * t**2 / T**3, 60 * d * t / T**3  # toward the lock (s_d falls)
        tgt = (s0, -k * v / (2 * s0), -k * a / (2 * s0) - (k * v) ** 2 / (4 * s0**3))
        out = signed_type1_target(el, tgt, gains, {}, mapped=True)
        assert abs(out[2]) <= math.sqrt(a_max * gains.kd_measure * abs(out[1])) + 1e-12
        acc.append(out[2])
        free = signed_type1_target(el, tgt, gains, {}, mapped=False)
        assert free[2] == pytest.approx(max(tgt[2], -a_max), rel=1e-12)
        free_acc.append(free[2])
    assert free_acc[1] < -0.5 * a_max and free_acc[-1] == pytest.approx(-a_max)
    assert abs(acc[1]) < 0.2 * abs(free_acc[1])  # the first tick's step: 12 % of the clip
    assert np.max(np.abs(np.diff(acc))) < 0.15 * a_max
