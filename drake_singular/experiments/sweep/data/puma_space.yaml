# The PUMA 560's singular space, covered: every lock of its analytic model (elbow Type 1,
# overhead and wrist Type 2), alone, two at once and all three; exits, entries, crossings,
# over-reach beyond full reach and back; starts exactly at, inside and just outside each
# neighbourhood (elbow and overhead eps = 0.04 m, wrist 0.10), both elbow postures;
# motions at random angles to the singular direction at 0.02-0.3 m/s (0.1-1.5 rad/s for
# turns); the gain and epsilon grids. Our controller on every case; the baselines on the
# first `compare_samples` samples of each family (a representative subset).
# Cases per controller, the cost and why each range: BUILD_NOTES.md, "The puma_space sweep".
# Run: drake-singular sweep puma_space --out rows.jsonl --workers 2
# (puma_all is the small one: 122 cases, all controllers on every case.)
#
# Speeds are mean speeds (the min-jerk peak is 1.875x); a family's speed band is paired
# with distances that keep a move between min_move_s (0.15 s) and about 2 s, so the slow
# and fast halves of 0.02-0.3 m/s are separate families. Measures: m for elbow and
# overhead, |sin q5| for the wrist.
name: puma_space
description: "PUMA 560: exits, entries, crossings and over-reach of each lock, the double and triple locks, random angles and speeds, gain/eps grids"
seed: 1560
controllers: [singularity]
baselines: [osc_pinv, osc_dls, osc_adaptive_dls, osc_truncated, diffik]
timeout_s: 180.0
families:
  # ---------------------------------------------------------------- elbow (Type 1)
  # Leave the lock inward (outward is beyond reach) along or up to 75 deg off the
  # shoulder->wrist line u, orientation held. 75 deg, not 90: a tangent move from the
  # lock leaves the reachable ball at second order. speed_cap 0.5: the reach changes at
  # second order in s_e, so leaving by d (m) at v (m/s) needs q3 rates ~ v/sqrt(d); the
  # joint rates the desired path itself needs (IK along it) stay under 2.5 rad/s for
  # v <= 0.5 sqrt(d) and exceed 3 rad/s (the limit) for many cases above (BUILD_NOTES).
  # So the fastest elbow exits run at ~0.22 m/s (20 cm); longer ones bend q3 so far, the
  # orientation held, that q5 passes near 0 (a wrist flip the exit did not ask for).
  # The long (fast) exits and entries start with q5 = 1.1 rad (else 0.6) for that reason.
  # That is the elbow-down side: elbow-up, the same exit turns q5 the other way, by up to
  # +0.6 rad, and from 1.1 +- 0.2 six of 40 up-exits needed q5 inside its 5 deg limit buffer
  # (1.66 of 1.75 rad), where the limit level holds it: 2.4-51 mm off at the end, a target
  # the joint limits make unreachable. So the fast up-exits start at q5 = 0.7 (max 1.5 rad).
  - name: elbow_exit_slow
    singularity: elbow
    samples: 45
    compare_samples: 8
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 14}
    motion: {distance: [-0.04, -0.01], angle_deg: [0.0, 75.0], speed: [0.02, 0.06], speed_cap: 0.5}
    postures: [up, down]
  - name: elbow_exit_fast_up
    singularity: elbow
    samples: 40
    compare_samples: 8
    start: {q0: [0.0, 0.3, -1.52, 0.0, 0.7, 0.0], jitter_rad: 0.2, measure: [0.002, 0.06], exact: 14}
    motion: {distance: [-0.2, -0.08], angle_deg: [0.0, 75.0], speed: [0.1, 0.3], speed_cap: 0.5}
    postures: [up]
  - name: elbow_exit_fast_down
    singularity: elbow
    samples: 40
    compare_samples: 8
    start: {q0: [0.0, 0.3, -1.52, 0.0, 1.1, 0.0], jitter_rad: 0.2, measure: [0.002, 0.06], exact: 14}
    motion: {distance: [-0.2, -0.08], angle_deg: [0.0, 75.0], speed: [0.1, 0.3], speed_cap: 0.5}
    postures: [down]
  # Enter the lock from outside its neighbourhood: outward along or up to 45 deg off u
  # until full reach, orientation held, stopping at s_e = 0. The reach deficit is about
  # 0.58 s_e^2 (m): 4-19 mm from s_e = 0.08-0.18 m, 23-52 mm from 0.2-0.3 m. Arriving
  # at the lock is the exit reversed: speed_cap 0.4 (IK: <= 2.9 rad/s below it).
  - name: elbow_enter_slow
    singularity: elbow
    samples: 25
    compare_samples: 6
    start: {jitter_rad: 0.2, measure: [0.08, 0.18], exact: 0}
    motion: {kind: enter, angle_deg: [0.0, 45.0], speed: [0.02, 0.06], speed_cap: 0.4}
    postures: [up, down]
  - name: elbow_enter_fast
    singularity: elbow
    samples: 25
    compare_samples: 6
    start: {q0: [0.0, 0.3, -1.52, 0.0, 1.1, 0.0], jitter_rad: 0.2, measure: [0.2, 0.3], exact: 0}
    motion: {kind: enter, angle_deg: [0.0, 45.0], speed: [0.06, 0.3], speed_cap: 0.4}
    postures: [up, down]
  # Beyond full reach and back: outward at up to 60 deg off u to the reach sphere, 2-15 cm
  # beyond it, and back to the start. Every criterion stays: while the target is out of
  # reach the arm can sit at the nearest reachable point, where the error lies along the
  # active elbow direction (not counted in the orthogonal error).
  - name: elbow_overreach
    singularity: elbow
    samples: 25
    compare_samples: 6
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 8}
    motion: {kind: overreach, distance: [0.02, 0.15], angle_deg: [0.0, 60.0], speed: [0.1, 0.3]}
    postures: [up, down]
  # -------------------------------------------------------------- overhead (Type 2)
  # Translate off the lock along or up to 80 deg off its direction z1 (normal to the arm
  # plane), orientation held; +z1 only: -z1 points into the cylinder of radius d3 about
  # axis 1 that the wrist centre cannot enter. Moving by d along z1 turns the arm plane
  # by ~ sqrt(2 d3 d)/d3, so q1 (and the wrist holding the orientation) needs rates
  # ~ 12 v/sqrt(d): speed_cap 0.1 (IK along the path: <= 2.6 rad/s; at 0.12 up to 3.7,
  # uncapped up to 11 rad/s). Along z1, then, exits are slow (<= 0.019 m/s).
  - name: overhead_exit
    singularity: overhead
    samples: 50
    compare_samples: 8
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 16, match_posture: true}
    motion: {distance: [0.01, 0.035], angle_deg: [0.0, 80.0], speed: [0.02, 0.3], speed_cap: 0.1}
    postures: [up, down]
  # In the plane normal to z1 (theta = 90, any azimuth): the arm plane need not turn, so
  # the full speed range is feasible.
  - name: overhead_exit_inplane
    singularity: overhead
    samples: 35
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 12, match_posture: true}
    motion: {distance: [0.03, 0.1], angle_deg: [90.0, 90.0], speed: [0.06, 0.3]}
    postures: [up, down]
  # Cross the lock: from s_o to -s_o (the wrist centre passes axis 1 at the least distance
  # d3, tangent to that cylinder), orientation held.
  - name: overhead_cross_slow
    singularity: overhead
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.02], exact: 0, match_posture: true}
    motion: {kind: cross, speed: [0.02, 0.06]}
    postures: [up, down]
  - name: overhead_cross_fast
    singularity: overhead
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.02, 0.06], exact: 0, match_posture: true}
    motion: {kind: cross, speed: [0.06, 0.3]}
    postures: [up, down]
  # Enter the lock from just outside its neighbourhood (s_o = 0.045-0.1 m) and stop on it.
  - name: overhead_enter
    singularity: overhead
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.045, 0.1], exact: 0, match_posture: true}
    motion: {kind: enter, speed: [0.05, 0.3]}
    postures: [up, down]
  # ----------------------------------------------------------------- wrist (Type 2)
  # Turn the hand about the lost axis u (within 10 deg), wrist centre held. The hand
  # cannot turn about u until u has turned, so the orientation error during the motion
  # is not bounded (the final one is). settle_s 1.0: the final pose needs the wrist
  # reconfigured first (u, and with it q4 and q6, turned by up to ~pi/2), which the law
  # turns at max_turn_rate (2 rad/s): 0.79 s, then ~0.2 s for the orientation loop
  # (20 rad/s, critically damped) to bring ~50 mrad within 5 (BUILD_NOTES, session 12;
  # 0.6 s, sized on the 3 rad/s joint limit, ended 11 fast turns 5.5-15 mrad off).
  - name: wrist_about_slow
    singularity: wrist
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 8, match_posture: true}
    motion: {distance: [0.05, 0.2], angle_deg: [0.0, 10.0], speed: [0.1, 0.4], settle_s: 1.0}
    postures: [up, down]
    base: {criteria: {max_orientation_error_rad: null}}
  - name: wrist_about_fast
    singularity: wrist
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 8, match_posture: true}
    motion: {distance: [0.2, 0.6], angle_deg: [0.0, 10.0], speed: [0.4, 1.5], settle_s: 1.0}
    postures: [up, down]
    base: {criteria: {max_orientation_error_rad: null}}
  # Turn across u (exactly normal to it, at a random azimuth): reachable at the lock, so
  # every criterion holds.
  - name: wrist_across_slow
    singularity: wrist
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 8, match_posture: true}
    motion: {distance: [0.05, 0.2], angle_deg: [90.0, 90.0], speed: [0.1, 0.4]}
    postures: [up, down]
  - name: wrist_across_fast
    singularity: wrist
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 8, match_posture: true}
    motion: {distance: [0.2, 0.6], angle_deg: [90.0, 90.0], speed: [0.4, 1.5]}
    postures: [up, down]
  # Turns at random angles to u (10-170 deg): part of each turns about u, so as for the
  # turns about it only the final orientation error is bounded, after the same 1.0 s.
  - name: wrist_random
    singularity: wrist
    samples: 35
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 10, match_posture: true}
    motion: {distance: [0.1, 0.5], angle_deg: [10.0, 170.0], speed: [0.3, 1.5], settle_s: 1.0}
    postures: [up, down]
    base: {criteria: {max_orientation_error_rad: null}}
  # Cross the lock: q5 from one side to the other (a turn about joint 5's axis, normal to
  # u: reachable, every criterion holds).
  - name: wrist_cross_slow
    singularity: wrist
    samples: 20
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.02, 0.08], exact: 0, match_posture: true}
    motion: {kind: cross, speed: [0.1, 0.4]}
    postures: [up, down]
  - name: wrist_cross_fast
    singularity: wrist
    samples: 20
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.1, 0.3], exact: 0, match_posture: true}
    motion: {kind: cross, speed: [0.4, 1.5]}
    postures: [up, down]
  # Enter the lock from outside its neighbourhood (|sin q5| = 0.11-0.3) and stop on it.
  - name: wrist_enter
    singularity: wrist
    samples: 20
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.11, 0.3], exact: 0, match_posture: true}
    motion: {kind: enter, speed: [0.2, 1.5]}
    postures: [up, down]
  # -------------------------------------------------------- double and triple locks
  # Elbow and wrist at once (the paper's experiment, randomized): leave the elbow inward,
  # orientation held, the wrist exactly locked at the start.
  - name: elbow_wrist_exit
    singularity: elbow
    samples: 28
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 9, also_at: [wrist]}
    motion: {distance: [-0.12, -0.03], angle_deg: [0.0, 75.0], speed: [0.05, 0.3], speed_cap: 0.5}
    postures: [up, down]
  # Turns across the wrist's lost axis with the elbow stretched.
  - name: wrist_elbow_turn
    singularity: wrist
    samples: 20
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.005, 0.15], exact: 7, also_at: [elbow]}
    motion: {distance: [0.1, 0.4], angle_deg: [90.0, 90.0], speed: [0.2, 1.5]}
    postures: [up, down]
  # Elbow and overhead: the arm stretched straight up (q2 = 90 deg); leave the elbow lock
  # straight down, staying on the overhead lock (the wrist centre keeps its distance d3
  # from axis 1). Not along -u: that points from the wrist centre to the shoulder point,
  # 10 deg off vertical towards axis 1, into the cylinder of radius d3 the wrist centre
  # cannot enter (a first sample ended 8-22 mm off that unreachable target).
  - name: elbow_overhead_exit
    singularity: elbow
    samples: 25
    compare_samples: 5
    start:
      q0: [0.0, 1.57, -1.52, 0.0, 1.1, 0.0]
      jitter_rad: 0.2
      measure: [0.002, 0.06]
      exact: 9
      also_at: [overhead]
    motion: {distance: [0.03, 0.12], reference: [0.0, 0.0, -1.0], speed: [0.05, 0.3], speed_cap: 0.5}
    postures: [up, down]
  # Overhead and wrist: translate along or off z1 with the wrist locked.
  - name: overhead_wrist_exit
    singularity: overhead
    samples: 25
    compare_samples: 5
    start: {jitter_rad: 0.2, measure: [0.002, 0.06], exact: 9, also_at: [wrist], match_posture: true}
    motion: {distance: [0.01, 0.035], angle_deg: [0.0, 80.0], speed: [0.02, 0.3], speed_cap: 0.1}
    postures: [up, down]
  # All three at once: stretched straight up with the wrist locked; leave the elbow
  # straight down (as elbow_overhead_exit).
  - name: triple_exit
    singularity: elbow
    samples: 25
    compare_samples: 5
    start:
      q0: [0.0, 1.57, -1.52, 0.0, 0.6, 0.0]
      jitter_rad: 0.2
      measure: [0.002, 0.06]
      exact: 9
      also_at: [overhead, wrist]
    motion: {distance: [0.03, 0.12], reference: [0.0, 0.0, -1.0], speed: [0.05, 0.3], speed_cap: 0.5}
    postures: [up, down]
  # ------------------------------------------------- crossings along joint-space lines
  # The analytic model's controller on joint-space lines through each lock (the desired
  # pose is the forward kinematics of the line: feasible by construction). The elbow can
  # only be crossed this way (its lock bounds the workspace).
  - name: elbow_line
    singularity: elbow
    samples: 30
    compare_samples: 5
    line:
      q_singular: [0.0, 0.3, -1.5238184104468135, 0.0, 0.6, 0.0]
      direction: [0, 0, 1, 0, 0, 0]
      jitter_joints: [0, 1, 3, 4, 5]
      jitter_rad: 0.2
      half_width_rad: [0.1, 0.25]
      start_fraction: [-1.0, 0.2]
      exact: 5
    durations: [1.2]
  - name: overhead_line
    singularity: overhead
    samples: 30
    compare_samples: 5
    line:
      q_singular: [0.0, 1.0585770059, -0.5, 0.0, 0.6, 0.0]
      direction: [0, 1, 0, 0, 0, 0]
      jitter_joints: [0, 3, 4, 5]
      jitter_rad: 0.2
      half_width_rad: [0.03, 0.1]
      start_fraction: [-1.0, 0.2]
      exact: 5
    durations: [1.2]
  - name: wrist_line
    singularity: wrist
    samples: 30
    compare_samples: 5
    line:
      q_singular: [0.0, 0.5, -1.0, 0.3, 0.0, 0.0]
      direction: [0, 0, 0, 0, 1, 0]
      jitter_joints: [0, 1, 2, 3, 5]
      jitter_rad: 0.2
      half_width_rad: [0.1, 0.3]
      start_fraction: [-1.0, 0.2]
      exact: 5
    durations: [1.2]
  # ------------------------------------------------------------- gain and eps grids
  # The default gains and a softer task (10 rad/s bandwidth) x the default eps, half and
  # 1.5x it, both postures, at each lock (the overhead's in the arm plane: see
  # overhead_exit_inplane).
  - name: grid_elbow
    singularity: elbow
    samples: 4
    compare_samples: 1
    start: {jitter_rad: 0.2, measure: [0.002, 0.05], exact: 2}
    motion: {distance: [-0.08, -0.02], angle_deg: [0.0, 60.0], speed: [0.05, 0.2], speed_cap: 0.5}
    postures: [up, down]
    gains: &gain_grid
      - {}
      - {kp_position: 100.0, kd_position: 20.0, kp_orientation: 100.0, kd_orientation: 20.0}
    epsilons: [{}, {elbow: 0.02}, {elbow: 0.06}]
  - name: grid_overhead
    singularity: overhead
    samples: 4
    compare_samples: 1
    start: {jitter_rad: 0.2, measure: [0.002, 0.05], exact: 2, match_posture: true}
    motion: {distance: [0.02, 0.08], angle_deg: [90.0, 90.0], speed: [0.05, 0.2]}
    postures: [up, down]
    gains: *gain_grid
    epsilons: [{}, {overhead: 0.02}, {overhead: 0.06}]
  - name: grid_wrist
    singularity: wrist
    samples: 4
    compare_samples: 1
    start: {jitter_rad: 0.2, measure: [0.005, 0.12], exact: 2, match_posture: true}
    motion: {distance: [0.1, 0.4], angle_deg: [90.0, 90.0], speed: [0.2, 1.0]}
    postures: [up, down]
    gains: *gain_grid
    epsilons: [{}, {wrist: 0.05}, {wrist: 0.15}]
