"""Checks of options: shared by both methods (the approach homotopy and the direct method), and by the
parameter classes of ``homotopy_guidance``."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping


def whole_number(value: object, name: str, least: int) -> int:
    """``value`` as an int >= least (whole-number floats and numpy integers accepted); ValueError if not."""
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or value != int(value) or value < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def require_positive(values: Mapping[str, float]) -> None:
    """Check that every value is finite and > 0.

    Parameters
    ----------
    values : Mapping[str, float]
        The values by the names an error gives them, checked in order.

    Raises
    ------
    ValueError
        For the first value that is not finite and > 0 (NaN included): ``"<name> must be finite and > 0, got <value>"``.
    """
    for name, value in values.items():
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value}")
