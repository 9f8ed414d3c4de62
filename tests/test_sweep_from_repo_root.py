"""The sweep as a new user runs it: the installed ``drake-singular`` from the repository root.

Worker processes must import the same ``drake_singular`` as the command, not a source tree
that happens to be the working directory; a case that errors makes the exit status 1.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.slow


def _script() -> str:
    exe = Path(sys.executable).with_name("drake-singular")
    if not exe.exists():
        found = shutil.which("drake-singular")
        if not found:
            pytest.skip("the drake-singular console script is not installed")
        return found
    return str(exe)


def _sweep(cwd: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [_script(), "sweep", "puma_all", "--out", str(out), "--workers", "1", "--limit", "2",
           "--controllers", "singularity", "--quiet", *extra]  # fmt: skip
    return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=600)


def _rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in out.read_text().splitlines() if line.strip()]


def test_sweep_from_the_repository_root(tmp_path):
    out = tmp_path / "rows.jsonl"
    proc = _sweep(ROOT, out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    rows = _rows(out)
    assert len(rows) == 2
    assert [r["error"] for r in rows] == [None, None]
    for r in rows:  # the physics ran: a real closed loop with bounded joint speed
        assert r["metrics"]["sim_time_s"] > 0.1
        assert 0 < r["metrics"]["max_joint_speed_rad_s"] < 20.0


def test_a_shadowing_package_in_the_working_directory_is_not_imported(tmp_path):
    # A directory with another drake_singular, as a stale checkout would be: it imports
    # fine but has none of the modules, so a worker that took it fails every case.
    shadow = tmp_path / "checkout"
    (shadow / "drake_singular").mkdir(parents=True)
    (shadow / "drake_singular" / "__init__.py").write_text('"""Not the installed package."""\n')
    out = tmp_path / "rows.jsonl"
    proc = _sweep(shadow, out)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert [r["error"] for r in _rows(out)] == [None, None]


def test_errored_cases_make_the_exit_status_1(tmp_path):
    out = tmp_path / "rows.jsonl"
    proc = _sweep(ROOT, out, "--timeout", "0.001")
    assert proc.returncode == 1, proc.stdout + proc.stderr
    rows = _rows(out)
    assert len(rows) == 2 and all(r["error"] for r in rows)  # rows are written all the same
    assert "2 of 2 cases ended in an error" in proc.stderr
