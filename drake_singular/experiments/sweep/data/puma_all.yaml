# The PUMA 560 at all three singularities of its analytic model, the paper's controller
# against every baseline. 122 cases of 1-2 s simulated (167 s in all, about 2.5 s of CPU
# per simulated second): about 3.5 min on 2 idle cores, 9 min on a busy 2-core machine.
# Format: drake_singular/sweep.py. Run: drake-singular sweep puma_all --out rows.jsonl
name: puma_all
description: "elbow (Type 1), overhead and wrist (Type 2) locks: start at or near each, move along or across its direction; all controllers"
seed: 560
controllers: [singularity, osc_pinv, osc_dls, osc_adaptive_dls, osc_truncated, diffik]
timeout_s: 180.0
families:
  # Leave the elbow lock inward (the only way out: outward is beyond reach), along or
  # up to 45 deg off the shoulder->wrist line, orientation held.
  - name: elbow_exit
    singularity: elbow
    samples: 5
    start: {jitter_rad: 0.15, measure: [0.005, 0.04], exact: 2}
    motion: {distance: [-0.12, -0.03], angle_deg: [0.0, 45.0]}
    durations: [1.0]
  # At or near the overhead lock, translate along or up to 45 deg off its direction
  # (z1, normal to the arm plane), orientation held. Only along +z1: at the lock the
  # wrist centre is at d3 = 0.15 m from axis 1, the least it can be, and -z1 points
  # into that unreachable cylinder. Type 2: the direction must be turned (joint 1)
  # before the wrist centre can move along it, so these get more time than the elbow's.
  - name: overhead_cross
    singularity: overhead
    samples: 5
    start: {jitter_rad: 0.15, measure: [0.005, 0.04], exact: 2}
    motion: {distance: [0.02, 0.08], angle_deg: [0.0, 45.0], move_fraction: 0.6}
    durations: [2.0]
  # At or near the wrist lock, turn the hand about (or up to 45 deg off) the lost
  # rotation axis, wrist centre held. The orientation cannot follow a turn about the
  # lost axis until the direction has turned, so only the final orientation counts.
  - name: wrist_turn
    singularity: wrist
    samples: 5
    start: {jitter_rad: 0.15, measure: [0.005, 0.08], exact: 2}
    motion: {distance: [-0.3, 0.3], angle_deg: [0.0, 45.0]}
    durations: [1.5]
    base:
      criteria: {max_orientation_error_rad: null}
  # Gains, neighbourhood and posture grid at the elbow: the default and a softer task
  # (10 rad/s bandwidth), the default elbow epsilon and half of it, both elbow sides.
  - name: elbow_grid
    singularity: elbow
    samples: 2
    start: {jitter_rad: 0.15, measure: [0.005, 0.03], exact: 1}
    motion: {distance: [-0.10, -0.04], angle_deg: [0.0, 30.0]}
    durations: [1.0]
    postures: [up, down]
    gains:
      - {}
      - {kp_position: 100.0, kd_position: 20.0, kp_orientation: 100.0, kd_orientation: 20.0}
    epsilons:
      - {}
      - {elbow: 0.02}
    controllers: [singularity, osc_dls]
