"""Reports of sweep rows: ``drake-singular sweep-report rows.jsonl --markdown r.md --plot r.png``.

From the JSON Lines rows of :func:`~drake_singular.experiments.sweep.execution.run_sweep`:

- success rate per controller × singularity (a case succeeds when it ran without error
  and met every acceptance criterion of its scenario);
- percentiles (50 / 95 / max) of every metric an acceptance criterion bounds (the
  position error orthogonal to the active singular directions in mm, the orientation
  error in mrad, the final errors, the peak joint rate in rad/s, the peak torque and the
  largest torque step in % of the limit), over the cases that ran (an error row has no
  metrics), per controller × singularity and per controller × family;
- the criteria most often missed, and the errors;
- figures (matplotlib, Agg canvas): success rate against the start's distance
  |sᵢ(q0)| to the family's singularity, one panel per singularity, one line per
  controller (the cases started exactly at it are the points at 0); and the
  distribution (empirical CDF) of each bounded metric, one panel per metric, one line
  per controller, with the criterion's bound where the spec has one.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

#: Report column → (row metric key, scale to the shown unit, unit).
PERCENTILE_METRICS = {
    "max position error ⟂ singular directions": ("max_orthogonal_error_m", 1e3, "mm"),
    "max orientation error": ("max_orientation_error_rad", 1e3, "mrad"),
    "final position error": ("final_position_error_m", 1e3, "mm"),
    "final orientation error": ("final_orientation_error_rad", 1e3, "mrad"),
    "peak joint rate": ("max_joint_speed_rad_s", 1.0, "rad/s"),
    "peak torque": ("max_torque_ratio", 100.0, "% of limit"),
    "largest torque step": ("max_torque_step_ratio", 100.0, "% of limit per tick"),
}
SINGULARITY_ORDER = ("elbow", "overhead", "wrist")
MEASURE_UNITS = {"elbow": " (m)", "overhead": " (m)", "wrist": " = |sin q5|"}


def _controllers(rows):
    # The paper's controller first, the baselines in the spec's order (rows are written
    # in the order cases finish, so order them by case index first).
    ordered = sorted(rows, key=lambda r: (str(r.get("spec")), r.get("index", 0)))
    seen = list(dict.fromkeys(r["controller"] for r in ordered))
    return sorted(seen, key=lambda c: (c != "singularity", seen.index(c)))


def _singularities(rows):
    present = {r["singularity"] for r in rows}
    return [s for s in SINGULARITY_ORDER if s in present] + sorted(present - set(SINGULARITY_ORDER))


def _succeeded(row) -> bool:
    return bool(row.get("passed")) and not row.get("error")


def _metric(row, key) -> float:
    m = row.get("metrics")
    if not m:
        return math.nan  # an error row: no metrics
    v = m.get(key)
    return math.inf if v is None else float(v)  # None: non-finite in the run


def percentiles(values: Iterable[float], qs: Sequence[float] = (50, 95, 100)) -> list[float]:
    """Percentiles (linear interpolation) of the finite-or-inf values; nan if none."""
    v = np.sort(np.asarray([x for x in values if not math.isnan(x)], float))
    if v.size == 0:
        return [math.nan] * len(qs)
    out = []
    for q in qs:
        pos = (v.size - 1) * q / 100.0
        lo, hi = int(math.floor(pos)), int(math.ceil(pos))
        if math.isinf(v[hi]):
            out.append(v[hi] if pos == hi or math.isinf(v[lo]) else math.inf)
        else:
            out.append(float(v[lo] + (v[hi] - v[lo]) * (pos - lo)))
    return out


def summarize(rows: list[dict], *, by: str = "singularity") -> dict:
    """Per (controller, ``row[by]`` or ``"all"``): n, succeeded, errors, rate and, for each
    of :data:`PERCENTILE_METRICS`, [p50, p95, max] in SI units. ``by`` is a row field:
    ``"singularity"`` or ``"family"``."""
    groups = collections.defaultdict(list)
    for r in rows:
        groups[(r["controller"], r[by])].append(r)
        groups[(r["controller"], "all")].append(r)
    out = {}
    for key, rs in groups.items():
        ok = sum(_succeeded(r) for r in rs)
        entry = {
            "n": len(rs),
            "succeeded": ok,
            "errors": sum(bool(r.get("error")) for r in rs),
            "rate": ok / len(rs),
        }
        for name, (metric, _, _) in PERCENTILE_METRICS.items():
            entry[name] = percentiles([_metric(r, metric) for r in rs])
        out[key] = entry
    return out


def _fmt(x, digits=3) -> str:
    if math.isnan(x):
        return "–"
    if math.isinf(x):
        return "∞"
    return f"{x:.{digits}g}"


def _label(singularity: str, type_: object) -> str:
    """``elbow (Type 1)``; just the name for a joint-line family (its type is the model's)."""
    return f"{singularity} (Type {type_})" if type_ else singularity


def markdown_report(rows: list[dict], *, source: str = "") -> str:
    """The report as Markdown text: success rates, percentile tables, missed criteria
    and the errors (the first 20), per controller × singularity."""
    if not rows:
        return "# Sweep report\n\nNo rows.\n"
    summary = summarize(rows)
    ctrls, sings = _controllers(rows), _singularities(rows)
    types = {r["singularity"]: r.get("singularity_type") for r in rows}
    specs = sorted({str(r.get("spec")) for r in rows})
    head = [_label(s, types[s]) for s in sings] + ["all"]
    lines = [
        f"# Sweep report: {', '.join(specs)}",
        "",
        f"{len(rows)} cases{f' from `{source}`' if source else ''}: "
        f"{sum(_succeeded(r) for r in rows)} met every acceptance criterion, "
        f"{sum(bool(r.get('error')) for r in rows)} ended in an error.",
    ]

    def rate(e):
        return f"{100 * e['rate']:.0f} % ({e['succeeded']}/{e['n']})"

    title = "Success rate (every acceptance criterion met)"
    lines += _table(title, head, ctrls, sings, summary, rate)
    for name, (_, scale, unit) in PERCENTILE_METRICS.items():

        def cell(e, name=name, scale=scale):
            return " / ".join(_fmt(x * scale) for x in e[name])

        title = f"{name.capitalize()} ({unit}): p50 / p95 / max"
        lines += _table(title, head, ctrls, sings, summary, cell)
    lines += _family_table(rows, ctrls) + _missed_criteria(rows, ctrls) + _errors(rows)
    lines.append("")
    return "\n".join(lines)


def _families(rows) -> list[str]:
    ordered = sorted(rows, key=lambda r: (str(r.get("spec")), r.get("index", 0)))
    return list(dict.fromkeys(r["family"] for r in ordered))


def _family_table(rows, ctrls) -> list[str]:
    """One row per family × controller: cases, success rate, p50 / p95 / max of each metric."""
    summary = summarize(rows, by="family")
    cols = [f"{name} ({unit})" for name, (_, _, unit) in PERCENTILE_METRICS.items()]
    lines = ["", "## Per family: success rate and p50 / p95 / max of each metric", ""]
    lines.append("| family | controller | success | " + " | ".join(cols) + " |")
    lines.append("|---|---|---:|" + "---:|" * len(cols))
    for fam in _families(rows):
        for c in ctrls:
            e = summary.get((c, fam))
            if e is None:
                continue
            cells = [
                " / ".join(_fmt(x * scale) for x in e[name])
                for name, (_, scale, _) in PERCENTILE_METRICS.items()
            ]
            success = f"{100 * e['rate']:.0f} % ({e['succeeded']}/{e['n']})"
            lines.append(f"| {fam} | {c} | {success} | " + " | ".join(cells) + " |")
    return lines


def _table(title, head, ctrls, sings, summary, cell) -> list[str]:
    """A section: controller rows × singularity columns, ``cell(entry)`` or – if none."""
    lines = ["", f"## {title}", "", "| controller | " + " | ".join(head) + " |"]
    lines.append("|---|" + "---:|" * len(head))
    for c in ctrls:
        cells = []
        for s in sings + ["all"]:
            e = summary.get((c, s))
            cells.append("–" if e is None else cell(e))
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    return lines


def _missed_criteria(rows, ctrls) -> list[str]:
    lines = ["", "## Criteria missed most often", "", "| controller | criterion: cases |"]
    lines.append("|---|---|")
    for c in ctrls:
        counts: collections.Counter = collections.Counter()
        for r in rows:
            if r["controller"] == c:
                counts.update({f.split(" ")[0] for f in r.get("failures") or []})
        text = ", ".join(f"{k}: {n}" for k, n in counts.most_common(4)) or "none"
        lines.append(f"| {c} | {text} |")
    return lines


def _errors(rows) -> list[str]:
    errors = [r for r in rows if r.get("error")]
    if not errors:
        return []
    lines = ["", f"## Errors ({len(errors)})", ""]
    for r in sorted(errors, key=lambda r: r.get("index", 0))[:20]:
        lines.append(
            f"- `{r['case_id']}` {r.get('family')} / {r['controller']}: {str(r['error'])[:300]}"
        )
    if len(errors) > 20:
        lines.append(f"- … and {len(errors) - 20} more")
    return lines


def success_by_distance(rows: list[dict], singularity: str, *, bins: int = 4) -> dict:
    """controller → (distance of each bin, success rate, cases) for one singularity.

    The cases started exactly at the singularity make the first bin (distance 0); the
    others are split into ``bins`` bins of equal count over |sᵢ(q0)|, shared by every
    controller.
    """
    # (rows written before joint-line rows carried a start distance have none: skipped)
    rs = [r for r in rows if r["singularity"] == singularity and "start_distance" in r]
    moved = np.sort([r["start_distance"] for r in rs if not r.get("start_exact")])
    edges = np.unique(np.quantile(moved, np.linspace(0, 1, bins + 1))) if moved.size else []
    out = {}
    for c in _controllers(rs):
        mine = [r for r in rs if r["controller"] == c]
        groups = [[r for r in mine if r.get("start_exact")]]
        for i in range(len(edges) - 1):
            lo, hi = edges[i], edges[i + 1]
            groups.append(
                [
                    r
                    for r in mine
                    if not r.get("start_exact")
                    and (
                        lo <= r["start_distance"] < hi
                        or (i == len(edges) - 2 and r["start_distance"] == hi)
                    )
                ]
            )
        if len(edges) == 1:
            groups.append([r for r in mine if not r.get("start_exact")])
        pts = [
            (
                float(np.mean([r["start_distance"] for r in g])),
                sum(_succeeded(r) for r in g) / len(g),
                len(g),
            )
            for g in groups
            if g
        ]
        out[c] = pts
    return out


def plot_success_vs_distance(rows: list[dict], path: str | Path) -> Path:
    """Writes the success-rate-against-start-distance figure (PNG) to ``path``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D

    sings = _singularities(rows)
    types = {r["singularity"]: r.get("singularity_type") for r in rows}
    fig = Figure(figsize=(4.2 * max(1, len(sings)), 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, max(1, len(sings)), squeeze=False)[0]
    # One colour and marker per controller in every panel; the legend has them all.
    markers, colours = "osD^v<>ph*", [f"C{i}" for i in range(10)]
    style = {c: (markers[i % 10], colours[i % 10]) for i, c in enumerate(_controllers(rows))}
    for ax, s in zip(axes, sings, strict=False):  # no rows: one empty panel
        for c, pts in success_by_distance(rows, s).items():
            if pts:
                x, y, _ = zip(*pts, strict=True)
                marker, colour = style[c]
                ax.plot(x, np.asarray(y) * 100, marker=marker, color=colour, label=c)
        ax.set_title(_label(s, types[s]))
        if any(r.get("motion_kind") == "joint_line" for r in rows if r["singularity"] == s):
            ax.set_xlabel("start distance along the joint line from the singular q (rad)")
        else:
            ax.set_xlabel(f"start distance |s_{s}(q0)|{MEASURE_UNITS.get(s, '')}")
        ax.set_ylim(-5, 105)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("success rate (%)")
    handles = [Line2D([], [], marker=m, color=col, label=c) for c, (m, col) in style.items()]
    axes[-1].legend(handles=handles, fontsize="small", loc="best")
    fig.suptitle("Sweep: all acceptance criteria met vs. start distance to the singularity")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


#: Metric → the row's criteria key bounding it (``criteria`` of the case's scenario).
CRITERIA_KEYS = {
    "max_orthogonal_error_m": "max_orthogonal_error_m",
    "max_orientation_error_rad": "max_orientation_error_rad",
    "final_position_error_m": "final_position_error_m",
    "final_orientation_error_rad": "final_orientation_error_rad",
    "max_joint_speed_rad_s": "max_joint_speed_rad_s",
    "max_torque_ratio": "max_torque_ratio",
    "max_torque_step_ratio": "max_torque_step_ratio",
}


def ecdf(values: Iterable[float]) -> tuple[np.ndarray, np.ndarray]:
    """(sorted finite values, fraction of cases ≤ each): the empirical CDF; inf is left
    out of the values but counts in the denominator (it never reaches ≤ any bound)."""
    v = np.asarray([x for x in values if not math.isnan(x)], float)
    if v.size == 0:
        return np.zeros(0), np.zeros(0)
    finite = np.sort(v[np.isfinite(v)])
    return finite, np.arange(1, finite.size + 1) / v.size


def plot_metric_distributions(rows: list[dict], path: str | Path) -> Path:
    """Writes the distributions figure (PNG): per bounded metric, the empirical CDF over
    the cases of each controller (log scale), our controller against every baseline; a
    dashed line at the criterion's bound when the rows agree on one."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    metrics = list(PERCENTILE_METRICS.items())
    ncol = 4
    nrow = math.ceil(len(metrics) / ncol)
    fig = Figure(figsize=(4.0 * ncol, 3.2 * nrow), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    ctrls = _controllers(rows)
    for ax, (name, (key, scale, unit)) in zip(axes, metrics, strict=False):
        for i, c in enumerate(ctrls):
            x, y = ecdf(_metric(r, key) * scale for r in rows if r["controller"] == c)
            if x.size:  # a rise from 0 at the smallest value, so one case shows too
                x = np.maximum(np.r_[x[0], x], 1e-9 * scale)
                ax.step(x, 100 * np.r_[0.0, y], where="post", color=f"C{i % 10}",
                        lw=2.2 if c == "singularity" else 1.2, label=c)  # fmt: skip
        bound = _common_bound(rows, CRITERIA_KEYS[key])
        if bound is not None:
            ax.axvline(bound * scale, color="k", ls="--", lw=1, label="criterion")
        ax.set_xscale("log")
        ax.set_title(name.replace("⟂", "⊥"), fontsize="medium")  # ⟂ is not in DejaVu Sans
        ax.set_xlabel(unit)
        ax.set_ylim(-2, 102)
        ax.grid(True, alpha=0.3)
    for ax in axes[len(metrics) :]:
        ax.set_axis_off()
    axes[0].set_ylabel("cases ≤ x (%)")
    axes[0].legend(fontsize="x-small", loc="lower right")
    fig.suptitle("Sweep: distribution of each bounded metric per controller")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    return path


def _common_bound(rows: list[dict], key: str) -> float | None:
    bounds = {(r.get("criteria") or {}).get(key) for r in rows}
    bounds.discard(None)
    return float(bounds.pop()) if len(bounds) == 1 else None
