"""The ``puma_space`` sweep and the spec keys it needs: double and triple locks
(``start.also_at``), motions timed by their speed, entries, crossings and over-reach
(``motion.kind``), baselines on a subset (``baselines`` / ``compare_samples``).

Expansion only, except the last test, which simulates a few short cases in-process.
"""

from __future__ import annotations

import collections
import math

import numpy as np
import pytest

from drake_singular.experiments.sweep import expand_cases, load_sweep_spec, run_case
from drake_singular.experiments.sweep.sampling import _Sampler
from drake_singular.experiments.sweep.spec import MOTION_KINDS

BASELINES = ("osc_pinv", "osc_dls", "osc_adaptive_dls", "osc_truncated", "diffik")
EPS = {"elbow": 0.04, "overhead": 0.04, "wrist": 0.10}


@pytest.fixture(scope="module")
def space():
    spec = load_sweep_spec("puma_space")
    return spec, expand_cases(spec)


@pytest.fixture(scope="module")
def sampler():
    return _Sampler()


def ours(cases):
    return [c for c in cases if c.controller == "singularity"]


def test_counts_per_controller_and_family(space):
    spec, cases = space
    count = collections.Counter(c.controller for c in cases)
    assert count["singularity"] >= 1500
    for kind in BASELINES:
        assert count[kind] >= 300, kind
    assert set(count) == {"singularity", *BASELINES}
    assert len({c.case_id for c in cases}) == len(cases)
    by_family = collections.defaultdict(collections.Counter)
    for c in cases:
        by_family[c.params["family"]][c.controller] += 1
    for f in spec.families:
        n = by_family[f.name]
        # every family runs ours on every case and the baselines on its first samples
        assert n["singularity"] >= 25, f.name
        assert all(n[b] == n[BASELINES[0]] > 0 for b in BASELINES), f.name
        assert n[BASELINES[0]] < n["singularity"], f.name
    # The baselines run on exactly the compared samples, with ours on the same scenarios.
    pairs = collections.defaultdict(set)
    for c in cases:
        pairs[c.params["family"], c.params["sample"], c.params["posture"]].add(c.controller)
    for (name, k, _), kinds in pairs.items():
        f = next(f for f in spec.families if f.name == name)
        assert kinds == ({"singularity", *BASELINES} if k < f.compare_samples else {"singularity"})


def test_expansion_is_deterministic(space):
    spec, cases = space
    again = expand_cases(load_sweep_spec("puma_space"))
    assert [c.case_id for c in again] == [c.case_id for c in cases]
    assert [c.params for c in again] == [c.params for c in cases]


def test_cost_bound(space):
    _, cases = space
    # Short cases (the motion and a settle): about a second each, 3.3 ks simulated in all
    # (session 12's 1.0 s holds after turns about the wrist's lost axis added 138 s; the full
    # run took 8 min with 2 workers, the bound is 20).
    sim = {
        k: sum(c.scenario.duration for c in cases if c.controller == k)
        for k in {c.controller for c in cases}
    }
    assert sum(sim.values()) < 3400
    assert max(c.scenario.duration for c in cases) <= 3.0


def test_every_family_of_the_space_is_covered(space):
    _, cases = space
    mine = ours(cases)
    # exits, entries, crossings (task space for Type 2, joint lines for all) and over-reach
    kinds = {
        (c.params["singularity"], c.params.get("motion_type", c.params["motion_kind"]))
        for c in mine
    }
    for name in ("elbow", "overhead", "wrist"):
        assert {(name, "move"), (name, "enter"), (name, "joint_line")} <= kinds, name
    assert {("overhead", "cross"), ("wrist", "cross"), ("elbow", "overreach")} <= kinds
    # starts exactly at, inside and just outside each neighbourhood; both elbow postures
    for name in ("elbow", "overhead", "wrist"):
        rel = [
            c.params["start_distance_over_epsilon"]
            for c in mine
            if c.params["singularity"] == name
            and "start_distance_over_epsilon" in c.params
            and c.params.get("motion_type", "move") == "move"
        ]
        assert min(rel) < 1e-12
        assert any(0.0 < r < 1.0 for r in rel) and any(1.0 <= r <= 1.6 for r in rel), name
        postures = {c.params["posture"] for c in mine if c.params["singularity"] == name}
        assert postures == {"up", "down"}
    # entries start outside the neighbourhood
    for c in mine:
        if c.params.get("motion_type") == "enter":
            assert c.params["start_distance_over_epsilon"] > 1.0
    # the double locks and all three at once
    locks = {frozenset([c.params["singularity"], *c.params.get("also_at", [])]) for c in mine}
    for combo in (
        ("elbow", "wrist"),
        ("elbow", "overhead"),
        ("overhead", "wrist"),
        ("elbow", "overhead", "wrist"),
    ):
        assert frozenset(combo) in locks, combo
    # turns about and across the wrist's lost direction, and at random angles to it
    wrist = [
        c.params
        for c in mine
        if c.params["singularity"] == "wrist" and c.params.get("motion_type") == "move"
    ]
    angles = np.array([p["motion_angle_deg"] for p in wrist])
    assert (angles <= 10).sum() >= 50 and (np.abs(angles - 90) < 1e-6).sum() >= 50
    assert ((angles > 30) & (angles < 150) & (np.abs(angles - 90) > 5)).sum() >= 20
    # translations at angles from 0 to 75-80 deg off the singular direction
    for name in ("elbow", "overhead"):
        a = [
            c.params["motion_angle_deg"]
            for c in mine
            if c.params["singularity"] == name and c.params.get("motion_type") == "move"
        ]
        # (the elbow's exits go inward: their angle to u is 180 deg minus that to -u)
        assert (min(a) < 5 or max(a) > 175) and max(a) - min(a) > 60, name
    # speeds: 0.02-0.3 m/s, 0.1-1.5 rad/s
    v_t = [
        c.params["motion_speed_requested"]
        for c in mine
        if c.params.get("motion_speed_requested") and c.params["motion_kind"] == "translate"
    ]
    v_r = [
        c.params["motion_speed_requested"]
        for c in mine
        if c.params.get("motion_speed_requested") and c.params["motion_kind"] == "rotate"
    ]
    assert min(v_t) < 0.025 and max(v_t) > 0.28 and min(v_t) >= 0.02 and max(v_t) <= 0.3
    assert min(v_r) < 0.12 and max(v_r) > 1.4 and min(v_r) >= 0.1 and max(v_r) <= 1.5
    # the gain and eps grids at each lock
    for name in ("elbow", "overhead", "wrist"):
        grid = [c.params for c in mine if c.params["family"] == f"grid_{name}"]
        assert len({p["gains_index"] for p in grid}) == 2
        assert len({p["epsilons_index"] for p in grid}) == 3


def test_starts_and_targets_are_where_the_motion_says(space, sampler):
    spec, cases = space
    model = sampler.model
    seen = collections.Counter()
    for c in ours(cases):
        p = c.params
        if p["motion_kind"] == "joint_line" or seen[p["family"]] >= 6:
            continue
        seen[p["family"]] += 1
        q = model.snap_to(c.scenario.q0, c.scenario.snap_to)
        np.testing.assert_allclose(q, p["q_start"], atol=1e-12)
        s = model.factors(q).measure
        names = model.names
        for lock in p.get("also_at", []):
            assert abs(s[names.index(lock)]) < 1e-12, (p["family"], lock)
        s0 = s[names.index(p["singularity"])]
        assert (abs(s0) < 1e-12) == p["start_exact"]
        kind, ws = p.get("motion_type", "move"), c.scenario.waypoints
        X0 = sampler.pose(q)
        r = X0.translation() - model.shoulder_point
        if kind == "enter" and p["singularity"] == "elbow":
            end = r + np.array(ws[0].offset)
            assert np.linalg.norm(end) == pytest.approx(model.full_reach, abs=1e-9)
            assert ws[0].axis is None
        elif kind in ("enter", "cross"):
            q_t = np.array(p["q_target"])
            s_t = model.factors(q_t).measure[names.index(p["singularity"])]
            assert s_t == pytest.approx(0.0 if kind == "enter" else -s0, abs=1e-12)
            X1 = sampler.pose(q_t)
            np.testing.assert_allclose(
                X0.translation() + ws[0].offset, X1.translation(), atol=1e-12
            )
        elif kind == "overreach":
            # along the ray: to the reach sphere, then motion_distance beyond it, and back
            out, back = ws
            ray = np.array(out.offset)
            to_sphere = np.linalg.norm(ray) - p["motion_distance"]
            on_sphere = r + to_sphere * ray / np.linalg.norm(ray)
            assert np.linalg.norm(on_sphere) == pytest.approx(model.full_reach, abs=1e-9)
            assert np.linalg.norm(r + ray) > model.full_reach + 0.01
            assert np.allclose(back.offset, 0.0)
            assert back.time == pytest.approx(2 * out.time)
        if p.get("motion_speed_requested"):
            f = next(f for f in spec.families if f.name == p["family"])
            legs, leg = len(ws), ws[0].time
            assert c.scenario.duration == pytest.approx(legs * leg + f.motion.settle_s)
            assert leg >= f.motion.min_move_s - 1e-12
            v = p["motion_path"] / leg
            assert v == pytest.approx(p["motion_speed"])
            want = p["motion_speed_requested"]
            if f.motion.speed_cap:
                want = min(want, f.motion.speed_cap * math.sqrt(p["motion_path"]))
            assert v <= want * (1 + 1e-12)
            if leg > f.motion.min_move_s + 1e-9:
                assert v == pytest.approx(want)
        # Type 2 starts on the posture's elbow side where the family asks for it
        f = next(f for f in spec.families if f.name == p["family"])
        if f.start.match_posture:
            s_e = s[names.index("elbow")]
            assert s_e * (-1.0 if p["posture"] == "up" else 1.0) > 0.0, p["family"]
    assert len(seen) >= 20


_BASE = """
name: bad
seed: 1
controllers: [singularity]
baselines: [osc_dls]
families:
  - name: f
    singularity: elbow
    samples: 2
    compare_samples: 1
    start: {measure: [0.01, 0.02], exact: 1, also_at: [wrist]}
    motion: {distance: [-0.04, -0.01], speed: [0.05, 0.1]}
"""


@pytest.mark.parametrize(
    "old, new, key",
    [
        ("speed: [0.05, 0.1]", "speed: [0.1, 0.05]", "families[0].motion.speed"),
        ("speed: [0.05, 0.1]", "speed: [0.0, 0.1]", "families[0].motion.speed"),
        ("speed: [0.05, 0.1]}", "speed: [0.05, 0.1], pace: 2}", "families[0].motion.pace"),
        ("also_at: [wrist]", "also_at: [shoulder]", "families[0].start.also_at[0]"),
        ("also_at: [wrist]", "also_at: [elbow]", "families[0].start.also_at[0]"),
        ("also_at: [wrist]", "also_at: [wrist, wrist]", "families[0].start.also_at[1]"),
        ("motion: {", "motion: {kind: wiggle, ", "families[0].motion.kind"),
        ("motion: {", "motion: {kind: cross, ", "families[0].motion.kind"),
        ("motion: {", "motion: {kind: enter, ", "families[0].start.exact"),
        ("singularity: elbow", "singularity: wrist", "families[0].motion.kind"),
        ("compare_samples: 1", "compare_samples: 3", "families[0].compare_samples"),
        ("baselines: [osc_dls]", "baselines: []", "families[0].compare_samples"),
        ("baselines: [osc_dls]", "baselines: [osc_nothing]", "baselines[0]"),
        ("samples: 2", "samples: 0", "families[0].samples"),
        ("motion: {", "motion: {reference: [0.0, 0.0], ", "families[0].motion.reference"),
        ("motion: {", "motion: {reference: [0.0, 0.0, 0.0], ", "families[0].motion.reference"),
        ("    samples: 2\n", "    samples: 2\n    durations: [2.0]\n", "families[0].durations"),
        ("speed: [0.05, 0.1]}", "speed: [0.05, 0.1], settle_s: -1}", "families[0].motion.settle_s"),
    ],
)
def test_bad_new_keys_name_the_file_and_the_key(tmp_path, old, new, key):
    text = _BASE
    if key == "families[0].motion.kind" and "wrist" in new:
        text = (
            text.replace("motion: {", "motion: {kind: overreach, ")
            .replace("distance: [-0.04, -0.01]", "distance: [0.01, 0.04]")
            .replace("also_at: [wrist]", "also_at: []")
        )
    assert old in text
    path = tmp_path / "bad.yaml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ValueError) as info:
        load_sweep_spec(path)
    assert str(path) in str(info.value) and f"'{key}'" in str(info.value), str(info.value)


def test_the_base_spec_of_the_validation_tests_is_valid(tmp_path):
    path = tmp_path / "ok.yaml"
    path.write_text(_BASE)
    cases = expand_cases(load_sweep_spec(path))
    assert [c.controller for c in cases] == ["singularity", "osc_dls", "singularity"]
    assert expand_cases(load_sweep_spec(path), controllers=["osc_pinv"])[1].controller == (
        "osc_pinv"
    )


_RUN = """
name: space_run
seed: 3
controllers: [singularity]
families:
  - name: enter
    singularity: elbow
    samples: 1
    start: {jitter_rad: 0.1, measure: [0.12, 0.14], exact: 0}
    motion: {kind: enter, angle_deg: [0.0, 10.0], speed: [0.05, 0.05], settle_s: 0.3}
  - name: overreach
    singularity: elbow
    samples: 1
    start: {jitter_rad: 0.1, measure: [0.01, 0.02], exact: 0}
    motion: {kind: overreach, distance: [0.05, 0.05], speed: [0.2, 0.2], settle_s: 0.3}
  - name: cross
    singularity: wrist
    samples: 1
    start: {jitter_rad: 0.1, measure: [0.05, 0.06], exact: 0}
    motion: {kind: cross, speed: [0.4, 0.4], settle_s: 0.3}
  - name: double
    singularity: elbow
    samples: 1
    start: {jitter_rad: 0.1, exact: 1, also_at: [wrist]}
    motion: {distance: [-0.03, -0.03], speed: [0.1, 0.1], settle_s: 0.3}
"""


def test_new_families_run_and_do_what_they_say(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text(_RUN)
    cases = {c.params["family"]: c for c in expand_cases(load_sweep_spec(path))}
    rows = {name: run_case(c, None, hard_kill=False) for name, c in cases.items()}
    for name, r in rows.items():
        assert r["error"] is None, (name, r["error"])
        assert r["metrics"]["sim_time_s"] == pytest.approx(cases[name].scenario.duration, abs=2e-3)
    # Into the elbow lock: the arm ends stretched (|s_e| of a few tenths of a mm at most)
    # at its target, having entered the neighbourhood.
    m = rows["enter"]["metrics"]
    assert "elbow" in m["singularities_entered"] and abs(m["final_measures"]["elbow"]) < 2e-3
    assert m["final_position_error_m"] < 1e-3
    # Beyond reach and back: the target went 5 cm past full reach, which the wrist centre
    # cannot follow (so the position error reached most of it), and it came back.
    m = rows["overreach"]["metrics"]
    assert m["max_position_error_m"] > 0.03
    assert "elbow" in m["singularities_entered"] and m["final_position_error_m"] < 1e-3
    # Through the wrist lock: q5 ends on the other side, as far from it as it started.
    m, p = rows["cross"]["metrics"], rows["cross"]
    s0 = p["start_measure"]
    assert np.sign(m["final_measures"]["wrist"]) == -np.sign(s0)
    assert abs(m["final_measures"]["wrist"]) == pytest.approx(abs(s0), abs=5e-3)
    assert "wrist" in m["singularities_entered"]
    # Out of the elbow lock with the wrist locked: both were active, the elbow is left on
    # the side of the posture (up: s_e < 0) by a margin.
    m = rows["double"]["metrics"]
    assert {"elbow", "wrist"} <= set(m["singularities_entered"])
    assert m["final_measures"]["elbow"] < -0.01
    assert all(math.isfinite(m[k]) for k in ("max_joint_speed_rad_s", "max_torque_ratio"))
    assert set(MOTION_KINDS) == {"move", "enter", "cross", "overreach"}


def _ik_path(sampler, case, dt=0.004):
    """q (rad) along the desired pose trajectory every ``dt`` s to the end of the motion:
    inverse kinematics (Levenberg–Marquardt from the previous solution)."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.multibody.tree import JacobianWrtVariable

    from drake_singular.scenarios.trajectory import build_trajectory

    plant, ctx, frame, W = (
        sampler.plant,
        sampler.context,
        sampler.frame,
        sampler.plant.world_frame(),
    )
    q = sampler.model.snap_to(case.scenario.q0, case.scenario.snap_to)
    traj = build_trajectory(case.scenario, plant, q)
    path = [q]
    for t in np.arange(dt, case.scenario.waypoints[-1].time + dt, dt):
        X_d, q_next = traj.GetPose(min(t, traj.end_time())), q.copy()
        for _ in range(30):
            plant.SetPositions(ctx, q_next)
            X = plant.CalcRelativeTransform(ctx, W, frame)
            turn = AngleAxis((X_d.rotation() @ X.rotation().inverse()).matrix())
            e = np.concatenate([turn.axis() * turn.angle(), X_d.translation() - X.translation()])
            if np.linalg.norm(e) < 1e-11:
                break
            J = plant.CalcJacobianSpatialVelocity(
                ctx, JacobianWrtVariable.kV, frame, np.zeros(3), W, W
            )
            q_next = q_next + np.linalg.solve(J.T @ J + 1e-6 * np.eye(6), J.T @ e)
        path.append(q_next)
        q = q_next
    return np.array(path)


def _required_joint_rates(sampler, case, dt=0.004):
    """Peak |q̇| (rad/s, per joint) the desired motion itself needs (:func:`_ik_path`)."""
    return np.abs(np.diff(_ik_path(sampler, case, dt), axis=0)).max(axis=0) / dt


@pytest.mark.parametrize("family", ["elbow_exit_fast_up", "elbow_exit_fast_down"])
def test_the_longest_fast_elbow_exits_stay_out_of_the_joint_limit_buffers(space, sampler, family):
    # Leaving the stretched elbow with the orientation held turns q5 by up to 0.6 rad (up on
    # the elbow-up side): each posture's family starts q5 where its longest exits keep every
    # joint outside the 5° buffer in which the limit level holds it (from q5 = 1.1 elbow-up,
    # 6 of 40 ended 2-51 mm off a target the limits made unreachable).
    from drake_singular.laws.joint_space import DEFAULT_LIMIT_BUFFER

    _, cases = space
    mine = [c for c in ours(cases) if c.params["family"] == family]
    longest = sorted(mine, key=lambda c: c.params["motion_distance"])[:3]  # most negative
    lo = sampler.plant.GetPositionLowerLimits()
    hi = sampler.plant.GetPositionUpperLimits()
    for c in longest:
        path = _ik_path(sampler, c, dt=0.01)
        margin = np.minimum(path - lo, hi - path).min()
        assert margin > DEFAULT_LIMIT_BUFFER, (c.case_id, np.degrees(margin))


@pytest.mark.parametrize(
    "family",
    [
        "elbow_exit_slow",
        "elbow_exit_fast_up",
        "elbow_exit_fast_down",
        "elbow_enter_slow",
        "elbow_enter_fast",
        "overhead_exit",
        "overhead_exit_inplane",
        "overhead_cross_fast",
        "overhead_enter",
        "wrist_cross_fast",
        "wrist_enter",
    ],
)
def test_the_fastest_motion_of_each_tracked_family_is_feasible(space, sampler, family):
    # The families whose criteria bound the tracking error throughout: the desired path of
    # their most demanding case (the highest speed per √path, what the speed caps bound)
    # needs joint rates under the PUMA's 3 rad/s limit.
    _, cases = space
    mine = [c for c in ours(cases) if c.params["family"] == family]
    worst = max(mine, key=lambda c: c.params["motion_speed"] / math.sqrt(c.params["motion_path"]))
    assert _required_joint_rates(sampler, worst).max() < 3.0
