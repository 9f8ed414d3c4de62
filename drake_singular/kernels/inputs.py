"""Validation of the controller's inputs before the kernels run (numba ``njit``)."""

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def check_inputs(x, V_d, A_d, X_d):
    """0 if the inputs are valid, else the first bad port: 1 estimated_state, 2
    V_WE_desired, 3 A_WE_desired (non-finite), 4 X_WE_desired non-finite, 5 its rotation
    not orthonormal (max |RᵀR − I| ≥ 1e-6)."""
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return 1
    for i in range(6):
        if not np.isfinite(V_d[i]):
            return 2
    for i in range(6):
        if not np.isfinite(A_d[i]):
            return 3
    for i in range(4):
        for j in range(4):
            if not np.isfinite(X_d[i, j]):
                return 4
    worst = 0.0
    for i in range(3):
        for j in range(3):
            s = -1.0 if i == j else 0.0
            for r in range(3):
                s += X_d[r, i] * X_d[r, j]
            worst = max(worst, abs(s))
    if not worst < 1e-6:
        return 5
    return 0
