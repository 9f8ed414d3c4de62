"""The controller's output stage: a bound on how fast the commanded torque changes.

A torque law's τ jumps where its structure does — a neighbourhood is entered, a joint-speed
guard engages, a lock's strategy hands over — and a real torque interface refuses or
filters such jumps (libfranka, for one, rate-limits every joint's commanded torque). The
controller therefore moves the actuation from the last tick's towards the law's by at most
``rate × effort limit × period`` per joint and tick: the whole change Δτ = τ_law − τ_prev is
scaled by one factor

    s = min(1, minᵢ max_stepᵢ / |Δτᵢ|),   τ = τ_prev + s Δτ,

so the applied torque is a blend of two of the law's commands (per-joint clamping would
apply a torque that is no tick's, and costs more tracking: BUILD_NOTES). Both ends are
within the effort limits, so the blend is too; neither is NaN, so it is not.

This is the readable reference; :func:`drake_singular.kernels.rate.limit_rate` is the
compiled one the controller runs (equal to it bit for bit).
"""

from __future__ import annotations

import numpy as np

__all__ = ["DEFAULT_TORQUE_RATE", "max_torque_steps", "rate_limited"]

#: Default bound on each joint's torque rate, in its effort limit per second (1/s): the
#: whole range 0 → limit in 25 ms, 4 % of the limit per 1 ms tick (BUILD_NOTES).
DEFAULT_TORQUE_RATE = 40.0


def max_torque_steps(rate: float, effort_limits: np.ndarray, period: float) -> np.ndarray:
    """Each joint's largest torque change per tick (N·m): rate·limit·period (inf where the
    joint has no limit)."""
    return float(rate) * float(period) * np.asarray(effort_limits, dtype=float)


def rate_limited(tau: np.ndarray, tau_prev: np.ndarray, max_step: np.ndarray) -> np.ndarray:
    """τ_prev + s(τ − τ_prev), s the largest factor ≤ 1 that keeps every joint's change
    within ``max_step`` (module docstring)."""
    d = np.asarray(tau, float) - np.asarray(tau_prev, float)
    s = 1.0
    for di, mi in zip(np.abs(d), max_step, strict=True):
        if di > mi:
            s = min(s, mi / di)
    if s >= 1.0:
        return np.array(tau, dtype=float)
    return np.asarray(tau_prev, float) + s * d
