"""Run by tests/test_laws_compiled.py in a fresh process: after ``warm_up()``, a tick and
a held-direction update of each compiled controller compile no new kernel signature.
Prints one JSON line: the signature counts before and after, and the laws that ran."""

import json

import numpy as np
from pydrake.common.value import AbstractValue

from drake_singular.kernels.chang_khatib import puma_tick
from drake_singular.kernels.numeric_tick import numeric_step
from drake_singular.kernels.rate import limit_rate
from drake_singular.laws.compiled import warm_up
from drake_singular.robots import get_robot
from drake_singular.singularities.numeric import GenericSingularities
from drake_singular.systems.controller import SingularityController

KERNELS = {"puma_tick": puma_tick, "numeric_step": numeric_step, "limit_rate": limit_rate}


def _tick(ctrl, plant, frame, q):
    """Two ticks (actuation, then the held/sides update) at q, moving, pose held."""
    ctx = ctrl.CreateDefaultContext()
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    X = plant.CalcRelativeTransform(pc, plant.world_frame(), frame)
    ctrl.GetInputPort("estimated_state").FixValue(ctx, np.r_[q, np.full(len(q), 0.1)])
    ctrl.GetInputPort("X_WE_desired").FixValue(ctx, AbstractValue.Make(X))
    ctrl.GetInputPort("V_WE_desired").FixValue(ctx, np.zeros(6))
    ctrl.GetInputPort("A_WE_desired").FixValue(ctx, np.zeros(6))
    for _ in range(2):
        ctrl.GetOutputPort("actuation").Eval(ctx)
        state = ctx.Clone().get_mutable_state()
        ctrl.CalcForcedUnrestrictedUpdate(ctx, state)
        ctx.SetDiscreteState(state.get_discrete_state())
    return type(ctrl.law()).__name__


def main():
    warm_up()
    before = {k: len(f.signatures) for k, f in KERNELS.items()}
    laws = []
    for name in ("puma560", "iiwa14"):
        spec = get_robot(name)
        plant = spec.make_plant()
        frame = plant.GetFrameByName(spec.frame)
        q = np.array(next(iter(spec.poses.values())), dtype=float) + 0.1
        models = [None, GenericSingularities(plant, frame)] if name == "puma560" else [None]
        for model in models:
            kwargs = {} if model is None else {"singularities": model}
            laws.append(_tick(SingularityController(plant, frame, **kwargs), plant, frame, q))
    after = {k: len(f.signatures) for k, f in KERNELS.items()}
    print(json.dumps({"before": before, "after": after, "laws": laws}))


if __name__ == "__main__":
    main()
