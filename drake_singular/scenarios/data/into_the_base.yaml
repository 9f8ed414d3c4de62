# The PUMA's wrist centre is commanded 0.3 m back and 0.5 m down in 2 s, into the base
# column, held 1 s and brought back in 2 s. Joint 2 reaches its -45 deg limit on the
# way; the limit level (5 deg buffer) holds it 2.6 deg off the stop, the target is then
# unreachable, and the arm follows again when the target comes back. The orthogonal
# error bound is lifted for this scenario only: a target inside the base cannot be
# tracked (physical; BUILD_NOTES, "Joint-space levels").
name: into_the_base
description: "PUMA: the target goes into the base and back; joint 2 is held off its limit"
robot: puma560
q0: [0.0, 0.3, -1.2, 0.0, 0.6, 0.0]
waypoints:
  - {time: 2.0, offset: [-0.3, 0.0, -0.5]}
  - {time: 3.0, offset: [-0.3, 0.0, -0.5]}
  - {time: 5.0, offset: [0.0, 0.0, 0.0]}
duration: 5.5
criteria:
  max_orthogonal_error_m: null
