"""``drake-singular run`` and ``drake-singular list``: scripted simulations from the shell."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_singular._json import jsonable
from drake_singular.cli.errors import UsageError
from drake_singular.scenarios.run import ScenarioResult
from drake_singular.scenarios.schema import Scenario

LIST_HELP = "list the built-in scenarios, one line each"
RUN_HELP = "simulate a scenario; write replay.html, figure.png, metrics.json, log.npz"


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def list_command(args: argparse.Namespace) -> int:
    """Prints ``name  description`` of every built-in scenario."""
    from drake_singular.scenarios import list_scenarios

    scenarios = list_scenarios()
    width = max(len(n) for n in scenarios)
    for name, description in scenarios.items():
        print(f"{name:<{width}}  {description}")
    return 0


def add_run_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("name", nargs="?", help="built-in scenario (see `drake-singular list`)")
    parser.add_argument("--scenario-file", metavar="YAML", help="run a scenario file instead")
    parser.add_argument(
        "--controller",
        default="singularity",
        help="controller kind (default: singularity; `bench` lists the others)",
    )
    parser.add_argument("--posture", choices=("up", "down"), help="override the elbow posture")
    parser.add_argument(
        "--out",
        metavar="DIR",
        default="out",
        help="folder for replay.html, figure.png, metrics.json, log.npz (default: out)",
    )
    parser.add_argument("--html", metavar="PATH", help="replay file (default: DIR/replay.html)")
    parser.add_argument("--plot", metavar="PATH", help="figure (default: DIR/figure.png)")
    parser.add_argument("--json", metavar="PATH", help="metrics (default: DIR/metrics.json)")
    parser.add_argument("--log", metavar="PATH", help="log .npz (default: DIR/log.npz)")
    parser.add_argument("--no-replay", action="store_true", help="skip the HTML replay")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def summary_paragraph(metrics: dict) -> str:
    """A one-paragraph summary of a run: pass/fail and the key figures."""
    verdict = "PASSED" if metrics.get("passed") else "FAILED"
    text = (
        f"{metrics.get('scenario')} with the {metrics.get('controller')} controller "
        f"(posture {metrics.get('posture')}) {verdict} its criteria"
    )
    if metrics.get("failures"):
        text += " (" + "; ".join(metrics["failures"]) + ")"
    text += (
        f". Max position error orthogonal to the active singular directions "
        f"{metrics['max_orthogonal_error_m'] * 1e3:.3f} mm, max orientation error "
        f"{metrics['max_orientation_error_rad'] * 1e3:.2f} mrad, final errors "
        f"{metrics['final_position_error_m'] * 1e3:.4f} mm / "
        f"{metrics['final_orientation_error_rad'] * 1e3:.4f} mrad; peak joint speed "
        f"{metrics['max_joint_speed_rad_s']:.2f} rad/s, peak torque "
        f"{metrics['max_torque_ratio'] * 100:.0f} % of its limit, largest torque step "
        f"{metrics['max_torque_step_ratio'] * 100:.1f} % of the limit per tick, "
        f"saturated {metrics['saturated_fraction'] * 100:.1f} % of ticks. Entered: "
        f"{', '.join(metrics['singularities_entered']) or 'none'}; final measures "
        + ", ".join(f"{k} {v:+.4f}" for k, v in metrics["final_measures"].items())
        + f". {metrics['sim_time_s']:.1f} s simulated in {metrics['wall_time_s']:.1f} s."
    )
    return text


class _Progress:
    """A tqdm bar over simulated seconds, only on a terminal and without --quiet."""

    def __init__(self, enabled: bool, label: str):
        self._bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self._bar = tqdm(
                total=1.0,
                desc=label,
                unit="s sim",
                leave=False,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s sim [{elapsed}<{remaining}]",
            )
        self._last = 0.0

    def __call__(self, t: float, duration: float) -> None:
        if self._bar is None:
            return
        self._bar.total = duration
        self._bar.update(t - self._last)
        self._last = t

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_command(args: argparse.Namespace) -> int:
    """Runs the scenario and writes its folder; exit code 0 if it passed, else 1."""
    from drake_singular.scenarios import load_scenario

    if (args.name is None) == (args.scenario_file is None):
        raise UsageError("give a scenario NAME or --scenario-file YAML (exactly one)")
    scenario = load_scenario(args.scenario_file or args.name)
    out = Path(args.out)
    paths = {
        "html": Path(args.html) if args.html else out / "replay.html",
        "plot": Path(args.plot) if args.plot else out / "figure.png",
        "json": Path(args.json) if args.json else out / "metrics.json",
        "log": Path(args.log) if args.log else out / "log.npz",
    }
    for p in paths.values():
        p.parent.mkdir(parents=True, exist_ok=True)
    if args.controller == "singularity" and not args.quiet:
        # the PUMA's analytic model, or the numeric one (every other arm)
        numeric = scenario.robot != "puma560" or scenario.singularity_model == "numeric"
        _prepare_compiled_tick(numeric=numeric)
    result = run_and_write(
        scenario,
        controller=args.controller,
        posture=args.posture,
        paths=paths,
        replay=not args.no_replay,
        quiet=args.quiet,
    )
    print(summary_paragraph(result.metrics))
    written = [str(p) for k, p in paths.items() if not (k == "html" and args.no_replay)]
    print("wrote: " + ", ".join(written))
    return 0 if result.passed else 1


def _prepare_compiled_tick(numeric: bool) -> None:
    """Compiles (first run) or loads (later runs) the compiled control tick, saying so: the
    first compile takes about a minute, which would otherwise look like a hang (the numeric
    model's tick only where the scenario uses it: another minute)."""
    import sys

    from drake_singular.laws.compiled import warm_up

    print(
        "preparing the compiled control tick (the first run compiles it once)...", file=sys.stderr
    )
    seconds = warm_up(numeric=numeric)
    if seconds > 2.0:
        print(f"compiled in {seconds:.0f} s; cached for later runs", file=sys.stderr)


def run_and_write(
    scenario: Scenario,
    *,
    controller: str = "singularity",
    posture: str | None = None,
    paths: dict[str, Path],
    replay: bool = True,
    quiet: bool = True,
) -> ScenarioResult:
    """Runs ``scenario`` and writes the metrics JSON, the log, the figure and the replay.

    ``paths`` maps ``json``, ``log``, ``plot`` and ``html`` to the files to write.
    """
    from drake_singular.scenarios.run import run_scenario, save_log
    from drake_singular.viz.plots import plot_scenario

    progress = _Progress(not quiet, scenario.name)
    try:
        result = run_scenario(scenario, controller=controller, posture=posture, progress=progress)
    finally:
        progress.close()
    text = json.dumps(jsonable(result.metrics), indent=2, allow_nan=False)
    paths["json"].write_text(text + "\n")
    save_log(result.log, paths["log"])
    title = (
        f"{result.metrics['scenario']} — {controller} controller, posture "
        f"{result.metrics['posture']}"
    )
    plot_scenario(result.log, paths["plot"], title=title)
    if replay:
        from drake_singular.viz.replay import write_replay_html

        write_replay_html(result.log, paths["html"])
    return result
