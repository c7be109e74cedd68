"""Online estimate of the still-air, wings-level glide ratio E0 from the flown descent. No ROS import.

The aircraft may glide worse than its book value (damage, a windmilling propeller, a wrong
configuration). With the planner's turn model (:class:`homotopy_guidance.energy.GlideModel`)
E(phi) = E0 / (1 + f tan**2 phi) (f the induced share of drag, ``glide.induced_share``), a glide
loses energy height h_e = z + V**2 / (2 g) at

    dh_e = -(1 + f tan**2 phi) ds / E0

over a horizontal air-mass distance ds. So E0 is the slope of the *equivalent wings-level
distance* D = integral (1 + f tan**2 phi) ds against the energy height lost: -dD / dh_e.

- Each sample (time, position, height, true airspeed, bank) adds ds = V dt cos(gamma) (V the mean of the
  two samples' airspeeds: the air-mass distance, whatever the wind; tan(gamma) from the estimate)
  times the bank factor (the mean of the two samples' 1 + f tan**2 phi) to D. Energy height
  keeps a speed change from being taken for a glide change.
- Over a sliding window (``window`` s) a least-squares line h_e = a - G D gives the descent
  gradient G = 1 / E0 of the window and its standard error. A window counts once it holds
  ``min_samples`` samples and ``min_distance`` m of air-mass distance; a gap longer than
  ``max_gap`` between samples starts a new window.
- The estimate G_hat starts at the parameter's 1 / E0 and follows the window's G through a
  first-order filter whose time constant depends on the direction: ``worse_time_constant``
  (short) when G > G_hat (a worse glide), ``better_time_constant`` (long) otherwise. Arriving high
  is recoverable, arriving short is not: a worse glide is adopted quickly, a better one slowly.
  (Filtering the gradient, not E, keeps it linear in the height errors.) Noise therefore biases
  the estimate a little towards the worse side: on purpose.
- The uncertainty (1 sigma, in glide ratio) is the root sum square of the window fit's standard
  error and of the gap between the window's E and the estimate (a change not adopted yet), both
  carried to E by dE = dG / G**2.
- The glide ratio to plan with is the blend E_param + w (E_hat - E_param), w =
  ``estimate_weight`` in [0, 1], once a window has counted (before: E_param).

**Air-mass energy.** The air mass does work on the aircraft that is not the drag's: rising air
lifts it by w dt, and a wind change dW changes its airspeed by -u_a . dW at first (its inertia keeps
the ground velocity), which the speed hold trades for height. With the wind the node is given
(topic ``wind``: east, north and up, each sample's), the energy height is taken relative to the air
mass, h_e - L, with L the cumulative sum of ``w dt - v_a . dW / g`` (v_a the air velocity, from the
ground track and the wind triangle): only the drag's work is left, so turbulence the wind input
sees is not read as a glide change (:func:`air_mass_lift`). What the wind input does not see (a
wind estimate without its vertical part, or lagged) is indistinguishable from a glide change:
sinking air is adopted quickly as a worse glide, rising air slowly as a better one (on the safe
side both ways).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from homotopy_core import STANDARD_GRAVITY as G
from homotopy_core.validation import require_positive

from .energy import GlideModel
from .wind import Wind, air_heading

ESTIMATE_RANGE = (0.5, 1.5)
"""The window's glide ratio is taken within these shares of the parameter's: a book value wrong by more is a
wrong configuration, not a glide to plan on."""
MIN_SPACING = 0.04
"""s: a sample sooner than this after the last one taken is left out, so that the window (and its fit at
every sample) holds at most ``window / MIN_SPACING`` samples whatever the input rate (all of them at
the sim's 20 Hz; one in 32 at 800 Hz)."""
MAX_SPEED = 400.0
"""m/s: a sample faster than this (the ``airspeed`` parameter's range) is left out."""
JUMP_SPEED = 2.0
"""Ground distance between two samples beyond this many times the air distance is a jump (:func:`continues`)."""
JUMP_SLACK = 20.0
"""m: position noise allowed on top of it."""


@dataclass(frozen=True)
class GlideEstimateParams:
    """The estimator's parameters (node parameters ``glide_ratio`` and ``glide.*``); SI units."""

    model: GlideModel
    """The parameters' glide model: E_param = ``model.ratio`` (``glide_ratio``, the prior) and
    f = ``model.induced_share`` (``glide.induced_share``)."""
    estimate_weight: float = 1.0
    """w in [0, 1]: ``glide.estimate_weight`` (0: plan with the parameter only)."""
    worse_time_constant: float = 5.0
    """s: ``glide.worse_time_constant``, the filter's time constant towards a worse glide."""
    better_time_constant: float = 120.0
    """s: ``glide.better_time_constant``, towards a better glide."""
    window: float = 10.0
    """s: ``glide.window``, the span of the least-squares window."""
    min_samples: int = 20
    """``glide.min_samples``: samples a window needs to count."""
    min_distance: float = 300.0
    """m: ``glide.min_distance``, air-mass distance a window needs to count."""
    max_gap: float = 1.0
    """s: a longer gap between samples starts a new window."""

    def __post_init__(self) -> None:
        require_positive({"glide_ratio": self.model.ratio, "worse_time_constant": self.worse_time_constant,
                          "better_time_constant": self.better_time_constant, "window": self.window,
                          "min_distance": self.min_distance, "max_gap": self.max_gap})
        if not (math.isfinite(self.model.induced_share) and self.model.induced_share >= 0.0):
            raise ValueError(f"induced_share must be finite and >= 0, got {self.model.induced_share}")
        if not 0.0 <= self.estimate_weight <= 1.0:
            raise ValueError(f"estimate_weight must be in [0, 1], got {self.estimate_weight}")
        if self.min_samples < 3:
            raise ValueError(f"min_samples must be >= 3 (a line and its error), got {self.min_samples}")


def energy_height(height: float, airspeed: float) -> float:
    """h + V**2 / (2 g) (m), the height with the kinetic energy (true airspeed, m/s)."""
    return height + airspeed * airspeed / (2.0 * G)


def descent_gradient(distance: np.ndarray, energy: np.ndarray) -> tuple[float, float]:
    """Least-squares G of energy = a - G distance (m, m): (G, its standard error), shape (n,) n >= 3."""
    dx, dy = distance - distance.mean(), energy - energy.mean()
    sxx = float(dx @ dx)
    slope = float(dx @ dy) / sxx
    residual = dy - slope * dx
    return -slope, math.sqrt(float(residual @ residual) / (distance.size - 2) / sxx)


@dataclass(frozen=True)
class GlideSample:
    """One state sample: time (s), ENU position and height (m), true airspeed (m/s), bank (rad), ground
    track (rad, ENU) and the wind then (m/s: east, north, up; blowing toward)."""

    t: float
    x: float
    y: float
    height: float
    airspeed: float
    bank: float
    track: float = 0.0
    wind: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def air_velocity(self) -> tuple[float, float]:
        """The horizontal air velocity (m/s, east and north): the airspeed along the heading that makes good
        the track in the wind (the track's if no heading does)."""
        try:
            heading = float(air_heading(self.track, self.airspeed, Wind(self.wind[0], self.wind[1])))
        except ValueError:
            heading = self.track
        return self.airspeed * math.cos(heading), self.airspeed * math.sin(heading)


def air_mass_lift(a: GlideSample, b: GlideSample) -> float:
    """Energy height (m) the air mass gave the aircraft from sample a to b, not the drag's work: the vertical
    wind's ``w dt`` (w the mean of the two) less ``v_a . dW / g`` of the wind's change dW (v_a the mean
    air velocity; module docstring)."""
    (ae, an), (be, bn) = a.air_velocity(), b.air_velocity()
    d_east, d_north = b.wind[0] - a.wind[0], b.wind[1] - a.wind[1]
    gust = 0.5 * ((ae + be) * d_east + (an + bn) * d_north) / G
    return 0.5 * (a.wind[2] + b.wind[2]) * (b.t - a.t) - gust


def continues(a: GlideSample, b: GlideSample, max_gap: float) -> bool:
    """Whether sample b can follow a in one flight: within ``max_gap`` s, and neither the position nor the
    height moved farther than the aircraft could fly (a restarted simulation, a teleported test state, a
    navigation reset start a new window instead of reading as a glide). :data:`JUMP_SPEED` x V x dt +
    :data:`JUMP_SLACK` bounds the ground distance (a wind below the airspeed included) and V dt + JUMP_SLACK
    the height change."""
    dt = b.t - a.t
    if not 0.0 < dt <= max_gap:
        return False
    reach = max(a.airspeed, b.airspeed) * dt
    return (math.hypot(b.x - a.x, b.y - a.y) <= JUMP_SPEED * reach + JUMP_SLACK
            and abs(b.height - a.height) <= reach + JUMP_SLACK)


def air_distance(a: GlideSample, b: GlideSample, slope: float) -> float:
    """Horizontal air-mass distance (m) from sample a to b: V dt cos(gamma), V the mean airspeed and
    tan(gamma) = ``slope`` (the descent per metre, from the estimate: the samples' own height
    difference is too noisy over one step, and a slope error is of second order)."""
    return 0.5 * (a.airspeed + b.airspeed) * (b.t - a.t) / math.sqrt(1.0 + slope * slope)


class GlideEstimator:
    """The online E0 estimate (module docstring): feed it every state sample with :meth:`update`."""

    def __init__(self, params: GlideEstimateParams) -> None:
        self.params = params
        self.gradient = 1.0 / params.model.ratio
        """G_hat (1/m): the filtered descent gradient, 1 / the estimate."""
        self.ready = False
        """Whether a window has counted (the estimate has left the prior)."""
        self.window_gradient = math.nan
        """G of the latest window that counted (NaN before)."""
        self.window_error = math.nan
        """Its standard error (1/m)."""
        self._last: GlideSample | None = None
        self._air = 0.0
        """Air-mass distance flown (m), cumulative."""
        self._equivalent = 0.0
        """D: equivalent wings-level distance (m), cumulative."""
        self._lift = 0.0
        """L: energy height the air mass gave (m), cumulative (:func:`air_mass_lift`)."""
        self._window: deque[tuple[float, float, float, float]] = deque()
        """(t, air distance, D, h_e - L) of each sample in the window."""

    @property
    def estimate(self) -> float:
        """E_hat: the estimated still-air, wings-level glide ratio (the prior until ready)."""
        return 1.0 / self.gradient

    @property
    def uncertainty(self) -> float:
        """1 sigma of the estimate (glide ratio; module docstring), NaN until ready."""
        if not self.ready:
            return math.nan
        return math.hypot(self.window_error, self.window_gradient - self.gradient) / self.gradient**2

    @property
    def glide_ratio(self) -> float:
        """The glide ratio to plan with: the parameter blended with the estimate by estimate_weight."""
        prior, w = self.params.model.ratio, self.params.estimate_weight
        return prior + w * (self.estimate - prior) if self.ready else prior

    @property
    def planning_model(self) -> GlideModel:
        """The glide model to plan with: :attr:`glide_ratio` and the parameters' induced share."""
        return GlideModel(self.glide_ratio, self.params.model.induced_share)

    def update(self, t: float, x: float, y: float, height: float, airspeed: float, bank: float, track: float = 0.0,
               wind: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        """Add a sample: time (s), ENU position and height (m), true airspeed (m/s), bank (rad), ground track
        (rad) and the wind then (m/s, east, north, up). Samples with a non-finite value, an airspeed not in
        (0, MAX_SPEED] or a time less than MIN_SPACING after the last are left out; one that cannot follow
        the last in flight (:func:`continues`) starts a new window."""
        values = (t, x, y, height, airspeed, bank, track, *wind)
        if not all(math.isfinite(v) for v in values) or not 0.0 < airspeed <= MAX_SPEED:
            return
        if self._last is not None and t - self._last.t < MIN_SPACING:
            return  # not after the last (or too soon: the window stays small at any input rate)
        sample = GlideSample(t, x, y, height, airspeed, bank, track, tuple(wind))
        last, self._last = self._last, sample
        if last is None or not continues(last, sample, self.params.max_gap):
            self._window.clear()
            last = None
        else:
            factor = 0.5 * (self._bank_factor(last.bank) + self._bank_factor(sample.bank))
            step = air_distance(last, sample, self.gradient * factor)
            self._air += step
            self._equivalent += step * factor
            self._lift += air_mass_lift(last, sample)
        self._window.append((t, self._air, self._equivalent, energy_height(height, airspeed) - self._lift))
        while t - self._window[0][0] > self.params.window:
            self._window.popleft()
        if last is not None and self._counts():
            self._filter(t - last.t)

    def restart(self) -> None:
        """The next sample starts a new window (the estimate is kept): the wind's source changed, and its step
        is not the air mass's work."""
        self._last = None

    def _bank_factor(self, bank: float) -> float:
        """E0 / E(phi) = 1 + f tan**2 phi: the drag at bank phi (rad) relative to wings level."""
        m = self.params.model
        return m.ratio / float(m.ratio_at(bank))

    def _counts(self) -> bool:
        w = self._window
        return len(w) >= self.params.min_samples and w[-1][1] - w[0][1] >= self.params.min_distance

    def _filter(self, dt: float) -> None:
        """One step of the asymmetric filter towards the window's gradient."""
        rows = np.array(self._window)
        g, error = descent_gradient(rows[:, 2], rows[:, 3])
        if not g > 0.0:  # climbing or level in the window: no glide to measure
            return
        prior = 1.0 / self.params.model.ratio
        g = min(max(g, prior / ESTIMATE_RANGE[1]), prior / ESTIMATE_RANGE[0])
        p = self.params
        tau = p.worse_time_constant if g > self.gradient else p.better_time_constant
        self.gradient += (1.0 - math.exp(-dt / tau)) * (g - self.gradient)
        self.window_gradient, self.window_error, self.ready = g, error, True

    def diagnostics(self) -> dict[str, str]:
        """Key-values for /diagnostics: the estimate, its uncertainty, the glide ratio planned with."""
        return {"glide estimate": f"{self.estimate:.3f}", "glide estimate 1-sigma": f"{self.uncertainty:.3f}",
                "glide ratio planned with": f"{self.glide_ratio:.3f}", "glide estimate ready": str(self.ready).lower()}
