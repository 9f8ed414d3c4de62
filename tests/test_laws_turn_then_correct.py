"""A Type 2 wrist's turn, then correct: the error left along its lost direction, and the
release of what F* withheld while it turned.

``laws.targets.turn_twist`` (how the reduced task's null motion that turns c rotates the
hand along c), ``plane_pinv_rows``, the sense ``type2_target`` turns in with a twist,
``withheld_fraction``, their kernels, and closed loops of sweep rotations that used to end
with their error left along c, or to step their torque where the command stopped.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _singular import analytic, hold_jacobian, null_motion_without_c

from drake_singular.kernels import targets as kt
from drake_singular.laws.targets import plane_pinv_rows, turn_twist, type2_target
from drake_singular.singularities import ROTATIONAL, Singularity

Q = np.array([0.3, 0.6, -1.0, 0.5, 0.0, 0.2])  # rad, a PUMA posture; q5 set per test


def _wrist(puma, q):
    return analytic(puma, q)["wrist"]


@pytest.mark.parametrize("q5", [0.01, 0.05, 0.2, -0.05])
def test_turn_twist_is_the_hand_rotation_of_the_null_motion_that_turns_c(puma, q5):
    """At q5 = σ off the PUMA's wrist lock, move along the null motion n of J without
    its row along c (central differences, h = 1e-6 rad): c turns by δc and the hand
    rotates along c by k·δc, and by nothing else (J n is along c); |k| = |tan q5|, the
    counter-rotation's lean."""
    q = Q.copy()
    q[4] = q5
    s = _wrist(puma, q)
    c, J = s.axis, puma.J(q)
    k = turn_twist(c, hold_jacobian(s), J)
    n = null_motion_without_c(J, c)
    h = 1e-6
    cp, cm = _wrist(puma, q + h * n).axis, _wrist(puma, q - h * n).axis
    cp, cm = (cp if cp @ c > 0 else -cp), (cm if cm @ c > 0 else -cm)
    dc = (cp - cm) / (2 * h)
    turn = (puma.X(q + h * n).rotation() @ puma.X(q - h * n).rotation().inverse()).ToAngleAxis()
    omega = turn.axis() * turn.angle() / (2 * h)  # rad per unit of n
    assert abs(k @ c) <= 1e-12
    assert k @ dc == pytest.approx(c @ omega, rel=1e-6, abs=1e-9)
    assert np.linalg.norm(J @ n - (c @ (J[:3] @ n)) * np.r_[c, 0, 0, 0]) <= 1e-12
    assert np.linalg.norm(k) == pytest.approx(abs(math.tan(q5)), rel=1e-3)


def test_turn_twist_at_the_lock_is_negligible(puma):
    """Exactly at q5 = 0 the counter-rotation moves nothing: the twist is rounding,
    far below the level at which type2_target looks at it."""
    s = _wrist(puma, Q)
    k = turn_twist(s.axis, hold_jacobian(s), puma.J(Q))
    assert np.linalg.norm(k) <= 1e-12


@pytest.mark.parametrize("rank", [2, 1])
def test_plane_pinv_rows_is_rho_times_the_pseudo_inverse(rank):
    """For D (3×m) with columns ⟂ c: ρ D⁺ equals numpy's ρ·pinv(D), for full rank in the
    plane and for rank one (m = 3, 4, columns built in the plane)."""
    rng = np.random.default_rng(7)
    for m in (1, 3, 4) if rank == 2 else (1, 3):
        for _ in range(20):
            c = rng.normal(size=3)
            c /= np.linalg.norm(c)
            P = np.eye(3) - np.outer(c, c)
            D = P @ rng.normal(size=(3, m))
            if rank == 1:
                D = np.outer(P @ rng.normal(size=3), rng.normal(size=m))
            rho = rng.normal(size=m)
            expected = rho @ np.linalg.pinv(D, rcond=1e-10)
            got = plane_pinv_rows(c, D, rho)
            assert np.allclose(got, expected, rtol=1e-9, atol=1e-12)
            out = np.zeros(3)
            kt.plane_pinv_rows(c, D, rho, out)
            assert np.allclose(out, got, rtol=1e-12, atol=1e-15)


def test_turn_twist_kernel_equals_numpy(puma):
    """The kernel's twist (numpy's SVD bound by symbol) equals the law's at states on,
    near and away from the wrist lock, with the elbow lock too."""
    rng = np.random.default_rng(11)
    for _ in range(30):
        q = rng.uniform(-2.5, 2.5, 6)
        q[4] = rng.choice([0.0, 1e-4, 1e-2, 0.3]) * rng.choice([-1.0, 1.0])
        s = _wrist(puma, q)
        J = puma.J(q)
        Jc = np.ascontiguousarray(hold_jacobian(s))
        expected = turn_twist(s.axis, Jc, J)
        out = np.zeros(3)
        kt.turn_twist(s.axis.copy(), Jc, np.ascontiguousarray(J), 0, out)
        assert np.allclose(out, expected, rtol=1e-9, atol=1e-13), (q, out, expected)


def _about_c(twist):
    """A rotational Type 2 direction c = z with no turn axis, held, and a demand of
    0.1 rad/s along c: the two senses of a quarter turn are equally near."""
    s = Singularity(
        name="wrist",
        type=2,
        measure=0.05,
        gradient=np.zeros(6),
        epsilon=0.1,
        direction=np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        kind=ROTATIONAL,
        direction_jacobian=np.zeros((3, 6)),
    )
    held = np.array([0.0, 0.0, 1.0])
    demand = np.array([0.02, 0.0, 0.1])  # rad/s: mostly along c, a little along x
    return type2_target(s, held, demand, 0.02, 0.002, twist)[0]


def test_type2_target_turns_the_sense_that_rotates_the_hand_with_the_demand():
    """With a twist k, c turns the way that makes k·δc of the sign of the demand along
    c (the hand turns towards where the demand goes); without one, or with a negligible
    one, the nearer sense (towards the demand's −x: turning away from it)."""
    plain = _about_c(None)
    assert plain[0] < 0.0  # the nearer sense, ⟂ the demand: away from +x
    helps = _about_c(np.array([0.05, 0.0, 0.0]))
    assert helps[0] > 0.0 and helps[0] == pytest.approx(-plain[0], abs=1e-12)
    assert _about_c(np.array([-0.05, 0.0, 0.0]))[0] < 0.0
    assert np.array_equal(_about_c(np.array([1e-7, 0.0, 0.0])), plain)


def test_a_rotation_about_the_lost_direction_ends_corrected():
    """Closed loop, a sweep rotation about the wrist's lost direction (wrist_about_slow,
    sample 17: 0.63 ε off the lock): the command ends before c has turned, and holding c
    kept 107 mrad of error along it to the end. Turning on for the residual, in the
    sense whose counter-rotation rotates the hand towards the target, the final error is
    within the sweep's 5 mrad, with the joints below their 3 rad/s and every torque step
    below 5 % of a limit."""
    from test_laws_joint_space import _sweep_case_metrics

    m = _sweep_case_metrics("wrist_about_slow", sample=17)
    assert m["final_orientation_error_rad"] <= 5e-3
    assert m["max_joint_speed_rad_s"] <= 3.0
    assert m["max_torque_step_ratio"] <= 0.05


# ------------------------------------------------------------------ withheld_fraction
def test_withheld_fraction_is_alphas_cos_gate_over_a_decade_of_speed(puma):
    """0 up to turn_speed, alpha's cos factor times a smoothstep that is full at ten
    times turn_speed; C¹ in the demand's size, and never more than the turning's alpha
    (so nothing is withheld that is not being turned for); the kernel gives numpy's bits."""
    from drake_singular.laws.targets import withheld_fraction

    s = _wrist(puma, Q)
    c = s.axis
    d = 0.8 * c + 0.6 * np.cross(c, [0.3, -0.5, 0.8]) / np.linalg.norm(
        np.cross(c, [0.3, -0.5, 0.8])
    )
    d /= np.linalg.norm(d)
    ts = 0.02
    sizes = np.linspace(0.0, 12.0, 2401) * ts
    w = np.array([withheld_fraction(c, k * d, ts) for k in sizes])
    x = np.clip((sizes / ts - 1.0) / 9.0, 0.0, 1.0)
    np.testing.assert_allclose(w, x * x * (3 - 2 * x), rtol=0, atol=1e-12)  # |cos| = 0.8
    assert np.all(w[sizes <= ts] == 0.0) and np.all(w[sizes >= 10 * ts] == 1.0)
    dk = sizes[1] - sizes[0]
    assert np.max(np.abs(np.diff(w))) <= 1.5 / (9 * ts) * dk * (1 + 1e-9)
    for k in sizes[::50]:
        alpha = type2_target(s, c, k * d, ts, 0.002)[1]
        assert withheld_fraction(c, k * d, ts) <= alpha + 1e-15
        assert kt.withheld_fraction(c, k * d, ts) == withheld_fraction(c, k * d, ts)
    # the cos gate: nothing withheld for a demand ⟂ c, all of it from |cos| = 0.2
    perp = np.cross(c, [0.3, -0.5, 0.8])
    assert withheld_fraction(c, 0.5 * perp / np.linalg.norm(perp), ts) == 0.0


def test_a_turn_whose_command_stops_releases_what_f_star_withheld_smoothly():
    """Closed loop, a sweep rotation from the exact wrist lock at 141° to c (wrist_random,
    sample 0, posture up), 0.96 rad/s, whose command stops while c is still turning: the
    withholding switched off with the turning gate, as the command's speed fell from 0.04
    to 0.02 rad/s in three ticks, and q5's torque stepped by 11.5 % of its limit. Released
    over the speed's last decade, every step is within the sweep's 5 %."""
    from test_laws_joint_space import _sweep_case_metrics

    m = _sweep_case_metrics("wrist_random", sample=0, posture="up")
    assert m["max_torque_step_ratio"] <= 0.05
    assert m["final_orientation_error_rad"] <= 5e-3
    assert m["max_joint_speed_rad_s"] <= 3.0


# ------------------------------------------------------------- the direction task's gains
def test_a_wrist_direction_is_turned_at_the_orientation_gains(puma):
    """A rotational direction without a coupling (the wrist) gets the orientation task's
    k_p, k_d; a translational one (the overhead) and a coupled one keep the direction
    gains."""
    import dataclasses

    from drake_singular.laws import chang_khatib as ck
    from drake_singular.laws.tracking import ControllerGains

    g = ControllerGains(kp_orientation=300.0, kd_orientation=35.0)
    sings = analytic(puma, Q)
    assert ck._direction_gains(sings["wrist"], g) == (300.0, 35.0)
    assert ck._direction_gains(sings["overhead"], g) == (g.kp_direction, g.kd_direction)
    coupled = dataclasses.replace(sings["wrist"], coupling=np.ones(3))
    assert ck._direction_gains(coupled, g) == (g.kp_direction, g.kd_direction)


def test_an_elbow_exit_at_the_wrist_lock_keeps_the_orientation():
    """Closed loop, a sweep exit from the exact elbow + wrist double lock
    (elbow_wrist_exit, sample 5, posture down): q2 and q3 rotate the hand along the wrist's
    lost direction from the start, and c, turned at the direction gains (a 0.2 s lag behind
    its target), let 12.8 mrad of orientation error grow. At the orientation gains it
    stays within the sweep's 10 mrad, with no step above 5 % and the joints below 3 rad/s."""
    from test_laws_joint_space import _sweep_case_metrics

    m = _sweep_case_metrics("elbow_wrist_exit", sample=5, posture="down")
    assert m["max_orientation_error_rad"] <= 0.01
    assert m["max_torque_step_ratio"] <= 0.05
    assert m["max_joint_speed_rad_s"] <= 3.0
