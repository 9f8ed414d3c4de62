"""Drake systems: the controller LeafSystem (one system, any torque law), the OSC
baselines and Drake's differential IK as controllers, trajectory sources, disturbances,
and the controller port list (:mod:`drake_singular.systems.ports`)."""
