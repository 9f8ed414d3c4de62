"""Sweeps: spec loading and expansion, the runners (local processes, Dask), faults, resume,
determinism across runners, and the report.

Simulated cases are 0.4 s long (each 1-2.5 s of wall time on a loaded 2-core machine).
The Dask tests start a real ``LocalCluster`` bound to 127.0.0.1.
"""

from __future__ import annotations

import json
import math
import os
import signal
import time

import numpy as np
import pytest

from drake_singular.cli import main
from drake_singular.experiments.sweep import (
    case_id_of,
    deterministic_part,
    expand_cases,
    load_sweep_spec,
    read_rows,
    run_sweep,
)
from drake_singular.experiments.sweep.report import (
    markdown_report,
    percentiles,
    success_by_distance,
)
from drake_singular.robots import get_robot
from drake_singular.scenarios.controllers import CONTROLLERS
from drake_singular.singularities import Puma560Singularities

BASELINES = ("osc_pinv", "osc_dls", "osc_adaptive_dls", "osc_truncated", "diffik")

# Short, feasible cases: leave the elbow and wrist locks by a little in 0.3 s.
TINY = """
name: tiny
seed: 11
controllers: [singularity]
families:
  - name: elbow
    singularity: elbow
    samples: 2
    start: {jitter_rad: 0.1, measure: [0.005, 0.02], exact: 1}
    motion: {distance: [-0.008, -0.004], angle_deg: [0.0, 20.0], move_fraction: 0.7}
    durations: [0.4]
  - name: wrist
    singularity: wrist
    samples: 2
    start: {jitter_rad: 0.1, measure: [0.02, 0.06], exact: 1}
    motion: {distance: [-0.02, 0.02], angle_deg: [60.0, 90.0], move_fraction: 0.4}
    durations: [0.4]
    base: {criteria: {max_orientation_error_rad: null}}
"""


def write_spec(tmp_path, text=TINY, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def tiny_cases(tmp_path_factory):
    return expand_cases(load_sweep_spec(write_spec(tmp_path_factory.mktemp("spec"))))


def rows_by_id(path):
    rows = read_rows(path)
    ids = [r["case_id"] for r in rows]
    assert len(ids) == len(set(ids)), "a case has more than one row"
    return {r["case_id"]: r for r in rows}


def assert_same_rows(a, b, tol=1e-12):
    """Rows equal but for wall-clock fields; floats to ``tol`` (relative and absolute)."""

    def same(x, y, where):
        if isinstance(x, float) or isinstance(y, float):
            assert math.isclose(x, y, rel_tol=tol, abs_tol=tol), f"{where}: {x} != {y}"
        elif isinstance(x, dict):
            assert x.keys() == y.keys(), where
            for k in x:
                same(x[k], y[k], f"{where}.{k}")
        elif isinstance(x, list):
            assert len(x) == len(y), where
            for i, (u, v) in enumerate(zip(x, y, strict=True)):
                same(u, v, f"{where}[{i}]")
        else:
            assert x == y, f"{where}: {x!r} != {y!r}"

    assert a.keys() == b.keys()
    for cid in a:
        same(deterministic_part(a[cid]), deterministic_part(b[cid]), cid)


# -- spec and expansion (no simulation) -----------------------------------------------------


def test_puma_all_covers_every_singularity_and_controller():
    spec = load_sweep_spec("puma_all")
    assert {f.singularity for f in spec.families} == {"elbow", "overhead", "wrist"}
    assert set(spec.controllers) == {"singularity", *BASELINES}
    assert set(spec.controllers) <= set(CONTROLLERS)  # the baselines are registered
    cases = expand_cases(spec)
    assert len({c.case_id for c in cases}) == len(cases)
    # Every controller meets every singularity, from exactly at it and from near it.
    seen = {(c.controller, c.params["singularity"], c.params["start_exact"]) for c in cases}
    for kind in spec.controllers:
        for name in ("elbow", "overhead", "wrist"):
            assert (kind, name, True) in seen and (kind, name, False) in seen
    # The gains, epsilon and posture grids are used.
    assert len({json.dumps(c.params["gains"]) for c in cases}) == 2
    assert len({json.dumps(c.params["epsilons"]) for c in cases}) == 2
    assert {c.params["posture"] for c in cases} == {"up", "down"}
    # "Minutes, not hours": at ≤ 8 s of wall time per simulated second on 2 workers.
    simulated = sum(c.scenario.duration for c in cases)
    assert simulated * 8.0 / 2 < 20 * 60


def test_expansion_is_deterministic_and_streams_are_independent(tmp_path):
    spec = load_sweep_spec(write_spec(tmp_path))
    a, b = expand_cases(spec), expand_cases(spec)
    assert [c.case_id for c in a] == [c.case_id for c in b]
    assert [c.scenario for c in a] == [c.scenario for c in b]
    # More samples in one family: its first samples and the other family are unchanged.
    more = load_sweep_spec(
        write_spec(tmp_path, TINY.replace("samples: 2", "samples: 3", 1), "more.yaml")
    )
    assert {c.case_id for c in a} < {c.case_id for c in expand_cases(more)}
    other_seed = load_sweep_spec(
        write_spec(tmp_path, TINY.replace("seed: 11", "seed: 12"), "seed.yaml")
    )
    assert not {c.case_id for c in a} & {c.case_id for c in expand_cases(other_seed)}
    # The id is a function of the controller and the scenario.
    assert a[0].case_id == case_id_of(a[0].controller, a[0].scenario)
    assert case_id_of("osc_dls", a[0].scenario) != a[0].case_id


def test_starts_and_motions_are_placed_relative_to_the_singularity(tmp_path):
    text = (
        TINY
        + """
  - name: overhead
    singularity: overhead
    samples: 3
    start: {jitter_rad: 0.2, measure: [0.01, 0.03], exact: 1}
    motion: {distance: [0.05, 0.08], angle_deg: [30.0, 60.0]}
    durations: [0.3, 0.5]
    postures: [up, down]
"""
    )
    cases = expand_cases(load_sweep_spec(write_spec(tmp_path, text)))
    plant = get_robot("puma560").make_plant()
    ctx = plant.CreateDefaultContext()
    model = Puma560Singularities(plant)
    for c in cases:
        p, name = c.params, c.params["singularity"]
        q = model.snap_to(c.scenario.q0, c.scenario.snap_to)
        np.testing.assert_allclose(q, p["q_start"], atol=1e-12)
        s = model.factors(q).measure_of(name)
        if p["start_exact"]:
            assert c.scenario.snap_to == [name] and abs(s) < 1e-12
        else:
            lo, hi = {"elbow": (0.005, 0.02), "wrist": (0.02, 0.06), "overhead": (0.01, 0.03)}[name]
            assert c.scenario.snap_to == [] and lo <= abs(s) <= hi
            assert s == pytest.approx(p["start_measure"], abs=1e-12)
            if name == "elbow":  # Type 1: on the side of the posture (up: s_e < 0)
                assert np.sign(s) == (-1.0 if p["posture"] == "up" else 1.0)
        plant.SetPositions(ctx, q)
        sing = {x.name: x for x in model.analyze(plant, ctx, np.zeros(6))}[name]
        (w,) = c.scenario.waypoints
        move_fraction = {"elbow": 0.7, "wrist": 0.4, "overhead": 0.75}[name]
        assert w.time == pytest.approx(move_fraction * c.scenario.duration)
        if name == "wrist":  # a turn of `distance` rad about an axis at θ to the lost one
            axis, angle = np.array(w.axis), w.angle
            assert np.allclose(w.offset, 0.0)
        else:  # a translation of `distance` m at θ to the singular direction
            axis, angle = np.array(w.offset) / p["motion_distance"], p["motion_distance"]
        assert np.linalg.norm(axis) == pytest.approx(1.0)
        assert angle == p["motion_distance"]
        assert math.degrees(math.acos(np.clip(axis @ sing.axis, -1, 1))) == pytest.approx(
            p["motion_angle_deg"], abs=1e-6
        )
        if name == "overhead":
            assert 30.0 <= p["motion_angle_deg"] <= 60.0 and 0.05 <= angle <= 0.08
    # 3 samples × 2 postures × 2 durations for the overhead family.
    assert sum(c.params["family"] == "overhead" for c in cases) == 12


_START = "    start: {jitter_rad: 0.1, measure: [0.005, 0.02], exact: 1}\n"


@pytest.mark.parametrize(
    "old, new, key",
    [
        # An unknown key, named with its path.
        ("    samples: 2\n", "    samples: 2\n    bogus: 1\n", "families[0].bogus"),
        (
            "    base: {criteria: {max_orientation_error_rad: null}}\n",
            "    base: {criteria: {max_orientation_error_rad: null, nonsense: 1}}\n",
            "families[1].base.criteria.nonsense",
        ),
        ("controllers: [singularity]\n", "controllers: [no_such_controller]\n", "controllers[0]"),
        ("    durations: [0.4]\n", "    durations: [-0.4]\n", "families[0].durations[0]"),
        (_START, _START.replace("[0.005, 0.02]", "[0.02, 0.005]"), "families[0].start.measure"),
        (_START, _START.replace("exact: 1", "exact: 3"), "families[0].start.exact"),
        ("    singularity: wrist\n", "    singularity: shoulder\n", "families[1].singularity"),
        (
            "    samples: 2\n",
            "    samples: 2\n    gains: [{kp_nonsense: 1.0}]\n",
            "families[0].gains[0].kp_nonsense",
        ),
        (
            "    samples: 2\n",
            "    samples: 2\n    epsilons: [{}, {shoulder: 0.1}]\n",
            "families[0].epsilons[1].shoulder",
        ),
        (
            "    samples: 2\n",
            "    samples: 2\n    base: {q0: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]}\n",
            "families[0].base.q0",
        ),
        (
            "angle_deg: [0.0, 20.0], move_fraction: 0.7}",
            "angle_deg: [0.0, 200.0]}",
            "families[0].motion.angle_deg",
        ),
        ("    samples: 2\n", "    samples: 2\n    samples: 3\n", "samples' appears twice"),
    ],
)
def test_bad_specs_name_the_key_and_the_file(tmp_path, old, new, key):
    assert old in TINY
    path = write_spec(tmp_path, TINY.replace(old, new, 1))
    with pytest.raises(ValueError) as info:
        load_sweep_spec(path)
    assert str(path) in str(info.value) and f"'{key}" in str(info.value)


def test_cli_usage_errors(tmp_path, capsys):
    assert main(["sweep", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["sweep", "no_such_sweep", "--out", str(tmp_path / "o")]) == 2
    assert "puma_all" in capsys.readouterr().err  # lists the built-in ones
    assert main(["sweep", "puma_all"]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["sweep", "puma_all", "--dry-run", "--limit", "7"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 7 and lines[0].split()[0] == "0"


def test_torn_last_row_is_dropped_on_resume(tmp_path, tiny_cases):
    out = tmp_path / "rows.jsonl"
    row = {"case_id": tiny_cases[0].case_id, "error": None, "passed": True}
    out.write_text(json.dumps(row) + "\n" + '{"case_id": "abc", "err')
    assert [r["case_id"] for r in read_rows(out)] == [tiny_cases[0].case_id]
    # Nothing to run (limit to the finished case): the writer still cuts the torn row.
    s = run_sweep(tiny_cases[:1], out, workers=0, quiet=True)
    assert (s.ran, s.skipped) == (0, 1)
    assert out.read_text() == json.dumps(row) + "\n"


# -- running ------------------------------------------------------------------------------


def test_local_sweep_writes_one_row_per_case_and_resumes(tmp_path):
    spec, out = write_spec(tmp_path), tmp_path / "rows.jsonl"
    argv = ["sweep", str(spec), "--out", str(out), "--workers", "2", "--quiet"]
    assert main(argv + ["--limit", "3"]) == 0
    first = rows_by_id(out)
    assert len(first) == 3
    first_lines = out.read_text().splitlines()
    assert main(argv) == 0  # resume: only the 4th case runs
    rows = rows_by_id(out)
    assert len(rows) == 4
    assert out.read_text().splitlines()[:3] == first_lines  # kept, not re-run
    for r in rows.values():
        assert r["error"] is None and r["metrics"]["sim_time_s"] == pytest.approx(0.4, abs=2e-3)
        m = r["metrics"]
        # Short exits from a lock (≤ 8 mm, ≤ 0.02 rad): the wrist centre tracked to ≤ 2 mm
        # throughout, the joints slower than 3 rad/s; the elbow exits meet every criterion.
        assert m["max_orthogonal_error_m"] < 2e-3
        assert m["max_joint_speed_rad_s"] < 3.0
        assert r["passed"] == (not r["failures"])
        assert r["passed"] or r["singularity"] != "elbow"
        assert r["singularity"] in m["singularities_entered"] or not r["start_exact"]
    assert {r["index"] for r in rows.values()} == {0, 1, 2, 3}


def test_errors_and_timeouts_become_rows(tmp_path, tiny_cases):
    import dataclasses

    good = tiny_cases[0]
    broken = dataclasses.replace(
        good, index=1, case_id="broken0000000000", controller="no_such_controller"
    )
    # Long by construction: 3600 s simulated at 1 kHz is minutes of wall time even at
    # 50× real time (the compiled tick runs the loop at a few × real time), so the 10 s
    # timeout must cut it off.
    long = dataclasses.replace(
        good,
        index=2,
        case_id="long000000000000",
        scenario=dataclasses.replace(good.scenario, duration=3600.0),
    )
    out = tmp_path / "rows.jsonl"
    # The workers load the compiled tick from numba's disk cache; fill it first (a cold
    # cache would spend the JIT's compile inside the good case's 10 s).
    from drake_singular.laws.compiled import warm_up

    warm_up()
    t0 = time.perf_counter()
    s = run_sweep([good, broken, long], out, workers=2, timeout_s=10.0, quiet=True)
    assert time.perf_counter() - t0 < 40.0  # the 3600 s case was cut off
    rows = rows_by_id(out)
    assert len(rows) == 3 and (s.ran, s.errors) == (3, 2)
    assert rows[good.case_id]["error"] is None
    assert "unknown controller 'no_such_controller'" in rows["broken0000000000"]["error"]
    assert rows["broken0000000000"]["metrics"] is None
    assert rows["long000000000000"]["error"].startswith("timeout: 10 s")
    assert not rows["long000000000000"]["passed"]


def test_local_worker_killed_mid_sweep_loses_no_case(tmp_path, tiny_cases):
    out, killed = tmp_path / "rows.jsonl", []

    def kill_a_worker(row):
        if not killed:  # the worker that sent the first row is busy with the next case
            killed.append(int(row["worker"].rsplit(":", 1)[1]))
            os.kill(killed[0], signal.SIGKILL)

    s = run_sweep(tiny_cases, out, workers=2, quiet=True, on_row=kill_a_worker)
    rows = rows_by_id(out)
    assert killed and len(rows) == len(tiny_cases) == s.ran
    assert all(r["error"] is None for r in rows.values())
    assert s.resubmitted >= 1  # the cases in flight on the broken pool were re-run


# -- Dask ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dask_cluster():
    distributed = pytest.importorskip("dask.distributed")
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    )
    client = distributed.Client(cluster)
    yield cluster, client
    client.close()
    cluster.close()


def _kill_busy_worker(client, killed):
    """Kills (SIGKILL) a Dask worker process that is running a task right now."""
    pids = client.run(os.getpid)
    for _ in range(100):
        busy = [addr for addr, tasks in client.processing().items() if tasks]
        if busy:
            killed.append(pids[busy[0]])
            os.kill(pids[busy[0]], signal.SIGKILL)
            return
        time.sleep(0.05)


@pytest.mark.slow
def test_same_rows_with_one_worker_two_workers_and_dask(tmp_path, tiny_cases, dask_cluster):
    cluster, client = dask_cluster
    # Loopback only: the scheduler (in this process), its HTTP routes and the workers.
    psutil = pytest.importorskip("psutil")
    assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
    for pid in [os.getpid(), *client.run(os.getpid).values()]:
        listening = [
            c.laddr.ip
            for c in psutil.Process(pid).net_connections("inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening and set(listening) == {"127.0.0.1"}, (pid, listening)
    run_sweep(tiny_cases, tmp_path / "one.jsonl", workers=1, quiet=True)
    run_sweep(tiny_cases, tmp_path / "two.jsonl", workers=2, quiet=True)
    # Through the CLI with --scheduler, as a user would.
    assert (
        main(
            [
                "sweep",
                str(write_spec(tmp_path)),
                "--out",
                str(tmp_path / "dask.jsonl"),
                "--scheduler",
                cluster.scheduler_address,
                "--quiet",
            ]
        )
        == 0
    )
    one, two, dask = (rows_by_id(tmp_path / f"{n}.jsonl") for n in ("one", "two", "dask"))
    assert len(one) == len(tiny_cases)
    assert_same_rows(one, two)
    assert_same_rows(one, dask)
    assert len({r["worker"] for r in dask.values()}) >= 1


@pytest.mark.slow
def test_dask_worker_killed_mid_sweep_loses_no_case(tmp_path, tiny_cases, dask_cluster):
    _, client = dask_cluster
    out, killed = tmp_path / "rows.jsonl", []

    def on_row(row):
        if not killed:
            _kill_busy_worker(client, killed)

    s = run_sweep(tiny_cases, out, client=client, quiet=True, on_row=on_row)
    rows = rows_by_id(out)
    assert killed, "no busy worker found to kill"
    assert len(rows) == len(tiny_cases) == s.ran
    assert all(r["error"] is None for r in rows.values())
    assert s.resubmitted == 0  # Dask itself re-ran the lost task
    client.wait_for_workers(2, timeout=60)  # the nanny restarted the killed worker


@pytest.mark.slow
def test_killed_worker_error_is_resubmitted(tmp_path, tiny_cases, dask_cluster):
    """With allowed-failures 0 a death fails the task with KilledWorker: it is resubmitted."""
    _, client = dask_cluster

    def set_allowed_failures(n, dask_scheduler=None):
        old, dask_scheduler.allowed_failures = dask_scheduler.allowed_failures, n
        return old

    old = client.run_on_scheduler(set_allowed_failures, 0)
    try:
        out, killed = tmp_path / "rows.jsonl", []

        def on_row(row):
            if not killed:
                _kill_busy_worker(client, killed)

        s = run_sweep(tiny_cases, out, client=client, quiet=True, on_row=on_row)
    finally:
        client.run_on_scheduler(set_allowed_failures, old)
    rows = rows_by_id(out)
    assert killed and len(rows) == len(tiny_cases) == s.ran
    assert all(r["error"] is None for r in rows.values())
    assert s.resubmitted >= 1  # after KilledWorker, by run_sweep
    client.wait_for_workers(2, timeout=60)


# -- report -------------------------------------------------------------------------------


def _row(controller, singularity, passed, err_mm, rate, distance, exact=False, error=None):
    return {
        "case_id": f"{controller}-{singularity}-{err_mm}-{distance}",
        "controller": controller,
        "singularity": singularity,
        "singularity_type": 1 if singularity == "elbow" else 2,
        "spec": "synthetic",
        "family": singularity,
        "start_exact": exact,
        "start_distance": distance,
        "passed": passed and error is None,
        "error": error,
        "failures": [] if passed or error else ["max_joint_speed_rad_s = 9 > 3"],
        "metrics": None
        if error
        else {
            "max_orthogonal_error_m": err_mm * 1e-3,
            "max_orientation_error_rad": 0.001,
            "max_joint_speed_rad_s": rate,
        },
    }


DISTANCES = [0, 0, 0.01, 0.01, 0.02, 0.02, 0.03, 0.03, 0.04, 0.04]


def test_report_numbers_and_plot(tmp_path):
    rows = [
        _row("singularity", "elbow", True, e, 2.0 * e, d, exact=(d == 0))
        for e, d in zip(range(1, 11), DISTANCES, strict=True)
    ]
    rows += [_row("osc_pinv", "elbow", d < 0.02, 5.0, 9.0, d, exact=(d == 0)) for d in DISTANCES]
    rows += [_row("osc_pinv", "wrist", False, 0, 0, 0.1, error="RuntimeError: boom")]
    assert percentiles(range(1, 11)) == pytest.approx([5.5, 9.55, 10.0])
    text = markdown_report(rows)
    assert "| singularity | 100 % (10/10) | – | 100 % (10/10) |" in text
    assert "| osc_pinv | 40 % (4/10) | 0 % (0/1) | 36 % (4/11) |" in text
    assert "5.5 / 9.55 / 10" in text  # position error percentiles of ours (mm)
    assert "11 / 19.1 / 20" in text  # its peak joint rates (rad/s)
    assert "RuntimeError: boom" in text and "max_joint_speed_rad_s: 6" in text
    # Exact starts first (at 0), then 4 equal-count bins of the other starts' distances.
    by_d = success_by_distance(rows, "elbow")["osc_pinv"]
    want = [(0.0, 1.0, 2), (0.01, 1.0, 2), (0.02, 0.0, 2), (0.03, 0.0, 2), (0.04, 0.0, 2)]
    assert len(by_d) == len(want)
    for got, (d, rate, n) in zip(by_d, want, strict=True):
        assert got[0] == pytest.approx(d) and got[1:] == (rate, n)
    out = tmp_path / "rows.jsonl"
    out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    md, png = tmp_path / "r.md", tmp_path / "r.png"
    assert main(["sweep-report", str(out), "--markdown", str(md), "--plot", str(png)]) == 0
    assert md.read_text() == markdown_report(rows, source=str(out))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_report_spec_option_drops_rows_of_other_cases(tmp_path, tiny_cases, capsys):
    current = dict(
        _row("singularity", "elbow", True, 1.0, 1.0, 0.0, exact=True), case_id=tiny_cases[0].case_id
    )
    stale = _row("singularity", "elbow", False, 9.0, 9.0, 0.01)
    out = tmp_path / "rows.jsonl"
    out.write_text(json.dumps(current) + "\n" + json.dumps(stale) + "\n")
    assert main(["sweep-report", str(out), "--spec", str(write_spec(tmp_path))]) == 0
    text = capsys.readouterr().out
    assert "1 cases" in text and "| singularity | 100 % (1/1) | 100 % (1/1) |" in text
