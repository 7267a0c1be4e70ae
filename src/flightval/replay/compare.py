"""Comparison of run logs: differences of the overlaid signals on the base log's time grid.

Part of :mod:`flightval.replay` (which re-exports every name).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from flightval.flightlog import TOPIC_COMMAND, TOPIC_REFERENCE, TOPIC_SURFACE, LogData
from flightval.replay.metrics import DEFAULT_SURFACE_LIMITS_DEG, GUST_SIGNALS, RESPONSE_TOPICS


@dataclass(frozen=True)
class SignalDifference:
    """Difference of one signal between a log and the base log, on the base log's time grid."""

    topic: str
    name: str
    max_abs_difference: float
    rms_difference: float


@dataclass(frozen=True)
class Comparison:
    """Differences of the overlaid signals between ``other`` and ``base``."""

    base: str
    other: str
    differences: tuple[SignalDifference, ...]

    def to_dict(self) -> dict:
        """Kept for ``flightval.pipeline.differences`` (calls it); the shape is the fields."""
        return {
            "base": self.base,
            "other": self.other,
            "differences": [asdict(d) for d in self.differences],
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


__all__ = ["Comparison", "SignalDifference", "compare_logs", "overlay_signals"]
