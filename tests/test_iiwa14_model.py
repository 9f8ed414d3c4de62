"""models/iiwa14.urdf (KUKA LBR iiwa 14) against its published source.

Reference: Drake, manipulation/models/iiwa_description/urdf/iiwa14_primitive_collision.urdf
(RobotLocomotion/drake, file version at commit 007f5fc9322b48985b40574638e0e6b5697668f7).
The values below are copied from that file; the model must reproduce them exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _drake_log import drake_log_records
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

IIWA14_URDF = Path(__file__).resolve().parents[1] / "models" / "iiwa14.urdf"

JOINT_NAMES = tuple(f"iiwa_joint_{i}" for i in range(1, 8))

# --- published values (the source URDF's <limit> elements) ---------------------------
Q_UPPER = (
    2.96705972839,
    2.09439510239,
    2.96705972839,
    2.09439510239,
    2.96705972839,
    2.09439510239,
    3.05432619099,
)  # rad; lower = -upper
VELOCITY_LIMITS = (
    1.4835298641951802,
    1.4835298641951802,
    1.7453292519943295,
    1.3089969389957472,
    2.2689280275926285,
    2.356194490192345,
    2.356194490192345,
)  # rad/s (85, 85, 100, 75, 130, 135, 135 deg/s)
EFFORT_LIMITS = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)  # N·m
ACCELERATION_LIMITS = (8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72)  # rad/s², drake:acceleration

# Joint origin offsets along the straight arm (m): |xyz| of iiwa_joint_1 … iiwa_joint_7,
# then the flange (the source's iiwa_joint_ee, 0.045 m beyond link 7).
LINK_OFFSETS = (0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081)
FLANGE_OFFSET = 0.045

# Link inertials: mass (kg), COM in the link frame (m), (ixx, iyy, izz) about the COM
# (kg·m², products zero). `base` carries the source's iiwa_link_0.
INERTIALS = {
    "base": (5.0, (-0.1, 0, 0.07), (0.05, 0.06, 0.03)),
    "iiwa_link_1": (5.76, (0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    "iiwa_link_2": (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011)),
    "iiwa_link_3": (3.5, (0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    "iiwa_link_4": (3.5, (0, 0.067, 0.034), (0.017, 0.0164, 0.006)),
    "iiwa_link_5": (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    "iiwa_link_6": (1.8, (0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    "iiwa_link_7": (1.2, (0, 0, 0.02), (0.001, 0.001, 0.001)),
}
TOTAL_MASS = 30.61  # kg, sum of the source's link masses (iiwa_link_0 … iiwa_link_7)


def make_iiwa14() -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    Parser(plant).AddModels(str(IIWA14_URDF))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def iiwa():
    return make_iiwa14()


def test_iiwa14_has_seven_positions_and_actuators(iiwa):
    assert iiwa.num_positions() == 7
    assert iiwa.num_velocities() == 7
    assert iiwa.num_actuators() == 7
    names = [iiwa.get_joint_actuator(i).joint().name() for i in iiwa.GetJointActuatorIndices()]
    assert names == list(JOINT_NAMES)
    assert [iiwa.GetJointByName(n).position_start() for n in JOINT_NAMES] == list(range(7))


def test_parsing_iiwa14_logs_no_warning():
    with drake_log_records() as records:
        make_iiwa14()
    assert not records, [r.getMessage() for r in records]


def test_the_log_capture_sees_a_parser_warning():
    """Positive control: the capture above does see Drake's parser warnings."""
    urdf = """<robot name="bad"><link name="l"><inertial><mass value="1"/>
        <inertia ixx="0.1" iyy="0.1" izz="0.5" ixy="0" ixz="0" iyz="0"/>
        </inertial></link></robot>"""
    with drake_log_records() as records:
        plant = MultibodyPlant(0.0)  # kept alive: the Parser refers to it
        Parser(plant).AddModelsFromString(urdf, "urdf")
    assert any("warning" in r.getMessage().lower() for r in records)


def test_iiwa14_joint_position_limits(iiwa):
    np.testing.assert_array_equal(iiwa.GetPositionUpperLimits(), Q_UPPER)
    np.testing.assert_array_equal(iiwa.GetPositionLowerLimits(), -np.array(Q_UPPER))


def test_iiwa14_velocity_limits(iiwa):
    np.testing.assert_array_equal(iiwa.GetVelocityUpperLimits(), VELOCITY_LIMITS)
    np.testing.assert_array_equal(iiwa.GetVelocityLowerLimits(), -np.array(VELOCITY_LIMITS))


def test_iiwa14_effort_limits(iiwa):
    efforts = [iiwa.get_joint_actuator(i).effort_limit() for i in iiwa.GetJointActuatorIndices()]
    np.testing.assert_array_equal(efforts, EFFORT_LIMITS)


def test_iiwa14_acceleration_limits(iiwa):
    np.testing.assert_array_equal(iiwa.GetAccelerationUpperLimits(), ACCELERATION_LIMITS)


def test_iiwa14_joints_have_no_damping(iiwa):
    assert [iiwa.GetJointByName(n).default_damping() for n in JOINT_NAMES] == [0.0] * 7


def test_iiwa14_ee_at_zero_is_straight_up(iiwa):
    context = iiwa.CreateDefaultContext()  # q = 0
    X_WE = iiwa.GetFrameByName("ee").CalcPoseInWorld(context)
    height = sum(LINK_OFFSETS) + FLANGE_OFFSET
    assert height == pytest.approx(1.306, abs=1e-12)
    np.testing.assert_allclose(X_WE.translation(), (0, 0, height), rtol=0, atol=1e-12)
    np.testing.assert_allclose(X_WE.rotation().matrix(), np.eye(3), rtol=0, atol=1e-12)


def test_iiwa14_joint_axes_at_zero(iiwa):
    """Straight arm: joints 1, 3, 5, 7 about +z, 2 and 6 about +y, 4 about -y (world)."""
    context = iiwa.CreateDefaultContext()
    expected = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
    heights = np.cumsum(LINK_OFFSETS)
    for name, axis, z in zip(JOINT_NAMES, expected, heights, strict=True):
        joint = iiwa.GetJointByName(name)
        X_WJ = joint.frame_on_child().CalcPoseInWorld(context)
        np.testing.assert_allclose(X_WJ.rotation() @ joint.revolute_axis(), axis, atol=1e-12)
        np.testing.assert_allclose(X_WJ.translation(), (0, 0, z), rtol=0, atol=1e-12)


def test_iiwa14_total_mass(iiwa):
    assert sum(m for m, _, _ in INERTIALS.values()) == pytest.approx(TOTAL_MASS, abs=1e-12)
    context = iiwa.CreateDefaultContext()
    assert iiwa.CalcTotalMass(context) == pytest.approx(TOTAL_MASS, abs=1e-12)


@pytest.mark.parametrize("name", INERTIALS)
def test_iiwa14_link_inertials(iiwa, name):
    mass, com, moments = INERTIALS[name]
    M_BBo = iiwa.GetBodyByName(name).default_spatial_inertia()
    assert M_BBo.IsPhysicallyValid()
    assert M_BBo.get_mass() == pytest.approx(mass, abs=1e-12)
    np.testing.assert_allclose(M_BBo.get_com(), com, rtol=0, atol=1e-12)
    I_Bcm = M_BBo.Shift(M_BBo.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
    np.testing.assert_allclose(I_Bcm, np.diag(moments), rtol=0, atol=1e-12)


def test_iiwa14_mass_matrix_is_symmetric_positive_definite(iiwa):
    context = iiwa.CreateDefaultContext()
    rng = np.random.default_rng(14)
    lower, upper = iiwa.GetPositionLowerLimits(), iiwa.GetPositionUpperLimits()
    for _ in range(5):
        iiwa.SetPositions(context, rng.uniform(lower, upper))
        M = iiwa.CalcMassMatrix(context)
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12)
        assert np.linalg.eigvalsh(M).min() > 0
