# The iiwa 14 turns its flange 1 rad about its own axis (W -z, down) in 3 s starting
# from q7 = 2.6 rad: alone, q7 would pass its 3.054 rad (175 deg) limit. The limit level
# (top of the hierarchy, 5 deg buffer) holds q7 off the limit and the other six joints
# carry on with the rotation; the posture level (the start posture) takes what is left.
name: iiwa_joint_limit
description: "iiwa 14: turn the flange into joint 7's limit; the arm holds it and the task continues"
robot: iiwa14
q0: [0.0, 0.5, 0.0, -1.8, 0.0, 0.85, 2.6]
waypoints:
  - {time: 3.0, axis: [0.0, 0.0, -1.0], angle: 1.0}
duration: 4.0
