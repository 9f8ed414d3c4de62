# A straight wrist-centre line with the orientation held, along which q5 passes
# through 0 (the forearm tilts while the hand keeps its orientation).
name: line_through_wrist
description: "straight wrist-centre line, orientation held, q5 passes through the wrist lock"
robot: puma560
q0: [0.0, 0.3, -1.2, 0.0, 0.2, 0.0]
waypoints:
  - {time: 2.0, offset: [-0.15, 0.0, 0.15]}
duration: 3.0
