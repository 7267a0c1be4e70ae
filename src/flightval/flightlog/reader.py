"""Reading run logs: :func:`read_log` (-> :class:`LogData`), :func:`iter_log` (message by
message, :class:`LogSample`), :func:`find_logs` and :func:`iter_logs` (files and folders)."""

from __future__ import annotations

import dataclasses
import json
import math
import struct
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flightval.errors import InputError
from flightval.flightlog import cdr, mcap_scan, reader_v2
from flightval.flightlog.schema import (
    _LEVEL_NAMES,
    DATA_TOPICS,
    FOXGLOVE_TOPICS,
    LOG_FORMAT,
    LOG_META_NAME,
    TOPIC_EVENTS,
    TOPIC_FIX,
    TOPIC_POSE,
    _check_magic,
)
from flightval.serialize import json_field


@dataclass(frozen=True)
class LogEvent:
    """An event of a run: time [s], step, level ("info", "warning", "error") and text."""

    t_s: float
    step: int
    level: str
    text: str


@dataclass(frozen=True)
class LogData:
    """A run log read back into numpy arrays.

    Attributes
    ----------
    path : the file read
    dt_s : sample time [s] (None for a log not written by flightval)
    topics : topic -> field -> values (float64, one per message)
    time_s : topic -> message times [s] (``step * dt_s``)
    steps : topic -> integer sample counters
    metadata : MCAP metadata records, name -> {key: value}
    events : the /events log messages in time order
    attachments : names of the attachments
    """

    path: str
    dt_s: float | None
    topics: dict[str, dict[str, np.ndarray]]
    time_s: dict[str, np.ndarray]
    # not in the JSON form (a plain field, no default, with ``json_field``'s metadata)
    steps: dict[str, np.ndarray] = dataclasses.field(metadata=json_field(skip=True).metadata)
    metadata: dict[str, dict[str, str]]
    events: tuple[LogEvent, ...]
    attachments: tuple[str, ...] = ()

    def has(self, topic: str, name: str | None = None) -> bool:
        """Whether the log holds the topic (and the field)."""
        return topic in self.topics and (name is None or name in self.topics[topic])

    def field(self, topic: str, name: str) -> np.ndarray:
        """Values of one field; InputError naming what the log holds when it is missing."""
        if topic not in self.topics:
            raise InputError(
                f"{self.path}: no topic {topic}; the log has {', '.join(self.topics) or 'none'}"
            )
        if name not in self.topics[topic]:
            raise InputError(
                f"{self.path}: topic {topic} has no field {name!r}; it has "
                f"{', '.join(self.topics[topic])}"
            )
        return self.topics[topic][name]

    @property
    def run(self) -> dict[str, str]:
        """The "run" metadata record (scenario, point, model, seed, ...), empty if absent."""
        return dict(self.metadata.get("run", {}))

    def label(self) -> str:
        """Short label for tables and legends: model and seed when known, else the file stem."""
        run = self.run
        if "model" in run or "seed" in run:
            return f"{run.get('model', '?')} seed {run.get('seed', '?')}"
        return Path(self.path).stem


@dataclass(frozen=True)
class LogSample:
    """One message of a streamed log: topic, step, time [s] and field values."""

    topic: str
    step: int
    t_s: float
    values: dict[str, float]


def _open_seeking(path: Path):
    from mcap.reader import make_reader

    _check_magic(path)
    stream = path.open("rb")
    try:
        reader = make_reader(stream, validate_crcs=True)
        summary = reader.get_summary()
    except damage_errors() as exc:
        stream.close()
        raise InputError(
            f"{path}: the MCAP file is truncated or damaged ({exc}); salvage it with "
            f"`flightval log recover {path} -o FIXED.mcap`"
        ) from None
    if summary is None:
        stream.close()
        raise InputError(
            f"{path}: the MCAP file has no summary (truncated?); salvage it with "
            f"`flightval log recover {path} -o FIXED.mcap`"
        )
    return stream, reader, summary


def _metadata(reader) -> dict[str, dict[str, str]]:
    return {m.name: dict(m.metadata) for m in reader.iter_metadata()}


def _time_base(metadata: Mapping[str, Mapping[str, str]]) -> tuple[float | None, int | None]:
    log_meta = metadata.get(LOG_META_NAME, {})
    try:
        return float(log_meta["dt_s"]), int(log_meta["dt_ns"])
    except (KeyError, ValueError):
        return None, None


def _decode_values(data: bytes) -> dict[str, float]:
    obj = json.loads(data)
    return {k: (math.nan if v is None else float(v)) for k, v in obj.items()}


def _value_decoder(path: Path, schema, channel) -> Callable[[bytes], dict[str, float]]:
    """Decoder of a data channel's messages: JSON (v1) or flat float64 CDR (v2)."""
    if channel.message_encoding == "json":
        return _decode_values
    names = None
    if schema is not None and channel.message_encoding == cdr.MESSAGE_ENCODING:
        names = cdr.channel_field_names(schema.encoding, schema.data, channel.metadata)
    if names is None:
        raise InputError(
            f"{path}: topic {channel.topic}: message encoding {channel.message_encoding!r} "
            f"with schema {getattr(schema, 'name', None)!r} is not a flightval data message "
            "(JSON, or CDR of float64 fields)"
        )
    fields, n = names, len(names)
    return lambda data: dict(zip(fields, cdr.decode_one(data, n), strict=True))


def _decode_event(data: bytes, step: int, t_s: float) -> LogEvent:
    obj = json.loads(data)
    level = _LEVEL_NAMES.get(int(obj.get("level", 2)), "info")
    return LogEvent(t_s=t_s, step=step, level=level, text=str(obj.get("message", "")))


def _step_time(log_time: int, dt_s: float | None, dt_ns: int | None) -> tuple[int, float]:
    if dt_ns and dt_s is not None:
        step = log_time // dt_ns
        return step, step * dt_s
    return log_time, log_time * 1e-9


def iter_log(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[LogSample]:
    """Stream the data messages of a log in time order (chunk by chunk, little memory).

    Parameters
    ----------
    path : the .mcap file
    topics : data topics to yield (default: every data topic; events and pose are skipped)
    """
    path = Path(path)
    stream, reader, _summary = _open_seeking(path)
    with stream:
        try:
            yield from _iter_samples(path, reader, topics)
        except InputError:
            raise
        except damage_errors() as exc:
            raise _damaged(path, exc) from None


def _iter_samples(path: Path, reader, topics: Iterable[str] | None) -> Iterator[LogSample]:
    dt_s, dt_ns = _time_base(_metadata(reader))
    wanted = None if topics is None else list(topics)
    decoders: dict[int, Callable[[bytes], dict[str, float]]] = {}
    for schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=True):
        if channel.topic in FOXGLOVE_TOPICS:
            continue
        decode = decoders.get(channel.id)
        if decode is None:
            decode = decoders[channel.id] = _value_decoder(path, schema, channel)
        step, t_s = _step_time(message.log_time, dt_s, dt_ns)
        yield LogSample(channel.topic, step, t_s, decode(message.data))


def damage_errors() -> tuple[type[Exception], ...]:
    """What the mcap reader and zstd raise on a truncated or damaged file."""
    from mcap.exceptions import McapError
    from zstandard import ZstdError

    return (McapError, ZstdError, struct.error, ValueError, EOFError, KeyError, OSError)


def _damaged(path: Path, exc: Exception) -> InputError:
    """The InputError of a file the mcap reader fails on (naming the library's error)."""
    return InputError(
        f"{path}: the MCAP file is damaged ({type(exc).__name__}: {exc}); salvage its "
        f"complete chunks with `flightval log recover {path} -o FIXED.mcap`"
    )


def read_log(path: str | Path, topics: Iterable[str] | None = None) -> LogData:
    """Read a run log into numpy arrays by topic and field.

    A ``flightval-log/2`` file is read from its own records: each chunk decompressed once and
    each channel's fixed-size CDR messages decoded with numpy. Other files (``flightval-log/1``
    JSON logs, files of other writers) go through the mcap reader message by message.

    Parameters
    ----------
    path : the .mcap file
    topics : the data topics to read (default: all); each must be in the log

    Raises
    ------
    InputError : not an MCAP file, truncated, no messages, or a requested topic missing
    """
    path = Path(path)
    _check_magic(path)
    wanted = None if topics is None else list(topics)
    buf = memoryview(path.read_bytes())
    try:
        scan = mcap_scan.scan(buf)
        metadata = reader_v2.file_metadata(buf, scan)
        if metadata.get(LOG_META_NAME, {}).get("format") == LOG_FORMAT:
            present = {ch.topic for ch in scan.channels.values()}
            _check_topics(path, present, scan.message_count, wanted)
            raw, raw_events = reader_v2.read_channels(buf, scan, wanted)
            dt_s, dt_ns = _time_base(metadata)
            events = []
            for log_time, data in raw_events:
                step, t_s = _step_time(log_time, dt_s, dt_ns)
                events.append(_decode_event(data, step, t_s))
            columns = {t: (r.fields, r.log_time, r.values) for t, r in raw.items()}
            return _log_data(path, metadata, columns, events, tuple(scan.attachments))
    except mcap_scan.DamagedChunkError as exc:
        raise InputError(
            f"{path}: the MCAP file is damaged ({exc}); salvage its complete chunks with "
            f"`flightval log recover {path} -o FIXED.mcap`"
        ) from None
    except (mcap_scan.ScanError, struct.error, UnicodeDecodeError, KeyError):
        pass  # not a complete v2 file the fast path handles: the mcap reader decides
    try:
        return _read_with_mcap(path, wanted)
    except InputError:
        raise
    except damage_errors() as exc:
        raise _damaged(path, exc) from None


def _check_topics(
    path: Path, present: set[str], n_messages: int | None, wanted: list[str] | None
) -> None:
    if not present or n_messages == 0:
        raise InputError(f"{path}: the log holds no messages")
    if wanted is not None:
        missing = [t for t in wanted if t not in present]
        if missing:
            raise InputError(
                f"{path}: topic(s) {', '.join(missing)} not in the log; it has "
                f"{', '.join(sorted(present))}"
            )


def _log_data(
    path: Path,
    metadata: dict[str, dict[str, str]],
    columns: Mapping[str, tuple[tuple[str, ...], np.ndarray, np.ndarray]],
    events: list[LogEvent],
    attachments: tuple[str, ...],
) -> LogData:
    """LogData from topic -> (field names, log times [ns] (sorted), values (n, n_fields))."""
    if not columns:
        raise InputError(
            f"{path}: no data topics in the log (expected some of {', '.join(DATA_TOPICS)})"
        )
    dt_s, dt_ns = _time_base(metadata)
    topics_out: dict[str, dict[str, np.ndarray]] = {}
    step_arrays: dict[str, np.ndarray] = {}
    time_s: dict[str, np.ndarray] = {}
    for topic, (names, log_time, values) in columns.items():
        if dt_ns and dt_s is not None:
            step_arrays[topic] = log_time // dt_ns
            time_s[topic] = step_arrays[topic] * dt_s
        else:
            step_arrays[topic] = log_time
            time_s[topic] = log_time * 1e-9
        topics_out[topic] = {
            name: np.ascontiguousarray(values[:, i]) for i, name in enumerate(names)
        }
    events.sort(key=lambda e: e.step)
    return LogData(
        path=str(path),
        dt_s=dt_s,
        topics=topics_out,
        time_s=time_s,
        steps=step_arrays,
        metadata=metadata,
        events=tuple(events),
        attachments=attachments,
    )


def _read_with_mcap(path: Path, wanted: list[str] | None) -> LogData:
    """:func:`read_log` through the mcap reader (v1 JSON logs, other writers' files)."""
    stream, reader, summary = _open_seeking(path)
    with stream:
        metadata = _metadata(reader)
        dt_s, dt_ns = _time_base(metadata)
        present = {ch.topic for ch in summary.channels.values()}
        n_messages = summary.statistics.message_count if summary.statistics else None
        _check_topics(path, present, n_messages, wanted)
        if wanted is None:
            query = sorted(present - {TOPIC_POSE, TOPIC_FIX})
        else:
            query = [*wanted, TOPIC_EVENTS]
        names: dict[str, tuple[str, ...]] = {}
        rows: dict[str, list[tuple]] = {}
        times: dict[str, list[int]] = {}
        events: list[LogEvent] = []
        decoders: dict[int, Callable[[bytes], dict[str, float]]] = {}
        # file order (flightval writes in time order); sorted by log time per topic below,
        # which is much faster than the reader's merged log-time order
        for schema, channel, message in reader.iter_messages(topics=query, log_time_order=False):
            topic = channel.topic
            if topic == TOPIC_EVENTS:
                step, t_s = _step_time(message.log_time, dt_s, dt_ns)
                events.append(_decode_event(message.data, step, t_s))
                continue
            if topic in (TOPIC_POSE, TOPIC_FIX):
                continue
            decode = decoders.get(channel.id)
            if decode is None:  # JSON: null -> NaN by numpy below
                decode = decoders[channel.id] = (
                    json.loads
                    if channel.message_encoding == "json"
                    else _value_decoder(path, schema, channel)
                )
            obj = decode(message.data)
            keys = names.setdefault(topic, tuple(obj))
            if len(obj) != len(keys) or tuple(obj) != keys:
                raise InputError(
                    f"{path}: topic {topic} changes its fields at log time {message.log_time} ns"
                )
            rows.setdefault(topic, []).append(tuple(obj.values()))
            times.setdefault(topic, []).append(message.log_time)
        attachments = tuple(a.name for a in reader.iter_attachments())
    columns = {}
    for topic, table in rows.items():
        log_time = np.asarray(times[topic], dtype=np.int64)
        values = np.array(table, dtype=float).reshape(len(table), len(names[topic]))
        if np.any(np.diff(log_time) < 0):
            order = np.argsort(log_time, kind="stable")
            log_time, values = log_time[order], values[order]
        columns[topic] = (names[topic], log_time, values)
    return _log_data(path, metadata, columns, events, attachments)


def find_logs(paths: Iterable[str | Path]) -> list[Path]:
    """Expand files and folders (their ``*.mcap``, sorted) into a list of log files."""
    found: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            logs = sorted(p.glob("*.mcap"))
            if not logs:
                raise InputError(f"{p}: folder holds no .mcap logs")
            found += logs
        elif p.exists():
            found.append(p)
        else:
            raise InputError(f"{p}: no such log file or folder")
    if not found:
        raise InputError("no logs given (expected LOG.mcap files or folders of them)")
    return found


def iter_logs(
    paths: str | Path | Iterable[str | Path], topics: Iterable[str] | None = None
) -> Iterator[LogData]:
    """Read logs one at a time from files and folders (only one log in memory at once)."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    wanted = None if topics is None else tuple(topics)
    for p in find_logs(paths):
        yield read_log(p, wanted)
