# The numeric singularity model (generic SVD, for any arm) crossing every singularity of
# the PUMA 560 (its analytic model NOT used by the controller) and of the 7-DoF KUKA
# iiwa 14, on joint-space lines through a singular configuration: the desired pose is
# the forward kinematics of the line, so every case is feasible. Starts the full width
# before the singular set (crossings), exactly on it (exits) and just inside or outside;
# criteria: the scenario floors. 60 cases for our controller + 40 for two baselines;
# about 5 s of wall time per case on this machine (the numeric tick is ~1.4 ms).
# Run: drake-singular sweep numeric_crossings --out rows.jsonl --workers 2
name: numeric_crossings
description: "numeric model: joint-space lines through the PUMA's (numeric) and the iiwa 14's singularities"
seed: 714
controllers: [singularity]
timeout_s: 300.0
families:
  # PUMA wrist lock (q5 = 0), crossed along q5; the other joints jittered.
  - name: puma_numeric_wrist
    singularity: wrist
    samples: 6
    line:
      q_singular: [0.0, 0.5, -1.0, 0.3, 0.0, 0.0]
      direction: [0, 0, 0, 0, 1, 0]
      jitter_joints: [0, 1, 2, 3, 5]
      jitter_rad: 0.2
      half_width_rad: [0.2, 0.4]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [1.5, 3.0]
    base: {robot: puma560, singularity_model: numeric}
  # PUMA elbow lock (q3 = atan2(-d4, a3)): across full stretch, the elbow flips side.
  - name: puma_numeric_elbow
    singularity: elbow
    samples: 6
    line:
      q_singular: [0.0, 0.3, -1.5238184104468135, 0.0, 0.6, 0.0]
      direction: [0, 0, 1, 0, 0, 0]
      jitter_joints: [0, 1, 3, 4, 5]
      jitter_rad: 0.2
      half_width_rad: [0.15, 0.3]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [1.5, 3.0]
    base: {robot: puma560, singularity_model: numeric}
  # PUMA overhead lock (wrist centre over axis 1), crossed along q2; q1, q4-q6 jittered
  # (they do not move it).
  - name: puma_numeric_overhead
    singularity: overhead
    samples: 6
    line:
      q_singular: [0.0, 1.0585770059, -0.5, 0.0, 0.6, 0.0]
      direction: [0, 1, 0, 0, 0, 0]
      jitter_joints: [0, 3, 4, 5]
      jitter_rad: 0.2
      half_width_rad: [0.05, 0.12]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [1.5, 3.0]
    base: {robot: puma560, singularity_model: numeric}
  # iiwa 14 elbow stretched (q4 = 0): the one singularity of the 6-D task it has alone.
  # The line flips the elbow; the controller keeps its side and reconfigures the other
  # joints on the way out, which q4's 75 deg/s limit does not allow in 1.5 s (3 of 6 miss
  # there: a 24.6 mm lag, or 5-6 % torque steps; BUILD_NOTES), so 2 s and 3 s.
  - name: iiwa_elbow
    singularity: elbow_q4
    samples: 6
    line:
      q_singular: [0.0, 0.5, 0.0, 0.0, 0.0, 0.85, 0.0]
      direction: [0, 0, 0, 1, 0, 0, 0]
      jitter_joints: [0, 1, 2, 4, 5, 6]
      jitter_rad: 0.2
      half_width_rad: [0.2, 0.4]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [2.0, 3.0]
    base: {robot: iiwa14, singularity_model: numeric}
  # iiwa 14 with axes 1-3 and 5-7 collinear at once (q2 = q6 = 0): singular for the 6-D
  # task (each alone is not: the 7th joint compensates).
  - name: iiwa_shoulder_wrist
    singularity: q2_q6
    samples: 6
    line:
      q_singular: [0.0, 0.0, 0.0, -1.2, 0.0, 0.0, 0.0]
      direction: [0, 1, 0, 0, 0, 1, 0]
      jitter_joints: [0, 2, 3, 4, 6]
      jitter_rad: 0.2
      half_width_rad: [0.15, 0.3]
      start_fraction: [-1.0, 0.2]
      exact: 1
    durations: [1.5, 3.0]
    base: {robot: iiwa14, singularity_model: numeric}
  # The baselines on the same kind of lines (one duration).
  - name: baselines_iiwa_elbow
    singularity: elbow_q4
    samples: 10
    line:
      q_singular: [0.0, 0.5, 0.0, 0.0, 0.0, 0.85, 0.0]
      direction: [0, 0, 0, 1, 0, 0, 0]
      jitter_joints: [0, 1, 2, 4, 5, 6]
      jitter_rad: 0.2
      half_width_rad: [0.2, 0.4]
      start_fraction: [-1.0, 0.2]
    durations: [1.5]
    controllers: [osc_pinv, osc_dls]
    base: {robot: iiwa14, singularity_model: numeric}
  - name: baselines_puma_wrist
    singularity: wrist
    samples: 10
    line:
      q_singular: [0.0, 0.5, -1.0, 0.3, 0.0, 0.0]
      direction: [0, 0, 0, 0, 1, 0]
      jitter_joints: [0, 1, 2, 3, 5]
      jitter_rad: 0.2
      half_width_rad: [0.2, 0.4]
      start_fraction: [-1.0, 0.2]
    durations: [1.5]
    controllers: [osc_pinv, osc_dls]
    base: {robot: puma560, singularity_model: numeric}
