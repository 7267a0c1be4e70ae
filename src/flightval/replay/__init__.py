"""Replay of run logs: tracking metrics, gust response, saturation, departures, plots, overlays.

Reads logs written by :mod:`flightval.flightlog` (the log format is described there). Each field
of ``/reference`` is a commanded channel; its response is the field of the same name in
``/aircraft/state`` or ``/aircraft/outputs``. Step metrics follow the usual time-domain
definitions (e.g. Ogata, *Modern Control Engineering*, 5th ed., sec. 5-3; MATLAB ``stepinfo``):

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

The code is split by stage: :mod:`~flightval.replay.metrics` (step, tracking, signal and
saturation metrics, departures), :mod:`~flightval.replay.compare` (differences between logs),
:mod:`~flightval.replay.plots` (time histories, overlays) and :mod:`~flightval.replay.summary`
(one log's result, the replay of many). Every public name is importable from here.
"""

from __future__ import annotations

from flightval.replay.compare import Comparison, SignalDifference, compare_logs, overlay_signals
from flightval.replay.metrics import (
    DEFAULT_SURFACE_LIMITS_DEG,
    GUST_SIGNALS,
    MAX_OVERLAY_LOGS,
    MIN_STEP_SAMPLES,
    REQUIRED_TOPICS,
    RESPONSE_TOPICS,
    SETTLING_BAND,
    SaturationStat,
    SignalStats,
    StepMetrics,
    check_replayable,
    departure_events,
    saturation_stats,
    signal_stats,
    step_response_metrics,
    tracking_metrics,
)
from flightval.replay.plots import plot_history, plot_overlay
from flightval.replay.summary import BadLog, ReplayResult, ReplaySummary, analyze_log, replay

__all__ = [
    "DEFAULT_SURFACE_LIMITS_DEG",
    "GUST_SIGNALS",
    "MAX_OVERLAY_LOGS",
    "MIN_STEP_SAMPLES",
    "REQUIRED_TOPICS",
    "RESPONSE_TOPICS",
    "SETTLING_BAND",
    "BadLog",
    "Comparison",
    "ReplayResult",
    "ReplaySummary",
    "SaturationStat",
    "SignalDifference",
    "SignalStats",
    "StepMetrics",
    "analyze_log",
    "check_replayable",
    "compare_logs",
    "departure_events",
    "overlay_signals",
    "plot_history",
    "plot_overlay",
    "replay",
    "saturation_stats",
    "signal_stats",
    "step_response_metrics",
    "tracking_metrics",
]
