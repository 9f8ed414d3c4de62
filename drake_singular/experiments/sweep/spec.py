"""Sweep specs: the dataclasses of a sweep YAML file, its loading and its validation.

A sweep spec (YAML, loaded with Drake's ``yaml_load_typed`` like the scenarios) holds
*families*. A family names one singularity of the PUMA's analytic model
(:class:`~drake_singular.singularities.Puma560Singularities`: ``elbow`` Type 1,
``overhead`` and ``wrist`` Type 2) and draws ``samples`` random starts near it; each
start is crossed with the family's grids (postures × durations × gains × εᵢ) and the
controllers to compare (see :mod:`drake_singular.experiments.sweep.sampling`).

Every scenario setting other than the sampled ones (``criteria``, ``time_step``,
``friction``, ``payload_kg``, noise, ``torque_limit_scale``, …) comes from the family's
``base`` Scenario; the sampler owns ``q0``, ``snap_to``, ``waypoints``, ``duration``,
``posture``, ``gains`` and ``epsilons`` of ``base`` (setting them there is an error; use
the grids).
"""

# No `from __future__ import annotations`: yaml_load_typed reads the annotations.
import dataclasses
import math
import os
import typing
from importlib import resources
from pathlib import Path

from drake_singular.errors import ScenarioError, UnknownNameError
from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.scenarios import Scenario

#: Scenario fields the sampler sets (a family's ``base`` must leave them at the default).
SAMPLER_OWNED = (
    "q0",
    "snap_to",
    "waypoints",
    "joint_waypoints",
    "duration",
    "posture",
    "gains",
    "epsilons",
)


@dataclasses.dataclass
class Start:
    """Where a family's cases start, relative to its singularity.

    Attributes:
        q0: nominal start (rad, 6 values); empty = the sampler's default start near the
            family's singularity.
        jitter_rad: each joint of q0 is moved by U(±jitter_rad) before snapping.
        measure: [min, max] of |sᵢ| at the start (m for elbow and overhead, |sin q5|
            for the wrist).
        exact: how many of the family's samples (the first ones) start exactly at the
            singularity, through the scenario's ``snap_to``.
        also_at: other singularities every sample starts exactly at as well (a double or
            triple lock: ``[wrist]``, ``[overhead, wrist]``); the family's ``singularity``
            is the one the start measure, the motion and ``exact`` refer to, and a moved
            start keeps these at 0.
        match_posture: for a Type 2 family, start on the elbow side of each case's
            posture (up: s_e < 0): a start on the other side has its elbow mirrored
            about the elbow lock (q3 → 2 q3* − q3, so s_e → −s_e) and is snapped back
            onto the family's locks. Without it both postures start from the same q.
    """

    q0: typing.List[float] = dataclasses.field(default_factory=list)
    jitter_rad: float = 0.1
    measure: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.02])
    exact: int = 1
    also_at: typing.List[str] = dataclasses.field(default_factory=list)
    match_posture: bool = False


@dataclasses.dataclass
class Motion:
    """The commanded motion, relative to the singular direction u at the start.

    Attributes:
        kind: ``move`` (by ``distance`` along a direction at θ to u, then hold),
            ``enter`` (the motion ends at the lock; needs starts off it: for the elbow
            along a direction at θ to u until full reach, orientation held; for
            overhead and wrist to the pose of the configuration on the lock, and on
            ``start.also_at``, nearest the start), ``cross`` (to the pose
            where the start's measure is mirrored, sᵢ → −sᵢ, through the lock; Type 2
            only, since the elbow lock bounds the workspace) or ``overreach`` (elbow
            only: outward along a direction at θ to u, ``distance`` m beyond full reach,
            then back to the start).
        distance: [min, max] of the motion: m along the direction (elbow, overhead;
            positive along u, e.g. outward for the elbow), rad about it (wrist); for
            ``overreach`` the excess beyond full reach (m, > 0); unused by ``enter`` and
            ``cross`` (the geometry sets them).
        angle_deg: [min, max] of the angle θ between the motion and u (0 = along u);
            unused by ``cross`` and a Type 2 ``enter``.
        reference: θ is measured from this W direction instead of u (3 values, any
            length; empty = u): e.g. ``[0, 0, -1]``, straight down, to leave the elbow
            lock of the arm stretched upright while staying on the overhead lock (−u
            there points into the cylinder of radius d3 about axis 1 that the wrist
            centre cannot enter).
        move_fraction: the motion ends at this fraction of the duration, then holds
            (unused when ``speed`` is given).
        speed: [min, max] of the mean speed of the motion (m/s of the wrist centre, or
            rad/s of the hand's turn); empty = timed by ``durations`` and
            ``move_fraction``. Given, the move takes path / speed (each leg of an
            over-reach likewise), at least ``min_move_s``, and the case lasts the move
            plus ``settle_s``; the family's ``durations`` must then be left unset.
        speed_cap: with ``speed`` (> 0: on), the sampled speed is capped at
            ``speed_cap`` · √path (m^½/s; path in m or rad). Leaving a lock by a path d
            needs joint rates that grow as v/√d (the measure grows as the square root
            of the task-space distance: the reach at the elbow, the arm plane's turn at
            the overhead lock), so above such a cap no joint velocity limit allows the
            motion; the row records the speed actually run.
        settle_s: with ``speed``, simulated time after the motion ends (s).
        min_move_s: with ``speed``, the shortest move (s): a shorter one at the sampled
            speed (a few mm at 0.3 m/s) is a step, whose acceleration no torque limit
            allows, and is slowed to this (the row records the speed actually run).
    """

    kind: str = "move"
    distance: typing.List[float] = dataclasses.field(default_factory=lambda: [-0.05, 0.05])
    angle_deg: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    move_fraction: float = 0.75
    reference: typing.List[float] = dataclasses.field(default_factory=list)
    speed: typing.List[float] = dataclasses.field(default_factory=list)
    speed_cap: float = 0.0
    settle_s: float = 0.4
    min_move_s: float = 0.15


#: Motion kinds (see :class:`Motion`).
MOTION_KINDS = ("move", "enter", "cross", "overreach")


@dataclasses.dataclass
class JointLine:
    """A joint-space line through a singular configuration, for any robot and model: the
    desired motion is the forward kinematics of the line (feasible by construction).

    Sample k: q_s = ``q_singular`` + U(±``jitter_rad``) on ``jitter_joints`` (joints that
    keep the arm on the singular set, e.g. all but q4 for the iiwa's q4 = 0); h ~
    U(``half_width_rad``), f ~ U(``start_fraction``) (the first ``exact`` samples: f = 0,
    starting exactly on it); the arm starts at q_s + f·h·d (d = ``direction``, normalized)
    and the line ends at q_s + h·d at ``motion.move_fraction`` of the duration.

    Attributes:
        q_singular: a configuration on the singular set (rad, one per joint).
        direction: the line's joint-space direction (any length).
        jitter_joints: indices of the joints jittered.
        jitter_rad: the jitter's half-width (rad).
        half_width_rad: [min, max] of h (rad).
        start_fraction: [min, max] of f in [−1, 1): −1 starts the full width before the
            singular set (a crossing), 0 on it (an exit), near 0 just inside or outside.
        exact: how many of the samples (the first ones) start exactly at q_s.
    """

    q_singular: typing.List[float] = dataclasses.field(default_factory=list)
    direction: typing.List[float] = dataclasses.field(default_factory=list)
    jitter_joints: typing.List[int] = dataclasses.field(default_factory=list)
    jitter_rad: float = 0.1
    half_width_rad: typing.List[float] = dataclasses.field(default_factory=lambda: [0.2, 0.4])
    start_fraction: typing.List[float] = dataclasses.field(default_factory=lambda: [-1.0, -1.0])
    exact: int = 0


@dataclasses.dataclass
class Family:
    """One family of randomized cases around one singularity.

    Attributes:
        name: unique in the spec; part of every case's scenario name and random stream.
        singularity: ``elbow``, ``overhead`` or ``wrist`` (the PUMA's analytic model); for
            a ``line`` family, a label naming what the line crosses.
        line: a joint-space line family (:class:`JointLine`; any ``base.robot`` and
            ``base.singularity_model``) instead of the PUMA's sampled starts; ``start``,
            ``motion.distance``/``angle_deg`` and ``postures`` are then unused.
        samples: random starts drawn (each crossed with every grid below).
        start, motion: see :class:`Start`, :class:`Motion`.
        durations: simulated times (s), one case each.
        postures: ``up``/``down`` (the elbow's side), one case each.
        gains: grid of ControllerGains overrides (``{}`` = the defaults).
        epsilons: grid of εᵢ overrides (``{}`` = the model's defaults).
        controllers: controller kinds; empty = the spec's.
        compare_samples: the first this many samples also run the spec's
            ``baselines`` (a representative subset compared with them).
        base: every other Scenario setting (criteria, time_step, plant faults, …).
    """

    name: str = ""
    singularity: str = ""
    samples: int = 4
    start: Start = dataclasses.field(default_factory=Start)
    motion: Motion = dataclasses.field(default_factory=Motion)
    durations: typing.List[float] = dataclasses.field(default_factory=lambda: [1.0])
    postures: typing.List[str] = dataclasses.field(default_factory=lambda: ["up"])
    # Overrides as maps, so that a grid entry names only what it changes (and the row
    # records just that). `dict[...]`, not `typing.Dict[...]`: inside a List, drake
    # 1.51's yaml_load_typed tries to instantiate typing.Dict and fails.
    gains: typing.List[dict[str, float]] = dataclasses.field(default_factory=lambda: [{}])
    epsilons: typing.List[dict[str, float]] = dataclasses.field(default_factory=lambda: [{}])
    controllers: typing.List[str] = dataclasses.field(default_factory=list)
    compare_samples: int = 0
    base: Scenario = dataclasses.field(default_factory=Scenario)
    line: typing.Optional[JointLine] = None


@dataclasses.dataclass
class SweepSpec:
    """A sweep: families of cases and the controllers they compare.

    Attributes:
        name, description: for the rows and the report.
        seed: the root of every random stream.
        controllers: controller kinds (keys of
            :data:`~drake_singular.scenarios.controllers.CONTROLLERS`) every family
            compares unless it lists its own.
        baselines: controller kinds the first ``compare_samples`` samples of each
            family run as well (so a large sweep compares on a subset).
        timeout_s: per-case wall-clock limit (s); None = none. ``--timeout`` overrides.
        families: see :class:`Family`.
    """

    name: str = "sweep"
    description: str = ""
    seed: int = 0
    controllers: typing.List[str] = dataclasses.field(default_factory=lambda: ["singularity"])
    baselines: typing.List[str] = dataclasses.field(default_factory=list)
    timeout_s: typing.Optional[float] = None
    families: typing.List[Family] = dataclasses.field(default_factory=list)

    def validate(self, where: str = "sweep", *, check_controllers: bool = True) -> "SweepSpec":
        """Raises ScenarioError naming ``where`` (e.g. the file) and the key if impossible."""
        bad = _complainer(where)
        if not self.families:
            bad("families", "needs at least one family")
        timeout = self.timeout_s
        if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
            bad("timeout_s", f"must be > 0 s or null, got {self.timeout_s}")
        known = known_controllers() if check_controllers else None
        _check_controllers(bad, "controllers", self.controllers, known)
        _check_controllers(bad, "baselines", self.baselines, known)
        seen: typing.Set[str] = set()
        for i, family in enumerate(self.families):
            key = f"families[{i}]"
            if not family.name:
                bad(f"{key}.name", "needs a name")
            if family.name in seen:
                bad(f"{key}.name", f"{family.name!r} is used by an earlier family")
            seen.add(family.name)
            _validate_family(bad, key, family, known)
            if not 0 <= family.compare_samples <= family.samples:
                bad(
                    f"{key}.compare_samples",
                    f"must be in [0, samples={family.samples}], got {family.compare_samples}",
                )
            if family.compare_samples and not self.baselines:
                bad(f"{key}.compare_samples", "needs the spec's baselines (none given)")
        return self


Complain = typing.Callable[[str, str], typing.NoReturn]


def _complainer(where: str) -> Complain:
    def bad(key: str, msg: str) -> typing.NoReturn:
        raise ScenarioError(f"{where}: key '{key}': {msg}")

    return bad


def _check_controllers(bad: Complain, key: str, kinds, known) -> None:
    for j, kind in enumerate(kinds):
        if known is not None and kind not in known:
            bad(f"{key}[{j}]", f"unknown controller {kind!r}; known: {known}")


def _validate_family(bad: Complain, key: str, f: Family, known) -> None:
    from drake_singular.singularities import Puma560Singularities

    names = Puma560Singularities.names
    if f.line is not None:
        _validate_line_family(bad, key, f, known)
        return
    if f.singularity not in names:
        bad(f"{key}.singularity", f"must be one of {list(names)}, got {f.singularity!r}")
    if f.samples < 1:
        bad(f"{key}.samples", f"must be >= 1, got {f.samples}")
    _validate_start_and_motion(bad, key, f)
    for grid in ("durations", "postures", "gains", "epsilons"):
        if not getattr(f, grid):
            bad(f"{key}.{grid}", "needs at least one entry ([{}] for the defaults)")
    for j, d in enumerate(f.durations):
        if not (math.isfinite(d) and d > 0):
            bad(f"{key}.durations[{j}]", f"must be > 0 s, got {d}")
    for j, p in enumerate(f.postures):
        if p not in ("up", "down"):
            bad(f"{key}.postures[{j}]", f"must be up or down, got {p!r}")
    _validate_grids(bad, key, f, names)
    _check_controllers(bad, f"{key}.controllers", f.controllers, known)
    if f.base.robot != "puma560":
        bad(f"{key}.base.robot", f"sweeps are for the puma560, got {f.base.robot!r}")
    default = Scenario()
    for k in SAMPLER_OWNED:
        if getattr(f.base, k) != getattr(default, k):
            bad(
                f"{key}.base.{k}",
                "is set by the sampler; use the family's start, "
                "motion, durations, postures, gains and epsilons",
            )


def _validate_line_family(bad: Complain, key: str, f: Family, known) -> None:
    from drake_singular.robots import ROBOTS

    line = f.line
    assert line is not None
    if not f.singularity:
        bad(f"{key}.singularity", "needs a label (what the line crosses)")
    if f.samples < 1:
        bad(f"{key}.samples", f"must be >= 1, got {f.samples}")
    robot = f.base.robot
    if robot not in ROBOTS:
        bad(f"{key}.base.robot", f"unknown robot {robot!r}; known: {sorted(ROBOTS)}")
    n = ROBOTS[robot].num_joints
    for name in ("q_singular", "direction"):
        val = getattr(line, name)
        if len(val) != n or not all(math.isfinite(x) for x in val):
            bad(f"{key}.line.{name}", f"needs {n} finite values for {robot}, got {val}")
    if not math.hypot(*line.direction) > 1e-9:
        bad(f"{key}.line.direction", f"must be a non-zero vector, got {line.direction}")
    for j, idx in enumerate(line.jitter_joints):
        if not 0 <= idx < n:
            bad(f"{key}.line.jitter_joints[{j}]", f"must be a joint index in [0, {n}), got {idx}")
    if not (math.isfinite(line.jitter_rad) and line.jitter_rad >= 0):
        bad(f"{key}.line.jitter_rad", f"must be >= 0, got {line.jitter_rad}")
    _check_range(bad, f"{key}.line.half_width_rad", line.half_width_rad, 0.0, math.inf)
    if not line.half_width_rad[0] > 0:
        bad(f"{key}.line.half_width_rad", f"needs min > 0, got {line.half_width_rad}")
    _check_range(bad, f"{key}.line.start_fraction", line.start_fraction, -1.0, 1.0, open_hi=True)
    if not 0 <= line.exact <= f.samples:
        bad(f"{key}.line.exact", f"must be in [0, samples={f.samples}], got {line.exact}")
    m = f.motion
    if not (math.isfinite(m.move_fraction) and 0 < m.move_fraction <= 1):
        bad(f"{key}.motion.move_fraction", f"must be in (0, 1], got {m.move_fraction}")
    for grid in ("durations", "gains", "epsilons"):
        if not getattr(f, grid):
            bad(f"{key}.{grid}", "needs at least one entry ([{}] for the defaults)")
    for j, d in enumerate(f.durations):
        if not (math.isfinite(d) and d > 0):
            bad(f"{key}.durations[{j}]", f"must be > 0 s, got {d}")
    if f.postures != ["up"]:
        bad(f"{key}.postures", "a line family runs the line as given: leave postures unset")
    if f.epsilons != [{}]:
        bad(f"{key}.epsilons", "a line family has no named singularities to set ε for")
    _validate_grids(bad, key, f, ())
    _check_controllers(bad, f"{key}.controllers", f.controllers, known)
    default = Scenario()
    for k in SAMPLER_OWNED:
        if getattr(f.base, k) != getattr(default, k):
            bad(f"{key}.base.{k}", "is set by the sampler; use the family's line and grids")


def _validate_start_and_motion(bad: Complain, key: str, f: Family) -> None:
    s, m = f.start, f.motion
    if s.q0 and (len(s.q0) != 6 or not all(math.isfinite(x) for x in s.q0)):
        bad(f"{key}.start.q0", f"needs 6 finite values (rad), got {s.q0}")
    if not (math.isfinite(s.jitter_rad) and s.jitter_rad >= 0):
        bad(f"{key}.start.jitter_rad", f"must be >= 0, got {s.jitter_rad}")
    top = 1.0 if f.singularity == "wrist" else math.inf
    _check_range(bad, f"{key}.start.measure", s.measure, 0.0, top, open_hi=True)
    if not 0 <= s.exact <= f.samples:
        bad(f"{key}.start.exact", f"must be in [0, samples={f.samples}], got {s.exact}")
    _check_range(bad, f"{key}.motion.distance", m.distance, -math.inf, math.inf)
    _check_range(bad, f"{key}.motion.angle_deg", m.angle_deg, 0.0, 180.0)
    if not (math.isfinite(m.move_fraction) and 0 < m.move_fraction <= 1):
        bad(f"{key}.motion.move_fraction", f"must be in (0, 1], got {m.move_fraction}")
    _validate_locks_and_kind(bad, key, f)
    ref = m.reference
    if ref and (
        len(ref) != 3 or not all(math.isfinite(x) for x in ref) or not math.hypot(*ref) > 1e-9
    ):
        bad(f"{key}.motion.reference", f"needs 3 finite values, not all 0 (W), got {ref}")
    if m.speed:
        _check_range(bad, f"{key}.motion.speed", m.speed, 0.0, math.inf)
        if not m.speed[0] > 0:
            bad(f"{key}.motion.speed", f"needs min > 0 (m/s or rad/s), got {m.speed}")
        if f.durations != [1.0]:
            bad(
                f"{key}.durations",
                "a motion timed by its speed lasts the move plus motion.settle_s: "
                "leave durations unset",
            )
    for k in ("settle_s", "min_move_s", "speed_cap"):
        val = getattr(m, k)
        if not (math.isfinite(val) and val >= 0):
            bad(f"{key}.motion.{k}", f"must be >= 0, got {val}")
    if not m.min_move_s > 0 and m.speed:
        bad(f"{key}.motion.min_move_s", f"must be > 0 s with a speed, got {m.min_move_s}")


def _validate_locks_and_kind(bad: Complain, key: str, f: Family) -> None:
    from drake_singular.singularities import Puma560Singularities

    names = Puma560Singularities.names
    s, m = f.start, f.motion
    for j, name in enumerate(s.also_at):
        if name not in names:
            bad(f"{key}.start.also_at[{j}]", f"must be one of {list(names)}, got {name!r}")
        if name == f.singularity:
            bad(f"{key}.start.also_at[{j}]", f"{name!r} is the family's own singularity")
        if name in s.also_at[:j]:
            bad(f"{key}.start.also_at[{j}]", f"{name!r} is listed twice")
    if s.match_posture and (f.singularity == "elbow" or "elbow" in s.also_at):
        bad(f"{key}.start.match_posture", "is for Type 2 families off the elbow lock")
    if m.kind not in MOTION_KINDS:
        bad(f"{key}.motion.kind", f"must be one of {list(MOTION_KINDS)}, got {m.kind!r}")
    if m.kind == "cross" and f.singularity == "elbow":
        bad(
            f"{key}.motion.kind",
            "the elbow lock bounds the workspace and cannot be crossed in task space; "
            "cross it with a joint-space line family",
        )
    if m.kind in ("enter", "cross"):
        # Both go from the start to a pose set by its measure: a start on the lock
        # would not move.
        if s.exact:
            bad(f"{key}.start.exact", f"a motion of kind {m.kind!r} needs starts off the lock: 0")
        if not s.measure[0] > 0:
            bad(f"{key}.start.measure", f"a motion of kind {m.kind!r} needs min > 0")
    if m.kind == "overreach":
        if f.singularity != "elbow":
            bad(f"{key}.motion.kind", "overreach goes beyond full reach: elbow families only")
        if not m.distance[0] > 0:
            bad(
                f"{key}.motion.distance", f"an overreach's excess needs min > 0 m, got {m.distance}"
            )


def _validate_grids(bad: Complain, key: str, f: Family, names) -> None:
    gain_names = [g.name for g in dataclasses.fields(ControllerGains)]
    for j, g in enumerate(f.gains):
        for k in g:
            if k not in gain_names:
                bad(f"{key}.gains[{j}].{k}", f"unknown gain; known: {gain_names}")
        try:
            dataclasses.replace(ControllerGains(), **g).validate()
        except ValueError as e:
            bad(f"{key}.gains[{j}]", str(e))
    for j, eps in enumerate(f.epsilons):
        for k, val in eps.items():
            if k not in names:
                bad(f"{key}.epsilons[{j}].{k}", f"unknown singularity; known: {list(names)}")
            if not (math.isfinite(val) and val > 0):
                bad(f"{key}.epsilons[{j}].{k}", f"must be > 0, got {val}")


def _check_range(bad: Complain, key: str, values, lo: float, hi: float, *, open_hi=False):
    if len(values) != 2 or not all(math.isfinite(x) for x in values):
        bad(key, f"needs [min, max] (2 finite values), got {values}")
    ok_hi = values[1] < hi if open_hi else values[1] <= hi
    if not (lo <= values[0] <= values[1] and ok_hi):
        bound = "" if not math.isfinite(hi) else f" {'<' if open_hi else '<='} {hi:g}"
        lower = "" if not math.isfinite(lo) else f"{lo:g} <= "
        bad(key, f"needs {lower}min <= max{bound}, got {values}")


def known_controllers() -> typing.List[str]:
    """Sorted controller kinds of :data:`~drake_singular.scenarios.controllers.CONTROLLERS`."""
    from drake_singular.scenarios.controllers import CONTROLLERS

    return sorted(CONTROLLERS)


def sweeps_dir() -> Path:
    """The folder of the built-in sweep specs."""
    return Path(str(resources.files("drake_singular.experiments.sweep") / "data"))


def load_sweep_spec(
    name_or_path: typing.Union[str, Path], *, check_controllers: bool = True
) -> SweepSpec:
    """A built-in sweep by name (``puma_all``) or a sweep YAML file by path.

    Raises:
        FileNotFoundError: no such file.
        UnknownNameError: no built-in sweep of that name.
        ScenarioError: unknown key, wrong type or impossible value; the message names
            the file and the key (``families[1].motion.distance``).
    """
    path = _spec_path(str(name_or_path))
    import yaml
    from pydrake.common.yaml import yaml_load_typed

    try:
        raw = yaml.load(path.read_text(), Loader=_unique_key_loader())
    except _DuplicateKey as e:
        raise ScenarioError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path}: a sweep spec is a mapping of keys, got {type(raw).__name__}")
    # yaml_load_typed names an unknown key but not where it is; find it with its path.
    _check_keys(raw, SweepSpec, "", path)
    try:
        spec = yaml_load_typed(schema=SweepSpec, filename=str(path))
    except (RuntimeError, ValueError, TypeError, AssertionError) as e:
        raise ScenarioError(f"{path}: {e}") from None
    return spec.validate(where=str(path), check_controllers=check_controllers)


def _spec_path(text: str) -> Path:
    if text.endswith((".yaml", ".yml")) or "/" in text or os.sep in text:
        path = Path(text)
    else:
        path = sweeps_dir() / f"{text}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in sweeps_dir().glob("*.yaml"))
            raise UnknownNameError("sweep", text, known)
    if not path.is_file():
        raise FileNotFoundError(f"sweep spec not found: {path}")
    return path


class _DuplicateKey(ValueError):
    pass


def _unique_key_loader():
    import yaml

    class Loader(yaml.SafeLoader):
        """SafeLoader that rejects a key given twice in one mapping (YAML keeps the last)."""

    def construct_mapping(loader, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = loader.construct_object(key_node, deep=deep)
            if key in seen:
                raise _DuplicateKey(
                    f"line {key_node.start_mark.line + 1}: key '{key}' appears twice in one mapping"
                )
            seen.add(key)
        return loader.construct_mapping(node, deep=deep)

    Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, construct_mapping)
    return Loader


def _check_keys(node, schema, key: str, path: Path) -> None:
    """Raises ScenarioError for the first mapping key in ``node`` that ``schema`` lacks."""
    origin = typing.get_origin(schema)
    args = typing.get_args(schema)
    if origin is typing.Union:
        inner = [a for a in args if a is not type(None)]
        if node is not None and len(inner) == 1:
            _check_keys(node, inner[0], key, path)
    elif origin in (list, typing.List) and isinstance(node, list):
        for i, item in enumerate(node):
            _check_keys(item, args[0], f"{key}[{i}]", path)
    elif origin in (dict, typing.Dict) and isinstance(node, dict) and len(args) == 2:
        for k, item in node.items():
            _check_keys(item, args[1], f"{key}.{k}" if key else str(k), path)
    elif dataclasses.is_dataclass(schema) and isinstance(node, dict):
        hints = typing.get_type_hints(schema)
        for k, item in node.items():
            sub = f"{key}.{k}" if key else str(k)
            if k not in hints:
                raise ScenarioError(f"{path}: key '{sub}': unknown key; known: {sorted(hints)}")
            _check_keys(item, hints[k], sub, path)
