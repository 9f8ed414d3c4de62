"""The mapped Type 1 target's filter (laws.targets.filtered_type1_target and its kernel):
the PUMA elbow's target followed with a bounded rate of acceleration, so that a target
touching the lock and turning back, or coming back into reach at speed, does not step the
torque; and the closed loop through such a joint-space line."""

from __future__ import annotations

import numpy as np
import pytest

from drake_singular.kernels.layout import TYPE1_FILTER_JERK
from drake_singular.kernels.targets import filtered_type1_target as kernel_filter
from drake_singular.kernels.targets import target_side as kernel_side
from drake_singular.laws.chang_khatib import _target_side
from drake_singular.laws.targets import filtered_type1_target
from drake_singular.scenarios import JointWaypoint, Scenario
from drake_singular.scenarios.run import run_scenario
from drake_singular.singularities import TRANSLATIONAL, Singularity

DT = 1e-3  # s
KP, KD = 400.0, 40.0  # the measure task's default gains (s⁻², s⁻¹)
A_MAX = 20.0 * 0.43  # m/s²: max_measure_accel · |∇s| of the PUMA elbow (≈ 0.43 m/rad)
STEP = TYPE1_FILTER_JERK * A_MAX * KD * DT  # the largest change of s̈_f in a tick (m/s²)


def run(target_of_t, n, previous=None, side=-1.0):
    """The filter over n ticks of target_of_t(t) -> (s_d, ṡ_d, s̈_d); rows (t, s_f, ṡ_f, s̈_f)."""
    prev = np.zeros(3) if previous is None else np.asarray(previous, float)
    rows = []
    for j in range(n):
        t = j * DT
        out = filtered_type1_target(prev, target_of_t(t), side, A_MAX, KP, KD, DT)
        prev = np.array(out)
        rows.append((t, *out))
    return np.array(rows)


def test_with_no_state_the_filter_is_the_target():
    tgt = (-0.012, 0.3, -2.0)
    assert filtered_type1_target(np.zeros(3), tgt, -1.0, A_MAX, KP, KD, DT) == tgt


def test_a_smooth_target_is_followed_without_lag():
    # s_d = −0.03 + 0.05 t − 0.2 t² (m): its jerk is 0, well within the bound
    def tgt(t):
        return (-0.03 + 0.05 * t - 0.2 * t * t, 0.05 - 0.4 * t, -0.4)

    rows = run(tgt, 300, previous=tgt(0.0))
    # one tick ahead: the state is the target's at the end of the tick
    s_d = np.array([tgt(t + DT)[0] for t in rows[:, 0]])
    sd_d = np.array([tgt(t + DT)[1] for t in rows[:, 0]])
    assert np.max(np.abs(rows[:, 1] - s_d)) < 1e-6  # m: the discretization only
    assert np.max(np.abs(rows[:, 2] - sd_d)) < 1e-4  # m/s


def test_a_target_turning_at_the_lock_changes_the_acceleration_by_at_most_the_bound():
    # the arm's side is s < 0; the target comes to the lock at 0.2 m/s and turns back
    # (ṡ_d flips sign in a tick, as a joint-space line through the lock makes it)
    k = 0.2

    def tgt(t):
        tc = 0.05
        return (-k * abs(t - tc), k if t < tc else -k, 0.0)

    rows = run(tgt, 700, previous=tgt(-DT))
    da = np.abs(np.diff(rows[:, 3]))
    assert np.max(da) <= STEP * (1 + 1e-12)
    # a memoryless PD would have stepped k_d·2k = 16 m/s² in one tick
    assert STEP < 0.1 * KD * 2 * k
    assert np.all(rows[:, 1] <= 0.0)  # never across the lock from the arm's side
    # and it comes back onto the target (within 0.1 mm, 10 mm/s) at the measure task's
    # rate (ω = 20 rad/s, critically damped) after the turn
    late = rows[:, 0] > 0.5
    s_d = np.array([tgt(t + DT)[0] for t in rows[late, 0]])
    sd_d = np.array([tgt(t + DT)[1] for t in rows[late, 0]])
    assert np.max(np.abs(rows[late, 1] - s_d)) < 1e-4
    assert np.max(np.abs(rows[late, 2] - sd_d)) < 1e-2


def test_a_target_coming_back_into_reach_is_joined_without_a_jump():
    # the target sat at the lock (out of reach), then jumps 6 mm out at 0.3 m/s: the
    # map's s_d ∝ √(distance) has an unbounded slope where it comes back into reach
    def tgt(t):
        return (0.0, 0.0, 0.0) if t < 0.02 else (-0.006 - 0.3 * (t - 0.02), -0.3, 0.0)

    rows = run(tgt, 500, previous=(-1e-9, 0.0, 0.0))
    assert np.max(np.abs(np.diff(rows[:, 3]))) <= STEP * (1 + 1e-12)
    assert np.max(np.abs(np.diff(rows[:, 1]))) < 1e-3  # m per tick; the target jumped 6
    assert abs(rows[-1, 2] - (-0.3)) < 1e-2


def test_a_filter_on_the_other_side_passes_through_the_lock():
    # the posture chosen when leaving the lock is + while the filter is still at s < 0
    rows = run(lambda t: (0.002 + 0.1 * t, 0.1, 0.0), 200, previous=(-1e-3, 0.0, 1e-6), side=1.0)
    assert rows[-1, 1] > 0.01


def test_the_kernel_equals_the_numpy_filter():
    rng = np.random.default_rng(7)
    for _ in range(2000):
        prev = rng.normal(scale=[0.01, 0.3, 5.0])
        if rng.random() < 0.1:
            prev[:] = 0.0
        tgt = tuple(float(x) for x in rng.normal(scale=[0.01, 0.3, 5.0]))
        side = float(rng.choice([-1.0, 1.0]))
        a = filtered_type1_target(prev, tgt, side, A_MAX, KP, KD, DT)
        b = kernel_filter(prev, tgt[0], tgt[1], tgt[2], side, A_MAX, KP, KD, DT)
        assert a == pytest.approx(b, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("s_d", [0.01, -0.01, 0.0])
@pytest.mark.parametrize("measure", [0.02, -0.02, 0.0])
@pytest.mark.parametrize("posture", [1.0, -1.0])
def test_the_kernel_side_equals_numpy(s_d, measure, posture):
    s = Singularity(
        name="elbow",
        type=1,
        measure=measure,
        gradient=np.ones(6),
        epsilon=0.04,
        direction=np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
        kind=TRANSLATIONAL,
    )
    assert _target_side(s, s_d, {"elbow": posture}) == kernel_side(s_d, measure, posture)


#: The PUMA's elbow lock, q3 where s_e = d4 c3 + a3 s3 = 0 (rad).
Q3_LOCK = -1.5238184104468135


@pytest.mark.parametrize("speed", [0.25, 0.47])
def test_a_joint_line_through_the_elbow_lock_keeps_its_torque_steps_small(speed):
    # q3 swept through the lock at a constant joint rate in the middle of a minimum-jerk
    # line: the desired wrist point reaches full stretch and comes back, the arm keeps its
    # posture (up), and the target of s_e touches 0 and turns. Without the filter: 2.8 and
    # 4.6 % of a limit in a tick here, 5-9 % in puma_space's elbow_line (20 of 30 passing);
    # with it 1.7 %. Bound: issue 13's aim for the sweep's p95 step, 2 %.
    half = 0.22
    q0 = [0.1, 0.15, Q3_LOCK - half, 0.12, 0.72, -0.04]
    q1 = list(q0)
    q1[2] = Q3_LOCK + half * 0.95
    move = 1.875 * (q1[2] - q0[2]) / speed  # min-jerk peak rate = 1.875 · distance / T
    sc = Scenario(
        name="elbow_line",
        robot="puma560",
        q0=q0,
        joint_waypoints=[JointWaypoint(move, q1)],
        duration=move + 0.3,
        posture="up",
    ).validate()
    r = run_scenario(sc)
    m = r.metrics
    assert "elbow" in m["singularities_entered"]
    assert m["max_torque_step_ratio"] <= 0.02, m["max_torque_step_ratio"]
    assert m["max_orthogonal_error_m"] <= 2e-3  # m
    assert m["final_position_error_m"] <= 1e-3  # m
    assert m["max_joint_speed_rad_s"] <= 3.0  # rad/s
    assert m["final_measures"]["elbow"] < 0.0  # still elbow up
