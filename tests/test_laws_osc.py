"""laws.osc: the inverses of the mobility behind the OSC baselines."""

from __future__ import annotations

import numpy as np
import pytest

from drake_singular.laws.osc import (
    chiaverini_damping,
    damped_lambda,
    pinv_lambda,
    truncated_lambda,
)


def test_inverses_of_the_mobility():
    rng = np.random.default_rng(3)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    w = np.array([1e-20, 1e-5, 1e-3, 0.1, 1.0, 4.0])
    M = (U * w) @ U.T
    # pinv drops only eigenvalues at round-off of the largest.
    P = pinv_lambda(M)
    np.testing.assert_allclose(P @ M @ P, P, rtol=0, atol=1e-6 * np.abs(P).max())
    assert np.linalg.matrix_rank(P, tol=1e-3) == 5
    # damping: eigenvalues 1/(w + λ²).
    np.testing.assert_allclose(
        np.linalg.eigvalsh(damped_lambda(M, 1e-4)), np.sort(1 / (w + 1e-4)), rtol=1e-9
    )
    # truncation: σ = √w below 0.01 dropped.
    T, dropped = truncated_lambda(M, 0.01)
    assert dropped == 2
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(T))[-4:], np.sort(1 / w[2:]), rtol=1e-9)
    # Chiaverini's schedule: 0 outside, λ_max² at σ = 0, continuous at σ_ε.
    assert chiaverini_damping(0.05, 0.04, 0.02) == 0.0
    assert chiaverini_damping(0.0, 0.04, 0.02) == pytest.approx(4e-4)
    assert chiaverini_damping(0.04 - 1e-12, 0.04, 0.02) == pytest.approx(0.0, abs=1e-12)
