"""Array layouts shared by the kernels and their Python adapter (plain int constants).

A model's singularities at one state are a struct of arrays:

- ``sf`` (k × SF_COLS): per singularity, the scalars and small vectors below;
- ``grad`` (k × n): ∂sᵢ/∂q;
- ``djac`` (k × 3 × n): ∂(3-D axis of the direction)/∂q (zeros where the model has none).

``cfg`` holds the gains (ControllerGains, SI units) and the control period; ``t1``
(k × 4) the Type 1 targets [available, s_d, ṡ_d, s̈_d]; ``out`` the tick's outputs,
sliced by :func:`out_size`'s offsets.
"""

# sf columns
#: Relative cut-off of a Type 2 direction task's J_c A⁻¹ Nᵀ J_cᵀ (its eigenvalues below
#: this × max(w_max, 1) are dropped): a direction the null space can turn c along only
#: with 1000× the effort of the best one is treated as unreachable, not pushed at a gain
#: of up to 1/cut-off (laws.chang_khatib uses the same value; see BUILD_NOTES).
DIRECTION_RCOND = 1e-3
#: A Type 2 direction's turn twist (rad of the hand along c per rad c turns) below which
#: a turn's sense is chosen by nearness alone: over a quarter turn it rotates the hand by
#: less than 2 µrad (and at an exact lock the twist is rounding). laws.targets.type2_target.
TWIST_NEGLIGIBLE = 1e-6
#: Singular values of the reduced Jacobian at or below this fraction of its largest count
#: as its null space (laws.targets.turn_twist).
NULL_RCOND = 1e-9
#: ... and a 2×2 Gram matrix of its turns of c with det ≤ this × trace² counts as rank one
#: (singular values 1e-6 apart; laws.targets.plane_pinv_rows).
PLANE_RCOND = 1e-12
#: ... and nothing turns c where that matrix's trace is at or below this (|D| ≤ 1e-12 rad of
#: c per rad of a unit null motion: rounding, as at the PUMA's overhead+wrist double lock,
#: where the one null motion is the wrist's counter-rotation and D ≈ 1e-33; H/tr² of it was
#: 1e66).
PLANE_TINY = 1e-24
#: A rotational Type 2 direction's F* withholds the demanded motion ⟂ c fully once the
#: demand is this many times turn_angular_speed (laws.targets.withheld_fraction).
WITHHELD_FULL_RATIO = 10.0
#: A mapped Type 1 target's filter changes its acceleration by at most this many times
#: a_max·k_d per second (laws.targets.filtered_type1_target). Measured on puma_space's
#: elbow families: at 0.5 and 1 the filter lagged fast exits from the exact lock (grid_elbow
#: 42 → 32 of 48 passing); at 4 and 6 the re-entries of an over-reach stepped the torque
#: again (elbow_overreach 22 → 19 → 10 of 50); at 2 every family passed as before or more.
TYPE1_FILTER_JERK = 2.0

SF_MEAS = 0  # sᵢ (m or dimensionless)
SF_EPS = 1  # εᵢ
SF_KIND = 2  # 0 rotational, 1 translational
SF_TYPE = 3  # 1 or 2
SF_BIAS = 4  # vᵀ∇²sᵢ v
SF_REACH = 5  # Type 1 reach sign, ±1 or 0
SF_HASTURN = 6  # 1 if SF_TURN holds a turn axis
SF_DIR = 7  # 6 columns: direction [ω; v] (unit, W)
SF_TURN = 13  # 3 columns: turn axis (unit, W)
SF_COLS = 16

# cfg entries (ControllerGains, then the control period)
KP_ORI = 0
KD_ORI = 1
KP_POS = 2
KD_POS = 3
KP_MEAS = 4
KD_MEAS = 5
KP_DIR = 6
KD_DIR = 7
KD_NULL = 8
BLEND = 9
MAX_MEAS_RATE = 10
MAX_MEAS_ACCEL = 11
TURN_ANG_SPEED = 12
MAX_TURN_RATE = 13
MAX_CATCHUP_ANG = 14
MAX_CATCHUP_LIN = 15
TURN_LIN_SPEED = 16
DT = 17
CFG_SIZE = 18

CFG_FIELDS = (
    "kp_orientation",
    "kd_orientation",
    "kp_position",
    "kd_position",
    "kp_measure",
    "kd_measure",
    "kp_direction",
    "kd_direction",
    "kd_null",
    "blend",
    "max_measure_rate",
    "max_measure_accel",
    "turn_angular_speed",
    "max_turn_rate",
    "max_catchup_angular",
    "max_catchup_linear",
    "turn_linear_speed",
)

# PUMA constants (pc): DH lengths (m), shoulder point o1 (W, m), the wrist centre in
# E relative to Ep (m), εᵢ, and the signs relating J_ω's columns to the frame z axes.
PC_A2 = 0
PC_A3 = 1
PC_D3 = 2
PC_D4 = 3
PC_L3 = 4
PC_O1 = 5  # 3
PC_WC_E = 8  # 3
PC_EPS = 11  # 3: elbow, overhead, wrist
PC_SIGN = 14  # 3: z1, z3, z4
PC_SIZE = 17


def out_offsets(n: int, k: int) -> dict:
    """name -> (start, stop) in the flat ``out`` buffer of a tick."""
    sizes = (
        ("tau", n),
        ("tau_unclipped", n),
        ("clipped", n),
        ("task_error", 6),
        ("measures", k),
        ("active", k),
        ("weights", k),
        ("directions", 6 * k),
        ("held", 3 * k),
        ("finite", 1),
    )
    out, i = {}, 0
    for name, size in sizes:
        out[name] = (i, i + size)
        i += size
    out["size"] = (0, i)
    return out
