"""Sweep scaling on this machine: cases per minute with 1 and 2 local worker processes
and through a 2-worker Dask LocalCluster (127.0.0.1), the parallel efficiency, and the
per-case overhead of each path.

    python benchmarks/bench_sweep.py --out benchmarks/bench_sweep.json

Two kinds of cases, both from a built-in-style spec written here:

- *real*: short PUMA runs (``--duration`` s simulated, default 0.3) of the singularity
  controller leaving the elbow and wrist locks;
- *trivial*: the same with 2 ms simulated, so a case is little more than building the
  Diagram — their wall time is dominated by what each path adds per case.

Per-case overhead of a path = (workers × elapsed − Σ in-case wall time) / cases, where
the in-case wall time is the row's ``wall_time_s`` (build + simulate + metrics, timed in
the worker). It includes pickling, scheduling, the result's trip back, writing the row
and, for short sweeps, the idle tail when cases do not divide evenly among workers.
Worker start-up is measured separately (a fresh pool / a fresh cluster), and the
timed runs start warm.

Each path runs ``--repeat`` times (order rotated) and the median is kept. Other
processes on the machine compete for the cores: the load average is recorded before and
after, and ``cpu_share`` (Σ CPU time of the cases / (workers × elapsed)) says how much
of its worker slots a path actually got — the efficiency means little when it is low.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

SPEC = """
name: bench
seed: 5
controllers: [singularity]
families:
  - name: elbow
    singularity: elbow
    samples: {n_elbow}
    start: {{jitter_rad: 0.1, measure: [0.005, 0.02], exact: 1}}
    motion: {{distance: [-0.008, -0.004], angle_deg: [0.0, 20.0], move_fraction: 0.7}}
    durations: [{duration}]
  - name: wrist
    singularity: wrist
    samples: {n_wrist}
    start: {{jitter_rad: 0.1, measure: [0.02, 0.06], exact: 1}}
    motion: {{distance: [-0.02, 0.02], angle_deg: [60.0, 90.0], move_fraction: 0.4}}
    durations: [{duration}]
"""


def make_cases(n, duration, tmp):
    from drake_singular.experiments.sweep import expand_cases, load_sweep_spec

    path = Path(tmp) / f"bench_{n}_{duration}.yaml"
    path.write_text(SPEC.format(n_elbow=(n + 1) // 2, n_wrist=n // 2, duration=duration))
    return expand_cases(load_sweep_spec(path))[:n]


def timed_sweep(cases, tmp, label, **kw):
    from drake_singular.experiments.sweep import read_rows, run_sweep

    out = Path(tmp) / f"{label}_{time.monotonic_ns()}.jsonl"
    t0 = time.perf_counter()
    s = run_sweep(cases, out, quiet=True, **kw)
    elapsed = time.perf_counter() - t0
    rows = read_rows(out)
    assert len(rows) == len(cases) and not s.errors, (label, s)
    in_case = sum(r["wall_time_s"] for r in rows)
    cpu = sum(r["cpu_time_s"] for r in rows)
    workers = kw.get("workers", 2)
    workers = 1 if workers == 0 else workers
    return {
        "cases": len(cases),
        "elapsed_s": elapsed,
        "cases_per_minute": 60.0 * len(cases) / elapsed,
        "mean_in_case_wall_s": in_case / len(cases),
        "mean_in_case_cpu_s": cpu / len(cases),
        # The share of the worker slots' time that our cases got the CPU.
        "cpu_share": cpu / (workers * elapsed),
        "overhead_per_case_s": (workers * elapsed - in_case) / len(cases),
        "rows": rows,
    }


def summarize(runs):
    """Median over repeats of every number; the rows of the first repeat."""
    out = {}
    for key in runs[0]:
        if key == "rows":
            out[key] = runs[0][key]
        else:
            out[key] = statistics.median(r[key] for r in runs)
            if key != "cases":
                out[f"{key}_all"] = [r[key] for r in runs]
    return out


def loadavg():
    return list(os.getloadavg()) if hasattr(os, "getloadavg") else None


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/bench_sweep.json"))
    parser.add_argument("--cases", type=int, default=8, help="real cases per run")
    parser.add_argument("--duration", type=float, default=0.3, help="simulated s per real case")
    parser.add_argument("--trivial", type=int, default=40, help="trivial (2 ms) cases per run")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each path (median kept)")
    args = parser.parse_args(argv)

    import dask
    import distributed

    result = {
        "machine": {
            "cpu_count": os.cpu_count(),
            "platform": platform.platform(),
            "python": sys.version.split()[0],
            "dask": dask.__version__,
            "distributed": distributed.__version__,
        },
        "load_average_before": loadavg(),
    }
    with tempfile.TemporaryDirectory() as tmp:
        real = make_cases(args.cases, args.duration, tmp)
        trivial = make_cases(args.trivial, 0.002, tmp)
        result["real_case_simulated_s"] = args.duration
        runs = measure(result, real, trivial, tmp, args.repeat)
    for kind in runs.values():
        for run in kind.values():
            del run["rows"]
    result.update(figures(runs, args.trivial))
    result["load_average_after"] = loadavg()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps({k: v for k, v in result.items() if k != "runs"}, indent=2))
    for kind, rs in runs.items():
        for name, v in rs.items():
            print(
                f"{kind:8s} {name:11s} {v['cases_per_minute']:7.1f} cases/min  "
                f"overhead {1e3 * v['overhead_per_case_s']:7.1f} ms/case  "
                f"in-case wall {v['mean_in_case_wall_s']:.3f} s, "
                f"cpu {v['mean_in_case_cpu_s']:.3f} s, cpu share {v['cpu_share']:.2f}"
            )
    return 0


def measure(result, real, trivial, tmp, repeat):
    """Start-up times into ``result``; the runs of every path (rows included), by kind."""
    import distributed
    from dask.distributed import Client, LocalCluster

    import drake_singular.experiments.sweep as sweep

    # Start-up: a fresh local pool (the fork server, pydrake preloaded, starts on the
    # first pool of a process) and a fresh Dask cluster with its workers' imports.
    t0 = time.perf_counter()
    timed_sweep(trivial[:2], tmp, "warm_local", workers=2)
    result["startup_local_pool_first_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    timed_sweep(trivial[:2], tmp, "warm_local2", workers=2)
    result["startup_local_pool_again_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cluster = LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    client = Client(cluster)
    client.run(importlib.import_module, "drake_singular.scenarios.run")
    result["startup_dask_cluster_s"] = time.perf_counter() - t0
    try:
        paths = {
            "in_process": dict(workers=0),
            "local_1": dict(workers=1),
            "local_2": dict(workers=2),
            "dask_2": dict(client=client),
        }
        runs = {}
        for kind, cases in (("real", real), ("trivial", trivial)):
            raw = {name: [] for name in paths}
            for rep in range(repeat):
                # Rotate the order so that a change in the machine's load hits all paths.
                names = list(paths)[rep % len(paths) :] + list(paths)[: rep % len(paths)]
                for name in names:
                    if kind == "real" and name == "in_process":
                        continue  # the same as local_1 but for the pool
                    raw[name].append(timed_sweep(cases, tmp, name, **paths[name]))
            runs[kind] = {name: summarize(v) for name, v in raw.items() if v}
        # Round trip of an empty task through the scheduler (no Drake at all).
        n = 200
        t0 = time.perf_counter()
        for f in distributed.as_completed([client.submit(int, i, pure=False) for i in range(n)]):
            f.result()
        result["dask_empty_task_s"] = (time.perf_counter() - t0) / n
    finally:
        client.close()
        cluster.close()
    # Same rows whatever the path (metrics to 1e-12), the determinism claim.
    ref = {r["case_id"]: sweep.deterministic_part(r) for r in runs["real"]["local_1"]["rows"]}
    result["rows_identical_across_paths"] = all(
        {r["case_id"]: sweep.deterministic_part(r) for r in run["rows"]} == ref
        for run in runs["real"].values()
    )
    return runs


def figures(runs, n_trivial):
    """The headline figures of the runs (rows removed)."""
    r1 = runs["real"]["local_1"]["cases_per_minute"]
    triv = runs["trivial"]
    return {
        "runs": runs,
        "cases_per_minute": {k: v["cases_per_minute"] for k, v in runs["real"].items()},
        "parallel_efficiency_local_2": runs["real"]["local_2"]["cases_per_minute"] / (2 * r1),
        "parallel_efficiency_dask_2": runs["real"]["dask_2"]["cases_per_minute"] / (2 * r1),
        "cpu_share": {k: v["cpu_share"] for k, v in runs["real"].items()},
        "overhead_per_case_s": {k: v["overhead_per_case_s"] for k, v in triv.items()},
        "dask_vs_local_2_extra_per_case_s": (
            triv["dask_2"]["elapsed_s"] - triv["local_2"]["elapsed_s"]
        )
        / n_trivial,
        "mean_real_case_wall_s": statistics.mean(
            v["mean_in_case_wall_s"] for v in runs["real"].values()
        ),
    }


if __name__ == "__main__":
    sys.exit(main())
