"""robots: the shipped models against the published data (docs: puma560.md) and the
registry (names, operational frames, singularity kinds).

PUMA 560: Corke's Robotics Toolbox (standard DH, toolbox joint zeros) with the
Armstrong–Khatib–Burdick dynamics; 3R: the planar arm of the paper's Figs. 1–2.
"""

from __future__ import annotations

import numpy as np
import pytest
from _drake_log import drake_log_records
from pydrake.multibody.parsing import PackageMap, Parser
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.robots import (
    PUMA560_JOINT_NAMES,
    PUMA560_POSES,
    PUMA560_URL,
    add_planar_3r,
    add_puma560,
    get_robot,
    joint_effort_limits,
    model_path,
    models_dir,
    package_map_with_models,
)
from drake_singular.scenarios import (
    Scenario,
)
from drake_singular.singularities import Puma560Singularities

# --- published values (puma560.md) ---------------------------------------------------
FLANGE_W = {  # origin of DH frame 6 (m)
    "qz": (0.4521, -0.15005, 1.1036),
    "qr": (0.0203, -0.15005, 1.5354),
    "qs": (0.8636, -0.15005, 0.6515),
    "qn": (0.5963, -0.15005, 0.6575),
}
GRAVITY_QN = (0.0, 31.6399, 6.0351, 0.0, 0.0283, 0.0)  # N·m
M_QN = np.array(  # kg·m², reflected rotor inertia included
    [
        [3.6594, -0.4044, 0.1006, -0.0025, 0, 0],
        [-0.4044, 4.4137, 0.3509, 0, 0.0024, 0],
        [0.1006, 0.3509, 0.9378, 0, 0.0015, 0],
        [-0.0025, 0, 0, 0.1925, 0, 0],
        [0, 0.0024, 0.0015, 0, 0.1713, 0],
        [0, 0, 0, 0, 0, 0.1941],
    ]
)
M_QN_RIGID_DIAGONAL = (2.87535, 2.08893, 0.36097, 0.00174, 0.00064, 0.00004)
EFFORT_LIMITS = (97.6, 186.4, 89.4, 24.2, 20.1, 21.3)  # N·m
JM = (200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6)  # kg·m², motor side
GEAR = (-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686)
B_MOTOR = (1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6)  # N·m·s/rad, motor side
LINK3_IZZ_PUBLISHED = 0.0125  # kg·m², violates the triangle inequality (repaired)


def make_plant(add_robot, **kwargs):
    plant = MultibodyPlant(0.0)
    add_robot(plant, **kwargs)
    plant.Finalize()
    return plant


def puma_context(plant, pose):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, PUMA560_POSES[pose])
    return context


# --- PUMA 560 -------------------------------------------------------------------------


@pytest.mark.parametrize("pose", FLANGE_W)
def test_puma_flange_position(puma_plant, pose):
    context = puma_context(puma_plant, pose)
    p_W6 = puma_plant.GetBodyByName("link6").EvalPoseInWorld(context).translation()
    np.testing.assert_allclose(p_W6, FLANGE_W[pose], rtol=0, atol=1e-4)


def test_puma_gravity_torques_at_qn(puma_plant):
    g = -puma_plant.CalcGravityGeneralizedForces(puma_context(puma_plant, "qn"))
    np.testing.assert_allclose(g, GRAVITY_QN, rtol=0, atol=1e-3)


def test_puma_mass_matrix_at_qn(puma_plant):
    M = puma_plant.CalcMassMatrix(puma_context(puma_plant, "qn"))
    assert np.linalg.norm(M - M_QN) <= 0.01 * np.linalg.norm(M_QN)
    np.testing.assert_allclose(M, M_QN, rtol=0, atol=5e-3)


def reflected_rotor_inertia(plant):
    """Jm·G² (kg·m²) of each actuator, read from the plant, indexed by velocity."""
    reflected = np.zeros(plant.num_velocities())
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        reflected[actuator.joint().velocity_start()] = (
            actuator.default_rotor_inertia() * actuator.default_gear_ratio() ** 2
        )
    return reflected


def test_puma_reflected_rotor_inertia(puma_plant):
    expected = np.array(JM) * np.array(GEAR) ** 2
    np.testing.assert_allclose(reflected_rotor_inertia(puma_plant), expected, rtol=1e-9)
    np.testing.assert_allclose(
        expected, (0.78403, 2.32481, 0.57687, 0.19079, 0.17071, 0.19406), atol=1e-5
    )


def test_puma_rigid_body_mass_matrix_diagonal(puma_plant):
    """Rigid-body diagonal of M(qn) = table, except where the inertia repairs act.

    The repairs (model header): link1 gets mass 1e-3 kg on joint 1's axis and
    Ixx = Izz = 0.35 (only Iyy = 0.35, the moment about joint 1's axis, is published);
    link3's Izz (about joint 4's axis) rises from 0.0125. Joint 1 is the only joint
    moving link3 about an axis with a component along z3, so M₁₁ alone changes, by
    ΔIzz·(z₀·z₃)².
    """
    context = puma_context(puma_plant, "qn")
    rigid = np.diag(puma_plant.CalcMassMatrix(context)) - reflected_rotor_inertia(puma_plant)
    np.testing.assert_allclose(rigid[1:], M_QN_RIGID_DIAGONAL[1:], rtol=0, atol=1e-5)

    link3 = puma_plant.GetBodyByName("link3")
    joint4 = puma_plant.GetJointByName("joint4")
    z3_L3 = joint4.frame_on_parent().GetFixedPoseInBodyFrame().rotation() @ joint4.revolute_axis()
    M_L3o = link3.default_spatial_inertia()
    I_L3cm = M_L3o.Shift(M_L3o.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    delta_izz = z3_L3 @ I_L3cm @ z3_L3 - LINK3_IZZ_PUBLISHED
    assert delta_izz == pytest.approx(0.020 - LINK3_IZZ_PUBLISHED, abs=1e-12)
    z3_W = link3.EvalPoseInWorld(context).rotation() @ z3_L3
    expected_m11 = M_QN_RIGID_DIAGONAL[0] + delta_izz * z3_W[2] ** 2
    assert rigid[0] == pytest.approx(expected_m11, abs=1e-5)


def test_puma_inertias_are_physically_valid(puma_plant):
    for name in ["link1", "link2", "link3", "link4", "link5", "link6"]:
        M = puma_plant.GetBodyByName(name).default_spatial_inertia()
        assert M.IsPhysicallyValid(), name


def test_parsing_the_models_logs_no_warning():
    with drake_log_records() as records:
        make_plant(add_puma560)
        make_plant(add_planar_3r)
    assert not records, [r.getMessage() for r in records]


def test_the_log_capture_sees_the_published_link3_inertia():
    """Positive control: the capture above does see Drake's parser warnings."""
    urdf = f"""<robot name="published_link3"><link name="link3"><inertial>
        <mass value="4.8"/><inertia ixx="0.066" iyy="0.086" izz="{LINK3_IZZ_PUBLISHED}"
        ixy="0" ixz="0" iyz="0"/></inertial></link></robot>"""
    with drake_log_records() as records:
        plant = MultibodyPlant(0.0)
        Parser(plant).AddModelsFromString(urdf, "urdf")
    assert any("warning" in r.getMessage().lower() for r in records)


def test_puma_effort_limits(puma_plant):
    assert puma_plant.num_actuators() == 6
    names = [
        puma_plant.get_joint_actuator(i).joint().name()
        for i in puma_plant.GetJointActuatorIndices()
    ]
    assert names == list(PUMA560_JOINT_NAMES)
    np.testing.assert_allclose(joint_effort_limits(puma_plant), EFFORT_LIMITS, rtol=0, atol=1e-12)


def joint_damping(plant):
    return np.array([plant.GetJointByName(n).default_damping() for n in PUMA560_JOINT_NAMES])


def test_puma_friction_is_joint_side_viscous_damping():
    expected = np.array(B_MOTOR) * np.array(GEAR) ** 2  # B·G², N·m·s/rad
    np.testing.assert_allclose(
        expected, (5.8018, 9.4969, 3.9804, 0.41165, 0.42728, 0.21582), atol=1e-4
    )
    with_friction = make_plant(add_puma560, friction=True)
    np.testing.assert_allclose(joint_damping(with_friction), expected, rtol=1e-3, atol=0)
    np.testing.assert_array_equal(joint_damping(make_plant(add_puma560)), np.zeros(6))


def test_puma_is_found_through_the_package_map():
    package_map = PackageMap.MakeEmpty()
    package_map.AddPackageXml(str(models_dir() / "package.xml"))
    assert package_map.GetPackageNames() == ["drake_singular"]
    resolved = package_map.ResolveUrl(PUMA560_URL)
    assert resolved == str(model_path("puma560.urdf"))

    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(models_dir() / "package.xml"))
    (instance,) = parser.AddModels(url=PUMA560_URL)
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
    plant.Finalize()
    assert plant.num_positions(instance) == 6
    assert plant.num_actuators() == 6

    # The library's helper registers the same package (idempotently).
    plant = MultibodyPlant(0.0)
    parser = package_map_with_models(package_map_with_models(Parser(plant)))
    assert parser.package_map().GetPath("drake_singular") == str(models_dir())


# --- 3R planar arm --------------------------------------------------------------------


def test_3r_has_three_actuated_joints(planar_3r_plant):
    assert planar_3r_plant.num_positions() == planar_3r_plant.num_velocities() == 3
    assert planar_3r_plant.num_actuators() == 3
    np.testing.assert_array_equal(planar_3r_plant.MakeActuationMatrix(), np.eye(3))


def test_3r_end_effector_at_the_tip(planar_3r_plant):
    context = planar_3r_plant.CreateDefaultContext()
    p_WE = planar_3r_plant.GetBodyByName("ee").EvalPoseInWorld(context).translation()
    assert np.linalg.norm(p_WE) == pytest.approx(1.5, abs=1e-12)
    np.testing.assert_allclose(p_WE, (1.5, 0, 0), atol=1e-12)
    # Fully folded back (q2 = q3 = π) the tip is at 0.6 − 0.5 + 0.4 m.
    planar_3r_plant.SetPositions(context, (0.3, np.pi, np.pi))
    p_WE = planar_3r_plant.GetBodyByName("ee").EvalPoseInWorld(context).translation()
    assert np.linalg.norm(p_WE) == pytest.approx(0.5, abs=1e-12)


def test_3r_moves_in_a_horizontal_plane(planar_3r_plant):
    rng = np.random.default_rng(3)
    context = planar_3r_plant.CreateDefaultContext()
    for _ in range(20):
        planar_3r_plant.SetPositions(context, rng.uniform(-np.pi, np.pi, size=3))
        np.testing.assert_allclose(
            planar_3r_plant.CalcGravityGeneralizedForces(context), 0, atol=1e-12
        )
        assert planar_3r_plant.GetBodyByName("ee").EvalPoseInWorld(context).translation()[2] == 0


def test_two_robots_in_one_plant():
    # Regression: a named second instance used to collide with the default name.
    plant = MultibodyPlant(0.0)
    first = add_puma560(plant)
    second = add_puma560(plant, model_name="puma_b")
    add_planar_3r(plant, model_name="arm_b")
    plant.Finalize()
    assert plant.GetModelInstanceName(first) == "puma560"
    assert plant.GetModelInstanceName(second) == "puma_b"
    assert plant.num_positions() == 6 + 6 + 3


# ------------------------------------------------------------------- robots and models
def test_unknown_robot_is_rejected():
    known = "known: puma560, planar_3r"
    with pytest.raises(ValueError, match=f"unknown robot 'kuka'; {known}"):
        get_robot("kuka")
    with pytest.raises(ValueError, match="key 'robot': unknown robot 'kuka'"):
        Scenario(robot="kuka", q0=[0.0] * 6).validate()


def test_missing_model_file_is_named():
    with pytest.raises(FileNotFoundError, match="no model 'kuka.urdf'.*puma560.urdf"):
        model_path("kuka.urdf")


def test_robot_added_to_a_finalized_plant_is_rejected(puma_plant):
    with pytest.raises(ValueError, match="already finalized"):
        add_puma560(puma_plant)


def test_named_singularities_match_the_puma_model(puma_plant):
    ctx = puma_plant.CreateDefaultContext()
    sings = Puma560Singularities(puma_plant).analyze(puma_plant, ctx, np.zeros(6))
    assert {s.name: s.kind for s in sings} == dict(get_robot("puma560").singularity_kinds)


def test_operational_frame_of_each_robot(puma_plant, planar_3r_plant):
    assert get_robot("puma560").operational_frame(puma_plant).name() == "link6"
    assert get_robot("planar_3r").operational_frame(planar_3r_plant).name() == "ee"
