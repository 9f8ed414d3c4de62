"""Matplotlib figures of simulation logs, written to files.

The figures are ``matplotlib.figure.Figure`` objects on an Agg canvas of their own:
importing this module or plotting never selects pyplot's backend for the process (an
interactive session keeps its own), and nothing is ever shown.


- :func:`plot_scenario`: a PUMA scenario log over time — operational-point
  tracking, tracking errors, joint angles, singularity measures against their ε
  bands, and joint torques against their effort limits.
- :func:`plot_nullspace_3r`: the paper's Figs. 1 and 2 side by side — the 3R arm's
  null-space motion under the pseudo-inverse J⁺ and under the dynamically
  consistent inverse J̄, with the end-effector path each produces.

Logs are mappings of numpy arrays (a dict, or the ``NpzFile`` of a saved log) in
the layout of the scenario runner; unknown keys are ignored.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

__all__ = ["plot_scenario", "plot_nullspace_3r", "orientation_error"]

_SCENARIO_KEYS = (
    "t",
    "q",
    "tau",
    "p_WE",
    "p_WE_desired",
    "R_WE",
    "R_WE_desired",
    "measures",
    "epsilons",
    "effort_limits",
)
_RUN_KEYS = ("q", "t", "p_WE", "link_lengths")
_MEASURE_UNITS = {"elbow": "m", "overhead": "m", "wrist": "–"}
_SINGULARITY_COLOURS = ("tab:orange", "tab:purple", "tab:cyan", "tab:olive", "tab:brown")


def _require(log: Mapping, keys: tuple[str, ...], what: str) -> None:
    if not isinstance(log, Mapping) and not hasattr(log, "files"):
        raise TypeError(f"{what} must be a mapping of arrays, got {type(log).__name__}")
    present = set(log.keys())
    missing = [key for key in keys if key not in present]
    if missing:
        raise ValueError(f"{what} lacks the key(s) {missing}; it has {sorted(present)}")


def _text(log: Mapping, key: str, default: str) -> str:
    if key not in set(log.keys()):
        return default
    value = np.asarray(log[key])
    value = value.item() if value.ndim == 0 else value
    return value.decode() if isinstance(value, bytes) else str(value)


def orientation_error(R_desired: np.ndarray, R_actual: np.ndarray) -> np.ndarray:
    """Angle (rad) of R_desiredᵀ R_actual for stacks of rotation matrices (N,3,3) → (N,).

    Computed as atan2(sin θ, cos θ) from the skew and the trace parts, which keeps
    full precision for small angles (where arccos of the trace does not).
    """
    R = np.einsum("nji,njk->nik", R_desired, R_actual)
    cos = 0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0)
    axial = 0.5 * np.stack(
        [R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], axis=1
    )
    return np.arctan2(np.linalg.norm(axial, axis=1), cos)


def _figure(**kwargs) -> Figure:
    """A Figure with its own Agg canvas (pyplot's global state untouched)."""
    fig = Figure(layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: str | Path) -> Path:
    """Writes ``fig`` to ``path`` (the format from its suffix: PNG, PDF, SVG, …)."""
    path = Path(path)
    fig.savefig(path)
    return path


def plot_scenario(log: Mapping, path: str | Path, *, title: str | None = None) -> Path:
    """Writes the five-panel time history of a PUMA scenario log to ``path`` (PNG, PDF, …).

    Panels, sharing the time axis (s):

    1. operational-point position x, y, z in world (m), desired dashed, actual solid;
    2. orientation error ∠(R_WE_desiredᵀ R_WE) (rad) and position error
       ‖p_WE − p_WE_desired‖ (mm, right axis);
    3. joint angles (rad);
    4. singularity measures divided by their thresholds, s_k/ε_k (dimensionless;
       elbow and overhead s are in m, the wrist's is dimensionless), on a symlog
       scale; the shaded band |s/ε| < 1 is where a singularity is active;
    5. joint torques over their effort limits τ/τ_max, with the ±1 limits.

    Args:
        log: the scenario log; needs ``t``, ``q``, ``tau``, ``p_WE``,
            ``p_WE_desired``, ``R_WE``, ``R_WE_desired``, ``measures``,
            ``epsilons``, ``effort_limits`` (``measure_names``, ``scenario``,
            ``controller`` are used when present).
        path: the image file to write.
        title: the figure title; default "<scenario> — controller: <controller>".

    Raises:
        ValueError: a needed key is missing (the message names it) or shapes disagree.
    """
    _require(log, _SCENARIO_KEYS, "log")
    a = _scenario_arrays(log)
    if title is None:
        scenario = _text(log, "scenario", "scenario")
        controller = _text(log, "controller", "unknown controller")
        title = f"{scenario} — controller: {controller}"
    fig = _figure(figsize=(10, 12), dpi=110)
    axes = fig.subplots(5, 1, sharex=True)
    fig.suptitle(title, fontsize=13)
    ax_p, ax_err, ax_q, ax_s, ax_tau = axes
    t = a["t"]
    _position_panel(ax_p, t, a["p"], a["p_d"])
    _error_panel(ax_err, t, a)
    for j in range(a["q"].shape[1]):
        ax_q.plot(t, a["q"][:, j], lw=1.3, label=f"q{j + 1}")
    ax_q.set_ylabel("joint angle (rad)")
    ax_q.legend(ncol=a["q"].shape[1], loc="best", fontsize=8)
    _measures_panel(ax_s, t, a["measures"], a["epsilons"], a["names"])
    _torque_panel(ax_tau, t, a["tau"] / a["limits"])
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def _scenario_arrays(log: Mapping) -> dict:
    """The arrays of a scenario log as floats, with their shapes checked."""
    a = {
        "t": np.asarray(log["t"], dtype=float).ravel(),
        "q": np.asarray(log["q"], dtype=float),
        "tau": np.asarray(log["tau"], dtype=float),
        "p": np.asarray(log["p_WE"], dtype=float),
        "p_d": np.asarray(log["p_WE_desired"], dtype=float),
        "R": np.asarray(log["R_WE"], dtype=float),
        "R_d": np.asarray(log["R_WE_desired"], dtype=float),
        "measures": np.asarray(log["measures"], dtype=float),
        "epsilons": np.asarray(log["epsilons"], dtype=float).ravel(),
        "limits": np.asarray(log["effort_limits"], dtype=float).ravel(),
    }
    N = a["t"].size
    for name, key, shape in (
        ("q", "q", (N, None)),
        ("tau", "tau", (N, None)),
        ("p_WE", "p", (N, 3)),
        ("p_WE_desired", "p_d", (N, 3)),
        ("R_WE", "R", (N, 3, 3)),
        ("R_WE_desired", "R_d", (N, 3, 3)),
        ("measures", "measures", (N, a["epsilons"].size)),
    ):
        array = a[key]
        if array.ndim != len(shape) or any(
            want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
        ):
            raise ValueError(f"log[{name!r}] has shape {array.shape}, expected {shape}")
    if a["tau"].shape[1] != a["limits"].size:
        raise ValueError(
            f"tau has {a['tau'].shape[1]} columns but effort_limits has {a['limits'].size}"
        )
    a["names"] = (
        [str(name) for name in np.asarray(log["measure_names"]).ravel()]
        if "measure_names" in set(log.keys())
        else [f"s{k + 1}" for k in range(a["epsilons"].size)]
    )
    return a


def _position_panel(ax, t, p, p_d) -> None:
    colours = ("tab:blue", "tab:orange", "tab:green")
    for i in range(3):
        # Wide and pale under narrow dashes, so both show when they overlap.
        ax.plot(t, p[:, i], color=colours[i], lw=3.0, alpha=0.45)
        ax.plot(t, p_d[:, i], color=colours[i], lw=1.2, ls="--")
    handles = [
        Line2D([], [], color=c, lw=1.6, label=a) for c, a in zip(colours, "xyz", strict=True)
    ]
    handles += [
        Line2D([], [], color="k", lw=3.0, alpha=0.45, label="actual"),
        Line2D([], [], color="k", lw=1.2, ls="--", label="desired"),
    ]
    ax.legend(handles=handles, ncol=5, loc="best", fontsize=8)
    ax.set_ylabel("p_WE (m)")
    ax.set_title("operational point in world", fontsize=10, loc="left")


def _error_panel(ax, t, a: dict) -> None:
    """Orientation error (rad) and position error (mm, right axis) over time."""
    angle = orientation_error(a["R_d"], a["R"])
    position_mm = 1e3 * np.linalg.norm(a["p"] - a["p_d"], axis=1)
    (h_angle,) = ax.plot(t, angle, color="tab:red", lw=1.4, label="orientation error (rad)")
    ax.set_ylabel("orientation error (rad)", color="tab:red")
    ax_mm = ax.twinx()
    (h_mm,) = ax_mm.plot(t, position_mm, color="tab:blue", lw=1.4, label="position error (mm)")
    ax_mm.set_ylabel("position error (mm)", color="tab:blue")
    ax.set_ylim(bottom=0.0)
    ax_mm.set_ylim(bottom=0.0)
    ax.legend(handles=[h_angle, h_mm], loc="upper left", fontsize=8)
    ax.set_title(
        f"tracking error (max {angle.max():.3g} rad, {position_mm.max():.3g} mm)",
        fontsize=10,
        loc="left",
    )


def _measures_panel(ax, t, measures, epsilons, names) -> None:
    """sₖ/εₖ on a symlog scale, with the band |s/ε| < 1 where a singularity is active."""
    ax.axhspan(-1.0, 1.0, color="0.85", label="|s/ε| < 1: active")
    for k, (name, eps) in enumerate(zip(names, epsilons, strict=True)):
        unit = _MEASURE_UNITS.get(name, "")
        eps_text = f"ε = {eps:g} {unit}".rstrip() if unit != "–" else f"ε = {eps:g}"
        ax.plot(
            t,
            measures[:, k] / eps,
            color=_SINGULARITY_COLOURS[k % len(_SINGULARITY_COLOURS)],
            lw=1.5,
            label=f"{name} ({eps_text})",
        )
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_yscale("symlog", linthresh=1.0, linscale=1.0)
    ax.set_ylabel("s / ε (–, symlog)")
    ax.set_title(
        "singularity measures over their thresholds (elbow, overhead s in m; wrist s = sin q5)",
        fontsize=10,
        loc="left",
    )
    ax.legend(ncol=2, loc="best", fontsize=8)


def _torque_panel(ax, t, normalized) -> None:
    """τ/τ_max per joint with the ±1 limits; the time axis label and range."""
    for j in range(normalized.shape[1]):
        ax.plot(t, normalized[:, j], lw=1.3, label=f"τ{j + 1}")
    for bound in (-1.0, 1.0):
        ax.axhline(bound, color="tab:red", ls="--", lw=1.0)
    ax.set_ylabel("τ / τ_max (–)")
    peak = max(1.1, 1.05 * float(np.max(np.abs(normalized))))
    ax.set_ylim(-peak, peak)
    ax.legend(ncol=normalized.shape[1], loc="best", fontsize=8)
    ax.set_title("joint torques over effort limits (red: ±limit)", fontsize=10, loc="left")
    ax.set_xlabel("time (s)")
    ax.set_xlim(t[0], t[-1])


def _posture_points(q: np.ndarray, link_lengths: np.ndarray) -> np.ndarray:
    """Base, joints and tip of the planar 3R arm at ``q`` (3,), as (4, 2) x-y points (m)."""
    angles = np.cumsum(q)
    steps = link_lengths[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    return np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)])


def _desired_point(run: Mapping) -> np.ndarray:
    """The held end-effector point (3,): ``p_WE_desired`` (3,) or its first row, else p_WE(0)."""
    if "p_WE_desired" in set(run.keys()):
        return np.asarray(run["p_WE_desired"], dtype=float).reshape(-1, 3)[0]
    return np.asarray(run["p_WE"], dtype=float)[0]


def plot_nullspace_3r(results: Mapping, path: str | Path, *, snapshots: int = 7) -> Path:
    """Writes the paper's Figs. 1 and 2 side by side to ``path``.

    Each panel draws the 3R arm at ``snapshots`` instants (base → joints → tip in
    the x-y plane, darker as time goes on) and the end-effector path, in metres
    with equal aspect; below it, the end-effector deviation from the held point
    over time (mm). The titles give the max deviation. The held point is the run's
    ``p_WE_desired`` (3,) if present, else its start ``p_WE[0]``.

    Args:
        results: ``{"pinv": run, "dyn": run}``; each run has ``q`` (N,3) rad,
            ``t`` (N,) s, ``p_WE`` (N,3) m and ``link_lengths`` (3,) m.
        path: the image file to write.
        snapshots: how many postures to draw per panel (≥ 2).

    Raises:
        ValueError: a run or one of its keys is missing, or shapes disagree.
    """
    if not isinstance(results, Mapping):
        raise TypeError(f"results must be a mapping, got {type(results).__name__}")
    missing = [name for name in ("pinv", "dyn") if name not in results]
    if missing:
        raise ValueError(f"results lacks the run(s) {missing}; it has {sorted(results)}")
    if snapshots < 2:
        raise ValueError(f"snapshots must be at least 2, got {snapshots}")
    for name in ("pinv", "dyn"):
        _require(results[name], _RUN_KEYS, f"results[{name!r}]")

    panels = (
        ("pinv", r"pseudo-inverse $J^{+}$ (Fig. 1)", "tab:red"),
        ("dyn", r"dynamically consistent $\bar{J}$ (Fig. 2)", "tab:blue"),
    )
    fig = _figure(figsize=(12, 8), dpi=110)
    axes = fig.subplots(2, 2, gridspec_kw={"height_ratios": [3.2, 1.0]})
    fig.suptitle("3R arm: null-space motion with the end effector held", fontsize=13)
    all_points = []
    for column, (name, label, colour) in enumerate(panels):
        run = results[name]
        all_points += _arm_panel(
            axes[0, column], axes[1, column], name, run, label, colour, snapshots
        )
    cloud = np.vstack(all_points)
    lo, hi = cloud.min(axis=0), cloud.max(axis=0)
    margin = 0.08 * float(np.max(hi - lo)) + 0.05
    for ax in axes[0]:
        ax.set_xlim(lo[0] - margin, hi[0] + margin)
        ax.set_ylim(lo[1] - margin, hi[1] + margin)
        ax.set_aspect("equal", adjustable="box")
    return _save(fig, path)


def _arm_panel(ax, ax_dev, name: str, run: Mapping, label: str, colour, snapshots: int):
    """One run: arm postures and end-effector path (ax), deviation over time (ax_dev).

    Returns the x-y points drawn (m), for the common axis limits.
    """
    q = np.asarray(run["q"], dtype=float)
    t = np.asarray(run["t"], dtype=float).ravel()
    p = np.asarray(run["p_WE"], dtype=float)
    lengths = np.asarray(run["link_lengths"], dtype=float).ravel()
    if q.ndim != 2 or q.shape[1] != 3 or lengths.size != 3:
        raise ValueError(f"results[{name!r}]: q must be (N, 3) and link_lengths (3,)")
    if p.shape[0] != q.shape[0] or t.size != q.shape[0]:
        raise ValueError(f"results[{name!r}]: t, q and p_WE must have the same length")
    points = []
    for i, k in enumerate(np.linspace(0, q.shape[0] - 1, snapshots).round().astype(int)):
        arm = _posture_points(q[k], lengths)
        ax.plot(
            arm[:, 0],
            arm[:, 1],
            "-o",
            color="0.3",
            alpha=0.2 + 0.55 * i / (snapshots - 1),
            lw=2.0,
            ms=4,
            label="arm postures (darker = later)" if i == 0 else None,
        )
        points.append(arm)
    ax.plot(p[:, 0], p[:, 1], color=colour, lw=2.2, label="end-effector path")
    ax.plot(*p[0, :2], "o", color=colour, mfc="white", ms=7, label=f"start (t = {t[0]:g} s)")
    ax.plot(*p[-1, :2], "s", color=colour, ms=6, label=f"end (t = {t[-1]:g} s)")
    desired = _desired_point(run)
    ax.plot(*desired[:2], "x", color="k", ms=9, mew=2, label="desired end effector")
    ax.plot(0.0, 0.0, "^", color="k", ms=9, label="base")
    points.append(p[:, :2])
    deviation_mm = 1e3 * np.linalg.norm(p - desired, axis=1)
    ax.set_title(f"{label}\nmax end-effector deviation {deviation_mm.max():.3g} mm")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax_dev.plot(t, deviation_mm, color=colour, lw=1.6)
    ax_dev.set_xlim(t[0], t[-1])
    ax_dev.set_ylim(bottom=0.0, top=max(1.1 * deviation_mm.max(), 1e-3))
    ax_dev.set_xlabel("time (s)")
    ax_dev.set_ylabel("‖p_WE − p_desired‖ (mm)")
    ax_dev.grid(True, alpha=0.3)
    return points
