"""(b) The paper's first experiment (Figs. 1-2) from Python.

A 3R planar arm holds its end-effector while an undamped null-space potential swings
its posture; the null-space torque is projected once with the pseudo-inverse and
once with the dynamically consistent inverse J̄. Run:  python examples/nullspace_3r.py
"""

from drake_singular.experiments.nullspace_3r import run_nullspace_3r
from drake_singular.viz.plots import plot_nullspace_3r

results = run_nullspace_3r(duration=5.0)
for projector, run in results.items():
    print(
        f"{projector:>4}: end-effector deviation {run['max_ee_deviation_m'] * 1e3:8.4f} mm, "
        f"null-space swing {run['null_space_swing_rad']:.3f} rad"
    )
print("wrote", plot_nullspace_3r(results, "nullspace_3r.png"))
