"""Expanding a sweep spec into its cases: deterministic random starts, motions and grids.

Sampling of start ``k`` of a family (its own stream, ``numpy.random.default_rng([seed,
crc32(family name), k])``, so adding samples or families never changes the others):

- q = ``start.q0`` (default :data:`DEFAULT_START_Q0`) + U(±``start.jitter_rad``) on every
  joint, moved to the nearest configuration where sᵢ = 0 (the scenario's ``snap_to``);
- the first ``start.exact`` samples start there exactly (the case's scenario has
  ``snap_to: [singularity]``); the others are moved off it, by the minimum-norm
  joint-space Newton step on sᵢ(q), to |sᵢ| ~ U(``start.measure``) (m for elbow and
  overhead, |sin q5| for the wrist), on the side of the posture for the Type 1 elbow and
  on a random side for Type 2;
- the motion: with u the singularity's direction at the start (W) and w a random unit
  vector normal to it, the direction is cos θ u + sin θ w with θ ~ U(``motion.angle_deg``).
  Translational singularities (elbow, overhead): the wrist centre moves by ``distance`` m
  ~ U(``motion.distance``) along it, orientation held. Rotational (wrist): the hand turns
  by ``distance`` rad about it, wrist centre held. The motion ends at
  ``motion.move_fraction`` of the case's duration (min-jerk timing), then holds;
- ``start.also_at``: the start is snapped onto those singularities too, and a moved start
  keeps them at 0 (minimum-norm Newton steps on the stacked measures);
- other ``motion.kind`` s: ``enter`` ends at the lock (the elbow: along the direction
  until the reach sphere |p − o1| = R; overhead and wrist: the pose of the start snapped
  onto its locks), ``cross`` goes to the pose where the start's measure is mirrored, and
  ``overreach`` goes ``distance`` m beyond the reach sphere and back to the start;
- ``motion.speed``: a mean speed ~ U(speed), drawn after every other draw (so specs
  without speeds expand as before); the move (each leg) then takes path / speed, at least
  ``motion.min_move_s``, and the case lasts the move plus ``motion.settle_s``.

The case id is the first 16 hex digits of the SHA-256 of the case's controller and
scenario (floats rounded to 12 significant digits, so it does not depend on the last
bit of a Newton step), so an output file can be resumed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import zlib
from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform

from drake_singular.errors import ConfigurationError, ScenarioError
from drake_singular.experiments.sweep.spec import Family, SweepSpec
from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.robots import elbow_posture_sign, get_robot
from drake_singular.scenarios import JointWaypoint, Scenario, Waypoint
from drake_singular.singularities.puma560 import Puma560Singularities

#: Starts used when a family gives no ``start.q0`` (rad): regular poses near each
#: singularity; the sampler snaps them onto it.
DEFAULT_START_Q0 = {
    "elbow": [0.0, 0.3, -1.52, 0.0, 0.6, 0.0],
    "overhead": [0.0, 1.06, -0.5, 0.0, 0.6, 0.0],
    "wrist": [0.0, 0.5, -1.0, 0.3, 0.0, 0.0],
}


@dataclasses.dataclass
class Case:
    """One run of a sweep: a scenario, a controller kind, a stable id, its parameters.

    ``params`` is the JSON-able description written into the case's row (family,
    sample, singularity, start measure, motion, grid values, controller).
    """

    index: int
    case_id: str
    controller: str
    scenario: Scenario
    params: dict


def case_id_of(controller: str, scenario: Scenario) -> str:
    """16 hex digits of SHA-256 over the controller and the scenario (12 significant digits)."""
    doc = {"controller": controller, "scenario": dataclasses.asdict(scenario)}
    doc["scenario"].pop("description", None)
    text = json.dumps(_rounded(doc), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _rounded(x):
    if isinstance(x, dict):
        return {str(k): _rounded(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_rounded(v) for v in x]
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, (int, np.integer)):
        return int(x)
    x = float(x)
    if not math.isfinite(x):
        return repr(x)
    return float(f"{x:.12g}") + 0.0  # + 0.0: -0.0 → 0.0


def expand_cases(spec: SweepSpec, *, controllers: list[str] | None = None) -> list[Case]:
    """The spec's cases in a deterministic order (see the module docstring).

    Order: families, then samples, postures, durations, gains, εᵢ, and the controllers
    innermost (so ``--limit`` keeps whole comparisons). The first ``compare_samples``
    samples of a family run the spec's ``baselines`` too. ``controllers``, if given,
    replaces every family's controller list (and the baselines).

    Raises:
        ConfigurationError: a start cannot be moved to its sampled measure.
        ScenarioError: two cases are the same scenario and controller.
    """
    sampler = _Sampler()
    cases: list[Case] = []
    ids: dict[str, str] = {}
    for fi, family in enumerate(spec.families):
        kinds = list(controllers or family.controllers or spec.controllers)
        compared = kinds + [b for b in spec.baselines if b not in kinds]
        for scenario, params in _family_scenarios(sampler, spec, fi, family):
            if not controllers and params["sample"] < family.compare_samples:
                kinds_k = compared
            else:
                kinds_k = kinds
            for kind in kinds_k:
                cid = case_id_of(kind, scenario)
                if cid in ids:
                    raise ScenarioError(
                        f"{scenario.name} ({kind}) repeats case {ids[cid]} "
                        "(same scenario and controller twice in the spec)"
                    )
                ids[cid] = f"{scenario.name} ({kind})"
                params_k = dict(params, controller=kind)
                cases.append(Case(len(cases), cid, kind, scenario, params_k))
    return cases


class _Draws(NamedTuple):
    """The random draws of one sample, all made for every sample so streams line up."""

    jitter: np.ndarray  # rad, 6
    magnitude: float  # |s| of a moved start
    side: float  # ±1, the side of a Type 2 start
    distance: float  # m or rad, the motion
    theta: float  # rad, angle of the motion to u
    phi: float  # rad, azimuth of the normal part of the motion
    noise_seed: int
    speed: float  # m/s or rad/s, the motion's mean speed (nan: timed by the duration)


def _draws(spec: SweepSpec, family: Family, k: int) -> _Draws:
    rng = np.random.default_rng([spec.seed, zlib.crc32(family.name.encode()), k])
    jitter = rng.uniform(-1.0, 1.0, 6) * family.start.jitter_rad
    magnitude = rng.uniform(*family.start.measure)
    side = 1.0 if rng.random() < 0.5 else -1.0
    distance = rng.uniform(*family.motion.distance)
    theta = math.radians(rng.uniform(*family.motion.angle_deg))
    phi = rng.uniform(0.0, 2.0 * math.pi)
    noise_seed = int(rng.integers(2**31 - 1))
    # Drawn last, so that the draws above are those of a spec without speeds.
    u = rng.random()
    lo, hi = family.motion.speed or (math.nan, math.nan)
    return _Draws(jitter, magnitude, side, distance, theta, phi, noise_seed, lo + u * (hi - lo))


class _Sample(NamedTuple):
    """One random start of a family: its index, draws and whether it starts exactly on."""

    spec: SweepSpec
    family: Family
    k: int
    draws: _Draws
    exact: bool
    where: str  # for error messages: "families[i] (name) sample k"


class _Start(NamedTuple):
    """A sample's start for one posture: where the arm is, what the scenario says."""

    q_start: np.ndarray  # rad, the configuration the run starts at
    q0: np.ndarray  # rad, the scenario's q0 (before its snap_to)
    snap: list[str]  # the scenario's snap_to
    measure: float  # s at q_start (m, or |sin q5|)
    direction: np.ndarray  # unit 3-vector in W, the motion's direction
    rotational: bool  # the motion turns the hand about direction (else moves along it)
    type: int  # the singularity's type (1 or 2)
    q_target: np.ndarray | None  # rad, where an enter or cross motion goes (else None)
    axis: np.ndarray  # unit 3-vector in W, the singular direction u at the start


class _Sampler:
    """The PUMA control plant and analytic model the expansion evaluates starts with."""

    def __init__(self):
        robot = get_robot("puma560")
        self.plant = robot.make_plant()
        self.context = self.plant.CreateDefaultContext()
        self.frame = robot.operational_frame(self.plant)
        self.model = Puma560Singularities(self.plant)
        sings = self._analyze(np.zeros(6))
        self.types = {s.name: s.type for s in sings}
        self.kinds = {s.name: s.kind for s in sings}

    def _analyze(self, q):
        self.plant.SetPositions(self.context, q)
        return self.model.analyze(self.plant, self.context, np.zeros(6))

    def snap(self, q, names) -> np.ndarray:
        """q moved to the nearest configuration where the named measures are 0."""
        return self.model.snap_to(q, names)

    def move(self, q, name: str, target: float, keep, where: str) -> np.ndarray:
        """q (rad) moved until s_name = ``target`` with the measures in ``keep`` held at 0:
        the analytic model's own Newton steps when ``keep`` is empty, else minimum-norm
        Newton steps on the stacked measures, then snapped onto ``keep`` exactly."""
        if not keep:
            return self.model.move_measure(q, name, target, where=where)
        names = self.model.names
        rows = [names.index(name)] + [names.index(k) for k in keep]
        goal = np.array([target] + [0.0] * len(keep))
        x = np.array(q, float)
        for _ in range(50):
            f = self.model.factors(x)
            r = f.measure[rows] - goal
            if np.max(np.abs(r)) < 1e-13:
                return self.snap(x, keep)
            x = x - np.linalg.lstsq(f.gradient[rows], r, rcond=None)[0]
        raise ConfigurationError(
            f"{where}: cannot move the start to s_{name} = {target:.6g} with "
            f"{list(keep)} held at 0 (start.measure out of reach?)"
        )

    def posture_side(self, q, posture: str, names) -> np.ndarray:
        """q (rad) on the elbow side of ``posture``: as it is, or with q3 mirrored about
        the nearest elbow root (s_e → −s_e) and snapped back onto ``names``."""
        s_e = float(self.model.factors(np.asarray(q, float)).measure[0])
        if s_e * elbow_posture_sign(posture) > 0:
            return np.asarray(q, float)
        root = math.atan2(-self.model.d4, self.model.a3)
        root = min((root + k * math.pi for k in range(-2, 3)), key=lambda r: abs(r - q[2]))
        mirrored = np.array(q, float)
        mirrored[2] = 2.0 * root - mirrored[2]
        return self.snap(mirrored, names)

    def pose(self, q) -> RigidTransform:
        """The operational frame's pose (the wrist centre and the hand) at q (rad)."""
        self.plant.SetPositions(self.context, q)
        return self.plant.CalcRelativeTransform(self.context, self.plant.world_frame(), self.frame)

    def start(self, sample: _Sample, posture: str, q_near, q_on) -> _Start:
        """The start of ``sample`` for ``posture``, from its jittered and snapped q (rad)."""
        family, name, d = sample.family, sample.family.singularity, sample.draws
        locks = list(family.start.also_at)
        if family.start.match_posture:
            q_on = self.posture_side(q_on, posture, [name, *locks])
            q_near = q_on
        if sample.exact:
            q_start, q0, snap = q_on, q_near, [name, *locks]
        else:
            sign = elbow_posture_sign(posture) if self.types[name] == 1 else d.side
            target = sign * d.magnitude
            q_start = self.move(q_on, name, target, locks, sample.where)
            q0, snap = q_start, locks
        sing = {s.name: s for s in self._analyze(q_start)}[name]
        u = sing.axis
        ref = np.asarray(family.motion.reference, float) if family.motion.reference else u
        ref = ref / np.linalg.norm(ref)
        a, b = _normal_basis(ref)
        direction = math.cos(d.theta) * ref + math.sin(d.theta) * (
            math.cos(d.phi) * a + math.sin(d.phi) * b
        )
        rotational = sing.kind == "rotational"
        measure = float(sing.measure)
        q_target = None
        if family.motion.kind == "enter" and self.types[name] == 2:
            q_target = self.snap(q_start, [name, *locks])
        elif family.motion.kind == "cross":
            q_target = self.move(q_start, name, -measure, locks, sample.where)
        return _Start(
            q_start, q0, snap, measure, direction, rotational, self.types[name], q_target, u
        )


def _family_scenarios(
    sampler: _Sampler, spec: SweepSpec, fi: int, family: Family
) -> Iterator[tuple[Scenario, dict]]:
    """(scenario, params) of every sample × posture × duration × gains × εᵢ of a family."""
    if family.line is not None:
        yield from _line_scenarios(spec, fi, family)
        return
    name = family.singularity
    for k in range(family.samples):
        d = _draws(spec, family, k)
        where = f"families[{fi}] ({family.name}) sample {k}"
        sample = _Sample(spec, family, k, d, k < family.start.exact, where)
        q_near = np.asarray(family.start.q0 or DEFAULT_START_Q0[name], float) + d.jitter
        q_on = sampler.snap(q_near, [name, *family.start.also_at])
        for posture in family.postures:
            start = sampler.start(sample, posture, q_near, q_on)
            grid = itertools.product(
                family.durations, enumerate(family.gains), enumerate(family.epsilons)
            )
            for duration, (gi, gains), (ei, eps) in grid:
                epsilon = eps.get(name, sampler.model.DEFAULT_EPSILONS[name])
                motion = _motion(sampler, sample, start, duration)
                scenario = _scenario(sample, start, posture, motion, gains, eps)
                params = _params(sample, start, scenario, motion, (gi, gains), (ei, eps), epsilon)
                yield scenario, params


def _line_scenarios(spec: SweepSpec, fi: int, family: Family) -> Iterator[tuple[Scenario, dict]]:
    """(scenario, params) of every sample × duration × gains of a joint-line family (see
    :class:`~drake_singular.experiments.sweep.spec.JointLine`)."""
    line = family.line
    assert line is not None
    q_s0 = np.asarray(line.q_singular, float)
    d = np.asarray(line.direction, float)
    d = d / np.linalg.norm(d)
    for k in range(family.samples):
        rng = np.random.default_rng([spec.seed, zlib.crc32(family.name.encode()), k])
        jitter = rng.uniform(-1.0, 1.0, q_s0.shape[0]) * line.jitter_rad
        h = float(rng.uniform(*line.half_width_rad))
        f = 0.0 if k < line.exact else float(rng.uniform(*line.start_fraction))
        noise_seed = int(rng.integers(2**31 - 1))
        q_s = q_s0.copy()
        q_s[list(line.jitter_joints)] += jitter[list(line.jitter_joints)]
        q_a, q_b = q_s + f * h * d, q_s + h * d
        where = f"families[{fi}] ({family.name}) sample {k}"
        for duration, (gi, gains) in itertools.product(family.durations, enumerate(family.gains)):
            t_move = family.motion.move_fraction * duration
            scenario = dataclasses.replace(
                family.base,
                name=f"{spec.name}.{family.name}.{k}",
                description=f"sweep {spec.name}, family {family.name}, sample {k}",
                q0=[float(x) for x in q_a],
                joint_waypoints=[JointWaypoint(time=t_move, q=[float(x) for x in q_b])],
                duration=float(duration),
                gains=dataclasses.replace(ControllerGains(), **gains),
                seed=noise_seed,
            ).validate(where=where)
            yield (
                scenario,
                {
                    "spec": spec.name,
                    "family": family.name,
                    "sample": k,
                    "singularity": family.singularity,
                    "singularity_type": 0,  # not known before the run: the model decides
                    "robot": scenario.robot,
                    "singularity_model": scenario.singularity_model,
                    "start_exact": k < line.exact,
                    # the start's joint-space distance from q_s along the line (rad); the
                    # sampled-start families' |sᵢ(q0)| has the same role in the report
                    "start_distance": abs(f) * h,
                    "start_fraction": f,
                    "line_half_width_rad": h,
                    "line_joint_speed_rad_s": (1.0 - f) * h / t_move,
                    "motion_kind": "joint_line",
                    "duration": float(duration),
                    "move_time": float(t_move),
                    "posture": scenario.posture,
                    "gains": dict(gains),
                    "gains_index": gi,
                    "epsilons": {},
                    "epsilons_index": 0,
                    "q_start": [float(x) for x in q_a],
                    "q_singular": [float(x) for x in q_s],
                },
            )


class _Motion(NamedTuple):
    """A case's commanded motion: its waypoints and duration, and what the row says."""

    waypoints: list[Waypoint]
    duration: float  # s
    path: float  # m (translational) or rad (rotational) of one leg
    direction: np.ndarray  # unit 3-vector in W: of the translation, or the turn's axis
    leg_time: float  # s, the time of one leg (the move; half an over-reach)


def _motion(sampler: _Sampler, sample: _Sample, start: _Start, duration: float) -> _Motion:
    """The waypoints of ``sample``'s motion from ``start`` (see :class:`Motion`)."""
    m, d = sample.family.motion, sample.draws
    # The motion as one leg: an offset (m, W) and a turn (axis, rad) of the start pose.
    offset, axis, angle = np.zeros(3), None, 0.0
    legs = 1
    if m.kind == "enter" and start.type == 1:
        # Into the elbow lock along `direction` (at θ to u): to the reach sphere
        # |p − o1| = R, orientation held (the lock is a property of the wrist centre).
        offset = _to_reach_sphere(sampler, start) * start.direction
    elif m.kind in ("enter", "cross"):
        assert start.q_target is not None
        X0, X1 = sampler.pose(start.q_start), sampler.pose(start.q_target)
        names = [sample.family.singularity, *sample.family.start.also_at]
        # A lock of the wrist centre alone (elbow, overhead) is reached with the
        # orientation held; one of the hand's (wrist) needs the target's orientation.
        offset = X1.translation() - X0.translation()
        if any(sampler.kinds[n] == "rotational" for n in names):
            turn = AngleAxis((X1.rotation() @ X0.rotation().inverse()).matrix())
            axis, angle = turn.axis(), float(turn.angle())
    elif m.kind == "overreach":
        # Outward along `direction` to full reach, then `distance` beyond it, and back.
        offset = (_to_reach_sphere(sampler, start) + float(d.distance)) * start.direction
        legs = 2
    elif start.rotational:
        axis, angle = start.direction, float(d.distance)
    else:
        offset = float(d.distance) * start.direction
    if start.rotational:
        path = abs(angle)
        direction = np.asarray(axis if axis is not None else start.direction, float)
    else:
        path = float(np.linalg.norm(offset))
        direction = offset / path if path > 0 else start.direction
    if m.speed:
        speed = min(d.speed, m.speed_cap * math.sqrt(path)) if m.speed_cap > 0 else d.speed
        leg = max(path / speed, m.min_move_s) if speed > 0 else m.min_move_s
        duration = legs * leg + m.settle_s
    else:
        leg = m.move_fraction * duration / legs
    out = Waypoint(
        time=leg,
        offset=[float(x) for x in offset],
        axis=None if axis is None else [float(x) for x in axis],
        angle=angle,
    )
    waypoints = [out] if legs == 1 else [out, Waypoint(time=2 * leg)]
    return _Motion(waypoints, float(duration), path, direction, leg)


def _to_reach_sphere(sampler: _Sampler, start: _Start) -> float:
    """How far (m) the wrist centre goes along ``start.direction`` to full reach: the
    sphere |p − o1| = R about the shoulder point, from inside it (0 if on it)."""
    r = sampler.pose(start.q_start).translation() - sampler.model.shoulder_point
    along, reach = float(r @ start.direction), sampler.model.full_reach
    return -along + math.sqrt(max(along**2 - float(r @ r) + reach**2, 0.0))


def _scenario(sample: _Sample, start: _Start, posture, motion: _Motion, gains, eps) -> Scenario:
    spec, family, k = sample.spec, sample.family, sample.k
    scenario = dataclasses.replace(
        family.base,
        name=f"{spec.name}.{family.name}.{k}",
        description=f"sweep {spec.name}, family {family.name}, sample {k}",
        q0=[float(x) for x in start.q0],
        snap_to=list(start.snap),
        waypoints=motion.waypoints,
        duration=motion.duration,
        posture=posture,
        gains=dataclasses.replace(ControllerGains(), **gains),
        epsilons=dict(eps),
        seed=sample.draws.noise_seed,
    )
    return scenario.validate(where=sample.where)


def _params(
    sample: _Sample, start: _Start, scenario: Scenario, motion: _Motion, gains, eps, epsilon
) -> dict:
    """The row description of a case (SI units, angles in degrees where named so)."""
    (gi, gain_values), (ei, eps_values) = gains, eps
    family, d = sample.family, sample.draws
    extra = {}
    m = family.motion
    if m.kind != "move" or m.speed or family.start.also_at or m.reference:
        # Beyond the original schema (rows of older specs keep their exact fields).
        cos = float(np.clip(motion.direction @ start.axis, -1.0, 1.0))
        extra = {
            "motion_type": m.kind,
            "also_at": list(family.start.also_at),
            "motion_path": motion.path,
            "motion_speed": motion.path / motion.leg_time,
            "motion_speed_requested": float(d.speed) if m.speed else None,
            "move_end_time": float(scenario.waypoints[-1].time),
        }
        if start.q_target is not None:
            extra["q_target"] = [float(x) for x in start.q_target]
    params = {
        "spec": sample.spec.name,
        "family": family.name,
        "sample": sample.k,
        "singularity": family.singularity,
        "singularity_type": int(start.type),
        "start_exact": bool(sample.exact),
        "start_measure": start.measure,
        "start_distance": abs(start.measure),
        "epsilon": float(epsilon),
        "start_distance_over_epsilon": abs(start.measure) / epsilon,
        "motion_kind": "rotate" if start.rotational else "translate",
        "motion_distance": float(d.distance),
        "motion_angle_deg": math.degrees(d.theta),
        "motion_direction": [float(x) for x in start.direction],
        "duration": float(scenario.duration),
        "move_time": float(scenario.waypoints[0].time),
        "posture": scenario.posture,
        "gains": dict(gain_values),
        "gains_index": gi,
        "epsilons": dict(eps_values),
        "epsilons_index": ei,
        "q_start": [float(x) for x in start.q_start],
    }
    if extra:
        # The motion as run (enter, cross and over-reach set it from the geometry).
        params.update(
            motion_distance=motion.path if m.kind in ("enter", "cross") else float(d.distance),
            motion_angle_deg=math.degrees(math.acos(cos)),
            motion_direction=[float(x) for x in motion.direction],
            **extra,
        )
    return params


def _normal_basis(u):
    """Two unit vectors completing u to a right-handed orthonormal basis (deterministic)."""
    seed = np.eye(3)[int(np.argmin(np.abs(u)))]
    a = np.cross(u, seed)
    a /= np.linalg.norm(a)
    return a, np.cross(u, a)
