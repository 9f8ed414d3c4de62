"""Scenarios: dataclasses loadable from YAML with Drake's ``yaml_load_typed``.

The built-in scenarios are the YAML files of this package (``list_scenarios()``).
A scenario file holds one :class:`Scenario` (its keys at the top level).

Example (``my.yaml``)::

    name: my_line
    description: wrist centre 10 cm up, orientation held
    robot: puma560
    q0: [0.0, 0.4, -1.2, 0.0, 0.6, 0.0]
    waypoints:
      - {time: 2.0, offset: [0.0, 0.0, 0.10]}
    duration: 3.0
"""

# No `from __future__ import annotations`: yaml_load_typed reads the annotations.
import dataclasses
import math
import typing
from importlib import resources
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_load, yaml_load_typed

from drake_singular.errors import ScenarioError, UnknownNameError
from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.laws.rate import DEFAULT_TORQUE_RATE
from drake_singular.robots import ROBOTS as _ROBOT_SPECS
from drake_singular.singularities import ROTATIONAL, TRANSLATIONAL


def _resolve_field_types(cls) -> None:
    # yaml_load_typed reads each field's `type`; strategy.py postpones annotations, so
    # ControllerGains' types are the strings "float" and a `gains:` mapping fails with
    # a bare AssertionError. Resolve them to the real types once.
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if isinstance(f.type, str):
            f.type = hints[f.name]


_resolve_field_types(ControllerGains)


@dataclasses.dataclass
class Waypoint:
    """A desired pose of the operational point at ``time`` (s).

    The pose is the start pose of the operational point moved by, in order:
    ``offset`` (m, in W); ``distance`` (m) along the start direction of the
    translational singularity named ``along`` (``distance: .nan`` with
    ``until_singular: true`` moves to where that singularity's measure vanishes);
    a rotation of ``angle`` (rad) about the start direction of the rotational
    singularity named ``rotate_about`` (or about W axis ``axis`` if given).
    ``position`` (m) and ``rpy`` (rad), if given, replace the position / orientation.
    """

    time: float = 1.0
    offset: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    along: typing.Optional[str] = None
    distance: float = 0.0
    until_singular: bool = False
    rotate_about: typing.Optional[str] = None
    # Optional[list[float]], not Optional[typing.List[float]]: drake 1.51's
    # yaml_load_typed instantiates typing.List() for the latter and fails.
    axis: typing.Optional[list[float]] = None
    angle: float = 0.0
    position: typing.Optional[list[float]] = None
    rpy: typing.Optional[list[float]] = None


@dataclasses.dataclass
class JointWaypoint:
    """A joint configuration ``q`` (rad) the desired motion passes through at ``time`` (s):
    the desired pose is the forward kinematics of the joint path (minimum-jerk in q between
    joint waypoints), so the motion is feasible by construction — e.g. a joint-space line
    through a singular configuration."""

    time: float = 1.0
    q: typing.List[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Criteria:
    """Acceptance criteria of a scenario (SI units). A check is skipped when None."""

    max_orthogonal_error_m: typing.Optional[float] = 0.002
    max_orientation_error_rad: typing.Optional[float] = 0.01
    final_position_error_m: typing.Optional[float] = 0.001
    final_orientation_error_rad: typing.Optional[float] = 0.005
    max_joint_speed_rad_s: typing.Optional[float] = 3.0
    max_torque_ratio: typing.Optional[float] = 1.0
    max_torque_step_ratio: typing.Optional[float] = 0.05
    # no joint closer than this to a finite position limit (rad; 0.5°)
    min_limit_distance_rad: typing.Optional[float] = 0.008726646259971648
    # max |q̇ᵢ| / velocity limitᵢ (the plant's, 3 rad/s where it has none)
    max_joint_speed_ratio: typing.Optional[float] = 1.0
    leave_all: bool = False  # every singularity inactive at the end
    final_abs_measure: typing.Dict[str, float] = dataclasses.field(default_factory=dict)
    final_sign_matches_posture: typing.List[str] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class Scenario:
    """A scripted simulation: plant + controller + trajectory source + loggers.

    Attributes:
        name, description: for listings and titles.
        robot: ``puma560`` or ``planar_3r``.
        q0: initial joint positions (rad); v0 = 0.
        snap_to: singularities to start *exactly* at (the PUMA's analytic model moves
            q0 to the nearest configuration where those measures are 0).
        waypoints: desired poses with times; the trajectory is cubic in position
            and orientation with zero velocity at both ends of each segment.
        joint_waypoints: instead of ``waypoints``, joint configurations with times; the
            desired pose follows their forward kinematics (:class:`JointWaypoint`).
        singularity_model: ``default`` (the robot's: the PUMA's analytic model) or
            ``numeric`` (the generic SVD model, for any arm).
        duration: simulated time (s), at least the last waypoint's time.
        posture: ``up`` or ``down`` (PUMA elbow), or ``+``/``-`` — the sign of Type 1
            measures when leaving sᵢ = 0.
        gains: controller gains; ``epsilons``: name → εᵢ overrides.
        time_step: plant time step = control period (s).
        friction, payload_kg, q_noise_rad, v_noise_rad_s, torque_limit_scale: model
            error and faults of the simulated plant only (the controller's model is
            the nominal one).
        joint_limits: the controller holds joints off their position limits (buffer
            ``joint_limit_buffer`` rad); velocity_limits: it scales the commanded task
            speed to the joint velocity limits (the plant's, 3 rad/s where none).
        torque_rate_limit: the controller's bound on each joint's torque rate, in its
            effort limit per second (1/s; null: off), as SingularityController's.
        posture_task: ``auto`` (a null-space posture level where the arm is redundant),
            ``on`` or ``off``; nominal_posture: its target (rad; empty: the start posture).
        criteria: acceptance criteria.
    """

    name: str = "custom"
    description: str = ""
    robot: str = "puma560"
    q0: typing.List[float] = dataclasses.field(default_factory=list)
    snap_to: typing.List[str] = dataclasses.field(default_factory=list)
    waypoints: typing.List[Waypoint] = dataclasses.field(default_factory=list)
    joint_waypoints: typing.List[JointWaypoint] = dataclasses.field(default_factory=list)
    duration: float = 3.0
    posture: str = "up"
    gains: ControllerGains = dataclasses.field(default_factory=ControllerGains)
    epsilons: typing.Dict[str, float] = dataclasses.field(default_factory=dict)
    time_step: float = 1e-3
    friction: bool = False
    payload_kg: float = 0.0
    q_noise_rad: float = 0.0
    v_noise_rad_s: float = 0.0
    torque_limit_scale: float = 1.0
    seed: int = 0
    singularity_model: str = "default"
    joint_limits: bool = True
    joint_limit_buffer: float = 0.08726646259971647
    velocity_limits: bool = True
    torque_rate_limit: typing.Optional[float] = DEFAULT_TORQUE_RATE
    posture_task: str = "auto"
    nominal_posture: typing.List[float] = dataclasses.field(default_factory=list)
    criteria: Criteria = dataclasses.field(default_factory=Criteria)

    def validate(self, where: str = "scenario") -> "Scenario":
        """Raises ScenarioError naming the key (and ``where``, e.g. the file) if impossible.

        Checked in this order (the first problem is reported): robot and q0, duration,
        time step, posture, snap_to, waypoints, plant faults, εᵢ, criteria, gains.
        """

        def bad(key, msg) -> typing.NoReturn:
            raise ScenarioError(f"{where}: key '{key}': {msg}")

        if self.robot not in _ROBOT_SPECS:
            bad("robot", f"unknown robot {self.robot!r}; known: {list(_ROBOT_SPECS)}")
        n = _ROBOT_SPECS[self.robot].num_joints
        if len(self.q0) != n:
            bad("q0", f"{self.robot} has {n} joints, got {len(self.q0)} values")
        if not all(math.isfinite(x) for x in self.q0):
            bad("q0", f"values must be finite, got {self.q0}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            bad("duration", f"must be > 0 s, got {self.duration}")
        if not (math.isfinite(self.time_step) and 0 < self.time_step <= 0.01):
            bad("time_step", f"must be in (0, 0.01] s, got {self.time_step}")
        if self.posture not in ("up", "down", "+", "-"):
            bad("posture", f"must be up, down, + or -, got {self.posture!r}")
        # the singularities a scenario may name (snap_to, along, rotate_about, epsilons,
        # criteria), with their kind (the planar 3R's numeric model has no fixed names)
        named = dict(_ROBOT_SPECS[self.robot].singularity_kinds)
        for i, name in enumerate(self.snap_to):
            if name not in named:
                bad(
                    f"snap_to[{i}]",
                    f"{self.robot} has no singularity {name!r} to snap to; known: {list(named)}",
                )
        last = 0.0
        for i, w in enumerate(self.waypoints):
            _check_waypoint(bad, self.robot, named, f"waypoints[{i}]", w, last)
            last = w.time
        if self.joint_waypoints and self.waypoints:
            bad("joint_waypoints", "give waypoints or joint_waypoints, not both")
        for i, jw in enumerate(self.joint_waypoints):
            key = f"joint_waypoints[{i}]"
            if not (math.isfinite(jw.time) and jw.time > last):
                bad(f"{key}.time", f"times must increase from > 0, got {jw.time} after {last}")
            if len(jw.q) != n or not all(math.isfinite(x) for x in jw.q):
                bad(f"{key}.q", f"needs {n} finite values (rad), got {jw.q}")
            last = jw.time
        if (self.waypoints or self.joint_waypoints) and self.duration < last:
            bad("duration", f"{self.duration} s is before the last waypoint ({last} s)")
        _check_faults_and_epsilons(bad, self, named)
        _check_joint_space(bad, self, n)
        _check_criteria(bad, self.robot, named, self.criteria)
        try:
            self.gains.validate()
        except ValueError as e:
            bad("gains", str(e))
        return self


def _check_waypoint(bad, robot: str, named: dict, key: str, w: Waypoint, last: float) -> None:
    """Waypoint ``key`` (after one at ``last`` s) of a scenario of ``robot``."""
    translational = [k for k, kind in named.items() if kind == TRANSLATIONAL]
    rotational = [k for k, kind in named.items() if kind == ROTATIONAL]
    if not (math.isfinite(w.time) and w.time > last):
        bad(f"{key}.time", f"times must increase from > 0, got {w.time} after {last}")
    if len(w.offset) != 3:
        bad(f"{key}.offset", f"needs 3 values (m), got {w.offset}")
    for k3 in ("position", "rpy", "axis"):
        val = getattr(w, k3)
        if val is not None and (len(val) != 3 or not all(math.isfinite(x) for x in val)):
            bad(f"{key}.{k3}", f"needs 3 finite values, got {val}")
    if w.until_singular and w.along is None:
        bad(f"{key}.until_singular", "needs 'along' (the singularity to move to)")
    if w.along is not None and w.along not in translational:
        bad(
            f"{key}.along",
            f"{w.along!r} is not a translational singularity of {robot}; known: {translational}",
        )
    if w.until_singular and w.along != "elbow":
        bad(f"{key}.until_singular", f"supported for along: elbow only, got {w.along!r}")
    if w.rotate_about is not None and w.axis is None and w.rotate_about not in rotational:
        bad(
            f"{key}.rotate_about",
            f"{w.rotate_about!r} is not a rotational singularity of {robot}; known: {rotational}",
        )
    if w.axis is not None and not math.hypot(*w.axis) > 1e-9:
        bad(f"{key}.axis", f"must be a non-zero vector, got {w.axis}")
    for k1 in ("distance", "angle"):
        if not math.isfinite(getattr(w, k1)):
            bad(f"{key}.{k1}", f"must be finite, got {getattr(w, k1)}")


def _check_faults_and_epsilons(bad, scenario: Scenario, named: dict) -> None:
    for k1 in ("payload_kg", "q_noise_rad", "v_noise_rad_s"):
        val = getattr(scenario, k1)
        if not (math.isfinite(val) and val >= 0):
            bad(k1, f"must be >= 0, got {val}")
    scale = scenario.torque_limit_scale
    if not (math.isfinite(scale) and scale > 0):
        bad("torque_limit_scale", f"must be > 0, got {scale}")
    for key, val in scenario.epsilons.items():
        if key not in named:
            bad(
                f"epsilons.{key}",
                f"{scenario.robot} has no singularity {key!r} with an "
                f"epsilon to set; known: {list(named)}",
            )
        if not (math.isfinite(val) and val > 0):
            bad(f"epsilons.{key}", f"must be > 0, got {val}")


def _check_joint_space(bad, scenario: Scenario, n: int) -> None:
    if scenario.singularity_model not in ("default", "numeric"):
        bad(
            "singularity_model",
            f"must be default or numeric, got {scenario.singularity_model!r}",
        )
    if scenario.singularity_model == "numeric":
        if scenario.epsilons:
            bad("epsilons", "names singularities of the robot's default model, not the numeric one")
    buf = scenario.joint_limit_buffer
    if not (math.isfinite(buf) and buf > 0):
        bad("joint_limit_buffer", f"must be > 0 (rad), got {buf}")
    rate = scenario.torque_rate_limit
    if rate is not None and not (math.isfinite(rate) and rate > 0):
        bad("torque_rate_limit", f"must be > 0 (effort limits per second) or null, got {rate}")
    if scenario.posture_task not in ("auto", "on", "off"):
        bad("posture_task", f"must be auto, on or off, got {scenario.posture_task!r}")
    q = scenario.nominal_posture
    if q and len(q) != n:
        bad("nominal_posture", f"{scenario.robot} has {n} joints, got {len(q)} values")
    if not all(math.isfinite(x) for x in q):
        bad("nominal_posture", f"values must be finite, got {q}")


def _check_criteria(bad, robot: str, named: dict, c: Criteria) -> None:
    for f in dataclasses.fields(Criteria):
        val = getattr(c, f.name)
        if isinstance(val, float) and not val >= 0:
            bad(f"criteria.{f.name}", f"must be >= 0 or null, got {val}")
    for key, val in c.final_abs_measure.items():
        if key not in named or not val >= 0:
            bad(
                f"criteria.final_abs_measure.{key}",
                f"needs a singularity of {robot} ({list(named)}) and a bound >= 0",
            )
    for i, key in enumerate(c.final_sign_matches_posture):
        if key not in named:
            bad(
                f"criteria.final_sign_matches_posture[{i}]",
                f"{robot} has no singularity {key!r}; known: {list(named)}",
            )


def scenarios_dir() -> Path:
    """The folder of the built-in scenario files."""
    return Path(str(resources.files("drake_singular.scenarios") / "data"))


def list_scenarios() -> "dict[str, str]":
    """Built-in scenario name → one-line description."""
    out = {}
    for path in sorted(scenarios_dir().glob("*.yaml")):
        out[path.stem] = load_scenario_file(path).description
    return out


def load_scenario_file(path: typing.Union[str, Path]) -> Scenario:
    """Loads and validates a scenario YAML file; errors name the file and the key."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"scenario file not found: {path}")
    try:
        raw = yaml_load(filename=str(path))
    except yaml.YAMLError as e:
        raise ScenarioError(f"{path}: not valid YAML: {e}") from None
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path))
    except Exception as e:  # Drake raises RuntimeError, TypeError, AssertionError, ...
        key = _first_bad_key(raw)
        where = f"{path}: key '{key}'" if key else f"{path}"
        raise ScenarioError(f"{where}: {type(e).__name__}: {e}") from None
    return scenario.validate(where=str(path))


def _first_bad_key(raw) -> "str | None":
    """The dotted key of the first entry of ``raw`` that does not fit the Scenario schema.

    yaml_load_typed's messages do not always say where (``could not convert string to
    float: 'abc'``): load each top-level entry, then each item or sub-key, on its own.
    """

    def fits(tree) -> bool:
        try:
            yaml_load_typed(schema=Scenario, data=yaml.safe_dump(tree))
        except Exception:
            return False
        return True

    if not isinstance(raw, dict):
        return None
    for key, val in raw.items():
        if fits({key: val}):
            continue
        if isinstance(val, list):
            for i, item in enumerate(val):
                if fits({key: [item]}):
                    continue
                for sub, x in item.items() if isinstance(item, dict) else ():
                    if not fits({key: [{sub: x}]}):
                        return f"{key}[{i}].{sub}"
                return f"{key}[{i}]"
        elif isinstance(val, dict):
            for sub, x in val.items():
                if not fits({key: {sub: x}}):
                    return f"{key}.{sub}"
        return str(key)
    return None


def load_scenario(name_or_path: typing.Union[str, Path, Scenario]) -> Scenario:
    """A built-in scenario by name, or a scenario file by path (a Scenario is validated).

    Raises:
        UnknownNameError: no built-in scenario of that name.
        FileNotFoundError: no such file.
        ScenarioError: an invalid scenario (the message names the file and the key).
    """
    if isinstance(name_or_path, Scenario):
        return name_or_path.validate()
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text:
        return load_scenario_file(text)
    path = scenarios_dir() / f"{text}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in scenarios_dir().glob("*.yaml"))
        raise UnknownNameError("scenario", text, known)
    return load_scenario_file(path)
