"""The side memory of unsigned measures (laws.chang_khatib.sided_singularities)."""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_singular.laws.chang_khatib import sided_singularities
from drake_singular.singularities import TRANSLATIONAL, Singularity


def _sigma(x: float) -> Singularity:
    """A singular value σ = |x| of a 2-joint arm whose signed measure is f = x = q₀ − 0.3."""
    g = np.array([1.0 if x >= 0 else -1.0, 0.0])  # ∇σ flips through σ = 0
    return Singularity(
        name="s", type=1, measure=abs(x), gradient=g, epsilon=0.1,
        direction=np.r_[0, 0, 0, 1.0, 0, 0], kind=TRANSLATIONAL, measure_bias=0.0,
    )  # fmt: skip


def test_the_remembered_side_makes_the_measure_signed_and_continuous():
    sides = np.zeros((1, 2))
    measures = []
    for x in np.linspace(0.05, -0.05, 101):  # the arm passes through σ = 0
        out, sides = sided_singularities([_sigma(x)], sides)
        measures.append(out[0].measure)
        assert np.allclose(out[0].gradient, [1.0, 0.0])  # continuous: the signed branch's
        assert np.allclose(sides[0], [1.0, 0.0])
    m = np.array(measures)
    assert np.allclose(m, np.linspace(0.05, -0.05, 101))  # = f, negative past the lock


def test_unknown_side_takes_the_current_gradient_and_others_pass_through():
    s = _sigma(-0.02)
    out, sides = sided_singularities([s], np.zeros((1, 2)))
    assert out[0] is s and np.allclose(sides[0], s.gradient)
    flat = dataclasses.replace(s, gradient=np.zeros(2))
    out, sides = sided_singularities([flat], np.array([[0.0, 1.0]]))
    assert out[0] is flat and np.allclose(sides[0], [0.0, 1.0])  # kept
