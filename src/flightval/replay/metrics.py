"""Replay metrics of one log: step response, tracking, signal statistics, saturation, departures.

Part of :mod:`flightval.replay` (which re-exports every name). Step metrics follow the usual
time-domain definitions (e.g. Ogata, *Modern Control Engineering*, 5th ed., sec. 5-3; MATLAB
``stepinfo``):

- the step is the first change of the reference after which it stays constant for at least
  :data:`MIN_STEP_SAMPLES` samples; the window runs to the next change or the end of the log;
- the response is normalised as s = (y - y(t0)) / (y_final - y(t0)), with y_final the mean of
  the last 5 % of the window;
- rise time: from s = 0.1 to s = 0.9 (first crossings, linearly interpolated between samples);
- overshoot [%]: 100 max(0, max s - 1); peak time: time of max s after the step;
- settling time: last time |s - 1| leaves the 2 % band (interpolated), measured from the step;
  None if the response is still outside the band at the end of the window;
- steady-state error: r_final - y_final [field units];
- RMS tracking error: sqrt(mean((r - y)²)) over the whole log [field units].
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from flightval.errors import InputError
from flightval.flightlog import (
    TOPIC_COMMAND,
    TOPIC_OUTPUTS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
    TOPIC_SURFACE,
    LogData,
    LogEvent,
)

#: Surface deflection limits [deg] (Stevens & Lewis F-16: elevator ±25°, aileron ±21.5°,
#: rudder ±30°).
DEFAULT_SURFACE_LIMITS_DEG: dict[str, float] = {
    "elevator_deg": 25.0,
    "aileron_deg": 21.5,
    "rudder_deg": 30.0,
}
#: A reference change counts as a step when the reference then holds for this many samples.
MIN_STEP_SAMPLES = 5
SETTLING_BAND = 0.02
#: Topics replay needs; a log without them is rejected with an InputError.
REQUIRED_TOPICS: tuple[str, ...] = (TOPIC_STATE,)
RESPONSE_TOPICS: tuple[str, ...] = (TOPIC_STATE, TOPIC_OUTPUTS)
#: Signals whose gust response is summarised: (topic, field).
GUST_SIGNALS: tuple[tuple[str, str], ...] = (
    (TOPIC_STATE, "alpha_rad"),
    (TOPIC_STATE, "q_rps"),
    (TOPIC_OUTPUTS, "nz_g"),
)
MAX_OVERLAY_LOGS = 8


# --------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StepMetrics:
    """Tracking metrics of one commanded channel (field units; times [s] from the step)."""

    channel: str
    response_topic: str
    step_time_s: float | None
    reference_initial: float | None
    reference_final: float | None
    response_initial: float | None
    response_final: float | None
    rise_time_s: float | None
    overshoot_pct: float | None
    peak_time_s: float | None
    settling_time_s: float | None
    steady_state_error: float | None
    rms_tracking_error: float


@dataclass(frozen=True)
class SignalStats:
    """Statistics of one signal over the log: deviations are from its initial (trim) value."""

    topic: str
    name: str
    initial: float
    rms_deviation: float
    peak_deviation: float
    maximum: float
    minimum: float


@dataclass(frozen=True)
class SaturationStat:
    """Time a surface spent at (or commanded beyond) its limit [s] and as a fraction of the run."""

    surface: str
    limit_deg: float
    source_topic: str
    time_s: float
    fraction: float


def _crossing(t: np.ndarray, s: np.ndarray, level: float) -> float | None:
    """First time s reaches ``level`` (rising), linearly interpolated between samples."""
    above = np.nonzero(s >= level)[0]
    if above.size == 0:
        return None
    i = int(above[0])
    if i == 0:
        return float(t[0])
    frac = (level - s[i - 1]) / (s[i] - s[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _find_step(r: np.ndarray) -> tuple[int, int] | None:
    scale = max(1.0, float(np.max(np.abs(r)))) if r.size else 1.0
    changes = np.nonzero(np.abs(np.diff(r)) > 1e-9 * scale)[0] + 1
    bounds = [*changes.tolist(), r.size]
    for k0, k1 in itertools.pairwise(bounds):
        if k1 - k0 >= MIN_STEP_SAMPLES:
            return k0, k1
    return None


def step_response_metrics(
    t_s: np.ndarray,
    reference: np.ndarray,
    response: np.ndarray,
    *,
    channel: str = "",
    response_topic: str = "",
    settling_band: float = SETTLING_BAND,
) -> StepMetrics:
    """Step metrics of a response to a reference (see the module docstring for definitions).

    Parameters
    ----------
    t_s : sample times [s]
    reference, response : commanded and actual values, same length as t_s [field units]
    settling_band : settling tolerance as a fraction of the step in the response (0.02 = 2 %)
    """
    t = np.asarray(t_s, dtype=float)
    r = np.asarray(reference, dtype=float)
    y = np.asarray(response, dtype=float)
    err = r - y
    finite = np.isfinite(err)
    rms = float(np.sqrt(np.mean(err[finite] ** 2))) if finite.any() else math.nan
    none = dict.fromkeys(
        (
            "step_time_s",
            "reference_initial",
            "reference_final",
            "response_initial",
            "response_final",
            "rise_time_s",
            "overshoot_pct",
            "peak_time_s",
            "settling_time_s",
            "steady_state_error",
        )
    )
    found = _find_step(r)
    if found is None or not np.all(np.isfinite(y[found[0] : found[1]])):
        return StepMetrics(channel, response_topic, **none, rms_tracking_error=rms)
    k0, k1 = found
    tw = t[k0:k1] - t[k0]
    yw = y[k0:k1]
    y0 = float(yw[0])
    tail = max(1, round(0.05 * yw.size))
    yf = float(np.mean(yw[-tail:]))
    r0 = float(r[k0 - 1]) if k0 > 0 else float(r[k0])
    rf = float(r[k0])
    values = {
        **none,
        "step_time_s": float(t[k0]),
        "reference_initial": r0,
        "reference_final": rf,
        "response_initial": y0,
        "response_final": yf,
        "steady_state_error": rf - yf,
    }
    if abs(yf - y0) <= 1e-12 * max(1.0, abs(yf)):
        return StepMetrics(channel, response_topic, **values, rms_tracking_error=rms)
    s = (yw - y0) / (yf - y0)
    t10, t90 = _crossing(tw, s, 0.1), _crossing(tw, s, 0.9)
    ipk = int(np.argmax(s))
    outside = np.nonzero(np.abs(s - 1.0) > settling_band)[0]
    if outside.size == 0:
        settle = 0.0
    elif outside[-1] == s.size - 1:
        settle = None
    else:
        j = int(outside[-1])
        edge = 1.0 + settling_band if s[j] > 1.0 else 1.0 - settling_band
        frac = (edge - s[j]) / (s[j + 1] - s[j])
        settle = float(tw[j] + frac * (tw[j + 1] - tw[j]))
    values.update(
        rise_time_s=None if t10 is None or t90 is None else t90 - t10,
        overshoot_pct=100.0 * max(0.0, float(s[ipk]) - 1.0),
        peak_time_s=float(tw[ipk]),
        settling_time_s=settle,
    )
    return StepMetrics(channel, response_topic, **values, rms_tracking_error=rms)


def _aligned(
    log: LogData, topic_a: str, field_a: str, topic_b: str, field_b: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times and values of two fields at the steps both topics have."""
    sa, sb = log.steps[topic_a], log.steps[topic_b]
    _common, ia, ib = np.intersect1d(sa, sb, assume_unique=True, return_indices=True)
    return log.time_s[topic_a][ia], log.field(topic_a, field_a)[ia], log.field(topic_b, field_b)[ib]


def tracking_metrics(log: LogData) -> tuple[StepMetrics, ...]:
    """Step and tracking metrics of every /reference field against its response field."""
    if not log.has(TOPIC_REFERENCE):
        return ()
    out = []
    for name in log.topics[TOPIC_REFERENCE]:
        topic = next((tp for tp in RESPONSE_TOPICS if log.has(tp, name)), None)
        if topic is None:
            raise InputError(
                f"{log.path}: /reference field {name!r} has no response field of that name in "
                f"{' or '.join(RESPONSE_TOPICS)}"
            )
        t, r, y = _aligned(log, TOPIC_REFERENCE, name, topic, name)
        out.append(step_response_metrics(t, r, y, channel=name, response_topic=topic))
    return tuple(out)


def signal_stats(log: LogData, topic: str, name: str) -> SignalStats | None:
    """RMS and peak deviation of a signal from its initial value; None if not logged."""
    if not log.has(topic, name):
        return None
    v = log.topics[topic][name]
    v = v[np.isfinite(v)]
    if v.size == 0:
        return None
    dev = v - v[0]
    return SignalStats(
        topic=topic,
        name=name,
        initial=float(v[0]),
        rms_deviation=float(np.sqrt(np.mean(dev**2))),
        peak_deviation=float(np.max(np.abs(dev))),
        maximum=float(np.max(v)),
        minimum=float(np.min(v)),
    )


def saturation_stats(
    log: LogData, limits_deg: Mapping[str, float] | None = None
) -> tuple[SaturationStat, ...]:
    """Time each surface sat at its limit (actual /controls/surface position within 1e-6 of
    the limit) or, when no actual positions are logged, was commanded at or beyond it."""
    limits = dict(DEFAULT_SURFACE_LIMITS_DEG if limits_deg is None else limits_deg)
    out = []
    for surface, limit in limits.items():
        for topic, tol in ((TOPIC_SURFACE, 1e-6), (TOPIC_COMMAND, 0.0)):
            if log.has(topic, surface):
                v = log.topics[topic][surface]
                at_limit = np.abs(v) >= limit * (1.0 - tol)
                dt = log.dt_s if log.dt_s else _median_dt(log.time_s[topic])
                count = int(np.count_nonzero(at_limit))
                out.append(
                    SaturationStat(surface, float(limit), topic, count * dt, count / max(1, v.size))
                )
                break
    return tuple(out)


def _median_dt(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def departure_events(log: LogData) -> tuple[LogEvent, ...]:
    """Events that report a departure: their text starts with "departure" (the simulation
    writes ``"departure: <reason>"``). Other "error" events (``"run aborted: ..."`` of a run
    that stopped early) and the final ``"end"`` are not departures."""
    return tuple(e for e in log.events if e.text.strip().lower().startswith("departure"))


def check_replayable(log: LogData) -> None:
    """InputError naming the missing topics when the log lacks what replay needs."""
    missing = [t for t in REQUIRED_TOPICS if t not in log.topics]
    if missing:
        raise InputError(
            f"{log.path}: not a flightval run log: topic(s) {', '.join(missing)} missing; the "
            f"log has {', '.join(log.topics) or 'no data topics'}"
        )


__all__ = [
    "DEFAULT_SURFACE_LIMITS_DEG",
    "GUST_SIGNALS",
    "MAX_OVERLAY_LOGS",
    "MIN_STEP_SAMPLES",
    "REQUIRED_TOPICS",
    "RESPONSE_TOPICS",
    "SETTLING_BAND",
    "SaturationStat",
    "SignalStats",
    "StepMetrics",
    "check_replayable",
    "departure_events",
    "saturation_stats",
    "signal_stats",
    "step_response_metrics",
    "tracking_metrics",
]
