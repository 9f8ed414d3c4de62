"""The one JSON sanitiser of drake-singular: what every report, row and metrics file goes through.

Rule: numpy scalars become Python scalars, numpy arrays and tuples become lists, mapping
keys become strings, and every **non-finite float (NaN, +inf, -inf) becomes None**, so the
files written with ``json.dumps(jsonable(x), allow_nan=False)`` are strict JSON (``null``,
never a bare ``NaN`` that other parsers reject). A reader treats ``null`` in a numeric
field as "not finite in the run". Everything else (str, None, str enums) is kept as is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["jsonable"]


def jsonable(x: Any) -> Any:
    """``x`` as plain JSON values under the module's rule (non-finite floats → None)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x
