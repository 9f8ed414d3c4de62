"""The compiled numeric-model tick (laws.compiled_numeric, kernels.numeric*) against the
numpy model and law, the oracle.

- the analysis kernel = ``GenericSingularities.analyze`` (Types, reach signs, turn axes
  present or not, measures, gradients, direction Jacobians, biases, couplings, hold
  Jacobians) on the PUMA, the iiwa 14, planar chains and the UR5e-like arm;
- two SingularityControllers (compiled default, ``law=ChangKhatibLaw.from_setup``) given
  the same inputs at random states snapped exactly onto and moved 1e-8 … 3e-2 off each
  robot's locks and their combinations, with random velocities, desired motion, held
  directions, remembered sides and nominal postures: τ (clipped and unclipped) to 1e-9
  relative, the diagnostics to 1e-9; ≥ 1,000 states per robot in the slow tests;
- the logged states of the iiwa scenarios and of the UR5e-like crossings, replayed.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from _numeric_pair import NumericPair, random_case
from pydrake.multibody.tree import JacobianWrtVariable

from drake_singular.experiments.bench.scaling import PLANAR_ROWS, planar_chain
from drake_singular.kernels import layout as L
from drake_singular.kernels.coupled import NUM_SF_COLS, SF_COUP, SF_HASCOUP, SF_HASHOLD
from drake_singular.kernels.numeric import NF_WITHIN, numeric_analysis
from drake_singular.laws.chang_khatib import ChangKhatibLaw
from drake_singular.laws.compiled_numeric import CompiledNumericLaw, numeric_constants
from drake_singular.laws.joint_space import VelocityLimits
from drake_singular.robots import get_robot
from drake_singular.singularities.base import CONTROL_RADIUS
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.arguments import controller_setup
from drake_singular.systems.controller import SingularityController


# ------------------------------------------------------------------ the arms and their locks
class Arm:
    """A plant, its operational frame, task rows and lock snappers (name → q ↦ q on it)."""

    def __init__(self, plant, frame, rows, locks):
        self.plant, self.frame, self.rows, self.locks = plant, frame, rows, locks
        self.n = plant.num_velocities()

    def snapped(self, rng):
        """A random q (rad) on a random subset of the locks, moved off by 0 (a third of the
        cases) or 1e-8 … 3e-2 rad on each snapped joint."""
        q = rng.uniform(-2.5, 2.5, self.n)
        names = list(self.locks)
        r = int(rng.integers(0, len(names) + 1))
        subset = [names[i] for i in rng.permutation(len(names))[:r]]
        for name in subset:
            q = self.locks[name](q)
        if subset and rng.random() > 1 / 3:
            q = q + rng.choice([-1.0, 1.0], self.n) * 10.0 ** rng.uniform(-8, -1.5, self.n)
        return q, subset


def _set(j, value):
    def snap(q):
        q = q.copy()
        q[j] = value
        return q

    return snap


@pytest.fixture(scope="module")
def arms(puma):
    from _ur5e import make_ur5e, shoulder_q2

    out = {}
    elbow = math.atan2(-0.4318, 0.0203)
    out["puma560"] = Arm(
        puma.plant,
        puma.frame,
        None,
        {
            "wrist": _set(4, 0.0),
            "elbow": _set(2, elbow),
            "overhead": lambda q: puma.model.snap_to(q, ("overhead",)),
        },
    )
    spec = get_robot("iiwa14")
    plant = spec.make_plant()
    out["iiwa14"] = Arm(
        plant,
        spec.operational_frame(plant),
        spec.task_rows,
        {"elbow": _set(3, 0.0), "shoulder": _set(1, 0.0), "wrist": _set(5, 0.0)},
    )
    plant, ee = planar_chain(6)
    out["planar6"] = Arm(
        plant,
        ee,
        PLANAR_ROWS,
        {f"q{j}": _set(j, 0.0 if j % 2 else math.pi) for j in range(1, 6)},
    )
    ur = make_ur5e()

    def shoulder(q):
        q = q.copy()
        q[1] = shoulder_q2(q[0], 1.6, q[3], q[4], q[5])
        q[2] = 1.6
        return q

    out["ur5e"] = Arm(
        ur,
        ur.GetFrameByName("tool0"),
        None,
        {"elbow": _set(2, 0.0), "wrist": _set(4, 0.0), "shoulder": shoulder},
    )
    return out


ARMS = ("puma560", "iiwa14", "planar6", "ur5e")


@pytest.fixture(scope="module")
def pairs(arms):
    return {name: NumericPair.for_arm(a.plant, a.frame, a.rows) for name, a in arms.items()}


# ------------------------------------------------------------------ where it applies
def test_compiled_numeric_where_it_applies(arms, puma):
    iiwa = arms["iiwa14"]
    default = SingularityController(iiwa.plant, iiwa.frame)
    assert type(default.law()) is CompiledNumericLaw  # the iiwa's default model is numeric
    numpy_law = SingularityController(iiwa.plant, iiwa.frame, law=ChangKhatibLaw.from_setup)
    assert type(numpy_law.law()) is ChangKhatibLaw
    fd = GenericSingularities(iiwa.plant, iiwa.frame, derivatives="finite_difference")
    assert type(SingularityController(iiwa.plant, iiwa.frame, singularities=fd).law()) is (
        ChangKhatibLaw
    )
    # a model of another operational point than the controller's: the numpy law
    other = GenericSingularities(iiwa.plant, iiwa.frame, p_EoEp_E=(0.0, 0.0, 0.1))
    ctrl = SingularityController(iiwa.plant, iiwa.frame, singularities=other)
    assert type(ctrl.law()) is ChangKhatibLaw
    setup = controller_setup(
        iiwa.plant, iiwa.frame, p_EoEp_E=(0, 0, 0), singularities=other, gains=None,
        postures=None, control_period=1e-3, on_invalid_input="raise", effort_limits=None,
        task_rows=None, joint_limits="plant", velocity_limits="plant", posture="auto",
    )  # fmt: skip
    assert numeric_constants(other, setup) is None


# ------------------------------------------------------------------ the analysis kernel
def _kernel_analysis(model, plant, frame, q, v, *, control=True):
    """The kernel's analysis and the numpy model's: ``control`` as the controller runs
    both (the Type test within CONTROL_RADIUS ε, ``analyze_for_control``), else every
    candidate classified (``analyze``)."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(ctx, np.r_[q, v])
    W = plant.world_frame()
    p = np.asarray(model._p, float)
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, p, W, W)
    X = plant.CalcRelativeTransform(ctx, W, frame)
    p_Ep = X.translation() + X.rotation().matrix() @ p
    rows, tpos, rpos, chain, nf, ni = _constants(model, plant, frame)
    assert nf[NF_WITHIN] == CONTROL_RADIUS
    if not control:
        nf = nf.copy()
        nf[NF_WITHIN] = 0.0
    k, n = len(model.names), plant.num_velocities()
    sf, grad = np.zeros((k, NUM_SF_COLS)), np.zeros((k, n))
    djac, hold = np.zeros((k, 3, n)), np.zeros((k, 3, n))
    status = numeric_analysis(
        np.array(J), p_Ep, np.asarray(v, float), rows, tpos, rpos, chain, nf, ni, sf, grad,
        djac, hold,
    )  # fmt: skip
    analyze = model.analyze_for_control if control else model.analyze
    return status, analyze(plant, ctx, v), sf, grad, djac, hold


def _conditioning(model, plant, frame, q):
    """(max(1, 1e-7 κ), max(1, (1e-3 κ)²)), κ = σ_max/σ_min of J_v: next to a
    translational lock J_v⁺ (in the rotational block's P and its derivatives; its second
    derivative in vᵀ∇²σ v goes as κ²) amplifies rounding; both the kernel and numpy
    round (numba's BLAS is SciPy's build, numpy's its own), so they agree only to that."""
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, q)
    W = plant.world_frame()
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, model._p, W, W)
    rows = [r for r in model._rows if r >= 3]
    if not rows:
        return 1.0, 1.0
    s = np.linalg.svd(J[rows], compute_uv=False)
    ratio = s[0] / max(s[-1], 1e-300)
    return max(1.0, 1e-7 * ratio), max(1.0, (1e-3 * ratio) ** 2)


def _constants(model, plant, frame):
    class _Setup:
        pass

    s = _Setup()
    s.plant, s.frame_E, s.p_EoEp_E = plant, frame, np.asarray(model._p, float)
    c = numeric_constants(model, s)  # type: ignore[arg-type]
    assert c is not None
    return c


@pytest.mark.parametrize("control", [True, False], ids=["for_control", "all_classified"])
@pytest.mark.parametrize("name", ARMS)
def test_analysis_kernel_equals_the_numpy_model(arms, name, control):
    """Every field of every reported singularity (the turn axis where it is used, inside
    twice the neighbourhood: outside, the leading right vector of ∂u/∂q N may be a near-tie
    of singular values neither law reads), 200 states on and around the locks."""
    arm = arms[name]
    model = GenericSingularities(arm.plant, arm.frame, task_rows=arm.rows)
    rng = np.random.default_rng(12)
    checked = fallbacks = unclassified = 0
    for t in range(200):
        q, _ = arm.snapped(rng)
        v = np.zeros(arm.n) if t % 4 == 0 else rng.normal(0, 0.5, arm.n)
        status, sings, sf, grad, djac, hold = _kernel_analysis(
            model, arm.plant, arm.frame, q, v, control=control
        )
        if status:
            fallbacks += 1
            continue
        cond, cond2 = _conditioning(model, arm.plant, arm.frame, q)
        for i, s in enumerate(sings):
            row = sf[i]
            assert row[L.SF_TYPE] == s.type, (name, s.name, q)
            far = not s.measure < CONTROL_RADIUS * s.epsilon
            assert (s.type == 0) == (control and far), (s.type, s.measure, s.epsilon)
            unclassified += s.type == 0
            assert row[L.SF_REACH] == s.reach_sign
            assert row[L.SF_KIND] == (0.0 if s.kind == "rotational" else 1.0)
            assert row[L.SF_EPS] == s.epsilon
            assert bool(row[L.SF_HASTURN]) == (s.turn_axis is not None)
            assert bool(row[SF_HASCOUP]) == (s.coupling is not None)
            assert bool(row[SF_HASHOLD]) == (s.hold_jacobian is not None)
            pairs = [
                ("measure", row[L.SF_MEAS], s.measure),
                ("bias", row[L.SF_BIAS], s.measure_bias),
                ("direction", row[L.SF_DIR : L.SF_DIR + 6], s.direction),
                ("gradient", grad[i], s.gradient),
            ]
            if s.direction_jacobian is None:  # unclassified: the kernel skips it too
                assert s.type == 0 and not np.any(djac[i]) and row[L.SF_BIAS] == 0.0
            else:
                pairs.append(("direction_jacobian", djac[i], s.direction_jacobian))
            if s.coupling is not None:
                pairs.append(("coupling", row[SF_COUP : SF_COUP + 3], s.coupling))
            if s.hold_jacobian is not None:
                pairs.append(("hold_jacobian", hold[i], s.hold_jacobian))
            if s.turn_axis is not None and s.measure < 2 * s.epsilon:
                # up to its sign: an SVD's leading vector, whose sign rounding may flip
                # next to a lock (σ = 5e-8), and the law turns ⟂ to it with a sense of
                # its own (targets.type2_target)
                axis = row[L.SF_TURN : L.SF_TURN + 3]
                sense = 1.0 if axis @ s.turn_axis >= 0 else -1.0
                pairs.append(("turn_axis", sense * axis, s.turn_axis))
            # Conditioning, not arithmetic: w = Aᵀu/σ carries rounding/σ (σ of 1e-8, just
            # above the exact-zero cut, puts 1e-9 on ∂σ/∂q in numpy and the kernel alike;
            # 3.5e-5 at σ = 8.6e-8 on Python 3.12, whose SciPy BLAS differs more),
            # and N Nᵀ of a reduced Jacobian with a nearly lost row is as sensitive: 1e-6
            # of each field's scale (the tick tests hold τ to 1e-9).
            own = max(1.0, 1e-5 / s.measure) if s.measure > 0 else 1e9
            for field, got, want in pairs:
                tol = 1e-6 * max(1.0, float(np.max(np.abs(want)))) * cond
                if field == "gradient":
                    tol *= own
                if field == "bias" and (s.measure < 1e-3 or cond2 > 1.0):
                    # its 1/σ and κ³ terms amplify the last bits in which numba's BLAS
                    # (SciPy's build) and numpy's differ: bounded by the τ tests instead
                    continue
                err = float(np.max(np.abs(got - want)))
                assert err <= tol, (name, s.name, field, err, tol, s.measure, q, got, want)
        checked += 1
    assert checked >= 100, (checked, fallbacks)
    assert (unclassified > 0) == control, unclassified


def test_exact_translational_lock_falls_back(arms, pairs):
    """Exactly at the PUMA's elbow lock (J_v at the wrist centre loses rank) the numpy
    model takes its finite-difference fallback, and so the compiled tick hands the tick
    to the numpy law (equal, since it is the numpy law)."""
    arm = arms["puma560"]
    model = GenericSingularities(arm.plant, arm.frame)
    q = arm.locks["elbow"](np.array([0.3, -0.5, 0.0, 0.4, 0.6, 0.1]))
    assert _kernel_analysis(model, arm.plant, arm.frame, q, np.zeros(6))[0] == 1
    pair = pairs["puma560"]
    before = pair.oracle_ticks
    rng = np.random.default_rng(0)
    pair.assert_equal(*random_case(pair, arm.plant, arm.frame, q, rng))
    assert pair.oracle_ticks == before + 1


@pytest.mark.parametrize("name", ("iiwa14", "ur5e"))
def test_a_joint_past_its_guard_speed_hands_the_tick_to_the_numpy_law(arms, name):
    """The speed guard (a bound on each joint's acceleration that stops it at 95 % of its
    velocity limit) acts in the numpy law; the kernels tell when it does. It is off by
    default with the numeric model (see BUILD_NOTES, "The speed guard"); asked for, the
    compiled numeric tick hands a tick where it binds to the numpy law, so both give the
    guarded torque; off, both give the same unguarded one."""
    arm = arms[name]
    assert not SingularityController(arm.plant, arm.frame).law().config.velocity_limits.guard
    rng = np.random.default_rng(7)
    n = arm.plant.num_velocities()
    q = np.full(n, 0.4)  # away from every lock: the guard is the only reason to hand over
    limits = VelocityLimits.from_plant(arm.plant).limits
    v = np.zeros(n)
    v[1] = 0.99 * limits[1]  # past its guard speed (95 %): a stiff guard (2000/s) slows it
    for guard in (True, False):
        vel = VelocityLimits.from_plant(arm.plant, guard=guard, kd=2000.0)
        pair = NumericPair.for_arm(arm.plant, arm.frame, arm.rows, velocity_limits=vel)
        case = random_case(pair, arm.plant, arm.frame, q, rng)
        pair.assert_equal(np.r_[q, v], *case[1:])
        assert pair.oracle_ticks == (1 if guard else 0)


# ------------------------------------------------------------------ the tick
#: Within this of a lock (m or dimensionless) two locks at once amplify the last-bit
#: differences of the analysis up to ~1e8 in τ (UR5e-like shoulder + wrist at 1.1e-3 and
#: 6e-3 on Python 3.12: analysis 1e-13 apart, τ 1.6e-5): counted there, not asserted.
NEAR = 1e-2


def _ticks(pairs, arms, name, count, seed):
    """``count`` random cases; returns (ticks handed to the numpy law, the cases whose τ
    differs by more than 1e-9 relative, with the smallest measure there). Every case
    whose measures are all ≥ NEAR must agree to 1e-9 (and every case in its weights,
    measures, directions and task error)."""
    arm, pair = arms[name], pairs[name]
    rng = np.random.default_rng(seed)
    before = pair.oracle_ticks
    off = []
    for t in range(count):
        q, _ = arm.snapped(rng)
        case = random_case(pair, arm.plant, arm.frame, q, rng, moving=t % 5 != 0)
        a, b = pair.evaluate(*case)
        for key in ("weights", "measures", "directions", "task_error"):
            assert np.allclose(a[key], b[key], rtol=1e-9, atol=1e-9), (key, a[key], b[key])
        err = 0.0
        for key in ("actuation", "tau_unclipped"):
            scale = max(float(np.max(np.abs(b[key]))), 1.0)
            err = max(err, float(np.max(np.abs(a[key] - b[key]))) / scale)
        if float(np.min(b["measures"])) >= NEAR and err > 1e-9:
            # Away from the locks the two agree unless the state is at one of the
            # hierarchy's cut-offs, where the numpy law itself jumps when q moves by an
            # ulp (UR5e, seed 4, tick 92: min measure 0.025, one ulp of q₁ moves τ by
            # 4.8e-3 relative, the kernel is 4.4e-8 off on this AMD EPYC).
            jump = _ulp_sensitivity(pair, case, b)
            assert jump >= 0.1 * err, (t, err, jump, a["tau_unclipped"], b["tau_unclipped"])
        if float(np.min(b["measures"])) >= NEAR and err <= 1e-9:
            assert np.allclose(a["held"], b["held"], rtol=1e-9, atol=1e-12)
        elif err > 1e-9:
            off.append((t, err, float(np.min(b["measures"]))))
    return pair.oracle_ticks - before, off


def _ulp_sensitivity(pair, case, b):
    """The largest relative change of the numpy law's τ when one joint angle of the
    case's state moves by one ulp either way (not counted as the pair's ticks)."""
    counts = pair.ticks, pair.oracle_ticks
    x = case[0]
    ref = b["tau_unclipped"]
    scale = max(float(np.max(np.abs(ref))), 1.0)
    jump = 0.0
    for j in range(pair.n):
        for toward in (-np.inf, np.inf):
            x2 = x.copy()
            x2[j] = np.nextafter(x[j], toward)
            _, b2 = pair.evaluate(x2, *case[1:])
            jump = max(jump, float(np.max(np.abs(b2["tau_unclipped"] - ref))) / scale)
    pair.ticks, pair.oracle_ticks = counts
    return jump


@pytest.mark.parametrize("name", ARMS)
def test_compiled_numeric_equals_numpy(pairs, arms, name):
    """60 states per arm: τ to 1e-9 wherever every measure is ≥ 1e-2, and on most of the
    rest (see the 1,000-state test for why not all)."""
    handed, off = _ticks(pairs, arms, name, 60, seed=3)
    assert handed <= 45  # the kernels run most ticks (the rest: exact locks, speed limits)
    assert len(off) <= 6, off


@pytest.mark.slow
@pytest.mark.parametrize("name", ARMS)
def test_compiled_numeric_equals_numpy_1000_states(pairs, arms, name):
    """1,000 states per arm in and around its locks and their combinations: τ to 1e-9
    relative on every state whose measures are all ≥ 1e-2 (unless the numpy law there
    jumps by more when q moves by an ulp: a cut-off, :func:`_ulp_sensitivity`), and on
    ≥ 92 % of the rest.

    Measured (seed 4, Python 3.11; kernel-run states, the others handed to the numpy
    law): PUMA 4 of 230 off, iiwa 40 of 631, planar chain 0 of 943, UR5e-like 9 of 920,
    all within 3.2e-4 (m or dimensionless) of a lock, most of two or three at once: there
    the law is discontinuous in rounding (a direction task's eigenvalue at its
    pseudo-inverse cut-off, Λ ~ 1/σ² of a nearly lost row) and the kernel's analysis,
    equal to numpy's to ~1e-13 elsewhere, differs from it in the last bits (numba
    multiplies C copies with SciPy's BLAS where numpy multiplies strided views with its
    own: BUILD_NOTES)."""
    handed, off = _ticks(pairs, arms, name, 1000, seed=4)
    ran = 1000 - handed
    assert ran >= 200, handed
    assert len(off) <= 0.08 * ran, (len(off), ran, off)


def test_lock_combinations_exactly(pairs, arms):
    """Every combination of each arm's locks, exactly on it, at rest and moving."""
    rng = np.random.default_rng(5)
    for name in ARMS:
        arm, pair = arms[name], pairs[name]
        for r in range(len(arm.locks) + 1):
            for subset in itertools.combinations(arm.locks, r):
                q = rng.uniform(-2.5, 2.5, arm.n)
                for lock in subset:
                    q = arm.locks[lock](q)
                for moving in (False, True):
                    case = random_case(pair, arm.plant, arm.frame, q, rng, moving=moving)
                    pair.assert_equal(*case)


# ------------------------------------------------------------------ logged states
def _replay(pair, states, desired, q_nominal):
    """Each logged state with its desired inputs, carrying the compiled tick's held
    directions and sides forward as the controller's update does."""
    held = np.zeros((pair.k, 3))
    sides = np.zeros((pair.k, pair.n))
    for x, (X, V, A) in zip(states, desired, strict=True):
        a, _ = pair.assert_equal(x, X, V, A, held, sides, q_nominal)
        held = a["held"]
        new = pair.sides_after()
        if new is not None:
            sides = new


IIWA_SCENARIOS = ["iiwa_elbow_stretch", "iiwa_joint_limit", "iiwa_wrist_line"]


@pytest.mark.slow
@pytest.mark.parametrize("name", IIWA_SCENARIOS)
def test_replay_of_the_iiwa_scenarios(name):
    from drake_singular.experiments.bench.tick import _desired_inputs
    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.closed_loop import build_closed_loop
    from drake_singular.scenarios.controllers import make_singularity_controller
    from drake_singular.scenarios.run import run_scenario

    sc = load_scenario(name)
    log = run_scenario(sc).log
    loop = build_closed_loop(sc, log_ports=None)
    pair = NumericPair(
        lambda law: make_singularity_controller(
            loop.control_plant, loop.frame, sc, loop.effort_limits, law=law
        )
    )
    states = [np.r_[q, v] for q, v in zip(log["q"], log["v"], strict=True)]
    desired = [_desired_inputs(loop.trajectory, t) for t in log["t"]]
    _replay(pair, states, desired, np.asarray(log["q"][0]))


@pytest.mark.slow
@pytest.mark.parametrize("line", ["SHOULDER_LINE", "ELBOW_LINE", "WRIST_LINE"])
def test_replay_of_the_ur5e_crossings(line):
    import _ur5e

    run = _ur5e.run_line(getattr(_ur5e, line))
    log = run["log"]
    plant = _ur5e.make_ur5e()
    frame = plant.GetFrameByName("tool0")
    pair = NumericPair(
        lambda law: SingularityController(plant, frame, law=law, control_period=_ur5e.TIME_STEP)
    )
    source = _ur5e.JointLinePoseSource(_ur5e.make_ur5e(), "tool0", getattr(_ur5e, line))
    sctx = source.CreateDefaultContext()
    desired = []
    for t in log["t"]:
        sctx.SetTime(float(t))
        desired.append(tuple(source.GetOutputPort(p).Eval(sctx) for p in ("X_WE", "V_WE", "A_WE")))
    states = [np.r_[q, v] for q, v in zip(log["q"], log["v"], strict=True)]
    _replay(pair, states, desired, None)
