"""Shared helpers of the envelope tool's tests (imported as ``from envelope_helpers import ...``)."""

from __future__ import annotations

import math

from homotopy_guidance.envelope import DIMENSIONS, Energy, EnvelopeState


def envelope_state(distance: float, ratio: float, *, bearing_deg: float = 180.0, heading_deg: float = 0.0,
                   airspeed: float = 50.0, bank_fraction: float = 0.0, wind: tuple[float, float] = (0.0, 0.0),
                   energy: Energy | None = None) -> EnvelopeState:
    """One state of the sweep's dimensions: ``distance`` m from the threshold at ``bearing_deg`` from the
    runway course (default on the extended centreline), downrange ``ratio`` x distance, bank limit 30 deg,
    roll-rate limit 20 deg/s; ``wind`` (speed m/s, direction it blows toward in deg from the landing course);
    ``energy``: planned gliding with it (None: the fixed downrange)."""
    values = {"distance": distance, "bearing": math.radians(bearing_deg), "heading": math.radians(heading_deg),
              "airspeed": airspeed, "max_bank": math.radians(30.0), "max_roll_rate": math.radians(20.0),
              "initial_bank_fraction": bank_fraction, "downrange_ratio": ratio,
              "wind_speed": wind[0], "wind_direction": math.radians(wind[1])}
    assert set(values) == {d.name for d in DIMENSIONS}
    return EnvelopeState(0, values, energy)
