"""Sweeps: families of randomized PUMA 560 cases, run in parallel, one JSON row per case.

- :mod:`~drake_singular.experiments.sweep.spec`: the YAML spec (:class:`SweepSpec`,
  :class:`Family`, :class:`Start`, :class:`Motion`), :func:`load_sweep_spec`;
- :mod:`~drake_singular.experiments.sweep.sampling`: :func:`expand_cases`, the spec's
  deterministic list of :class:`Case` (a Scenario, a controller kind and a stable id);
- :mod:`~drake_singular.experiments.sweep.rows`: :func:`run_case` (one case → one JSON
  row), :func:`read_rows`, :func:`deterministic_part`;
- :mod:`~drake_singular.experiments.sweep.execution`: :func:`run_sweep` on local worker
  processes or a Dask cluster;
- :mod:`~drake_singular.experiments.sweep.report`: success rates, percentiles, a figure.

Built-in specs (``drake_singular/experiments/sweep/data/``): ``puma_space`` (the sweep that
covers the PUMA's singular space, 1510 + 5 × 305 cases), ``puma_all`` (the small one, 122
cases) and ``numeric_crossings`` (the numeric model on joint-space lines). Example::

    name: my_sweep
    seed: 7
    controllers: [singularity, osc_dls]
    timeout_s: 60.0
    families:
      - name: elbow_exit
        singularity: elbow
        samples: 4
        start: {jitter_rad: 0.15, measure: [0.0, 0.03], exact: 1}
        motion: {distance: [-0.12, -0.04], angle_deg: [0.0, 30.0]}
        durations: [1.0]
        gains: [{}, {kp_position: 100.0, kd_position: 20.0}]
        epsilons: [{}, {elbow: 0.02}]
        base: {criteria: {max_joint_speed_rad_s: 4.0}}

Command line: ``drake-singular sweep SPEC --out rows.jsonl`` and ``drake-singular
sweep-report``.
"""

from drake_singular.experiments.sweep.execution import SweepSummary, run_sweep
from drake_singular.experiments.sweep.rows import (
    NONDETERMINISTIC_FIELDS,
    NONDETERMINISTIC_METRICS,
    CaseTimeout,
    deterministic_part,
    error_row,
    read_rows,
    run_case,
)
from drake_singular.experiments.sweep.sampling import (
    DEFAULT_START_Q0,
    Case,
    case_id_of,
    expand_cases,
)
from drake_singular.experiments.sweep.spec import (
    Family,
    Motion,
    Start,
    SweepSpec,
    known_controllers,
    load_sweep_spec,
    sweeps_dir,
)

__all__ = [
    "DEFAULT_START_Q0",
    "NONDETERMINISTIC_FIELDS",
    "NONDETERMINISTIC_METRICS",
    "Case",
    "CaseTimeout",
    "Family",
    "Motion",
    "Start",
    "SweepSpec",
    "SweepSummary",
    "case_id_of",
    "deterministic_part",
    "error_row",
    "expand_cases",
    "known_controllers",
    "load_sweep_spec",
    "read_rows",
    "run_case",
    "run_sweep",
    "sweeps_dir",
]
