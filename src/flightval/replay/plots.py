"""Replay plots: time histories of one log and overlays of several (matplotlib, Agg canvas).

Part of :mod:`flightval.replay` (which re-exports every name). No pyplot global state.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from flightval.errors import InputError
from flightval.flightlog import (
    TOPIC_COMMAND,
    TOPIC_GUST,
    TOPIC_REFERENCE,
    TOPIC_SURFACE,
    LogData,
)
from flightval.replay.compare import _on_grid, overlay_signals
from flightval.replay.metrics import (
    DEFAULT_SURFACE_LIMITS_DEG,
    GUST_SIGNALS,
    RESPONSE_TOPICS,
    check_replayable,
)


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


__all__ = ["plot_history", "plot_overlay"]
