"""The log of a deterministic or transition run, written as ``simulation.log`` says, and the
run's samples as the log data its metrics are computed from (so that the metrics never depend
on the log mode)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from flightval.serialize import to_jsonable

__all__ = ["in_memory_log", "write_log"]


def write_log(path: Path, mode: str, *, dt_s: float, channels, events, metadata, **kw):
    """Write a run's log as ``simulation.log`` says and return the log data its metrics are
    computed from: the run's own samples in memory (``in_memory_log``), whatever the file holds,
    so that the metrics never depend on the log mode.

    Parameters
    ----------
    path : the MCAP file
    mode : 'full', 'summary' (``write_run_log(mode="summary")``) or 'none' (no file)
    dt_s : sample period [s]
    channels, events, metadata : as ``flightval.flightlog.write_run_log`` takes them
    kw : more ``write_run_log`` options (e.g. ``geodetic_origin``)

    Returns
    -------
    (the path written, or None for 'none'; the ``LogData`` of the run in memory)
    """
    from flightval.flightlog import write_run_log

    written = None
    if mode != "none":
        write_run_log(
            path, dt_s=dt_s, channels=channels, events=events, metadata=metadata,
            mode="full" if mode == "full" else "summary", **kw,
        )  # fmt: skip
        written = str(path)
    return written, in_memory_log(str(path), dt_s, channels, events, metadata)


def in_memory_log(path: str, dt_s: float, channels, events, metadata):
    """A ``flightval.flightlog.LogData`` of a run's channels as ``read_log`` gives a full log
    back: sample k at step k, time k dt_s [s]; each event at step round(t / dt_s)."""
    from flightval.flightlog.reader import LogData, LogEvent

    topics = {t: {k: np.asarray(v, float) for k, v in f.items()} for t, f in channels.items()}
    topics = {t: f for t, f in topics.items() if f}
    n = len(next(iter(next(iter(topics.values())).values()))) if topics else 0
    steps = np.arange(n, dtype=np.int64)
    evs = sorted(
        (LogEvent(round(t / dt_s) * dt_s, round(t / dt_s), lv, str(tx)) for t, lv, tx in events),
        key=lambda e: e.step,
    )
    meta = {k: {kk: vv if isinstance(vv, str) else json.dumps(to_jsonable(vv))
                for kk, vv in rec.items()} for k, rec in (metadata or {}).items()}  # fmt: skip
    return LogData(
        path=path,
        dt_s=dt_s,
        topics=topics,
        time_s={t: steps * dt_s for t in topics},
        steps={t: steps for t in topics},
        metadata=meta,
        events=tuple(evs),
    )
