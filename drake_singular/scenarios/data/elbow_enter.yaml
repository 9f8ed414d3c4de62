# Move the wrist centre outward along the shoulder->wrist line, from a regular pose,
# until the arm is fully stretched (s_e -> 0); orientation held.
name: elbow_enter
description: "move outward along the shoulder-wrist line into the elbow lock (s_e -> 0)"
robot: puma560
q0: [0.0, 0.3, -1.1, 0.0, 0.6, 0.0]
waypoints:
  - {time: 2.0, along: elbow, until_singular: true}
duration: 3.0
posture: up
criteria:
  final_abs_measure: {elbow: 0.0005}
