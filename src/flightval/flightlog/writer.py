"""Writing run logs: :class:`RunLogWriter` and :func:`write_run_log` (the "run" metadata record
is :func:`flightval.flightlog.metadata.run_metadata`)."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, BinaryIO, Literal

import numpy as np

from flightval import __version__
from flightval.errors import InputError
from flightval.flightlog.foxglove import (
    _FOXGLOVE_SCHEMAS,
    euler_to_quaternion,
    ned_to_geodetic,
)
from flightval.flightlog.schema import (
    EVENT_LEVELS,
    FT2M,
    LOG_FORMAT,
    LOG_META_NAME,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_POSE,
    TOPIC_STATE,
)
from flightval.serialize import to_jsonable


def _num(value: float) -> str:
    """JSON text of a float that reads back bit-exactly (non-finite -> null)."""
    v = float(value)
    return repr(v) if math.isfinite(v) else "null"


def _stamp(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


class RunLogWriter:
    """Writer of one run's MCAP log; a context manager that always finishes the file.

    Parameters
    ----------
    path : the .mcap file to create (its folder is created; an existing file is replaced)
    dt_s : sample time [s]; sample ``k`` is logged at ``log_time = k * round(dt_s * 1e9)`` [ns]
    metadata : MCAP metadata records, name -> {key: value} (non-str values are JSON-encoded)
    flush_every_s : end a chunk at least this often [s of simulated time]
    geodetic_origin : (lat_deg, lon_deg, alt_m) of north = east = alt = 0; adds /aircraft/fix

    The file is finished (summary and footer written) on leaving the ``with`` block, also on an
    exception or KeyboardInterrupt, after an "error" event naming the exception.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        dt_s: float,
        metadata: Mapping[str, Mapping[str, Any]] | None = None,
        flush_every_s: float = 2.0,
        geodetic_origin: tuple[float, float, float] | None = None,
    ) -> None:
        from mcap.writer import CompressionType, IndexType, Writer

        if not (math.isfinite(dt_s) and dt_s > 0):
            raise InputError(f"dt_s = {dt_s!r}: the sample time must be a positive number [s]")
        self.dt_ns = round(dt_s * 1e9)
        if self.dt_ns < 1:
            raise InputError(f"dt_s = {dt_s!r}: below 1 ns, the log time resolution")
        if not (math.isfinite(flush_every_s) and flush_every_s > 0):
            raise InputError(f"flush_every_s = {flush_every_s!r}: must be a positive number [s]")
        if geodetic_origin is not None and (
            len(geodetic_origin) != 3 or not abs(float(geodetic_origin[0])) < 90.0
        ):
            raise InputError(
                f"geodetic_origin = {geodetic_origin!r}: expected (lat_deg, lon_deg, alt_m) "
                "with |lat_deg| < 90"
            )
        self.path = Path(path)
        self.dt_s = float(dt_s)
        self.flush_every_s = float(flush_every_s)
        self._flush_steps = max(1, math.floor(flush_every_s / dt_s + 1e-9))
        self.geodetic_origin: tuple[float, float, float] | None = (
            None
            if geodetic_origin is None
            else (
                float(geodetic_origin[0]),
                float(geodetic_origin[1]),
                float(geodetic_origin[2]),
            )
        )
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream: BinaryIO = self.path.open("wb")
        self._writer = Writer(
            self._stream, compression=CompressionType.ZSTD, index_types=IndexType.ALL
        )
        self._writer.start(profile="", library=f"flightval {__version__}")
        self._channels: dict[str, tuple[int, tuple[str, ...], str]] = {}
        self._schemas: dict[str, int] = {}
        self._last_step = -1
        self._flush_anchor = 0
        self._last_flush_step = -1
        self._pose_started = False
        self._closed = False
        self.message_count = 0
        log_meta = {
            "format": LOG_FORMAT,
            "dt_s": repr(self.dt_s),
            "dt_ns": str(self.dt_ns),
            "flush_every_s": repr(self.flush_every_s),
            "flightval_version": __version__,
        }
        if self.geodetic_origin is not None:
            log_meta["geodetic_origin"] = json.dumps(list(self.geodetic_origin))
        try:
            self.add_metadata(LOG_META_NAME, log_meta)
            for name, record in (metadata or {}).items():
                self.add_metadata(name, record)
            self._writer.flush()
        except BaseException:
            self.close()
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
            self._writer.finish()
        finally:
            self._stream.close()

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
        self._writer.add_metadata(name, record)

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
        self._writer.add_attachment(
            create_time=t_ns, log_time=t_ns, name=name, media_type=media_type, data=blob
        )

    def _check_open(self) -> None:
        if self._closed:
            raise ValueError(f"{self.path}: the log writer is already closed")

    def _schema_id(self, title: str, schema: dict) -> int:
        if title not in self._schemas:
            self._schemas[title] = self._writer.register_schema(
                name=title, encoding="jsonschema", data=json.dumps(schema).encode()
            )
        return self._schemas[title]

    def _data_channel(
        self, topic: str, fields: tuple[str, ...]
    ) -> tuple[int, tuple[str, ...], str]:
        known = self._channels.get(topic)
        if known is not None:
            return known
        if not topic.startswith("/") or not fields:
            raise InputError(f"topic {topic!r}: topics start with '/' and carry at least one field")
        title = "flightval" + topic.replace("/", ".")
        schema = {
            "title": title,
            "type": "object",
            "properties": {f: {"type": ["number", "null"]} for f in fields},
        }
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=self._schema_id(title, schema)
        )
        template = "{" + ",".join(f"{json.dumps(f)}:%s" for f in fields) + "}"
        self._channels[topic] = (channel_id, fields, template)
        return self._channels[topic]

    def _foxglove_channel(self, topic: str, schema_name: str) -> int:
        known = self._channels.get(topic)
        if known is None:
            sid = self._schema_id(schema_name, _FOXGLOVE_SCHEMAS[schema_name])
            cid = self._writer.register_channel(topic=topic, message_encoding="json", schema_id=sid)
            known = self._channels[topic] = (cid, (), "")
        return known[0]

    def _put(self, channel_id: int, t_ns: int, payload: bytes) -> None:
        self._writer.add_message(
            channel_id=channel_id, log_time=t_ns, publish_time=t_ns, data=payload, sequence=0
        )
        self.message_count += 1

    def _advance(self, step: int) -> int:
        step = int(step)
        if step < 0 or step < self._last_step:
            raise ValueError(
                f"step {step}: steps must be non-negative and non-decreasing "
                f"(last written {self._last_step})"
            )
        self._last_step = step
        return step

    def _maybe_flush(self, step: int) -> None:
        if step - self._flush_anchor >= self._flush_steps:
            self._writer.flush()
            self._flush_anchor = self._last_flush_step = step

    def flush(self) -> None:
        """End the current chunk now and push it to the file."""
        self._check_open()
        self._writer.flush()
        self._flush_anchor = max(self._last_step, 0)
        self._last_flush_step = self._last_step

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
        t_ns = step * self.dt_ns
        for topic, values in messages.items():
            if not values:  # e.g. a controller without states: no channel
                continue
            channel_id, fields, template = self._data_channel(topic, tuple(values))
            try:
                text = template % tuple(_num(values[f]) for f in fields)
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
            self._put(channel_id, t_ns, text.encode())
        state = messages.get(TOPIC_STATE)
        if state is not None:
            self._write_pose(t_ns, state)
        self._maybe_flush(step)

    def _write_pose(self, t_ns: int, state: Mapping[str, float]) -> None:
        try:
            north, east, alt = (float(state[k]) for k in ("north_ft", "east_ft", "alt_ft"))
            phi, theta, psi = (float(state[k]) for k in ("phi_rad", "theta_rad", "psi_rad"))
        except KeyError:
            return
        if not all(math.isfinite(v) for v in (north, east, alt, phi, theta, psi)):
            return
        cid = self._foxglove_channel(TOPIC_POSE, "foxglove.FrameTransform")
        if not self._pose_started:
            self._pose_started = True
            world = {
                "timestamp": _stamp(0),
                "parent_frame_id": "world",
                "child_frame_id": "ned",
                "translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                "rotation": {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0},
            }
            self._put(cid, t_ns, json.dumps(world).encode())
        qx, qy, qz, qw = euler_to_quaternion(phi, theta, psi)
        pose = {
            "timestamp": _stamp(t_ns),
            "parent_frame_id": "ned",
            "child_frame_id": "aircraft",
            "translation": {"x": north * FT2M, "y": east * FT2M, "z": -alt * FT2M},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        }
        self._put(cid, t_ns, json.dumps(pose).encode())
        if self.geodetic_origin is not None:
            lat, lon = ned_to_geodetic(north * FT2M, east * FT2M, self.geodetic_origin)
            fix = {
                "timestamp": _stamp(t_ns),
                "frame_id": "aircraft",
                "latitude": lat,
                "longitude": lon,
                "altitude": self.geodetic_origin[2] + alt * FT2M,
                "position_covariance": [0.0] * 9,
                "position_covariance_type": 0,
            }
            fid = self._foxglove_channel(TOPIC_FIX, "foxglove.LocationFix")
            self._put(fid, t_ns, json.dumps(fix).encode())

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
        t_ns = step * self.dt_ns
        cid = self._foxglove_channel(TOPIC_EVENTS, "foxglove.Log")
        message = {
            "timestamp": _stamp(t_ns),
            "level": EVENT_LEVELS[level],
            "message": str(text),
            "name": "flightval",
            "file": "",
            "line": 0,
        }
        self._put(cid, t_ns, json.dumps(message).encode())
        if level == "error":
            self.flush()

    def write_channels(
        self,
        channels: Mapping[str, Mapping[str, np.ndarray]],
        start_step: int = 0,
        events: Iterable[tuple[float, str, str]] = (),
    ) -> int:
        """Write whole time histories: sample ``i`` of every array goes to step ``start_step + i``.

        Parameters
        ----------
        channels : topic -> field -> 1-D array, all of the same length n
        start_step : step of the first sample
        events : (t_s, level, text) written in time order between the samples, at step
            ``round(t_s / dt_s)``

        Returns
        -------
        int : number of samples written
        """
        columns: dict[str, tuple[tuple[str, ...], list[list[float]]]] = {}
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
                cols.append(arr.tolist())
            columns[topic] = (names, cols)
        n = n or 0
        pending = sorted(
            ((self._event_step(t), level, text) for t, level, text in events),
            key=lambda e: e[0],
        )
        ei = 0
        for i in range(n):
            step = start_step + i
            while ei < len(pending) and pending[ei][0] <= step:
                self.event(max(pending[ei][0], self._last_step), pending[ei][1], pending[ei][2])
                ei += 1
            sample = {
                topic: dict(zip(names, (c[i] for c in cols), strict=True))
                for topic, (names, cols) in columns.items()
            }
            self.write_sample(step, sample)
        for step, level, text in pending[ei:]:
            self.event(max(step, self._last_step), level, text)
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
) -> Path:
    """Write a whole run (time histories, events, metadata, attachments) to one MCAP file.

    Returns the path written. See :class:`RunLogWriter` for the parameters.
    """
    with RunLogWriter(
        path,
        dt_s=dt_s,
        metadata=metadata,
        flush_every_s=flush_every_s,
        geodetic_origin=geodetic_origin,
    ) as writer:
        for name, blob in (attachments or {}).items():
            writer.add_attachment(name, blob)
        writer.write_channels(channels, events=events)
    return Path(path)
