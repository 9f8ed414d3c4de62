"""``drake-singular bench``: every scenario × every controller, and the cost of a tick.

Three measurements in one run (JSON and a markdown table):

1. **Scenario matrix** (:mod:`.matrix`):
   :func:`~drake_singular.scenarios.run.run_scenario` for each scenario and controller
   kind (ours is ``singularity``; the baselines are the other kinds of
   :data:`~drake_singular.scenarios.controllers.CONTROLLERS`) — the run's metrics and its
   pass/fail against the scenario's own criteria.
2. **Cost of a tick** (:mod:`.tick`) of our controller on ``elbow_wrist_exit`` (see
   :func:`tick_cost`): µs per ``actuation`` evaluation (median, 95th percentile)
   replaying a run's states, the closed-loop realtime factor, and the wall-time ratio to
   the same plant following the same joint trajectory under Drake's C++
   InverseDynamicsController.
3. **Scaling** (:mod:`.scaling`) of the generic (SVD) singularity path with the number
   of joints, on planar chains of 3, 6, 12 and 24 revolute joints (:func:`scaling`).

``--quick`` runs every controller on two scenarios (``elbow_wrist_exit``, the paper's
Fig. 4, and ``line_through_wrist``, a regular line crossing the wrist lock), the tick
cost with the minimum sizes (5,000 ticks, 3 pairs) and the scaling with 200 ticks per
chain. :func:`run_bench` runs everything; :func:`markdown` formats the report.
"""

from drake_singular.experiments.bench.matrix import controller_kinds, run_matrix
from drake_singular.experiments.bench.report import QUICK_SCENARIOS, markdown, run_bench
from drake_singular.experiments.bench.scaling import CHAIN_SIZES, planar_chain, scaling
from drake_singular.experiments.bench.tick import TICK_SCENARIO, tick_cost, time_actuation

__all__ = [
    "CHAIN_SIZES",
    "QUICK_SCENARIOS",
    "TICK_SCENARIO",
    "controller_kinds",
    "markdown",
    "planar_chain",
    "run_bench",
    "run_matrix",
    "scaling",
    "tick_cost",
    "time_actuation",
]
