"""Singular frame and reduced Jacobian (singularities.frame) at the PUMA's exact locks."""

from __future__ import annotations

import numpy as np
import pytest
from _singular import CONFIG_NAMES, rank

from drake_singular.singularities import (
    reduced_opspace,
)

SEED = 1995


# --------------------------------------------------------------------- reduced Jacobian
@pytest.mark.parametrize("name", ["regular"] + CONFIG_NAMES)
def test_reduced_jacobian_full_row_rank_and_dynamically_consistent(puma, configs, name):
    q = (0.1, 0.3, -0.8, 0.4, 0.6, 0.2) if name == "regular" else configs[name][0]
    locks = set() if name == "regular" else configs[name][1]
    J = puma.J(q)
    A = puma.plant.CalcMassMatrix(puma.set(q))
    S = puma.model.analyze(puma.plant, puma.ctx, np.zeros(6))
    red = reduced_opspace(J, A, S)
    J_r = red.J_r
    assert J_r.shape == (6 - len(locks), 6)
    assert rank(J_r)[0] == J_r.shape[0]
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        G0 = rng.normal(size=6) * 10
        acc = J_r @ np.linalg.solve(A, red.N_rT @ G0)
        scale = np.linalg.norm(J_r @ np.linalg.inv(A), 2) * np.linalg.norm(G0)
        assert np.linalg.norm(acc) <= 1e-9 * scale
