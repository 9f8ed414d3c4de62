"""Analytic singularities of the PUMA 560 at its wrist centre (paper eq. 1, method.md)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, RevoluteJoint

from drake_singular.errors import ConfigurationError, UnknownNameError
from drake_singular.singularities.base import (
    ROTATIONAL,
    TRANSLATIONAL,
    Singularity,
    SingularityModel,
)
from drake_singular.singularities.frame import cross, skew, sphere_projection, unit, unit_jacobian

#: The PUMA's singularities, in the order of :class:`PumaFactors`' rows.
PUMA560_SINGULARITIES = ("elbow", "overhead", "wrist")
#: :meth:`Puma560Singularities.snap_to` keeps Newton's q2 for the overhead only if it
#: ends with |s_o| ≤ OVERHEAD_ROOT_TOL (m) within OVERHEAD_ROOT_MATCH (rad) of the
#: closed-form root nearest the start.
OVERHEAD_ROOT_TOL = 1e-12
OVERHEAD_ROOT_MATCH = 1e-9
_NEWTON_STEPS = 50


class PumaFactors(NamedTuple):
    """The three factors of det J and their derivatives w.r.t. q, from q only.

    Rows are in :data:`PUMA560_SINGULARITIES` order (elbow, overhead, wrist).
    """

    measure: np.ndarray  # (3,): s_e (m), s_o (m), s_w (dimensionless)
    gradient: np.ndarray  # (3, n): ∂sᵢ/∂q (m/rad, or 1/rad for the wrist)
    hessian: np.ndarray  # (3, n, n): ∂²sᵢ/∂q² (m/rad², or 1/rad²)
    elbow_slope: float  # ∂s_e/∂q3 = a3 c3 − d4 s3 (m/rad)

    def measure_of(self, name: str) -> float:
        """sᵢ of singularity ``name`` (m, or dimensionless for the wrist)."""
        return float(self.measure[PUMA560_SINGULARITIES.index(name)])

    def gradient_of(self, name: str) -> np.ndarray:
        """∂sᵢ/∂q (n) of singularity ``name``."""
        return self.gradient[PUMA560_SINGULARITIES.index(name)]


#: The joints of the PUMA 560 model (models/puma560.urdf), in DH order.
PUMA560_JOINT_NAMES = tuple(f"joint{i}" for i in range(1, 7))


def is_puma560(plant: MultibodyPlant) -> bool:
    """True if ``plant`` is exactly one PUMA 560 (6 positions, its joint and body names)."""
    if plant.num_positions() != 6:
        return False
    try:
        joints = [plant.GetJointByName(n) for n in PUMA560_JOINT_NAMES]
        plant.GetBodyByName("link6")
    except RuntimeError:
        return False
    return all(isinstance(j, RevoluteJoint) for j in joints)


class Puma560Singularities(SingularityModel):
    """Analytic singularities of the PUMA 560 at its wrist centre (paper eq. 1).

    With the toolbox's standard DH parameters (read from the plant's joint frames,
    not copied):

        det J = a2 · s_e · s_o · s_w  (rows [v; ω]; Drake's [ω; v] order flips the sign)
        s_e = d4 c3 + a3 s3                  elbow lock,    Type 1, m
        s_o = a2 c2 + a3 c23 − d4 s23        overhead lock, Type 2, m
        s_w = s5                             wrist lock,    Type 2, dimensionless

    Directions (exact left null vectors of the Jacobian blocks at the singularity,
    continuous inside the neighbourhood):

    - elbow: unit(p_wc − o1), the shoulder→wrist line (o1 = :attr:`shoulder_point`).
      At the elbow lock it is orthogonal to all three arm columns, since the columns
      of joints 2 and 3 are then parallel and normal to it, and the column of joint 1,
      z0 × (p_wc − o1), is always normal to it.
    - overhead: z1, the axis of joint 2 (normal to the arm plane); joints 2 and 3 never
      move the wrist centre along z1, joint 1 does not when s_o = 0.
    - wrist: unit(z3 × z4); the wrist block's columns are z3, z4, z5 and z5 ∥ z3
      when s5 = 0.

    Default εᵢ: elbow 0.04 m, overhead 0.04 m, wrist 0.10 (|q5| < 5.7°). See
    BUILD_NOTES.md for why.

    Raises:
        ConfigurationError: the plant is not finalized or not a PUMA 560, or an ε is
            not a finite number > 0.
        UnknownNameError: an ε names no singularity of the PUMA.
    """

    signed_measures = True

    names = PUMA560_SINGULARITIES
    DEFAULT_EPSILONS = {"elbow": 0.04, "overhead": 0.04, "wrist": 0.10}
    _plant: MultibodyPlant

    def __init__(self, plant: MultibodyPlant, *, epsilons: dict[str, float] | None = None):
        if not plant.is_finalized():
            raise ConfigurationError("Puma560Singularities: the plant must be finalized")
        if not is_puma560(plant):
            raise ConfigurationError(
                "Puma560Singularities: plant is not a PUMA 560 (needs exactly 6 positions, "
                f"joints {PUMA560_JOINT_NAMES} and body link6); it has "
                f"{plant.num_positions()} positions"
            )
        self.epsilons = self._checked_epsilons(epsilons or {})
        joints = [plant.GetJointByName(n) for n in PUMA560_JOINT_NAMES]
        self._q_index = [j.position_start() for j in joints]

        # DH constants from the joint frames: joint i+1's origin in link i is
        # (a_i, 0, d_i) (see the model file's header).
        def offset(j: int) -> np.ndarray:
            return joints[j].frame_on_parent().GetFixedPoseInBodyFrame().translation()

        self.a2 = float(offset(2)[0])
        a3_d3 = offset(3)
        self.a3, self.d3 = float(a3_d3[0]), float(a3_d3[2])
        self.d4 = float(offset(4)[2])
        self.l3 = float(np.hypot(self.a3, self.d4))
        self._frames = {
            "o1": plant.GetFrameByName("link2"),  # origin = DH frame 1 origin; z = z1
            "z3": plant.GetFrameByName("link4"),  # z = z3 (axis of joint 4)
            "z4": plant.GetFrameByName("link5"),  # z = z4 (axis of joint 5)
            "wc": plant.GetFrameByName("link6"),  # origin = wrist centre
        }
        self._plant = plant
        self._shoulder_point: np.ndarray | None = None

    def _checked_epsilons(self, epsilons: dict[str, Any]) -> dict[str, float]:
        out = dict(self.DEFAULT_EPSILONS)
        for k, val in epsilons.items():
            if k not in out:
                raise UnknownNameError(
                    "singularity", k, self.names, where="Puma560Singularities epsilons"
                )
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"epsilon for {k!r} must be a number > 0, got {val!r}"
                ) from None
            if not np.isfinite(val) or val <= 0:
                raise ConfigurationError(f"epsilon for {k!r} must be finite and > 0, got {val}")
            out[k] = val
        return out

    # ------------------------------------------------------------------ geometry
    @property
    def shoulder_point(self) -> np.ndarray:
        """o1, the origin of DH frame 1 in W (m, read-only 3-vector): fixed, on joint
        1's axis, where the shoulder→wrist line (the elbow direction) starts."""
        if self._shoulder_point is None:
            plant = self._plant
            ctx = plant.CreateDefaultContext()
            o1 = plant.CalcRelativeTransform(ctx, plant.world_frame(), self._frames["o1"])
            point = o1.translation().copy()
            point.setflags(write=False)
            self._shoulder_point = point
        return self._shoulder_point

    @property
    def full_reach(self) -> float:
        """Distance (m) of the wrist centre from :attr:`shoulder_point` at the elbow lock
        with the arm stretched: √((a2 + l3)² + d3²)."""
        return math.sqrt((self.a2 + self.l3) ** 2 + self.d3**2)

    # ------------------------------------------------------------------ factors
    def factors(self, q: np.ndarray) -> PumaFactors:
        """(s_e, s_o, s_w) and their gradients and Hessians w.r.t. q (n), from q only."""
        n = self._plant.num_positions()
        i2, i3, i5 = self._q_index[1], self._q_index[2], self._q_index[4]
        q2, q3, q5 = q[i2], q[i3], q[i5]
        a2, a3, d4 = self.a2, self.a3, self.d4
        c3, s3 = np.cos(q3), np.sin(q3)
        c2, s2 = np.cos(q2), np.sin(q2)
        c23, s23 = np.cos(q2 + q3), np.sin(q2 + q3)
        s_e = d4 * c3 + a3 * s3
        g_e = a3 * c3 - d4 * s3  # ∂s_e/∂q3
        s_o = a2 * c2 + a3 * c23 - d4 * s23
        do23 = -a3 * s23 - d4 * c23
        s_w = np.sin(q5)
        grad = np.zeros((3, n))
        hess = np.zeros((3, n, n))
        grad[0, i3] = g_e
        hess[0, i3, i3] = -s_e
        grad[1, i2] = -a2 * s2 + do23
        grad[1, i3] = do23
        h23 = -a3 * c23 + d4 * s23
        H = hess[1]
        H[i2, i2] = h23 - a2 * c2
        H[i2, i3] = H[i3, i2] = H[i3, i3] = h23
        grad[2, i5] = np.cos(q5)
        hess[2, i5, i5] = -s_w
        return PumaFactors(np.array([s_e, s_o, s_w]), grad, hess, float(g_e))

    # ------------------------------------------------------------------ analysis
    def analyze(
        self, plant: MultibodyPlant, context: Any, v: np.ndarray | None = None
    ) -> list[Singularity]:
        q = plant.GetPositions(context)
        if v is None:
            v = plant.GetVelocities(context)
        f = self.factors(q)
        (u_e, du_e), (z1, dz1), (u_w, du_w), z3 = self._directions(plant, context)
        reach = -1.0 if f.elbow_slope > 0 else 1.0
        out = []
        for i, (kind, typ, axis, daxis, turn) in enumerate(
            (
                (TRANSLATIONAL, 1, u_e, du_e, None),
                (TRANSLATIONAL, 2, z1, dz1, np.array([0.0, 0.0, 1.0])),
                (ROTATIONAL, 2, u_w, du_w, z3),
            )
        ):
            direction = np.zeros(6)
            if kind == ROTATIONAL:
                direction[:3] = axis
            else:
                direction[3:] = axis
            name = self.names[i]
            out.append(
                Singularity(
                    name=name,
                    type=typ,
                    measure=float(f.measure[i]),
                    gradient=f.gradient[i],
                    epsilon=self.epsilons[name],
                    direction=direction,
                    kind=kind,
                    direction_jacobian=daxis,
                    measure_bias=float(v @ f.hessian[i] @ v),
                    turn_axis=turn,
                    reach_sign=reach if i == 0 else 0.0,
                )
            )
        return out

    def _directions(self, plant: MultibodyPlant, context: Any):
        """((u_e, ∂u_e/∂q), (z1, ∂z1/∂q), (u_w, ∂u_w/∂q), z3) in W at the context's q."""
        W = plant.world_frame()
        X = {k: plant.CalcRelativeTransform(context, W, fr) for k, fr in self._frames.items()}
        p_wc = X["wc"].translation()
        o1 = X["o1"].translation()
        # matrix() is a copy that owns its data; col() would be a view into a temporary
        # RotationMatrix, freed at the end of the statement.
        z1 = X["o1"].rotation().matrix()[:, 2]
        z3 = X["z3"].rotation().matrix()[:, 2]
        z4 = X["z4"].rotation().matrix()[:, 2]

        def jv(frame):
            return plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, np.zeros(3), W, W
            )

        def jw(frame):
            return plant.CalcJacobianAngularVelocity(context, JacobianWrtVariable.kV, frame, W, W)

        # elbow: unit(p_wc − o1)
        r = p_wc - o1
        u_e, _ = unit(r)
        du_e = unit_jacobian(r, jv(self._frames["wc"]) - jv(self._frames["o1"]))
        # overhead: z1; ż1 = ω_link2 × z1
        dz1 = -skew(z1) @ jw(self._frames["o1"])
        # wrist: unit(z3 × z4)
        w = cross(z3, z4)
        u_w, _ = unit(w)
        dz3 = -skew(z3) @ jw(self._frames["z3"])
        dz4 = -skew(z4) @ jw(self._frames["z4"])
        du_w = unit_jacobian(w, -skew(z4) @ dz3 + skew(z3) @ dz4)
        return (u_e, du_e), (z1, dz1), (u_w, du_w), z3

    def type1_targets(
        self, name: str, p_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray, posture: float
    ) -> tuple[float, float, float] | None:
        if name != "elbow":
            return None
        return self.elbow_measure_for_point(p_d, v_d, a_d, posture)

    def type1_reach(
        self, name: str, p_d: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """For the elbow, the point of the reach sphere |p − o1| = :attr:`full_reach`
        nearest a desired wrist centre beyond it
        (:func:`~drake_singular.singularities.frame.sphere_projection`); None otherwise."""
        if name != "elbow":
            return None
        return sphere_projection(p_d, self.shoulder_point, self.full_reach)

    def elbow_measure_for_point(
        self, p_d: np.ndarray, v_d: np.ndarray, a_d: np.ndarray, posture: float
    ) -> tuple[float, float, float]:
        """Desired elbow measure for a desired wrist-centre motion (method.md identity).

        With ρ = |p_d − o1|², the in-plane distance r² = ρ − d3² and
        g = (r² − a2² − l3²)/(2 a2); then s_e = posture·√(l3² − g²). Returns
        (s_d (m), ṡ_d (m/s), s̈_d (m/s²)); a point beyond reach gives s_d = 0 (stretched).
        """
        o1 = self.shoulder_point
        rel = np.asarray(p_d) - o1
        rho = rel @ rel
        rho_dot = 2 * rel @ v_d
        rho_ddot = 2 * (v_d @ v_d + rel @ a_d)
        k = 2 * self.a2
        g = (rho - self.d3**2 - self.a2**2 - self.l3**2) / k
        g_dot, g_ddot = rho_dot / k, rho_ddot / k
        s2 = self.l3**2 - g**2
        if s2 <= 0.0:
            return 0.0, 0.0, 0.0
        s = posture * np.sqrt(s2)
        s_dot = -g * g_dot / s if abs(s) > 1e-9 else 0.0
        s_ddot = -(g_dot**2 + g * g_ddot + s_dot**2) / s if abs(s) > 1e-9 else 0.0
        return s, s_dot, s_ddot

    # ------------------------------------------------------------------ snapping
    def snap_to(self, q: Sequence[float] | np.ndarray, names: Iterable[str]) -> np.ndarray:
        """q (rad) moved onto the named singularities: each named measure becomes 0.

        Rule, per name (the others' joints are left as they are):

        - ``elbow``: q3 ← the root of s_e nearest q3, atan2(−d4, a3) + kπ;
        - ``wrist``: q5 ← the multiple of π nearest q5;
        - ``overhead`` (after the elbow, since s_o depends on q3): q2 ← the root of
          s_o(·, q3) nearest q2. With q3 fixed s_o = C cos q2 + S sin q2, so the roots
          are atan2(S, C) + π/2 + kπ. Newton on q2 from q2 (≤ 50 steps, until a step
          is below 1e-15 rad; the snapper of the built-in scenarios) refines it; its
          result is kept only if it ends on that root (|s_o| ≤ :data:`OVERHEAD_ROOT_TOL`
          and within :data:`OVERHEAD_ROOT_MATCH` of it). Newton alone can stall off a
          root (from q = 0 with the elbow stretched: |s_o| = 0.48 m after 50 steps) or
          converge to a root far from q2.

        Raises:
            UnknownNameError: a name that is not a PUMA singularity.
        """
        q = np.array(q, dtype=float)
        names = tuple(names)
        for name in names:
            if name not in self.names:
                raise UnknownNameError("singularity", name, self.names, where="snap_to")
        i2, i3, i5 = self._q_index[1], self._q_index[2], self._q_index[4]
        if "elbow" in names:
            root = math.atan2(-self.d4, self.a3)
            q[i3] = min((root + k * math.pi for k in range(-2, 3)), key=lambda r: abs(r - q[i3]))
        if "wrist" in names:
            q[i5] = math.pi * round(q[i5] / math.pi)
        if "overhead" in names:
            nearest = self._overhead_root_nearest(float(q[i2]), float(q[i3]))
            for _ in range(_NEWTON_STEPS):
                f = self.factors(q)
                step = f.measure[1] / f.gradient[1, i2]
                q[i2] -= step
                if abs(step) < 1e-15:
                    break
            on_root = abs(self.factors(q).measure[1]) <= OVERHEAD_ROOT_TOL
            if not (on_root and abs(q[i2] - nearest) <= OVERHEAD_ROOT_MATCH):
                q[i2] = nearest
        return q

    def _overhead_root_nearest(self, q2: float, q3: float) -> float:
        """The root of s_o(·, q3) nearest q2 (rad), in closed form."""
        c3, s3 = math.cos(q3), math.sin(q3)
        C = self.a2 + self.a3 * c3 - self.d4 * s3
        S = -self.a3 * s3 - self.d4 * c3
        base = math.atan2(S, C) + math.pi / 2
        k0 = round((q2 - base) / math.pi)
        roots = [base + k * math.pi for k in range(k0 - 1, k0 + 2)]
        return min(roots, key=lambda r: abs(r - q2))

    def move_measure(
        self, q: Sequence[float] | np.ndarray, name: str, target: float, *, where: str = ""
    ) -> np.ndarray:
        """q (rad) moved by minimum-norm joint-space Newton steps until sᵢ = ``target``
        (|sᵢ − target| < 1e-13, in sᵢ's units: m, or dimensionless for the wrist).

        Raises:
            UnknownNameError: ``name`` is not a PUMA singularity.
            ConfigurationError: no convergence in 50 steps (target out of reach);
                the message starts with ``where`` if given.
        """
        if name not in self.names:
            raise UnknownNameError("singularity", name, self.names, where=where)
        i = self.names.index(name)
        x = np.array(q, float)
        for _ in range(_NEWTON_STEPS):
            f = self.factors(x)
            r = f.measure[i] - target
            if abs(r) < 1e-13:
                return x
            g = f.gradient[i]
            x = x - r * g / float(g @ g)
        prefix = f"{where}: " if where else ""
        raise ConfigurationError(
            f"{prefix}cannot move the start to s_{name} = {target:.6g} "
            "(start.measure out of reach?)"
        )
