"""(a) Compose SingularityController into your own Diagram.

Your own MultibodyPlant (the simulated arm), a second plant as the controller's
model, and your own PiecewisePose: here the wrist centre moves outward until the
arm is stretched (the elbow lock) and comes back, while the hand keeps its
orientation. Run:  python examples/compose_controller.py
"""

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput
from pydrake.trajectories import PiecewisePose

import drake_singular as ds
from drake_singular.systems.controller import add_singularity_controller

builder = DiagramBuilder()
plant = builder.AddSystem(MultibodyPlant(time_step=1e-3))  # 1 kHz, as the controller
ds.add_puma560(plant)
plant.Finalize()

control_plant = MultibodyPlant(time_step=0.0)  # the controller's model, never simulated
ds.add_puma560(control_plant)
control_plant.Finalize()
wrist = control_plant.GetFrameByName("link6")  # its origin is the wrist centre

q0 = np.array([0.0, 0.4, -1.2, 0.0, 0.6, 0.0])
context = control_plant.CreateDefaultContext()
control_plant.SetPositions(context, q0)
X0 = control_plant.CalcRelativeTransform(context, control_plant.world_frame(), wrist)
shoulder = ds.Puma560Singularities(control_plant).shoulder_point  # origin of DH frame 1 (m)
outward = (X0.translation() - shoulder) / np.linalg.norm(X0.translation() - shoulder)
X1 = RigidTransform(X0.rotation(), X0.translation() + 0.12 * outward)
trajectory = PiecewisePose.MakeCubicLinearWithEndLinearVelocity(
    [0.0, 1.5, 3.0], [X0, X1, X0], np.zeros(3), np.zeros(3)
)

controller, source = add_singularity_controller(builder, plant, control_plant, wrist, trajectory)
measures = LogVectorOutput(controller.GetOutputPort("singularity_measures"), builder, 0.0)
error = LogVectorOutput(controller.GetOutputPort("task_error"), builder, 0.0)
diagram = builder.Build()

simulator = Simulator(diagram)
root = simulator.get_mutable_context()
plant.SetPositions(plant.GetMyMutableContextFromRoot(root), q0)
simulator.AdvanceTo(3.2)

s = measures.FindLog(root).data()  # rows: elbow (m), overhead (m), wrist (-)
e = error.FindLog(root).data()  # rows: [rotation vector (rad); position (m)]
print(f"closest approach to the elbow lock: |s_e| = {np.min(np.abs(s[0])) * 1e3:.2f} mm")
print(f"max position error: {np.max(np.linalg.norm(e[3:], axis=0)) * 1e3:.3f} mm")
print(f"max orientation error: {np.max(np.linalg.norm(e[:3], axis=0)) * 1e3:.3f} mrad")
