"""What one benchmark run measured: the :class:`Report` that markdown.py, plot.py and summary_json.py render."""

from __future__ import annotations

from dataclasses import dataclass, field

from constrained import ConstrainedRun
from harness import Run
from machine import NoiseRow
from profiling import Breakdown
from scaling import Reference, ScalingRow


@dataclass
class Report:
    """Everything one benchmark run measured."""

    command: str
    machine: dict[str, str]
    warm: dict[str, float]
    seed: list[Run]
    envelope: list[Run]
    scaling: list[ScalingRow]
    reference: Reference
    breakdown: Breakdown
    cprofile: list[tuple[str, int, float, float]]
    cprofile_total: float
    node_latency: str = ""
    """Markdown of the node latency section: its measurements, or why there are none (empty: no section)."""
    kernel_parts: dict[str, float] = field(default_factory=dict)
    """CPU seconds per call of the pieces of the compiled kernel (profiling.kernel_parts)."""
    noise: list[NoiseRow] = field(default_factory=list)
    """The fixed loop's own spread at several call lengths (machine.noise_profile)."""
    constrained: ConstrainedRun | None = None
    """Constrained planning over the envelope against IPOPT with the same limits (constrained.py)."""
