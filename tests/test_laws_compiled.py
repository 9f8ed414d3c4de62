"""The compiled Chang–Khatib law in the controller: where it is the default, bad inputs,
extreme inputs (never NaN, within the limits), cloned Contexts, Drake calls per step."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from _compiled import (
    SETTINGS,
    SNAP_SETS,
    Pair,
    desired,
    held_array,
    held_direction,
    label,
    pose,
    vectors,
)
from hypothesis import given, settings
from pydrake.math import RigidTransform

from drake_singular.errors import InputPortError
from drake_singular.laws.chang_khatib import ChangKhatibLaw
from drake_singular.laws.compiled import CompiledChangKhatibLaw
from drake_singular.laws.compiled_numeric import CompiledNumericLaw
from drake_singular.systems.controller import SingularityController


@pytest.fixture(scope="module")
def pair(puma_plant):
    frame = puma_plant.GetFrameByName("link6")
    return Pair(
        lambda law: SingularityController(puma_plant, frame, law=law, on_invalid_input="hold")
    )


def fix(c, ctx, x, X, V, A):
    c.GetInputPort("estimated_state").FixValue(ctx, x)
    c.GetInputPort("X_WE_desired").FixValue(ctx, X)
    c.GetInputPort("V_WE_desired").FixValue(ctx, V)
    c.GetInputPort("A_WE_desired").FixValue(ctx, A)


def test_compiled_where_it_applies(puma, planar_3r):
    assert isinstance(SingularityController(puma.plant, puma.frame).law(), CompiledChangKhatibLaw)
    numpy_law = SingularityController(puma.plant, puma.frame, law=ChangKhatibLaw.from_setup)
    assert type(numpy_law.law()) is ChangKhatibLaw
    generic = SingularityController(puma.plant, puma.frame, singularities=puma.generic)
    assert type(generic.law()) is CompiledNumericLaw  # numeric model: its own kernels
    rows = SingularityController(puma.plant, puma.frame, task_rows=(0, 1, 2, 3, 4))
    assert type(rows.law()) is CompiledNumericLaw  # a partial task: the numeric model
    three = SingularityController(planar_3r.plant, planar_3r.frame, task_rows=planar_3r.rows)
    assert type(three.law()) is CompiledNumericLaw


@pytest.mark.parametrize(
    "port, bad",
    [
        ("estimated_state", (np.r_[np.nan, np.zeros(11)], None, None, None)),
        ("V_WE_desired", (None, None, np.r_[np.inf, np.zeros(5)], None)),
        ("A_WE_desired", (None, None, None, np.r_[np.nan, np.zeros(5)])),
    ],
)
def test_bad_inputs_raise_naming_the_port(puma, port, bad):
    c = SingularityController(puma.plant, puma.frame)
    ctx = c.CreateDefaultContext()
    x, X, V, A = (
        b if b is not None else d
        for b, d in zip(
            bad, (np.zeros(12), RigidTransform(), np.zeros(6), np.zeros(6)), strict=True
        )
    )
    fix(c, ctx, x, X, V, A)
    with pytest.raises(InputPortError, match=port):
        c.GetOutputPort("actuation").Eval(ctx)


def test_bad_rotation_raises_naming_the_port(puma):
    c = SingularityController(puma.plant, puma.frame)
    ctx = c.CreateDefaultContext()
    M = np.eye(4)
    M[0, 0] = 2.0
    fix(c, ctx, np.zeros(12), RigidTransform(M), np.zeros(6), np.zeros(6))
    with pytest.raises(InputPortError, match="X_WE_desired"):
        c.GetOutputPort("actuation").Eval(ctx)


def test_hold_mode_equals_the_numpy_path(pair):
    x = np.r_[np.full(6, 0.3), np.nan, np.zeros(5)]
    held = np.zeros((3, 3))
    a, b = pair.assert_equal(x, RigidTransform(), np.zeros(6), np.zeros(6), held)
    for c, ctx in pair.ctx.items():
        assert c.GetOutputPort("input_fault").Eval(ctx)[0] == 1.0


def test_cloned_contexts_do_not_share_buffers(pair, puma):
    c, ctx = pair.compiled, pair.ctx[pair.compiled]
    q = np.full(6, 0.4)
    fix(c, ctx, np.r_[q, np.zeros(6)], pose(c, q), np.zeros(6), np.zeros(6))
    tau = np.array(c.GetOutputPort("actuation").Eval(ctx))
    clone = ctx.Clone()
    q2 = np.full(6, -0.7)
    fix(c, clone, np.r_[q2, np.zeros(6)], pose(c, q2), np.zeros(6), np.r_[np.ones(6)])
    tau2 = np.array(c.GetOutputPort("actuation").Eval(clone))
    assert not np.allclose(tau, tau2)
    assert np.array_equal(c.GetOutputPort("actuation").Eval(ctx), tau)
    assert np.array_equal(copy.deepcopy(c.tick_result(ctx)).tau, c.tick_result(ctx).tau)


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=10, **SETTINGS)
@given(
    q_raw=vectors(6, -1e3, 1e3),
    v=vectors(6, -1e4, 1e4),
    offset=vectors(3, -1e3, 1e3),
    rotation=vectors(3, -math.pi, math.pi),
    V=vectors(6, -1e5, 1e5),
    A=vectors(6, -1e6, 1e6),
    held=__import__("hypothesis").strategies.lists(held_direction(), min_size=3, max_size=3),
)
def test_extreme_inputs_give_finite_torques_within_limits(
    pair, puma, names, q_raw, v, offset, rotation, V, A, held
):
    c, ctx = pair.compiled, pair.ctx[pair.compiled]
    q = puma.model.snap_to(np.asarray(q_raw, float), names)
    fix(c, ctx, np.r_[q, v], desired(pose(c, q), offset, rotation, 1.0), V, A)
    ctx.SetDiscreteState(0, held_array(held).reshape(-1))
    tau = c.GetOutputPort("actuation").Eval(ctx)
    r = c.tick_result(ctx)
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= c.effort_limits()), tau
    assert np.all(np.isfinite(r.held)) and np.all(np.isfinite(r.directions))


def _count_calls(monkeypatch, cls, name):
    """A list that grows by one at each call of ``cls.name`` (patched for the test)."""
    calls: list = []
    original = getattr(cls, name)
    monkeypatch.setattr(cls, name, lambda self, *a: (calls.append(1), original(self, *a))[1])
    return calls


def test_the_plant_terms_are_evaluated_once_per_step(monkeypatch):
    """Closed loop: the plant terms (the tick's only Drake calls) are evaluated once per
    control step."""
    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.closed_loop import build_closed_loop
    from drake_singular.systems import compiled_tick

    calls = _count_calls(monkeypatch, compiled_tick.CompiledTick, "_calc_terms")
    sc = load_scenario("elbow_wrist_exit")
    loop = build_closed_loop(sc)
    assert isinstance(loop.controller.law(), CompiledChangKhatibLaw)
    sim = loop.make_simulator()
    calls.clear()
    steps = 100
    sim.AdvanceTo(steps * sc.time_step)
    assert steps <= len(calls) <= steps + 1, len(calls)


def _updated_held(c, ctx):
    """The held directions the controller's update stores from ``ctx`` (its forced twin
    of the periodic unrestricted update, into a scratch State)."""
    scratch = c.CreateDefaultContext()
    scratch.SetDiscreteState(ctx.get_discrete_state())
    c.CalcForcedUnrestrictedUpdate(ctx, scratch.get_mutable_state())
    return np.array(scratch.get_discrete_state(0).get_value())


@pytest.mark.parametrize("names", SNAP_SETS, ids=label)
@settings(max_examples=15, **SETTINGS)
@given(
    q_raw=vectors(6, -1.0, 1.0),
    off=vectors(6, -0.5, 0.5),
    v=vectors(6, -0.3, 0.3),
    offset=vectors(3, -0.01, 0.01),
    rotation=vectors(3, -0.05, 0.05),
    V=vectors(6, -0.1, 0.1),
    A=vectors(6, -1.0, 1.0),
    held=__import__("hypothesis").strategies.lists(held_direction(), min_size=3, max_size=3),
)
def test_the_held_update_stores_the_ticks_held_directions(
    pair, puma, names, q_raw, off, v, offset, rotation, V, A, held
):
    """The held-direction update stores the held directions of the tick at its own
    Context, bit for bit, in and around every lock (h_{k+1} = H(t_k, x_k, h_k))."""
    c, ctx = pair.compiled, pair.ctx[pair.compiled]
    q = puma.model.snap_to(np.asarray(q_raw, float), names) + off
    fix(c, ctx, np.r_[q, v], desired(pose(c, q), offset, rotation, 1.0), V, A)
    ctx.SetDiscreteState(0, held_array(held).reshape(-1))
    want = np.array(c._compiled.buffers(ctx).held).reshape(-1)
    got = _updated_held(c, ctx)
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))


def test_the_held_update_reads_the_tick_of_the_step_in_a_closed_loop(monkeypatch):
    """Closed loop: the update runs on the Context the step's torque was computed at, so
    the tick runs once per step (not twice: the update and the loggers), and the held
    directions after a step are those of the tick published before it."""
    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.closed_loop import build_closed_loop
    from drake_singular.systems import compiled_tick

    calls = _count_calls(monkeypatch, compiled_tick.CompiledTick, "_calc")
    sc = load_scenario("line_through_wrist")
    loop = build_closed_loop(sc)
    c = loop.controller
    sim = loop.make_simulator()
    cctx = c.GetMyContextFromRoot(sim.get_context())
    calls.clear()
    steps, changed = 300, 0
    for i in range(steps):
        before = np.array(c._compiled.buffers(cctx).held).reshape(-1)
        sim.AdvanceTo((i + 1) * sc.time_step)
        after = np.array(cctx.get_discrete_state(0).get_value())
        assert np.array_equal(after, before), i
        changed += not np.array_equal(after, np.array(c._compiled.buffers(cctx).held).reshape(-1))
    assert steps <= len(calls) <= steps + 1, len(calls)
    assert changed > 0  # the held directions did move during the crossing


def test_held_update_stores_the_numpy_ticks_held_where_a_joint_level_acts(pair, puma_plant):
    """A joint inside its limit buffer (the tick hands over to the numpy law): the update
    stores that tick's held directions."""
    from drake_singular.laws.joint_space import DEFAULT_LIMIT_BUFFER

    c, ctx = pair.compiled, pair.ctx[pair.compiled]
    lo = puma_plant.GetPositionLowerLimits()
    q = np.array([0.0, lo[1] + 0.5 * DEFAULT_LIMIT_BUFFER, -1.0, 0.3, 0.6, 0.1])
    fix(c, ctx, np.r_[q, np.zeros(6)], pose(c, q), np.zeros(6), np.zeros(6))
    ctx.SetDiscreteState(0, np.zeros(9))
    buf = c._compiled.buffers(ctx)
    assert np.any(buf.held != 0.0)
    assert np.array_equal(_updated_held(c, ctx), np.array(buf.held).reshape(-1))


def test_the_warm_up_compiles_the_specializations_the_controllers_run():
    """A fresh process: after ``warm_up()`` (the numba disk cache, filled by the tests
    before), a tick and a held-direction update of each compiled controller — the PUMA's
    analytic law, the numeric model on the PUMA, the iiwa 14 with its posture level —
    add no signature to the kernels they call: the warm-up passes Drake's array layouts
    (column-major 4×4 poses, read-only discrete states) on this Drake version, so a
    controller's first tick never compiles."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).parent / "data" / "warm_up_check.py"
    done = subprocess.run(
        [sys.executable, "-W", "ignore", str(script)], capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert out["laws"] == ["CompiledChangKhatibLaw", "CompiledNumericLaw", "CompiledNumericLaw"]
    assert out["after"] == out["before"], out
    assert out["before"]["puma_tick"] == 1 and out["before"]["numeric_step"] == 1
