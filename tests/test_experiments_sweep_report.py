"""The sweep report: per-family percentiles of every bounded metric and the distributions figure."""

import math

import numpy as np
import pytest

from drake_singular.experiments.sweep.report import (
    PERCENTILE_METRICS,
    ecdf,
    markdown_report,
    plot_metric_distributions,
    summarize,
)


def _row(controller, family, k, *, error=None):
    metrics = None
    if error is None:
        metrics = {
            "max_orthogonal_error_m": 1e-4 * (k + 1),  # 0.1, 0.2, ... mm
            "max_orientation_error_rad": 1e-3,
            "final_position_error_m": 0.0,
            "final_orientation_error_rad": 0.0,
            "max_joint_speed_rad_s": 0.5 + k,
            "max_torque_ratio": 0.5,
            "max_torque_step_ratio": None,  # non-finite in the run
        }
    return {
        "case_id": f"{controller}-{family}-{k}", "index": k, "spec": "t", "family": family,
        "singularity": "elbow", "singularity_type": 1, "controller": controller,
        "passed": error is None and k < 3, "failures": [], "metrics": metrics, "error": error,
        "criteria": {"max_orthogonal_error_m": 0.002, "max_joint_speed_rad_s": 3.0},
    }  # fmt: skip


@pytest.fixture
def rows():
    out = [_row("singularity", "elbow_exit", k) for k in range(5)]
    out += [_row("osc_pinv", "elbow_exit", k) for k in range(4)]
    out += [_row("osc_pinv", "elbow_exit", 9, error="RuntimeError: boom")]
    out += [_row("singularity", "wrist_turn", k) for k in range(2)]
    return out


def test_summary_by_family_has_every_bounded_metric(rows):
    s = summarize(rows, by="family")
    e = s[("singularity", "elbow_exit")]
    assert (e["n"], e["succeeded"], e["rate"]) == (5, 3, 0.6)
    p50, p95, pmax = e["max position error ⟂ singular directions"]
    assert p50 == pytest.approx(3e-4) and pmax == pytest.approx(5e-4)
    assert p95 == pytest.approx(4e-4 + 0.8 * 1e-4)  # linear interpolation at rank 3.8
    assert e["peak joint rate"] == pytest.approx([2.5, 4.3, 4.5])
    assert e["largest torque step"] == [math.inf] * 3  # null metrics count as unbounded
    pinv = s[("osc_pinv", "elbow_exit")]
    assert (pinv["n"], pinv["errors"]) == (5, 1)
    assert s[("singularity", "all")]["n"] == 7


def test_markdown_has_the_family_table(rows):
    text = markdown_report(rows)
    assert "## Per family" in text
    line = next(x for x in text.splitlines() if x.startswith("| elbow_exit | singularity |"))
    assert "60 % (3/5)" in line
    assert "0.3 / 0.48 / 0.5" in line  # orthogonal error p50/p95/max in mm
    assert len(line.split("|")) == 3 + 1 + len(PERCENTILE_METRICS) + 1


def test_ecdf_counts_unbounded_cases_in_the_denominator():
    x, y = ecdf([3.0, 1.0, math.inf, math.nan, 2.0])
    assert x.tolist() == [1.0, 2.0, 3.0]
    assert y.tolist() == pytest.approx([0.25, 0.5, 0.75])


def test_distributions_figure_is_written(rows, tmp_path):
    path = plot_metric_distributions(rows, tmp_path / "d.png")
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    import matplotlib.image

    img = matplotlib.image.imread(path)[..., :3]
    assert img.shape[1] > img.shape[0] > 300
    # The curves are drawn: pixels in our controller's colour (C0) and the baseline's (C1).
    for rgb in ((0x1F, 0x77, 0xB4), (0xFF, 0x7F, 0x0E)):
        close = np.abs(img - np.array(rgb) / 255.0).max(axis=-1) < 0.2  # antialiased
        assert close.sum() > 300, rgb
