"""Limits monitored along a run: departure, alpha and nz, surface saturation, tracking error.

Computed from a :class:`~flightval.simulate.result.SimResult` (the run's samples at the
controller rate, dt):

- departure: the run's own departure check (``DepartureLimits``: data range, ground, Mach,
  lowest speed), as the loop reported it;
- alpha [rad] and nz [g] extremes and the time spent beyond ``FlightLimits`` [s];
- position saturation: time the surface command sat at its position limit (the logged command
  is after the position limit, so |u| >= limit (1 - 1e-9)) [s]; rate saturation: time the
  actual surface moved at its rate limit, |delta_k+1 - delta_k| / dt >= 0.999 rate [s] (the
  same tests as the run's saturation events); throttle saturation: command at 0 or 1 [s];
- tracking error per commanded channel, e = r - y with y the response of the reference
  (a state or output of the same name; 'gamma' = theta - alpha, wings level): RMS
  sqrt(mean(e^2)) and max |e| over the run [signal units].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flightval.conventions import DEG2RAD, OUTPUT_NAMES, STATE_NAMES
from flightval.simulate.config import SURFACES, ActuatorSpec
from flightval.simulate.result import SimResult


@dataclass(frozen=True)
class FlightLimits:
    """Manoeuvre limits monitored along a run (not departure limits: the run continues).

    Defaults: the F-16's angle-of-attack limiter, 25 deg, and its symmetric load-factor limits
    -3 .. +9 g; alpha_min -5 deg (the lower edge of the limiter's band).
    """

    alpha_min_rad: float = -5.0 * DEG2RAD
    alpha_max_rad: float = 25.0 * DEG2RAD
    nz_min_g: float = -3.0
    nz_max_g: float = 9.0


@dataclass(frozen=True)
class TrackingError:
    """Reference minus response of one commanded channel [signal units]."""

    channel: str
    rms: float
    max_abs: float


@dataclass(frozen=True)
class LimitReport:
    """The limits of one run (module docstring for each quantity).

    Attributes
    ----------
    departed, departure_reason, departure_time_s : the run's departure [s]
    alpha_min_rad, alpha_max_rad, nz_min_g, nz_max_g : extremes [rad], [g]
    alpha_exceed_s, nz_exceed_s : time beyond ``limits`` [s]
    position_saturation_s, rate_saturation_s : per surface [s]
    throttle_saturation_s : throttle command at 0 or 1 [s]
    tracking : per commanded channel
    duration_s : run length [s]
    limits : the limits applied
    """

    departed: bool
    departure_reason: str | None
    departure_time_s: float | None
    alpha_min_rad: float
    alpha_max_rad: float
    nz_min_g: float
    nz_max_g: float
    alpha_exceed_s: float
    nz_exceed_s: float
    position_saturation_s: dict[str, float] = field(default_factory=dict)
    rate_saturation_s: dict[str, float] = field(default_factory=dict)
    throttle_saturation_s: float = 0.0
    tracking: tuple[TrackingError, ...] = ()
    duration_s: float = 0.0
    limits: FlightLimits = field(default_factory=FlightLimits)

    @property
    def within_limits(self) -> bool:
        """No departure and alpha and nz never beyond the limits."""
        return not self.departed and self.alpha_exceed_s == 0.0 and self.nz_exceed_s == 0.0

    def tracking_of(self, channel: str) -> TrackingError:
        for t in self.tracking:
            if t.channel == channel:
                return t
        raise KeyError(f"{channel!r}: not a tracked channel")


def response(result: SimResult, name: str) -> np.ndarray:
    """The response of a reference: a state or output by name, or 'gamma' = theta - alpha."""
    if name == "gamma":
        return result.signal("theta") - result.signal("alpha")
    return result.signal(name)


def tracking_errors(result: SimResult, channels: tuple[str, ...]) -> tuple[TrackingError, ...]:
    """RMS and max |r - y| of each channel (a reference of the run with a response)."""
    out = []
    for ch in channels:
        if ch not in result.reference_names:
            raise KeyError(f"{ch!r}: not a reference of the run ({result.reference_names})")
        if ch not in STATE_NAMES and ch not in OUTPUT_NAMES and ch != "gamma":
            continue
        e = result.reference[:, result.reference_names.index(ch)] - response(result, ch)
        out.append(
            TrackingError(ch, float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e))))
            if e.size
            else TrackingError(ch, math.nan, math.nan)
        )
    return tuple(out)


def monitor_run(
    result: SimResult,
    channels: tuple[str, ...] = (),
    limits: FlightLimits | None = None,
    actuators: ActuatorSpec | None = None,
) -> LimitReport:
    """The :class:`LimitReport` of a run.

    Parameters
    ----------
    result : the run
    channels : commanded reference channels to report tracking errors for (e.g. the signals of
        the run's commands; rate feed-forward references have no response and are skipped)
    limits : alpha / nz limits (default ``FlightLimits()``)
    actuators : position and rate limits (default: the run's, from ``result.info['config']``,
        else ``ActuatorSpec()``)
    """
    limits = limits or FlightLimits()
    if actuators is None:
        acfg = result.info.get("config", {}).get("actuators")
        actuators = (
            ActuatorSpec(
                float(acfg["bandwidth_rps"]),
                tuple(acfg["limits_deg"]),
                tuple(acfg["rate_limits_dps"]),
            )
            if acfg
            else ActuatorSpec()
        )
    dt = result.dt_s
    alpha = result.signal("alpha")
    nz = result.signal("nz")
    pos, rate = {}, {}
    for i, name in enumerate(SURFACES):
        lim = actuators.limits_deg[i]
        pos[name] = float(np.count_nonzero(np.abs(result.u_cmd[:, 1 + i]) >= lim * (1 - 1e-9)))
        pos[name] *= dt
        s = result.surfaces_deg[:, i]
        sr = np.abs(np.diff(s)) / dt if s.size > 1 else np.zeros(0)
        rate[name] = float(np.count_nonzero(sr >= 0.999 * actuators.rate_limits_dps[i])) * dt
    thr = result.u_cmd[:, 0]

    def ext(a: np.ndarray, f) -> float:
        return float(f(a)) if a.size else math.nan

    return LimitReport(
        departed=result.departed,
        departure_reason=result.departure_reason,
        departure_time_s=result.departure_time_s,
        alpha_min_rad=ext(alpha, np.min),
        alpha_max_rad=ext(alpha, np.max),
        nz_min_g=ext(nz, np.min),
        nz_max_g=ext(nz, np.max),
        alpha_exceed_s=float(
            np.count_nonzero((alpha < limits.alpha_min_rad) | (alpha > limits.alpha_max_rad))
        )
        * dt,
        nz_exceed_s=float(np.count_nonzero((nz < limits.nz_min_g) | (nz > limits.nz_max_g))) * dt,
        position_saturation_s=pos,
        rate_saturation_s=rate,
        throttle_saturation_s=float(np.count_nonzero((thr <= 0.0) | (thr >= 1.0))) * dt,
        tracking=tracking_errors(result, tuple(channels)),
        duration_s=result.n * dt,
        limits=limits,
    )


def schedule_cells(values: np.ndarray, grid: tuple[float, ...] | np.ndarray) -> np.ndarray:
    """Index of the grid cell [grid[i], grid[i+1]) each value's clamped weights use (0 for a
    one-point grid): where it changes, the bilinear weights move to other stations."""
    g = np.asarray(grid, float)
    if g.size < 2:
        return np.zeros(np.shape(values), dtype=int)
    v = np.clip(np.asarray(values, float), g[0], g[-1])
    return np.clip(np.searchsorted(g, v, side="right") - 1, 0, g.size - 2)


def cell_changes(
    result: SimResult, vt_grid_fps: tuple[float, ...], alt_grid_ft: tuple[float, ...]
) -> np.ndarray:
    """Samples k at which the schedule cell of (vt, alt) differs from sample k - 1's."""
    cv = schedule_cells(result.signal("vt"), vt_grid_fps)
    ca = schedule_cells(result.signal("alt"), alt_grid_ft)
    return np.flatnonzero((np.diff(cv) != 0) | (np.diff(ca) != 0)) + 1
