# The iiwa 14's flange moves on a 0.288 m line at fixed orientation (flange axis along W x)
# through the configuration where its wrist is aligned (q6 = 0: axes 5 and 7 collinear).
# For the 7-DoF arm that alignment is not singular for the 6-D task by itself (q1/q3
# take over the lost wrist rotation); the line checks that the numeric model and the
# hierarchy cross it without a step. End pose: q = (0, 1.1, 0, -0.7408, 0, -0.27, 0).
name: iiwa_wrist_line
description: "iiwa 14: a line at fixed orientation through its wrist alignment (q6 = 0)"
robot: iiwa14
q0: [0.0, 0.9, 0.0, -0.4, 0.0, 0.2708, 0.0]
waypoints:
  - {time: 3.0, offset: [0.0454, 0.0, -0.2843]}
duration: 4.0
