"""SingularityController without a simulator: FixValue the inputs, Eval the outputs,
check physical identities (plain OSC away from singularities, decoupling of the
reduced task inside, continuity across the neighbourhood boundary, finiteness exactly
at singularities); and one Diagram composed from scratch as a user would.

Bad inputs (issue 7): NaN/inf on every input port raises a ValueError naming the port
and showing the value (default), or, with ``on_invalid_input="hold"``, outputs gravity
compensation plus joint damping (checked against the plant: −τ_g(q) − k_d,null·M(q)v)
and sets ``input_fault``. Wrong sizes and types are rejected by Drake at FixValue or
Connect, with the port's name.
"""

import math

import numpy as np
import pytest
from _robots import puma_dh
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from pydrake.trajectories import PiecewisePose

import drake_singular as ds
from drake_singular.laws.chang_khatib import ControllerGains, pose_error
from drake_singular.laws.targets import blend_weight, reach_tracked
from drake_singular.opspace import dynamically_consistent_inverse, eval_opspace_terms, lambda_
from drake_singular.singularities import Puma560Singularities, reduced_jacobian
from drake_singular.systems.controller import (
    PoseTrajectorySource,
    SingularityController,
    add_singularity_controller,
)

Q3_STAR = puma_dh().q3_elbow_lock
LIMITS = np.array([97.6, 186.4, 89.4, 24.2, 20.1, 21.3])


def _controller(puma_plant, **kw):
    return SingularityController(puma_plant, puma_plant.GetFrameByName("link6"), **kw)


ZERO6 = np.zeros(6)


def _eval(ctrl, puma_plant, q, v, X_d, V_d=ZERO6, A_d=ZERO6, output="actuation"):
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, v])
    ctrl.GetInputPort("X_WE_desired").FixValue(ctx, X_d)
    ctrl.GetInputPort("V_WE_desired").FixValue(ctx, V_d)
    ctrl.GetInputPort("A_WE_desired").FixValue(ctx, A_d)
    return ctrl.GetOutputPort(output).Eval(ctx), ctx


def _pose(puma_plant, q):
    ctx = puma_plant.CreateDefaultContext()
    puma_plant.SetPositions(ctx, q)
    return puma_plant.CalcRelativeTransform(
        ctx, puma_plant.world_frame(), puma_plant.GetFrameByName("link6")
    )


def test_ports_are_named_as_documented(puma_plant):
    ctrl = _controller(puma_plant)
    inputs = {ctrl.get_input_port(i).get_name() for i in range(ctrl.num_input_ports())}
    outputs = {ctrl.get_output_port(i).get_name() for i in range(ctrl.num_output_ports())}
    assert inputs == {"estimated_state", "X_WE_desired", "V_WE_desired", "A_WE_desired"}
    assert {"actuation", "singularity_measures", "singularity_active", "task_error"} <= outputs
    assert ctrl.singularity_names() == ("elbow", "overhead", "wrist")


def test_plain_osc_away_from_singularities(puma_plant):
    """Outside every neighbourhood the torque is Jᵀ(Λ F* + μ) + g exactly."""
    rng = np.random.default_rng(3)
    gains = ControllerGains()
    ctrl = _controller(puma_plant, gains=gains, effort_limits=np.full(6, 1e6))  # no clipping here
    ctx = puma_plant.CreateDefaultContext()
    q = np.array([0.2, 0.6, -0.4, 0.3, 0.9, -0.2])  # s_e = 0.39 m, s_o = 0.15 m, s5 = 0.78
    v = rng.normal(scale=0.3, size=6)
    X_d = _pose(puma_plant, q + 0.01)
    V_d, A_d = rng.normal(size=6) * 0.1, rng.normal(size=6) * 0.1
    tau, cctx = _eval(ctrl, puma_plant, q, v, X_d, V_d, A_d)
    active = ctrl.GetOutputPort("singularity_active").Eval(cctx)
    assert not np.any(active)
    puma_plant.SetPositions(ctx, q)
    puma_plant.SetVelocities(ctx, v)
    t = eval_opspace_terms(puma_plant, ctx, puma_plant.GetFrameByName("link6"))
    e = pose_error(X_d, t.X_WE)
    Kp = np.r_[[gains.kp_orientation] * 3, [gains.kp_position] * 3]
    Kd = np.r_[[gains.kd_orientation] * 3, [gains.kd_position] * 3]
    F = A_d + Kd * (V_d + (Kp / Kd) * e - t.V_WE)
    L = lambda_(t.J, t.A)
    Jbar = dynamically_consistent_inverse(t.J, t.A, Lambda=L)
    mu = Jbar.T @ t.b - L @ t.Jdotv
    expected = t.J.T @ (L @ F + mu) + t.g
    np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-9)
    # The closed-loop identity with the plant's own dynamics: J v̇ + J̇v = F*.
    vdot = np.linalg.solve(t.A, tau - t.b - t.g)
    np.testing.assert_allclose(t.J @ vdot + t.Jdotv, F, rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize(
    "q",
    [
        (0.0, 0.3, Q3_STAR, 0.0, 0.0, 0.0),  # elbow + wrist (paper Fig. 4 start)
        (0.0, math.pi / 2, Q3_STAR, 0.0, 0.0, 0.0),  # elbow + overhead + wrist
        (0.1, 0.3, -0.8, 0.4, 0.0, 0.2),  # wrist
        (0.0, 0.3, Q3_STAR, 0.4, 0.6, 0.2),  # elbow
    ],
)
def test_exact_singularities_give_finite_bounded_torques(puma_plant, q):
    ctrl = _controller(puma_plant)
    rng = np.random.default_rng(0)
    X = _pose(puma_plant, q)
    for _ in range(5):
        X_d = RigidTransform(X.rotation(), X.translation() + rng.normal(scale=0.05, size=3))
        tau, ctx = _eval(
            ctrl,
            puma_plant,
            np.array(q),
            rng.normal(scale=0.5, size=6),
            X_d,
            rng.normal(scale=0.5, size=6),
            rng.normal(scale=2.0, size=6),
        )
        assert np.all(np.isfinite(tau))
        assert np.all(np.abs(tau) <= LIMITS + 1e-12)
    measures = ctrl.GetOutputPort("singularity_measures").Eval(ctx)
    active = ctrl.GetOutputPort("singularity_active").Eval(ctx)
    exact = np.abs(measures) < 1e-12
    assert np.all(active[exact] == 1.0)


def test_reduced_task_is_decoupled_inside_the_neighbourhood(puma_plant):
    """Deep inside (w = 1) the rows the strategy keeps get exactly Eᵀ F*, whatever the
    null-space strategies do: J_r v̇ + J̇_r v = Eᵀ F* with the plant's own dynamics."""
    gains = ControllerGains()
    ctrl = _controller(puma_plant, gains=gains, effort_limits=np.full(6, 1e6))
    q = np.array([0.0, 0.3, Q3_STAR + 0.01, 0.2, 0.02, 0.0])  # s_e ≈ 4 mm, s5 = 0.02
    v = np.array([0.05, -0.1, 0.2, 0.1, -0.05, 0.1])
    X = _pose(puma_plant, q)
    X_d = RigidTransform(X.rotation(), X.translation() + [0.002, -0.001, 0.003])
    V_d = np.array([0.0, 0.01, 0.0, 0.02, 0.0, -0.01])
    tau, cctx = _eval(ctrl, puma_plant, q, v, X_d, V_d)
    ctx = puma_plant.CreateDefaultContext()
    puma_plant.SetPositions(ctx, q)
    puma_plant.SetVelocities(ctx, v)
    t = eval_opspace_terms(puma_plant, ctx, puma_plant.GetFrameByName("link6"))
    model = Puma560Singularities(puma_plant)
    sings = model.analyze(puma_plant, ctx, v)
    act = [s for s in sings if s.active]
    assert [s.name for s in act] == ["elbow", "wrist"]
    J_r, E, _ = reduced_jacobian(t.J, [s.direction for s in act], [s.kind for s in act])
    # X_d is beyond full reach: F* tracks the reach sphere's nearest point, moved by the
    # elbow's weight (laws.targets.reach_tracked)
    reach = model.type1_reach("elbow", X_d.translation())
    assert reach is not None
    w = blend_weight(sings[0].measure, sings[0].epsilon, gains.blend)
    p_t, V_d, _ = reach_tracked(X_d.translation(), V_d, np.zeros(6), reach, w)
    e = pose_error(RigidTransform(X_d.rotation(), p_t), t.X_WE)
    Kp = np.r_[[gains.kp_orientation] * 3, [gains.kp_position] * 3]
    Kd = np.r_[[gains.kd_orientation] * 3, [gains.kd_position] * 3]
    F = Kd * (V_d + (Kp / Kd) * e - t.V_WE)
    vdot = np.linalg.solve(t.A, tau - t.b - t.g)
    np.testing.assert_allclose(J_r @ vdot + E.T @ t.Jdotv, E.T @ F, atol=1e-8)
    # ... and the elbow measure follows its own task: the null space is used.
    assert abs(sings[0].gradient @ vdot) > 1e-3


def test_hand_over_is_continuous_across_the_boundary(puma_plant):
    """The torque is continuous where the elbow and wrist weights switch on or saturate:
    a 1e-7 rad change of q across |s| = ε and |s| = βε changes τ by < 1e-4 N·m."""
    ctrl = _controller(puma_plant)
    model = Puma560Singularities(puma_plant)
    eps_e, beta = model.epsilons["elbow"], ControllerGains().blend
    base = np.array([0.0, 0.3, 0.0, 0.1, 0.5, 0.0])
    X_d = _pose(puma_plant, base.copy() + [0, 0, Q3_STAR + 0.1, 0, 0, 0])
    v = np.array([0.0, 0.1, -0.2, 0.0, 0.1, 0.0])
    for s_target in (eps_e, beta * eps_e):
        # q3 where s_e = d4 c3 + a3 s3 = s_target (on the bent side of the lock)
        q3 = Q3_STAR + math.asin(s_target / puma_dh().l3)
        taus = []
        for dq in (-1e-7, 1e-7):
            q = base.copy()
            q[2] = q3 + dq
            taus.append(_eval(ctrl, puma_plant, q, v, X_d)[0])
        assert np.max(np.abs(taus[1] - taus[0])) < 1e-4


def test_composed_into_a_users_diagram():
    """A user's own Diagram: own plant and control plant, a circular wrist-centre arc
    that none of the scenarios uses; the arm tracks it to well under a millimetre."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(1e-3))
    ds.add_puma560(plant)
    plant.Finalize()
    control_plant = MultibodyPlant(0.0)
    ds.add_puma560(control_plant)
    control_plant.Finalize()
    q0 = np.array([0.3, 0.5, -1.0, 0.2, 0.7, 0.1])
    X0 = _pose(control_plant, q0)
    times = np.linspace(0.0, 1.0, 11)
    poses = [
        RigidTransform(
            X0.rotation(), X0.translation() + 0.05 * np.array([math.cos(a) - 1.0, math.sin(a), 0.0])
        )
        for a in np.linspace(0.0, math.pi / 2, len(times))
    ]
    traj = PiecewisePose.MakeCubicLinearWithEndLinearVelocity(
        times, poses, np.zeros(3), np.zeros(3)
    )
    ctrl, source = add_singularity_controller(
        builder, plant, control_plant, control_plant.GetFrameByName("link6"), traj
    )
    assert isinstance(source, PoseTrajectorySource)
    err_log = LogVectorOutput(ctrl.GetOutputPort("task_error"), builder, 0.0)
    tau_log = LogVectorOutput(ctrl.GetOutputPort("actuation"), builder, 0.0)
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), q0)
    sim.AdvanceTo(1.2)
    e = err_log.FindLog(root).data()
    tau = tau_log.FindLog(root).data()
    assert np.all(np.isfinite(tau))
    assert np.max(np.linalg.norm(e[3:], axis=0)) < 2e-3  # m: the arc starts with a velocity
    assert np.linalg.norm(e[3:, -1]) < 1e-3
    assert np.max(np.linalg.norm(e[:3], axis=0)) < 5e-3  # rad


@pytest.mark.parametrize("stepping", ["sampled", "discrete_update", "continuous"])
def test_crossing_the_wrist_lock_in_a_users_diagram_of_each_plant_kind(stepping):
    """The held-direction update (an unrestricted update) under every way a user's
    MultibodyPlant steps: discrete with sampled output ports (Drake's default; its step is
    an unrestricted update too), discrete by a plain discrete update, and continuous. The
    line through the wrist lock (held directions in use) is tracked to the scenario's
    criteria under each, and the direction is held: the port shows it nonzero."""
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig

    from drake_singular.scenarios import load_scenario
    from drake_singular.scenarios.closed_loop import build_closed_loop

    loop = build_closed_loop(load_scenario("line_through_wrist"))
    builder = DiagramBuilder()
    if stepping == "continuous":
        plant = builder.AddSystem(MultibodyPlant(0.0))
    else:
        config = MultibodyPlantConfig(
            time_step=1e-3, use_sampled_output_ports=stepping == "sampled"
        )
        plant, _ = AddMultibodyPlant(config, builder)
    ds.add_puma560(plant)
    plant.Finalize()
    ctrl, _ = add_singularity_controller(
        builder, plant, loop.control_plant, loop.frame, loop.trajectory
    )
    err_log = LogVectorOutput(ctrl.GetOutputPort("task_error"), builder, 0.0)
    dir_log = LogVectorOutput(ctrl.GetOutputPort("singular_directions"), builder, 0.0)
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    plant.SetPositions(plant.GetMyMutableContextFromRoot(root), loop.q0)
    sim.AdvanceTo(loop.trajectory.end_time() + 0.2)
    e = err_log.FindLog(root).data()
    assert np.max(np.linalg.norm(e[3:], axis=0)) < 2e-3  # m
    assert np.max(np.linalg.norm(e[:3], axis=0)) < 10e-3  # rad
    assert np.linalg.norm(e[3:, -1]) < 1e-3
    held = ctrl.GetMyContextFromRoot(root).get_discrete_state(0).get_value()
    assert np.linalg.norm(held) > 0.5  # a Type 2 direction was held
    assert np.all(np.isfinite(dir_log.FindLog(root).data()))


def test_bad_construction_arguments(puma_plant):
    unfinalized = MultibodyPlant(0.0)
    ds.add_puma560(unfinalized)
    with pytest.raises(ValueError, match="finalized"):
        SingularityController(unfinalized, unfinalized.GetFrameByName("link6"))
    with pytest.raises(ValueError, match="kp_position"):
        _controller(puma_plant, gains=ControllerGains(kp_position=-1.0))
    with pytest.raises(ValueError, match="kd_orientation"):
        _controller(puma_plant, gains=ControllerGains(kd_orientation=float("nan")))
    with pytest.raises(ValueError, match="posture"):
        _controller(puma_plant, postures={"elbow": 0.5})
    with pytest.raises(ValueError, match="p_EoEp_E"):
        _controller(puma_plant, p_EoEp_E=(0.0, 0.0))
    with pytest.raises(ValueError, match="epsilon"):
        Puma560Singularities(puma_plant, epsilons={"elbow": 0.0})


def test_a_law_is_handed_to_the_one_controller(puma_plant):
    """law=None is the Chang–Khatib law; a TorqueLaw instance or a factory runs in the
    same LeafSystem (same ports); the tick's result is public."""
    from drake_singular.laws.chang_khatib import ChangKhatibLaw
    from drake_singular.laws.osc import DampedOscLaw
    from drake_singular.systems.osc import DampedOsc
    from drake_singular.systems.ports import OUTPUT_NAMES

    ours = _controller(puma_plant)
    assert isinstance(ours.law(), ChangKhatibLaw) and ours.plant() is puma_plant
    law = DampedOscLaw(
        effort_limits=ours.effort_limits(), characteristic_length=0.625, damping=0.05
    )
    theirs = _controller(puma_plant, law=law)
    assert theirs.law() is law
    baseline = DampedOsc(
        puma_plant, puma_plant.GetFrameByName("link6"), characteristic_length=0.625
    )
    assert type(baseline.law()) is DampedOscLaw and isinstance(baseline, SingularityController)
    q = np.array([0.2, 0.5, -0.6, 0.3, 0.9, 0.2])
    v = np.array([0.1, -0.2, 0.15, 0.3, -0.1, 0.2])
    X_d = _pose(puma_plant, q + 0.01)
    tau_a, _ = _eval(theirs, puma_plant, q, v, X_d)
    tau_b, ctx = _eval(baseline, puma_plant, q, v, X_d)
    np.testing.assert_array_equal(tau_a, tau_b)
    r = baseline.tick_result(ctx)
    np.testing.assert_array_equal(r.tau, tau_b)  # B = I on the PUMA
    names = [baseline.get_output_port(i).get_name() for i in range(baseline.num_output_ports())]
    assert tuple(names) == OUTPUT_NAMES
    with pytest.raises(ValueError, match="gains, postures and effort_limits configure"):
        _controller(puma_plant, law=law, gains=ControllerGains())


Q = np.array([0.0, 0.3, -1.2, 0.0, 0.6, 0.0])


V = np.array([0.2, -0.1, 0.3, 0.5, -0.4, 0.2])


def make(puma_plant, mode="raise"):
    c = SingularityController(puma_plant, puma_plant.GetFrameByName("link6"), on_invalid_input=mode)
    ctx = c.CreateDefaultContext()
    pc = puma_plant.CreateDefaultContext()
    puma_plant.SetPositions(pc, Q)
    X = puma_plant.CalcRelativeTransform(
        pc, puma_plant.world_frame(), puma_plant.GetFrameByName("link6")
    )
    c.GetInputPort("estimated_state").FixValue(ctx, np.r_[Q, V])
    c.GetInputPort("X_WE_desired").FixValue(ctx, X)
    c.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    c.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    return c, ctx, X


def corrupt(c, ctx, X, port, bad):
    """Puts ``bad`` (NaN or ±inf) into one entry of ``port``."""
    if port == "X_WE_desired":
        p = X.translation().copy()
        p[1] = bad
        c.GetInputPort(port).FixValue(ctx, RigidTransform(X.rotation(), p))
        return
    size = c.GetInputPort(port).size()
    value = np.zeros(size) if port != "estimated_state" else np.r_[Q, V]
    value[size // 2] = bad
    c.GetInputPort(port).FixValue(ctx, value)


PORTS = ("estimated_state", "X_WE_desired", "V_WE_desired", "A_WE_desired")


# ----------------------------------------------------------------- FixValue + Eval
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("port", PORTS)
def test_raise_names_the_port_and_shows_the_value(puma_plant, port, bad):
    c, ctx, X = make(puma_plant)
    assert c.GetOutputPort("input_fault").Eval(ctx)[0] == 0.0
    corrupt(c, ctx, X, port, bad)
    with pytest.raises(ValueError) as info:
        c.GetOutputPort("actuation").Eval(ctx)
    msg = str(info.value)
    assert f"input port '{port}'" in msg and "non-finite" in msg
    assert ("nan" if math.isnan(bad) else "inf") in msg  # the bad value is shown


@pytest.mark.parametrize("port", PORTS)
def test_hold_outputs_gravity_compensation_plus_damping(puma_plant, port):
    c, ctx, X = make(puma_plant, mode="hold")
    tau_ok = c.GetOutputPort("actuation").Eval(ctx).copy()
    corrupt(c, ctx, X, port, math.nan)
    tau = c.GetOutputPort("actuation").Eval(ctx)
    assert c.GetOutputPort("input_fault").Eval(ctx)[0] == 1.0
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= c.effort_limits())
    assert not np.allclose(tau, tau_ok)
    if port != "estimated_state":
        pc = puma_plant.CreateDefaultContext()
        puma_plant.SetPositions(pc, Q)
        M = puma_plant.CalcMassMatrix(pc)
        expected = -puma_plant.CalcGravityGeneralizedForces(pc) - ControllerGains().kd_null * M @ V
        np.testing.assert_allclose(tau, expected, rtol=1e-12, atol=1e-9)
    # The task diagnostics are zeroed, not NaN.
    assert np.all(c.GetOutputPort("task_error").Eval(ctx) == 0.0)
    # Fixing the input clears the fault.
    c2, ctx2, _ = make(puma_plant, mode="hold")
    assert c2.GetOutputPort("input_fault").Eval(ctx2)[0] == 0.0


def test_non_orthonormal_desired_rotation_is_an_input_fault(puma_plant):
    c, ctx, X = make(puma_plant)
    # RigidTransform does not check the matrix in release builds.
    R = RotationMatrix(np.diag([1.0, 1.0, 1.5]))
    c.GetInputPort("X_WE_desired").FixValue(ctx, RigidTransform(R, X.translation()))
    with pytest.raises(ValueError, match="'X_WE_desired' has a non-orthonormal rotation"):
        c.GetOutputPort("actuation").Eval(ctx)


@pytest.mark.parametrize(
    "port, size", [("estimated_state", 11), ("V_WE_desired", 5), ("A_WE_desired", 7)]
)
def test_wrong_size_is_rejected_by_drake_naming_the_port(puma_plant, port, size):
    c, ctx, _ = make(puma_plant)
    with pytest.raises(RuntimeError, match=f"size=\\d+ for input port '{port}'.*size={size}\\."):
        c.GetInputPort(port).FixValue(ctx, np.zeros(size))
    builder = DiagramBuilder()
    cs = builder.AddSystem(SingularityController(puma_plant, puma_plant.GetFrameByName("link6")))
    src = builder.AddSystem(ConstantVectorSource(np.zeros(size)))
    with pytest.raises(RuntimeError, match=f"Mismatched vector sizes.*input port {port}"):
        builder.Connect(src.get_output_port(), cs.GetInputPort(port))


def test_wrong_type_on_the_pose_port_is_rejected(puma_plant):
    c = SingularityController(puma_plant, puma_plant.GetFrameByName("link6"))
    ctx = c.CreateDefaultContext()
    with pytest.raises(RuntimeError, match="RigidTransform.*input port 'X_WE_desired'"):
        c.GetInputPort("X_WE_desired").FixValue(ctx, AbstractValue.Make(RotationMatrix()))
    # A bare array goes through pydrake's Python conversion, whose TypeError names the
    # expected type but not the port (a pydrake limitation, not ours to fix).
    with pytest.raises(TypeError, match="RigidTransform"):
        c.GetInputPort("X_WE_desired").FixValue(ctx, np.zeros(6))
    builder = DiagramBuilder()
    cs = builder.AddSystem(SingularityController(puma_plant, puma_plant.GetFrameByName("link6")))
    src = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
    with pytest.raises(RuntimeError, match="X_WE_desired"):
        builder.Connect(src.get_output_port(), cs.GetInputPort("X_WE_desired"))
