"""Time-domain requirements: calm-air command response and gust response of nonlinear runs.

* Command response (``command_*``): measured on a calm-air run (the scenario's commands, no gust,
  no sensor noise) flown beside the gusty runs, so that the step metrics are the controller's
  and not the turbulence's. Step metrics as defined in :mod:`flightval.replay` (10-90 % rise
  time, overshoot, 2 % settling time, steady-state error as a fraction of the step), judged
  against the scenario's ``[requirements]`` limits for every channel commanded by a step.
* Gust response (``gust_response_*``): the gust-only run (no commands): RMS deviations of α, q
  and nz against optional limits, peak surface deflection and rate against fractions of the
  actuator travel and rate limits (Stevens & Lewis F-16 actuators, ``SimConfig.actuators``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from flightval.requirements.policy import RequirementSettings
from flightval.requirements.verdict import RequirementVerdict, judge

__all__ = ["command_response_verdicts", "gust_response_verdicts", "surface_peaks"]

_SCENARIO = "scenario [requirements]"


def command_response_verdicts(
    tracking: Iterable[Mapping[str, Any]],
    step_channels: Sequence[str],
    settings: RequirementSettings,
) -> list[RequirementVerdict]:
    """Verdicts of the calm-air step responses.

    Parameters
    ----------
    tracking : the ``tracking`` entries of a replayed calm-air log (``StepMetrics.to_dict()``)
    step_channels : reference fields commanded by a step (e.g. ``["q_rps"]``); other channels
        (doublets, ramps) are not judged by step metrics
    settings : the scenario's requirements

    Returns
    -------
    ``command_rise_time_s_<channel>``, ``command_overshoot_pct_<channel>``,
    ``command_settling_time_s_<channel>``, ``command_steady_state_error_<channel>`` per step
    channel. A response that never rises or settles inside its window measures nan and fails.
    """
    out: list[RequirementVerdict] = []
    by_channel = {str(m.get("channel")): m for m in tracking}
    for ch in step_channels:
        m = by_channel.get(ch, {})
        r0, rf = m.get("reference_initial"), m.get("reference_final")
        step = None if r0 is None or rf is None else float(rf) - float(r0)
        sse = m.get("steady_state_error")
        sse_frac = math.nan if sse is None or not step else abs(float(sse) / step)
        where = f"calm-air step on {ch}"

        def val(key: str, metrics: Mapping[str, Any] = m) -> float:
            v = metrics.get(key)
            return math.nan if v is None else float(v)

        rows = (
            ("rise_time_s", val("rise_time_s"), settings.rise_time_max_s, "s", "10-90 % rise time"),
            (
                "overshoot_pct",
                val("overshoot_pct"),
                settings.overshoot_max_pct,
                "%",
                "overshoot",
            ),
            (
                "settling_time_s",
                val("settling_time_s"),
                settings.settling_time_max_s,
                "s",
                "2 % settling time",
            ),
            (
                "steady_state_error",
                sse_frac,
                settings.steady_state_error_max,
                "fraction of step",
                "|final error| / step",
            ),
        )
        for key, measured, limit, unit, what in rows:
            note = ""
            if math.isnan(measured):
                note = "not measurable: the response did not rise or settle in its window"
            out.append(
                judge(
                    f"command_{key}_{ch}",
                    measured,
                    limit,
                    "<=",
                    unit,
                    f"{where}: {what} <= {limit:g} {unit}",
                    f"{_SCENARIO}.{_KEYS[key]}",
                    note=note,
                    details={"step": step},
                )
            )
    return out


_KEYS = {
    "rise_time_s": "rise_time_max_s",
    "overshoot_pct": "overshoot_max_pct",
    "settling_time_s": "settling_time_max_s",
    "steady_state_error": "steady_state_error_max",
}


def surface_peaks(
    time_s: np.ndarray, surfaces_deg: Mapping[str, np.ndarray]
) -> dict[str, tuple[float, float]]:
    """Peak |deflection| [deg] and peak |rate| [deg/s] (first differences) of each surface."""
    t = np.asarray(time_s, float)
    out = {}
    for name, v in surfaces_deg.items():
        x = np.asarray(v, float)
        ok = np.isfinite(x)
        if ok.sum() < 2:
            out[name] = (math.nan, math.nan)
            continue
        rate = np.diff(x[ok]) / np.diff(t[ok])
        out[name] = (float(np.max(np.abs(x[ok]))), float(np.max(np.abs(rate))))
    return out


def gust_response_verdicts(
    rms: Mapping[str, float],
    peaks: Mapping[str, tuple[float, float]],
    limits_deg: Mapping[str, float],
    rate_limits_dps: Mapping[str, float],
    settings: RequirementSettings,
) -> list[RequirementVerdict]:
    """Verdicts of a gust-only run.

    Parameters
    ----------
    rms : measured RMS deviations by log field (``alpha_rad`` [rad], ``q_rps`` [rad/s],
        ``nz_g`` [g]); judged where the scenario sets a limit > 0
    peaks : ``surface_peaks`` of the run ({surface: (peak deg, peak deg/s)})
    limits_deg, rate_limits_dps : actuator travel [deg] and rate limits [deg/s] by surface
    settings : the scenario's requirements
    """
    out: list[RequirementVerdict] = []
    for field, limit, unit, key in (
        ("alpha_rad", settings.gust_rms_alpha_max_rad, "rad", "gust_rms_alpha_max_rad"),
        ("q_rps", settings.gust_rms_q_max_rps, "rad/s", "gust_rms_q_max_rps"),
        ("nz_g", settings.gust_rms_nz_max_g, "g", "gust_rms_nz_max_g"),
    ):
        if limit > 0 and field in rms:
            out.append(
                judge(
                    f"gust_response_rms_{field}",
                    rms[field],
                    limit,
                    "<=",
                    unit,
                    f"gust-only run: RMS deviation of {field} <= {limit:g} {unit}",
                    f"{_SCENARIO}.{key}",
                )
            )
    pos_frac, rate_frac = settings.surface_position_max_frac, settings.surface_rate_max_frac
    for surface, (peak_deg, peak_dps) in peaks.items():
        lim = limits_deg[surface] * pos_frac
        out.append(
            judge(
                f"gust_response_peak_{surface}",
                peak_deg,
                lim,
                "<=",
                "deg",
                f"gust-only run: peak |{surface}| <= {lim:g} deg "
                f"({pos_frac:g} of the {limits_deg[surface]:g} deg travel)",
                f"{_SCENARIO}.surface_position_max_frac; F-16 actuators (Stevens & Lewis)",
            )
        )
        rlim = rate_limits_dps[surface] * rate_frac
        out.append(
            judge(
                f"gust_response_peak_rate_{surface}",
                peak_dps,
                rlim,
                "<=",
                "deg/s",
                f"gust-only run: peak |d {surface}/dt| <= {rlim:g} deg/s "
                f"({rate_frac:g} of the {rate_limits_dps[surface]:g} deg/s rate limit)",
                f"{_SCENARIO}.surface_rate_max_frac; F-16 actuators (Stevens & Lewis)",
            )
        )
    return out
