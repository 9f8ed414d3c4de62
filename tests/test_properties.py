"""Property tests (hypothesis) of the SingularityController's ``actuation``, no simulation.

At random PUMA configurations — regular, and snapped exactly onto each single, double
and triple singularity (``Puma560Singularities.snap_to``; the overhead root in closed
form where Newton stalls) — with random joint velocities,
desired poses (up to 1 m and π rad away), twists, accelerations and random held Type 2
directions in the discrete state, ``actuation`` (FixValue + Eval) is

- finite and within the effort limits, every time, and produced by the control law
  itself (its non-finite fallback is never needed);
- at rest on the target (v = 0, desired = current pose, V = A = 0, nothing held) exactly
  gravity compensation −τ_g(q), clipped to the limits — at every singularity too.

Deterministic for CI: ``derandomize=True``; 8 × 20 + 8 × 5 = 200 examples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _compiled import desired, held_array, held_direction, vectors
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drake_singular.experiments.stress import SNAP_SETS, ActuationProbe
from drake_singular.singularities import Puma560Singularities

SETTINGS = dict(
    derandomize=True, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)


@pytest.fixture(scope="module")
def probe():
    return ActuationProbe()


@pytest.fixture(scope="module")
def free_probe():
    """Without the joint-limit level: random q may lie in a limit buffer (or beyond a
    limit), where that level rightly pulls the joint back (tests/test_laws_joint_space.py)."""
    return ActuationProbe(joint_limits=None)


def snapped(probe, q_raw, names):
    q = Puma560Singularities(probe.plant).snap_to(np.asarray(q_raw, float), names)
    factors = probe.controller.singularity_model().factors(q)
    for name in names:  # exactly singular (to rounding)
        assert abs(factors.measure_of(name)) < 1e-12, (name, factors.measure_of(name))
    return q


def label(names):
    return "+".join(names) or "regular"


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=20, **SETTINGS)
@given(
    q_raw=vectors(6, -math.pi, math.pi),
    v=vectors(6, -3.0, 3.0),
    offset=vectors(3, -1.0, 1.0),
    rotation=vectors(3, -math.pi, math.pi),
    V=vectors(6, -5.0, 5.0),
    A=vectors(6, -50.0, 50.0),
    scale=st.sampled_from([0.0, 1e-3, 0.1, 1.0]),
    held=st.lists(held_direction(), min_size=3, max_size=3),
)
def test_actuation_is_finite_and_within_limits(
    probe, names, q_raw, v, offset, rotation, V, A, scale, held
):
    q = snapped(probe, q_raw, names)
    X = probe.pose(q)
    X_d = desired(X, offset, rotation, scale)
    H = held_array(held)
    tau = probe.actuation(q, scale * v, X_d, scale * V, scale * A, H)
    assert tau.shape == (6,)
    assert np.all(np.isfinite(tau)), tau
    assert np.all(np.abs(tau) <= probe.actuator_limits), tau / probe.actuator_limits
    assert probe.law_was_finite()
    assert probe.controller.GetOutputPort("input_fault").Eval(probe.context)[0] == 0.0


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=5, **SETTINGS)
@given(q_raw=vectors(6, -math.pi, math.pi))
def test_at_rest_on_target_the_torque_is_gravity_compensation(free_probe, names, q_raw):
    probe = free_probe
    q = snapped(probe, q_raw, names)
    tau = probe.actuation(q, np.zeros(6), probe.pose(q), np.zeros(6), np.zeros(6), None)
    pc = probe.plant.CreateDefaultContext()
    probe.plant.SetPositions(pc, q)
    g = np.clip(
        -probe.plant.CalcGravityGeneralizedForces(pc), -probe.actuator_limits, probe.actuator_limits
    )
    # Exactly at the elbow lock the desired measure is √(l3² − g²) of a point at full
    # reach, i.e. the square root of a rounding error: up to ~2e-4 of a limit (measured).
    err = np.abs(tau - g) / probe.actuator_limits
    assert np.all(err <= 1e-3), err
