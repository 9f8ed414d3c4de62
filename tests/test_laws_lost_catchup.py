"""The error-driven catch-up with a Type 1 direction lost (laws.tracking.velocity_command's
``lost`` and its kernel): the part of the catch-up along the lost direction is saturated apart
from the reachable rest, so a target beyond full reach does not slow the hand's tracking of
its reachable motion; and the closed-loop over-reach it fixes."""

from __future__ import annotations

import numpy as np
import pytest
from _sweep_cases import sweep_case
from pydrake.math import RigidTransform, RotationMatrix

from drake_singular.kernels.buffers import pack_gains
from drake_singular.kernels.layout import SF_COLS, SF_DIR, SF_KIND, SF_TYPE
from drake_singular.kernels.targets import desired_task_acceleration
from drake_singular.laws.tracking import ControllerGains, velocity_command
from drake_singular.opspace import OpSpaceTerms
from drake_singular.scenarios.run import run_scenario

GAINS = ControllerGains()
V_LIN = GAINS.max_catchup_linear  # m/s


def terms_at(X_WE: RigidTransform) -> OpSpaceTerms:
    n = 6
    return OpSpaceTerms(
        A=np.eye(n), b=np.zeros(n), g=np.zeros(n), J=np.eye(6), Jdotv=np.zeros(6),
        X_WE=X_WE, V_WE=np.zeros(6), q=np.zeros(n),
    )  # fmt: skip


def test_without_lost_directions_it_is_the_plain_saturation():
    X = RigidTransform(RotationMatrix.MakeZRotation(0.3), [0.1, 0.2, 0.3])
    X_d = RigidTransform(RotationMatrix.MakeXRotation(0.2), [0.3, 0.1, 0.2])
    e, c = velocity_command(terms_at(X), X_d, GAINS)
    e0, c0 = velocity_command(terms_at(X), X_d, GAINS, [(3, np.array([1.0, 0, 0]), 0.0)])
    assert np.array_equal(c, c0) and np.array_equal(e, e0)
    assert np.linalg.norm(c[3:]) == pytest.approx(V_LIN)  # the 0.24 m error saturates


def test_a_lost_error_does_not_use_up_the_bound_of_the_reachable_one():
    u = np.array([1.0, 0.0, 0.0])  # the lost direction (the shoulder-wrist line)
    X = RigidTransform([0.5, 0.0, 0.2])
    X_d = RigidTransform([0.5 + 0.095, 0.0034, 0.2])  # 95 mm beyond reach, 3.4 mm beside
    k = GAINS.kp_position / GAINS.kd_position  # 1/s
    _, plain = velocity_command(terms_at(X), X_d, GAINS)
    _, split = velocity_command(terms_at(X), X_d, GAINS, [(3, u, 1.0)])
    # plain: the 0.95 m/s demand scaled to 0.25, the reachable 34 mm/s with it to 9 mm/s
    assert plain[4] == pytest.approx(k * 0.0034 * V_LIN / np.hypot(k * 0.095, k * 0.0034))
    # split: the reachable part keeps its speed, the lost part is bounded alone
    assert split[4] == pytest.approx(k * 0.0034, rel=1e-12)
    assert split[3] == pytest.approx(V_LIN, rel=1e-12)
    # half inside the hand-over, half of the lost part counts as lost
    _, half = velocity_command(terms_at(X), X_d, GAINS, [(3, u, 0.5)])
    assert plain[4] < half[4] < split[4]
    assert np.linalg.norm(half[3:]) <= 2 * V_LIN


def test_the_kernel_equals_numpy():
    rng = np.random.default_rng(3)
    cfg = pack_gains(GAINS, 1e-3)
    for _ in range(300):
        k = int(rng.integers(1, 4))
        sf = np.zeros((k, SF_COLS))
        lost = []
        weights = rng.uniform(-0.2, 1.0, size=k).clip(0.0, 1.0)
        for i in range(k):
            kind = float(rng.integers(0, 2))
            sf[i, SF_KIND] = kind
            sf[i, SF_TYPE] = float(rng.integers(1, 3))
            d = rng.normal(size=6)
            d /= np.linalg.norm(d[:3] if kind == 0.0 else d[3:])
            sf[i, SF_DIR : SF_DIR + 6] = d
            axis = d[:3] if kind == 0.0 else d[3:]
            if weights[i] > 0.0 and sf[i, SF_TYPE] == 1.0:
                lost.append((0 if kind == 0.0 else 3, axis, float(weights[i])))
        X = RigidTransform(RotationMatrix.MakeYRotation(rng.normal()), rng.normal(size=3) * 0.1)
        X_d = RigidTransform(RotationMatrix.MakeZRotation(rng.normal()), rng.normal(size=3) * 0.1)
        V_d, A_d, V = rng.normal(size=6), rng.normal(size=6), rng.normal(size=6)
        t = terms_at(X)
        _, c = velocity_command(t, X_d, GAINS, lost)
        e_k, F_k, c_k = np.empty(6), np.empty(6), np.empty(6)
        desired_task_acceleration(
            cfg, X_d.rotation().matrix(), X_d.translation(), V_d, A_d, X.rotation().matrix(),
            X.translation(), V, e_k, F_k, c_k, sf, weights,
        )  # fmt: skip
        np.testing.assert_allclose(c_k, c, rtol=1e-12, atol=1e-15)


def test_an_over_reach_tracks_the_reach_sphere_within_2_mm():
    # puma_space elbow_overreach sample 10: 3.4 mm inside the elbow lock, a target 0.14 m
    # beyond reach at 0.28 m/s and back. The error along the lost direction (up to 95 mm)
    # used to scale the reachable catch-up down to a quarter: 3.2 mm ⟂ error (criterion 2).
    case = sweep_case("elbow_overreach", 10)
    m = run_scenario(case.scenario).metrics
    assert m["max_orthogonal_error_m"] <= 2e-3, m["max_orthogonal_error_m"]  # m
    assert m["final_position_error_m"] <= 1e-3  # m
    assert m["max_joint_speed_rad_s"] <= 3.0  # rad/s
    assert m["max_torque_step_ratio"] <= 0.05
