"""Sweeps: families of randomized PUMA 560 cases, run in parallel, one JSON row per case.

A sweep spec (YAML, loaded with Drake's ``yaml_load_typed`` like the scenarios) holds
*families*. A family names one singularity of the PUMA's analytic model
(:class:`~drake_singular.singularities.Puma560Singularities`: ``elbow`` Type 1,
``overhead`` and ``wrist`` Type 2) and draws ``samples`` random starts near it; each
start is crossed with the family's grids (postures × durations × gains × εᵢ) and the
controllers to compare. :func:`expand_cases` turns a spec into a deterministic list of
:class:`Case` (a :class:`~drake_singular.scenarios.Scenario`, a controller kind of
:data:`~drake_singular.scenarios.run.CONTROLLERS` and a stable ``case_id``).

Example (``drake_singular/sweeps/puma_all.yaml`` is the built-in one)::

    name: my_sweep
    seed: 7
    controllers: [singularity, osc_dls]
    timeout_s: 60.0
    families:
      - name: elbow_exit
        singularity: elbow
        samples: 4
        start: {jitter_rad: 0.15, measure: [0.0, 0.03], exact: 1}
        motion: {distance: [-0.12, -0.04], angle_deg: [0.0, 30.0]}
        durations: [1.0]
        gains: [{}, {kp_position: 100.0, kd_position: 20.0}]
        epsilons: [{}, {elbow: 0.02}]
        base: {criteria: {max_joint_speed_rad_s: 4.0}}

Sampling of start ``k`` of a family (its own stream, ``numpy.random.default_rng([seed,
crc32(family name), k])``, so adding samples or families never changes the others):

- q = ``start.q0`` (default: a pose near the singularity) + U(±``start.jitter_rad``) on
  every joint, moved to the nearest configuration where sᵢ = 0 (the scenario's
  ``snap_to``, :func:`~drake_singular.scenarios.run.snap_to_singularities`);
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
  ``motion.move_fraction`` of the case's duration (min-jerk timing), then holds.

Every other scenario setting (``criteria``, ``time_step``, ``friction``, ``payload_kg``,
noise, ``torque_limit_scale``, …) comes from the family's ``base`` Scenario; the sampler
owns ``q0``, ``snap_to``, ``waypoints``, ``duration``, ``posture``, ``gains`` and
``epsilons`` of ``base`` (setting them there is an error; use the grids).

The case id is the first 16 hex digits of the SHA-256 of the case's controller and
scenario (floats rounded to 12 significant digits, so it does not depend on the last
bit of a Newton step), so an output file can be resumed.

Running: :func:`run_sweep` runs the cases in local worker processes (a
``concurrent.futures.ProcessPoolExecutor`` with the ``forkserver`` context, ``spawn``
where there is none) or on a Dask distributed cluster, and appends one row per case to a
JSON Lines file as each finishes (see :func:`run_case` for the row). Command line:
``drake-singular sweep SPEC --out rows.jsonl`` and ``drake-singular sweep-report``.
"""

# No `from __future__ import annotations`: yaml_load_typed reads the annotations.
import argparse
import collections
import concurrent.futures
import dataclasses
import faulthandler
import hashlib
import json
import logging
import math
import multiprocessing
import os
import socket
import sys
import time
import traceback
import typing
import zlib
from importlib import resources
from pathlib import Path

import numpy as np

from drake_singular.laws.chang_khatib import ControllerGains
from drake_singular.scenarios import Scenario, Waypoint

#: Starts used when a family gives no ``start.q0`` (rad): regular poses near each
#: singularity; the sampler snaps them onto it.
DEFAULT_START_Q0 = {
    "elbow": [0.0, 0.3, -1.52, 0.0, 0.6, 0.0],
    "overhead": [0.0, 1.06, -0.5, 0.0, 0.6, 0.0],
    "wrist": [0.0, 0.5, -1.0, 0.3, 0.0, 0.0],
}

#: Row fields that differ between runs of the same case (wall-clock times, where it ran);
#: everything else in a row is a function of the case.
NONDETERMINISTIC_FIELDS = ("wall_time_s", "cpu_time_s", "worker")
NONDETERMINISTIC_METRICS = ("wall_time_s", "realtime_factor")

_SAMPLER_OWNED = ("q0", "snap_to", "waypoints", "duration", "posture", "gains", "epsilons")


# -- the spec -----------------------------------------------------------------------------


@dataclasses.dataclass
class Start:
    """Where a family's cases start, relative to its singularity.

    Attributes:
        q0: nominal start (rad, 6 values); empty = :data:`DEFAULT_START_Q0`.
        jitter_rad: each joint of q0 is moved by U(±jitter_rad) before snapping.
        measure: [min, max] of |sᵢ| at the start (m for elbow and overhead, |sin q5|
            for the wrist).
        exact: how many of the family's samples (the first ones) start exactly at the
            singularity, through the scenario's ``snap_to``.
    """

    q0: typing.List[float] = dataclasses.field(default_factory=list)
    jitter_rad: float = 0.1
    measure: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.02])
    exact: int = 1


@dataclasses.dataclass
class Motion:
    """The commanded motion, relative to the singular direction u at the start.

    Attributes:
        distance: [min, max] of the motion: m along the direction (elbow, overhead;
            positive along u, e.g. outward for the elbow), rad about it (wrist).
        angle_deg: [min, max] of the angle θ between the motion and u (0 = along u).
        move_fraction: the motion ends at this fraction of the duration, then holds.
    """

    distance: typing.List[float] = dataclasses.field(default_factory=lambda: [-0.05, 0.05])
    angle_deg: typing.List[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    move_fraction: float = 0.75


@dataclasses.dataclass
class Family:
    """One family of randomized cases around one singularity.

    Attributes:
        name: unique in the spec; part of every case's scenario name and random stream.
        singularity: ``elbow``, ``overhead`` or ``wrist``.
        samples: random starts drawn (each crossed with every grid below).
        start, motion: see :class:`Start`, :class:`Motion`.
        durations: simulated times (s), one case each.
        postures: ``up``/``down`` (the elbow's side), one case each.
        gains: grid of ControllerGains overrides (``{}`` = the defaults).
        epsilons: grid of εᵢ overrides (``{}`` = the model's defaults).
        controllers: controller kinds; empty = the spec's.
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
    base: Scenario = dataclasses.field(default_factory=Scenario)


@dataclasses.dataclass
class SweepSpec:
    """A sweep: families of cases and the controllers they compare.

    Attributes:
        name, description: for the rows and the report.
        seed: the root of every random stream.
        controllers: controller kinds (keys of ``simulation.CONTROLLERS``) every
            family compares unless it lists its own.
        timeout_s: per-case wall-clock limit (s); None = none. ``--timeout`` overrides.
        families: see :class:`Family`.
    """

    name: str = "sweep"
    description: str = ""
    seed: int = 0
    controllers: typing.List[str] = dataclasses.field(default_factory=lambda: ["singularity"])
    timeout_s: typing.Optional[float] = None
    families: typing.List[Family] = dataclasses.field(default_factory=list)

    def validate(self, where: str = "sweep", *, check_controllers: bool = True) -> "SweepSpec":
        """Raises ValueError naming ``where`` (e.g. the file) and the key if impossible."""

        def bad(key, msg):
            raise ValueError(f"{where}: key '{key}': {msg}")

        from drake_singular.singularities import Puma560Singularities

        names = Puma560Singularities.names
        if not self.families:
            bad("families", "needs at least one family")
        timeout = self.timeout_s
        if timeout is not None and not (math.isfinite(timeout) and timeout > 0):
            bad("timeout_s", f"must be > 0 s or null, got {self.timeout_s}")
        known = known_controllers() if check_controllers else None
        for i, kind in enumerate(self.controllers):
            if known is not None and kind not in known:
                bad(f"controllers[{i}]", f"unknown controller {kind!r}; known: {known}")
        seen = set()
        for i, f in enumerate(self.families):
            key = f"families[{i}]"
            if not f.name:
                bad(f"{key}.name", "needs a name")
            if f.name in seen:
                bad(f"{key}.name", f"{f.name!r} is used by an earlier family")
            seen.add(f.name)
            if f.singularity not in names:
                bad(f"{key}.singularity", f"must be one of {list(names)}, got {f.singularity!r}")
            if f.samples < 1:
                bad(f"{key}.samples", f"must be >= 1, got {f.samples}")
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
            for grid in ("durations", "postures", "gains", "epsilons"):
                if not getattr(f, grid):
                    bad(f"{key}.{grid}", "needs at least one entry ([{}] for the defaults)")
            for j, d in enumerate(f.durations):
                if not (math.isfinite(d) and d > 0):
                    bad(f"{key}.durations[{j}]", f"must be > 0 s, got {d}")
            for j, p in enumerate(f.postures):
                if p not in ("up", "down"):
                    bad(f"{key}.postures[{j}]", f"must be up or down, got {p!r}")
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
                        bad(
                            f"{key}.epsilons[{j}].{k}", f"unknown singularity; known: {list(names)}"
                        )
                    if not (math.isfinite(val) and val > 0):
                        bad(f"{key}.epsilons[{j}].{k}", f"must be > 0, got {val}")
            for j, kind in enumerate(f.controllers):
                if known is not None and kind not in known:
                    bad(f"{key}.controllers[{j}]", f"unknown controller {kind!r}; known: {known}")
            if f.base.robot != "puma560":
                bad(f"{key}.base.robot", f"sweeps are for the puma560, got {f.base.robot!r}")
            default = Scenario()
            for k in _SAMPLER_OWNED:
                if getattr(f.base, k) != getattr(default, k):
                    bad(
                        f"{key}.base.{k}",
                        "is set by the sampler; use the family's start, "
                        "motion, durations, postures, gains and epsilons",
                    )
        return self


def _check_range(bad, key, values, lo, hi, *, open_hi=False):
    if len(values) != 2 or not all(math.isfinite(x) for x in values):
        bad(key, f"needs [min, max] (2 finite values), got {values}")
    ok_hi = values[1] < hi if open_hi else values[1] <= hi
    if not (lo <= values[0] <= values[1] and ok_hi):
        bound = "" if not math.isfinite(hi) else f" {'<' if open_hi else '<='} {hi:g}"
        lower = "" if not math.isfinite(lo) else f"{lo:g} <= "
        bad(key, f"needs {lower}min <= max{bound}, got {values}")


def known_controllers() -> list:
    """Sorted controller kinds of ``scenarios.run.CONTROLLERS``."""
    from drake_singular.scenarios.controllers import CONTROLLERS

    return sorted(CONTROLLERS)


def sweeps_dir() -> Path:
    return Path(str(resources.files("drake_singular.experiments.sweep") / "data"))


def load_sweep_spec(name_or_path, *, check_controllers: bool = True) -> SweepSpec:
    """A built-in sweep by name (``puma_all``) or a sweep YAML file by path.

    Raises:
        FileNotFoundError: no such file.
        ValueError: unknown key, wrong type or impossible value; the message names
            the file and the key (``families[1].motion.distance``).
    """
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or "/" in text or os.sep in text:
        path = Path(text)
    else:
        path = sweeps_dir() / f"{text}.yaml"
        if not path.is_file():
            known = sorted(p.stem for p in sweeps_dir().glob("*.yaml"))
            raise ValueError(f"unknown sweep {text!r}; known: {known} (or give a YAML path)")
    if not path.is_file():
        raise FileNotFoundError(f"sweep spec not found: {path}")
    import yaml
    from pydrake.common.yaml import yaml_load_typed

    try:
        raw = yaml.load(path.read_text(), Loader=_unique_key_loader())
    except _DuplicateKey as e:
        raise ValueError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        raise ValueError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(raw, dict):
        raise ValueError(f"{path}: a sweep spec is a mapping of keys, got {type(raw).__name__}")
    # yaml_load_typed names an unknown key but not where it is; find it with its path.
    _check_keys(raw, SweepSpec, "", path)
    try:
        spec = yaml_load_typed(schema=SweepSpec, filename=str(path))
    except (RuntimeError, ValueError, TypeError, AssertionError) as e:
        raise ValueError(f"{path}: {e}") from None
    return spec.validate(where=str(path), check_controllers=check_controllers)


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


def _check_keys(node, schema, key, path):
    """Raises ValueError for the first mapping key in ``node`` that ``schema`` lacks."""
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
                raise ValueError(f"{path}: key '{sub}': unknown key; known: {sorted(hints)}")
            _check_keys(item, hints[k], sub, path)


# -- cases --------------------------------------------------------------------------------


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


def expand_cases(spec: SweepSpec, *, controllers: typing.Optional[list] = None) -> list:
    """The spec's cases in a deterministic order (see the module docstring).

    Order: families, then samples, postures, durations, gains, εᵢ, and the controllers
    innermost (so ``--limit`` keeps whole comparisons). ``controllers``, if given,
    replaces every family's controller list.
    """
    from drake_singular.scenarios.run import (
        elbow_posture_sign,
        make_control_plant,
        snap_to_singularities,
    )
    from drake_singular.singularities import Puma560Singularities

    plant = make_control_plant("puma560")
    context = plant.CreateDefaultContext()
    model = Puma560Singularities(plant)
    types = {s.name: s.type for s in model.analyze(plant, context, np.zeros(6))}
    cases, ids = [], {}
    for fi, fam in enumerate(spec.families):
        kinds = list(controllers or fam.controllers or spec.controllers)
        for k in range(fam.samples):
            rng = np.random.default_rng([spec.seed, zlib.crc32(fam.name.encode()), k])
            # Every draw happens for every sample, in this order, so streams line up.
            jitter = rng.uniform(-1.0, 1.0, 6) * fam.start.jitter_rad
            magnitude = rng.uniform(*fam.start.measure)
            side = 1.0 if rng.random() < 0.5 else -1.0
            distance = rng.uniform(*fam.motion.distance)
            theta = math.radians(rng.uniform(*fam.motion.angle_deg))
            phi = rng.uniform(0.0, 2.0 * math.pi)
            noise_seed = int(rng.integers(2**31 - 1))
            exact = k < fam.start.exact
            q_nominal = np.asarray(fam.start.q0 or DEFAULT_START_Q0[fam.singularity], float)
            q_near = q_nominal + jitter
            q_on = snap_to_singularities(plant, q_near, [fam.singularity])
            for posture in fam.postures:
                if exact:
                    q_start, q0, snap, target = q_on, q_near, [fam.singularity], 0.0
                else:
                    sign = elbow_posture_sign(posture) if types[fam.singularity] == 1 else side
                    target = sign * magnitude
                    q_start = _move_measure(
                        model,
                        q_on,
                        fam.singularity,
                        target,
                        where=f"families[{fi}] ({fam.name}) sample {k}",
                    )
                    q0, snap = q_start, []
                plant.SetPositions(context, q_start)
                sing = {s.name: s for s in model.analyze(plant, context, np.zeros(6))}[
                    fam.singularity
                ]
                u = sing.axis
                a, b = _normal_basis(u)
                direction = math.cos(theta) * u + math.sin(theta) * (
                    math.cos(phi) * a + math.sin(phi) * b
                )
                rotational = sing.kind == "rotational"
                for duration in fam.durations:
                    t_move = fam.motion.move_fraction * duration
                    if rotational:
                        waypoint = Waypoint(
                            time=t_move, axis=[float(x) for x in direction], angle=float(distance)
                        )
                    else:
                        waypoint = Waypoint(
                            time=t_move, offset=[float(x) for x in distance * direction]
                        )
                    for gi, gains in enumerate(fam.gains):
                        for ei, eps in enumerate(fam.epsilons):
                            epsilon = eps.get(
                                fam.singularity, model.DEFAULT_EPSILONS[fam.singularity]
                            )
                            scenario = dataclasses.replace(
                                fam.base,
                                name=f"{spec.name}.{fam.name}.{k}",
                                description=(f"sweep {spec.name}, family {fam.name}, sample {k}"),
                                q0=[float(x) for x in q0],
                                snap_to=list(snap),
                                waypoints=[waypoint],
                                duration=float(duration),
                                posture=posture,
                                gains=dataclasses.replace(ControllerGains(), **gains),
                                epsilons=dict(eps),
                                seed=noise_seed,
                            )
                            scenario.validate(where=f"families[{fi}] ({fam.name}) sample {k}")
                            start_measure = float(sing.measure)
                            params = {
                                "spec": spec.name,
                                "family": fam.name,
                                "sample": k,
                                "singularity": fam.singularity,
                                "singularity_type": int(types[fam.singularity]),
                                "start_exact": bool(exact),
                                "start_measure": start_measure,
                                "start_distance": abs(start_measure),
                                "epsilon": float(epsilon),
                                "start_distance_over_epsilon": abs(start_measure) / epsilon,
                                "motion_kind": "rotate" if rotational else "translate",
                                "motion_distance": float(distance),
                                "motion_angle_deg": math.degrees(theta),
                                "motion_direction": [float(x) for x in direction],
                                "duration": float(duration),
                                "move_time": float(t_move),
                                "posture": posture,
                                "gains": dict(gains),
                                "gains_index": gi,
                                "epsilons": dict(eps),
                                "epsilons_index": ei,
                                "q_start": [float(x) for x in q_start],
                            }
                            for kind in kinds:
                                cid = case_id_of(kind, scenario)
                                if cid in ids:
                                    raise ValueError(
                                        f"{scenario.name} ({kind}) repeats case {ids[cid]} "
                                        "(same scenario and controller twice in the spec)"
                                    )
                                ids[cid] = f"{scenario.name} ({kind})"
                                cases.append(
                                    Case(
                                        index=len(cases),
                                        case_id=cid,
                                        controller=kind,
                                        scenario=scenario,
                                        params=dict(params, controller=kind),
                                    )
                                )
    return cases


def _move_measure(model, q, name, target, *, where) -> np.ndarray:
    """Minimum-norm joint-space Newton steps on sᵢ(q) from q to sᵢ = target."""
    q = np.array(q, float)
    for _ in range(50):
        f = model.factors(q)
        r = f["measure"][name] - target
        if abs(r) < 1e-13:
            return q
        g = f["gradient"][name]
        q = q - r * g / float(g @ g)
    raise ValueError(
        f"{where}: cannot move the start to s_{name} = {target:.6g} (start.measure out of reach?)"
    )


def _normal_basis(u):
    """Two unit vectors completing u to a right-handed orthonormal basis (deterministic)."""
    seed = np.eye(3)[int(np.argmin(np.abs(u)))]
    a = np.cross(u, seed)
    a /= np.linalg.norm(a)
    return a, np.cross(u, a)


# -- one case -----------------------------------------------------------------------------


class CaseTimeout(Exception):
    """A case ran past its wall-clock limit."""


def run_case(
    case: Case, timeout_s: typing.Optional[float] = None, *, hard_kill: bool = True
) -> dict:
    """Runs one case; returns its row (a JSON-able dict). Never raises for a bad case.

    The row: the case's ``params`` (``case_id``, ``index``, family, singularity, start,
    motion, grid values, controller), then ``passed`` (every acceptance criterion met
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
    row = {"case_id": case.case_id, "index": case.index, **case.params}
    metrics, passed, failures, error = None, False, [], None
    deadline = None if timeout_s is None else t0 + timeout_s

    def progress(t, duration):
        if deadline is not None and time.perf_counter() > deadline:
            raise CaseTimeout(
                f"timeout: {timeout_s:g} s wall time exceeded at "
                f"t = {t:.3f} of {duration:g} s simulated"
            )

    watchdog = hard_kill and timeout_s is not None
    if watchdog:
        faulthandler.dump_traceback_later(2 * timeout_s + 30.0, exit=True)
    # Drake's warnings (e.g. DiffIK "stuck") go into the row, not over the progress bar.
    drake_log, capture = logging.getLogger("drake"), _WarningCapture()
    propagate = drake_log.propagate
    drake_log.addHandler(capture)
    drake_log.propagate = False
    try:
        from drake_singular.scenarios.run import run_scenario

        result = run_scenario(case.scenario, controller=case.controller, progress=progress)
        metrics = {k: v for k, v in result.metrics.items() if k not in ("passed", "failures")}
        passed, failures = bool(result.passed), list(result.failures)
    except CaseTimeout as e:
        error = str(e)
    except (Exception, SystemExit) as e:  # Drake can raise SystemExit from deep inside
        tb = traceback.extract_tb(e.__traceback__)[-3:]
        where = "; ".join(f"{Path(fr.filename).name}:{fr.lineno} in {fr.name}" for fr in tb)
        error = f"{type(e).__name__}: {e} [{where}]"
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


def jsonable(x):
    """x with numpy scalars/arrays as Python values and non-finite floats as None."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


def deterministic_part(row: dict) -> dict:
    """A row without its wall-clock and placement fields (for comparing runs)."""
    out = {k: v for k, v in row.items() if k not in NONDETERMINISTIC_FIELDS}
    if out.get("metrics"):
        out["metrics"] = {
            k: v for k, v in out["metrics"].items() if k not in NONDETERMINISTIC_METRICS
        }
    return out


# -- output file ----------------------------------------------------------------------------


def read_rows(path) -> list:
    """The rows of a JSON Lines file (a torn last line, from a crash, is skipped)."""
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
                raise ValueError(f"{path}:{n}: not a JSON row") from None
    return rows


class _RowWriter:
    """Appends rows to a JSON Lines file, one line and one flush per row."""

    def __init__(self, path, *, drop_ids=()):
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
        self.ids = set()

    def write(self, row):
        if row["case_id"] in self.ids:
            return False
        self._file.write(json.dumps(row, allow_nan=False) + "\n")
        self._file.flush()
        self.ids.add(row["case_id"])
        return True

    def close(self):
        self._file.close()


# -- running a sweep ------------------------------------------------------------------------


@dataclasses.dataclass
class SweepSummary:
    """What :func:`run_sweep` did (counts of cases, seconds of wall time)."""

    total: int
    skipped: int
    ran: int
    passed: int
    failed: int
    errors: int
    elapsed_s: float
    backend: str
    #: cases handed out again because their worker died (local: the pool broke; Dask:
    #: KilledWorker — Dask's own rescheduling of a lost task is not counted)
    resubmitted: int = 0

    @property
    def cases_per_minute(self) -> float:
        return 60.0 * self.ran / self.elapsed_s if self.elapsed_s > 0 else math.nan


def run_sweep(
    cases: list,
    out,
    *,
    workers: typing.Optional[int] = None,
    scheduler: typing.Optional[str] = None,
    client=None,
    timeout_s: typing.Optional[float] = None,
    retry_errors: bool = False,
    max_attempts: int = 3,
    quiet: bool = False,
    on_row: typing.Optional[typing.Callable[[dict], None]] = None,
) -> SweepSummary:
    """Runs every case not already in ``out`` and appends its row there as it finishes.

    Args:
        cases: from :func:`expand_cases` (slice it for a limit).
        out: JSON Lines file; rows of cases already in it are kept and those cases
            skipped (``retry_errors``: rows with an error are dropped and re-run).
        workers: local worker processes (default: the CPU count); 0 runs in this
            process (no isolation from crashes, no hard timeout).
        scheduler: address (``tcp://host:port``) of a Dask distributed scheduler to run
            on instead; ``client``: an existing ``dask.distributed.Client`` (either).
        timeout_s: per-case wall-clock limit (s), see :func:`run_case`.
        max_attempts: a case whose worker dies is re-run; after this many deaths (on
            its own, for local workers; ``KilledWorker`` for Dask) it gets an error row.
        on_row: called with each row after it is written (in this process).

    Every case ends in exactly one row: a case that raises or times out gets its error
    in its row; a case lost with a worker is re-run. Dask workers should have one thread
    each (``--nthreads 1``): a case's simulation holds the GIL most of the time, and the
    hard-timeout watchdog of :func:`run_case` is one per process.
    """
    rows_before = read_rows(out)
    errored = {r["case_id"] for r in rows_before if r.get("error")} if retry_errors else set()
    done = {r["case_id"] for r in rows_before} - errored
    todo = [c for c in cases if c.case_id not in done]
    writer = _RowWriter(out, drop_ids=errored & {c.case_id for c in cases})
    writer.ids |= done
    counts = collections.Counter()
    resubmitted = [0]
    from tqdm import tqdm

    bar = tqdm(
        total=len(todo),
        unit="case",
        disable=quiet or not sys.stderr.isatty(),
        smoothing=0.1,
        dynamic_ncols=True,
    )

    def emit(row):
        if not writer.write(row):
            return
        counts["error" if row["error"] else "passed" if row["passed"] else "failed"] += 1
        bar.set_postfix(
            passed=counts["passed"], failed=counts["failed"], errors=counts["error"], refresh=False
        )
        bar.update(1)  # shows the postfix too
        if on_row is not None:
            on_row(row)

    t0 = time.perf_counter()
    try:
        if client is not None or scheduler is not None:
            backend = _run_dask(
                todo,
                emit,
                client=client,
                scheduler=scheduler,
                timeout_s=timeout_s,
                max_attempts=max_attempts,
                resubmitted=resubmitted,
            )
        elif workers == 0:
            backend = "in-process"
            for case in todo:
                emit(run_case(case, timeout_s, hard_kill=False))
        else:
            backend = _run_local(
                todo,
                emit,
                workers=workers or os.cpu_count() or 1,
                timeout_s=timeout_s,
                max_attempts=max_attempts,
                resubmitted=resubmitted,
            )
    finally:
        bar.close()
        writer.close()
    return SweepSummary(
        total=len(cases),
        skipped=len(cases) - len(todo),
        ran=sum(counts.values()),
        passed=counts["passed"],
        failed=counts["failed"],
        errors=counts["error"],
        elapsed_s=time.perf_counter() - t0,
        backend=backend,
        resubmitted=resubmitted[0],
    )


def _process_context():
    methods = multiprocessing.get_all_start_methods()
    if "forkserver" in methods:
        # The fork server imports pydrake once; each worker forks from it with pydrake
        # loaded but before any Drake object or thread exists in a worker.
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(
            ["drake_singular.experiments.sweep", "drake_singular.scenarios.run"]
        )
        return ctx
    return multiprocessing.get_context("spawn")


def _run_local(todo, emit, *, workers, timeout_s, max_attempts, resubmitted) -> str:
    """ProcessPoolExecutor; a broken pool is replaced and its cases re-run one at a time."""
    from concurrent.futures.process import BrokenProcessPool

    ctx = _process_context()
    window = 2 * workers  # cases handed to the pool at once; the rest wait here
    queue = collections.deque(todo)
    suspects = collections.deque()  # cases in flight when a worker died: re-run alone
    deaths = collections.Counter()
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    inflight = {}
    try:
        while queue or suspects or inflight:
            if suspects:
                if not inflight:
                    case = suspects.popleft()
                    inflight[pool.submit(run_case, case, timeout_s)] = case
            else:
                while queue and len(inflight) < window:
                    case = queue.popleft()
                    inflight[pool.submit(run_case, case, timeout_s)] = case
            done, _ = concurrent.futures.wait(
                inflight, return_when=concurrent.futures.FIRST_COMPLETED
            )
            lost = []
            for fut in done:
                case = inflight.pop(fut)
                try:
                    emit(fut.result())
                except BrokenProcessPool:
                    lost.append(case)
                except Exception as e:  # e.g. a row that failed to unpickle
                    emit(error_row(case, f"{type(e).__name__}: {e}"))
            if not lost:
                continue
            alone = not inflight and len(lost) == 1
            for fut, case in list(inflight.items()):  # the pool is gone: so are these
                if fut.done() and fut.exception() is None:
                    emit(fut.result())
                else:
                    lost.append(case)
            inflight.clear()
            pool.shutdown(wait=True, cancel_futures=True)
            pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
            for case in lost:
                if alone:
                    deaths[case.case_id] += 1
                    if deaths[case.case_id] >= max_attempts:
                        emit(
                            error_row(
                                case,
                                f"worker process died {deaths[case.case_id]} "
                                "times running this case alone",
                            )
                        )
                        continue
                suspects.append(case)
                resubmitted[0] += 1
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
    return f"local:{workers}:{ctx.get_start_method()}"


def _run_dask(todo, emit, *, client, scheduler, timeout_s, max_attempts, resubmitted) -> str:
    """dask.distributed: submit every case, collect with as_completed, resubmit lost ones."""
    from dask.distributed import Client, as_completed
    from distributed import KilledWorker

    own = client is None
    if own:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as e:
            raise OSError(f"cannot reach the Dask scheduler {scheduler!r}: {e}") from None
    try:
        futures = {}
        attempts = collections.Counter()

        def submit(case):
            attempts[case.case_id] += 1
            fut = client.submit(
                run_case,
                case,
                timeout_s,
                pure=False,
                key=f"sweep-case-{case.case_id}-{attempts[case.case_id]}-{os.getpid()}",
            )
            futures[fut] = case
            return fut

        pending = as_completed([submit(c) for c in todo])
        for fut in pending:
            case = futures.pop(fut)
            try:
                row = fut.result()
            except (KilledWorker, concurrent.futures.CancelledError) as e:
                if attempts[case.case_id] < max_attempts and client.status == "running":
                    pending.add(submit(case))
                    resubmitted[0] += 1
                    continue
                row = error_row(
                    case, f"{type(e).__name__} after {attempts[case.case_id]} attempts: {e}"
                )
            except Exception as e:
                row = error_row(case, f"{type(e).__name__}: {e}")
            fut.release()
            emit(row)
        return f"dask:{client.scheduler.address}"
    finally:
        if own:
            client.close()


# -- command line -----------------------------------------------------------------------------


def sweep_add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "spec", metavar="SPEC", help="built-in sweep name (e.g. puma_all) or a sweep YAML file"
    )
    parser.add_argument(
        "--out",
        type=Path,
        metavar="PATH",
        help="JSON Lines output, one row per case; rerunning resumes it "
        "(required unless --dry-run)",
    )
    parser.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="local worker processes (default: CPU count; 0 = in this process)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask distributed scheduler (tcp://HOST:PORT)",
    )
    parser.add_argument(
        "--limit", type=int, default=None, metavar="N", help="only the first N cases of the spec"
    )
    parser.add_argument(
        "--controllers", metavar="A,B,...", help="compare these controllers instead of the spec's"
    )
    parser.add_argument(
        "--timeout",
        type=float,
        default=None,
        metavar="SECONDS",
        help="per-case wall-time limit (default: the spec's timeout_s)",
    )
    parser.add_argument(
        "--retry-errors",
        action="store_true",
        help="re-run the cases whose rows in --out have an error",
    )
    parser.add_argument(
        "--dry-run",
        action="store_true",
        help="list the cases (id, family, controller, start, motion) and exit",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def sweep_cli(args: argparse.Namespace) -> int:
    from drake_singular.cli import UsageError

    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers must be >= 0, got {args.workers}")
    if args.limit is not None and args.limit < 0:
        raise UsageError(f"--limit must be >= 0, got {args.limit}")
    if args.timeout is not None and not args.timeout > 0:
        raise UsageError(f"--timeout must be > 0, got {args.timeout}")
    if args.out is None and not args.dry_run:
        raise UsageError("--out PATH is required (the JSON Lines file of rows)")
    if args.scheduler is not None and args.workers is not None:
        raise UsageError("--workers is for local processes; the Dask cluster has its own")
    controllers = None
    try:
        if args.controllers:
            controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
            unknown = [c for c in controllers if c not in known_controllers()]
            if unknown:
                raise UsageError(f"--controllers: unknown {unknown}; known: {known_controllers()}")
        spec = load_sweep_spec(args.spec, check_controllers=controllers is None)
        cases = expand_cases(spec, controllers=controllers)
    except (ValueError, FileNotFoundError) as e:
        raise UsageError(str(e)) from None
    if args.limit is not None:
        cases = cases[: args.limit]
    if args.dry_run:
        for c in cases:
            p = c.params
            start = "at" if p["start_exact"] else f"s0={p['start_measure']:+.4f}"
            print(
                f"{c.index:5d} {c.case_id} {p['family']:<16} {c.controller:<17} "
                f"{p['singularity']:<8} {start:<10} {p['motion_kind']} "
                f"{p['motion_distance']:+.3f} theta={p['motion_angle_deg']:4.1f} "
                f"T={p['duration']:g} {p['posture']}"
            )
        return 0
    timeout = args.timeout if args.timeout is not None else spec.timeout_s
    where = (
        f"Dask scheduler {args.scheduler}"
        if args.scheduler
        else "this process"
        if args.workers == 0
        else f"{args.workers or os.cpu_count()} local worker processes"
    )
    try:
        existing = {r["case_id"] for r in read_rows(args.out)}
    except (ValueError, KeyError) as e:
        raise UsageError(f"--out {args.out}: not a file of sweep rows ({e})") from None
    if not args.quiet:
        before = len(existing & {c.case_id for c in cases})
        print(
            f"sweep {spec.name}: {len(cases)} cases, {before} already in {args.out}; "
            f"running on {where}",
            file=sys.stderr,
        )
    s = run_sweep(
        cases,
        args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        timeout_s=timeout,
        retry_errors=args.retry_errors,
        quiet=args.quiet,
    )
    if not args.quiet:
        print(
            f"{s.ran} cases run ({s.skipped} skipped): {s.passed} passed, {s.failed} failed "
            f"criteria, {s.errors} errors; {s.elapsed_s:.1f} s, "
            f"{s.cases_per_minute:.1f} cases/min; rows in {args.out}"
        )
    return 0
