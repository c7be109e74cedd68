"""Checks of method options shared by both methods (the approach homotopy and the direct method)."""

from __future__ import annotations

import math
import numbers


def whole_number(value: object, name: str, least: int) -> int:
    """``value`` as an int >= least (whole-number floats and numpy integers accepted); ValueError if not."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value != int(value) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)
