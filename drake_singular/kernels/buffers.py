"""One Context's preallocated tick outputs and the packing of the kernels' inputs.

:class:`TickBuffers` are views into one flat array the kernels write (layout in
:mod:`.layout`), so a tick allocates nothing the kernels do not need. numpy only: the
Drake side (the PUMA constants, the LeafSystem) lives in ``laws`` and ``systems``.
"""

from __future__ import annotations

import numpy as np

from drake_singular.kernels import layout as L

#: The tick outputs a TickBuffers holds (the fields of laws.base.TickResult but the flags).
OUTPUT_FIELDS = (
    "tau",
    "tau_unclipped",
    "clipped",
    "task_error",
    "measures",
    "active",
    "weights",
    "directions",
    "held",
)


class TickBuffers:
    """One tick's outputs (views of ``out``) and the kernels' scratch for one Context.

    Attributes (SI, W): tau, tau_unclipped, clipped (n); task_error (6); measures,
    active, weights (k); directions (k×6, and ``directions_flat`` 6k); held (k×3);
    finite, fault (bool). Scratch: sf, grad, djac, t1 and ``ws`` (the per-call copies of
    kernels.tick_check, for ``nq`` positions, default n).
    """

    __slots__ = (
        "out",
        *OUTPUT_FIELDS,
        "directions_flat",
        "finite",
        "fault",
        "sf",
        "grad",
        "djac",
        "t1",
        "ws",
    )

    def __init__(self, n: int, k: int, nq: int | None = None):
        off = L.out_offsets(n, k)
        self.out = np.zeros(off["size"][1])

        def view(name: str) -> np.ndarray:
            a, b = off[name]
            return self.out[a:b]

        self.tau = view("tau")
        self.tau_unclipped = view("tau_unclipped")
        self.clipped = view("clipped")
        self.task_error = view("task_error")
        self.measures = view("measures")
        self.active = view("active")
        self.weights = view("weights")
        self.directions_flat = view("directions")
        self.directions = self.directions_flat.reshape(k, 6)
        self.held = view("held").reshape(k, 3)
        self.finite = True
        self.fault = False
        self.sf = np.zeros((k, L.SF_COLS))
        self.grad = np.zeros((k, n))
        self.djac = np.zeros((k, 3, n))
        self.t1 = np.zeros((k, 4))
        self.ws = np.zeros(ws_size(n if nq is None else nq, n, k))

    def copy_from(self, other: object) -> None:
        """The outputs and flags of ``other`` (a TickBuffers or a TickResult) into self."""
        for name in OUTPUT_FIELDS:
            getattr(self, name)[...] = getattr(other, name)
        self.finite = bool(other.finite)
        self.fault = bool(other.fault)


def ws_size(nq: int, n: int, k: int) -> int:
    """Length of a ``ws`` array (layout: kernels.tick_check)."""
    return nq + n + 9 + 3 + 3 * k + 9 + 3


def pack_joint_check(
    rate_binds,
    damping,
    lo_edge,
    hi_edge,
    cat_gain,
    cat_max,
    kd_rows,
    eps,
    limit_fraction,
) -> np.ndarray:
    """The ``jc`` array (layout: kernels.tick_check)."""
    lf = np.asarray(limit_fraction, dtype=float).reshape(-1)
    head = np.array([1.0 if rate_binds else 0.0, float(damping), float(lf.shape[0])])
    parts = (head, lo_edge, hi_edge, cat_gain, cat_max, kd_rows, eps, lf)
    return np.concatenate([np.asarray(a, dtype=float).reshape(-1) for a in parts])


def pack_gains(gains: object, dt: float) -> np.ndarray:
    """ControllerGains and the control period (s) as the kernels' ``cfg`` array."""
    cfg = np.zeros(L.CFG_SIZE)
    for i, name in enumerate(L.CFG_FIELDS):
        cfg[i] = float(getattr(gains, name))
    cfg[L.DT] = float(dt)
    return cfg


def pack_singularities(sings: object, buf: TickBuffers) -> None:
    """A model's list of Singularity into buf.sf/grad/djac/t1 (no Type 1 task map:
    the kernels use rate control, as the numpy law does for a model returning None)."""
    sf, grad, djac = buf.sf, buf.grad, buf.djac
    sf[:] = 0.0
    djac[:] = 0.0
    buf.t1[:] = 0.0
    for i, s in enumerate(sings):  # type: ignore[call-overload]
        row = sf[i]
        row[L.SF_MEAS] = s.measure
        row[L.SF_EPS] = s.epsilon
        row[L.SF_KIND] = 0.0 if s.kind == "rotational" else 1.0
        row[L.SF_TYPE] = s.type
        row[L.SF_BIAS] = s.measure_bias
        row[L.SF_REACH] = s.reach_sign
        row[L.SF_DIR : L.SF_DIR + 6] = s.direction
        if s.turn_axis is not None:
            row[L.SF_HASTURN] = 1.0
            row[L.SF_TURN : L.SF_TURN + 3] = s.turn_axis
        grad[i] = s.gradient
        if s.direction_jacobian is not None:
            djac[i] = s.direction_jacobian
