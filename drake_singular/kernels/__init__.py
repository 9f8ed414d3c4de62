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

import hashlib as _hashlib
from pathlib import Path as _Path


def _drop_stale_numba_caches() -> None:
    """Deletes this package's numba disk caches when any kernel source changed since they
    were written. numba checks a cached function only against its own file: a caller whose
    file did not change (``chang_khatib.puma_tick``) is loaded with the machine code of a
    callee it linked from another file (``tasks.strategy_tasks``) as it was — after an
    upgrade or an edit, stale kernels (found so: a re-installed package ran the previous
    Type 1 target). The key is the SHA-256 of every ``kernels/*.py``, kept beside the
    caches; a read-only install just keeps what numba does itself."""
    here = _Path(__file__).parent
    digest = _hashlib.sha256()
    for f in sorted(here.glob("*.py")):
        digest.update(f.name.encode() + b"\0" + f.read_bytes())
    key = digest.hexdigest()
    cache = here / "__pycache__"
    marker = cache / "kernels-source.sha256"
    try:
        if marker.read_text() == key:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in cache.iterdir():
            if f.suffix in (".nbi", ".nbc"):
                f.unlink()
        marker.write_text(key)
    except OSError:
        pass


_drop_stale_numba_caches()
