"""The KUKA iiwa 14 in the robot registry: a 7-DoF arm run by the numeric model end to end."""

import numpy as np
import pytest

from drake_singular.robots import IIWA14_POSES, get_robot
from drake_singular.scenarios import Scenario, Waypoint
from drake_singular.scenarios.run import run_scenario
from drake_singular.singularities import GenericSingularities


@pytest.fixture(scope="module")
def iiwa():
    spec = get_robot("iiwa14")
    return spec, spec.make_plant()


def test_registry_entry(iiwa):
    spec, plant = iiwa
    assert spec.num_joints == plant.num_positions() == plant.num_actuators() == 7
    assert spec.task_rows == (0, 1, 2, 3, 4, 5) and spec.singularity_kinds == {}
    model = spec.make_singularity_model(plant)
    assert isinstance(model, GenericSingularities) and model.plant is plant
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, IIWA14_POSES["zero"])
    X = spec.operational_frame(plant).CalcPoseInWorld(ctx)
    assert X.translation() == pytest.approx([0.0, 0.0, 1.306], abs=1e-12)  # the candle, m
    plant.SetPositions(ctx, IIWA14_POSES["home"])
    z = spec.operational_frame(plant).CalcPoseInWorld(ctx).rotation().matrix()[:, 2]
    assert z[2] < -0.99  # home: the flange points down


def test_unknown_epsilons_are_refused(iiwa):
    spec, plant = iiwa
    with pytest.raises(ValueError, match="iiwa14.*no named singularities"):
        spec.make_singularity_model(plant, epsilons={"elbow": 0.1})


@pytest.mark.slow
def test_a_scenario_on_the_redundant_arm_tracks(iiwa):
    scenario = Scenario(
        name="iiwa_line",
        robot="iiwa14",
        q0=list(IIWA14_POSES["home"]),
        waypoints=[Waypoint(time=1.5, offset=[0.0, 0.15, 0.10])],
        duration=2.0,
    )
    result = run_scenario(scenario)
    m = result.metrics
    assert result.passed, result.failures
    assert m["max_orthogonal_error_m"] < 1e-4  # 0.1 mm (measured 0.022 mm)
    assert m["max_orientation_error_rad"] < 1e-4
    assert m["final_position_error_m"] < 1e-5
    assert m["max_joint_speed_rad_s"] < 1.0  # rad/s; the iiwa's lowest limit is 1.31
    assert m["max_torque_ratio"] < 0.5
    q = result.log["q"]
    assert q.shape[1] == 7 and np.isfinite(q).all()
