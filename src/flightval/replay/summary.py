"""Replay of one or many logs: per-log results, the summary of a set, unreadable logs.

Part of :mod:`flightval.replay` (which re-exports every name).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from flightval.errors import InputError
from flightval.flightlog import (
    MCAP_MAGIC,
    TOPIC_GUST,
    TOPIC_STATE,
    LogData,
    LogEvent,
    find_logs,
    read_log,
)
from flightval.replay.compare import Comparison, compare_logs
from flightval.replay.metrics import (
    GUST_SIGNALS,
    MAX_OVERLAY_LOGS,
    SaturationStat,
    SignalStats,
    StepMetrics,
    check_replayable,
    departure_events,
    saturation_stats,
    signal_stats,
    tracking_metrics,
)
from flightval.replay.plots import plot_history, plot_overlay
from flightval.serialize import json_field


@dataclass(frozen=True)
class ReplayResult:
    """Metrics of one log."""

    path: str
    label: str
    run: dict[str, str]
    dt_s: float | None
    duration_s: float
    n_samples: int
    tracking: tuple[StepMetrics, ...]
    signals: tuple[SignalStats, ...]
    saturation: tuple[SaturationStat, ...]
    gust_rms: dict[str, float]
    departures: tuple[LogEvent, ...]
    event_count: int

    def to_dict(self) -> dict:
        """Kept for ``flightval.pipeline.simulate_stage`` (calls it); the shape is the fields."""
        return {
            "path": self.path,
            "label": self.label,
            "run": self.run,
            "dt_s": self.dt_s,
            "duration_s": self.duration_s,
            "n_samples": self.n_samples,
            "tracking": [asdict(m) for m in self.tracking],
            "signals": [asdict(s) for s in self.signals],
            "saturation": [asdict(s) for s in self.saturation],
            "gust_rms": self.gust_rms,
            "departures": [asdict(e) for e in self.departures],
            "event_count": self.event_count,
        }


def analyze_log(
    log: LogData, surface_limits_deg: Mapping[str, float] | None = None
) -> ReplayResult:
    """All replay metrics of one log."""
    check_replayable(log)
    t = log.time_s[TOPIC_STATE]
    signals = tuple(
        s for s in (signal_stats(log, tp, name) for tp, name in GUST_SIGNALS) if s is not None
    )
    gust_rms = {}
    if log.has(TOPIC_GUST):
        for name, v in log.topics[TOPIC_GUST].items():
            v = v[np.isfinite(v)]
            gust_rms[name] = float(np.sqrt(np.mean(v**2))) if v.size else math.nan
    run = log.run
    return ReplayResult(
        path=log.path,
        label=log.label(),
        run=run,
        dt_s=log.dt_s,
        duration_s=float(t[-1] - t[0]) if t.size else 0.0,
        n_samples=int(t.size),
        tracking=tracking_metrics(log),
        signals=signals,
        saturation=saturation_stats(log, surface_limits_deg),
        gust_rms=gust_rms,
        departures=departure_events(log),
        event_count=len(log.events),
    )


@dataclass(frozen=True)
class BadLog:
    """A log that could not be read or replayed: its path, why, and what to do about it."""

    path: str
    error: str
    hint: str


def _bad_log(path: Path, exc: Exception) -> BadLog:
    error = str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"
    error = " ".join(error.split())
    try:
        with path.open("rb") as f:
            is_mcap = f.read(len(MCAP_MAGIC)) == MCAP_MAGIC
    except OSError:
        is_mcap = False
    if is_mcap:
        fixed = path.with_name(f"{path.stem}.recovered.mcap")
        hint = f"flightval log recover {path} -o {fixed}"
    else:
        hint = "not an MCAP file: nothing to recover; remove it from the folder"
    return BadLog(path=str(path), error=error, hint=hint)


@dataclass(frozen=True)
class ReplaySummary:
    """Replay of a set of logs: one result per log, comparisons with the first, plot files,
    and the logs that could not be read (``bad_logs``)."""

    # JSON key "logs"; a plain ``field`` (no default) wrapping ``json_field``'s metadata
    results: tuple[ReplayResult, ...] = field(metadata=json_field(name="logs").metadata)
    comparisons: tuple[Comparison, ...]
    plots: tuple[str, ...]
    bad_logs: tuple[BadLog, ...] = ()

    def tables(self) -> str:
        """The summary as plain-text tables (tracking per log and channel; gust response)."""
        from flightval.report import format_table

        def opt(v: float | None) -> object:
            return "-" if v is None else v

        track_rows = [
            [
                r.label,
                m.channel,
                opt(m.rise_time_s),
                opt(m.overshoot_pct),
                opt(m.settling_time_s),
                opt(m.steady_state_error),
                m.rms_tracking_error,
            ]
            for r in self.results
            for m in r.tracking
        ]
        sig_rows = []
        for r in self.results:
            stats = {s.name: s for s in r.signals}

            def cell(name: str, attr: str, stats=stats) -> object:
                return getattr(stats[name], attr) if name in stats else "-"

            sig_rows.append(
                [
                    r.label,
                    r.duration_s,
                    cell("alpha_rad", "rms_deviation"),
                    cell("alpha_rad", "peak_deviation"),
                    cell("q_rps", "rms_deviation"),
                    cell("q_rps", "peak_deviation"),
                    cell("nz_g", "rms_deviation"),
                    cell("nz_g", "peak_deviation"),
                    sum(s.time_s for s in r.saturation),
                    len(r.departures),
                ]
            )
        parts = []
        if track_rows:
            parts.append(
                format_table(
                    ["log", "channel", "rise s", "overshoot %", "settle s", "ss error", "rms err"],
                    track_rows,
                    ".4g",
                )
            )
        parts.append(
            format_table(
                [
                    "log",
                    "duration s",
                    "α rms dev rad",
                    "α peak dev rad",
                    "q rms dev rad/s",
                    "q peak dev rad/s",
                    "nz rms dev g",
                    "nz peak dev g",
                    "sat s",
                    "departures",
                ],
                sig_rows,
                ".4g",
            )
        )
        for c in self.comparisons:
            rows = [
                [d.topic, d.name, d.max_abs_difference, d.rms_difference] for d in c.differences
            ]
            parts.append(
                f"{Path(c.other).name} vs {Path(c.base).name}\n"
                + format_table(["topic", "field", "max |Δ|", "rms Δ"], rows, ".4g")
            )
        if self.plots:
            parts.append("\n".join(f"plot: {p}" for p in self.plots))
        if self.bad_logs:
            parts.append(
                f"{len(self.bad_logs)} log(s) could not be read\n"
                + format_table(
                    ["log", "error", "hint"], [[b.path, b.error, b.hint] for b in self.bad_logs]
                )
            )
        return "\n\n".join(parts)


def replay(
    paths: Iterable[str | Path],
    *,
    plot_dir: str | Path | None = None,
    surface_limits_deg: Mapping[str, float] | None = None,
    max_overlay: int = MAX_OVERLAY_LOGS,
) -> ReplaySummary:
    """Replay logs (files and folders of ``*.mcap``), one log in memory at a time.

    With ``plot_dir``, writes a time-history PNG per log and, for two or more logs, an overlay
    of the first ``max_overlay`` logs with their differences from the first. Comparisons with the
    first log are computed for the same logs.

    A log that cannot be read or replayed (truncated, damaged, not a run log) is listed in
    ``bad_logs`` with the reason and a hint, and the others are replayed.

    Raises
    ------
    InputError
        No log given or found, or none of them can be read (the first one's reason).
    """
    files = find_logs(paths)
    results, comparisons, plots, bad = [], [], [], []
    kept: list[LogData] = []
    for path in files:
        try:
            log = read_log(path)
            result = analyze_log(log, surface_limits_deg)
        except Exception as exc:  # one bad file must not stop the folder
            if len(files) == 1 and isinstance(exc, InputError):
                raise
            bad.append(_bad_log(path, exc))
            continue
        results.append(result)
        if plot_dir is not None:
            plots.append(str(plot_history(log, plot_dir, surface_limits_deg)))
        if len(files) > 1 and len(kept) < max_overlay:
            if kept:
                comparisons.append(compare_logs(kept[0], log))
            kept.append(log)
    if not results:
        raise InputError(
            f"none of the {len(files)} logs can be read; first: {bad[0].path}: {bad[0].error} "
            f"(hint: {bad[0].hint})"
        )
    if plot_dir is not None and len(kept) >= 2:
        plots.append(str(plot_overlay(kept, plot_dir)))
    return ReplaySummary(tuple(results), tuple(comparisons), tuple(plots), tuple(bad))


__all__ = ["BadLog", "ReplayResult", "ReplaySummary", "analyze_log", "replay"]
