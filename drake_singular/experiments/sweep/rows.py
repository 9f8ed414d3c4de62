"""One case → one row: running a case in a worker, error rows, and the JSON Lines file.

A row is strict JSON (:func:`drake_singular._json.jsonable`: non-finite numbers are
``null``); the output file has one row per line, appended and flushed as each case
finishes, so a crashed sweep can be resumed from it.
"""

from __future__ import annotations

import dataclasses
import faulthandler
import json
import logging
import os
import socket
import time
import traceback
from collections.abc import Iterable
from pathlib import Path

from drake_singular._json import jsonable
from drake_singular.errors import DrakeSingularError
from drake_singular.experiments.sweep.sampling import Case

#: Row fields that differ between runs of the same case (wall-clock times, where it ran);
#: everything else in a row is a function of the case.
NONDETERMINISTIC_FIELDS = ("wall_time_s", "cpu_time_s", "worker")
NONDETERMINISTIC_METRICS = ("wall_time_s", "realtime_factor")


class CaseTimeout(Exception):
    """A case ran past its wall-clock limit."""


def run_case(case: Case, timeout_s: float | None = None, *, hard_kill: bool = True) -> dict:
    """Runs one case; returns its row (a JSON-able dict). Never raises for a bad case.

    The row: the case's ``params`` (``case_id``, ``index``, family, singularity, start,
    motion, grid values, controller), ``criteria`` (the scenario's acceptance bounds,
    SI units, null where a criterion is off), then ``passed`` (every acceptance criterion met
    and no error), ``failures`` (the criteria missed), ``metrics`` (the
    ``run_scenario`` metrics, non-finite numbers as null; null if the case failed to
    run), ``error`` (the exception text, or null), ``drake_warnings`` (how many warnings
    Drake logged, e.g. DiffIK "stuck"; the first 5 in ``drake_warning_messages``),
    ``wall_time_s`` (build + simulate + metrics), ``cpu_time_s`` (the worker process's CPU
    time meanwhile: far below the wall time when other processes hold the cores) and
    ``worker`` (host:pid).

    ``timeout_s`` is checked between the simulator's 50 ms chunks. If ``hard_kill``
    (in worker processes), a watchdog also ends the *process* (``faulthandler``, which
    works even inside a Drake call holding the GIL) at 2·timeout + 30 s; the driver
    then sees a dead worker and re-runs or reports the case.
    """
    t0, cpu0 = time.perf_counter(), time.process_time()
    row = {"case_id": case.case_id, "index": case.index, **case.params, **_criteria(case)}
    watchdog = hard_kill and timeout_s is not None
    if watchdog:
        faulthandler.dump_traceback_later(2 * timeout_s + 30.0, exit=True)
    # Drake's warnings (e.g. DiffIK "stuck") go into the row, not over the progress bar.
    drake_log, capture = logging.getLogger("drake"), _WarningCapture()
    propagate = drake_log.propagate
    drake_log.addHandler(capture)
    drake_log.propagate = False
    try:
        metrics, passed, failures, error = _simulate(case, timeout_s, t0)
    finally:
        if watchdog:
            faulthandler.cancel_dump_traceback_later()
        drake_log.removeHandler(capture)
        drake_log.propagate = propagate
    row.update(
        passed=passed and error is None,
        failures=failures,
        metrics=metrics,
        error=error,
        drake_warnings=capture.count,
        drake_warning_messages=capture.messages,
        wall_time_s=time.perf_counter() - t0,
        cpu_time_s=time.process_time() - cpu0,
        worker=f"{socket.gethostname()}:{os.getpid()}",
    )
    return jsonable(row)


def _criteria(case: Case) -> dict:
    return {"criteria": dataclasses.asdict(case.scenario.criteria)}


def _simulate(case: Case, timeout_s: float | None, t0: float):
    """(metrics, passed, failures, error) of one run; exceptions become ``error``."""
    deadline = None if timeout_s is None else t0 + timeout_s

    def progress(t, duration):
        if deadline is not None and time.perf_counter() > deadline:
            raise CaseTimeout(
                f"timeout: {timeout_s:g} s wall time exceeded at "
                f"t = {t:.3f} of {duration:g} s simulated"
            )

    try:
        from drake_singular.scenarios.run import run_scenario

        result = run_scenario(case.scenario, controller=case.controller, progress=progress)
    except CaseTimeout as e:
        return None, False, [], str(e)
    except (Exception, SystemExit) as e:  # Drake can raise SystemExit from deep inside
        tb = traceback.extract_tb(e.__traceback__)[-3:]
        where = "; ".join(f"{Path(fr.filename).name}:{fr.lineno} in {fr.name}" for fr in tb)
        return None, False, [], f"{type(e).__name__}: {e} [{where}]"
    metrics = {k: v for k, v in result.metrics.items() if k not in ("passed", "failures")}
    return metrics, bool(result.passed), list(result.failures), None


class _WarningCapture(logging.Handler):
    """Counts the warnings of a logger and keeps the first few messages."""

    def __init__(self, keep: int = 5):
        super().__init__(logging.WARNING)
        self.count, self.messages, self._keep = 0, [], keep

    def emit(self, record):
        self.count += 1
        if len(self.messages) < self._keep:
            self.messages.append(record.getMessage())


def error_row(case: Case, error: str) -> dict:
    """The row of a case that never returned one (its worker died, the task was lost)."""
    return jsonable(
        {
            "case_id": case.case_id,
            "index": case.index,
            **case.params,
            **_criteria(case),
            "passed": False,
            "failures": [],
            "metrics": None,
            "error": error,
            "drake_warnings": 0,
            "drake_warning_messages": [],
            "wall_time_s": None,
            "cpu_time_s": None,
            "worker": None,
        }
    )


def deterministic_part(row: dict) -> dict:
    """A row without its wall-clock and placement fields (for comparing runs)."""
    out = {k: v for k, v in row.items() if k not in NONDETERMINISTIC_FIELDS}
    if out.get("metrics"):
        out["metrics"] = {
            k: v for k, v in out["metrics"].items() if k not in NONDETERMINISTIC_METRICS
        }
    return out


def read_rows(path: str | Path) -> list[dict]:
    """The rows of a JSON Lines file (a torn last line, from a crash, is skipped).

    Raises:
        DrakeSingularError: a line before the last is not JSON (the message names it).
    """
    path = Path(path)
    if not path.exists():
        return []
    rows = []
    with path.open() as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                if not line.endswith("\n"):
                    break  # torn last line
                raise DrakeSingularError(f"{path}:{n}: not a JSON row") from None
    return rows


class RowWriter:
    """Appends rows to a JSON Lines file, one line and one flush per row.

    Rows whose ``case_id`` is in ``drop_ids`` are removed from the file first; a torn
    last line (from a crash) is cut off. A row whose case id was already written (see
    :attr:`ids`) is not written again.
    """

    def __init__(self, path: str | Path, *, drop_ids: Iterable[str] = ()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if drop_ids and self.path.exists():
            keep = [r for r in read_rows(self.path) if r.get("case_id") not in drop_ids]
            tmp = self.path.with_name(self.path.name + ".tmp")
            tmp.write_text("".join(json.dumps(r) + "\n" for r in keep))
            os.replace(tmp, self.path)
        elif self.path.exists():
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):  # a torn last row: cut it off
                with self.path.open("r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
        self._file = self.path.open("a")
        self.ids: set[str] = set()

    def write(self, row: dict) -> bool:
        """Appends ``row`` (strict JSON); False if its case was already written."""
        if row["case_id"] in self.ids:
            return False
        self._file.write(json.dumps(row, allow_nan=False) + "\n")
        self._file.flush()
        self.ids.add(row["case_id"])
        return True

    def close(self) -> None:
        self._file.close()
