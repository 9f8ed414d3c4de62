"""Robot facts for the tests, read from the model files (the one source of truth).

``read_puma_dh`` reads the PUMA 560's DH lengths from the joint origins of a parsed
``puma560.urdf`` (joint i+1's origin in link i is (a_i, 0, d_i); see the model file's
header), independently of the library's singularity code. ``PUBLISHED_DH`` holds the
published values (/work/shared/docs/puma560.md, Corke's toolbox) only to check the model
against them. ``Arm`` bundles a finalized plant, one frame and a Context.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_singular.robots import get_robot


class PumaDH(NamedTuple):
    """PUMA 560 DH lengths (m), standard convention."""

    d1: float  # pedestal height (the shoulder point's z)
    a2: float
    a3: float
    d3: float
    d4: float

    @property
    def l3(self) -> float:
        """|(a3, d4)|: the shoulder-to-wrist-centre length of the forearm (m)."""
        return float(np.hypot(self.a3, self.d4))

    @property
    def q3_elbow_lock(self) -> float:
        """q3 (rad) of the elbow lock s_e = d4·cos q3 + a3·sin q3 = 0 (stretched side)."""
        return float(np.arctan2(-self.d4, self.a3))


#: The published table (Corke's toolbox, standard DH), for checking the model only.
PUBLISHED_DH = PumaDH(d1=0.6718, a2=0.4318, a3=0.0203, d3=0.15005, d4=0.4318)


def read_puma_dh(plant: MultibodyPlant) -> PumaDH:
    """The DH lengths of the PUMA in ``plant``, from its joints' origins (m)."""

    def origin(joint: str) -> np.ndarray:
        frame = plant.GetJointByName(joint).frame_on_parent()
        return frame.GetFixedPoseInBodyFrame().translation()

    return PumaDH(
        d1=float(origin("joint2")[2]),
        a2=float(origin("joint3")[0]),
        a3=float(origin("joint4")[0]),
        d3=float(origin("joint4")[2]),
        d4=float(origin("joint5")[2]),
    )


@functools.cache
def puma_dh() -> PumaDH:
    """``read_puma_dh`` of the shipped model (for module-level constants)."""
    return read_puma_dh(get_robot("puma560").make_plant())


def puma_factors(q, dh: PumaDH):
    """(s_e, s_o, s_w) of method.md: elbow, overhead and wrist factors of det J."""
    c2, c3, s3 = np.cos(q[1]), np.cos(q[2]), np.sin(q[2])
    c23, s23 = np.cos(q[1] + q[2]), np.sin(q[1] + q[2])
    s_e = dh.d4 * c3 + dh.a3 * s3
    s_o = dh.a2 * c2 + dh.a3 * c23 - dh.d4 * s23
    return s_e, s_o, np.sin(q[4])


class Arm:
    """A finalized plant with one frame, a Context and the Jacobian of the frame's origin.

    The Context ``ctx`` is shared by whoever holds the Arm: every method sets q first
    (``set``), and a test that needs a Context of its own calls ``context()``.
    """

    def __init__(self, plant, frame_name, rows=slice(0, 6)):
        self.plant = plant
        self.ctx = plant.CreateDefaultContext()
        self.frame = plant.GetFrameByName(frame_name)
        self.W = plant.world_frame()
        self.rows = rows

    def context(self, q=None, v=None):
        """A fresh Context of the plant, at q and v if given."""
        ctx = self.plant.CreateDefaultContext()
        if q is not None:
            self.plant.SetPositions(ctx, np.asarray(q, float))
        if v is not None:
            self.plant.SetVelocities(ctx, np.asarray(v, float))
        return ctx

    def set(self, q):
        self.plant.SetPositions(self.ctx, np.asarray(q, float))
        return self.ctx

    def J(self, q):
        self.set(q)
        J = self.plant.CalcJacobianSpatialVelocity(
            self.ctx, JacobianWrtVariable.kV, self.frame, np.zeros(3), self.W, self.W
        )
        return J[self.rows]

    def X(self, q):
        self.set(q)
        return self.plant.CalcRelativeTransform(self.ctx, self.W, self.frame)
