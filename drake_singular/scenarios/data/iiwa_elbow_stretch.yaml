# The KUKA iiwa 14 (7 DoF, numeric singularity model): from its home posture, the flange
# centre moves 0.3146 m outward along W x in 4 s, to where the elbow (q4) is fully
# stretched, holds 1 s and comes back in 4 s. At q4 = 0 the shoulder-wrist distance is at
# its maximum; the numeric model sees it as its smallest rotational value (rot0) because
# the flange point can still move outward by turning the wrist. Slow enough for the arm's
# joint velocity limits (q4: 75 deg/s): at 2 s per way the controller scales the command
# down to them and the tracking lags by up to 68 mm (see BUILD_NOTES).
name: iiwa_elbow_stretch
description: "iiwa 14: stretch the elbow to full reach and back (redundant arm, numeric model)"
robot: iiwa14
q0: [0.0, 0.5, 0.0, -1.8, 0.0, 0.85, 0.0]
waypoints:
  - {time: 4.0, offset: [0.3146, 0.0, 0.0]}
  - {time: 5.0, offset: [0.3146, 0.0, 0.0]}
  - {time: 9.0, offset: [0.0, 0.0, 0.0]}
duration: 9.5
