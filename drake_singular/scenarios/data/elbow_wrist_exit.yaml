# Paper Fig. 4: start exactly at the elbow lock (arm stretched) and the wrist lock
# (q5 = 0) at once; translate the wrist centre 0.15 m inward along the elbow's
# singular direction in 2 s, holding every other position and orientation
# coordinate; hold 1 s. q3 is snapped to q3* = atan2(-d4, a3) = -1.5238 rad.
name: elbow_wrist_exit
description: "Fig. 4: leave the elbow and wrist locks together, 0.15 m inward along the elbow direction"
robot: puma560
q0: [0.0, 0.3, -1.5238184104468135, 0.0, 0.0, 0.0]
snap_to: [elbow, wrist]
waypoints:
  - {time: 2.0, along: elbow, distance: -0.15}
duration: 3.0
posture: up
criteria:
  leave_all: true
  final_sign_matches_posture: [elbow]
