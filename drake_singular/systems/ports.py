"""The ports every controller kind has (SingularityController, the OSC baselines,
DiffIkController), named and sized once.

Sizes are in terms of the arm: ``n_x`` = n_q + n_v state entries, ``n_u`` actuators and
``k`` singularities of the model. All quantities in the world frame W, SI units.
"""

from __future__ import annotations

from typing import NamedTuple


class PortSpec(NamedTuple):
    """A port's name, its size rule (``n_x``, ``n_u``, ``k``, ``6k`` or a number) and
    what it carries."""

    name: str
    size: str
    doc: str


#: Inputs, in declaration order. ``X_WE_desired`` is abstract (a RigidTransform).
CONTROLLER_INPUTS: tuple[PortSpec, ...] = (
    PortSpec("estimated_state", "n_x", "[q; v] of the arm (rad, rad/s)"),
    PortSpec("X_WE_desired", "abstract", "desired pose of Ep (RigidTransform)"),
    PortSpec("V_WE_desired", "6", "desired spatial velocity [ω; v] (rad/s, m/s)"),
    PortSpec("A_WE_desired", "6", "desired spatial acceleration [α; a] (rad/s², m/s²)"),
)

#: Outputs, in declaration order.
CONTROLLER_OUTPUTS: tuple[PortSpec, ...] = (
    PortSpec("actuation", "n_u", "actuator torques (N·m), clipped to the effort limits"),
    PortSpec("singularity_measures", "k", "sᵢ(q), in singularity_names() order"),
    PortSpec("singularity_active", "k", "1 inside the neighbourhood |sᵢ| < εᵢ, else 0"),
    PortSpec("singular_directions", "6k", "each singularity's unit direction [ω; v]"),
    PortSpec("task_error", "6", "[rotation vector (rad); position (m)], desired vs actual"),
    PortSpec("actuation_clipped", "n_u", "1 where the torque was clipped to its limit"),
    PortSpec("input_fault", "1", "1 when on_invalid_input='hold' replaced a bad input"),
)

INPUT_NAMES: tuple[str, ...] = tuple(p.name for p in CONTROLLER_INPUTS)
OUTPUT_NAMES: tuple[str, ...] = tuple(p.name for p in CONTROLLER_OUTPUTS)

#: The outputs a scenario run logs every step (all but ``input_fault``), in this order.
LOGGED_OUTPUTS: tuple[str, ...] = OUTPUT_NAMES[:-1]


def port_size(spec: PortSpec, *, n_x: int, n_u: int, k: int) -> int:
    """The size of a vector port for an arm with ``n_x`` states, ``n_u`` actuators and
    ``k`` singularities (ValueError for the abstract ``X_WE_desired``)."""
    sizes = {"n_x": n_x, "n_u": n_u, "k": k, "6k": 6 * k}
    if spec.size in sizes:
        return sizes[spec.size]
    return int(spec.size)
