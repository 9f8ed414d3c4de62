"""(c) Run a built-in scenario and plot from its log yourself.

Run:  python examples/scenario_and_plot.py
"""

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from drake_singular.scenarios.run import run_scenario  # noqa: E402

result = run_scenario("elbow_wrist_exit", posture="down")
log = result.log
print("passed" if result.passed else f"failed: {result.failures}")

t = log["t"]
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
for j, name in enumerate(log["measure_names"]):
    ax1.plot(t, log["measures"][:, j], label=str(name))
ax1.set_ylabel("s_i (m, or - for the wrist)")
ax1.legend()
speed = np.abs(log["v"]).max(axis=1)
ax2.plot(t, speed, label="max |q̇_i|")
ax2.set_ylabel("joint speed (rad/s)")
ax2.set_xlabel("time (s)")
ax2.legend()
fig.suptitle("elbow_wrist_exit, elbow down: leaving two singularities")
fig.savefig("scenario_measures.png", dpi=100)
print("wrote scenario_measures.png")
