# At the wrist lock, rotate the end-effector 30 deg about the wrist's singular
# direction (the one rotation the wrist cannot make there) while holding the wrist
# centre: the null space first turns the direction (q4 and q6 counter-rotate), then
# q5 makes the rotation and the wrist leaves the lock.
name: wrist_turn
description: "at the wrist lock, rotate 30 deg about the lost direction: turn it first, then rotate"
robot: puma560
q0: [0.0, 0.5, -1.0, 0.3, 0.0, 0.0]
snap_to: [wrist]
waypoints:
  - {time: 2.0, rotate_about: wrist, angle: 0.5235987755982988}
duration: 4.0
criteria:
  max_orientation_error_rad: null
