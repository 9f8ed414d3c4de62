# (d) A custom scenario: start at the wrist lock with the arm bent, move the wrist
# centre 8 cm up and 5 cm back in 1.5 s with the orientation held, then hold. The
# motion stays in the arm plane (q1 = 0: the x-z plane), so the hand's rotation it
# needs is about the axis of joint 2, which the locked wrist can still make: as the
# paper advises, a motion near a Type 2 singularity is designed orthogonal to it.
# Run:  drake-singular run --scenario-file examples/custom_scenario.yaml --out out/custom
name: custom_wrist_line
description: "from the wrist lock, 8 cm up and 5 cm back, orientation held"
robot: puma560
q0: [0.0, 0.4, -1.0, 0.0, 0.0, 0.0]
snap_to: [wrist]
waypoints:
  - {time: 1.5, offset: [-0.05, 0.0, 0.08]}
duration: 2.5
gains:
  kp_position: 400.0
  kd_position: 40.0
epsilons:
  wrist: 0.1
