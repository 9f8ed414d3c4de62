"""JIT warm-up of the compiled tick: a fresh process with an empty numba cache, then a
second process that loads it (``jit_warmup_s``, ``jit_cached_s``)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

_SNIPPET = "from drake_singular.laws.compiled import warm_up; print(warm_up())"


def _run(cache_dir: str) -> tuple[float, float]:
    """(seconds inside warm_up, process wall seconds) of one fresh interpreter."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    t0 = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-W", "ignore", "-c", _SNIPPET],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return float(out.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


def jit_warmup() -> dict:
    """The compile (empty cache, NUMBA_CACHE_DIR a new temporary directory) and the
    cached load (a second process, same directory) of the compiled tick, in seconds:
    inside :func:`~drake_singular.laws.compiled.warm_up` and for the whole process."""
    with tempfile.TemporaryDirectory(prefix="drake_singular_numba_") as cache:
        first, first_wall = _run(cache)
        second, second_wall = _run(cache)
    return {
        "jit_warmup_s": first,
        "jit_cached_s": second,
        "jit_warmup_process_s": first_wall,
        "jit_cached_process_s": second_wall,
    }
