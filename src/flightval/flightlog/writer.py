"""Writing run logs (format ``flightval-log/2``): :class:`RunLogWriter` and
:func:`write_run_log` (the "run" metadata record is
:func:`flightval.flightlog.metadata.run_metadata`).

Messages are ROS 2 CDR (:mod:`flightval.flightlog.cdr`) built by numpy a whole run or chunk
at a time and written as blocks by :class:`flightval.flightlog.mcap_file.McapFileWriter`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np

from flightval import __version__
from flightval.errors import InputError
from flightval.flightlog import cdr
from flightval.flightlog.encode import POSE_FIELDS, Series, event_block, fixed_series, pose_series
from flightval.flightlog.foxglove import _FOXGLOVE_SCHEMAS
from flightval.flightlog.mcap_file import McapFileWriter, MessageBlock
from flightval.flightlog.schema import (
    EVENT_LEVELS,
    LOG_FORMAT,
    LOG_META_NAME,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_OUTPUTS,
    TOPIC_POSE,
    TOPIC_STATE,
    LogMode,
    check_writer_arguments,
    summary_decimation,
)
from flightval.serialize import to_jsonable

_SUMMARY_TOPICS = (TOPIC_STATE, TOPIC_OUTPUTS)


@dataclass(frozen=True)
class _Topic:
    channel_id: int
    fields: tuple[str, ...]


class RunLogWriter:
    """Writer of one run's MCAP log; a context manager that always finishes the file.

    Parameters
    ----------
    path : the .mcap file to create (its folder is created; an existing file is replaced)
    dt_s : sample time [s]; sample ``k`` is logged at ``log_time = k * round(dt_s * 1e9)`` [ns]
    metadata : MCAP metadata records, name -> {key: value} (non-str values are JSON-encoded)
    flush_every_s : end a chunk at least this often [s of simulated time]
    geodetic_origin : (lat_deg, lon_deg, alt_m) of north = east = alt = 0; adds /aircraft/fix
    mode : "full" (every topic, pose, fix) or "summary" (/aircraft/state and /aircraft/outputs
        at every ``ceil(0.1 s / dt_s)``-th step only, no pose or fix; events as given)

    Samples are buffered and encoded a chunk at a time. The file is finished (summary and
    footer written) on leaving the ``with`` block, also on an exception or KeyboardInterrupt,
    after an "error" event naming the exception.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        dt_s: float,
        metadata: Mapping[str, Mapping[str, Any]] | None = None,
        flush_every_s: float = 2.0,
        geodetic_origin: tuple[float, float, float] | None = None,
        mode: LogMode = "full",
    ) -> None:
        self.dt_ns = check_writer_arguments(dt_s, flush_every_s, mode, geodetic_origin)
        self.path = Path(path)
        self.dt_s = float(dt_s)
        self.flush_every_s = float(flush_every_s)
        self.mode: LogMode = mode
        self.decimation = 1 if mode == "full" else summary_decimation(self.dt_s)
        self._flush_steps = max(1, math.floor(flush_every_s / dt_s + 1e-9))
        self.geodetic_origin: tuple[float, float, float] | None = None
        if geodetic_origin is not None:
            lat, lon, alt = (float(v) for v in geodetic_origin)
            self.geodetic_origin = (lat, lon, alt)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Written as NAME.part until its header and metadata are on disk, then renamed: a
        # process killed while it opens a log leaves no .mcap file that is not an MCAP file.
        self._partial = self.path.with_name(self.path.name + ".part")
        self._stream: BinaryIO = self._partial.open("wb")
        self._file = McapFileWriter(self._stream, library=f"flightval {__version__}")
        self._topics: dict[str, _Topic] = {}
        self._extra: dict[str, int] = {}  # pose, fix, events channels
        self._rows: dict[str, list[tuple[float, ...]]] = {}
        self._row_steps: dict[str, list[int]] = {}
        self._events: list[tuple[int, str, str]] = []
        self._last_step = -1
        self._flush_anchor = 0
        self._last_flush_step = -1
        self._pose_started = False
        self._closed = False
        log_meta = {
            "format": LOG_FORMAT,
            "dt_s": repr(self.dt_s),
            "dt_ns": str(self.dt_ns),
            "flush_every_s": repr(self.flush_every_s),
            "mode": mode,
            "decimation": str(self.decimation),
            "flightval_version": __version__,
        }
        if self.geodetic_origin is not None:
            log_meta["geodetic_origin"] = json.dumps(list(self.geodetic_origin))
        try:
            self.add_metadata(LOG_META_NAME, log_meta)
            for name, record in (metadata or {}).items():
                self.add_metadata(name, record)
            self._file.flush()
            os.replace(self._partial, self.path)
        except BaseException:
            self.close()
            self._partial.unlink(missing_ok=True)
            raise

    # context manager --------------------------------------------------------------------------
    def __enter__(self) -> RunLogWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> Literal[False]:
        if exc_type is not None and not self._closed:
            try:
                self.event(max(self._last_step, 0), "error", f"run aborted: {exc_type.__name__}")
            except Exception:  # the file must still be finished
                pass
        self.close()
        return False

    def close(self) -> None:
        """Finish the file (summary, indexes, footer) and close it; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            try:
                self._emit_buffer()
            finally:
                self._file.finish()
        finally:
            self._stream.close()

    @property
    def message_count(self) -> int:
        """Messages in the chunks written so far."""
        return self._file.n_messages

    @property
    def last_flush_step(self) -> int:
        """Step of the latest flush: every message written before it is in the file (-1: none)."""
        return self._last_flush_step

    @property
    def last_step(self) -> int:
        """Step of the latest sample or event written (-1 before the first)."""
        return self._last_step

    # records ----------------------------------------------------------------------------------
    def add_metadata(self, name: str, data: Mapping[str, Any]) -> None:
        """Add an MCAP metadata record ``name`` (values that are not str are JSON-encoded)."""
        self._check_open()
        record = {
            str(k): v if isinstance(v, str) else json.dumps(to_jsonable(v)) for k, v in data.items()
        }
        self._file.add_metadata(name, record)

    def add_attachment(
        self, name: str, data: bytes | str | Mapping | list, media_type: str = "application/json"
    ) -> None:
        """Attach a blob (bytes, text, or JSON data) to the log at the current sim time."""
        self._check_open()
        if isinstance(data, bytes):
            blob = data
        elif isinstance(data, str):
            blob = data.encode()
        else:
            blob = json.dumps(to_jsonable(data)).encode()
        t_ns = max(self._last_step, 0) * self.dt_ns
        self._file.add_attachment(name, media_type, blob, log_time=t_ns, create_time=t_ns)

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the log writer is already closed")

    def _data_topic(self, topic: str, fields: tuple[str, ...]) -> _Topic:
        known = self._topics.get(topic)
        if known is not None:
            return known
        if not topic.startswith("/") or not fields:
            raise InputError(f"topic {topic!r}: topics start with '/' and carry at least one field")
        ros = cdr.ros_field_names(fields)
        sid = self._file.add_schema(
            cdr.data_schema_name(topic), cdr.SCHEMA_ENCODING, cdr.data_schema_text(ros).encode()
        )
        meta = {} if ros == fields else {cdr.FIELDS_KEY: json.dumps(list(fields))}
        cid = self._file.add_channel(topic, cdr.MESSAGE_ENCODING, sid, meta)
        self._topics[topic] = _Topic(cid, fields)
        return self._topics[topic]

    def _extra_channel(self, topic: str) -> int:
        known = self._extra.get(topic)
        if known is None:
            if topic == TOPIC_EVENTS:
                schema = _FOXGLOVE_SCHEMAS["foxglove.Log"]
                sid = self._file.add_schema(
                    "foxglove.Log", "jsonschema", json.dumps(schema).encode()
                )
                known = self._file.add_channel(topic, "json", sid)
            else:
                name, text = (
                    (cdr.FRAME_TRANSFORM_SCHEMA, cdr.FRAME_TRANSFORM_TEXT)
                    if topic == TOPIC_POSE
                    else (cdr.LOCATION_FIX_SCHEMA, cdr.LOCATION_FIX_TEXT)
                )
                sid = self._file.add_schema(name, cdr.SCHEMA_ENCODING, text.encode())
                known = self._file.add_channel(topic, cdr.MESSAGE_ENCODING, sid)
            self._extra[topic] = known
        return known

    def _advance(self, step: int) -> int:
        step = int(step)
        if step < 0 or step < self._last_step:
            raise ValueError(
                f"step {step}: steps must be non-negative and non-decreasing "
                f"(last written {self._last_step})"
            )
        self._last_step = step
        return step

    def flush(self) -> None:
        """End the current chunk now and push it to the file."""
        self._check_open()
        self._emit_buffer()
        self._flush_anchor = max(self._last_step, 0)
        self._last_flush_step = self._last_step

    # encoding ---------------------------------------------------------------------------------
    def _series(self, steps: np.ndarray, columns: Mapping[str, np.ndarray]) -> list[Series]:
        """Encoded messages of the data topics (topic -> (n, n_fields) values at ``steps``)
        and, from /aircraft/state, of /aircraft/pose and /aircraft/fix."""
        out = [
            fixed_series(self._topics[t].channel_id, steps, self.dt_ns, cdr.encode_data(v))
            for t, v in columns.items()
        ]
        state = self._topics.get(TOPIC_STATE)
        if (
            self.mode == "full"
            and state is not None
            and TOPIC_STATE in columns
            and set(POSE_FIELDS) <= set(state.fields)
        ):
            origin = self.geodetic_origin
            series = pose_series(
                steps,
                state.fields,
                columns[TOPIC_STATE],
                self.dt_ns,
                pose_channel=self._extra_channel(TOPIC_POSE),
                fix_channel=None if origin is None else self._extra_channel(TOPIC_FIX),
                origin=origin,
                with_world=not self._pose_started,
            )
            self._pose_started = self._pose_started or bool(series)
            out += series
        return out

    def _event_block(self, events: list[tuple[int, str, str]]) -> MessageBlock:
        return event_block(self._extra_channel(TOPIC_EVENTS), events, self.dt_ns)

    def _write_chunks(
        self, series: list[Series], events: list[tuple[int, str, str]], start: int
    ) -> None:
        """Chunks of ``flush_steps`` steps from ``start`` (events before it go in the first)."""
        windows: set[int] = set()
        for s in series:  # every window between a series' first and last step
            if s.steps.size:
                first, last = ((int(s.steps[i]) - start) // self._flush_steps for i in (0, -1))
                windows.update(range(first, last + 1))
        windows.update(max(0, (step - start) // self._flush_steps) for step, _l, _t in events)
        order = sorted(windows)
        bounds = start + self._flush_steps * np.array([(w, w + 1) for w in order], dtype=np.int64)
        cuts = [s.cut(bounds.reshape(-1, 2)) for s in series]
        ei = 0
        for k, hi in enumerate(bounds.reshape(-1, 2)[:, 1].tolist()):
            blocks = [c[k] for c in cuts]
            ej = ei
            while ej < len(events) and events[ej][0] < hi:
                ej += 1
            if ej > ei:
                blocks.append(self._event_block(events[ei:ej]))
            ei = ej
            self._file.write_chunk(blocks)
        self._file.flush()

    def _emit_buffer(self) -> None:
        """Encode the buffered samples and events as one chunk."""
        if not self._rows and not self._events:
            return
        series: list[Series] = []
        for topic, rows in self._rows.items():
            steps = np.asarray(self._row_steps[topic], dtype=np.int64)
            series += self._series(steps, {topic: np.array(rows, dtype=np.float64)})
        events = self._events
        self._rows, self._row_steps, self._events = {}, {}, []
        blocks = [s.block for s in series]
        if events:
            blocks.append(self._event_block(events))
        self._file.write_chunk(blocks)
        self._file.flush()

    # samples and events ----------------------------------------------------------------------
    def write_sample(self, step: int, messages: Mapping[str, Mapping[str, float]]) -> None:
        """Write one sample: one message per topic at ``log_time = step * dt_ns``.

        Parameters
        ----------
        step : integer sample counter (non-decreasing)
        messages : topic -> {field: value}; a topic's field names are fixed by its first sample
        """
        self._check_open()
        step = self._advance(step)
        keep = self.mode == "full" or step % self.decimation == 0
        for topic, values in messages.items():
            if not values or not keep:  # e.g. a controller without states: no channel
                continue
            if self.mode == "summary" and topic not in _SUMMARY_TOPICS:
                continue
            fields = self._data_topic(topic, tuple(values)).fields
            try:
                row = tuple(float(values[f]) for f in fields)
            except KeyError as exc:
                raise InputError(
                    f"topic {topic}: field {exc.args[0]!r} missing at step {step}; "
                    f"fields are {', '.join(fields)}"
                ) from None
            if len(values) != len(fields):
                extra = sorted(set(values) - set(fields))
                raise InputError(
                    f"topic {topic}: fields {extra} at step {step} not in its first sample"
                )
            self._rows.setdefault(topic, []).append(row)
            self._row_steps.setdefault(topic, []).append(step)
        if step - self._flush_anchor >= self._flush_steps:
            self._emit_buffer()
            self._flush_anchor = self._last_flush_step = step

    def event(self, step: int, level: str, text: str) -> None:
        """Write an event as a ``foxglove.Log`` on /events; "error" events are flushed at once.

        Parameters
        ----------
        step : sample counter of the event
        level : "info", "warning" or "error"
        text : the message
        """
        self._check_open()
        if level not in EVENT_LEVELS:
            raise InputError(f"event level {level!r}: allowed are {', '.join(EVENT_LEVELS)}")
        step = self._advance(step)
        self._events.append((step, level, str(text)))
        if level == "error":
            self.flush()

    def write_channels(
        self,
        channels: Mapping[str, Mapping[str, np.ndarray]],
        start_step: int = 0,
        events: Iterable[tuple[float, str, str]] = (),
    ) -> int:
        """Write whole time histories: sample ``i`` of every array goes to step ``start_step + i``.

        The whole history is encoded at once (numpy) and written in chunks of
        ``flush_every_s``. In "summary" mode only /aircraft/state and /aircraft/outputs are
        written, at every ``decimation``-th sample.

        Parameters
        ----------
        channels : topic -> field -> 1-D array, all of the same length n
        start_step : step of the first sample
        events : (t_s, level, text) at step ``round(t_s / dt_s)`` (not before the last step
            written)

        Returns
        -------
        int : number of samples given
        """
        self._check_open()
        columns: dict[str, np.ndarray] = {}
        n = None
        for topic, fields in channels.items():
            names = tuple(fields)
            if not names:
                continue
            cols = []
            for name in names:
                arr = np.asarray(fields[name], dtype=float)
                if arr.ndim != 1:
                    raise InputError(f"channels[{topic!r}][{name!r}]: expected a 1-D array")
                if n is None:
                    n = arr.size
                elif arr.size != n:
                    raise InputError(
                        f"channels[{topic!r}][{name!r}]: {arr.size} samples, others have {n}"
                    )
                cols.append(arr)
            if self.mode == "summary" and topic not in _SUMMARY_TOPICS:
                continue
            known = self._topics.get(topic)
            if known is not None and known.fields != names:
                raise InputError(
                    f"topic {topic}: fields {', '.join(names)} differ from its first sample's "
                    f"{', '.join(known.fields)}"
                )
            self._data_topic(topic, names)
            columns[topic] = np.column_stack(cols)
        n = n or 0
        pending = sorted(
            ((self._event_step(t), level, str(text)) for t, level, text in events),
            key=lambda e: e[0],
        )
        for _step, level, _text in pending:
            if level not in EVENT_LEVELS:
                raise InputError(f"event level {level!r}: allowed are {', '.join(EVENT_LEVELS)}")
        if n and (start_step < 0 or start_step < self._last_step):
            raise ValueError(
                f"start_step {start_step}: steps must be non-negative and non-decreasing "
                f"(last written {self._last_step})"
            )
        self._emit_buffer()
        floor = max(self._last_step, 0)
        pending = [(max(s, floor), lv, tx) for s, lv, tx in pending]
        k = self.decimation
        index = np.arange(0, n, k)
        steps = (start_step + index).astype(np.int64)
        series = self._series(steps, {t: v[index] if k > 1 else v for t, v in columns.items()})
        self._write_chunks(series, pending, start_step)
        ends = ([int(steps[-1])] if steps.size else []) + [e[0] for e in pending[-1:]]
        self._last_step = max([self._last_step, *ends])
        self._flush_anchor = max(self._last_step, 0)
        self._last_flush_step = self._last_step
        return n

    def _event_step(self, t_s: float) -> int:
        return round(float(t_s) / self.dt_s)


def write_run_log(
    path: str | Path,
    *,
    dt_s: float,
    channels: Mapping[str, Mapping[str, np.ndarray]],
    events: Iterable[tuple[float, str, str]] = (),
    metadata: Mapping[str, Mapping[str, Any]] | None = None,
    attachments: Mapping[str, bytes | str | Mapping | list] | None = None,
    flush_every_s: float = 2.0,
    geodetic_origin: tuple[float, float, float] | None = None,
    mode: LogMode = "full",
) -> Path:
    """Write a whole run (time histories, events, metadata, attachments) to one MCAP file.

    ``mode="summary"`` keeps metadata, events and attachments as given and, of the time
    histories, /aircraft/state and /aircraft/outputs at <= 10 Hz (every
    ``ceil(0.1 s / dt_s)``-th sample), without pose or fix, and ends a chunk every
    ``flush_every_s`` times that decimation (about as many samples per chunk as a full log).
    Returns the path written. See :class:`RunLogWriter` for the parameters.
    """
    if mode == "summary":
        flush_every_s *= summary_decimation(float(dt_s))
    with RunLogWriter(
        path,
        dt_s=dt_s,
        metadata=metadata,
        flush_every_s=flush_every_s,
        geodetic_origin=geodetic_origin,
        mode=mode,
    ) as writer:
        for name, blob in (attachments or {}).items():
            writer.add_attachment(name, blob)
        writer.write_channels(channels, events=events)
    return Path(path)
