"""The compiled tick (laws.compiled / kernels) against the readable numpy law, the oracle.

Two SingularityControllers on the PUMA plant — the default (compiled) and
``law=ChangKhatibLaw.from_setup`` (numpy) — given the same inputs:

- random configurations snapped exactly onto every subset of {elbow, overhead, wrist}
  and moved off by 0 … 3e-2 rad, random velocities, desired poses (up to 1 m, π rad
  away), twists, accelerations and held Type 2 directions: τ (clipped and unclipped),
  measures, directions, task error, weights and held directions agree to 1e-9;
- every built-in PUMA scenario's logged states, replayed;
- the compiled PUMA analysis from J and X_WE equals ``Puma560Singularities.analyze``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _compiled import (
    PUMA_GIVEN,
    SETTINGS,
    SNAP_SETS,
    Pair,
    desired,
    held_array,
    held_direction,
    label,
    pose,
    puma_case,
    vectors,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from drake_singular.kernels import layout as L
from drake_singular.kernels.puma560 import puma_analysis
from drake_singular.opspace import eval_opspace_terms
from drake_singular.systems.controller import SingularityController


@pytest.fixture(scope="module")
def pair(puma_plant):
    frame = puma_plant.GetFrameByName("link6")
    return Pair(lambda law: SingularityController(puma_plant, frame, law=law))


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=15, **SETTINGS)
@given(**PUMA_GIVEN)
def test_compiled_equals_numpy(
    pair, puma, names, q_raw, off, v, offset, rotation, V, A, scale, held
):
    puma_case(pair, puma.model, names, q_raw, off, v, offset, rotation, V, A, scale, held)


WRIST_SETS = [names for names in SNAP_SETS if "wrist" in names]


@pytest.mark.parametrize("names", WRIST_SETS, ids=label)
@settings(max_examples=15, **SETTINGS)
@given(
    q_raw=vectors(6, -math.pi, math.pi),
    off=st.sampled_from([0.0, 1e-3, 1e-2, 3e-2]).flatmap(lambda s: vectors(6, -s, s)),
    v=vectors(6, -3e-3, 3e-3),
    rotation=vectors(3, -0.05, 0.05),
    held=st.lists(held_direction(), min_size=3, max_size=3),
)
def test_compiled_equals_numpy_with_an_error_left_along_the_wrist_direction(
    pair, puma, names, q_raw, off, v, rotation, held
):
    """At and near the wrist lock, nearly at rest, the command quiet (V_d = A_d = 0) and
    the hand up to 50 mrad from its target: the wrist's direction turns for the error
    left along it, in the sense its turn twist picks (turn, then correct)."""
    q = puma.model.snap_to(np.asarray(q_raw, float), names) + off
    X_d = desired(pose(pair.compiled, q), np.zeros(3), rotation, 1.0)
    pair.assert_equal(np.r_[q, v], X_d, np.zeros(6), np.zeros(6), held_array(held))


@pytest.mark.slow
@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=130, **SETTINGS)
@given(**PUMA_GIVEN)
def test_compiled_equals_numpy_1040_states(
    pair, puma, names, q_raw, off, v, offset, rotation, V, A, scale, held
):
    """8 × 130 = 1040 states in and around every singularity combination."""
    puma_case(pair, puma.model, names, q_raw, off, v, offset, rotation, V, A, scale, held)


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=10, **SETTINGS)
@given(q_raw=vectors(6, -math.pi, math.pi), v=vectors(6, -3.0, 3.0))
def test_analysis_from_J_equals_the_frame_analysis(pair, names, q_raw, v):
    """The kernel's analysis from J and X_WE alone = Puma560Singularities.analyze
    (Drake frames and their Jacobians), to 1e-12."""
    c = pair.compiled
    plant, law = c.plant(), c.law()
    q = c.singularity_model().snap_to(np.asarray(q_raw, float), names)
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, np.r_[q, v])
    sings = c.singularity_model().analyze(plant, ctx, v)
    terms = eval_opspace_terms(plant, ctx, plant.GetFrameByName("link6"))
    buf = law.new_buffers()
    R, p = terms.X_WE.rotation().matrix(), terms.X_WE.translation().copy()
    puma_analysis(law.pc, law.idx, terms.J, R, p, q, v, buf.sf, buf.grad, buf.djac)
    for i, s in enumerate(sings):
        assert buf.sf[i, L.SF_TYPE] == s.type and buf.sf[i, L.SF_EPS] == s.epsilon
        assert buf.sf[i, L.SF_KIND] == (0.0 if s.kind == "rotational" else 1.0)
        assert buf.sf[i, L.SF_REACH] == s.reach_sign
        assert buf.sf[i, L.SF_HASTURN] == (s.turn_axis is not None)
        if s.turn_axis is not None:
            assert np.allclose(buf.sf[i, L.SF_TURN : L.SF_TURN + 3], s.turn_axis, atol=1e-12)
        for got, want in (
            (buf.sf[i, L.SF_MEAS], s.measure),
            (buf.sf[i, L.SF_BIAS], s.measure_bias),
            (buf.sf[i, L.SF_DIR : L.SF_DIR + 6], s.direction),
            (buf.grad[i], s.gradient),
            (buf.djac[i], s.direction_jacobian),
        ):
            assert np.allclose(got, want, rtol=0, atol=1e-12), (s.name, got, want)


PUMA_SCENARIOS = [
    "elbow_wrist_exit",
    "elbow_enter",
    "wrist_turn",
    "overhead_cross",
    "line_through_wrist",
]


@pytest.mark.slow
@pytest.mark.parametrize("name", PUMA_SCENARIOS)
def test_replay_of_every_scenario(name):
    """Every logged state of a closed-loop run, with its desired inputs and the held
    directions the compiled controller produced, gives the same tick."""
    from drake_singular.experiments.bench.tick import _desired_inputs
    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.closed_loop import build_closed_loop
    from drake_singular.scenarios.controllers import make_singularity_controller
    from drake_singular.scenarios.run import run_scenario

    sc = load_scenario(name)
    log = run_scenario(sc).log
    loop = build_closed_loop(sc, log_ports=None)
    pair = Pair(
        lambda law: make_singularity_controller(
            loop.control_plant, loop.frame, sc, loop.effort_limits, law=law
        )
    )
    held = np.zeros((pair.k, 3))
    for q, v, t in zip(log["q"], log["v"], log["t"], strict=True):
        X, V, A = _desired_inputs(loop.trajectory, t)
        a, _ = pair.assert_equal(np.r_[q, v], X, V, A, held)
        held = a["held"]


def test_stale_numba_caches_are_dropped_when_a_kernel_source_changes():
    """numba checks a cached function only against its own file, so a caller whose file
    did not change is loaded with the machine code it linked from a changed callee: the
    package drops its caches when the kernels' sources hash differently."""
    from pathlib import Path

    import drake_singular.kernels as K

    cache = Path(K.__file__).parent / "__pycache__"
    marker = cache / "kernels-source.sha256"
    key = marker.read_text()
    fake = cache / "zz_stale_probe.nbi"
    fake.write_bytes(b"stale")
    K._drop_stale_numba_caches()
    assert fake.exists()  # same sources: the caches stay
    marker.write_text("0" * 64)  # as after an edit or an upgrade
    K._drop_stale_numba_caches()
    assert not fake.exists()
    assert marker.read_text() == key
