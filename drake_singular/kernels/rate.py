"""The output stage's torque-rate bound, compiled (numba ``njit``); the reference is
:func:`drake_singular.laws.rate.rate_limited`."""

from numba import njit


@njit(cache=True, error_model="numpy")
def limit_rate(tau, prev, max_step):
    """In place: τ ← prev + s(τ − prev), s = min(1, minᵢ max_stepᵢ/|τᵢ − prevᵢ|); returns s.
    ``prev`` is [flag; τ_prev]: with flag 0 (no tick yet) τ is left as it is."""
    if prev[0] < 0.5:
        return 1.0
    s = 1.0
    for i in range(tau.shape[0]):
        d = abs(tau[i] - prev[i + 1])
        if d > max_step[i]:
            s = min(s, max_step[i] / d)
    if s < 1.0:
        for i in range(tau.shape[0]):
            tau[i] = prev[i + 1] + s * (tau[i] - prev[i + 1])
    return s
