"""The requirements a worst-case run is judged against, and its worst relative margin.

Each requirement is a :class:`~flightval.requirements.verdict.RequirementVerdict`
(docs/requirements.md), so the report names the one that breaks:

- ``worst_case_alpha_max`` / ``worst_case_alpha_min``: the largest / smallest angle of attack
  of the run [deg] against ``[simulation.limits] alpha_max_deg`` / ``alpha_min_deg``;
- ``worst_case_nz_max`` / ``worst_case_nz_min``: the load factor [g] against ``nz_max_g`` /
  ``nz_min_g``;
- ``worst_case_tracking_<channel>``: the RMS of reference minus response over the run, as a
  fraction of the channel's commanded change: the larger of the case's and the scenario's
  (unscaled ``[[simulation.command]]``) amplitude, so that a case looks worse neither by
  commanding less (gust errors over a small command) nor by commanding more (the lag of a
  linear response grows with the command) [-], at most ``[worst_case]
  tracking_rms_fraction`` (channels not commanded in the case and references without a
  response are not judged);
- ``worst_case_departure``: the time flown before a departure (``DepartureLimits``) [s], at
  least the run's duration;
- ``worst_case_disk_margin_<design>``: the disk margin alpha [-] at the plant input of the
  perturbed plant's linearisation closed by the controller flown there, at least
  ``[requirements] disk_margin_alpha`` (when the c.g. or model parameters are searched).

Relative margin (the objective): ``margin / max(|required|, 1)``, the normalisation of
``flightval.requirements.plots.worst_relative_margin``, so margins of different units compare
(angles in degrees, tracking as a fraction). Two exceptions: a departure is pass/fail, it only
counts when it happens, with the relative margin ``DEPARTURE_MARGIN * (2 - t_dep / T)`` (in
[-20, -10], earlier is worse: below any margin of a run that did not depart, which stays
within the departure limits, alpha < 45 deg), and a disk margin of an unstable closed loop
(alpha 0) has margin -required.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from flightval.requirements.verdict import RequirementVerdict, judge
from flightval.simulate.commands import BankToBank, Command, Doublet, Ramp, Step, Transition
from flightval.simulate.monitor import FlightLimits, tracking_errors

__all__ = [
    "DEPARTURE_MARGIN",
    "MarginSettings",
    "case_verdicts",
    "command_change",
    "relative_margin",
    "worst_of",
]

#: Relative margin of a departure at the very end of the run [-] (module docstring).
DEPARTURE_MARGIN: float = -10.0

_LIMITS_SOURCE = "scenario [simulation.limits]"
#: Frequency grid of the disk margins [rad/s] (60 points, 0.01 .. 300 rad/s; the grid
#: maximum of mu is refined between its neighbours by ``multiloop_disk_margin``).
DISK_MARGIN_GRID_RPS = np.logspace(-2.0, np.log10(300.0), 60)


@dataclass(frozen=True)
class MarginSettings:
    """The limits a worst-case run is judged against.

    Attributes
    ----------
    limits : alpha [rad] and nz [g] limits (``[simulation.limits]``)
    tracking_rms_fraction : allowed RMS tracking error, fraction of the commanded change [-]
    disk_margin_alpha : required disk margin [-] (``[requirements] disk_margin_alpha``)
    disk_margin_judged : 'loop_independent' or 'full_complex'
    stability_margins : judge the disk margins of the perturbed plant
    """

    limits: FlightLimits = field(default_factory=FlightLimits)
    tracking_rms_fraction: float = 1.0
    disk_margin_alpha: float = 0.5
    disk_margin_judged: str = "loop_independent"
    stability_margins: bool = True


def relative_margin(v: RequirementVerdict) -> float:
    """The verdict's relative margin [-] (module docstring); +inf for a departure verdict that
    passed (pass/fail: it does not bind)."""
    if v.name == "worst_case_departure":
        if v.passed:
            return math.inf
        return float(v.details["relative_margin"])
    if not math.isfinite(v.margin):
        return -math.inf if math.isnan(v.margin) else v.margin
    return v.margin / max(abs(v.required), 1.0)


def worst_of(verdicts: Sequence[RequirementVerdict]) -> tuple[tuple[float, str], dict[str, float]]:
    """((worst relative margin, its verdict's name), every relative margin by name)."""
    margins = {v.name: relative_margin(v) for v in verdicts}
    if not margins:
        return (math.inf, ""), margins
    name = min(margins, key=lambda n: margins[n])
    return (margins[name], name), margins


def _extremes(res, limits: FlightLimits) -> list[RequirementVerdict]:
    alpha = np.degrees(res.signal("alpha"))
    nz = res.signal("nz")
    if alpha.size == 0:
        alpha = nz = np.array([math.nan])
    a_lo, a_hi = math.degrees(limits.alpha_min_rad), math.degrees(limits.alpha_max_rad)
    return [
        judge(
            "worst_case_alpha_max",
            float(np.max(alpha)),
            a_hi,
            "<=",
            "deg",
            f"angle of attack along the run at most {a_hi:g} deg",
            f"{_LIMITS_SOURCE} alpha_max_deg",
        ),
        judge(
            "worst_case_alpha_min",
            float(np.min(alpha)),
            a_lo,
            ">=",
            "deg",
            f"angle of attack along the run at least {a_lo:g} deg",
            f"{_LIMITS_SOURCE} alpha_min_deg",
        ),
        judge(
            "worst_case_nz_max",
            float(np.max(nz)),
            limits.nz_max_g,
            "<=",
            "g",
            f"load factor along the run at most {limits.nz_max_g:g} g",
            f"{_LIMITS_SOURCE} nz_max_g",
        ),
        judge(
            "worst_case_nz_min",
            float(np.min(nz)),
            limits.nz_min_g,
            ">=",
            "g",
            f"load factor along the run at least {limits.nz_min_g:g} g",
            f"{_LIMITS_SOURCE} nz_min_g",
        ),
    ]


def command_change(cmd: Command) -> float:
    """The commanded change of a command [signal units]: its amplitude (ramp: rate times
    duration; table: largest |value|)."""
    if isinstance(cmd, (Step, Doublet, BankToBank)):
        return float(cmd.amplitude)
    if isinstance(cmd, Ramp):
        return float(cmd.rate_per_s * (cmd.t_end_s - cmd.t_start_s))
    if isinstance(cmd, Transition):
        return float(cmd.change)
    return float(max(abs(v) for v in cmd.values))


def _tracking(
    res, commands: Sequence[Command], fraction: float, nominal: Sequence[Command] | None
) -> list[RequirementVerdict]:
    flown = {c.signal for c in commands if command_change(c) != 0.0}
    change: dict[str, float] = {}
    for c in (*commands, *(nominal or ())):
        change[c.signal] = max(change.get(c.signal, 0.0), abs(command_change(c)))
    chans = tuple(
        ch for ch, a in change.items() if a > 0.0 and ch in flown and ch in res.reference_names
    )
    out = []
    for t in tracking_errors(res, chans):
        measured = t.rms / change[t.channel]
        out.append(
            judge(
                f"worst_case_tracking_{t.channel}",
                measured,
                fraction,
                "<=",
                "-",
                f"RMS of {t.channel} reference - response at most {fraction:g} of the "
                "commanded change (the larger of the case's and the scenario's)",
                "scenario [worst_case] tracking_rms_fraction",
                details={"rms": t.rms, "max_abs": t.max_abs, "commanded": change[t.channel]},
            )
        )
    return out


def _departure(res, duration_s: float) -> RequirementVerdict:
    flown = float(res.departure_time_s) if res.departed else float(duration_s)
    rel = DEPARTURE_MARGIN * (2.0 - flown / duration_s) if res.departed else math.inf
    return judge(
        "worst_case_departure",
        flown,
        float(duration_s),
        ">=",
        "s",
        "no departure (data range, ground, Mach, lowest speed) over the run",
        "flightval.simulate.config.DepartureLimits",
        note=f"departed: {res.departure_reason}" if res.departed else "",
        details={"relative_margin": rel, "reason": res.departure_reason},
    )


def _disk_margins(loops, settings: MarginSettings) -> list[RequirementVerdict]:
    from flightval.requirements.disk_margins import multiloop_disk_margin

    out = []
    for name, g, k in loops:
        dm = multiloop_disk_margin(g, k, "input", DISK_MARGIN_GRID_RPS)
        alpha = (
            dm.loop_independent_alpha
            if settings.disk_margin_judged == "loop_independent"
            else dm.full_complex_alpha
        )
        alpha = float(alpha) if dm.closed_loop_stable and math.isfinite(alpha) else 0.0
        out.append(
            judge(
                f"worst_case_disk_margin_{name}",
                alpha,
                settings.disk_margin_alpha,
                ">=",
                "-",
                f"{settings.disk_margin_judged} disk margin at the plant input of the perturbed "
                f"plant at least {settings.disk_margin_alpha:g}",
                "scenario [requirements] disk_margin_alpha",
                details={"closed_loop_stable": dm.closed_loop_stable},
            )
        )
    return out


def case_verdicts(
    res,
    commands: Sequence[Command],
    settings: MarginSettings,
    loops=(),
    nominal: Sequence[Command] | None = None,
) -> list[RequirementVerdict]:
    """Every verdict of one worst-case run (module docstring).

    Parameters
    ----------
    res : the run (``SimResult``)
    commands : the commands it flew (tracking: their channels and commanded changes)
    settings : the limits
    loops : (design name, G, K) per flown design around the perturbed plant (empty: no disk
        margin judged)
    nominal : the scenario's commands: the tracking errors are fractions of the larger of
        their and ``commands``' changes (None: ``commands``'); a channel is judged when
        ``commands`` drive it
    """
    duration = res.info.get("config", {}).get("duration_s") or res.n * res.dt_s
    return [
        *_extremes(res, settings.limits),
        *_tracking(res, commands, settings.tracking_rms_fraction, nominal),
        _departure(res, float(duration)),
        *_disk_margins(loops, settings),
    ]
