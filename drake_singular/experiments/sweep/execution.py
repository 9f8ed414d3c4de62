"""Running a sweep's cases: in this process, in local worker processes, or on Dask.

:func:`run_sweep` runs the cases in local worker processes (a
``concurrent.futures.ProcessPoolExecutor`` with the ``forkserver`` context, ``spawn``
where there is none) or on a Dask distributed cluster, and appends one row per case to a
JSON Lines file as each finishes (see :func:`~drake_singular.experiments.sweep.rows.run_case`
for the row).
"""

from __future__ import annotations

import collections
import concurrent.futures
import dataclasses
import math
import multiprocessing
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drake_singular.experiments.sweep.rows import RowWriter, error_row, read_rows, run_case
from drake_singular.experiments.sweep.sampling import Case

#: What the fork server imports once, so that each worker forks with pydrake and the
#: case runner loaded (but before any Drake object or thread exists in a worker).
FORKSERVER_PRELOAD = ("drake_singular.experiments.sweep.rows", "drake_singular.scenarios.run")


@dataclasses.dataclass
class SweepSummary:
    """What :func:`run_sweep` did (counts of cases, seconds of wall time)."""

    total: int
    skipped: int
    ran: int
    passed: int
    failed: int
    errors: int
    elapsed_s: float
    backend: str
    #: cases handed out again because their worker died (local: the pool broke; Dask:
    #: KilledWorker — Dask's own rescheduling of a lost task is not counted)
    resubmitted: int = 0

    @property
    def cases_per_minute(self) -> float:
        return 60.0 * self.ran / self.elapsed_s if self.elapsed_s > 0 else math.nan


class _Emitter:
    """Writes each row once, counts it and advances the progress bar."""

    def __init__(self, writer: RowWriter, total: int, quiet: bool, on_row):
        from tqdm import tqdm

        self.writer, self.on_row = writer, on_row
        self.counts: collections.Counter = collections.Counter()
        self.resubmitted = 0
        self.bar = tqdm(
            total=total,
            unit="case",
            disable=quiet or not sys.stderr.isatty(),
            smoothing=0.1,
            dynamic_ncols=True,
        )

    def __call__(self, row: dict) -> None:
        if not self.writer.write(row):
            return
        c = self.counts
        c["error" if row["error"] else "passed" if row["passed"] else "failed"] += 1
        self.bar.set_postfix(
            passed=c["passed"], failed=c["failed"], errors=c["error"], refresh=False
        )
        self.bar.update(1)  # shows the postfix too
        if self.on_row is not None:
            self.on_row(row)


def run_sweep(
    cases: list[Case],
    out: str | Path,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    timeout_s: float | None = None,
    retry_errors: bool = False,
    max_attempts: int = 3,
    quiet: bool = False,
    on_row: Callable[[dict], None] | None = None,
) -> SweepSummary:
    """Runs every case not already in ``out`` and appends its row there as it finishes.

    Args:
        cases: from :func:`~drake_singular.experiments.sweep.sampling.expand_cases`
            (slice it for a limit).
        out: JSON Lines file; rows of cases already in it are kept and those cases
            skipped (``retry_errors``: rows with an error are dropped and re-run).
        workers: local worker processes (default: the CPU count); 0 runs in this
            process (no isolation from crashes, no hard timeout).
        scheduler: address (``tcp://host:port``) of a Dask distributed scheduler to run
            on instead; ``client``: an existing ``dask.distributed.Client`` (either).
        timeout_s: per-case wall-clock limit (s), see ``run_case``.
        max_attempts: a case whose worker dies is re-run; after this many deaths (on
            its own, for local workers; ``KilledWorker`` for Dask) it gets an error row.
        on_row: called with each row after it is written (in this process).

    Every case ends in exactly one row: a case that raises or times out gets its error
    in its row; a case lost with a worker is re-run. Dask workers should have one thread
    each (``--nthreads 1``): a case's simulation holds the GIL most of the time, and the
    hard-timeout watchdog of ``run_case`` is one per process.
    """
    rows_before = read_rows(out)
    errored = {r["case_id"] for r in rows_before if r.get("error")} if retry_errors else set()
    done = {r["case_id"] for r in rows_before} - errored
    todo = [c for c in cases if c.case_id not in done]
    writer = RowWriter(out, drop_ids=errored & {c.case_id for c in cases})
    writer.ids |= done
    emit = _Emitter(writer, len(todo), quiet, on_row)
    t0 = time.perf_counter()
    try:
        if client is not None or scheduler is not None:
            backend = _run_dask(todo, emit, client, scheduler, timeout_s, max_attempts)
        elif workers == 0:
            backend = "in-process"
            for case in todo:
                emit(run_case(case, timeout_s, hard_kill=False))
        else:
            backend = _run_local(
                todo, emit, workers or os.cpu_count() or 1, timeout_s, max_attempts
            )
    finally:
        emit.bar.close()
        writer.close()
    counts = emit.counts
    return SweepSummary(
        total=len(cases),
        skipped=len(cases) - len(todo),
        ran=sum(counts.values()),
        passed=counts["passed"],
        failed=counts["failed"],
        errors=counts["error"],
        elapsed_s=time.perf_counter() - t0,
        backend=backend,
        resubmitted=emit.resubmitted,
    )


def _process_context():
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(list(FORKSERVER_PRELOAD))
        _start_forkserver_beside_this_package()
        return ctx
    return multiprocessing.get_context("spawn")


def _start_forkserver_beside_this_package() -> None:
    """Starts the fork server from the directory that holds this process' drake_singular.

    The fork server runs ``python -c ...``, so the *current directory* is first on its
    ``sys.path``, and (Python ≤ 3.12) it imports the preload modules without applying this
    process' ``sys.path``. Started in a source checkout, it would import that tree's
    ``drake_singular`` rather than the installed one this process runs — a mix of versions,
    and before the source tree could find its models, every case failed. Started from the
    parent directory of the imported package, the same package is found first. The workers
    inherit that directory as their working directory; they read no relative paths (the
    cases carry their scenarios).
    """
    from multiprocessing import forkserver

    import drake_singular

    here = os.getcwd()
    os.chdir(Path(drake_singular.__file__).resolve().parents[1])
    try:
        forkserver.ensure_running()
    finally:
        os.chdir(here)


class _LocalPool:
    """A ProcessPoolExecutor that can be replaced when a worker dies, with its cases."""

    def __init__(self, workers: int, timeout_s: float | None):
        self.ctx = _process_context()
        self.workers, self.timeout_s = workers, timeout_s
        self.pool = self._new()
        self.inflight: dict = {}

    def _new(self):
        return concurrent.futures.ProcessPoolExecutor(max_workers=self.workers, mp_context=self.ctx)

    def submit(self, case: Case) -> None:
        self.inflight[self.pool.submit(run_case, case, self.timeout_s)] = case

    def restart(self, emit: _Emitter, lost: list[Case]) -> list[Case]:
        """Replaces the broken pool; rows of finished futures are emitted, the others lost."""
        for fut, case in list(self.inflight.items()):  # the pool is gone: so are these
            if fut.done() and fut.exception() is None:
                emit(fut.result())
            else:
                lost.append(case)
        self.inflight.clear()
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool = self._new()
        return lost


def _run_local(todo, emit: _Emitter, workers: int, timeout_s, max_attempts: int) -> str:
    """ProcessPoolExecutor; a broken pool is replaced and its cases re-run one at a time."""
    from concurrent.futures.process import BrokenProcessPool

    pool = _LocalPool(workers, timeout_s)
    window = 2 * workers  # cases handed to the pool at once; the rest wait here
    queue = collections.deque(todo)
    suspects: collections.deque = collections.deque()  # in flight when a worker died
    deaths: collections.Counter = collections.Counter()
    try:
        while queue or suspects or pool.inflight:
            if suspects:
                if not pool.inflight:
                    pool.submit(suspects.popleft())  # re-run alone
            else:
                while queue and len(pool.inflight) < window:
                    pool.submit(queue.popleft())
            done, _ = concurrent.futures.wait(
                pool.inflight, return_when=concurrent.futures.FIRST_COMPLETED
            )
            lost = []
            for fut in done:
                case = pool.inflight.pop(fut)
                try:
                    emit(fut.result())
                except BrokenProcessPool:
                    lost.append(case)
                except Exception as e:  # e.g. a row that failed to unpickle
                    emit(error_row(case, f"{type(e).__name__}: {e}"))
            if not lost:
                continue
            alone = not pool.inflight and len(lost) == 1
            for case in pool.restart(emit, lost):
                if alone:
                    deaths[case.case_id] += 1
                    if deaths[case.case_id] >= max_attempts:
                        n = deaths[case.case_id]
                        emit(
                            error_row(
                                case, f"worker process died {n} times running this case alone"
                            )
                        )
                        continue
                suspects.append(case)
                emit.resubmitted += 1
    finally:
        pool.pool.shutdown(wait=True, cancel_futures=True)
    return f"local:{workers}:{pool.ctx.get_start_method()}"


def _run_dask(todo, emit: _Emitter, client, scheduler, timeout_s, max_attempts: int) -> str:
    """dask.distributed: submit every case, collect with as_completed, resubmit lost ones."""
    from dask.distributed import Client

    own = client is None
    if own:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise OSError(f"cannot reach the Dask scheduler {scheduler!r}: {e}") from None
    try:
        _collect_dask(client, todo, emit, timeout_s, max_attempts)
        return f"dask:{client.scheduler.address}"
    finally:
        if own:
            client.close()


def _collect_dask(client, todo, emit: _Emitter, timeout_s, max_attempts: int) -> None:
    from dask.distributed import as_completed
    from distributed import KilledWorker

    futures: dict = {}
    attempts: collections.Counter = collections.Counter()

    def submit(case):
        attempts[case.case_id] += 1
        fut = client.submit(
            run_case,
            case,
            timeout_s,
            pure=False,
            key=f"sweep-case-{case.case_id}-{attempts[case.case_id]}-{os.getpid()}",
        )
        futures[fut] = case
        return fut

    pending = as_completed([submit(c) for c in todo])
    for fut in pending:
        case = futures.pop(fut)
        try:
            row = fut.result()
        except (KilledWorker, concurrent.futures.CancelledError) as e:
            if attempts[case.case_id] < max_attempts and client.status == "running":
                pending.add(submit(case))
                emit.resubmitted += 1
                continue
            row = error_row(
                case, f"{type(e).__name__} after {attempts[case.case_id]} attempts: {e}"
            )
        except Exception as e:
            row = error_row(case, f"{type(e).__name__}: {e}")
        fut.release()
        emit(row)
