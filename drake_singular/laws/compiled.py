"""The Chang–Khatib law compiled (numba kernels of :mod:`drake_singular.kernels`).

:class:`CompiledChangKhatibLaw` is :class:`~drake_singular.laws.chang_khatib.ChangKhatibLaw`
whose controller tick runs in compiled code on arrays: the analytic PUMA 560 analysis
from J and X_WE (no further Drake calls), the Type 1/Type 2 targets, the singular-frame
reduction, the blend over subsets, the prioritized hierarchy, OSC, clipping and the
never-NaN fallback. The readable numpy law stays the oracle: ``compute`` (the TorqueLaw
interface, on OpSpaceTerms and a singularity list) is the inherited numpy one; the
controller calls :meth:`tick_into` on the plant terms. Tested against the oracle to 1e-9
relative in τ (``tests/test_kernels_*.py``).

Applies to the analytic PUMA model with every task row controlled and E on link6's body;
the numeric model with its closed form gets
:class:`~drake_singular.laws.compiled_numeric.CompiledNumericLaw` (which also honours its
``coupling``, ``hold_jacobian``, remembered sides and the posture level); elsewhere
:meth:`CompiledChangKhatibLaw.from_setup` returns the numpy law.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.core.errors import NumbaPerformanceWarning
from pydrake.multibody.tree import JacobianWrtVariable

from drake_singular.kernels import layout as L
from drake_singular.kernels.buffers import TickBuffers, pack_gains, pack_joint_check
from drake_singular.kernels.chang_khatib import puma_tick as _puma_tick
from drake_singular.kernels.inputs import check_inputs
from drake_singular.kernels.rate import limit_rate
from drake_singular.kernels.tick_check import ANALYSED, FINITE, NEEDS_ORACLE
from drake_singular.laws.base import LawSetup
from drake_singular.laws.chang_khatib import ChangKhatibLaw, ControllerGains
from drake_singular.laws.joint_space import speed_guard_speeds
from drake_singular.singularities.puma560 import PUMA560_JOINT_NAMES, Puma560Singularities

# The kernels take Drake's arrays as they come (column-major matrices, strided views), so
# numba compiles one specialization and no copy is made per tick; numba then warns at compile
# time that '@' is faster on contiguous arrays. That is the trade made on purpose: keep it out
# of users' output (only for this package's kernels; numba names the module by its file path).
warnings.filterwarnings(
    "ignore", category=NumbaPerformanceWarning, module=r".*drake_singular[/\\.]kernels([/\\.]|$)"
)

__all__ = ["BAD_INPUT_PORT", "CompiledChangKhatibLaw", "puma_constants", "warm_up"]

#: The compiled tick (a numba Dispatcher; typed here for the callers).
puma_tick: Callable[..., int] = _puma_tick

#: The input port named by check_inputs' code (the numpy path's ValueError names it too).
BAD_INPUT_PORT = {
    1: "estimated_state",
    2: "V_WE_desired",
    3: "A_WE_desired",
    4: "X_WE_desired",
    5: "X_WE_desired",
}


class CompiledChangKhatibLaw(ChangKhatibLaw):
    """ChangKhatibLaw with the compiled PUMA tick (:meth:`tick_into`).

    Args: those of ChangKhatibLaw (``type1_targets`` is the PUMA's own, compiled), and
        ``puma``: ``(pc, idx)`` from :func:`puma_constants`.
    """

    compiled = True
    #: the numeric model's law (laws.compiled_numeric) takes the other tick interface
    numeric = False

    def __init__(self, *, puma: tuple[np.ndarray, np.ndarray], names: tuple, **kwargs: Any):
        super().__init__(**kwargs)
        cfg = self.config
        self.cfg = pack_gains(cfg.gains, cfg.dt)
        self.postures = np.array([float(cfg.postures.get(nm, 1.0)) for nm in names])
        self.excluded = np.asarray(cfg.excluded_rows, dtype=np.int64).reshape(-1)
        # writeable C-contiguous copies: the one specialization warm_up compiles
        self.limits = np.array(self.effort_limits, dtype=float)
        self.pc, self.idx = (np.array(a) for a in puma)
        self.n, self.k = self.limits.shape[0], len(names)
        self._pack_joint_space()

    def _pack_joint_space(self) -> None:
        """The constants of the compiled joint-space check (``jc``, kernels.tick_check): where
        it holds, the tick runs the numpy law instead (:meth:`tick_into`)."""
        cfg, n = self.config, self.n
        lim, vel = cfg.joint_limits, cfg.velocity_limits
        self.lo_edge = np.full(n, -np.inf) if lim is None else lim.lower + lim.buffer
        self.hi_edge = np.full(n, np.inf) if lim is None else lim.upper - lim.buffer
        g = cfg.gains
        kp = np.repeat([g.kp_orientation, g.kp_position], 3)
        kd = np.repeat([g.kd_orientation, g.kd_position], 3)
        self.cat_gain = kp / kd
        self.kd_rows = kd
        self.cat_max = np.array([g.max_catchup_angular, g.max_catchup_linear])
        self.limit_fraction = (
            np.zeros(0) if vel is None else np.array(vel.fraction * vel.limits, dtype=float)
        )
        self.speed_damping = 0.0 if vel is None else float(vel.damping)
        # the speed guard, computed by the kernels: [k_d, guard speeds] (empty: off)
        self.guard = (
            np.r_[vel.kd, speed_guard_speeds(vel)] if vel is not None and vel.guard
            else np.zeros(0)
        )  # fmt: skip
        self.eps = np.array(self.pc[L.PC_EPS : L.PC_EPS + self.k])
        # the Type 1 rate bound of the numpy law binds only if the velocity limits are
        # below max_measure_rate (never with the PUMA's default 3 rad/s)
        self.rate_binds = bool(
            vel is not None and g.max_measure_rate > float(np.min(vel.fraction * vel.limits))
        )
        self.jc = pack_joint_check(
            self.rate_binds, self.speed_damping, self.lo_edge, self.hi_edge, self.cat_gain,
            self.cat_max, self.kd_rows, self.eps, self.limit_fraction,
        )  # fmt: skip

    @classmethod
    def from_setup(cls, setup: LawSetup) -> ChangKhatibLaw:  # type: ignore[override]
        """The compiled law where it applies (see the module docstring; the numeric model:
        :class:`~drake_singular.laws.compiled_numeric.CompiledNumericLaw`), else the numpy
        ChangKhatibLaw of the same setup."""
        model = setup.singularities
        from drake_singular.laws.compiled_numeric import CompiledNumericLaw

        numeric = CompiledNumericLaw.from_setup(setup)
        if numeric is not None:
            return numeric
        puma = None
        # the posture level is not compiled (it only acts where the arm is redundant)
        if type(model) is Puma560Singularities and not setup.excluded_rows and not setup.posture:
            puma = puma_constants(model, setup.plant, setup.frame_E, setup.p_EoEp_E)
        if puma is None:
            return ChangKhatibLaw.from_setup(setup)
        # (no posture level and signed measures here: the conditions above)
        return cls(puma=puma, names=tuple(model.names), **ChangKhatibLaw.setup_kwargs(setup))

    def new_buffers(self, nq: int | None = None) -> TickBuffers:
        """One Context's buffers (``nq`` positions in the state, default n)."""
        return TickBuffers(self.n, self.k, nq)

    @staticmethod
    def bad_input(x: Any, V_d: Any, A_d: Any, X_d: np.ndarray) -> str | None:
        """The name of the first bad input port (non-finite, or X_d's rotation not
        orthonormal to 1e-6), or None."""
        return BAD_INPUT_PORT.get(int(check_inputs(x, V_d, A_d, X_d)))

    def tick_into(
        self,
        buf: TickBuffers,
        x: Any,
        X_d: Any,
        V_d: Any,
        A_d: Any,
        held: Any,
        terms: tuple,
        analysis: TickBuffers,
        analysed: bool = False,
    ) -> bool:
        """One tick into ``buf`` from the state x = [q; v], the desired pose X_d (4×4),
        V_d, A_d, the held directions (3k, flat) and the plant terms ``(A, b, g, J, J̇v,
        X_WE)`` of Ep (X_WE 4×4); the singularity analysis of this state is in
        ``analysis.sf/grad/djac`` if ``analysed``, else it is computed there. Returns
        whether the tick needs the joint-space levels the kernels do not compute (a joint
        in its limit buffer, or a command to scale to the velocity limits): then the
        caller runs the numpy law for it instead."""
        code = puma_tick(
            x, X_d, V_d, A_d, held, *terms, self.pc, self.idx, self.cfg, self.postures,
            self.excluded, self.limits, self.jc, self.guard, buf.ws, analysis.sf, analysis.grad,
            analysis.djac, buf.t1, buf.out, ANALYSED if analysed else 0,
        )  # fmt: skip
        buf.finite = bool(code & FINITE)
        buf.fault = False
        return bool(code & NEEDS_ORACLE)

    def hold_into(self, buf: TickBuffers, g: Any, A: Any, v: Any, held: np.ndarray) -> None:
        """The ``on_invalid_input="hold"`` result (gravity plus joint damping) into buf."""
        buf.copy_from(self.hold_result(g, A, v, held))


def puma_constants(
    model: Puma560Singularities, plant: Any, frame_E: Any, p_EoEp_E: Any
) -> tuple[np.ndarray, np.ndarray] | None:
    """(pc, idx) of the analytic PUMA model for the operational point Ep of frame_E:
    DH lengths, shoulder point, the wrist centre in E, εᵢ, and the signs of the joint
    axes z1, z3, z4 in J_ω's columns; idx the joints' velocity indices. None if the
    compiled analysis does not apply (E not on link6's body, q and v indexed apart, or a
    joint axis not ±z of its link frame). One-off Drake queries, at construction only."""
    link6 = plant.GetFrameByName("link6")
    if frame_E.body().index() != link6.body().index():
        return None
    joints = [plant.GetJointByName(nm) for nm in PUMA560_JOINT_NAMES]
    idx = np.array([j.velocity_start() for j in joints], dtype=np.int64)
    if any(j.position_start() != j.velocity_start() for j in joints):
        return None
    ctx = plant.CreateDefaultContext()
    W = plant.world_frame()
    p = np.asarray(p_EoEp_E, dtype=float)
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame_E, p, W, W)
    pc = np.zeros(L.PC_SIZE)
    pc[L.PC_A2], pc[L.PC_A3], pc[L.PC_D3] = model.a2, model.a3, model.d3
    pc[L.PC_D4], pc[L.PC_L3] = model.d4, model.l3
    pc[L.PC_O1 : L.PC_O1 + 3] = model.shoulder_point
    X_E6 = plant.CalcRelativeTransform(ctx, frame_E, link6)
    pc[L.PC_WC_E : L.PC_WC_E + 3] = X_E6.translation() - p
    for i, name in enumerate(("elbow", "overhead", "wrist")):
        pc[L.PC_EPS + i] = model.epsilons[name]
    for i, (frame, joint) in enumerate((("link2", 1), ("link4", 3), ("link5", 4))):
        R = plant.CalcRelativeTransform(ctx, W, plant.GetFrameByName(frame)).rotation()
        c = float(R.matrix()[:, 2] @ J[:3, idx[joint]])
        if abs(abs(c) - 1.0) > 1e-9:
            return None
        pc[L.PC_SIGN + i] = np.sign(c)
    return pc, idx


def warm_up(numeric: bool = True) -> float:
    """Compiles (or loads from numba's disk cache) the compiled tick by running it once
    on a dummy state, with the array layouts the controller passes (Drake's) — the PUMA's
    and, with ``numeric``, the numeric model's
    (:func:`~drake_singular.laws.compiled_numeric.warm_up_numeric`); returns the seconds
    it took. A fresh cache costs the JIT's full
    compile; processes that start later (sweep workers) then load it from disk."""
    import time

    k, n = 3, 6
    t0 = time.perf_counter()
    rng = np.random.default_rng(0)
    buf = TickBuffers(n, k)
    pc = np.zeros(L.PC_SIZE)
    pc[[L.PC_A2, L.PC_A3, L.PC_D3, L.PC_D4, L.PC_L3]] = (0.43, 0.02, 0.15, 0.43, 0.43)
    pc[L.PC_EPS : L.PC_EPS + 3] = 0.1
    pc[L.PC_SIGN : L.PC_SIGN + 3] = 1.0
    # Drake's layouts: column-major matrices (GetAsMatrix4 too), C vectors, and the held
    # discrete state read-only: the specialization the controller runs
    J = np.asfortranarray(rng.standard_normal((6, n)))
    A = np.asfortranarray(J.T @ J + np.eye(n))
    X, z = np.eye(4, order="F"), np.zeros(n)
    held = np.zeros(3 * k)
    held.setflags(write=False)
    jc = pack_joint_check(
        False, 1e-3, np.full(n, -1.0), np.full(n, 1.0), np.ones(6), np.ones(2), np.ones(6),
        np.full(k, 0.1), np.full(n, 3.0),
    )  # fmt: skip
    guard = np.r_[40.0, np.full(n, 2.85)]
    cfg = pack_gains(ControllerGains(), 1e-3)
    x = np.r_[z + 0.3, z]
    for mode in (0, ANALYSED):
        puma_tick(x, X.copy(order="F"), np.zeros(6), np.zeros(6), held, A, z.copy(), z.copy(),
                  J, np.zeros(6), X.copy(order="F"), pc, np.arange(n, dtype=np.int64), cfg,
                  np.ones(k), np.zeros(0, np.int64), np.full(n, 100.0), jc, guard, buf.ws, buf.sf,
                  buf.grad, buf.djac, buf.t1, buf.out, mode)  # fmt: skip
    check_inputs(np.zeros(2 * n), np.zeros(6), np.zeros(6), np.eye(4, order="F"))
    prev = np.zeros(n + 1)  # the rate bound's reference: a read-only discrete state, too
    prev.setflags(write=False)
    limit_rate(buf.tau, prev, np.full(n, np.inf))
    if numeric:
        from drake_singular.laws.compiled_numeric import warm_up_numeric

        warm_up_numeric()
    return time.perf_counter() - t0
