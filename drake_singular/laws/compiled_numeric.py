"""The Chang–Khatib law compiled for the numeric singularity model.

:class:`CompiledNumericLaw` is :class:`~drake_singular.laws.chang_khatib.ChangKhatibLaw`
with :class:`~drake_singular.singularities.numeric.GenericSingularities` whose tick runs
in numba kernels (:func:`drake_singular.kernels.numeric_tick.numeric_step`, one call
per tick on Drake's arrays, around ``numeric_tick``): the model's
closed-form analysis from J and Ep, the remembered sides of its unsigned measures, the
couplings and hold Jacobians of offset wrists, the Type 1 rates bounded by the velocity
limits, the posture task of a redundant arm, the law. The numpy model and law stay the
oracle (tests/test_laws_compiled_numeric.py: τ to 1e-9 relative).

Selected by :meth:`CompiledChangKhatibLaw.from_setup
<drake_singular.laws.compiled.CompiledChangKhatibLaw.from_setup>` when the model is a
``GenericSingularities`` with closed-form derivatives (a serial chain of revolute and
prismatic joints from the world to E) built on the controller's plant, frame and point.
**Fallback** — the controller runs the numpy model and law for the tick
(:meth:`~CompiledNumericLaw.tick_into` returns True), equal to the kernels to 1e-9 where
both apply:

- the analysis kernel does not apply: exactly at a translational singularity with
  rotational directions reported (σ(J_v) ≤ 1e-8 σ_max: the numpy model's own
  finite-difference fallback), or an SVD LAPACK does not finish;
- a joint inside its position-limit buffer (the limit levels are not compiled);
- the commanded task speed must be scaled to the joint velocity limits.

Models with a joint of another type (or ``derivatives="finite_difference"``) never get
this law: ``from_setup`` returns the numpy law for them.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from drake_singular.kernels import layout as L
from drake_singular.kernels.buffers import TickBuffers, pack_gains, pack_joint_check
from drake_singular.kernels.coupled import NUM_SF_COLS
from drake_singular.kernels.numeric import NF_SIZE, NF_WITHIN
from drake_singular.kernels.numeric_tick import FALLBACK, FINITE, NEEDS_ORACLE, PP_SIZE
from drake_singular.kernels.numeric_tick import numeric_step as _numeric_step
from drake_singular.laws.base import LawSetup
from drake_singular.laws.compiled import CompiledChangKhatibLaw
from drake_singular.singularities.base import CONTROL_RADIUS, ROTATIONAL, TRANSLATIONAL
from drake_singular.singularities.numeric import GenericSingularities

__all__ = ["CompiledNumericLaw", "NumericTickBuffers", "numeric_constants", "warm_up_numeric"]

#: The compiled tick (a numba Dispatcher; typed here for the callers).
numeric_step: Callable[..., int] = _numeric_step


class NumericTickBuffers(TickBuffers):
    """TickBuffers plus the numeric model's arrays: hold Jacobians, the new sides, the
    lost rows, and whether the kernels applied (``fallback`` False)."""

    __slots__ = ("hold", "sides", "lost", "fallback", "sides_valid")

    def __init__(self, n: int, k: int):
        super().__init__(n, k)
        self.sf = np.zeros((k, NUM_SF_COLS))
        self.hold = np.zeros((k, 3, n))
        self.sides = np.zeros((k, n))
        self.lost = np.zeros((k, 6))
        self.fallback = False
        self.sides_valid = False

    def copy_from(self, other: object) -> None:
        super().copy_from(other)
        sides = getattr(other, "sides", None)
        self.sides_valid = sides is not None
        if sides is not None:
            self.sides[...] = sides


def numeric_constants(model: GenericSingularities, setup: LawSetup) -> tuple | None:
    """(rows, tpos, rpos, chain, nf, ni) of ``model`` for the analysis kernel, or None if
    the kernel does not apply (no closed form, or a model of another plant, frame or
    operational point than the controller's)."""
    if not model.uses_closed_form or model.plant is not setup.plant:
        return None
    frame = model._frame_E
    if frame.index() != setup.frame_E.index() or not np.array_equal(model._p, setup.p_EoEp_E):
        return None
    assert model._serial is not None
    nf = np.zeros(NF_SIZE)
    nf[0] = model.characteristic_length
    nf[1] = model._eps_t
    rot_names = [nm for nm in model.names if nm.startswith("rot")]
    nf[2] = model.epsilons[rot_names[0]] if rot_names else 1.0
    nf[3:6] = model._o_ref
    nf[NF_WITHIN] = CONTROL_RADIUS  # as model.analyze_for_control
    ni = np.array([model._k[TRANSLATIONAL], model._k[ROTATIONAL]], dtype=np.int64)
    ints = (model._rows, model._trans, model._rot, model._serial)
    return tuple(np.array(a, dtype=np.int64).reshape(-1) for a in ints) + (nf, ni)


class CompiledNumericLaw(CompiledChangKhatibLaw):
    """ChangKhatibLaw with the compiled numeric-model tick (:meth:`tick_into`).

    Args: those of ChangKhatibLaw, ``constants`` from :func:`numeric_constants` and the
        model's ``names``.
    """

    compiled = True

    def __init__(self, *, constants: tuple, names: tuple, epsilons: np.ndarray, **kwargs: Any):
        super(CompiledChangKhatibLaw, self).__init__(**kwargs)
        cfg = self.config
        self.constants = constants
        self.names = names
        base = L.CFG_SIZE
        vel = cfg.velocity_limits
        self.limits = np.array(self.effort_limits, dtype=float)
        self.n, self.k = self.limits.shape[0], len(names)
        cfg_arr = np.zeros(base + (0 if vel is None else self.n + 1))
        cfg_arr[:base] = pack_gains(cfg.gains, cfg.dt)
        if vel is not None:  # the Type 1 rates' bound (measure_rate_scale)
            cfg_arr[base : base + self.n] = vel.limits
            cfg_arr[base + self.n] = vel.fraction
        self.cfg = cfg_arr
        self.postures = np.array([float(cfg.postures.get(nm, 1.0)) for nm in names])
        self.excluded = np.asarray(cfg.excluded_rows, dtype=np.int64).reshape(-1)
        self.pp = np.zeros(PP_SIZE)
        if cfg.posture is not None:
            self.pp[:] = (1.0, cfg.posture.kp, cfg.posture.kd, cfg.posture.max_speed)
        self.model_eps = np.asarray(epsilons, dtype=float)
        self._pack_joint_space()
        # the velocity-limit check (needs_oracle): the uncontrolled rows first, always
        # left out (measure 0, ε 1: weight 1), then the singularities' lost rows
        ne = self.excluded.shape[0]
        self.check_dirs = np.zeros((ne + self.k, 6))
        for a, r in enumerate(self.excluded):
            self.check_dirs[a, r] = 1.0
        self.check_meas = np.zeros(ne + self.k)
        self.check_eps = np.concatenate([np.ones(ne), self.model_eps])
        self._zero_q = np.zeros(self.n)
        self._zero_sides = np.zeros(self.k * self.n)
        self.step_jc = pack_joint_check(
            False, self.speed_damping, self.lo_edge, self.hi_edge, self.cat_gain,
            self.cat_max, self.kd_rows, self.check_eps, self.limit_fraction,
        )  # fmt: skip

    def _pack_joint_space(self) -> None:
        # the PUMA law's packing reads εᵢ from its constants' PC_EPS slots
        self.pc = np.zeros(L.PC_EPS + self.k)
        self.pc[L.PC_EPS :] = self.model_eps
        super()._pack_joint_space()
        self.rate_binds = False  # the Type 1 rate bound is compiled (kernels.coupled)

    @classmethod
    def from_setup(cls, setup: LawSetup) -> Any:  # type: ignore[override]
        """The compiled numeric law where it applies (module docstring), else None."""
        model = setup.singularities
        if type(model) is not GenericSingularities:
            return None
        constants = numeric_constants(model, setup)
        if constants is None:
            return None
        from drake_singular.laws.chang_khatib import ChangKhatibLaw

        eps = np.array([model.epsilons[nm] for nm in model.names])
        return cls(
            constants=constants,
            names=tuple(model.names),
            epsilons=eps,
            **ChangKhatibLaw.setup_kwargs(setup),
        )

    numeric = True

    def new_buffers(self, nq: int | None = None) -> NumericTickBuffers:  # type: ignore[override]
        """One Context's output buffers."""
        return NumericTickBuffers(self.n, self.k)

    def tick_into(  # type: ignore[override]
        self,
        buf: NumericTickBuffers,
        x: Any,
        X_d: Any,
        V_d: Any,
        A_d: Any,
        held: Any,
        terms: tuple,
        sides: Any = None,
        q_nominal: Any = None,
    ) -> bool:
        """One tick into ``buf`` in one kernel call
        (:func:`~drake_singular.kernels.numeric_tick.numeric_step`), on Drake's arrays
        as the controller reads them: the state x = [q; v], the desired pose X_d as a 4×4
        matrix, the held directions (k×3) and the remembered sides (k×n) flat or not,
        ``terms`` = (A, b, g, J, J̇v, X_WE: the 4×4 pose of Ep). Returns whether the tick
        needs the numpy model and law (module docstring): ``buf.fallback`` where the
        kernels do not apply, or a joint-space level acts (the speed guard binds, a joint
        is in its limit buffer, the command scales to the velocity limits: the checks of
        ``laws.compiled``, on the lost rows with their couplings after the uncontrolled
        rows)."""
        # a writeable copy: the posture may be a read-only view (one specialization)
        qn = self._zero_q if q_nominal is None else np.array(q_nominal, dtype=float)
        sd = self._zero_sides if sides is None else sides
        code = numeric_step(
            x, X_d, V_d, A_d, held, sd, qn, *terms, *self.constants, self.pp, self.cfg,
            self.postures, self.excluded, self.limits, self.step_jc, self.guard,
            self.check_dirs, self.check_meas, buf.sf, buf.grad, buf.djac, buf.hold, buf.t1,
            buf.sides, buf.lost, buf.out,
        )  # fmt: skip
        status = code & ~NEEDS_ORACLE
        buf.fallback = status == FALLBACK
        buf.finite = status == FINITE
        buf.fault = False
        buf.sides_valid = not buf.fallback
        return buf.fallback or bool(code & NEEDS_ORACLE)

    def hold_into(self, buf: Any, g: Any, A: Any, v: Any, held: np.ndarray) -> None:
        """The ``on_invalid_input="hold"`` result into buf (the sides are kept)."""
        buf.copy_from(self.hold_result(g, A, v, held))
        buf.sides_valid = False


def warm_up_numeric() -> float:
    """Compiles (or loads from numba's disk cache) the numeric-model tick by running it
    once on a dummy planar arm (3 revolute joints about z, task rows ωz, vx, vy; both the
    posture and the damping bottom level), with the array layouts the controller passes
    (Drake's column-major matrices, as :func:`~drake_singular.laws.compiled.warm_up`);
    returns the seconds it took."""
    import time

    from drake_singular.laws.chang_khatib import ControllerGains

    n, k = 3, 2
    t0 = time.perf_counter()
    q = np.array([0.3, 0.4, 0.5])
    J = np.zeros((6, n), order="F")
    x = np.cumsum(0.5 * np.cos(np.cumsum(q))[::-1])[::-1]
    y = np.cumsum(0.5 * np.sin(np.cumsum(q))[::-1])[::-1]
    J[2, :] = 1.0
    J[3, :], J[4, :] = -y, x
    A = np.asfortranarray(np.eye(n) + 0.1)
    X, z = np.eye(4, order="F"), np.zeros(n)  # GetAsMatrix4: column-major
    X[:3, 3] = (x[0], y[0], 0.0)
    terms = (A, z.copy(), z.copy(), J, np.zeros(6), X)
    # the held and sides discrete states are read-only, as Drake hands them over
    held, sides = np.zeros(3 * k), np.zeros(k * n)
    held.setflags(write=False)
    sides.setflags(write=False)
    cfg = np.zeros(L.CFG_SIZE + n)
    cfg[: L.CFG_SIZE] = pack_gains(ControllerGains(), 1e-3)
    cfg[L.CFG_SIZE :] = 3.0
    consts = (
        np.array([2, 3, 4], np.int64), np.array([1, 2], np.int64), np.array([0], np.int64),
        np.arange(n, dtype=np.int64), np.array([1.5, 0.04, 0.07, 0.0, 0.0, 0.0, 2.0]),
        np.array([1, 1], np.int64),
    )  # fmt: skip
    buf = NumericTickBuffers(n, k)
    excluded = np.array([0, 1, 5], np.int64)
    jc = pack_joint_check(
        False, 1e-3, np.full(n, -3.0), np.full(n, 3.0), np.ones(6), np.ones(2), np.ones(6),
        np.full(excluded.shape[0] + k, 0.1), np.full(n, 3.0),
    )  # fmt: skip
    guard = np.r_[40.0, np.full(n, 2.85)]
    check_dirs, check_meas = np.zeros((excluded.shape[0] + k, 6)), np.zeros(excluded.shape[0] + k)
    for on in (1.0, 0.0):
        pp = np.array([on, 25.0, 10.0, 0.5])
        numeric_step(
            np.r_[q, z + 0.1], X.copy(order="F"), np.zeros(6), np.zeros(6), held, sides,
            q.copy(), *terms, *consts, pp, cfg, np.ones(k), excluded, np.full(n, 100.0), jc,
            guard, check_dirs, check_meas, buf.sf, buf.grad, buf.djac, buf.hold, buf.t1,
            buf.sides, buf.lost, buf.out,
        )  # fmt: skip
    return time.perf_counter() - t0
