"""Singularity analysis: factors sᵢ(q), neighbourhoods, singular directions and frames.

One interface, :class:`SingularityModel`, with two implementations:

- :class:`Puma560Singularities` — analytic, from the factorization of det J of the
  PUMA 560 (method.md): elbow lock (Type 1), overhead lock (Type 2), wrist lock
  (Type 2).
- :class:`drake_singular.singularities.numeric.GenericSingularities` — numeric, for any arm
  (SVD of the Jacobian).

Directions are unit 6-vectors ``[ω; v]`` in the world frame W. A *translational*
direction has ω = 0 and is a left null vector of the translational Jacobian block
at the singularity; a *rotational* one has v = 0 and is a left null vector of the
rotational block restricted to the motions that hold the operational point
(for the PUMA: the wrist joints' block). The singular frame is built block-wise
(translational directions rotate the translational block, rotational ones the
rotational block), as in Chang & Khatib (1995), section 4.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Frame, JacobianWrtVariable

TRANSLATIONAL = "translational"
ROTATIONAL = "rotational"


@dataclass
class Singularity:
    """One singularity of the model, evaluated at a configuration.

    Attributes:
        name: e.g. ``"elbow"``.
        type: 1 (the end-effector can be moved along the direction through the
            null space) or 2 (null-space motion only turns the direction).
        measure: sᵢ(q) (m for translational factors of the PUMA, dimensionless for
            the wrist; the generic model reports a singular value in the same units).
        gradient: ∂sᵢ/∂q (n).
        epsilon: εᵢ > 0; the neighbourhood is |sᵢ| < εᵢ (paper eq. 2).
        direction: unit 6-vector ``[ω; v]`` in W.
        kind: ``"translational"`` or ``"rotational"``.
        direction_jacobian: ∂(3-D part of direction)/∂q (3×n), or None.
        measure_bias: (d/dt ∂sᵢ/∂q)·v = vᵀ ∇²sᵢ v, the measure's bias acceleration.
        turn_axis: unit axis (W) about which null-space motion turns the direction
            (Type 2), or None.
        reach_sign: Type 1: the sign (±1) of the displacement along ``direction`` that
            null-space motion produces (second order), 0 if unknown.
    """

    name: str
    type: int
    measure: float
    gradient: np.ndarray
    epsilon: float
    direction: np.ndarray
    kind: str
    direction_jacobian: np.ndarray | None = None
    measure_bias: float = 0.0
    turn_axis: np.ndarray | None = None
    reach_sign: float = 0.0

    @property
    def active(self) -> bool:
        """True inside the neighbourhood |sᵢ| < εᵢ."""
        return abs(self.measure) < self.epsilon

    @property
    def axis(self) -> np.ndarray:
        """The 3-D part of :attr:`direction` (unit)."""
        return self.direction[:3] if self.kind == ROTATIONAL else self.direction[3:]

    def as_dict(self) -> dict:
        return {
            "name": self.name,
            "type": self.type,
            "measure": float(self.measure),
            "epsilon": float(self.epsilon),
            "active": bool(self.active),
            "kind": self.kind,
            "direction": [float(x) for x in self.direction],
            "gradient": [float(x) for x in self.gradient],
        }


class SingularityModel(ABC):
    """Finds the singularities of an arm at a configuration.

    Subclasses evaluate on the control plant's context (q set by the caller).
    ``names`` fixes the order of the measures reported by the controller.
    """

    names: tuple[str, ...] = ()
    epsilons: dict  # name -> εᵢ

    @abstractmethod
    def analyze(
        self, plant: MultibodyPlant, context, v: np.ndarray | None = None
    ) -> list[Singularity]:
        """All singularities of the model (active or not), in ``names`` order."""

    def type1_targets(self, name: str, p_d, v_d, a_d, posture: float):
        """(s_d, ṡ_d, s̈_d) of Type 1 singularity ``name`` for a desired motion of the
        operational point in W (position m, velocity m/s, acceleration m/s²), or None
        if the model has no map from the task to sᵢ (the controller then uses rate
        control).
        """
        return None


_EYE3 = np.eye(3)
_EYE3.setflags(write=False)


def _unit(x: np.ndarray) -> tuple[np.ndarray, float]:
    n = math.sqrt(float(x @ x))  # = np.linalg.norm(x), without its overhead
    return (x / n if n > 0 else x), n


def _unit_jacobian(x: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """∂(x/|x|)/∂q given ∂x/∂q (3×n)."""
    u, n = _unit(x)
    if n == 0:
        return np.zeros_like(dx)
    return (_EYE3 - np.outer(u, u)) @ dx / n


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

    - elbow: unit(p_wc − o1), the shoulder→wrist line (o1: origin of DH frame 1).
      At the elbow lock it is orthogonal to all three arm columns, since the columns
      of joints 2 and 3 are then parallel and normal to it, and the column of joint 1,
      z0 × (p_wc − o1), is always normal to it.
    - overhead: z1, the axis of joint 2 (normal to the arm plane); joints 2 and 3 never
      move the wrist centre along z1, joint 1 does not when s_o = 0.
    - wrist: unit(z3 × z4); the wrist block's columns are z3, z4, z5 and z5 ∥ z3
      when s5 = 0.

    Default εᵢ: elbow 0.04 m, overhead 0.04 m, wrist 0.10 (|q5| < 5.7°). See
    BUILD_NOTES.md for why.
    """

    names = ("elbow", "overhead", "wrist")
    DEFAULT_EPSILONS = {"elbow": 0.04, "overhead": 0.04, "wrist": 0.10}

    def __init__(self, plant: MultibodyPlant, *, epsilons: dict | None = None):
        from drake_singular.robots import PUMA560_JOINT_NAMES, is_puma560

        if not plant.is_finalized():
            raise ValueError("Puma560Singularities: the plant must be finalized")
        if not is_puma560(plant):
            raise ValueError(
                "Puma560Singularities: plant is not a PUMA 560 (needs exactly 6 positions, "
                f"joints {PUMA560_JOINT_NAMES} and body link6); it has "
                f"{plant.num_positions()} positions"
            )
        self.epsilons = dict(self.DEFAULT_EPSILONS)
        for k, val in (epsilons or {}).items():
            if k not in self.epsilons:
                raise ValueError(f"unknown singularity {k!r} for the PUMA 560; known: {self.names}")
            try:
                val = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"epsilon for {k!r} must be a number > 0, got {val!r}") from None
            if not np.isfinite(val) or val <= 0:
                raise ValueError(f"epsilon for {k!r} must be finite and > 0, got {val}")
            self.epsilons[k] = val
        joints = [plant.GetJointByName(n) for n in PUMA560_JOINT_NAMES]
        self._q_index = [j.position_start() for j in joints]

        # DH constants from the joint frames: joint i+1's origin in link i is
        # (a_i, 0, d_i) (see the model file's header).
        def offset(j):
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

    def factors(self, q: np.ndarray) -> dict:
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
        grad = {k: np.zeros(n) for k in self.names}
        hess = {k: np.zeros((n, n)) for k in self.names}
        grad["elbow"][i3] = g_e
        hess["elbow"][i3, i3] = -s_e
        grad["overhead"][i2] = -a2 * s2 + do23
        grad["overhead"][i3] = do23
        h23 = -a3 * c23 + d4 * s23
        H = hess["overhead"]
        H[i2, i2] = h23 - a2 * c2
        H[i2, i3] = H[i3, i2] = H[i3, i3] = h23
        grad["wrist"][i5] = np.cos(q5)
        hess["wrist"][i5, i5] = -s_w
        return {
            "measure": {"elbow": s_e, "overhead": s_o, "wrist": s_w},
            "gradient": grad,
            "hessian": hess,
            "g_e": g_e,
        }

    def analyze(self, plant, context, v=None) -> list[Singularity]:
        q = plant.GetPositions(context)
        if v is None:
            v = plant.GetVelocities(context)
        f = self.factors(q)
        W = plant.world_frame()
        X = {k: plant.CalcRelativeTransform(context, W, fr) for k, fr in self._frames.items()}
        p_wc = X["wc"].translation()
        o1 = X["o1"].translation()
        z1 = X["o1"].rotation().col(2)
        z3 = X["z3"].rotation().col(2)
        z4 = X["z4"].rotation().col(2)

        def jv(frame):
            return plant.CalcJacobianTranslationalVelocity(
                context, JacobianWrtVariable.kV, frame, np.zeros(3), W, W
            )

        def jw(frame):
            return plant.CalcJacobianAngularVelocity(context, JacobianWrtVariable.kV, frame, W, W)

        # elbow: unit(p_wc − o1)
        r = p_wc - o1
        u_e, _ = _unit(r)
        du_e = _unit_jacobian(r, jv(self._frames["wc"]) - jv(self._frames["o1"]))
        # overhead: z1; ż1 = ω_link2 × z1
        dz1 = -_skew(z1) @ jw(self._frames["o1"])
        # wrist: unit(z3 × z4)
        w = _cross(z3, z4)
        u_w, _ = _unit(w)
        dz3 = -_skew(z3) @ jw(self._frames["z3"])
        dz4 = -_skew(z4) @ jw(self._frames["z4"])
        du_w = _unit_jacobian(w, -_skew(z4) @ dz3 + _skew(z3) @ dz4)

        reach = {"elbow": -1.0 if f["g_e"] > 0 else 1.0}
        out = []
        for name, kind, typ, axis, daxis, turn in (
            ("elbow", TRANSLATIONAL, 1, u_e, du_e, None),
            ("overhead", TRANSLATIONAL, 2, z1, dz1, np.array([0.0, 0.0, 1.0])),
            ("wrist", ROTATIONAL, 2, u_w, du_w, z3),
        ):
            direction = np.zeros(6)
            if kind == ROTATIONAL:
                direction[:3] = axis
            else:
                direction[3:] = axis
            out.append(
                Singularity(
                    name=name,
                    type=typ,
                    measure=float(f["measure"][name]),
                    gradient=f["gradient"][name],
                    epsilon=self.epsilons[name],
                    direction=direction,
                    kind=kind,
                    direction_jacobian=daxis,
                    measure_bias=float(v @ f["hessian"][name] @ v),
                    turn_axis=turn,
                    reach_sign=reach.get(name, 0.0),
                )
            )
        return out

    def type1_targets(self, name, p_d, v_d, a_d, posture):
        if name != "elbow":
            return None
        return self.elbow_measure_for_point(p_d, v_d, a_d, posture)

    def elbow_measure_for_point(self, p_d, v_d, a_d, posture: float):
        """Desired elbow measure for a desired wrist-centre motion (method.md identity).

        With ρ = |p_d − o1|², the in-plane distance r² = ρ − d3² and
        g = (r² − a2² − l3²)/(2 a2); then s_e = posture·√(l3² − g²). Returns
        (s_d, ṡ_d, s̈_d); a point beyond reach gives s_d = 0 (stretched).
        """
        o1 = self._o1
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

    @property
    def _o1(self) -> np.ndarray:
        # DH frame 1's origin is fixed in W (it lies on joint 1's axis).
        if not hasattr(self, "_o1_cache"):
            ctx = self._plant.CreateDefaultContext()
            self._o1_cache = (
                self._plant.CalcRelativeTransform(
                    ctx, self._plant.world_frame(), self._frames["o1"]
                )
                .translation()
                .copy()
            )
        return self._o1_cache


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of 3-vectors (np.cross costs ~15 µs a call on small arrays)."""
    return np.array(
        (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])
    )


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def singular_frame(directions: list[np.ndarray], kinds: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Block-wise singular frame: (U, E) with U (6×k) the orthonormalized singular
    directions and E (6×(6−k)) an orthonormal basis of the rest.

    Translational directions are orthonormalized within the v block and rotational
    ones within the ω block, so rows of Eᵀ J never mix angular and linear rows.
    """
    blocks = {ROTATIONAL: slice(0, 3), TRANSLATIONAL: slice(3, 6)}
    U_cols, E_cols = [], []
    for kind, sl in blocks.items():
        axes = [d[sl] for d, k in zip(directions, kinds, strict=True) if k == kind]
        basis = np.eye(3)
        if axes:
            M = np.array(axes).T  # 3×k
            Q, _ = np.linalg.qr(np.hstack([M, basis]))
            U3, E3 = Q[:, : len(axes)], Q[:, len(axes) : 3]
        else:
            U3, E3 = np.zeros((3, 0)), basis
        for cols, B in ((U_cols, U3), (E_cols, E3)):
            for j in range(B.shape[1]):
                c = np.zeros(6)
                c[sl] = B[:, j]
                cols.append(c)
    U = np.array(U_cols).T if U_cols else np.zeros((6, 0))
    E = np.array(E_cols).T if E_cols else np.zeros((6, 0))
    return U, E


def reduced_jacobian(J: np.ndarray, directions, kinds) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_r = Eᵀ J: J rotated into the singular frame with the singular rows deleted.

    Returns (J_r, E, U).
    """
    U, E = singular_frame(list(directions), list(kinds))
    return E.T @ J, E, U


def reduced_opspace(J, A, singularities: list[Singularity]):
    """Λ_r, J̄_r and N_rᵀ of the reduced Jacobian for the *active* singularities.

    Returns a dict with ``J_r``, ``E``, ``U``, ``Lambda_r``, ``Jbar_r``, ``N_rT``.
    """
    from drake_singular.opspace import dynamically_consistent_inverse, lambda_, null_space_projector

    act = [s for s in singularities if s.active]
    J_r, E, U = reduced_jacobian(J, [s.direction for s in act], [s.kind for s in act])
    Lambda_r = lambda_(J_r, A)
    Jbar_r = dynamically_consistent_inverse(J_r, A, Lambda=Lambda_r)
    N_rT = null_space_projector(J_r, A, Jbar=Jbar_r)
    return {"J_r": J_r, "E": E, "U": U, "Lambda_r": Lambda_r, "Jbar_r": Jbar_r, "N_rT": N_rT}


def wrist_centre_jacobian(plant: MultibodyPlant, context, frame_E: Frame, p_EoEp_E=(0, 0, 0)):
    """Spatial Jacobian (rows [ω; v], in W) of point Ep of frame E."""
    W = plant.world_frame()
    return plant.CalcJacobianSpatialVelocity(
        context, JacobianWrtVariable.kV, frame_E, np.asarray(p_EoEp_E, float), W, W
    )
