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
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flightval.errors import InputError
from flightval.flightlog import (
    MCAP_MAGIC,
    TOPIC_COMMAND,
    TOPIC_GUST,
    TOPIC_OUTPUTS,
    TOPIC_REFERENCE,
    TOPIC_STATE,
    TOPIC_SURFACE,
    LogData,
    LogEvent,
    find_logs,
    read_log,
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

    def to_dict(self) -> dict:
        return dict(self.__dict__)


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

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class SaturationStat:
    """Time a surface spent at (or commanded beyond) its limit [s] and as a fraction of the run."""

    surface: str
    limit_deg: float
    source_topic: str
    time_s: float
    fraction: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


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
        return {
            "path": self.path,
            "label": self.label,
            "run": self.run,
            "dt_s": self.dt_s,
            "duration_s": self.duration_s,
            "n_samples": self.n_samples,
            "tracking": [m.to_dict() for m in self.tracking],
            "signals": [s.to_dict() for s in self.signals],
            "saturation": [s.to_dict() for s in self.saturation],
            "gust_rms": self.gust_rms,
            "departures": [e.to_dict() for e in self.departures],
            "event_count": self.event_count,
        }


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


# --------------------------------------------------------------------------------------------
# Comparison of logs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SignalDifference:
    """Difference of one signal between a log and the base log, on the base log's time grid."""

    topic: str
    name: str
    max_abs_difference: float
    rms_difference: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class Comparison:
    """Differences of the overlaid signals between ``other`` and ``base``."""

    base: str
    other: str
    differences: tuple[SignalDifference, ...]

    def to_dict(self) -> dict:
        return {
            "base": self.base,
            "other": self.other,
            "differences": [d.to_dict() for d in self.differences],
        }


def overlay_signals(log: LogData) -> list[tuple[str, str]]:
    """Signals shown in overlays: commanded responses, alpha, q, nz, surfaces."""
    sig: list[tuple[str, str]] = []
    if log.has(TOPIC_REFERENCE):
        for name in log.topics[TOPIC_REFERENCE]:
            topic = next((tp for tp in RESPONSE_TOPICS if log.has(tp, name)), None)
            if topic is not None:
                sig.append((topic, name))
    for tp, name in GUST_SIGNALS:
        if log.has(tp, name) and (tp, name) not in sig:
            sig.append((tp, name))
    surf = TOPIC_SURFACE if log.has(TOPIC_SURFACE) else TOPIC_COMMAND
    for name in DEFAULT_SURFACE_LIMITS_DEG:
        if log.has(surf, name):
            sig.append((surf, name))
    return sig


def _on_grid(base: LogData, other: LogData, topic: str, name: str) -> tuple[np.ndarray, ...]:
    tb, vb = base.time_s[topic], base.topics[topic][name]
    to, vo = other.time_s[topic], other.topics[topic][name]
    keep = (tb >= to[0]) & (tb <= to[-1])
    return tb[keep], vb[keep], np.interp(tb[keep], to, vo)


def compare_logs(base: LogData, other: LogData) -> Comparison:
    """Max and RMS differences of the overlay signals (``other`` interpolated onto ``base``)."""
    diffs = []
    for topic, name in overlay_signals(base):
        if not other.has(topic, name):
            continue
        _t, vb, vo = _on_grid(base, other, topic, name)
        d = vo - vb
        d = d[np.isfinite(d)]
        if d.size == 0:
            continue
        diffs.append(
            SignalDifference(topic, name, float(np.max(np.abs(d))), float(np.sqrt(np.mean(d**2))))
        )
    return Comparison(base.path, other.path, tuple(diffs))


# --------------------------------------------------------------------------------------------
# Plots (matplotlib, Agg canvas; no pyplot global state)
# --------------------------------------------------------------------------------------------


def _display(name: str, values: np.ndarray) -> tuple[np.ndarray, str]:
    """Angles shown in degrees: ``alpha_rad`` -> (deg values, "alpha [deg]")."""
    if name.endswith("_rad"):
        return np.degrees(values), f"{name[:-4]} [deg]"
    if name.endswith("_rps"):
        return np.degrees(values), f"{name[:-4]} [deg/s]"
    for suffix, unit in (("_deg", "deg"), ("_fps", "ft/s"), ("_g", "g"), ("_ft", "ft")):
        if name.endswith(suffix):
            return values, f"{name[: -len(suffix)]} [{unit}]"
    return values, name


def _figure(rows: int, cols: int = 1, width: float = 10.0):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, 2.2 * rows + 0.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return fig, axes


def _mark_events(ax, log: LogData) -> None:
    for e in log.events:
        if e.level == "error" or "departure" in e.text.lower():
            ax.axvline(e.t_s, color="red", lw=1.0, ls="--")
        elif e.level == "warning":
            ax.axvline(e.t_s, color="orange", lw=0.6, ls=":")


def plot_history(
    log: LogData,
    out_dir: str | Path,
    surface_limits_deg: Mapping[str, float] | None = None,
) -> Path:
    """Time-history figure of one log (reference vs response, alpha, q, nz, surfaces, gusts).

    Returns the PNG path ``<out_dir>/<log stem>_history.png``.
    """
    check_replayable(log)
    limits = DEFAULT_SURFACE_LIMITS_DEG if surface_limits_deg is None else surface_limits_deg
    panels: list[tuple[str, tuple[str, str] | None]] = []
    if log.has(TOPIC_REFERENCE):
        for name in log.topics[TOPIC_REFERENCE]:
            resp_topic = next((tp for tp in RESPONSE_TOPICS if log.has(tp, name)), None)
            if resp_topic is not None:
                panels.append(("track", (resp_topic, name)))
    for tp, name in GUST_SIGNALS:
        if log.has(tp, name) and ("track", (tp, name)) not in panels:
            panels.append(("signal", (tp, name)))
    if log.has(TOPIC_SURFACE) or log.has(TOPIC_COMMAND):
        panels.append(("surfaces", None))
    if log.has(TOPIC_GUST):
        panels.append(("gust", None))
    fig, axes = _figure(len(panels))
    for ax, (kind, what) in zip(axes[:, 0], panels, strict=True):
        if kind == "track":
            assert what is not None  # "track" panels always name a (topic, signal)
            topic, name = what
            y, label = _display(name, log.topics[topic][name])
            r, _ = _display(name, log.topics[TOPIC_REFERENCE][name])
            ax.plot(log.time_s[TOPIC_REFERENCE], r, "k--", lw=1.0, label="reference")
            ax.plot(log.time_s[topic], y, lw=1.2, label="response")
            ax.set_ylabel(label)
            ax.legend(loc="best", fontsize=8)
        elif kind == "signal":
            assert what is not None  # "signal" panels always name a (topic, signal)
            topic, name = what
            y, label = _display(name, log.topics[topic][name])
            ax.plot(log.time_s[topic], y, lw=1.2)
            ax.set_ylabel(label)
        elif kind == "surfaces":
            topic = TOPIC_SURFACE if log.has(TOPIC_SURFACE) else TOPIC_COMMAND
            for name, lim in limits.items():
                if log.has(topic, name):
                    line = ax.plot(log.time_s[topic], log.topics[topic][name], lw=1.0, label=name)
                    for sign in (1, -1):
                        ax.axhline(sign * lim, color=line[0].get_color(), lw=0.6, ls=":")
            ax.set_ylabel("surface [deg]")
            ax.legend(loc="best", fontsize=8)
        else:
            for name, v in log.topics[TOPIC_GUST].items():
                if name.endswith("_fps"):
                    ax.plot(log.time_s[TOPIC_GUST], v, lw=0.8, label=name)
            ax.set_ylabel("gust [ft/s]")
            ax.legend(loc="best", fontsize=8)
        _mark_events(ax, log)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(f"{Path(log.path).name}  ({log.label()})", fontsize=10)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{Path(log.path).stem}_history.png"
    fig.savefig(path, dpi=100)
    return path


def plot_overlay(logs: Sequence[LogData], out_dir: str | Path, name: str = "overlay.png") -> Path:
    """Overlay of several logs (left column) and their differences from the first (right).

    The signals are those of :func:`overlay_signals` of the first log; other logs are
    interpolated onto its time grid for the differences.
    """
    if len(logs) < 2:
        raise InputError("overlay: give at least two logs")
    base = logs[0]
    for log in logs:
        check_replayable(log)
    signals = overlay_signals(base)
    fig, axes = _figure(len(signals), 2, width=14.0)
    for row, (topic, field) in enumerate(signals):
        ax_v, ax_d = axes[row]
        label = field
        for log in logs:
            if not log.has(topic, field):
                continue
            y, label = _display(field, log.topics[topic][field])
            ax_v.plot(log.time_s[topic], y, lw=1.0, label=log.label())
        if base.has(TOPIC_REFERENCE, field):
            r, _ = _display(field, base.topics[TOPIC_REFERENCE][field])
            ax_v.plot(base.time_s[TOPIC_REFERENCE], r, "k--", lw=0.8, label="reference")
        for log in logs[1:]:
            if log.has(topic, field):
                t, vb, vo = _on_grid(base, log, topic, field)
                d, _ = _display(field, vo - vb)
                ax_d.plot(t, d, lw=1.0, label=f"{log.label()} - {base.label()}")
        ax_v.set_ylabel(label)
        ax_d.set_ylabel(f"Δ {label}")
        for ax in (ax_v, ax_d):
            ax.grid(True, alpha=0.3)
        if row == 0:
            ax_v.legend(loc="best", fontsize=8)
            ax_d.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("time [s]")
    axes[-1, 1].set_xlabel("time [s]")
    fig.suptitle(f"overlay of {len(logs)} logs (differences from {base.label()})", fontsize=10)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / name
    fig.savefig(path, dpi=100)
    return path


# --------------------------------------------------------------------------------------------
# Replay of one or many logs
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BadLog:
    """A log that could not be read or replayed: its path, why, and what to do about it."""

    path: str
    error: str
    hint: str

    def to_dict(self) -> dict:
        return dict(self.__dict__)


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

    results: tuple[ReplayResult, ...]
    comparisons: tuple[Comparison, ...]
    plots: tuple[str, ...]
    bad_logs: tuple[BadLog, ...] = ()

    def to_dict(self) -> dict:
        return {
            "logs": [r.to_dict() for r in self.results],
            "comparisons": [c.to_dict() for c in self.comparisons],
            "plots": list(self.plots),
            "bad_logs": [b.to_dict() for b in self.bad_logs],
        }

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


__all__ = [
    "DEFAULT_SURFACE_LIMITS_DEG",
    "BadLog",
    "Comparison",
    "ReplayResult",
    "ReplaySummary",
    "SaturationStat",
    "SignalDifference",
    "SignalStats",
    "StepMetrics",
    "analyze_log",
    "compare_logs",
    "departure_events",
    "plot_history",
    "plot_overlay",
    "replay",
    "saturation_stats",
    "signal_stats",
    "step_response_metrics",
    "tracking_metrics",
]
