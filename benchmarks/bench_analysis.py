"""Cost of one singularity analysis of the PUMA 560 (wrist centre, full 6-D task).

Times ``SingularityModel.analyze(plant, context, v)`` for the analytic
:class:`~drake_singular.singularities.Puma560Singularities` and the numeric
:class:`~drake_singular.singularities.numeric.GenericSingularities`, at the toolbox pose ``qn``
(regular) with v ≠ 0 (so the measure bias is computed), after a warm-up. Reports the
median, 10th and 90th percentile in µs per call.

    python benchmarks/bench_analysis.py [--calls 10000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_singular.robots import PUMA560_POSES, add_puma560
from drake_singular.singularities import Puma560Singularities
from drake_singular.singularities.numeric import GenericSingularities


def time_calls(fn, calls: int, warmup: int) -> dict:
    for _ in range(warmup):
        fn()
    t = np.empty(calls)
    clock = time.perf_counter
    for i in range(calls):
        t0 = clock()
        fn()
        t[i] = clock() - t0
    t *= 1e6
    return {
        "calls": calls,
        "median_us": float(np.median(t)),
        "p10_us": float(np.percentile(t, 10)),
        "p90_us": float(np.percentile(t, 90)),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=10_000, help="timed calls per path")
    parser.add_argument("--warmup", type=int, default=500, help="untimed calls first")
    parser.add_argument("--json", type=Path, metavar="PATH", help="write the figures here")
    args = parser.parse_args(argv)
    if args.calls < 1 or args.warmup < 0:
        parser.error("--calls must be ≥ 1 and --warmup ≥ 0")

    plant = MultibodyPlant(0.0)
    add_puma560(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    q = np.array(PUMA560_POSES["qn"])
    v = np.full(6, 0.1)
    plant.SetPositionsAndVelocities(context, np.concatenate([q, v]))
    models = {
        "analytic": Puma560Singularities(plant),
        "generic": GenericSingularities(plant, plant.GetFrameByName("link6")),
    }
    result = {
        "robot": "puma560",
        "configuration": "qn",
        "q": q.tolist(),
        "v": v.tolist(),
        "python": sys.version.split()[0],
        "drake": metadata.version("drake"),
        "machine": platform.machine(),
    }
    for name, model in models.items():
        result[name] = time_calls(
            lambda m=model: m.analyze(plant, context, v), args.calls, args.warmup
        )
    text = json.dumps(result, indent=2)
    if args.json is None:
        print(text)
    else:
        args.json.write_text(text + "\n")
        print(
            f"analytic {result['analytic']['median_us']:.1f} µs, "
            f"generic {result['generic']['median_us']:.1f} µs per call; wrote {args.json}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
