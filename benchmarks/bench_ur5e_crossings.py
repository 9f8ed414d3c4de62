"""Joint-space lines through the singularities of a UR5e-like arm, closed loop.

The arm is tests/data/ur5e_like.urdf (published UR5e DH lengths and link masses), run
as a new user would: ``SingularityController`` with its default (numeric) model at the
flange ``tool0``, and ``PinvOsc`` on the same path. The desired pose, twist and
acceleration are the forward kinematics of a minimum-jerk joint-space line (2 s) through
the shoulder lock (the wrist point crossing the plane of axes 1 and 2), the elbow lock
(q3 = 0) and the wrist lock (q5 = 0). Discrete plant, 1 ms, gravity. (A line from one
side of a lock to the other crosses it; how close the 1 ms samples come to the exact
lock is what pinv OSC's torque steps depend on.)

    PYTHONPATH=. python benchmarks/bench_ur5e_crossings.py [--json PATH] [NAME ...]

Prints, per path and controller: max joint speed (rad/s), max per-tick torque step
(% of the effort limit), max position error orthogonal to the active translational
singular directions (mm), max orientation error (mrad).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from _ur5e import (  # noqa: E402
    ELBOW_LINE,
    SHOULDER_LINE,
    SHOULDER_Q_STAR,
    WRIST_LINE,
    run_line,
    shoulder_factor,
)

PATHS = {
    "shoulder": SHOULDER_LINE,
    "elbow": ELBOW_LINE,
    "wrist": WRIST_LINE,
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help=f"paths to run (default all: {list(PATHS)})")
    parser.add_argument("--json", help="write the rows to this file")
    args = parser.parse_args(argv)
    names = args.names or list(PATHS)
    unknown = [n for n in names if n not in PATHS]
    if unknown:
        parser.error(f"unknown path(s) {unknown}; choose from {list(PATHS)}")
    rows = []
    print(f"shoulder lock at q* = {np.round(SHOULDER_Q_STAR, 4).tolist()}")
    print("| path | controller | joint speed (rad/s) | torque step (% limit) "
          "| orth. error (mm) | orient. error (mrad) | wall (s) |")  # fmt: skip
    print("|---|---|---:|---:|---:|---:|---:|")
    for name in names:
        line = PATHS[name]
        for controller in ("singularity", "osc_pinv"):
            t0 = time.perf_counter()
            m = run_line(line, controller)["metrics"]
            wall = time.perf_counter() - t0
            row = {"path": name, "controller": controller, "wall_s": wall, **m}
            rows.append(row)
            print(
                f"| {name} | {controller} | {m['max_joint_speed_rad_s']:.2f} "
                f"| {100 * m['max_torque_step_ratio']:.2f} "
                f"| {1e3 * m['max_orthogonal_error_m']:.3f} "
                f"| {1e3 * m['max_orientation_error_rad']:.2f} | {wall:.1f} |",
                flush=True,
            )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    ts = np.arange(0.0, 2.7, 1e-3)
    r_min = min(abs(shoulder_factor(SHOULDER_LINE(t)[0])) for t in ts)
    print(f"shoulder: closest |r| of the desired path on the 1 ms grid = {1e6 * r_min:.1f} µm")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
