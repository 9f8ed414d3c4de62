# Wrist centre at the overhead lock (over the shoulder, at distance d3 from axis 1);
# translate it 0.1 m along the overhead singular direction (normal to the arm
# plane), orientation held. q2 is snapped so that s_o = 0.
name: overhead_cross
description: "at the overhead lock, translate 0.1 m along its singular direction (normal to the arm plane)"
robot: puma560
q0: [0.0, 1.0585770074622216, -0.5, 0.0, 0.6, 0.0]
snap_to: [overhead]
waypoints:
  - {time: 2.0, along: overhead, distance: 0.1}
duration: 3.5
