"""Compiled (numba ``njit(cache=True)``) kernels of the control tick, on float64 arrays.

- :mod:`.lapack`: numpy's own Cholesky/LU, bound by symbol so results are numpy's bits;
- :mod:`.linalg`: SPD inverse, eigen pseudo-inverse with the oracle's ``rcond`` rules;
- :mod:`.opspace`: the prioritized dynamically consistent hierarchy, OSC;
- :mod:`.targets`: pose error, velocity-saturated F*, blend weights, Type 1/2 targets;
- :mod:`.tasks`: each singularity's strategy task and the fade of F*;
- :mod:`.blend`: the singular frame and the multilinear blend over subsets;
- :mod:`.puma560`: the analytic PUMA 560 analysis from J and X_WE;
- :mod:`.numeric`: the numeric model's closed-form analysis from J and Ep (:mod:`.svd`:
  numpy's dgesdd/dsyevd/dsyrk); :mod:`.coupled`: the law's branches for its couplings, hold
  Jacobians, sides, rate bounds and posture; :mod:`.numeric_tick`: the tick with it;
- :mod:`.chang_khatib`: the whole tick (:func:`~.chang_khatib.law`,
  :func:`~.chang_khatib.puma_tick`); :mod:`.inputs`: input checks;
- :mod:`.layout`: array layouts; :mod:`.buffers`: one Context's output buffers (the adapter
  is :mod:`drake_singular.laws.compiled`).

The readable numpy law (:mod:`drake_singular.laws.chang_khatib`) is the oracle they are tested
against (``tests/test_kernels*.py``).
"""
