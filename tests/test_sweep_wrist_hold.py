"""The hold after a turn about the wrist's lost axis covers the axis' own turn.

A hand turned about the lost axis u of the PUMA's wrist lock cannot start turning until u
itself has turned away (Chang & Khatib §4.1: turn first, then move): by up to π/2, which
the law turns at ``max_turn_rate``. puma_space's turns about u are held for 1.0 s after
the move; these tests check that figure against the gain and against a closed loop.
"""

from __future__ import annotations

import math

import numpy as np
from _sweep_cases import sweep_case

from drake_singular.experiments.sweep import load_sweep_spec
from drake_singular.laws.tracking import ControllerGains
from drake_singular.scenarios.run import run_scenario

ABOUT_U = ("wrist_about_slow", "wrist_about_fast", "wrist_random")


def _family(spec, name):
    return next(f for f in spec.families if f.name == name)


def test_the_hold_covers_a_quarter_turn_of_u_and_the_orientation_loop():
    spec = load_sweep_spec("puma_space")
    g = ControllerGains()
    turn = (math.pi / 2) / g.max_turn_rate  # s: u turned by π/2 at the bounded rate
    settle = 4.0 / g.kd_orientation * 2.0  # s: (1 + ωt)e^(−ωt) ≤ 0.1 at ωt ≈ 3.9, ω = kd/2
    for name in ABOUT_U:
        assert _family(spec, name).motion.settle_s >= turn + settle, name


def test_a_fast_turn_about_u_from_the_exact_lock_ends_within_5_mrad():
    # wrist_about_fast sample 0: exactly at the lock, 0.22 rad in 0.2 s, 9° from u. u has
    # to turn by 81° first; at 2 rad/s that ends after the 0.6 s hold the spec had.
    case = sweep_case("wrist_about_fast", 0, "up")
    assert case.params["start_exact"]
    r = run_scenario(case.scenario)
    m = r.metrics
    assert r.passed, r.failures
    assert m["final_orientation_error_rad"] <= 5e-3  # rad
    assert m["max_joint_speed_rad_s"] <= 3.0  # rad/s
    assert m["max_torque_step_ratio"] <= 0.05
    t, e = np.asarray(r.log["t"]), np.linalg.norm(np.asarray(r.log["task_error"])[:, :3], axis=1)
    at_old_hold = float(np.interp(case.params["move_end_time"] + 0.6, t, e))
    assert at_old_hold > 5e-3, at_old_hold  # rad: the old hold ended before the turn had
